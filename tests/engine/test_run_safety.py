"""A run directory has one live engine, dies with its runner, survives an unreadable restart,
resumes from the restart LIGGGHTS writes when signalled, keeps an unfinished run under a new resume
deck, warns when the bed does not follow the drum; periodic dumps work."""

from __future__ import annotations

import copy
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import SMOKE_FILL, SMOKE_LIQUID

from granuflow import config
from granuflow.engine.logwatch import LogWatcher
from granuflow.engine.runner import run
from granuflow.errors import DeckError
from granuflow.io.dump import read_state
from granuflow.rundir import MANIFEST, RESUME_DECK
from granuflow.scenes.render import Point, render

CLI = [sys.executable, "-m", "granuflow.cli.__main__"]


def _study(smoke_study, **changes):
    raw = copy.deepcopy(smoke_study.cfg)
    for key, value in changes.items():
        section, name = key.split("__")
        raw[section][name] = value
    return config.Study(config.validate(raw))


def _engines_in(deck: Path) -> list[int]:
    """PIDs of processes whose working directory is the deck (mpirun, LIGGGHTS)."""
    pids = []
    for proc in Path("/proc").iterdir():
        try:
            if proc.name.isdigit() and Path(os.readlink(proc / "cwd")).resolve() == deck.resolve():
                pids.append(int(proc.name))
        except OSError:
            continue
    return pids


def _start(deck):
    proc = subprocess.Popen([*CLI, "run", str(deck)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if (deck / "log.liggghts").exists() and LogWatcher(deck / "log.liggghts").poll().last.get("Step", 0) >= 2000:
            return proc
        time.sleep(0.05)
    raise AssertionError("the run did not start")


@pytest.mark.engine
def test_one_live_run_per_deck_and_the_engine_dies_with_its_runner(smoke_study, fill_run, tmp_path):
    deck = tmp_path / "gran"
    study = _study(smoke_study, drum__revolutions=0.5)  # still in its main run when the runner is killed
    render(study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID), deck, source=fill_run)
    proc = _start(deck)
    with pytest.raises(DeckError, match=rf"being run by another granuflow run \(PID {proc.pid}, run.lock\)"):
        run(deck)
    assert _engines_in(deck), "the engine runs in the deck"
    proc.kill()  # SIGKILL: the runner cannot clean up, the kernel tells the engine
    proc.wait()
    deadline = time.monotonic() + 15
    while _engines_in(deck) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _engines_in(deck), "an engine outlived its runner"
    # the engine, told by the kernel, wrote a restart of the step it stopped at: the run resumes from it
    stopped = LogWatcher(deck / "log.liggghts").poll()
    assert any("Forced restart written" in w for w in stopped.warnings)
    record = run(deck)  # the lock died with the runner
    assert record.resumed_from_step == stopped.last["Step"] >= 2000 and not list(deck.glob("restart_forced_*"))
    assert (deck / "restart" / f"forced.{record.resumed_from_step}.restart").exists()


@pytest.mark.engine
def test_an_unreadable_latest_restart_falls_back_to_the_previous_one(smoke_study, fill_run, tmp_path, caplog):
    deck = tmp_path / "gran"
    study = _study(smoke_study, drum__revolutions=0.5)  # long enough to be stopped midway
    render(study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID), deck, source=fill_run)
    proc = _start(deck)
    while LogWatcher(deck / "log.liggghts").poll().last.get("Step", 0) < 8200:  # the log confirms 4000, 6000, 8000
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=30)
    assert not list(deck.glob("restart_forced_*"))  # LIGGGHTS's signal restart is moved into restart/
    confirmed = int(LogWatcher(deck / "log.liggghts").poll().last["Step"])
    files = sorted((int(f.name.split(".")[1]), f.name) for f in (deck / "restart").glob("*.restart"))
    (latest, name), (previous, before) = [f for f in files if f[0] <= confirmed][-2:][::-1]
    assert name == f"forced.{confirmed}.restart"  # the step the engine stopped at
    path = deck / "restart" / name
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 3])  # e.g. a full disk
    record = run(deck)
    assert record.resumed_from_step == previous and record.steps == study.granulate_steps()
    assert (deck / "restart" / f"{name}.unreadable").exists()
    assert f"could not read {name}" in caplog.text and f"resuming from {before}" in caplog.text


@pytest.mark.engine
def test_an_unfinished_run_keeps_its_restart_files_under_a_new_resume_deck(smoke_study, fill_run, tmp_path):
    """A granuflow upgrade that changes only the resume deck does not cost a run in progress."""
    point = Point(SMOKE_FILL, SMOKE_LIQUID)
    deck = render(smoke_study, "granulate", point, tmp_path / "gran", source=fill_run)
    fresh = (deck / RESUME_DECK).read_text()
    proc = _start(deck)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=30)
    restarts = sorted(p.name for p in (deck / "restart").glob("*.restart"))
    assert restarts and (deck / "post/start.atoms").exists()

    def as_if_rendered_by_another_granuflow(changed: str) -> None:
        manifest = json.loads((deck / MANIFEST).read_text())
        manifest["template"]["sha256"] = manifest["files"][changed] = "0" * 64
        (deck / MANIFEST).write_text(json.dumps(manifest))
        (deck / changed).write_text("# an older deck\n")

    as_if_rendered_by_another_granuflow(RESUME_DECK)
    render(smoke_study, "granulate", point, deck, source=fill_run, force=True)
    assert (deck / RESUME_DECK).read_text() == fresh
    assert sorted(p.name for p in (deck / "restart").glob("*.restart")) == restarts
    assert (deck / "post/start.atoms").exists() and not (deck / "run.failed.json").exists()
    # another fresh deck is another run: its restart files are not this one's
    as_if_rendered_by_another_granuflow("in.liggghts")
    render(smoke_study, "granulate", point, deck, source=fill_run, force=True)
    assert not (deck / "restart").exists() and (deck / RESUME_DECK).read_text() == fresh


@pytest.mark.engine
def test_periodic_dumps_are_plain_files_one_per_step(smoke_study, fill_run, tmp_path):
    study = _study(smoke_study, simulation__dump_interval=2500)
    deck = render(study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID), tmp_path / "gran", source=fill_run)
    run(deck)
    snaps = sorted(deck.glob("dumps/atoms.*.atoms"), key=lambda p: int(p.name.split(".")[1]))
    assert [int(p.name.split(".")[1]) for p in snaps] == [2500, 5000, 7500, 10000]
    state = read_state(snaps[-1])
    assert len(state) == len(read_state(deck / "post/final.atoms")) and state.liquid.max() > 0


@pytest.mark.engine
def test_a_run_with_periodic_dumps_resumes_from_its_restart_file(smoke_study, fill_run, tmp_path):
    study = _study(smoke_study, drum__revolutions=0.3, simulation__dump_interval=6000,
                   simulation__restart_interval=2000)
    deck = render(study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID), tmp_path / "gran", source=fill_run)
    proc = _start(deck)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=30)
    record = run(deck)  # the resume deck defines the dump of f_surfaceLiquidContent after a setup
    assert 2000 <= record.resumed_from_step < 30000 and record.steps == study.granulate_steps()
    snaps = sorted(int(p.name.split(".")[1]) for p in deck.glob("dumps/atoms.*.atoms"))
    assert snaps == [6000, 12000, 18000, 24000, 30000]
    assert read_state(deck / "dumps/atoms.30000.atoms").liquid.max() > 0


@pytest.mark.engine
def test_a_bed_that_does_not_follow_the_drum_is_reported(smoke_study, fill_run, granulate_run, tmp_path):
    assert not [w for w in run(granulate_run).warnings if "does not follow" in w]  # 0.1 rev: it does
    # one revolution of the smoke drum: the small bed rocks on the slipping wall (L_z / I_z ~ 0.03 omega)
    study = _study(smoke_study, drum__revolutions=1.0)
    deck = render(study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID), tmp_path / "gran", source=fill_run)
    record = run(deck)
    assert [w for w in record.warnings if "the bed does not follow the drum" in w]


def test_render_refuses_to_replace_a_completed_run(smoke_study, fill_run, granulate_run, tmp_path):
    import shutil

    done = tmp_path / "done"
    shutil.copytree(granulate_run, done)
    with pytest.raises(DeckError, match="holds a completed 'granulate' run that this render would replace; pass --force"):
        render(smoke_study, "fill", Point(SMOKE_FILL), done)
    assert (done / "post/final.atoms").exists()  # nothing deleted
    render(smoke_study, "fill", Point(SMOKE_FILL), done, force=True)
    assert not (done / "post").exists()


def test_render_of_the_same_config_by_another_path_keeps_the_run(smoke_study, fill_run, tmp_path, monkeypatch):
    import shutil

    done = tmp_path / "done"
    shutil.copytree(fill_run, done)
    monkeypatch.chdir(tmp_path)  # the same file, named from another directory
    again = config.load(os.path.relpath(Path(smoke_study.path).resolve(), tmp_path))
    assert str(again.path) != str(smoke_study.path)
    render(again, "fill", Point(SMOKE_FILL), done)  # identical deck: kept with its products, no error
    assert (done / "run.complete.json").exists() and (done / "post/final.data").exists()


@pytest.mark.engine
def test_more_revolutions_extend_a_completed_run_from_its_restart_files(smoke_study, fill_run, tmp_path):
    point = Point(SMOKE_FILL, SMOKE_LIQUID)
    short = _study(smoke_study, drum__revolutions=0.1, simulation__dump_interval=4000,
                   simulation__restart_interval=4000)
    deck = render(short, "granulate", point, tmp_path / "gran", source=fill_run)
    first = run(deck)
    assert first.resumed_from_step == 0
    start = (deck / "post/start.atoms").read_bytes()

    # engine.np is how the deck is launched, not what it is: the run extends on another rank count too
    longer = _study(smoke_study, drum__revolutions=0.2, simulation__dump_interval=4000,
                    simulation__restart_interval=4000, engine__np=2)
    render(longer, "granulate", point, deck, source=fill_run)  # no --force: nothing is lost
    assert not (deck / "run.complete.json").exists() and not (deck / "post/final.atoms").exists()
    assert (deck / "post/start.atoms").read_bytes() == start
    record = run(deck)
    last_restart = max(s for s in range(4000, first.steps + 1, 4000))
    assert record.resumed_from_step == last_restart and record.steps == longer.granulate_steps()
    snaps = sorted(int(p.name.split(".")[1]) for p in deck.glob("dumps/atoms.*.atoms"))
    assert snaps == list(range(4000, longer.granulate_steps() + 1, 4000))

    # Anything else changed as well, or fewer revolutions: another run, which needs --force.
    other = _study(smoke_study, drum__revolutions=0.3, simulation__dump_interval=4000,
                   simulation__restart_interval=4000, liquid__viscosity=2e-3)
    with pytest.raises(DeckError, match="holds a completed 'granulate' run"):
        render(other, "granulate", point, deck, source=fill_run)
    with pytest.raises(DeckError, match="holds a completed 'granulate' run"):
        render(short, "granulate", point, deck, source=fill_run)
    assert (deck / "run.complete.json").exists()
    # --force replaces the run, even where it could extend
    even_longer = _study(smoke_study, drum__revolutions=0.3, simulation__dump_interval=4000,
                         simulation__restart_interval=4000)
    render(even_longer, "granulate", point, deck, source=fill_run, force=True)
    assert not (deck / "restart").exists() and not (deck / "dumps").exists()


def test_render_refuses_to_replace_a_deck_under_a_live_run(smoke_study, tmp_path):
    from granuflow.engine.runner import RunLock
    from granuflow.rundir import read_manifest

    deck = render(smoke_study, "fill", Point(SMOKE_FILL), tmp_path / "fill")
    before = read_manifest(deck).config.hash
    other = _study(smoke_study, simulation__settle_speed=0.004)
    with RunLock(deck):
        render(smoke_study, "fill", Point(SMOKE_FILL), deck)  # the same deck: a no-op, allowed
        with pytest.raises(DeckError, match="is being run"):
            render(other, "fill", Point(SMOKE_FILL), deck)
    assert read_manifest(deck).config.hash == before
    render(other, "fill", Point(SMOKE_FILL), deck)  # once the run has ended
    assert read_manifest(deck).config.hash != before
