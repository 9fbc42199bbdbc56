"""Shaking-mode benchmark: moving meshes vs static stack + inertial force, on one granulated state.

For each mode and each seed (at least two; the seed moves the bed to a different x,y
offset in the periodic cell, i.e. where it lands on the wires), render + run the sieve
scene and take its wall time and GSD. Then:
- mode difference: KS and W1 (log size) between the two modes' GSDs at the same seed;
- scatter: KS and W1 between every pair of seeds within one mode.
The fast mode may be the default only if, for both metrics, the mean mode difference is
within the mean seed scatter (the modes then differ no more than two runs of one mode).
Runs are sequential; the timing is only meaningful when
nothing else runs on the machine (the table records the load average beside it).
"""

from __future__ import annotations

import copy
import json
import os
from pathlib import Path

import numpy

from granuflow import config
from granuflow.analysis import sieve as sieving
from granuflow.analysis.gsd import distances
from granuflow.engine.runner import run
from granuflow.errors import ConfigError
from granuflow.scenes.render import Point, render

MODES = ("inertial_force", "moving_mesh")


def run_benchmark(config_path: Path, source: Path, workdir: Path, *, fill: float, liquid: float,
                  seeds=(1, 2), time_limit: float | None = None, np: int | None = None) -> dict:
    if len(seeds) < 2 or len(set(seeds)) != len(seeds):
        raise ConfigError(f"bench sieve needs at least two distinct seeds for the scatter, got {list(seeds)}")
    study = config.load(config_path)
    workdir = Path(workdir)
    runs = {}
    for mode in MODES:
        for seed in seeds:
            raw = copy.deepcopy(study.cfg)
            raw["seed"] = seed
            raw["sieve"]["shaking"] = mode
            if time_limit is not None:
                raw["sieve"]["time_limit"] = time_limit
            s = config.Study(config.validate(raw), path=config_path)
            out = workdir / f"{mode}.seed{seed}"
            render(s, "sieve", Point(fill, liquid), out, source=source, force=True)
            load = os.getloadavg()[0]
            record = run(out, np=np, force=True)
            runs[(mode, seed)] = _entry(out, record, load)
    return summarize(runs, seeds)


def _entry(out: Path, record, load: float | None = None) -> dict:
    result = sieving.analyse(out)
    return {"engine_s": record.wall_seconds, "load_before": load, "end": result.end_reason,
            "t_end": result.end_time, "gsd": result.gsd(), "steps": record.steps, "dir": str(out)}


def summarize(runs: dict, seeds) -> dict:
    diffs = {f"modes@seed{s}": distances(runs[(MODES[0], s)]["gsd"], runs[(MODES[1], s)]["gsd"]) for s in seeds}
    scatter = {f"seeds{a},{b}@{m}": distances(runs[(m, a)]["gsd"], runs[(m, b)]["gsd"])
               for m in MODES for i, a in enumerate(seeds) for b in seeds[i + 1:]}
    mean = lambda table, k: float(numpy.mean([d[k] for d in table.values()]))  # noqa: E731
    summary = {k: {"mode_difference_mean": mean(diffs, k), "seed_scatter_mean": mean(scatter, k)}
               for k in ("ks", "w1_log")}
    within = all(v["mode_difference_mean"] <= v["seed_scatter_mean"] for v in summary.values())
    speedup = (sum(runs[(MODES[1], s)]["engine_s"] for s in seeds)
               / sum(runs[(MODES[0], s)]["engine_s"] for s in seeds))
    return {"runs": runs, "mode_difference": diffs, "seed_scatter": scatter, "summary": summary,
            "speedup": speedup, "fast_mode_within_scatter": within, "default": MODES[0] if within else MODES[1]}


def table_markdown(res: dict) -> str:
    lines = ["| mode | seed | engine wall [s] | steps | ended by | t_end [s] | load avg before |",
             "|---|---|---|---|---|---|---|"]
    for (mode, seed), r in res["runs"].items():
        load = f"{r['load_before']:.2f}" if r["load_before"] is not None else "-"
        lines.append(f"| {mode} | {seed} | {r['engine_s']:.1f} | {r['steps']} | {r['end']} | {r['t_end']:.3g} | "
                     f"{load} |")
    lines += ["", "| comparison | KS | W1 (ln size) |", "|---|---|---|"]
    for name, d in {**res["mode_difference"], **res["seed_scatter"]}.items():
        lines.append(f"| {name} | {d['ks']:.4f} | {d['w1_log']:.4f} |")
    sm = res["summary"]
    lines.append(f"| mean mode difference | {sm['ks']['mode_difference_mean']:.4f} | "
                 f"{sm['w1_log']['mode_difference_mean']:.4f} |")
    lines.append(f"| mean seed scatter | {sm['ks']['seed_scatter_mean']:.4f} | "
                 f"{sm['w1_log']['seed_scatter_mean']:.4f} |")
    lines += ["", f"moving_mesh / inertial_force engine time: {res['speedup']:.2f}x; "
              f"mode difference within seed scatter: {res['fast_mode_within_scatter']} -> default `{res['default']}`"]
    return "\n".join(lines) + "\n"


def write(res: dict, out: Path) -> Path:
    """Markdown table at `out`, and the same numbers as JSON beside it (out.with_suffix('.json'))."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(table_markdown(res))
    plain = {
        "runs": [{"mode": m, "seed": s, **{k: v for k, v in r.items() if k != "gsd"},
                  "gsd": {"size_mm": r["gsd"].size_mm.tolist(), "cum": r["gsd"].cum_mass_fraction.tolist()}}
                 for (m, s), r in res["runs"].items()],
        **{k: v for k, v in res.items() if k != "runs"},
    }
    out.with_suffix(".json").write_text(json.dumps(plain, indent=2) + "\n")
    return out
