"""Settling result of a completed `settle` run (backend liggghts): the GSD of the settled granules.

Granules are the **bridge-network components** of a frame (every active bridge kept: the
`component` detection with zeta = 0, granuflow.analysis.granules), found with the same code as
``granuflow granules`` (analysis.pipeline: frame_input -> load_network -> find_granules).

Measurement time (documented in the manifest, ``info["measurement"]``): **the last frame before
the first granule reaches the floor**, i.e. before the lowest particle surface comes within
``floor_clearance`` (one largest diameter) of the floor; the run itself stops at that moment
(end reason ``floor``). If no granule reaches the floor by the end time (end reason
``time_limit``), the last frame is measured, and the record says so.

Per granule at the measurement frame: its height (centre of mass y and lowest surface), its
settling speed (mass-weighted -v_y at that frame) and its mean speed since release (drop of the
centre of mass of the same particles, by atom id, since the start frame, over the time), and
the clear-water terminal speed of a solid sphere of its volume and density (the drag law of the
run: what a compact granule would reach if the fluid resolved it; docs/settling.md explains why
sub-cell granules settle far slower here).

Outputs: gsd.csv (method ``settle``, param = the backend) + its record gsd.json, granules.csv,
gsd_time.csv (the GSD's quantiles in every frame: the GSD over settling time) and a plot of size
against settling speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from granuflow.analysis import pipeline
from granuflow.analysis.gsd import write_gsd
from granuflow.errors import DeckError, EngineError
from granuflow.io.tables import read_csv, write_csv
from granuflow.physics import drag as drag_laws
from granuflow.report.figures import save_figure
from granuflow.rundir import read_completion, read_manifest

METHOD = "settle"
GRANULE_COLUMNS = ("height_m", "bottom_m", "v_settle", "v_mean", "v_solid_sphere")
TIME_COLUMNS = ("step", "time", "bottom_m", "n_granules", "n_singlets", "largest_granule_mass_fraction",
                "d10_mm", "d50_mm", "d90_mm")


@dataclass
class FrameResult:
    step: int
    time: float
    atoms: Path
    pairs: Path | None
    granules: pipeline.GranuleResult
    bottom: float  # lowest particle surface [m]


@dataclass
class SettleResult:
    run_dir: Path
    frames: list[FrameResult]
    measured: int  # index into frames
    reason: str  # why that frame: before_floor | end_of_run
    end_reason: str
    end_time: float
    kinematics: dict[str, np.ndarray]  # GRANULE_COLUMNS of the measured frame's granules
    record: dict = field(default_factory=dict)
    param: str = "liggghts"

    @property
    def frame(self) -> FrameResult:
        return self.frames[self.measured]

    def gsd(self):
        return self.frame.granules.gsd()

    def granule_columns(self) -> dict[str, np.ndarray]:
        return {**self.frame.granules.table.columns(), **self.kinematics}

    def time_columns(self) -> dict[str, np.ndarray]:
        rows = []
        for f in self.frames:
            t = f.granules.table
            q = f.granules.gsd().quantiles()
            rows.append((f.step, f.time, f.bottom, len(t), int((t.n_particles == 1).sum()),
                         float(t.mass.max() / t.mass.sum()), q["d10_mm"], q["d50_mm"], q["d90_mm"]))
        return {k: np.array([r[i] for r in rows]) for i, k in enumerate(TIME_COLUMNS)}


def _frames(run_dir: Path, manifest) -> list[tuple[int, float, Path, Path | None]]:
    if manifest.backend == "cfdem":  # a case run elsewhere: the declared frames it wrote
        from granuflow.analysis.over_time import _first_step

        out = []
        for f in manifest.run.frames.values():
            atoms, pairs = run_dir / f["atoms"], run_dir / f["pairs"] if f["pairs"] else None
            if atoms.exists():
                step = _first_step(atoms)
                out.append((step, step * manifest.run.timestep, atoms, pairs if pairs and pairs.exists() else None))
        if not out:
            raise DeckError(f"{run_dir}: the CFDEM case wrote no settling frame yet ({next(iter(manifest.run.frames.values()))['atoms']}, "
                            "...); run it with Allrun.sh where CFDEM is installed")
        t0 = min(o[1] for o in out)
        return sorted((s, time - t0, a, p) for s, time, a, p in out)
    index = run_dir / manifest.info["measurement"]["frames_index"]
    t = read_csv(index)
    out = []
    for step, time, atoms, pairs in zip(t["step"], t["time"], t["atoms"], t["pairs"]):
        out.append((int(step), float(time), run_dir / str(atoms), run_dir / str(pairs) if str(pairs) else None))
    if not out:
        raise EngineError(f"{index} lists no frame; run the settle scene again with `granuflow run --force {run_dir}`")
    return sorted(out)


def _granules(atoms: Path, pairs: Path | None) -> tuple[pipeline.FrameInput, pipeline.GranuleResult]:
    inp = pipeline.frame_input(atoms, pairs=pairs)
    state, net = pipeline.load_network(inp)
    return inp, pipeline.find_granules(state, net, "component", inp, zeta=0.0)


def kinematics(result: pipeline.GranuleResult, start: pipeline.GranuleResult, time: float, fluid: dict) -> dict:
    """Height, speeds and the solid-sphere reference speed of every granule of `result`."""
    st = result.state
    labels = result.partition.labels
    g = len(result.table)
    m = st.mass
    msum = np.bincount(labels, m, minlength=g)
    height = np.bincount(labels, m * st.x[:, 1], minlength=g) / msum
    bottom = np.full(g, np.inf)
    np.minimum.at(bottom, labels, st.x[:, 1] - st.radius)
    v_settle = -np.bincount(labels, m * st.v[:, 1], minlength=g) / msum
    y0 = start.state.x[start.state.rows_of(st.id), 1]  # the same particles at release
    h0 = np.bincount(labels, m * y0, minlength=g) / msum
    v_mean = (h0 - height) / time if time > 0 else np.zeros(g)
    vol = np.bincount(labels, st.volume(), minlength=g)
    d_v = np.cbrt(6 * vol / np.pi)
    v_solid = drag_laws.terminal_velocity(d_v, msum / vol, fluid["law"], rho_f=fluid["density"], mu=fluid["viscosity"])
    return {"height_m": height, "bottom_m": bottom, "v_settle": v_settle, "v_mean": v_mean,
            "v_solid_sphere": np.atleast_1d(v_solid)}


def analyse(run_dir: str | Path) -> SettleResult:
    run_dir = Path(run_dir)
    manifest = read_manifest(run_dir)
    if manifest.scene != "settle":
        raise DeckError(f"{run_dir} is a '{manifest.scene}' run; `granuflow settle` needs a settle run")
    if manifest.backend == "cfdem":
        done, meas, fluid = _cfdem_case(manifest)
    else:
        done = read_completion(run_dir)
        if done.end_reason not in ("floor", "time_limit"):
            raise EngineError(f"{run_dir}: the completion record has end reason {done.end_reason!r}, not floor or "
                              f"time_limit: the settle run did not finish; run it again with `granuflow run --force "
                              f"{run_dir}`")
        meas, fluid = manifest.info["measurement"], manifest.info["fluid"]
    clearance = float(meas["floor_clearance"])
    frames = []
    for step, time, atoms, pairs in _frames(run_dir, manifest):
        _, res = _granules(atoms, pairs)
        st = res.state
        frames.append(FrameResult(step, time, atoms, pairs, res, float((st.x[:, 1] - st.radius).min())))
    at_floor = [k for k, f in enumerate(frames) if f.bottom <= clearance]
    if at_floor and at_floor[0] == 0:
        raise EngineError(f"{run_dir}: a granule is at the floor in the first frame: nothing settled to measure; "
                          "use a taller column (settle.height)")
    if at_floor or done.end_reason == "floor":
        measured = (at_floor[0] if at_floor else len(frames)) - 1
        reason = "before_floor"
        why = (f"the last frame before the first granule reached the floor (lowest surface within {clearance:g} m; "
               f"the run stopped there at t = {done.end_time:.4g} s)")
    else:
        measured, reason = len(frames) - 1, "end_of_run"
        why = (f"no granule reached the floor by the end (t = {done.end_time:.4g} s): the last frame; the GSD may "
               "still change (a taller column or a longer settle.end_time measures it before the floor)")
    fm = frames[measured]
    kin = kinematics(fm.granules, frames[0].granules, fm.time, fluid)
    inp = fm.granules
    record = {"run": str(run_dir), "scene": "settle", "backend": manifest.backend,
              "point": manifest.point.to_json(),
              # the granulated (final) state, as the sieve measures it; when it was measured: "measurement"
              "frame": "final", "timestep": fm.step, "config_hash": manifest.config.hash,
              "sieve_series_mm": list(manifest.sieve_series_mm),
              "granules": "bridge-network components (every active bridge)",
              "measurement": {"time_s": fm.time, "step": fm.step, "atoms": str(fm.atoms.relative_to(run_dir)),
                              "reason": reason, "criterion": meas["criterion"], "why": why},
              "end_reason": done.end_reason, "end_time_s": done.end_time,
              "drag_law": fluid["law"], "grid_cells": manifest.info.get("grid", {}).get("cells"),
              "coupling_interval_steps": manifest.info.get("coupling", {}).get("interval_steps"),
              "n_granules": len(inp.table), "limitation": manifest.info.get("limitation")}
    return SettleResult(run_dir, frames, measured, reason, done.end_reason, float(done.end_time), kin, record,
                        param=manifest.backend)


def write_outputs(result: SettleResult, out: str | Path, granules: Path | None = None, over_time: Path | None = None,
                  plot_path: Path | None = None) -> dict[str, Path]:
    """gsd.csv (+ gsd.json), granules.csv, gsd_time.csv and the size-speed plot beside ``out``."""
    out = Path(out)
    g = result.frame.granules
    files = {"gsd": write_gsd(out, result.gsd(), METHOD, result.param, g.fine_diameter_mm, result.record)}
    files["granules"] = write_csv(granules or out.with_name("granules.csv"), result.granule_columns())
    files["gsd_time"] = write_csv(over_time or out.with_name("gsd_time.csv"), result.time_columns())
    files["plot"] = plot(plot_path or out.with_name("settle.png"), result)
    return files


def plot(path: str | Path, result: SettleResult) -> Path:
    """Granule size against settling speed at the measurement frame (marker area ~ mass), with the
    solid-sphere reference, and the GSD's d10/d50/d90 over settling time."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result.frame.granules.table
    k = result.kinematics
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    area = 20 + 300 * t.mass / t.mass.max()
    ax1.scatter(t.size * 1e3, k["v_settle"], s=area, alpha=0.6, label="granules (speed at the frame)")
    ax1.scatter(t.size * 1e3, k["v_mean"], s=8, marker="x", color="k", label="mean speed since release")
    order = np.argsort(t.volume_diameter)
    ax1.plot(t.volume_diameter[order] * 1e3, k["v_solid_sphere"][order], "r--", lw=1,
             label="solid sphere of the granule's volume")
    ax1.set_xlabel("granule size s (mm, sieve-equivalent)")
    ax1.set_ylabel("settling speed (m/s)")
    ax1.set_xscale("log")
    ax1.legend(fontsize=7)
    ax1.set_title(f"t = {result.frame.time:.3g} s ({result.reason.replace('_', ' ')})", fontsize=9)
    tc = result.time_columns()
    for q in ("d10_mm", "d50_mm", "d90_mm"):
        ax2.plot(tc["time"], tc[q], marker="o", ms=3, label=q[:3])
    ax2.axvline(result.frame.time, color="grey", ls=":")
    ax2.set_xlabel("settling time (s)")
    ax2.set_ylabel("granule size (mm)")
    ax2.legend(fontsize=7)
    return save_figure(fig, path, dpi=120)


def speed_ratio(result: SettleResult) -> float:
    """Mass-weighted mean settling speed of the multi-particle granules over that of the singlets
    (NaN if either is absent): how much faster granules settle than loose particles."""
    t = result.frame.granules.table
    v = result.kinematics["v_settle"]
    multi, single = t.n_particles > 1, t.n_particles == 1
    if not multi.any() or not single.any():
        return math.nan
    return float(np.average(v[multi], weights=t.mass[multi]) / np.average(v[single], weights=t.mass[single]))



@dataclass(frozen=True)
class _CaseEnd:
    """How a CFDEM case ended, as far as its frames tell (it has no completion record of ours)."""

    end_reason: str
    end_time: float


def _cfdem_case(manifest):
    """What the analysis of a CFDEM case needs from its manifest (the settle keys it was rendered with):
    its end (the last frame written), the floor criterion and the fluid for the solid-sphere reference."""
    from granuflow.scenes.settle_liggghts import DRAG_MODELS

    values = manifest.config.values
    cfg = values["settle"]
    d_max = float(max(values["particles"]["seeds"]["diameter"], values["particles"]["fines"]["diameter"]))
    meas = {"floor_clearance": d_max, "criterion": "the last frame before the lowest particle surface comes within "
            "one largest diameter of the floor; the last frame if none does"}
    # the reference speed of a solid sphere: the case's drag law where this package has it, else Di Felice
    fluid = {"law": DRAG_MODELS.get(cfg["drag_model"], "difelice"), "density": cfg["water_density"],
             "viscosity": cfg["water_viscosity"]}
    return _CaseEnd("frames_found", float(cfg["end_time"])), meas, fluid
