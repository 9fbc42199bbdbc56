"""``granuflow bench leiden``: Leiden run time against GSD error, per iteration count.

Every iteration count runs with the same seeds on one bridge network (a dump, or the synthetic
packing of ``bench network``). The reference is the last count given (``-1``: until stable).
Error of a count = mean KS / W1(log) distance between its GSDs and the reference's, over pairs
of different seeds; the reference's own seed-to-seed distance is the noise floor: below it, more
iterations buy nothing a GSD can show. Timed: the Leiden call with Morton renumbering.
"""

from __future__ import annotations

import itertools
import time
from pathlib import Path

import numpy as np

from granuflow.analysis.granules import leiden_granules, nmi, resolve_iterations
from granuflow.analysis.gsd import continuous_gsd, distances, granule_table, seed_mask
from granuflow.analysis.pipeline import frame_input, load_network


def _network(atoms, pairs, particles, seed):
    if atoms is not None:
        return (*load_network(frame_input(atoms, None, pairs)), str(atoms))
    from granuflow.bench.network import synthetic_network

    state, net, _ = synthetic_network(particles, seed)
    return state, net, f"synthetic packing, seed {seed}"


def _mean_distance(runs_a, runs_b):
    """Mean GSD distances and NMI over pairs of different seeds (each pair once within one list)."""
    pairs = (itertools.combinations(range(len(runs_a)), 2) if runs_a is runs_b
             else ((a, b) for a in range(len(runs_a)) for b in range(len(runs_b)) if a != b))
    d = [(distances(runs_a[a]["gsd"], runs_b[b]["gsd"]), nmi(runs_a[a]["labels"], runs_b[b]["labels"]))
         for a, b in pairs]
    if not d:
        return {"ks": float("nan"), "w1_log": float("nan"), "nmi": float("nan")}
    return {"ks": float(np.mean([x["ks"] for x, _ in d])), "w1_log": float(np.mean([x["w1_log"] for x, _ in d])),
            "nmi": float(np.mean([n for _, n in d]))}


def run_benchmark(iterations=(1, 2, -1), n_seeds: int = 4, resolution: float = 1.0, atoms=None, pairs=None,
                  particles: int = 100_000, seed: int = 0, out=None) -> str:
    """The table (markdown, also written to ``out`` if given)."""
    if n_seeds < 2:
        raise ValueError("n_seeds must be >= 2: the noise floor is a seed-to-seed distance")
    for it in iterations:
        resolve_iterations(it, 0)  # refuse a bad count before the network is built
    state, net, source = _network(atoms, pairs, particles, seed)
    seeds = seed_mask(state)
    runs: dict[int, list[dict]] = {}
    for it in iterations:
        runs[it] = []
        for s in range(seed, seed + n_seeds):
            t0 = time.perf_counter()
            part = leiden_granules(net, resolution, s, n_iterations=it, positions=state.x, mass=state.mass)
            wall = time.perf_counter() - t0
            table = granule_table(state, part.labels, seeds)
            runs[it].append({"wall": wall, "q": part.info["modularity"], "labels": part.labels,
                             "gsd": continuous_gsd(table.size * 1e3, table.mass)})
    ref = iterations[-1]
    rows = []
    for it in iterations:
        r = runs[it]
        noise = _mean_distance(r, r)
        err = noise if it == ref else _mean_distance(r, runs[ref])
        rows.append((it, np.median([x["wall"] for x in r]), np.mean([x["q"] for x in r]), np.std([x["q"] for x in r]),
                     np.mean([x["gsd"].quantile(0.5) for x in r]), np.std([x["gsd"].quantile(0.5) for x in r]),
                     err, noise))
    lines = [f"# granuflow bench leiden: {source}", "",
             f"{len(state)} particles, {len(net)} bridges; modularity, gamma {resolution:g}; seeds "
             f"{seed}..{seed + n_seeds - 1}; reference: iterations {ref}{' (until stable)' if ref < 0 else ''}.",
             "Error: mean distance of the GSD to the reference's GSDs of other seeds; noise: mean seed-to-seed "
             "distance at the same iteration count.", "",
             "| iterations | Leiden time [s] (median) | Q (mean ± sd) | d50 [mm] (mean ± sd) | KS vs ref | "
             "W1(log) vs ref | NMI vs ref | KS seed-to-seed | W1(log) seed-to-seed | NMI seed-to-seed |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for it, wall, q, qs, d50, d50s, err, noise in rows:
        lines.append(f"| {it} | {wall:.2f} | {q:.5f} ± {qs:.5f} | {d50:.3g} ± {d50s:.2g} | {err['ks']:.4f} | "
                     f"{err['w1_log']:.4f} | {err['nmi']:.3f} | {noise['ks']:.4f} | {noise['w1_log']:.4f} | "
                     f"{noise['nmi']:.3f} |")
    text = "\n".join(lines) + "\n"
    if out is not None:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(text)
    return text
