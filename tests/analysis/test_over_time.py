"""Granulation over time: every frame of a run with periodic dumps, in step order, control first."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from conftest import SMOKE_FILL, SMOKE_LIQUID

from granuflow import config
from granuflow.analysis.over_time import over_time, parse_frames, run_frames, write_over_time
from granuflow.engine.runner import run
from granuflow.errors import DumpError
from granuflow.scenes.render import Point, render


@pytest.fixture(scope="module")
def dumped_run(smoke_study, fill_run, tmp_path_factory):
    raw = copy.deepcopy(smoke_study.cfg)
    raw["simulation"]["dump_interval"] = 2500
    study = config.Study(config.validate(raw))
    out = render(study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID), tmp_path_factory.mktemp("t") / "g",
                 source=fill_run)
    run(out)
    return out


@pytest.mark.engine
def test_frames_in_step_order_with_the_control_first(dumped_run):
    frames = run_frames(dumped_run)
    assert [f[0] for f in frames] == ["start", "atoms.2500.atoms", "atoms.5000.atoms", "atoms.7500.atoms",
                                      "atoms.10000.atoms", "final"]
    steps = [f[1] for f in frames]
    assert steps == sorted(steps) and steps[0] == 1 and steps[-1] == 10001


@pytest.mark.engine
def test_a_run_in_progress_gives_the_frames_so_far(dumped_run, tmp_path, caplog):
    import shutil

    live = tmp_path / "live"
    shutil.copytree(dumped_run, live)
    (live / "run.complete.json").unlink()  # as while the engine still runs
    (live / "post/final.atoms").unlink()
    (live / "dumps/atoms.10000.atoms").unlink()
    assert [f[0] for f in run_frames(live)] == ["start", "atoms.2500.atoms", "atoms.5000.atoms", "atoms.7500.atoms"]
    assert "frame 'final' not written yet" in caplog.text
    table, _ = over_time(live, [("component", {"zeta": 0.6})])
    assert list(table["step"]) == [1, 2500, 5000, 7500]
    (dumped_run / "post/final.atoms").rename(tmp_path / "away")
    try:  # a completed run with a missing frame is an error, not a shorter table
        with pytest.raises(DumpError, match="frame 'final'"):
            run_frames(dumped_run)
    finally:
        (tmp_path / "away").rename(dumped_run / "post/final.atoms")


@pytest.mark.engine
def test_gsd_over_time_table_and_figure(dumped_run, tmp_path):
    table, results = over_time(dumped_run, [("component", {"zeta": 0.6}), ("leiden", {"resolution": 1.0})])
    assert len(table["step"]) == 2 * 6 and len(results) == 12
    rev = table["revolutions"][table["method"] == "leiden"]
    assert rev[0] == 0.0 and np.all(np.diff(rev) > 0) and rev[-1] == pytest.approx(0.1, rel=1e-3)
    assert np.all((table["free_fines_mass_fraction"] >= 0) & (table["free_fines_mass_fraction"] < 1))
    for method in ("component", "leiden"):  # each against its own last frame: 0 there, > 0 at the control
        w1 = table["w1_log_vs_last"][table["method"] == method]
        assert w1[-1] == 0.0 and w1[0] > 0.0 and np.all(table["ks_vs_last"][table["method"] == method] <= 1)
    files = write_over_time(table, results, tmp_path, "f = 0.1, L = 0.12")
    assert files["figure"].stat().st_size > 5000
    assert files["gsds"].read_text().startswith("frame,step,revolutions,method,param,size_mm")
    sub, _ = over_time(dumped_run, [("component", {"zeta": 0.6})], frames="::5")  # start and final
    assert list(sub["frame"]) == ["start", "final"]


def test_frame_slices():
    assert parse_frames("1:-1", 6) == [1, 2, 3, 4] and parse_frames(None, 3) == [0, 1, 2]
    with pytest.raises(DumpError, match="not a slice"):
        parse_frames("a:b", 3)


@pytest.mark.engine
def test_cli_over_a_frame_range(dumped_run, tmp_path):
    from granuflow.cli import main

    assert main(["granules", str(dumped_run), "--frames", "0:3", "--method", "component", "--param", "0.6",
                 "--out", str(tmp_path / "o")]) == 0
    from granuflow.io.tables import read_csv

    t = read_csv(tmp_path / "o/over_time.csv")
    assert list(t["frame"]) == ["start", "atoms.2500.atoms", "atoms.5000.atoms"] and (tmp_path / "o/over_time.png").exists()
    assert main(["granules", str(dumped_run / "post/final.atoms"), "--frames", ":", "--out", str(tmp_path / "x")]) == 2
