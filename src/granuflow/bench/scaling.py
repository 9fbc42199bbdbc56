"""``granuflow bench scaling``: particle-steps per second of the granulate deck against particle count
and MPI ranks, and from them the study's projected cost.

Each fill level's bed is filled once, then granulated for a fixed number of steps at each rank count.
The rate is LIGGGHTS's own loop time of the rotation run (``Loop time of T on P procs for S steps
with N atoms``), so set-up, mesh reading and final dumps are not in it. The model fitted to the rows::

    rate(N, np) = r1 * N^a * e(np)        e(1) = 1; e(np) = the measured rate(np) / (np rate(1))

and the study's cost is sum over its points of particles x steps / rate (engine.resources uses the
same form with conservative constants; README "HPC (SLURM)").
"""

from __future__ import annotations

import copy
import os
from pathlib import Path

import numpy as np

from granuflow import config
from granuflow.engine.runner import run
from granuflow.errors import EngineError
from granuflow.io.loop_log import main_loop
from granuflow.io.tables import write_csv
from granuflow.scenes.render import Point, render

def _study_for_steps(study: config.Study, steps: int) -> config.Study:
    cfg = copy.deepcopy(study.cfg)
    cfg["drum"]["revolutions"] = steps * cfg["simulation"]["timestep"] * cfg["drum"]["rpm"] / 60.0
    return config.Study(cfg, study.path)


def run_benchmark(config_path: Path, fills, nps, steps: int, workdir: Path, out: Path | None,
                  liquid: float | None = None) -> dict:
    base = config.load(config_path)
    liquid = base["sweep"]["liquid_contents"][0] if liquid is None else liquid
    study = _study_for_steps(base, steps)
    workdir = Path(workdir)
    rows = []
    for fill in fills:
        fill_dir = workdir / f"fill_f{fill:g}"
        render(base, "fill", Point(fill), fill_dir)  # an identical deck is kept: a finished fill is reused
        run(fill_dir, np=max(nps))
        for np_ in nps:
            deck = workdir / f"granulate_f{fill:g}_np{np_}"
            render(study, "granulate", Point(fill, liquid), deck, source=fill_dir, force=True)
            record = run(deck, np=np_, force=True)
            seconds, procs, n_steps, atoms = main_loop((deck / "log.liggghts").read_text())
            rows.append({"fill": fill, "particles": atoms, "np": procs, "steps": n_steps, "loop_s": seconds,
                         "rate": atoms * n_steps / seconds, "wall_s": record.wall_seconds,
                         "load": os.getloadavg()[0]})
    model = fit(rows)
    result = {"rows": rows, "model": model, "steps": steps, "liquid": liquid,
              "projection": projection(base, model) if model else None}
    if out:
        _write(result, Path(out))
    return result


def fit(rows: list[dict]) -> dict | None:
    """r1 and a from the one-rank rows (least squares in log-log), e(np) as the mean over fills."""
    one = [r for r in rows if r["np"] == 1]
    if not one:
        return None
    n = np.array([r["particles"] for r in one], float)
    rate = np.array([r["rate"] for r in one], float)
    if len(one) > 1 and np.ptp(np.log(n)) > 0:
        a, log_r1 = np.polyfit(np.log(n), np.log(rate), 1)
    else:
        a, log_r1 = 0.0, float(np.log(rate.mean()))
    by_fill = {r["fill"]: r["rate"] for r in one}
    eff = {}
    for np_ in sorted({r["np"] for r in rows}):
        ratios = [r["rate"] / (np_ * by_fill[r["fill"]]) for r in rows if r["np"] == np_ and r["fill"] in by_fill]
        eff[np_] = float(np.mean(ratios))
    return {"r1": float(np.exp(log_r1)), "a": float(a), "efficiency": eff}


def rate(model: dict, particles: float, np_: int) -> float:
    e = model["efficiency"].get(np_)
    if e is None:
        raise EngineError(f"no measured efficiency for {np_} ranks (measured: {sorted(model['efficiency'])})")
    return model["r1"] * particles ** model["a"] * np_ * e


def projection(study: config.Study, model: dict) -> dict:
    """Granulation of every sweep point at the study's revolutions, per measured rank count."""
    steps = study.granulate_steps()
    out = {}
    for np_ in model["efficiency"]:
        counts = {f"{f:g}": study.counts(f).fines + study.counts(f).seeds for f in study["sweep"]["fill_levels"]}
        per_fill = {f: n * steps / rate(model, n, np_) / 3600.0 for f, n in counts.items()}
        n_liquid = len(study["sweep"]["liquid_contents"])
        out[np_] = {"hours_per_point": per_fill, "total_hours": n_liquid * sum(per_fill.values()),
                    "core_hours": np_ * n_liquid * sum(per_fill.values())}
    return out


def table_markdown(result: dict) -> str:
    lines = [f"granulate deck, {result['steps']} steps per run (rate from LIGGGHTS's loop time)", "",
             "| fill | particles | ranks | steps | loop [s] | particle-steps/s | per rank | load |",
             "|---|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        lines.append(f"| {r['fill']:g} | {r['particles']} | {r['np']} | {r['steps']} | {r['loop_s']:.2f} | "
                     f"{r['rate']:.3g} | {r['rate'] / r['np']:.3g} | {r['load']:.2f} |")
    m = result["model"]
    if m:
        eff = ", ".join(f"e({k}) = {v:.2f}" for k, v in m["efficiency"].items())
        lines += ["", f"Model: rate = {m['r1']:.3g} x N^{m['a']:.3f} x np x e(np); {eff}"]
    for np_, p in (result["projection"] or {}).items():
        per = ", ".join(f"f {f}: {h:.2f} h" for f, h in p["hours_per_point"].items())
        lines.append(f"- study granulation at np {np_}: {per} per point; all points {p['total_hours']:.1f} h, "
                     f"{p['core_hours']:.1f} core-hours")
    return "\n".join(lines) + "\n"


def _write(result: dict, out: Path) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix == ".csv":
        keys = ("fill", "particles", "np", "steps", "loop_s", "rate", "wall_s", "load")
        write_csv(out, {k: np.array([r[k] for r in result["rows"]]) for k in keys})
    else:
        out.write_text(table_markdown(result))
