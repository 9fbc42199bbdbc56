"""Build and start the LIGGGHTS command line (mpirun or srun)."""

from __future__ import annotations

import ctypes.util
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

from granuflow.errors import EngineError

ENGINE = "liggghts"
LAUNCHERS = ("mpirun", "srun", "none")
INSTALL_HINT = "install it with `apt-get install -y liggghts openmpi-bin` (the README's quick-start commands do this)"


def find_engine() -> str:
    """The LIGGGHTS executable: $GRANUFLOW_LIGGGHTS if set, else `liggghts` on PATH."""
    name = os.environ.get("GRANUFLOW_LIGGGHTS") or ENGINE
    exe = shutil.which(name)
    if not exe:
        raise EngineError(f"LIGGGHTS executable '{name}' not found; {INSTALL_HINT}")
    return exe


def driver_command(driver: str, deck: str | Path, *, np: int = 1, variables: dict[str, object] | None = None,
                   log: str = "log.liggghts") -> list[str]:
    """The argv of a Python engine process (a run whose manifest declares a driver, e.g. the coupled
    settle run, granuflow.fluid.run): LIGGGHTS's own arguments, one rank, no MPI launcher."""
    if not driver.startswith("granuflow.") or not all(p.isidentifier() for p in driver.split(".")):
        raise EngineError(f"driver '{driver}' is not a granuflow module; re-render the run")
    if np != 1:
        raise EngineError(f"this run's driver ({driver}) runs LIGGGHTS as a library on one rank; drop --np {np}")
    if not (ctypes.util.find_library("liggghts") or os.environ.get("GRANUFLOW_LIBLIGGGHTS")):
        raise EngineError(f"the LIGGGHTS library (libliggghts.so.3) is not installed; {INSTALL_HINT}")
    argv = [*single_rank_prefix(), sys.executable, "-m", driver, "-in", str(deck), "-log", log, "-echo", "none"]
    for key, value in (variables or {}).items():
        argv += ["-var", str(key), str(value)]
    return argv


def command(deck: str | Path, *, np: int = 1, launcher: str = "mpirun",
            variables: dict[str, object] | None = None, log: str = "log.liggghts",
            driver: str | None = None) -> list[str]:
    """The argv that runs ``deck`` on ``np`` ranks (with ``driver``: `driver_command`). Paths are
    relative to the run directory."""
    if driver:
        return driver_command(driver, deck, np=np, variables=variables, log=log)
    if launcher not in LAUNCHERS:
        raise EngineError(f"launcher '{launcher}' unknown; use one of {', '.join(LAUNCHERS)}")
    if np < 1:
        raise EngineError(f"--np must be >= 1, got {np}")
    # No "-screen none": LIGGGHTS 3.8.0 segfaults reading an STL mesh when screen is NULL.
    argv = [find_engine(), "-in", str(deck), "-log", log, "-echo", "none"]
    for key, value in (variables or {}).items():
        argv += ["-var", str(key), str(value)]
    if launcher == "mpirun":
        mpirun = shutil.which("mpirun")
        if not mpirun:
            raise EngineError(f"'mpirun' not found on PATH; {INSTALL_HINT}")
        slurm_options("mpirun")
        # --bind-to none: OpenMPI pins every 1-rank job to core 0, so concurrent jobs would share it.
        return [mpirun, "--bind-to", "none", "-np", str(np), *argv]
    if launcher == "srun":
        srun = shutil.which("srun")
        if not srun:
            raise EngineError("'srun' not found on PATH; use --launcher mpirun outside SLURM")
        return [srun, *slurm_options("srun"), "-n", str(np), *argv]
    if np != 1:
        raise EngineError("--launcher none runs a single rank; use mpirun or srun for --np > 1")
    return [*single_rank_prefix(), *argv]


def single_rank_prefix(env=None) -> list[str]:
    """What starts a one-rank MPI program (LIGGGHTS, or a Python process holding its library) without a
    launcher: nothing, except inside a SLURM job step, where such a program initialises MPI only once
    per step (measured: the second one exits with "Local abort before MPI_INIT completed"); there
    ``srun --overlap -n 1`` gives it a step of its own on the step's CPUs."""
    env = os.environ if env is None else env
    return ["srun", "--overlap", "-n", "1"] if env.get("SLURM_STEP_ID") and shutil.which("srun") else []


def slurm_options(launcher: str, env=None) -> list[str]:
    """Extra launcher options where granuflow runs inside a SLURM job (none elsewhere).

    srun inside a job step (SLURM_STEP_ID set), such as the ``srun -n1 -c1`` in which Snakemake's SLURM
    executor runs every job without an ``mpi`` resource: that step holds the job's CPUs, and a plain
    ``srun -n 1`` waits for them forever without a word; ``--overlap`` shares them. In the batch step
    (the executor's MPI jobs) srun needs nothing. mpirun in a job whose environment lost the allocation
    (the executor keeps SLURM_JOB_ID but drops SLURM_NODELIST) cannot find its hosts: refused here
    with the fix instead of OpenMPI's ras_base_allocate error."""
    env = os.environ if env is None else env
    if launcher == "srun":
        return ["--overlap"] if env.get("SLURM_STEP_ID") else []
    if launcher == "mpirun" and env.get("SLURM_JOB_ID") and not (env.get("SLURM_NODELIST")
                                                                 or env.get("SLURM_JOB_NODELIST")):
        raise EngineError("mpirun cannot start ranks in this SLURM job (its environment has SLURM_JOB_ID but no "
                          "SLURM_NODELIST, as in Snakemake's SLURM executor); set engine.launcher: srun")
    return []


def environment() -> dict[str, str]:
    env = dict(os.environ)
    # Containers and CI run as root; OpenMPI refuses that without these.
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    env.setdefault("OMPI_MCA_rmaps_base_oversubscribe", "1")
    return env


def start(deck: str | Path, cwd: str | Path, *, stdout=subprocess.DEVNULL, **kwargs) -> subprocess.Popen:
    """Start LIGGGHTS in ``cwd`` in its own process group; the caller watches the log and waits."""
    argv = command(deck, **kwargs)
    return subprocess.Popen(argv, cwd=cwd, env=environment(), stdout=stdout, stderr=subprocess.STDOUT,
                            text=True, errors="replace", start_new_session=True, preexec_fn=_die_with_parent)


def _die_with_parent() -> None:
    """In the child before exec: SIGTERM when the runner dies, even by SIGKILL (Linux prctl
    PR_SET_PDEATHSIG), so that no engine outlives the run that watches it; mpirun and srun pass
    the SIGTERM on to their ranks."""
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG = 1


def run_blocking(deck: str | Path, cwd: str | Path, **kwargs) -> subprocess.CompletedProcess:
    """Run LIGGGHTS to completion (for small scenes and tests); raise EngineError on failure."""
    argv = command(deck, **kwargs)
    proc = subprocess.run(argv, cwd=cwd, env=environment(), capture_output=True, text=True, errors="replace")
    if proc.returncode != 0:
        log = Path(cwd) / kwargs.get("log", "log.liggghts")
        raise EngineError(f"LIGGGHTS exited with {proc.returncode}: {first_error(log, proc.stdout)}")
    return proc


def first_error(log: Path, fallback: str = "") -> str:
    """The first line of a LIGGGHTS log (or fallback text) that explains a failure."""
    text = log.read_text(errors="replace") if log.exists() else ""
    for source in (text, fallback):
        for line in source.splitlines():
            if line.startswith("ERROR") or "ERROR:" in line:
                return line.strip()
    tail = (text or fallback).strip().splitlines()
    return tail[-1].strip() if tail else "no output"
