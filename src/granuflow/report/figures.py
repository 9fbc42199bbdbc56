"""Outputs people look at: the cumulative GSD figure (PNG) and particles coloured by granule (VTK)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from granuflow.analysis.gsd import GSD
from granuflow.state import ParticleState


def plot_gsd(curves: list[tuple[str, GSD]], path: str | Path, fine_diameter_mm: float, title: str = "",
             sieve_series_mm=None) -> Path:
    """Cumulative mass fraction vs scaled size s/d_f, one line with markers per curve, as in the
    study's figures; the sieve apertures (the run's series, if given) are marked on a top axis in mm."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.8, 3.6), dpi=150)
    markers = "os^Dv<>ph*"
    for k, (label, gsd) in enumerate(curves):
        x = gsd.size_mm / fine_diameter_mm
        ax.step(x, gsd.cum_mass_fraction, where="post", lw=1.4, label=label)
        ax.plot(x, gsd.cum_mass_fraction, markers[k % len(markers)], ms=3.5, color=ax.lines[-1].get_color())
    ax.set_xlabel(r"scaled granule size $s/d_f$")
    ax.set_ylabel("cumulative mass fraction")
    ax.set_ylim(0, 1.02)
    ax.set_xlim(left=0)
    ax.grid(alpha=0.3)
    if sieve_series_mm:
        top = ax.secondary_xaxis("top", functions=(lambda s: s * fine_diameter_mm, lambda mm: mm / fine_diameter_mm))
        top.set_xticks([s for s in sieve_series_mm if s > 0])
        top.set_xticklabels([f"{s:g}" for s in sieve_series_mm if s > 0])
        top.set_xlabel("sieve aperture [mm]", fontsize=8)
        top.tick_params(labelsize=7)
    if title:
        ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8, frameon=False, loc="lower right")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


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
