"""What one engine job asks a batch scheduler for: tasks and CPUs from ``engine.np``, walltime and
memory from the scene's work (particles x steps) at the measured engine rates.

The workflow (workflow/rules/common.smk) gives these to snakemake-executor-plugin-slurm. The estimate
(README, "HPC (SLURM)")::

    minutes = SETUP_MINUTES + SAFETY * cost(scene) * particles * steps / rate / 60
    rate    = RATE_REF * (min(particles, PARTICLES_MEASURED_MAX) / PARTICLES_REF)^RATE_EXPONENT
              * (1 if np == 1 else RANK_EFFICIENCY * min(np, max(1, particles / MIN_PARTICLES_PER_RANK)))
    mem_mb  = JOB_BASE_MB + np * RANK_BASE_MB + particles * MB_PER_PARTICLE

The rate model is `granuflow bench scaling` fitted on the study's beds (docs/bench/scaling.md).

minutes rounded up, at least MIN_MINUTES, times the attempt: a retry after a TIMEOUT asks for more
time, and the fill, granulate, sieve and settle scenes resume from their restart files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from granuflow.config import Study
from granuflow.errors import ConfigError
from granuflow.geometry.sieve import cell_periods

#: One rank's particle-steps/s of the granulate deck falls with the bed size (docs/bench/scaling.md,
#: 2026-12-15, quiet machine): 1.82e6 at 7313 particles (f = 4 %), 1.52e6 at 14625, 1.17e6 at 29250;
#: fitted rate = RATE_REF (N / PARTICLES_REF)^RATE_EXPONENT, held at its value at the largest measured
#: bed above it (not extrapolated: the sieve's tiled beds reach 117000).
RATE_REF = 1.84e6
PARTICLES_REF = 7313
RATE_EXPONENT = -0.316
PARTICLES_MEASURED_MAX = 29250
#: 2 ranks ran at 0.85 (f = 4 %), 0.93 and 0.94 (16 %) x twice one rank's rate: the lowest is taken
#: (a walltime must not be short); beyond 2 ranks nothing is measured and the same is assumed.
RANK_EFFICIENCY = 0.85
#: Assumption: ranks beyond one per this many particles add no speed (domain decomposition of a
#: thin drum slice; communication dominates on smaller sub-domains).
MIN_PARTICLES_PER_RANK = 2000
#: Cost of a particle-step relative to the granulate scene. Sieve: measured 1.6x on the smoke case
#: (0.94e6 vs 1.5e6 particle-steps/s: every particle near a wire mesh), taken as 2. Settle (embedded
#: fluid, liggghts backend): the f = 4 % bed, 0.02 s in 24 s on one core (1.22e6 particle-steps/s
#: with the fluid, docs/settling.md), 1.5x.
SCENE_COST = {"fill": 1.0, "granulate": 1.0, "sieve": 2.0, "settle": 1.5}
#: Scenes that run on one rank whatever engine.np says (the settle scene's coupled driver).
ONE_RANK = ("settle",)


def ranks(scene: str, np: int) -> int:
    """The ranks ``scene`` runs on when the config asks for ``np``."""
    return 1 if scene in ONE_RANK else np
SAFETY = 1.5
SETUP_MINUTES = 5  # job start, snakemake in the job, render, final dumps
MIN_MINUTES = 10
#: Memory. Measured peak RSS of LIGGGHTS on one rank: 80 MB with 29250 particles (fill, f = 16 %),
#: 62 MB with 681 (smoke sieve), i.e. ~0.6 kB per particle; the job's snakemake + granuflow
#: processes ~0.3 GB. Bridges, pair dumps and neighbour lists get a 7x margin.
JOB_BASE_MB = 1000
RANK_BASE_MB = 200
MB_PER_PARTICLE = 0.004
#: Scenes whose job holds more than LIGGGHTS (settle: the Python fluid driver and LIGGGHTS as a
#: library in one process, unmeasured): at least the analysis jobs' default.
MIN_MB = {"settle": 2000}

ENGINE_SCENES = tuple(SCENE_COST)


@dataclass(frozen=True)
class Work:
    """The engine work of one run: its largest particle count and its step count."""

    scene: str
    particles: int
    steps: int

    @property
    def particle_steps(self) -> float:
        return float(self.particles) * self.steps


def sieve_steps(study: Study) -> int:
    """Steps of the sieve scene's time limit (as granuflow.scenes.sieve renders them)."""
    cfg, dt = study["sieve"], study["simulation"]["timestep"]
    chunk = max(1, round(cfg["check_interval"] / dt))
    return chunk * max(1, math.ceil(cfg["time_limit"] / (chunk * dt)))


def work(study: Study, scene: str, fill: float) -> Work:
    """Particles and steps of ``scene`` at fill level ``fill``, from the config alone (no run needed).

    The sieve bed is the drum slab tiled to the smallest cell that fits every configured sieve (an
    upper bound: the scene may leave out sieves the bed cannot reach)."""
    counts = study.counts(fill)
    n = counts.fines + counts.seeds
    if scene == "fill":
        return Work(scene, n, study.settle_steps())
    if scene == "granulate":
        return Work(scene, n, study.granulate_steps() + 1)  # + the wetting step
    if scene == "sieve":
        cfg = study["sieve"]
        copies = cell_periods(cfg["apertures"], study["drum"]["thickness"], cfg["wire_tolerance"])
        return Work(scene, n * copies, sieve_steps(study))
    if scene == "settle":  # one drum slab in the column (the liggghts backend)
        from granuflow.scenes.settle_liggghts import timing

        return Work(scene, n, timing(study).steps)
    raise ConfigError(f"no run-time estimate for scene '{scene}'; engine scenes: {', '.join(ENGINE_SCENES)}")


def rate(np: int, particles: int) -> float:
    """Estimated particle-steps/s on ``np`` ranks."""
    if np < 1:
        raise ConfigError(f"engine.np must be >= 1, got {np}")
    one = RATE_REF * (min(max(particles, 1), PARTICLES_MEASURED_MAX) / PARTICLES_REF) ** RATE_EXPONENT
    return one if np == 1 else one * RANK_EFFICIENCY * min(np, max(1.0, particles / MIN_PARTICLES_PER_RANK))


def engine_seconds(w: Work, np: int) -> float:
    """Expected engine time of ``w`` on ``np`` ranks, without the safety factor."""
    return SCENE_COST[w.scene] * w.particle_steps / rate(np, w.particles)


def runtime_minutes(w: Work, np: int, attempt: int = 1) -> int:
    """Walltime to ask for, in minutes (SLURM's --time)."""
    minutes = math.ceil(SETUP_MINUTES + SAFETY * engine_seconds(w, np) / 60)
    return max(MIN_MINUTES, minutes) * max(1, attempt)


def mem_mb(w: Work, np: int) -> int:
    """Memory of the whole job in MB, rounded up to 100 MB."""
    mb = max(JOB_BASE_MB + np * RANK_BASE_MB + w.particles * MB_PER_PARTICLE, MIN_MB.get(w.scene, 0))
    return int(math.ceil(mb / 100.0) * 100)


def slurm_tasks(np: int) -> dict:
    """Task layout for snakemake-executor-plugin-slurm: ``np`` tasks of one CPU each on one node.

    np >= 2 is an MPI job (``mpi: srun``): the plugin runs the job's command in the batch step and
    granuflow's ``srun -n np`` starts the ranks. np = 1 may not carry ``mpi`` (the plugin refuses
    it): the plugin runs the command inside ``srun -n1 -c1`` (step 0), and granuflow's ``srun``
    shares that step's CPU (``--overlap``, granuflow.engine.launch). ``cpus_per_task: 1`` because the
    plugin would otherwise ask for ``threads`` CPUs per task (np^2 CPUs for np tasks)."""
    if np < 1:
        raise ConfigError(f"engine.np must be >= 1, got {np}")
    layout = {"tasks": np, "cpus_per_task": 1, "nodes": 1}
    if np >= 2:
        layout["mpi"] = "srun"
    return layout


def job(study: Study, scene: str, fill: float, np: int, attempt: int = 1) -> dict:
    """Every resource of one engine job: the task layout, runtime (min), mem_mb and mem_mb_per_cpu."""
    np = ranks(scene, np)
    w = work(study, scene, fill)
    mem = mem_mb(w, np)
    return {**slurm_tasks(np), "runtime": runtime_minutes(w, np, attempt), "mem_mb": mem,
            "mem_mb_per_cpu": int(math.ceil(mem / np))}


def study_table(study: Study, np: int) -> list[dict]:
    """Per engine job of the whole sweep: particles, steps, expected hours, walltime asked, core-hours."""
    rows = []
    liquids = study["sweep"]["liquid_contents"]
    for fill in study["sweep"]["fill_levels"]:
        for scene in ENGINE_SCENES:
            n = ranks(scene, np)
            w = work(study, scene, fill)
            hours = engine_seconds(w, n) / 3600
            count = (1 if scene == "fill" else len(liquids)) * study["sweep"]["replicates"]
            rows.append({"scene": scene, "fill": fill, "jobs": count, "particles": w.particles, "steps": w.steps,
                         "hours": hours, "runtime_min": runtime_minutes(w, n), "mem_mb": mem_mb(w, n),
                         "core_hours": hours * n * count, "np": n})
    return rows
