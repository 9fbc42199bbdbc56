"""Engine job resources (granuflow.engine.resources): task layout from engine.np, walltime and memory from
particles x steps at the measured rates; and srun inside a SLURM step (granuflow.engine.launch)."""

from __future__ import annotations

import shutil

import pytest
from conftest import SMOKE_FILL, SMOKE_LIQUID, STUDY

from granuflow import config
from granuflow.engine import launch
from granuflow.engine import resources as res
from granuflow.errors import ConfigError, EngineError


@pytest.fixture(scope="module")
def study():
    return config.load(STUDY)


def test_one_rank_is_one_task_of_one_cpu_without_mpi():
    # the plugin refuses mpi with tasks = 1, and runs such a job inside `srun -n1 -c1`
    assert res.slurm_tasks(1) == {"tasks": 1, "cpus_per_task": 1, "nodes": 1}


@pytest.mark.parametrize("np", [2, 4, 64])
def test_np_ranks_are_np_tasks_of_one_cpu_launched_by_srun(np):
    # cpus_per_task = 1: with threads = np the plugin would ask for np^2 CPUs
    assert res.slurm_tasks(np) == {"tasks": np, "cpus_per_task": 1, "nodes": 1, "mpi": "srun"}


def test_bad_np_is_refused():
    with pytest.raises(ConfigError, match="engine.np"):
        res.slurm_tasks(0)


def test_study_counts_and_steps(study):
    """The study's counts (README): f = 4 % 7313 particles, 16 % 29250; 10 revolutions at 36 rpm."""
    assert res.work(study, "fill", 0.04).particles == 7313
    assert res.work(study, "granulate", 0.16).particles == 29250
    assert res.work(study, "granulate", 0.04).steps == 3333334  # 16.7 s / 5e-6 s + the wetting step
    assert res.work(study, "fill", 0.04).steps == 200000  # settle_time 1 s
    sieve = res.work(study, "sieve", 0.16)
    assert sieve.particles == 4 * 29250 and sieve.steps == 400000  # 4 drum slabs, time_limit 2 s


def test_estimate_matches_the_measured_rates(study):
    """docs/bench/scaling.md (10000 steps of the study's granulate deck, quiet machine): one rank 1.82e6
    particle-steps/s at f = 4 %, 1.17e6 at 16 %; two ranks 3.09e6 and 2.20e6. The model within 5 % on one
    rank; on two at most 2 % above and 12 % below (the lowest measured rank efficiency)."""
    for fill, measured in ((0.04, 1.82e6), (0.16, 1.17e6)):
        assert res.rate(1, res.work(study, "granulate", fill).particles) == pytest.approx(measured, rel=0.05)
    for fill, measured in ((0.04, 3.09e6), (0.16, 2.20e6)):
        assert 0.88 * measured < res.rate(2, res.work(study, "granulate", fill).particles) < 1.02 * measured
    # 10 revolutions at f = 16 % on 2 ranks: 12.6 h at the measured rate; the model's is longer
    large = res.work(study, "granulate", 0.16)
    assert 12.3 < res.engine_seconds(large, 2) / 3600 < 14.5
    assert res.runtime_minutes(large, 2) > 1.4 * res.engine_seconds(large, 2) / 60


def test_runtime_formula(study):
    w = res.work(study, "granulate", 0.16)
    expected = 5 + 1.5 * w.particle_steps / res.rate(2, w.particles) / 60
    assert res.runtime_minutes(w, 2) == int(expected) + 1
    assert res.runtime_minutes(w, 2, attempt=3) == 3 * res.runtime_minutes(w, 2)  # retries ask for more
    assert res.runtime_minutes(w, 2) < res.runtime_minutes(w, 1)


def test_ranks_beyond_the_particles_add_nothing(study):
    w = res.work(study, "granulate", 0.04)  # 7313 particles: at most 3.7 ranks' worth
    assert res.rate(8, w.particles) == res.rate(64, w.particles) == pytest.approx(
        res.rate(1, w.particles) * res.RANK_EFFICIENCY * 7313 / 2000)
    assert res.rate(2, w.particles) == pytest.approx(2 * res.RANK_EFFICIENCY * res.rate(1, w.particles))


def test_short_jobs_ask_for_the_minimum(smoke_study):
    w = res.work(smoke_study, "granulate", SMOKE_FILL)
    assert res.runtime_minutes(w, 1) == res.MIN_MINUTES


def test_memory(study):
    w = res.work(study, "sieve", 0.16)
    job = res.job(study, "sieve", 0.16, 2)
    assert job["mem_mb"] == 1000 + 2 * 200 + 500  # 117000 particles x 4 kB = 468 MB, rounded up
    assert job["mem_mb_per_cpu"] == job["mem_mb"] // 2
    assert res.mem_mb(w, 2) % 100 == 0
    # measured: the whole job of a smoke engine run peaks at ~0.6 GB (sacct MaxRSS: snakemake + runner + engine)
    assert res.job(study, "fill", 0.04, 1)["mem_mb"] >= 1000


def test_job_holds_every_resource(study):
    job = res.job(study, "granulate", 0.08, 2, attempt=2)
    assert set(job) == {"tasks", "cpus_per_task", "nodes", "mpi", "runtime", "mem_mb", "mem_mb_per_cpu"}
    assert job["runtime"] == 2 * res.runtime_minutes(res.work(study, "granulate", 0.08), 2)


def test_settle_jobs_ask_for_one_rank_and_their_measured_time(study):
    """The settle scene's driver runs one rank: np = 4 must not ask for 4 tasks. Its estimate at
    f = 4 % reproduces the measured ~30 min per point (docs/settling.md), times the 1.5 margin."""
    job = res.job(study, "settle", 0.04, 4)
    assert job["tasks"] == 1 and "mpi" not in job
    w = res.work(study, "settle", 0.04)
    assert w.particles == study.counts(0.04).fines + study.counts(0.04).seeds
    assert 25 * 60 < res.engine_seconds(w, 1) < 35 * 60
    assert res.job(study, "settle", 0.16, 4)["runtime"] > 2 * 60  # the analysis default (60 min) would kill it


def test_unknown_scene_is_refused(study):
    with pytest.raises(ConfigError, match="no run-time estimate"):
        res.work(study, "report", 0.04)


def test_study_table_sums_the_sweep(study):
    rows = res.study_table(study, 2)
    assert len(rows) == 3 * 4
    assert sum(r["jobs"] for r in rows) == 3 + 6 + 6 + 6
    total = sum(r["core_hours"] for r in rows)
    assert 180 < total < 195  # README "HPC (SLURM)": ~186 core-hours at np = 2 and 4
    twice = config.Study(config.validate({**study.cfg, "sweep": {**study.cfg["sweep"], "replicates": 2}}, "x"))
    rows2 = res.study_table(twice, 2)
    assert sum(r["jobs"] for r in rows2) == 2 * (3 + 6 + 6 + 6)
    assert sum(r["core_hours"] for r in rows2) == pytest.approx(2 * total)


@pytest.mark.engine
@pytest.mark.skipif(shutil.which("liggghts") is None, reason="LIGGGHTS not installed")
def test_sieve_estimate_bounds_the_rendered_deck(smoke_study, granulate_run, tmp_path):
    """The estimate reads the config only; the rendered sieve deck has the same steps and at most its particles."""
    from granuflow.rundir import read_manifest
    from granuflow.scenes.render import Point, render

    out = tmp_path / "sieve"
    render(smoke_study, "sieve", Point(SMOKE_FILL, SMOKE_LIQUID), out, source=granulate_run)
    manifest = read_manifest(out)
    w = res.work(smoke_study, "sieve", SMOKE_FILL)
    assert w.steps == manifest.run.max_steps
    assert manifest.info["particles"] <= w.particles
    rotation = read_manifest(granulate_run).run.max_steps
    assert res.work(smoke_study, "granulate", SMOKE_FILL).steps == rotation + 1


# ---------------------------------------------------------------- srun inside SLURM (launch.slurm_options)

def test_srun_overlaps_inside_a_job_step():
    """Inside the plugin's `srun -n1 -c1` step a plain `srun -n 1` waits forever for the step's CPU."""
    assert launch.slurm_options("srun", {"SLURM_JOB_ID": "7", "SLURM_STEP_ID": "0"}) == ["--overlap"]


def test_srun_as_is_in_the_batch_step_and_outside_slurm():
    assert launch.slurm_options("srun", {"SLURM_JOB_ID": "7"}) == []  # the plugin's MPI jobs
    assert launch.slurm_options("srun", {}) == []


def test_mpirun_without_the_allocation_is_refused_with_the_fix():
    stripped = {"SLURM_JOB_ID": "7"}  # what the plugin leaves of SLURM_* in a job
    with pytest.raises(EngineError, match="engine.launcher: srun"):
        launch.slurm_options("mpirun", stripped)
    assert launch.slurm_options("mpirun", {"SLURM_JOB_ID": "7", "SLURM_NODELIST": "n1"}) == []  # plain sbatch
    assert launch.slurm_options("mpirun", {}) == []
