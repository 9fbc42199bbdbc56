"""Log watching: thermo rows, markers, multi-line warnings and instability signals."""

from __future__ import annotations

import json

from granuflow.engine.logwatch import LogWatcher

HEADER = "    Step    Atoms         KinEng          vmaxc           vrms \n"


def test_real_log_is_parsed(fill_run):
    w = LogWatcher(fill_run / "log.liggghts")
    state = w.poll()
    done = json.loads((fill_run / "run.complete.json").read_text())
    assert state.problem is None
    assert int(state.last["Step"]) == done["steps"]
    assert state.version.startswith("LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0")
    assert state.markers["inserted"] == done["markers"]["inserted"]


def test_growing_log_partial_lines_and_signals(tmp_path):
    log = tmp_path / "log"
    w = LogWatcher(log, vmax_limit=10.0)
    assert w.poll().last == {}  # no file yet
    log.write_text(HEADER + "       0      100              0              0              0 \n     10")
    assert w.poll().last["Step"] == 0  # the unfinished row waits
    with open(log, "a") as fh:
        fh.write("0      100   1.0e-6   0.5   0.1 \nWARNING: \n\tThe contact model is slow.\n")
    s = w.poll()
    assert s.last["Step"] == 100 and s.problem is None
    assert s.warnings == ["WARNING: The contact model is slow."]
    with open(log, "a") as fh:
        fh.write("     200       99   1.0e-6   50.0   0.1 \n")
    s = w.poll()
    assert s.problem.startswith("lost atoms: 1 particles")
    assert s.problem_line.startswith("200")


def test_speed_nan_and_dangerous_builds(tmp_path):
    for row, why in [("10 100 1 50.0 0.1", "unstable: a particle moves at 50"),
                     ("10 100 nan 0.1 0.1", "NaN or infinite"),
                     ("Dangerous builds = 3", "unstable: neighbour list rebuilt")]:
        log = tmp_path / "log"
        log.write_text(HEADER + row + "\n")
        assert LogWatcher(log, vmax_limit=10.0).poll().problem.startswith(why)
