"""Scene `settle`, backend liggghts (the default): render + run on the smoke granulate state (real
LIGGGHTS through the coupled driver, seconds), the bad-input errors at render, resume, and issue
10's test: two clumps joined by k bridges separate iff the drag difference exceeds what k hold."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from granuflow import config
from granuflow.engine.logwatch import LogWatcher
from granuflow.engine.runner import run
from granuflow.errors import ConfigError
from granuflow.io.dump import read_state
from granuflow.rundir import read_manifest
from granuflow.scenes import registry
from granuflow.scenes.render import Point, render

sys.path.insert(0, str(Path(__file__).parent))
import clumps  # noqa: E402

pytestmark = pytest.mark.engine
POINT = Point(0.1, 0.12)


def study_with(raw, **settle):
    raw["settle"].update(settle)
    return config.Study(config.validate(raw))


@pytest.fixture(scope="module")
def settle_run(granulate_run, tmp_path_factory):
    raw = config.read_yaml((Path(__file__).parents[2] / "config" / "smoke.yaml").read_text())
    study = study_with(raw, end_time=0.04, dump_interval=0.01)
    out = tmp_path_factory.mktemp("settle") / "settle"
    render(study, "settle", POINT, out, source=granulate_run)
    return out, run(out)


def test_default_backend_is_liggghts_and_cfdem_stays():
    assert registry.get("settle").backend == "liggghts"
    assert [s.backend for s in registry.SCENES["settle"]] == ["liggghts", "cfdem"]


def test_render_and_run_end_to_end(settle_run, granulate_run):
    out, record = settle_run
    m = read_manifest(out)
    assert m.backend == "liggghts" and m.run.driver == "granuflow.fluid.run"
    assert m.bridge_model == read_manifest(granulate_run).bridge_model
    assert record.end_reason == "time_limit" and record.end_time == pytest.approx(0.04)
    assert record.steps == 4000 and record.np == 1 and record.launcher == "none"
    assert record.liggghts.startswith("LIGGGHTS (Version")
    fluid = record.markers["fluid"]
    assert fluid["cells"] == "30x80" and float(fluid["drag_number_max"]) < 1 and float(fluid["divergence_max"]) < 1e-8
    log = (out / "log.liggghts").read_text()
    assert "gfdrag" in log and "Dangerous builds = 0" in log
    # liquid restored exactly: the start frame carries the granulated state's liquid, atom by atom
    src, start = read_state(granulate_run / "post/final.atoms"), read_state(out / "dumps/settle.0.atoms")
    assert np.array_equal(src.liquid[np.argsort(src.id)], start.liquid[np.argsort(start.id)])
    final = read_state(out / "post/final.atoms")
    assert len(final) == len(src) and final.x[:, 1].mean() < start.x[:, 1].mean()  # it settled
    frames = (out / "post/frames.csv").read_text().splitlines()
    assert frames[0].split(",")[:2] == ["step", "time"] and len(frames) == 1 + 5  # t = 0, 0.01, ..., 0.04


def test_resume_continues_from_restart_and_fluid_state(settle_run, tmp_path):
    out, first = settle_run
    final = read_state(out / "post/final.atoms")
    copy = tmp_path / "again"
    import shutil
    shutil.copytree(out, copy)
    (copy / "run.complete.json").unlink()
    record = run(copy)
    assert record.resumed_from_step == 2000  # restart/settle.2000.restart + its .fluid.npz
    again = read_state(copy / "post/final.atoms")
    # not bit-identical: LIGGGHTS's setup re-evaluates the forces at the restart step (docs/settling.md);
    # measured: max 8.8e-6 m per particle after 0.02 s (contacts amplify it), the bed's mean y the same
    assert np.abs(again.x - final.x).max() < 5e-5
    assert again.x[:, 1].mean() == pytest.approx(final.x[:, 1].mean(), abs=1e-6)


def _settling_in_background(deck, past: int):
    """`granuflow run deck` in the background, once its log shows a step after `past` (an earlier piece's
    log shows at most its own last step); with its driver's PID."""
    proc = subprocess.Popen([sys.executable, "-m", "granuflow.cli.__main__", "run", str(deck)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        last = LogWatcher(deck / "log.liggghts").poll().last if (deck / "log.liggghts").exists() else None
        if last and int(last["Step"]) > past:
            break
        time.sleep(0.05)
    kids = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout.split()
    assert kids, "the run ended before it could be signalled"
    return proc, int(kids[0])


def _running_in(deck) -> list[int]:
    """PIDs whose working directory is the run (the driver and its LIGGGHTS worker)."""
    found = []
    for d in Path("/proc").iterdir():
        try:
            if d.name.isdigit() and Path(os.readlink(d / "cwd")) == deck.resolve():
                found.append(int(d.name))
        except OSError:
            continue
    return found


def _stopped_step(deck) -> int:
    return int(LogWatcher(deck / "log.liggghts").poll().markers["stopped"]["step"])


def test_a_signalled_settling_stops_with_a_restart_of_its_step(smoke_raw, granulate_run, tmp_path):
    """A SIGTERM (the runner's own, scancel, a walltime; or one to the driver alone) ends the coupled run
    after the interval in progress with LIGGGHTS's restart and the fluid state of that step: nothing lost."""
    smoke_raw["simulation"]["restart_interval"] = 10**6  # no scheduled restart within the run
    study = study_with(smoke_raw, end_time=0.1, dump_interval=0.01)
    deck = tmp_path / "settle"
    render(study, "settle", POINT, deck, source=granulate_run)
    k = json.loads((deck / "coupling.json").read_text())["fluid"]["every"]

    proc, _ = _settling_in_background(deck, 2000)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    first = _stopped_step(deck)
    assert proc.returncode != 0 and "interrupted" in err and f"resumes from step {first}" in err, err[-1500:]
    assert first >= 2000 and first % k == 0
    assert (deck / f"restart/settle.{first}.restart").exists() and (deck / f"restart/settle.{first}.fluid.npz").exists()
    assert not (deck / "run.complete.json").exists() and not (deck / "post/final.atoms").exists()
    assert not _running_in(deck)  # the worker (its own session) went with the driver

    proc, driver = _settling_in_background(deck, first + 500)  # resumed; now the driver alone is signalled
    os.kill(driver, signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    second = _stopped_step(deck)
    assert proc.returncode != 0 and "signalled from outside granuflow and stopped at step" in err, err[-1500:]
    assert second > first and (deck / f"restart/settle.{second}.fluid.npz").exists()

    record = run(deck)
    assert record.resumed_from_step == second and record.end_reason == "time_limit" and record.steps == 10000
    steps = [int(line.split(",")[0]) for line in (deck / "post/frames.csv").read_text().splitlines()[1:]]
    assert steps == list(range(0, 10001, 1000))  # every frame once, across three pieces


@pytest.mark.parametrize("settle, match", [
    ({"fluid_cell_size": 3.0e-4}, "grid too fine"),
    ({"fluid_cell_size": 0.012}, "grid too coarse"),
    ({"coupling_interval": 2000}, "particle CFL"),
    ({"height": 0.03}, "column too short"),
    ({"drag_model": "KochHillDrag"}, "embedded backend"),
])
def test_bad_input_fails_at_render(smoke_raw, granulate_run, tmp_path, settle, match):
    out = tmp_path / "deck"
    with pytest.raises(ConfigError, match=match):
        render(study_with(smoke_raw, **settle), "settle", POINT, out, source=granulate_run)
    assert not out.exists()


def test_drag_number_over_limit_fails_at_render(smoke_raw, granulate_run, tmp_path):
    # fine water-like fluid far more viscous: K_sl / (rho eps) grows with mu; a long interval breaks it
    with pytest.raises(ConfigError, match="drag number"):
        render(study_with(smoke_raw, water_viscosity=0.5, coupling_interval=1000), "settle", POINT,
               tmp_path / "deck", source=granulate_run)


# ------------------------------------------------------------------ issue 10: clumps and bridges
N = 3
T_PRED, V_PRED = clumps.tension(N)


@pytest.mark.parametrize("ratio, k", [(1.5, 1), (1.5, 2), (2.4, 2), (2.4, 3)])
def test_clumps_separate_iff_drag_difference_exceeds_bridges(tmp_path, ratio, k):
    """gamma is chosen so that the tension over one bridge's strength is `ratio`: k bridges hold iff
    k > ratio. The tension is the per-particle drag prediction (both clumps are far below a cell)."""
    gamma = T_PRED / (ratio * clumps.bridge_strength(1.0))
    res = clumps.settle(tmp_path, N, k, gamma)
    strength = k * clumps.bridge_strength(gamma)
    separated = res["gap"] > clumps.rupture()
    measured = "apart" if separated else f"{res['tension'] / strength:.3f}"
    print(f"\nk={k} T/strength predicted {T_PRED / strength:.3f}, model (joined) {measured}; "
          f"final gap {res['gap']:.3g} m; v seeds {res['v_seeds']:.4f}, fines {res['v_fines']:.4f}")
    assert separated == (T_PRED > strength)
    if not separated:  # joined: the model's own tension is the prediction's within the coupling's 10 %
        assert res["tension"] == pytest.approx(T_PRED, rel=0.15)
        assert res["v_seeds"] == pytest.approx(res["v_fines"], rel=1e-3)
    else:
        assert res["v_seeds"] > res["v_fines"] * 1.1
