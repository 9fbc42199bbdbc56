"""The time profile of a chunked LIGGGHTS run, read from the engine's own run summaries (real engine)."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from granuflow import config
from granuflow.cli import main
from granuflow.engine.runner import run
from granuflow.errors import EngineError
from granuflow.io.loop_log import main_loop
from granuflow.io.tables import read_csv
from granuflow.scenes.render import Point, render

needs_engine = pytest.mark.skipif(shutil.which("liggghts") is None, reason="LIGGGHTS not installed")


def test_main_loop_is_the_longest_run_and_a_log_without_one_fails():
    log = ("Loop time of 0.05 on 1 procs for 1 steps with 10 atoms\n"
           "Loop time of 3.5 on 2 procs for 2000 steps with 7313 atoms, finish time x\n")
    assert main_loop(log) == (3.5, 2, 2000, 7313)
    with pytest.raises(EngineError, match="Loop time"):
        main_loop("ERROR: Lost atoms\n")


@needs_engine
def test_a_sieve_run_profile_has_one_row_per_level_check(tmp_path, smoke_study, granulate_run):
    raw = json.loads(json.dumps(smoke_study.cfg))
    raw["sieve"].update(time_limit=0.05, min_time=0.05)
    study = config.Study(config.validate(raw))
    deck = render(study, "sieve", Point(0.1, 0.12), tmp_path / "sieve", source=granulate_run)
    assert main(["bench", "profile", str(deck), "--out", str(tmp_path / "p.csv")]) != 0  # not run yet: no log
    record = run(deck)
    assert main(["bench", "profile", str(deck), "--out", str(tmp_path / "p.csv")]) == 0
    p = read_csv(tmp_path / "p.csv")
    dt = study["simulation"]["timestep"]
    chunk = round(study["sieve"]["check_interval"] / dt)
    # the set-up runs (liquid restore) are left out: every row is a level check
    assert list(p["steps"]) == [chunk] * (record.steps // chunk)
    assert list(p["step"]) == [chunk * (i + 1) for i in range(len(p["step"]))]
    assert p["time_s"][-1] == pytest.approx(record.end_time)
    info = json.loads((deck / "manifest.json").read_text())["info"]
    assert set(p["atoms"]) == {info["particles"]}
    assert np.all(p["ms_per_step"] > 0) and np.all(p["atoms_rank_max"] >= p["atoms_rank_min"])
    shares = p["pair_pct"] + p["neigh_pct"] + p["comm_pct"] + p["outpt_pct"] + p["other_pct"]
    assert np.allclose(shares, 100, atol=0.1)
    assert np.all(p["neighbor_builds"] > 0) and np.all(p["dangerous_builds"] == 0)
