"""Engine runner: failures stop with the log line that shows why, nothing looks complete, resume works."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time

import pytest
from conftest import SMOKE, SMOKE_FILL, SMOKE_LIQUID

from granuflow import config
from granuflow.engine.logwatch import LogWatcher
from granuflow.engine.runner import run
from granuflow.errors import DeckError, EngineError
from granuflow.io.loop_log import profile
from granuflow.rundir import read_pieces
from granuflow.scenes.render import Point, render


def _deck(study, tmp_path, name="fill"):
    out = tmp_path / name
    render(study, "fill", Point(SMOKE_FILL), out)
    return out


def _edit(deck, pattern, repl):
    p = deck / "in.liggghts"
    text, n = re.subn(pattern, repl, p.read_text(), flags=re.M)
    assert n, pattern
    p.write_text(text)


def _assert_failed_cleanly(deck):
    assert not (deck / "run.complete.json").exists()
    assert not any((deck / "post").iterdir())
    assert json.loads((deck / "run.failed.json").read_text())["reason"]


@pytest.mark.parametrize("pattern, replacement, expect", [
    # a timestep far above the Rayleigh limit: LIGGGHTS's own check stops the run
    (r"^timestep\s+\S+", "timestep        8.0e-5",
     r"(?s)fill run in .* failed: LIGGGHTS reported an error.*"
     r"log: ERROR: Fix check/timestep/gran .*time-step is .*% of rayleigh time"),
    # no wall: the bed falls out of the box
    (r"^fix\s+walls .*$", "", r"log: ERROR: Lost atoms"),
    # a typo in the deck: non-zero exit, the offending line quoted
    (r"^run\s+1$", "run 1\nfoo_bar 1 2 3", r"log: ERROR: Unknown command: foo_bar 1 2 3"),
], ids=["timestep-check", "lost-atoms", "unknown-command"])
def test_engine_failure_quotes_the_log_and_leaves_nothing(smoke_study, tmp_path, pattern, replacement, expect):
    deck = _deck(smoke_study, tmp_path)
    _edit(deck, pattern, replacement)
    with pytest.raises(EngineError, match=expect):
        run(deck)
    _assert_failed_cleanly(deck)


def test_insertion_shortfall_is_an_error(smoke_study, tmp_path):
    deck = _deck(smoke_study, tmp_path)
    _edit(deck, r"particles_in_region (\d+) region ins ntry_mc 100000$", "particles_in_region 20000 region ins ntry_mc 1000")
    manifest = json.loads((deck / "manifest.json").read_text())
    manifest["run"]["expect"]["inserted"]["fines"] = 20000
    (deck / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(EngineError, match=r"inserted \d+ fines but the config asks for 20000.*insertion_packing"):
        run(deck)
    _assert_failed_cleanly(deck)


def test_missing_engine_is_one_clear_line(smoke_study, tmp_path, monkeypatch):
    deck = _deck(smoke_study, tmp_path)
    monkeypatch.setenv("GRANUFLOW_LIGGGHTS", str(tmp_path / "no-such-liggghts"))
    with pytest.raises(EngineError, match=r"LIGGGHTS executable .* not found.*apt-get install -y liggghts"):
        run(deck)
    assert not (deck / "post").exists(), "nothing touched before the engine is found"


def test_deck_from_another_version_and_non_deck(smoke_study, tmp_path):
    deck = _deck(smoke_study, tmp_path)
    m = json.loads((deck / "manifest.json").read_text())
    m["format"], m["granuflow"] = 0, "0.0.1"
    (deck / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(DeckError, match=r"record format 0, this granuflow reads format \d+; re-render the run"):
        run(deck)
    with pytest.raises(DeckError, match="not a rendered run directory"):
        run(tmp_path)


def test_unwritable_output_dir(smoke_study, tmp_path):
    if os.geteuid() == 0:
        target = "/proc/granuflow-deck"  # root ignores permission bits; /proc refuses new dirs
    else:
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o500)
        target = str(ro / "deck")
    with pytest.raises(DeckError, match="cannot write deck into .*choose a writable --out"):
        render(smoke_study, "fill", Point(SMOKE_FILL), target)


def test_cli_errors_are_one_line_with_nonzero_exit(tmp_path):
    res = subprocess.run([sys.executable, "-m", "granuflow.cli.__main__", "run", str(tmp_path)],
                         capture_output=True, text=True)
    assert res.returncode != 0
    assert res.stderr.strip().count("\n") == 0 and "not a rendered run directory" in res.stderr
    res = subprocess.run([sys.executable, "-m", "granuflow.cli.__main__", "render", str(SMOKE), "--scene", "mix",
                          "--fill", "0.1", "--out", str(tmp_path / "x")], capture_output=True, text=True)
    assert res.returncode != 0 and "'mix' is not one of 'fill', 'granulate', 'sieve'" in res.stderr


def _granulating(study, fill_run, tmp_path):
    """A smoke granulation run by the CLI in the background, once it has written its restart at step 4000."""
    deck = tmp_path / "gran"
    render(study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID), deck, source=fill_run)
    proc = subprocess.Popen([sys.executable, "-m", "granuflow.cli.__main__", "run", str(deck)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not list((deck / "restart").glob("granulate.4000.restart")) and time.monotonic() < deadline:
        time.sleep(0.05)
    return deck, proc


def test_killed_run_resumes_from_last_restart(smoke_study, fill_run, tmp_path):
    deck, proc = _granulating(smoke_study, fill_run, tmp_path)
    # the log is flushed at every thermo line: progress and failure checks see the run live
    assert LogWatcher(deck / "log.liggghts").poll().last["Step"] >= 2000
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode != 0 and "interrupted" in err
    assert not (deck / "run.complete.json").exists()
    assert not (deck / "post" / "final.atoms").exists()
    # a restart cut short by the kill, newer than anything the log confirms, is not resumed from
    (deck / "restart" / "granulate.99800.restart").write_bytes(b"truncated")
    record = run(deck)
    assert 4000 <= record.resumed_from_step <= smoke_study.granulate_steps()
    assert record.steps == smoke_study.granulate_steps()  # the wetting step is not the scene's
    assert (deck / "post" / "final.atoms").exists() and (deck / "post" / "start.atoms").exists()
    # both pieces are on record: the killed one up to its last thermo line, the resumed one to the end
    killed, resumed = read_pieces(deck)
    assert killed["from_step"] == 0 and killed["to_step"] >= 2000 and killed["exit_code"] != 0
    assert resumed["from_step"] == record.resumed_from_step and resumed["exit_code"] == 0
    assert resumed["wall_seconds"] == pytest.approx(record.wall_seconds, abs=1.0)
    # a complete run is not repeated
    assert run(deck).finished == record.finished


def _engine(parent: int) -> int | None:
    """The liggghts process under `parent` (directly, or under mpirun)."""
    kids = subprocess.run(["pgrep", "-P", str(parent)], capture_output=True, text=True).stdout.split()
    for kid in map(int, kids):
        try:
            if open(f"/proc/{kid}/comm").read().strip() == "liggghts":
                return kid
        except FileNotFoundError:
            continue
        found = _engine(kid)
        if found:
            return found
    return None


def test_an_engine_killed_behind_the_runners_back_fails_saying_so(smoke_raw, fill_run, tmp_path):
    """A SIGTERM to liggghts itself (not to granuflow) ends it mid-run with exit code 0 and no error."""
    smoke_raw["drum"]["revolutions"] = 0.5  # time to find the engine and signal it before it ends
    smoke_study = config.Study(config.validate(smoke_raw))
    deck, proc = _granulating(smoke_study, fill_run, tmp_path)
    engine = _engine(proc.pid)
    assert engine, "no liggghts process under the runner"
    os.kill(engine, signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert "signalled from outside granuflow and stopped at step" in err, err[-1500:]
    assert "signalled" in json.loads((deck / "run.failed.json").read_text())["reason"]
    assert not (deck / "run.complete.json").exists() and not (deck / "post" / "final.atoms").exists()
    # its run summary claims every step it was asked for; the profile counts those it made
    cut = profile((deck / "log.liggghts").read_text(), smoke_study["simulation"]["timestep"])
    assert f"for {smoke_study.granulate_steps()} steps" in (deck / "log.liggghts").read_text()
    assert cut["steps"][-1] == cut["step"][-1] - 1 < smoke_study.granulate_steps()
    # LIGGGHTS's restart of the step it stopped at is kept as ours (not left in the deck), and resumed from
    stopped = int(cut["step"][-1])
    assert not list(deck.glob("restart_forced_*")) and (deck / "restart" / f"forced.{stopped}.restart").exists()
    assert f"resumes from step {stopped}" in err
    record = run(deck)
    assert record.resumed_from_step == stopped and record.steps == smoke_study.granulate_steps()


def test_force_reruns_from_scratch(smoke_study, tmp_path):
    deck = _deck(smoke_study, tmp_path)
    first = run(deck)
    again = run(deck, force=True)
    assert again.resumed_from_step == 0 and again.finished >= first.finished
    assert [p["from_step"] for p in read_pieces(deck)] == [0]  # a fresh start forgets the earlier run's pieces
    assert read_pieces(deck)[0]["machine"]["cpu"] and read_pieces(deck)[0]["machine"]["numpy"]  # where it ran
    assert "blas" in read_pieces(deck)[0]["machine"]["blas"].lower()  # the kernels OpenBLAS chose for this CPU
    shutil.rmtree(deck)
