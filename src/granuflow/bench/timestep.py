"""``granuflow bench timestep``: granulation run time against error, and where it becomes unstable.

One fill (at the config's timestep) is granulated again at timesteps dt = k T_R for each
fraction k of the fines' Rayleigh time T_R, over the same simulated time. Each run is timed
and its final state analysed (Leiden, gamma 1, and bridge count); the smallest k is the
reference. The same reference deck run once more on a different MPI decomposition gives the
run-to-run scatter of a chaotic granular flow: differences below it are not errors.
Instability is what the runner detects (lost atoms, NaN, speeds beyond the scene's, dangerous
neighbour builds); LIGGGHTS's own timestep check is relaxed so that the physics shows.
"""

from __future__ import annotations

import copy
import time
from pathlib import Path

import numpy as np

from granuflow import config
from granuflow.analysis.gsd import distances
from granuflow.analysis.pipeline import analyse, frame_input
from granuflow.engine.runner import run
from granuflow.errors import EngineError
from granuflow.io.tables import write_csv
from granuflow.scenes.render import Point, render


def _variant(study: config.Study, fraction: float) -> config.Study:
    cfg = copy.deepcopy(study.cfg)
    cfg["simulation"]["timestep"] = fraction * study.rayleigh_time()
    # a stress test: let the physics fail, not LIGGGHTS's timestep check
    cfg["simulation"]["max_rayleigh_fraction"] = cfg["simulation"]["max_hertz_fraction"] = 10.0
    return config.Study(cfg, study.path)


def _measure(study, deck: Path, np: int, reference=None) -> dict:
    t0 = time.perf_counter()
    try:
        record = run(deck, np=np, force=True)
    except EngineError as exc:
        lines = str(exc).splitlines()
        why = lines[-1].strip().removeprefix("log: ") if len(lines) > 1 else lines[0].split(" failed: ")[-1]
        return {"status": "unstable", "wall_s": time.perf_counter() - t0, "why": why}
    res = analyse(frame_input(deck, "final"), method="leiden", resolution=1.0, seed=study["seed"])
    out = {"status": "ok", "wall_s": record.wall_seconds, "steps": record.steps, "bridges": len(res.network),
           "d50_mm": res.gsd().quantile(0.5), "gsd": res.sieve_gsd()}
    if reference is not None:
        d = distances(out["gsd"], reference["gsd"], res.sieve_series_mm)
        out.update(ks=d["ks"], w1_log=d["w1_log"], bridges_rel=out["bridges"] / reference["bridges"] - 1)
    return out


def run_benchmark(config_path: Path, fill: float, liquid: float, fractions, workdir: Path, out: Path | None,
                  np: int = 1) -> str:
    study = config.load(config_path)
    workdir = Path(workdir)
    fill_dir = workdir / "fill"
    render(study, "fill", Point(fill), fill_dir, force=True)
    run(fill_dir, np=np)
    fractions = sorted(fractions)
    rows, reference = [], None
    for k in fractions:
        variant = _variant(study, k)
        deck = workdir / f"granulate_k{k:g}"
        render(variant, "granulate", Point(fill, liquid), deck, source=fill_dir, force=True)
        m = _measure(variant, deck, np, reference)
        reference = reference or (m if m["status"] == "ok" else None)
        rows.append((f"{k:g}", f"{variant['simulation']['timestep']:.3g}", np, m))
        if k == fractions[0] and m["status"] == "ok":
            # same deck, another decomposition: the scatter that is not an error
            other = 2 if np == 1 else 1
            rows.append((f"{k:g} (np {other})", f"{variant['simulation']['timestep']:.3g}", other,
                         _measure(variant, deck, other, reference)))
    return _table(study, fill, liquid, rows, out)


def _table(study, fill, liquid, rows, out) -> str:
    cols = ["dt / T_R", "dt [s]", "ranks", "status", "wall [s]", "bridges", "d50 [mm]", "KS vs ref", "W1(log) vs ref",
            "bridges vs ref"]
    fmt = lambda v, f: ("" if v is None else f.format(v))  # noqa: E731
    lines = [f"granulation of f = {fill:g}, L = {liquid:g} ({study['drum']['revolutions']} rev at "
             f"{study['drum']['rpm']} rpm; T_R = {study.rayleigh_time():.3g} s)", "",
             "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    csv_cols = {c: [] for c in ("fraction", "dt", "ranks", "status", "wall_s", "bridges", "d50_mm", "ks", "w1_log",
                                "bridges_rel", "why")}
    for k, dt, ranks, m in rows:
        cells = [k, dt, str(ranks), m["status"] if m["status"] == "ok" else f"unstable: {m['why']}",
                 fmt(m.get("wall_s"), "{:.1f}"), fmt(m.get("bridges"), "{:d}"), fmt(m.get("d50_mm"), "{:.3g}"),
                 fmt(m.get("ks"), "{:.3f}"), fmt(m.get("w1_log"), "{:.3f}"), fmt(m.get("bridges_rel"), "{:+.1%}")]
        lines.append("| " + " | ".join(cells) + " |")
        for key, val in zip(csv_cols, (k, dt, ranks, m["status"], m.get("wall_s"), m.get("bridges"), m.get("d50_mm"),
                                       m.get("ks"), m.get("w1_log"), m.get("bridges_rel"), m.get("why", "-"))):
            csv_cols[key].append(np.nan if val is None else val)
    text = "\n".join(lines) + "\n"
    if out:
        out = Path(out)
        if out.suffix == ".csv":
            write_csv(out, {k: np.array(v) for k, v in csv_cols.items()})
        else:
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(text)
    return text
