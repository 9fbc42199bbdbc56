"""Granulation over time: the network GSD of every snapshot of a granulate run, from the wetted,
unrotated start (the control, revolution 0) to the end.

The frames are the run's own: `start`, the periodic dumps (`simulation.dump_interval`, one file
per step) and `final`, in step order; each file is read once. Per frame: d10/d50/d90 of the
sieve-equivalent size, the free-fines mass fraction (fines in no multi-particle granule, over
the bed's mass), the granule count and the largest granule's mass fraction.
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

import numpy as np

from granuflow.analysis.gsd import distances
from granuflow.analysis.pipeline import find_granules, frame_input, load_network
from granuflow.errors import DumpError
from granuflow.io.tables import write_csv
from granuflow.report.figures import save_figure
from granuflow.rundir import COMPLETE, read_manifest

log = logging.getLogger(__name__)

COLUMNS = ("frame", "step", "revolutions", "method", "param", "d10_mm", "d50_mm", "d90_mm",
           "free_fines_mass_fraction", "n_granules", "largest_granule_mass_fraction", "spanning_mass_fraction",
           "ks_vs_last", "w1_log_vs_last")


def run_frames(run_dir: str | Path) -> list[tuple[str, int, Path]]:
    """(name, step, atom dump) of every frame of a granulate run, in step order: start, the periodic
    snapshots, final. The step is the dump's own (its first line after ITEM: TIMESTEP). A run still in
    progress (no completion record) gives the frames it has written so far, saying so."""
    run_dir = Path(run_dir)
    manifest = read_manifest(run_dir)
    running = not (run_dir / COMPLETE).exists()
    pattern = manifest.info.get("snapshots") if manifest.scene == "granulate" else None
    found = [(name, run_dir / f["atoms"]) for name, f in manifest.run.frames.items()]
    if pattern:
        found += [(p.name, p) for p in run_dir.glob(pattern)]
    frames = []
    for name, path in found:
        if not path.exists():
            if running and name != "start":
                log.warning("%s is not complete: frame '%s' not written yet, the frames so far", run_dir, name)
                continue
            raise DumpError(f"{path}: frame '{name}' of {run_dir} is missing; run it with `granuflow run {run_dir}`")
        frames.append((name, _first_step(path), path))
    return sorted(frames, key=lambda f: (f[1], f[0] != "start"))


def _first_step(path: Path) -> int:
    with open(path, errors="replace") as fh:
        head = [fh.readline() for _ in range(2)]
    if not head[0].startswith("ITEM: TIMESTEP"):
        raise DumpError(f"{path}: line 1 is not 'ITEM: TIMESTEP'; not a LIGGGHTS dump")
    return int(head[1])


def parse_frames(spec: str | None, n: int) -> list[int]:
    """Indices selected by a Python slice 'start:stop:step' (all frames by default)."""
    if not spec:
        return list(range(n))
    try:
        parts = [int(p) if p.strip() else None for p in spec.split(":")]
        if len(parts) > 3:
            raise ValueError
        return list(range(n))[slice(*parts)]
    except ValueError:
        raise DumpError(f"--frames {spec}: not a slice start:stop:step of the {n} frames") from None


def over_time(run_dir: str | Path, methods: list[tuple[str, dict]], frames: str | None = None,
              overrides: dict | None = None, weight: str = "bridge") -> tuple[dict[str, np.ndarray], list]:
    """The per-frame summary of every (method, detect arguments) and the per-frame GSDs
    [(frame, step, revolutions, result)], each dump read once for all methods."""
    run_dir = Path(run_dir)
    manifest = read_manifest(run_dir)
    all_frames = run_frames(run_dir)
    chosen = [all_frames[k] for k in parse_frames(frames, len(all_frames))]
    period = 2 * np.pi / manifest.info["omega_rad_s"] if manifest.info.get("omega_rad_s") else np.nan
    rows, results = [], []
    for name, step, path in chosen:
        base = frame_input(run_dir, "start", overrides=overrides)  # the model and types; atoms replaced below
        pairs = None
        if name in manifest.run.frames and manifest.run.frames[name]["pairs"]:
            pairs = run_dir / manifest.run.frames[name]["pairs"]
        inp = dataclasses.replace(base, atoms=path, pairs=pairs, frame_name=name)
        state, net = load_network(inp, weight=weight)
        revolutions = max(step - manifest.run.step_offset, 0) * manifest.run.timestep / period
        for method, args in methods:
            res = find_granules(state, net, method, inp, **args)
            t, q = res.table, res.gsd().quantiles()
            fines = (state.type == manifest.fine_type)
            lone = np.zeros(len(state), bool)
            lone[np.flatnonzero(t.n_particles[res.partition.labels] == 1)] = True
            rows.append((name, step, revolutions, method, res.partition.param, q["d10_mm"], q["d50_mm"],
                         q["d90_mm"], float(state.mass[fines & lone].sum() / state.mass.sum()), len(t),
                         float(t.mass.max() / t.mass.sum()), float(t.mass[t.spans_period].sum() / t.mass.sum())))
            results.append((name, step, revolutions, res))
    # how far each frame is from the same method's last frame (on the sieve series): has it stopped changing?
    last: dict = {}
    for *_, res in reversed(results):  # each method's last frame, binned once
        key = (res.partition.method, res.partition.param)
        if key not in last:
            last[key] = res.sieve_gsd()
    for k, (_, _, _, res) in enumerate(results):
        d = distances(res.sieve_gsd(), last[(res.partition.method, res.partition.param)], res.sieve_series_mm)
        rows[k] = (*rows[k], d["ks"], d["w1_log"])
    return {c: np.array(v) for c, v in zip(COLUMNS, zip(*rows))}, results


def write_over_time(table: dict, results: list, out: str | Path, title: str) -> dict[str, Path]:
    """over_time.csv (the summary), gsd_over_time.csv (every frame's GSD), over_time.png."""
    out = Path(out)
    long = {k: [] for k in ("frame", "step", "revolutions", "method", "param", "size_mm", "s_over_df",
                            "cum_mass_fraction")}
    for name, step, revs, res in results:
        g = res.gsd()
        n = len(g.size_mm)
        for key, value in (("frame", name), ("step", step), ("revolutions", revs), ("method", res.partition.method),
                           ("param", res.partition.param)):
            long[key] += [value] * n
        long["size_mm"] += list(g.size_mm)
        long["s_over_df"] += list(g.size_mm / res.fine_diameter_mm)
        long["cum_mass_fraction"] += list(g.cum_mass_fraction)
    files = {"summary": write_csv(out / "over_time.csv", table),
             "gsds": write_csv(out / "gsd_over_time.csv", {k: np.array(v) for k, v in long.items()})}
    files["figure"] = plot_over_time(table, out / "over_time.png", title)
    return files


def plot_over_time(table: dict, path: Path, title: str) -> Path:
    """d10/d50/d90 and the free-fines mass fraction against revolutions, per method; the control
    (the wetted, unrotated start) sits at 0."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.6), dpi=130)
    for method, param in sorted(set(zip(table["method"], table["param"]))):
        sel = (table["method"] == method) & (table["param"] == param)
        rev = table["revolutions"][sel]
        line, = ax1.plot(rev, table["d50_mm"][sel], "o-", ms=3, label=f"{method} {param} d50")
        ax1.fill_between(rev, table["d10_mm"][sel], table["d90_mm"][sel], color=line.get_color(), alpha=0.15)
        ax2.plot(rev, table["free_fines_mass_fraction"][sel], "o-", ms=3, color=line.get_color(),
                 label=f"{method} {param}")
    ax1.set_xlabel("drum revolutions (0 = wetted, unrotated control)")
    ax1.set_ylabel("granule size [mm] (d50; band d10-d90)")
    ax2.set_xlabel("drum revolutions")
    ax2.set_ylabel("free-fines mass fraction")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, frameon=False)
    fig.suptitle(title, fontsize=9)
    return save_figure(fig, path)
