"""``granuflow bench size``: is a network GSD a property of the material or of the box?

Modularity has a resolution limit (Fortunato and Barthelemy 2007): its communities grow with the
network. Every method runs on the synthetic packing of ``bench network`` at several sizes N and
construction seeds (Leiden's seed = the construction seed), through the CLI's calls
(``synthetic_network``, ``pipeline.find_granules``). Per method: d10/d50/d90, d50/d_f, granule
count, largest-granule and period-spanning mass fractions against N, and the slope
d ln d50 / d ln N (least squares over every run; its standard error from the residuals).

``planted_sizes`` asks the same of the planted beds of ``bench planted``: the same construction
with k x k times the clusters in a box k times as wide (same areal density), ARI and d50 per size.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

#: (label, method, detect arguments); CPM's parameter in units of two fines' contact capillary force.
METHODS = (
    ("component zeta 0.6", "component", {"zeta": 0.6}),
    ("modularity gamma 0.5", "leiden", {"resolution": 0.5}),
    ("modularity gamma 1", "leiden", {"resolution": 1.0}),
    ("modularity gamma 1.5", "leiden", {"resolution": 1.5}),
    ("modularity gamma 2", "leiden", {"resolution": 2.0}),
    ("CPM 1 (default)", "leiden", {"resolution": 1.0, "objective": "cpm"}),
    ("CPM 0.01", "leiden", {"resolution": 0.01, "objective": "cpm"}),
)
COLUMNS = ("method", "requested", "particles", "bridges", "seed", "d10_mm", "d50_mm", "d90_mm", "d50_over_df",
           "granules", "multi_granules", "largest_fraction", "spanning_fraction", "wall_s")


def measure(sizes, seeds, methods=METHODS, iterations="auto") -> list[dict]:
    """One row (COLUMNS) per method, size and seed."""
    from granuflow.analysis.pipeline import find_granules
    from granuflow.bench.network import synthetic_network

    rows = []
    for n in sizes:
        for s in seeds:
            state, net, inp = synthetic_network(int(n), int(s))
            for label, method, args in methods:
                extra = {"seed": s, "n_iterations": iterations} if method == "leiden" else {}
                t0 = time.perf_counter()
                res = find_granules(state, net, method, inp, **args, **extra)
                q, t = res.summary(), res.table
                wall = time.perf_counter() - t0
                rows.append({"method": label, "requested": int(n), "particles": len(state), "bridges": len(net),
                             "seed": int(s), **{k: q["gsd"][k] for k in ("d10_mm", "d50_mm", "d90_mm")},
                             "d50_over_df": q["gsd"]["d50_mm"] / res.fine_diameter_mm,
                             "granules": q["n_granules"], "multi_granules": int(np.sum(t.n_particles > 1)),
                             "largest_fraction": q["largest_granule_mass_fraction"],
                             "spanning_fraction": float(t.mass[t.spans_period].sum() / t.mass.sum()),
                             "wall_s": wall})
    return rows


def slope(n, d50) -> tuple[float, float]:
    """d ln d50 / d ln N by least squares over the runs, and its standard error (nan with < 3 runs)."""
    x, y = np.log(np.asarray(n, float)), np.log(np.asarray(d50, float))
    if len(np.unique(x)) < 2:
        return float("nan"), float("nan")
    b, a = np.polyfit(x, y, 1)
    sxx = np.sum((x - x.mean()) ** 2)
    se = np.sqrt(np.sum((y - a - b * x) ** 2) / (len(x) - 2) / sxx) if len(x) > 2 else float("nan")
    return float(b), float(se)


def verdict(b: float, se: float) -> str:
    """Size-independent if the slope is within 2 standard errors of 0."""
    if not np.isfinite(b) or not np.isfinite(se):
        return "undetermined (no scatter estimate: give more sizes or seeds)"
    if abs(b) <= 2 * se:
        return f"size-independent within scatter (slope {b:+.3f} ± {se:.3f})"
    return f"{'grows' if b > 0 else 'shrinks'} with N (slope {b:+.3f} ± {se:.3f})"


def _mean_sd(v, fmt=".3g") -> str:
    v = np.asarray(v, float)
    return f"{v.mean():{fmt}} ± {v.std(ddof=1):{'.0f' if fmt == '.0f' else '.2g'}}" if len(v) > 1 else f"{v.mean():{fmt}}"


def format_tables(rows) -> str:
    lines = []
    for label in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == label]
        b, se = slope([r["particles"] for r in mine], [r["d50_mm"] for r in mine])
        lines += [f"### {label}", "",
                  "| N requested | particles | seeds | d10 [mm] | d50 [mm] | d90 [mm] | d50/d_f | granules | "
                  "multi-particle granules | largest mass fraction | spanning mass fraction | wall [s] |",
                  "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for n in dict.fromkeys(r["requested"] for r in mine):
            g = [r for r in mine if r["requested"] == n]
            cell = {k: _mean_sd([r[k] for r in g], ".0f" if "granules" in k else ".3g") for k in COLUMNS[5:]}
            lines.append(f"| {n:.0e} | {np.mean([r['particles'] for r in g]):.0f} | {len(g)} | {cell['d10_mm']} | "
                         f"{cell['d50_mm']} | {cell['d90_mm']} | {cell['d50_over_df']} | {cell['granules']} | "
                         f"{cell['multi_granules']} | {cell['largest_fraction']} | {cell['spanning_fraction']} | "
                         f"{np.mean([r['wall_s'] for r in g]):.2f} |")
        b90, se90 = slope([r["particles"] for r in mine], [r["d90_mm"] for r in mine])
        lines += ["", f"d ln d50 / d ln N = {b:.3f} ± {se:.3f}: **{verdict(b, se)}**; "
                  f"d ln d90 / d ln N = {b90:.3f} ± {se90:.3f}", ""]
    return "\n".join(lines)


def write_csv(rows, path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(",".join(COLUMNS) + "\n" + "".join(
        ",".join(f"{r[k]:.6g}" if isinstance(r[k], float) else str(r[k]) for k in COLUMNS) + "\n" for r in rows))


def run_benchmark(sizes=(10_000, 30_000, 100_000, 300_000), seeds=(0, 1, 2), methods=METHODS, iterations="auto",
                  out=None, csv=None) -> str:
    """The tables (markdown; also written to ``out``, every run to ``csv``)."""
    t0 = time.perf_counter()
    rows = measure(sizes, seeds, methods, iterations)
    text = (f"# granuflow bench size: synthetic packing, N {', '.join(f'{n:g}' for n in sizes)}; construction "
            f"seeds {', '.join(str(s) for s in seeds)} (Leiden seed = construction seed); Leiden iterations "
            f"{iterations}\n\nmean ± sd over seeds; slope by least squares over every run (actual particle "
            f"counts); total {time.perf_counter() - t0:.0f} s\n\n" + format_tables(rows))
    if out is not None:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(text)
    if csv is not None:
        write_csv(rows, csv)
    return text


# ---------------------------------------------------------------- planted beds
def scaled(spec, k: int):
    """The same bed, k x k times the clusters in a box k times as wide (same clusters per area)."""
    if k == 1:
        return spec
    return dataclasses.replace(spec, name=f"{spec.name}-x{k * k}", n_clusters=spec.n_clusters * k * k,
                               box_side=spec.box_side * k)


def _split(methods):
    zetas = tuple(a["zeta"] for _, m, a in methods if m == "component")
    gammas = tuple(a["resolution"] for _, m, a in methods if m == "leiden" and a.get("objective") != "cpm")
    cpm = tuple(a["resolution"] for _, m, a in methods if a.get("objective") == "cpm")
    return zetas, gammas, cpm


def planted_sizes(beds=("seeds-0.30", "all-0.12"), scales=(1, 2), workdir=None, methods=METHODS, n_seeds=3,
                  out=None) -> str:
    """ARI and d50 of every method on planted beds of k x k the area (built with LIGGGHTS unless
    ``workdir``/<name> already holds pairs.dump); per bed kind a table, d50 slope over every run."""
    from granuflow.analysis.gsd import continuous_gsd, granule_table, seed_mask
    from granuflow.bench.planted import STANDARD_BEDS, build_bed, load_bed, score_bed

    root = Path(workdir) if workdir is not None else Path("planted-size")
    zetas, gammas, cpm = _split(methods)
    names = {(m, "" if m == "component" else a.get("objective", "modularity"), a.get("zeta", a.get("resolution"))): label
             for label, m, a in methods}
    lines = ["# granuflow bench size --planted: planted beds at k x k the area", "",
             f"ARI against the planted granules (mean ± sd over Leiden seeds 0..{n_seeds - 1}), (multi-particle "
             "granules found), d50 [mm] (mean ± sd over seeds); edge weight bridge. Slope d ln d50 / d ln N by least "
             "squares over every run.", ""]
    for name in beds:
        beds_facts, runs = [], {}
        for k in scales:
            spec = scaled(STANDARD_BEDS[name], k)
            directory = root / spec.name
            t0, built = time.perf_counter(), "reused"
            if not (directory / "pairs.dump").exists():
                build_bed(spec, directory)
                built = f"{time.perf_counter() - t0:.0f} s"
            state, pairs, truth, net = load_bed(directory)
            seeds = seed_mask(state)

            def d50(labels):
                t = granule_table(state, labels, seeds)
                return continuous_gsd(t.size * 1e3, t.mass).quantile(0.5)

            beds_facts.append(f"{spec.name}: {len(state)} particles, {len(net)} bridges, {spec.n_clusters} planted "
                              f"granules (truth d50 {d50(truth):.3g} mm), box {spec.box_side * 1e3:g} mm, build {built}")
            for row in score_bed(state, pairs, truth, net, weights=("bridge",), zetas=zetas, gammas=gammas, cpm=cpm,
                                 n_seeds=n_seeds, keep_labels=True):
                label = names[(row["method"], row["objective"], row["param"])]
                runs.setdefault(label, []).append((len(state), row, [d50(lab) for lab in row["labels"]]))
        lines += [f"### {name}", "", *[f"- {f}" for f in beds_facts], "",
                  "| method | " + " | ".join(f"ARI x{k * k}" for k in scales) + " | "
                  + " | ".join(f"d50 x{k * k} [mm]" for k in scales) + " | d50 slope |",
                  "|---|" + "---:|" * (2 * len(scales) + 1)]
        for label, per in runs.items():
            b, se = slope([n for n, _, d in per for _ in d], [v for _, _, d in per for v in d])
            lines.append(f"| {label} | " + " | ".join(f"{r['ari']:.3f} ± {r['ari_sd']:.3f} ({r['granules']:.0f})"
                                                      for _, r, _ in per)
                         + " | " + " | ".join(_mean_sd(d) for _, _, d in per) + f" | {b:+.3f} ± {se:.3f} |")
        lines.append("")
    text = "\n".join(lines)
    if out is not None:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(text)
    return text
