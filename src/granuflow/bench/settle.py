"""Settle benchmark (embedded backend): cost and sensitivity of the coupled settling run.

On one granulated state, render + run the `settle` scene (backend liggghts) for
- the config's settings at several bed x offsets (fractions of a cell: where the bed sits on the
  fluid grid), the **run-to-run scatter** (the DEM and the fluid are deterministic; the offset is
  the only arbitrary choice of a run);
- each grid cell size, each coupling interval K and each drag law, one at a time, at offset 0.
Per run: engine wall time per simulated second, the measurement time and the settling GSD
(granuflow.analysis.settle); per variant: KS and W1 (ln size) of its GSD against the offset-0
run of the config's settings, to compare with the scatter (mean pairwise KS / W1 of the offsets).
Runs are sequential on one core; the wall times mean something only on an idle machine (the
table records the load average before each run).
"""

from __future__ import annotations

import copy
import functools
import json
import os
from pathlib import Path

import numpy

from granuflow import config
from granuflow.analysis import settle as settling
from granuflow.analysis.gsd import distances
from granuflow.engine.runner import run
from granuflow.errors import ConfigError
from granuflow.rundir import Point
from granuflow.scenes import registry, settle_liggghts
from granuflow.scenes.deck import DeckWriter
from granuflow.scenes.render import write_run


def render_variant(study, point: Point, source: Path, out: Path, x_offset: float = 0.0) -> Path:
    """render(study, "settle", ...) with the bed shifted by `x_offset` [m] along the periodic x."""
    spec = registry.get("settle", "liggghts")
    src = spec.source(Path(source))
    deck = DeckWriter(Path(out))
    try:
        prepare = functools.partial(settle_liggghts.prepare, x_offset=x_offset)
        plan = prepare(study.restrict(spec.reads), point, src, deck)
        return write_run(study, spec, point, plan, deck, src, force=True)
    except BaseException:
        deck.discard()
        raise


def _study(base: config.Study, path, end_time=None, **settle) -> config.Study:
    raw = copy.deepcopy(base.cfg)
    raw["settle"].update(settle)
    if end_time is not None:
        raw["settle"]["end_time"] = end_time
    return config.Study(config.validate(raw), path=path)


def _entry(out: Path, record, load) -> dict:
    res = settling.analyse(out)
    return {"wall_s": record.wall_seconds, "sim_s": record.end_time, "wall_per_sim_s": record.wall_seconds / record.end_time,
            "end": record.end_reason, "t_measured": res.frame.time, "reason": res.reason, "n_granules": len(res.frame.granules.table),
            "speed_ratio": settling.speed_ratio(res), "gsd": res.gsd(), "load_before": load, "dir": str(out),
            "cells": res.record["grid_cells"]}


def run_benchmark(config_path: Path, source: Path, workdir: Path, *, fill: float, liquid: float, cells=(0.75e-3, 1.5e-3, 3e-3),
                  intervals=(25, 50, 100), laws=("DiFeliceDrag", "SchillerNaumannDrag"), offsets=(0.0, 0.37, 0.71),
                  end_time: float | None = None) -> dict:
    if len(offsets) < 2 or len(set(offsets)) != len(offsets):
        raise ConfigError(f"bench settle needs at least two distinct offsets for the scatter, got {list(offsets)}")
    base = config.load(config_path)
    cfg = base["settle"]
    point = Point(fill, liquid)
    workdir = Path(workdir)
    runs: dict[tuple[str, str], dict] = {}

    def one(group: str, label: str, study, x_offset=0.0):
        out = workdir / f"{group}.{label}"
        render_variant(study, point, source, out, x_offset)
        load = os.getloadavg()[0]
        runs[(group, label)] = _entry(out, run(out, force=True), load)

    default = _study(base, config_path, end_time)
    for frac in offsets:
        one("offset", f"{frac:g}", default, frac * cfg["fluid_cell_size"])
    for c in cells:
        if c != cfg["fluid_cell_size"]:
            one("cell", f"{c:g}", _study(base, config_path, end_time, fluid_cell_size=c))
    for k in intervals:
        if k != cfg["coupling_interval"]:
            one("K", f"{k}", _study(base, config_path, end_time, coupling_interval=k))
    for law in laws:
        if law != cfg["drag_model"]:
            one("law", law, _study(base, config_path, end_time, drag_model=law))
    ref = runs[("offset", f"{offsets[0]:g}")]
    change = {f"{g}={lab}": distances(r["gsd"], ref["gsd"]) for (g, lab), r in runs.items() if g != "offset"}
    labels = [f"{f:g}" for f in offsets]
    scatter = {f"offsets {a},{b}": distances(runs[("offset", a)]["gsd"], runs[("offset", b)]["gsd"])
               for i, a in enumerate(labels) for b in labels[i + 1:]}
    mean = {k: float(numpy.mean([d[k] for d in scatter.values()])) for k in ("ks", "w1_log")}
    return {"runs": runs, "change": change, "scatter": scatter, "scatter_mean": mean,
            "defaults": {"fluid_cell_size": cfg["fluid_cell_size"], "coupling_interval": cfg["coupling_interval"],
                         "drag_model": cfg["drag_model"]}, "end_time": end_time}


def table_markdown(res: dict) -> str:
    d = res["defaults"]
    lines = [f"Defaults: cell {d['fluid_cell_size']:g} m, K = {d['coupling_interval']}, {d['drag_model']}; measured on a "
             "shared host (2 cores, other jobs running): wall times are indicative only.", "",
             "| variant | grid | wall [s] | simulated [s] | wall / simulated s | ended by | measured at [s] | granules "
             "| granule/singlet speed | load avg |", "|---|---|---|---|---|---|---|---|---|---|"]
    for (g, lab), r in res["runs"].items():
        lines.append(f"| {g}={lab} | {r['cells'][0]}x{r['cells'][1]} | {r['wall_s']:.1f} | {r['sim_s']:.3g} | "
                     f"{r['wall_per_sim_s']:.1f} | {r['end']} | {r['t_measured']:.3g} | {r['n_granules']} | "
                     f"{r['speed_ratio']:.3f} | {r['load_before']:.2f} |")
    lines += ["", "| GSD change vs the offset-0 default run | KS | W1 (ln size) |", "|---|---|---|"]
    for name, v in {**res["change"], **res["scatter"]}.items():
        lines.append(f"| {name} | {v['ks']:.4f} | {v['w1_log']:.4f} |")
    m = res["scatter_mean"]
    lines.append(f"| mean run-to-run scatter (offsets) | {m['ks']:.4f} | {m['w1_log']:.4f} |")
    return "\n".join(lines) + "\n"


def write(res: dict, out: Path) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(table_markdown(res))
    plain = {"runs": [{"variant": f"{g}={lab}", **{k: v for k, v in r.items() if k != "gsd"},
                       "gsd": {"size_mm": r["gsd"].size_mm.tolist(), "cum": r["gsd"].cum_mass_fraction.tolist()}}
                      for (g, lab), r in res["runs"].items()],
             **{k: v for k, v in res.items() if k != "runs"}}
    out.with_suffix(".json").write_text(json.dumps(plain, indent=2, default=float) + "\n")
    return out
