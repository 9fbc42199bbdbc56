"""`granuflow run DIR`: run a rendered deck to completion, or stop with the log line that says why.

Scene-agnostic: everything it needs is in the run directory's manifest (granuflow.rundir).
Guarantees: the completion marker (run.complete.json) is written last, after every
declared output exists and is non-empty; a failed run leaves no
outputs in post/, a run.failed.json with the reason, and its restart files, so that
running it again resumes from the last restart instead of starting over.
"""

from __future__ import annotations

import fcntl
import json
import logging
import os
import re
import shutil
import signal
import sys
import time
from pathlib import Path

import numpy as np

from granuflow import __version__
from granuflow.engine import launch
from granuflow.engine.logwatch import LogState, LogWatcher
from granuflow.errors import DeckError, EngineError
from granuflow.io.tables import machine
from granuflow.rundir import (
    COMPLETE,
    FAILED,
    LOCK,
    PIECES,
    RESUME_DECK,
    Completion,
    Manifest,
    now,
    read_completion,
    add_piece,
    read_manifest,
    sha256,
    write_completion,
)

log = logging.getLogger(__name__)
LOG = "log.liggghts"
SCREEN = "screen.txt"
_RESTART = re.compile(r"\.(\d+)\.restart$")


def latest_restart(run_dir: Path, upto: int | None = None) -> tuple[Path, int] | None:
    """The newest restart file (at most step `upto`)."""
    found = []
    for p in (run_dir / "restart").glob("*.restart"):
        m = _RESTART.search(p.name)
        if m and p.stat().st_size > 0 and (upto is None or int(m.group(1)) <= upto):
            found.append((int(m.group(1)), p))
    if not found:
        return None
    step, path = max(found)
    return path, step


class _Progress:
    """tqdm bar on a terminal; a log line every 30 s otherwise (SLURM and Snakemake logs)."""

    def __init__(self, total: int, dt: float, label: str):
        self.total, self.dt, self.label = total, dt, label
        self.t0 = time.monotonic()
        self._last = self.t0
        self.bar = None
        if sys.stderr.isatty():
            from tqdm import tqdm
            self.bar = tqdm(total=total, unit="step", desc=label, dynamic_ncols=True)

    def update(self, step: int, first: int) -> None:
        step = min(step, self.total)
        if self.bar is not None:
            self.bar.n = step
            self.bar.set_postfix_str(f"t={step * self.dt:.4g} s")
            self.bar.refresh()
            return
        now_ = time.monotonic()
        if now_ - self._last >= 30 and step > first:
            self._last = now_
            rate = (step - first) / max(now_ - self.t0, 1e-9)
            eta = (self.total - step) / rate if rate > 0 else float("inf")
            log.info("%s: step %d/%d (%.0f%%), simulated %.4g s, ETA %.0f s", self.label, step, self.total,
                     100 * step / self.total, step * self.dt, eta)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _clear_outputs(run_dir: Path, keep: list[str] = ()) -> None:
    """Remove the products of an earlier attempt, except `keep` (written before the first restart)."""
    for name in (COMPLETE, FAILED):
        (run_dir / name).unlink(missing_ok=True)
    post = run_dir / "post"
    if post.is_dir():
        for p in post.iterdir():
            if p.relative_to(run_dir).as_posix() not in keep:
                shutil.rmtree(p) if p.is_dir() else p.unlink()


def _fail(run_dir: Path, manifest: Manifest, reason: str, line: str = "") -> EngineError:
    # Partial outputs must not look usable; what a resume needs (written before any restart) stays.
    restart = latest_restart(run_dir)
    keep = manifest.run.resume_keeps if restart else ()
    _clear_outputs(run_dir, keep)
    (run_dir / FAILED).write_text(json.dumps({"scene": manifest.scene, "reason": reason, "log_line": line,
                                              "at": now()}, indent=2) + "\n")
    hint = f"; restart files kept: `granuflow run {run_dir}` resumes from step {restart[1]}" if restart else ""
    quoted = f"\n  log: {line}" if line else ""
    return EngineError(f"{manifest.scene} run in {run_dir} failed: {reason}{hint}{quoted}")


def _check_expectations(state: LogState, manifest: Manifest) -> tuple[str, str] | None:
    expect = manifest.run.expect.get("inserted", {})
    inserted = state.markers.get("inserted")
    if expect and inserted:
        for kind, want in expect.items():
            got = int(float(inserted.get(kind, -1)))
            if abs(got - want) > 1:
                return (f"inserted {got} {kind} but the config asks for {want}: the loose bed does not fit "
                        "the insertion region; lower simulation.insertion_packing",
                        f"GRANUFLOW inserted {' '.join(f'{k}={v}' for k, v in inserted.items())}")
    return None


def run(run_dir: str | Path, *, np: int | None = None, launcher: str | None = None, force: bool = False,
        fresh: bool = False) -> Completion:
    """Run the deck in `run_dir`; return the completion record. Raises EngineError/DeckError."""
    run_dir = Path(run_dir)
    manifest = read_manifest(run_dir)
    if manifest.backend == "cfdem":
        raise DeckError(f"{run_dir} is a CFDEM case: run it with {run_dir}/Allrun.sh where CFDEM is installed "
                        f"(cfdemSolverPiso); check it here with `granuflow check-case {run_dir}`")
    plan = manifest.run
    driver = plan.driver  # a Python engine process instead of LIGGGHTS (launch.driver_command)
    np = np or (1 if driver else plan.np)
    launcher = "none" if driver else launcher or plan.launcher
    if (run_dir / COMPLETE).exists() and not force:
        log.info("%s already complete (%s); use --force to run it again", run_dir, COMPLETE)
        return read_completion(run_dir)
    # missing engine/launcher fails here, before any change
    launch.command("in.liggghts", np=np, launcher=launcher, driver=driver)
    if not os.access(run_dir, os.W_OK):
        raise DeckError(f"cannot write into {run_dir}; fix its permissions or render the deck elsewhere")
    with RunLock(run_dir):
        return _run_locked(run_dir, manifest, np, launcher, force, fresh)


class RunLock:
    """One live run per run directory: an flock on run.lock holding the runner's PID (released by
    the kernel when the process dies, however it dies)."""

    def __init__(self, run_dir: Path):
        self.path = Path(run_dir) / LOCK
        self.fh = None

    def __enter__(self):
        self.fh = open(self.path, "a+")
        try:
            fcntl.flock(self.fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.fh.seek(0)
            holder = self.fh.read().strip() or "?"
            self.fh.close()
            raise DeckError(f"{self.path.parent} is being run by another granuflow run (PID {holder}, {LOCK}); "
                            "wait for it to end or stop it first") from None
        self.fh.seek(0)
        self.fh.truncate()
        self.fh.write(f"{os.getpid()}\n")
        self.fh.flush()
        return self

    def __exit__(self, *exc):
        self.path.unlink(missing_ok=True)
        self.fh.close()  # closing releases the lock


def _run_locked(run_dir: Path, manifest: Manifest, np: int, launcher: str, force: bool, fresh: bool) -> Completion:
    plan = manifest.run
    keeps = plan.resume_keeps
    earlier = LogWatcher(run_dir / LOG).poll() if (run_dir / LOG).exists() else None
    _keep_forced_restart(run_dir, earlier)  # left by an engine whose runner died (SIGKILL, a machine's end)
    # A restart file is complete once the log shows a later thermo line (LIGGGHTS writes restarts
    # before thermo output): one cut short by a kill mid-write is never resumed from.
    last_step = earlier.last.get("Step") if earlier else None
    upto = int(last_step) if last_step is not None else None
    resume = latest_restart(run_dir, upto) if plan.resumable and not (fresh or force) else None
    if resume and not all((run_dir / k).exists() for k in keeps):
        log.warning("%s: restart files found but %s missing; starting over", run_dir, ", ".join(keeps))
        resume = None
    while True:
        if not resume:  # an earlier attempt's restarts and frames are not this run's
            shutil.rmtree(run_dir / "restart", ignore_errors=True)
            shutil.rmtree(run_dir / "dumps", ignore_errors=True)
            (run_dir / PIECES).unlink(missing_ok=True)
        else:
            _drop_frames_after(run_dir, resume[1])
        _clear_outputs(run_dir, keeps if resume else [])
        for sub in ("post", "restart", "dumps"):
            (run_dir / sub).mkdir(exist_ok=True)
        try:
            return _attempt(run_dir, manifest, np, launcher, resume)
        except _UnreadableRestart as bad:
            # e.g. a restart file truncated by a full disk: set it aside, resume from the previous one
            path = resume[0]
            path.rename(path.with_name(path.name + ".unreadable"))
            resume = latest_restart(run_dir, resume[1] - 1)
            log.warning("%s: LIGGGHTS could not read %s (%s); set aside as %s.unreadable, %s", run_dir, path.name,
                        bad.line, path.name, f"resuming from {resume[0].name}" if resume else "starting over")


_FRAME = re.compile(r"\.(\d+)\.[A-Za-z]+$")


def _drop_frames_after(run_dir: Path, step: int) -> None:
    """Frames (dumps/<name>.<step>.<ext>) the interrupted attempt wrote after the restart being resumed
    from: the resumed run writes its own (or, ending earlier, none)."""
    for p in (run_dir / "dumps").glob("*.*.*"):
        m = _FRAME.search(p.name)
        if m and int(m.group(1)) > step:
            p.unlink()


class _UnreadableRestart(Exception):
    def __init__(self, line: str):
        super().__init__(line)
        self.line = line


def _attempt(run_dir: Path, manifest: Manifest, np: int, launcher: str, resume) -> Completion:
    plan = manifest.run
    total = int(plan.max_steps)
    variables: dict[str, object] = {}
    deck, first = "in.liggghts", 0
    if resume:
        path, first = resume
        deck = RESUME_DECK
        variables = {"restart_file": path.relative_to(run_dir).as_posix()}
        log.info("resuming %s from %s (step %d of %d)", run_dir, path.name, first, total)
    (run_dir / LOG).unlink(missing_ok=True)

    watcher = LogWatcher(run_dir / LOG, plan.vmax_limit)
    progress = _Progress(total, plan.timestep, f"{manifest.scene} {run_dir.name}")
    started, t0 = now(), time.monotonic()
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)  # scancel / Snakemake send SIGTERM
    try:
        with open(run_dir / SCREEN, "w") as screen:
            proc = launch.start(deck, run_dir, np=np, launcher=launcher, variables=variables, log=LOG, stdout=screen,
                                driver=manifest.run.driver)
            try:
                while proc.poll() is None:
                    state = watcher.poll()
                    if state.problem:
                        break
                    if state.last:
                        progress.update(int(state.last.get("Step", 0)), first)
                    time.sleep(0.25)
            finally:
                _kill(proc)
                progress.close()
                _keep_forced_restart(run_dir, watcher.poll())
                _record_piece(run_dir, watcher, started, t0, np, first, proc.returncode)
        state = watcher.poll()
        if resume and proc.returncode != 0 and not state.last:  # died before its first thermo line
            line = launch.first_error(run_dir / LOG, (run_dir / SCREEN).read_text(errors="replace"))
            if "restart" in line.lower() or "atoms correctly" in line:
                raise _UnreadableRestart(line)
        return _conclude(run_dir, manifest, watcher, proc, np=np, launcher=launcher, started=started, t0=t0,
                         first=first)
    except KeyboardInterrupt:
        raise _fail(run_dir, manifest, "interrupted") from None
    finally:
        signal.signal(signal.SIGTERM, previous)


def _record_piece(run_dir: Path, watcher: LogWatcher, started: str, t0: float, np: int, first: int, code) -> None:
    """One line in pieces.jsonl; a failure to write it (a full disk) never hides the run's own outcome."""
    last = watcher.poll().last
    try:
        add_piece(run_dir, {"started": started, "finished": now(), "np": np,
                            "wall_seconds": round(time.monotonic() - t0, 3), "from_step": first,
                            "to_step": int(last["Step"]) if last and "Step" in last else None, "exit_code": code,
                            "machine": machine()})
    except OSError as exc:
        log.warning("%s: could not record this piece's wall time in %s (%s)", run_dir, PIECES, exc)


FORCED_RESTART = "Forced restart written"
#: A resume deck with this line continues correctly from any step, not only from its scheduled restarts.
RESUMES_ANY_STEP = "granuflow: resumes from any step"
_FORCED = re.compile(r"^restart_forced_liggghts_(\d+)\.data$")


def _keep_forced_restart(run_dir: Path, state: LogState | None) -> int | None:
    """LIGGGHTS answers a SIGTERM (granuflow's own stop, scancel, a runner that died) with a restart at
    the step it stopped, restart_forced_liggghts_<step>.data. Kept as restart/forced.<step>.restart when
    the log confirms it (its warning, then the thermo line of that step) and the resume deck continues
    from any step, so a cut-off piece loses nothing; removed otherwise, never left looking like an output."""
    confirmed = state.last.get("Step") if state is not None else None
    written = state is not None and any(FORCED_RESTART in w for w in state.warnings)
    deck = run_dir / RESUME_DECK
    any_step = deck.exists() and RESUMES_ANY_STEP in deck.read_text()
    kept = None
    for p in sorted(Path(run_dir).glob("restart_forced_*")):
        m = _FORCED.match(p.name)
        step = int(m.group(1)) if m else None
        if kept is None and written and any_step and step is not None and step == confirmed and p.stat().st_size:
            (run_dir / "restart").mkdir(exist_ok=True)
            p.replace(run_dir / "restart" / f"forced.{step}.restart")
            kept = step
            log.info("%s: kept LIGGGHTS's restart at step %d (written when it was signalled)", run_dir, step)
        else:
            p.unlink(missing_ok=True)
    return kept


def _raise_interrupt(*_):
    raise KeyboardInterrupt


def _conclude(run_dir: Path, manifest: Manifest, watcher: LogWatcher, proc, *, np, launcher, started, t0,
              first) -> Completion:
    """Check what the finished engine left and write the completion marker last."""
    plan = manifest.run
    state = watcher.poll()
    if state.problem:
        raise _fail(run_dir, manifest, state.problem, state.problem_line)
    if proc.returncode != 0:
        line = launch.first_error(run_dir / LOG, (run_dir / SCREEN).read_text(errors="replace"))
        raise _fail(run_dir, manifest, f"LIGGGHTS exited with code {proc.returncode}", line)
    if "stopped" in state.markers:  # the coupled driver's answer to a SIGTERM (granuflow.fluid.run): exit 0
        step = int(state.markers["stopped"].get("step", 0))
        raise _fail(run_dir, manifest, f"the engine process ({plan.driver}) was signalled from outside granuflow and "
                    f"stopped at step {step} of {plan.max_steps} (it wrote its restart of that step and exited 0)",
                    state.last_line)
    bad = _check_expectations(state, manifest)
    if bad:
        raise _fail(run_dir, manifest, *bad)
    absent = [o for o in plan.outputs if not (run_dir / o).exists() or (run_dir / o).stat().st_size == 0]
    if absent:
        if any(FORCED_RESTART in w for w in state.warnings):  # LIGGGHTS's answer to a SIGTERM: exit 0
            step = int(state.last.get("Step", 0))
            raise _fail(run_dir, manifest, f"the liggghts process was signalled from outside granuflow and stopped "
                        f"at step {step} of {plan.max_steps} (LIGGGHTS wrote its restart of that step and exited 0, "
                        f"without {', '.join(absent)})", state.last_line)
        raise _fail(run_dir, manifest, f"LIGGGHTS finished but did not write {', '.join(absent)}", state.last_line)
    end = state.markers.get("end", {})
    record = Completion(
        scene=manifest.scene, point=manifest.point, config_hash=manifest.config.hash, granuflow=__version__,
        liggghts=state.version, np=np, launcher=launcher, started=started, finished=now(),
        wall_seconds=round(time.monotonic() - t0, 3), resumed_from_step=first,
        steps=int(state.last.get("Step", 0)) - plan.step_offset if state.last else None,
        end_reason=end.get("reason"),
        end_time=float(end["t"]) if "t" in end else int(end["step"]) * plan.timestep if "step" in end else None,
        markers=state.markers, warnings=sorted(set(state.warnings)) + _bed_warnings(run_dir, state, plan),
        outputs={o: sha256(run_dir / o) for o in plan.outputs})
    write_completion(run_dir, record)
    return record


#: A bed whose mean angular velocity stays below this fraction of the drum's does not follow the
#: wall (it rests as a lump while the wall slips under it): no granulation happens. Measured: see README.
MIN_BED_ROTATION = 0.1
#: The warning's words, which the report looks for in a run's completion record.
BED_NOT_FOLLOWING = "the bed does not follow the drum"


def _bed_warnings(run_dir: Path, state: LogState, plan) -> list[str]:
    """Warn (log and completion record) when a rotating bed does not follow the drum."""
    omega = plan.expect.get("bed_angular_velocity")
    if not omega or not state.bed_rotation:
        return []
    turns = np.asarray(state.bed_rotation)
    tail = turns[len(turns) // 4:]  # after spin-up
    ratio = float(np.mean(tail) / omega) if len(tail) else float("nan")
    if ratio < MIN_BED_ROTATION:
        text = (f"GRANUFLOW WARNING: {BED_NOT_FOLLOWING}: its mean angular velocity is {ratio:.3f} of "
                f"the drum's (below {MIN_BED_ROTATION}); the wall slips under a resting bed and nothing granulates")
        log.warning("%s: %s", run_dir, text)
        return [text]
    return []


def _kill(proc) -> None:
    if proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=10)
    except (ProcessLookupError, PermissionError):
        pass
    except Exception:  # noqa: BLE001
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
