"""The engine process of a coupled run: ``python -m granuflow.fluid.run -in DECK -log LOG [-var K V]``.

`granuflow run DIR` starts this module instead of the LIGGGHTS executable when the run's manifest
declares it as its driver (``run.driver``, scene `settle` backend `liggghts`); it takes the
same arguments as LIGGGHTS, so the runner's progress, watchdog, lock, completion record,
failure handling and resume apply unchanged:

- LIGGGHTS (through `granuflow.engine.library`) writes ``log.liggghts`` itself: its thermo lines
  (with the fluid's monitors as the columns gfdrag, gfcfl, gfeps), warnings, ERROR lines and
  run summaries ("Dangerous builds") are where the runner looks for them;
- the end marker ``GRANUFLOW end reason=floor|time_limit step=N t=T`` and a ``GRANUFLOW fluid``
  summary are LIGGGHTS ``print`` lines in the same log;
- a failure of the fluid (`FluidInstability`, a particle set that changed, ...) ends the process
  with code 1 after an ``ERROR: granuflow fluid: ...`` line in the log (LIGGGHTS's own errors
  are already there).

What to run is the run directory's ``coupling.json`` (written by the scene): the grid, the fluid
parameters, the schedule (steps, frames, restarts) and the stop criterion. Per coupling interval
the driver advances a `CoupledRun`; at each frame step it records the frame in ``dumps/frames.csv``
(LIGGGHTS writes the frame's atoms and pairs with its own ``dump`` commands); it stops once the
lowest particle surface comes within ``floor.clearance`` of the floor (``reason=floor``) or at the
last step (``reason=time_limit``), then runs ``in.finish.liggghts`` (final atoms and pairs) and
writes ``post/frames.csv`` and ``post/fluid.npz``.

Restart: every ``restart_every`` steps the fluid state (``restart/settle.N.fluid.npz``, written
first, atomically) and then LIGGGHTS's ``restart/settle.N.restart``. Resumed with
``-var restart_file restart/settle.N.restart`` (the runner's resume), it reads both. A SIGTERM
(the runner's stop, scancel, a SLURM walltime) ends the run after the coupling interval in progress,
with the pair written at that step and ``GRANUFLOW stopped step=N``: a piece cut off loses nothing.
"""

from __future__ import annotations

import csv
import json
import shutil
import signal
import sys
from pathlib import Path

from granuflow.errors import GranuflowError
from granuflow.fluid.coupling import CoupledRun, FluidParams
from granuflow.fluid.grid import Grid

COUPLING = "coupling.json"
#: LIGGGHTS's screen output (the driver's own stdout is the runner's screen.txt)
SCREEN = "screen.liggghts.txt"
FRAME_COLUMNS = ("step", "time", "atoms", "pairs", "bottom", "n_atoms")


def _args(argv: list[str]) -> tuple[str, str, dict[str, str]]:
    deck, log, variables = "in.liggghts", "log.liggghts", {}
    k = 0
    while k < len(argv):
        a = argv[k]
        if a == "-in":
            deck, k = argv[k + 1], k + 2
        elif a == "-log":
            log, k = argv[k + 1], k + 2
        elif a == "-echo":
            k += 2
        elif a == "-var":
            variables[argv[k + 1]] = argv[k + 2]
            k += 3
        else:
            raise SystemExit(f"granuflow.fluid.run: unknown argument {a!r} (takes -in, -log, -echo, -var)")
    return deck, log, variables


def _printable(text: str) -> str:
    """A LIGGGHTS `print` argument: no double quotes, no variable substitution, one line."""
    return " ".join(str(text).replace('"', "'").replace("$", "S").split())


def _read_frames(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _write_frames(path: Path, rows: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=FRAME_COLUMNS)
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)


class Driver:
    """One coupled run as `coupling.json` describes it (cwd = the run directory)."""

    def __init__(self, cfg: dict, deck: str, log: str, variables: dict[str, str]):
        self.cfg, self.deck, self.log, self.variables = cfg, deck, log, variables
        g = cfg["grid"]
        self.grid = Grid(tuple(g["lo"]), tuple(g["hi"]), g["zlo"], g["zhi"], tuple(g["n"]), tuple(g["periodic"]))
        f = cfg["fluid"]
        self.params = FluidParams(rho=f["rho"], mu=f["mu"], law=f["law"], gravity=tuple(f["gravity"]),
                                  every=f["every"], eps_min=f["eps_min"], kernel=f["kernel"])
        self.frames_index = Path(cfg["frames"]["index"])
        self.monitor = {"drag_number": 0.0, "cfl": 0.0, "eps_min": 1.0, "eps_clipped": 0, "divergence": 0.0}
        self.signalled = False

    def _signal(self, *_) -> None:
        self.signalled = True  # acted on between coupling intervals, where the fluid state is whole

    def _write_restart(self, run: CoupledRun, lmp) -> None:
        # the fluid state first; the LIGGGHTS file under a temporary name, renamed once complete:
        # a restart file the runner finds always is whole and has its fluid state
        run.save(self._name("fluid_state", run.step))
        final = Path(self._name("restart", run.step))
        tmp = final.with_name(f".{final.name}.tmp")
        lmp.command(f"write_restart {tmp}")
        tmp.replace(final)

    def _name(self, key: str, step: int) -> str:
        return self.cfg[key].format(step=step)

    def _frame_row(self, step: int, state) -> dict:
        bottom = float((state["x"][:, 1] - state["radius"]).min()) if len(state["id"]) else float("nan")
        return {"step": step, "time": repr(step * self.cfg["timestep"]),
                "atoms": self.cfg["frames"]["atoms"].format(step=step),
                "pairs": self.cfg["frames"]["pairs"].format(step=step), "bottom": repr(bottom),
                "n_atoms": len(state["id"])}

    def _thermo_commands(self) -> list[str]:
        m = self.monitor
        return [f"variable gfdrag equal {float(m['drag_number'])!r}", f"variable gfcfl equal {float(m['cfl'])!r}",
                f"variable gfeps equal {float(m['eps_min'])!r}"]

    def run(self, lmp) -> str:
        previous = signal.signal(signal.SIGTERM, self._signal)
        try:
            return self._run(lmp)
        finally:
            signal.signal(signal.SIGTERM, previous)

    def _run(self, lmp) -> str:
        cfg = self.cfg
        resume = "restart_file" in self.variables
        frames: list[dict] = []
        if resume:
            lmp.command(f"variable restart_file string {self.variables['restart_file']}")
        else:  # a fresh start: no frame of an earlier attempt may stay behind
            for p in Path(cfg["frames"]["atoms"]).parent.glob("settle.*"):
                p.unlink()
            self.frames_index.unlink(missing_ok=True)
        lmp.file(self.deck)
        run = CoupledRun(lmp, self.grid, self.params)
        run.setup()
        k = self.params.every
        if resume:
            run.restore(self._name("fluid_state", run.step))
            frames = [r for r in _read_frames(self.frames_index) if int(r["step"]) <= run.step]
        if run.step % cfg["dump_every"] == 0 and not any(int(r["step"]) == run.step for r in frames):
            frames.append(self._frame_row(run.step, run.state))
        _write_frames(self.frames_index, frames)
        floor_y, clearance = cfg["floor"]["y"], cfg["floor"]["clearance"]
        steps, dump_every, restart_every = cfg["steps"], cfg["dump_every"], cfg["restart_every"]
        peak = {"drag_number": 0.0, "cfl": 0.0, "eps_clipped": 0, "divergence": 0.0}
        eps_low = 1.0
        reason = "time_limit"
        while run.step < steps:
            nxt = run.step + k
            post = nxt % dump_every == 0 or (restart_every and nxt % restart_every == 0) or nxt >= steps
            rec = run.advance(1, commands=self._thermo_commands(), post=bool(post))[-1]
            self.monitor = {"drag_number": rec.drag_number, "cfl": rec.cfl, "eps_min": rec.eps_min,
                            "eps_clipped": rec.eps_clipped, "divergence": rec.divergence}
            for key in peak:
                peak[key] = max(peak[key], self.monitor[key])
            eps_low = min(eps_low, rec.eps_min)
            st = run.state
            if run.step % dump_every == 0:
                frames.append(self._frame_row(run.step, st))
                _write_frames(self.frames_index, frames)
            if float((st["x"][:, 1] - st["radius"]).min()) - floor_y <= clearance:
                reason = "floor"
                break
            if restart_every and run.step < steps and (self.signalled or run.step % restart_every == 0):
                self._write_restart(run, lmp)
            if self.signalled and run.step < steps:
                lmp.command(f'print "GRANUFLOW stopped signal=TERM step={run.step}"')
                return "signal"
        t = run.step * cfg["timestep"]
        out = cfg["outputs"]
        Path(out["fluid"]).parent.mkdir(parents=True, exist_ok=True)
        run.save(out["fluid"])
        shutil.copyfile(self.frames_index, out["frames"])
        lmp.commands([
            f'print "GRANUFLOW fluid cells={self.grid.n[0]}x{self.grid.n[1]} drag_number_max={peak["drag_number"]:.4g} '
            f'cfl_max={peak["cfl"]:.4g} eps_min={eps_low:.4g} eps_clipped_max={peak["eps_clipped"]} '
            f'divergence_max={peak["divergence"]:.3g} frames={len(frames)}"',
            f'print "GRANUFLOW end reason={reason} step={run.step} t={t!r}"',
        ])
        lmp.file(cfg["finish"])
        return reason


def _already_has_error(log: Path) -> bool:
    try:
        return any(line.lstrip().startswith("ERROR") for line in log.read_text(errors="replace").splitlines())
    except OSError:
        return False


def main(argv: list[str] | None = None) -> int:
    from granuflow.engine.library import Library

    deck, log, variables = _args(sys.argv[1:] if argv is None else argv)
    try:
        cfg = json.loads(Path(COUPLING).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        print(f"ERROR: granuflow fluid: cannot read {COUPLING} ({exc}); re-render the run", flush=True)
        return 1
    driver = Driver(cfg, deck, log, variables)
    lmp = None
    try:
        lmp = Library(".", log=log, screen=SCREEN)
        reason = driver.run(lmp)
        lmp.close()
        print(f"granuflow fluid: ended by {reason}", flush=True)
        return 0
    except (GranuflowError, OSError) as exc:
        if lmp is not None:
            lmp.close()  # LIGGGHTS flushes and closes its log first
        text = f"ERROR: granuflow fluid: {_printable(exc)}"
        if not _already_has_error(Path(log)):
            with open(log, "a") as fh:
                fh.write(text + "\n")
        print(text, flush=True)
        return 1


if __name__ == "__main__":
    sys.exit(main())
