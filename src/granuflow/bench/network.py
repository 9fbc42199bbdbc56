"""``granuflow bench network``: the whole network analysis on a synthetic dense bidisperse packing.

The packing: fines (d_f = 0.5 mm) on a jittered simple cubic lattice with 10 um gaps,
and seeds (d_s = 2 mm) at random sites of a coarser lattice, with the fines inside them
removed; seeds and fines carry equal mass, as in the study's bed. Periodic in all three
axes. Seeds carry L = 0.12; fines a trace of liquid (20 % dry). Written as LIGGGHTS
would (atom dump with %g values; optionally a 33-column pair dump), then analysed by
the same library calls the CLI makes, one stage at a time.

Per stage: wall time (perf_counter) and peak resident memory during the stage (Linux
VmHWM, reset before each stage via /proc/self/clear_refs; it includes what earlier
stages still hold). Dump generation is not timed.
"""

from __future__ import annotations

import gc
import os
import re
import shutil
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from granuflow.io.dump import DEFAULT_PAIR_KEYWORDS, write_dump
from granuflow.state import Box

RF, RS = 0.25e-3, 1.0e-3  # m
DENSITY = 2900.0  # kg/m^3
FINE_GAP = 1.0e-5  # m between lattice neighbours
ATOM_COLUMNS = ["id", "type", "radius", "mass", "x", "y", "z", "vx", "vy", "vz",
                "omegax", "omegay", "omegaz", "f_surfaceLiquidContent[0]"]


# ---------------------------------------------------------------- the packing
def synthetic_packing(n_particles: int, seed: int = 0):
    """(box, table with ATOM_COLUMNS) of about n_particles; seeds hold half the mass."""
    seed_fraction = 1.0 / 65.0  # equal mass: a seed weighs 64 fines
    cells_per_seed = 4.0 / 3.0 * np.pi * (RS + RF) ** 3 / (2 * RF + FINE_GAP) ** 3
    cells = n_particles * ((1 - seed_fraction) + seed_fraction * cells_per_seed)
    box, table, n_cells = _packing(cells, n_particles, seed_fraction, seed)
    n_seeds = int(np.sum(table[:, 1] == 2))
    if n_seeds and abs(len(table) - n_particles) > 0.03 * n_particles:
        # a seed clears more lattice cells than its volume: size the box with the measured count
        cleared = (n_cells - (len(table) - n_seeds)) / n_seeds
        cells = n_particles * ((1 - seed_fraction) + seed_fraction * cleared)
        box, table, _ = _packing(cells, n_particles, seed_fraction, seed)
    return box, table


def _packing(cells, n_particles, seed_fraction, seed):
    rng = np.random.default_rng(seed)
    a = 2 * RF + FINE_GAP  # fine lattice spacing
    coarse = 5  # seed sites every 5 fine cells (2.55 mm > 2 RS)
    m = max(coarse * 2, int(round(cells ** (1 / 3) / coarse)) * coarse)  # cells per axis in x and y
    mz = max(coarse * 2, int(round(cells / m**2 / coarse)) * coarse)  # z takes up the rounding
    shape = np.array([m, m, mz])
    length = shape * a
    fines = np.stack(np.meshgrid(*[(np.arange(k) + 0.5) * a for k in shape], indexing="ij"), -1).reshape(-1, 3)
    fines += rng.uniform(-1e-6, 1e-6, fines.shape)
    sites = np.stack(np.meshgrid(*[np.arange(0, k, coarse) for k in shape], indexing="ij"), -1).reshape(-1, 3)
    sites = (sites + 2.5) * a
    n_seeds = min(len(sites), int(round(n_particles * seed_fraction)))
    seeds = sites[rng.choice(len(sites), n_seeds, replace=False)] + rng.uniform(-1e-5, 1e-5, (n_seeds, 3))
    # drop fines inside or touching a seed: index fines by lattice cell around each seed
    reach = int(np.ceil((RS + RF) / a)) + 1
    offsets = np.stack(np.meshgrid(*[np.arange(-reach, reach + 1)] * 3, indexing="ij"), -1).reshape(-1, 3)
    cell = np.floor(seeds / a).astype(np.int64)
    near = (cell[:, None, :] + offsets[None]) % shape
    flat = (near[..., 0] * shape[1] + near[..., 1]) * shape[2] + near[..., 2]
    d = fines[flat] - seeds[:, None, :]
    d -= length * np.round(d / length)
    inside = np.linalg.norm(d, axis=-1) < RS + RF + 2e-6
    keep = np.ones(len(fines), bool)
    keep[flat[inside]] = False
    fines = fines[keep]
    x = np.vstack([seeds, fines])
    n = len(x)
    radius = np.r_[np.full(n_seeds, RS), np.full(len(fines), RF)]
    liquid = np.r_[np.full(n_seeds, 0.12), np.where(rng.random(len(fines)) < 0.2, 0.0,
                                                    rng.uniform(0.001, 0.03, len(fines)))]
    table = np.column_stack([
        rng.permutation(n) + 1, np.r_[np.full(n_seeds, 2), np.ones(len(fines))], radius,
        DENSITY * 4 / 3 * np.pi * radius**3, x, rng.normal(0, 0.05, (n, 3)), rng.normal(0, 20, (n, 3)), liquid])
    return Box([0, 0, 0], length, (True, True, True)), table, int(np.prod(shape))


def synthetic_network(n_particles: int, seed: int = 0):
    """(state, bridge network, frame input) of the packing, through the CLI's dump path."""
    from granuflow.analysis.pipeline import frame_input, load_network

    work = Path(tempfile.mkdtemp(prefix="granuflow-bench-packing-"))
    try:
        box, table = synthetic_packing(n_particles, seed)
        path = work / "atoms.dump"
        write_atom_dump(path, box, table)
        inp = frame_input(path)
        state, net = load_network(inp)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return state, net, inp


def write_atom_dump(path, box, table):
    """The packing as a LIGGGHTS atom dump (ids and types as integers, the rest %g)."""
    write_dump(path, "ATOMS", [(0, box, ATOM_COLUMNS, table)], fmt=["%d", "%d"] + ["%g"] * 12)


def write_pair_dump(path, box, table, rows_i, rows_j):
    """A 33-column pair/gran/local dump of the given pairs (ids, positions, velocities, delta; rest 0)."""
    n = len(rows_i)
    cols = np.zeros((n, 33))
    cols[:, 0:3], cols[:, 3:6] = table[rows_i, 4:7], table[rows_j, 4:7]
    cols[:, 6:9], cols[:, 9:12] = table[rows_i, 7:10], table[rows_j, 7:10]
    cols[:, 12], cols[:, 13] = table[rows_i, 0], table[rows_j, 0]
    delta = table[rows_i, 4:7] - table[rows_j, 4:7]
    delta -= box.length * np.round(delta / box.length)
    cols[:, 32] = table[rows_i, 2] + table[rows_j, 2] - np.linalg.norm(delta, axis=1)
    # ids as %.0f, the rest %g, as the granulate scene writes them
    fmt = ["%g"] * 12 + ["%.0f"] * 3 + ["%g"] * 18
    write_dump(path, "ENTRIES", [(0, box, [f"c_pairs[{k}]" for k in range(1, 34)], cols)], fmt=fmt)


# ---------------------------------------------------------------- measuring
def _peak_rss_mb() -> float:
    text = Path("/proc/self/status").read_text()
    return int(re.search(r"VmHWM:\s+(\d+)", text).group(1)) / 1024


def _reset_peak() -> bool:
    try:
        Path("/proc/self/clear_refs").write_text("5")
        return True
    except OSError:
        return False


class StageTimer:
    def __init__(self):
        self.rows: list[tuple[str, float, float]] = []

    @contextmanager
    def stage(self, name):
        gc.collect()
        _reset_peak()
        t0 = time.perf_counter()
        yield
        self.rows.append((name, time.perf_counter() - t0, _peak_rss_mb()))


def _load_average() -> str:
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "?"


# ---------------------------------------------------------------- the benchmark
def _analyse_once(inp, seed, work) -> tuple[list, dict]:
    """One pass of every stage, timed; returns the stage rows and what the table reports."""
    from granuflow.analysis.bridges import PAIR_DUMP_COLUMNS, bridge_network, pairs_from_dump, pairs_from_state
    from granuflow.analysis.granules import detect
    from granuflow.analysis.gsd import granule_table, seed_mask
    from granuflow.analysis.pipeline import GranuleResult, fine_diameter_mm, load_frame, write_granules

    atoms, pairs, model = inp.atoms, inp.pairs, inp.model
    timer = StageTimer()
    with timer.stage("read atom dump" + (" + pair dump" if pairs else "")):
        state, pair_frame = load_frame(atoms, pairs, 0, DEFAULT_PAIR_KEYWORDS, pair_columns=PAIR_DUMP_COLUMNS)
    with timer.stage("candidate pairs (" + ("pair-dump ids" if pairs else "KD-tree per size class") + ")"):
        i, j, gap = pairs_from_dump(pair_frame, state) if pairs else (*pairs_from_state(state, model), None)
    del pair_frame
    with timer.stage("bridge test + forces"):
        net = bridge_network(state, i, j, model, gap)
    del i, j, gap
    with timer.stage("component granules (zeta 0.6)"):
        comp = detect(net, "component", zeta=0.6, mass=state.mass)
    with timer.stage("Leiden granules (modularity, gamma 1, iterations auto, Morton order)"):
        leiden = detect(net, "leiden", resolution=1.0, seed=seed, positions=state.x, mass=state.mass)
    with timer.stage("granule tables + GSDs (both methods)"):
        seeds, d_f = seed_mask(state), fine_diameter_mm(state)
        results = {p.method: GranuleResult(state, net, p, granule_table(state, p.labels, seeds), d_f,
                                           inp.sieve_series_mm) for p in (comp, leiden)}
        for r in results.values():
            r.gsd(), r.sieve_gsd()
    with timer.stage("write labels/granules/gsd CSV + JSON"):
        for name, res in results.items():
            write_granules(res, work / name, inp, {"method": name})
    facts = {"n": len(state), "n_edges": len(net), "component": comp.n_granules, "leiden": leiden.n_granules,
             "modularity": leiden.info["modularity"], "iterations": leiden.info["n_iterations"]}
    return timer.rows, facts


def run_benchmark(n_particles: int, seed: int = 0, with_pairs: bool = False, workdir=None, out=None,
                  repeat: int = 1) -> str:
    """Time every stage (minimum over ``repeat`` passes, peak memory the maximum) and return
    (and optionally write) a markdown or CSV table."""
    from granuflow.analysis.bridges import pairs_from_state
    from granuflow.analysis.pipeline import frame_input
    from granuflow.physics import BridgeModel

    # the goal is one core: polars (the dump reader's fast path) gets one thread unless told otherwise
    os.environ.setdefault("POLARS_MAX_THREADS", "1")
    own_dir = workdir is None
    work = Path(tempfile.mkdtemp(prefix="granuflow-bench-")) if own_dir else Path(workdir)
    work.mkdir(parents=True, exist_ok=True)
    try:
        box, table = synthetic_packing(n_particles, seed)
        atoms = work / "atoms.dump"
        write_atom_dump(atoms, box, table)
        pairs = None
        if with_pairs:
            from granuflow.io.dump import AtomDumpReader, state_from_frame

            st = state_from_frame(AtomDumpReader(atoms)[0])
            i, j = pairs_from_state(st, BridgeModel.study())
            pairs = work / "pairs.dump"
            write_pair_dump(pairs, box, table, i, j)
            del st, i, j
        del table
        inp = frame_input(atoms, 0, pairs)
        import igraph  # noqa: F401  (imports, ~0.5 s, are not timed)
        try:
            import polars  # noqa: F401  (the dump reader's fast path; one thread, see run_benchmark)
        except ImportError:
            pass

        load_before = _load_average()
        passes = []
        for _ in range(max(1, repeat)):
            rows, facts = _analyse_once(inp, seed, work)
            passes.append(rows)
            gc.collect()
        rows = [(name, min(p[k][1] for p in passes), max(p[k][2] for p in passes))
                for k, (name, _, _) in enumerate(passes[0])]
        text = _format(n_particles, facts, rows, len(passes), load_before, out)
    finally:
        if own_dir:
            shutil.rmtree(work, ignore_errors=True)
    return text


def _format(requested, facts, rows, n_passes, load_before, out) -> str:
    total = sum(r[1] for r in rows)
    peak = max(r[2] for r in rows)
    lines = [f"# granuflow bench network: {facts['n']} particles ({requested} requested), {facts['n_edges']} bridges",
             "",
             f"minimum time over {n_passes} pass(es); load average before: {load_before}, after: "
             f"{_load_average()} (2 cores shared)",
             f"component: {facts['component']} granules; Leiden ({facts['iterations']} iteration(s)): "
             f"{facts['leiden']} granules, Q = {facts['modularity']:.4f}",
             "",
             "| stage | time [s] | peak RSS [MB] |", "|---|---:|---:|"]
    lines += [f"| {name} | {t:.2f} | {m:.0f} |" for name, t, m in rows]
    lines += [f"| **whole analysis** | **{total:.2f}** | **{peak:.0f}** |", ""]
    text = "\n".join(lines)
    if out is not None:
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        if out.suffix == ".csv":
            csv = "stage,time_s,peak_rss_mb\n" + "".join(f"{name},{t:.4f},{m:.1f}\n" for name, t, m in rows)
            out.write_text(csv + f"whole analysis,{total:.4f},{peak:.1f}\n")
        else:
            out.write_text(text)
    return text
