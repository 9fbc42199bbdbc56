"""`granuflow run DIR`: run a rendered deck to completion, or stop with the log line that says why.

Scene-agnostic: everything it needs is in the run directory's manifest (granuflow.rundir).
Guarantees: the completion marker (run.complete.json) is written last, after every
declared output exists and is non-empty; a failed run leaves no
outputs in post/, a run.failed.json with the reason, and its restart files, so that
running it again resumes from the last restart instead of starting over.
"""

from __future__ import annotations

import json
import logging
import os
import re
import shutil
import signal
import sys
import time
from pathlib import Path

from granuflow import __version__
from granuflow.engine import launch
from granuflow.engine.logwatch import LogState, LogWatcher
from granuflow.errors import DeckError, EngineError
from granuflow.rundir import (
    COMPLETE,
    FAILED,
    Completion,
    Manifest,
    now,
    read_completion,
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
    has_restart = latest_restart(run_dir) is not None
    keep = manifest.run.resume_keeps if has_restart else ()
    _clear_outputs(run_dir, keep)
    (run_dir / FAILED).write_text(json.dumps({"scene": manifest.scene, "reason": reason, "log_line": line,
                                              "at": now()}, indent=2) + "\n")
    hint = f"; restart files kept: `granuflow run {run_dir}` resumes" if has_restart else ""
    quoted = f"\n  log: {line}" if line else ""
    return EngineError(f"{manifest.scene} run in {run_dir} failed: {reason}{hint}{quoted}")


def _check_expectations(state: LogState, manifest: Manifest) -> tuple[str, str] | None:
    expect = manifest.run.expect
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
        fresh: bool = False) -> dict:
    """Run the deck in `run_dir`; return the completion record. Raises EngineError/DeckError."""
    run_dir = Path(run_dir)
    manifest = read_manifest(run_dir)
    plan = manifest.run
    np = np or plan.np
    launcher = launcher or plan.launcher
    if (run_dir / COMPLETE).exists() and not force:
        log.info("%s already complete (%s); use --force to run it again", run_dir, COMPLETE)
        return read_completion(run_dir)
    launch.command("in.liggghts", np=np, launcher=launcher)  # missing engine/launcher fails here, before any change
    if not os.access(run_dir, os.W_OK):
        raise DeckError(f"cannot write into {run_dir}; fix its permissions or render the deck elsewhere")

    keeps = plan.resume_keeps
    # A restart file is complete once the log shows a later thermo line (LIGGGHTS writes restarts
    # before thermo output): one cut short by a kill mid-write is never resumed from.
    last_step = LogWatcher(run_dir / LOG).poll().last.get("Step") if (run_dir / LOG).exists() else None
    upto = int(last_step) if last_step is not None else None
    resume = latest_restart(run_dir, upto) if plan.resumable and not (fresh or force) else None
    if resume and not all((run_dir / k).exists() for k in keeps):
        log.warning("%s: restart files found but %s missing; starting over", run_dir, ", ".join(keeps))
        resume = None
    if not resume:
        shutil.rmtree(run_dir / "restart", ignore_errors=True)
    _clear_outputs(run_dir, keeps if resume else [])
    for sub in ("post", "restart", "dumps"):
        (run_dir / sub).mkdir(exist_ok=True)

    total = int(plan.max_steps)
    variables: dict[str, object] = {}
    deck, first = "in.liggghts", 0
    if resume:
        path, first = resume
        deck = "in.resume.liggghts"
        variables = {"restart_file": path.relative_to(run_dir).as_posix()}
        log.info("resuming %s from %s (step %d of %d)", run_dir, path.name, first, total)
    (run_dir / LOG).unlink(missing_ok=True)

    watcher = LogWatcher(run_dir / LOG, plan.vmax_limit)
    progress = _Progress(total, plan.timestep, f"{manifest.scene} {run_dir.name}")
    started, t0 = now(), time.monotonic()
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)  # scancel / Snakemake send SIGTERM
    try:
        with open(run_dir / SCREEN, "w") as screen:
            proc = launch.start(deck, run_dir, np=np, launcher=launcher, variables=variables, log=LOG, stdout=screen)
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
        return _conclude(run_dir, manifest, watcher, proc, np=np, launcher=launcher, started=started, t0=t0,
                         first=first)
    except KeyboardInterrupt:
        raise _fail(run_dir, manifest, "interrupted") from None
    finally:
        signal.signal(signal.SIGTERM, previous)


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
    bad = _check_expectations(state, manifest)
    if bad:
        raise _fail(run_dir, manifest, *bad)
    absent = [o for o in plan.outputs if not (run_dir / o).exists() or (run_dir / o).stat().st_size == 0]
    if absent:
        raise _fail(run_dir, manifest, f"LIGGGHTS finished but did not write {', '.join(absent)}", state.last_line)
    end = state.markers.get("end", {})
    record = Completion(
        scene=manifest.scene, point=manifest.point, config_hash=manifest.config.hash, granuflow=__version__,
        liggghts=state.version, np=np, launcher=launcher, started=started, finished=now(),
        wall_seconds=round(time.monotonic() - t0, 3), resumed_from_step=first,
        steps=int(state.last.get("Step", 0)) if state.last else None,
        end_reason=end.get("reason"),
        end_time=float(end["t"]) if "t" in end else int(end["step"]) * plan.timestep if "step" in end else None,
        markers=state.markers, warnings=sorted(set(state.warnings)),
        outputs={o: sha256(run_dir / o) for o in plan.outputs})
    write_completion(run_dir, record)
    return record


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
