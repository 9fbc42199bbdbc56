"""Outputs people look at: the cumulative GSD figure (PNG) and particles coloured by granule (VTK)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from granuflow.analysis.gsd import GSD
from granuflow.state import ParticleState


#: More curves than this and the legend goes beside the axes (the figure widens).
LEGEND_INSIDE_MAX = 6
#: Legend entries per column beside the axes: a longer legend gets another column (and the figure widens).
LEGEND_COLUMN_MAX = 16


def plot_gsd(curves: list[tuple[str, GSD]], path: str | Path, fine_diameter_mm: float, title: str = "",
             sieve_series_mm=None, lower_bound=None, replicates=None, controls=None) -> Path:
    """Cumulative mass fraction vs scaled size s/d_f, one line with markers per curve, as in the
    study's figures; the sieve apertures (the run's series, if given) are marked on a top axis in mm.
    ``lower_bound``: per curve, the mass fraction whose size is only a lower bound (granules that wrap
    the periodic slab), shown in its legend entry. ``replicates``: per curve, its replicate (another
    insertion of the same point): replicates k > 0 are drawn dashed in the colour of their label's first curve.
    ``controls``: per curve, True for the wetted, unrotated control of its label's curve (dotted, same colour)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = _legend_columns(len(curves))
    fig, ax = plt.subplots(figsize=(4.8 + 3.6 * columns if len(curves) > LEGEND_INSIDE_MAX else 4.8, 3.6), dpi=150)
    draw_gsd(ax, curves, fine_diameter_mm, sieve_series_mm, lower_bound, replicates, controls)
    if title:
        ax.set_title(title, fontsize=9, pad=18 if sieve_series_mm else 6)
    return save_figure(fig, path)


def plot_fit(panels: list[tuple[str, dict[str, tuple[list, list]]]], path: str | Path, title: str = "") -> Path:
    """One panel per (x label, {reference: (resolutions, W1)}): W1 on ln size against the resolution (log
    axis), the closest resolution of each reference marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.4), dpi=150, squeeze=False)
    for ax, (xlabel, lines) in zip(axes[0], panels):
        for label, (x, w1) in sorted(lines.items()):
            line, = ax.plot(x, w1, "o-", ms=3.5, lw=1.2, label=label)
            k = int(np.argmin(w1))
            ax.plot(x[k], w1[k], "*", ms=11, color=line.get_color())
        ax.set_xscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("W1 on ln size to the reference")
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, title="reference (*: closest)", title_fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    return save_figure(fig, path)


def save_figure(fig, path: str | Path, dpi=None) -> Path:
    """Lay out, write (creating the folder) and close a figure: every granuflow PNG ends here."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, **({"dpi": dpi} if dpi else {}))
    plt.close(fig)
    return path


def draw_gsd(ax, curves, fine_diameter_mm: float, sieve_series_mm=None, lower_bound=None, replicates=None,
             controls=None) -> None:
    """The GSD curves on ``ax``: steps from the first positive size (the pan's (0, 0) is not a size),
    a censored top class (size inf: mass only known to be above the top sieve) as an arrow to the
    right with its mass fraction, lower-bound fractions in the legend."""
    markers = "os^Dv<>ph*"
    right = 0.0
    colour: dict[str, str] = {}  # label -> colour of its first curve (replicates share it)
    for k, (label, gsd) in enumerate(curves):
        size, cum = np.asarray(gsd.size_mm, float), np.asarray(gsd.cum_mass_fraction, float)
        keep = size > 0
        finite = keep & np.isfinite(size)
        x = size[finite] / fine_diameter_mm
        note = ""
        if lower_bound is not None and np.isfinite(lower_bound[k]) and lower_bound[k] > 0:
            note = f" ({lower_bound[k]:.0%} wraps the slab: sizes >=)"
        replicate = replicates is not None and replicates[k]
        if replicate or (controls is not None and controls[k]):
            ax.step(x, cum[finite], where="post", lw=1.0, ls="--" if replicate else ":",
                    color=colour.setdefault(label, f"C{len(colour)}"),
                    label=f"{label}, " + (f"replicate {replicates[k]}" if replicate else "control (not rotated)") + note)
            right = max(right, x.max(initial=0.0))
            continue
        line, = ax.step(x, cum[finite], where="post", lw=1.4, label=label + note)
        colour.setdefault(label, line.get_color())
        ax.plot(x, cum[finite], markers[(len(colour) - 1) % len(markers)], ms=3.5, color=line.get_color())
        if len(x) and not np.isfinite(size[keep]).all():  # censored above the top sieve
            ax.annotate(f"{1 - cum[finite][-1]:.0%} > {size[finite][-1]:g} mm", xy=(x[-1], cum[finite][-1]),
                        xytext=(x[-1] * 1.1 + 0.3, min(cum[finite][-1] + 0.08, 0.97)), fontsize=7,
                        color=line.get_color(), va="center",
                        arrowprops={"arrowstyle": "<-", "color": line.get_color()})
        right = max(right, x.max(initial=0.0))
    ax.set_xlabel(r"scaled granule size $s/d_f$")
    ax.set_ylabel("cumulative mass fraction")
    ax.set_ylim(0, 1.02)
    ax.set_xlim(0, right * 1.25 + 1)
    ax.grid(alpha=0.3)
    if sieve_series_mm:
        top = ax.secondary_xaxis("top", functions=(lambda s: s * fine_diameter_mm, lambda mm: mm / fine_diameter_mm))
        ticks = _spread([s for s in sieve_series_mm if s > 0], ax.get_xlim()[1] * fine_diameter_mm)
        top.set_xticks(ticks)
        top.set_xticklabels([f"{s:g}" for s in ticks])
        top.set_xlabel("sieve aperture [mm]", fontsize=8)
        top.tick_params(labelsize=7)
    if len(curves) > LEGEND_INSIDE_MAX:  # a long legend would hide the curves: beside the axes
        ax.legend(fontsize=6.5, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
                  ncol=_legend_columns(len(curves)))
    else:
        ax.legend(fontsize=6.5, framealpha=0.85, loc="best")


def _legend_columns(n: int) -> int:
    return -(-n // LEGEND_COLUMN_MAX)


def _spread(ticks, span: float, min_gap: float = 0.06) -> list[float]:
    """Tick values at least ``min_gap`` of the axis apart (finer sieves crowd at small sizes): the
    largest are kept, and a smaller one only where its label has room."""
    kept: list[float] = []
    for t in sorted(ticks, reverse=True):
        if t <= span and (not kept or kept[-1] - t >= min_gap * span):
            kept.append(t)
    return kept[::-1]


def write_vtk(state: ParticleState, labels: np.ndarray, path: str | Path) -> Path:
    """Particles as VTK points with id, type, radius, mass, liquid, velocity, granule and
    granule_colour (granule ids shuffled so neighbouring granules get distinct colours).
    Opens in ParaView (glyph by radius, colour by granule_colour). ``.vtk`` = legacy, ``.vtp`` = XML."""
    import pyvista as pv

    cloud = pv.PolyData(np.ascontiguousarray(state.x, float))
    # int32: legacy VTK readers other than VTK's own (meshio) do not know 'long'
    cloud.point_data["id"] = state.id.astype(np.int32)
    cloud.point_data["type"] = state.type.astype(np.int32)
    cloud.point_data["radius"] = state.radius
    cloud.point_data["mass"] = state.mass
    cloud.point_data["liquid"] = state.liquid
    cloud.point_data["velocity"] = state.v
    labels = np.asarray(labels, np.int32)
    cloud.point_data["granule"] = labels
    n_gran = int(labels.max(initial=-1)) + 1
    cloud.point_data["granule_colour"] = np.random.default_rng(0).permutation(n_gran)[labels] if n_gran else labels
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cloud.cast_to_unstructured_grid().save(path)  # vertex cells: ParaView and meshio both read it
    return path
