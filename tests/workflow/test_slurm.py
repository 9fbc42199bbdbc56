"""The workflow under SLURM, through the shipped profile (workflow/profiles/slurm) and
snakemake-executor-plugin-slurm, as a cluster user runs it.

Without a scheduler: the study's DAG plans with the slurm profile (every engine job's resources from
engine.np and the walltime estimate). With GRANUFLOW_TEST_SLURM=1 (set by .ci/run; root on Debian): a
real single-node SLURM on localhost (scripts/slurm-up.sh: slurm-wlm, munge, mariadb + slurmdbd for sacct)
runs the smoke sweep with np = 1 and np = 2, each engine job checked in sacct (one liggghts step with
NTasks = np) and in its run.complete.json; a granulate job killed at its walltime (TIMEOUT) is retried by
the profile and resumes from its restart files. Every snakemake runs under `timeout -s KILL`: a hang fails
here, not at CI's limit. Measured on 2 cores: ~7 min for the SLURM part (README "Run times").
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import ROOT, SMOKE, STUDY

from granuflow import config
from granuflow.engine import launch, resources
from granuflow.io.loop_log import loops

PROFILE = ROOT / "workflow" / "profiles" / "slurm"
SNAKEFILE = ROOT / "Snakefile"
MARK = "# written by granuflow scripts/slurm-up.sh"
#: seconds one snakemake run through SLURM may take before it counts as hung (measured: 2-4 min)
LIMIT = int(os.environ.get("GRANUFLOW_SLURM_LIMIT", "600"))
ENGINE_RULES = {"run_fill": "fill", "run_granulate": "granulate", "run_sieve": "sieve"}
#: engine seconds of the granulate run killed at its 1-minute walltime: SLURM enforces limits every 30 s,
#: so the kill comes 60-90 s into the job (~50-80 s of engine time after the job's start-up)
ENGINE_SECONDS = 120


def test_study_plans_with_the_slurm_profile(tmp_path):
    """`snakemake -n --profile workflow/profiles/slurm --configfile config/config.yaml` needs no scheduler;
    engine jobs get engine.np tasks of one CPU (np >= 2: mpi=srun) and the estimated walltime."""
    res = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(SNAKEFILE), "-n", "--profile", str(PROFILE),
                          "--configfile", str(STUDY)], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-3000:]
    study = config.load(STUDY)
    np = study["engine"]["np"]
    jobs = re.findall(r"^rule (\w+):\n(.*?)\n\n", out, flags=re.M | re.S)
    seen = {rule: 0 for rule in ENGINE_RULES}
    for rule, body in jobs:
        if rule not in ENGINE_RULES:
            continue
        seen[rule] += 1
        fill = float(re.search(r"wildcards: fill=([0-9.]+)", body).group(1))
        found = dict(re.findall(r"(\w+)=([^,\n]+)", re.search(r"resources: (.*)", body).group(1)))
        want = resources.job(study, ENGINE_RULES[rule], fill, np)
        assert {k: found.get(k) for k in want} == {k: str(v) for k, v in want.items()}, (rule, fill)
    points = len(study.points())
    assert seen == {"run_fill": len(study["sweep"]["fill_levels"]), "run_granulate": points, "run_sieve": points}


# ------------------------------------------------------------------------------ a real SLURM

def _why_not() -> str | None:
    if os.environ.get("GRANUFLOW_TEST_SLURM") != "1":
        return "a real SLURM on localhost: GRANUFLOW_TEST_SLURM=1 (set by .ci/run; installs slurm-wlm, needs root)"
    if not sys.platform.startswith("linux") or os.geteuid() != 0:
        return "needs root on Linux (installs slurm-wlm, writes /etc/slurm)"
    if shutil.which("apt-get") is None and shutil.which("slurmctld") is None:
        return "needs apt-get (Debian) to install slurm-wlm"
    if shutil.which("liggghts") is None:
        return "LIGGGHTS not installed"
    conf = Path("/etc/slurm/slurm.conf")
    if conf.exists() and MARK not in conf.read_text(errors="replace"):
        return "a real SLURM is configured on this machine; not touching it"
    return None


slurm = pytest.mark.skipif(_why_not() is not None, reason=_why_not() or "")


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A single-node SLURM with accounting, for this module; every daemon stopped afterwards."""
    state = tmp_path_factory.mktemp("slurm")
    t0 = time.monotonic()
    up = subprocess.run(["timeout", "-s", "KILL", "900", "bash", str(ROOT / "scripts" / "slurm-up.sh"), str(state)],
                        capture_output=True, text=True)
    try:
        if up.returncode == 3:
            pytest.skip("a SLURM controller already runs on this machine")
        assert up.returncode == 0, up.stdout + up.stderr
        print(f"\nslurm-up: {time.monotonic() - t0:.0f} s; {up.stdout.strip()}")
        yield state
    finally:
        t1 = time.monotonic()
        subprocess.run(["timeout", "-s", "KILL", "120", "bash", str(ROOT / "scripts" / "slurm-down.sh"), str(state)])
        print(f"slurm-down: {time.monotonic() - t1:.0f} s")


def smoke_config(path: Path, np: int, revolutions: float | None = None) -> Path:
    """The smoke config with engine.np = np and engine.launcher = srun (what the README tells a cluster user)."""
    text = SMOKE.read_text()
    for old, new in (("  np: 1\n", f"  np: {np}\n"), ("  launcher: mpirun\n", "  launcher: srun\n")):
        assert old in text, old
        text = text.replace(old, new)
    if revolutions is not None:
        assert "  revolutions: 0.1\n" in text
        text = text.replace("  revolutions: 0.1\n", f"  revolutions: {revolutions:g}\n")
    path.write_text(text)
    return path


def sweep_targets(study) -> list[str]:
    """Every engine and analysis output of the smoke sweep (the paths of workflow/rules/common.smk)."""
    res = f"results/{study['name']}"
    a = study["analysis"]
    methods = ([f"component_{z:g}" for z in a["component_zetas"]] + [f"leiden_{g:g}" for g in a["leiden_resolutions"]]
               + [f"cpm_{c:g}" for c in a["cpm_resolutions"]])
    points = [f"f{f:g}_L{q:g}" for f, q in study.points()]
    return ([f"{res}/granulate/{p}/run.complete.json" for p in points]
            + [f"{res}/granules/{fr}/{m}/{p}/gsd.csv" for fr in a["frames"] for m in methods for p in points]
            + [f"{res}/sieve/{p}/gsd.csv" for p in points])


def last_job_id() -> int:
    out = subprocess.run(["sacct", "-a", "-X", "-n", "-P", "-o", "JobID", "-S", "now-1days"], capture_output=True,
                         text=True).stdout.split()
    return max((int(j) for j in out if j.isdigit()), default=0)


def snakemake(workdir: Path, cfg: Path, *args: str) -> tuple[float, str]:
    """Snakemake through the shipped profile (first status check after 5 s, not 40); killed after LIMIT s."""
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    cmd = ["timeout", "-s", "KILL", str(LIMIT), sys.executable, "-m", "snakemake", "-s", str(SNAKEFILE),
           "--directory", str(workdir), "--profile", str(PROFILE), "--configfile", str(cfg),
           "--slurm-init-seconds-before-status-checks", "5", *args]
    t0 = time.monotonic()
    res = subprocess.run(cmd, capture_output=True, text=True, env=env)
    took = time.monotonic() - t0
    out = res.stdout + res.stderr
    if res.returncode != 0:
        subprocess.run(["scancel", "--user", "root"])  # what a killed snakemake left queued
        queue = subprocess.run(["squeue", "-a"], capture_output=True, text=True).stdout
        hung = "hung: killed after" if res.returncode in (-9, 137) else "failed:"
        pytest.fail(f"snakemake through SLURM {hung} {took:.0f} s (rc {res.returncode})\n{out[-4000:]}\nsqueue:\n{queue}")
    return took, out


def engine_rate(log: Path) -> float:
    """Steps per second of LIGGGHTS's own loop in a log (its `Loop time of T on N procs for S steps` lines)."""
    runs = [(t, n) for t, _, n, _ in loops(log.read_text()) if n >= 100]
    assert runs, log
    return sum(n for _, n in runs) / sum(t for t, _ in runs)


def accounting(after: int, wait: float = 30) -> dict[int, dict]:
    """sacct records of every job after id `after`: {jobid: {"rule", "wildcards", "state", "cpus", "steps"}}."""
    deadline = time.monotonic() + wait
    while True:
        out = subprocess.run(["sacct", "-a", "-n", "-P", "-S", "now-1days", "-o",
                              "JobID,JobName,Comment,State,NTasks,AllocCPUS"], capture_output=True, text=True).stdout
        jobs: dict[int, dict] = {}
        for line in out.splitlines():
            jobid, name, comment, state, ntasks, cpus = line.split("|")
            head, _, step = jobid.partition(".")
            if not head.isdigit() or int(head) <= after:
                continue
            job = jobs.setdefault(int(head), {"steps": []})
            if not step:
                m = re.match(r"rule_(\w+?)(?:_wildcards_(.*))?$", comment)
                job.update(rule=m.group(1) if m else None, wildcards=m.group(2) if m else None,
                           state=state.split()[0], cpus=int(cpus))
            else:
                job["steps"].append({"step": step, "name": name, "state": state.split()[0], "ntasks": int(ntasks or 0)})
        settled = all("state" in j and j["state"] not in ("PENDING", "RUNNING") for j in jobs.values())
        if settled or time.monotonic() > deadline:
            return jobs
        time.sleep(1)


def check_engine_jobs(jobs: dict[int, dict], workdir: Path, np: int) -> int:
    """Every engine job: np CPUs, one liggghts step of np tasks; its run record says np and srun."""
    engine = {i: j for i, j in jobs.items() if j.get("rule") in ENGINE_RULES}
    assert engine, jobs
    for jobid, job in engine.items():
        assert job["state"] == "COMPLETED" and job["cpus"] == np, (jobid, job)
        liggghts = [s for s in job["steps"] if s["name"] == "liggghts"]
        assert len(liggghts) == 1 and liggghts[0]["ntasks"] == np, (jobid, job)
    for record in workdir.glob("results/*/**/run.complete.json"):
        done = json.loads(record.read_text())
        if done["scene"] == "settle":  # the coupled driver: one rank, started by srun --overlap -n 1
            assert done["np"] == 1, record
            continue
        assert (done["np"], done["launcher"]) == (np, "srun"), record
    return len(engine)


@pytest.fixture(scope="module")
def np1_sweep(cluster, tmp_path_factory):
    workdir = tmp_path_factory.mktemp("np1")
    cfg = smoke_config(workdir / "smoke.yaml", 1)
    after = last_job_id()
    took, _ = snakemake(workdir, cfg, "all")  # the whole smoke sweep: settling, CFDEM case checks, report
    print(f"\nnp = 1 smoke sweep through SLURM: {took:.0f} s")
    return workdir, after


@slurm
def test_smoke_sweep_np1(np1_sweep):
    """np = 1: the plugin runs each job inside `srun -n1 -c1` (step 0); granuflow's srun overlaps it."""
    workdir, after = np1_sweep
    jobs = accounting(after)
    assert check_engine_jobs(jobs, workdir, 1) == 5  # fill, 2 granulate, 2 sieve
    assert all(j["state"] == "COMPLETED" for j in jobs.values()), jobs
    # 2 frames x (component 0.6, leiden 1, cpm 0.01) x 2 points; over time: 3 methods x 2 points
    assert len(list(workdir.glob("results/smoke/granules/*/*/*/gsd.csv"))) == 12
    assert len(list(workdir.glob("results/smoke/over_time/*/*/over_time.csv"))) == 6
    assert len(list(workdir.glob("results/smoke/settle/*/gsd.csv"))) == 2
    assert len(list(workdir.glob("results/smoke/settle-cfdem/*/check.txt"))) == 2
    assert (workdir / "results/smoke/report/summary.csv").exists()


@slurm
def test_smoke_engine_np2(cluster, tmp_path_factory):
    """np = 2: MPI jobs (mpi=srun, cpus_per_task=1): 2 CPUs per job, not np^2, and 2 ranks."""
    workdir = tmp_path_factory.mktemp("np2")
    cfg = smoke_config(workdir / "smoke.yaml", 2)
    study = config.load(cfg)
    after = last_job_id()
    targets = [t for t in sweep_targets(study) if "/sieve/" in t or "/granulate/" in t]
    took, _ = snakemake(workdir, cfg, *targets)
    print(f"\nnp = 2 engine jobs through SLURM: {took:.0f} s")
    assert check_engine_jobs(accounting(after), workdir, 2) == 5


@slurm
def test_walltime_kill_resumes_from_restart_files(np1_sweep):
    """A granulate job killed at its walltime (TIMEOUT: SLURM checks limits every 30 s, so 60-90 s into a
    1-minute job) is retried by the profile (`retries`) and resumes from the restart LIGGGHTS wrote at
    the step it was stopped; each attempt keeps its log."""
    workdir, _ = np1_sweep
    # ~2 min of engine time at the rate this machine just measured: killed in attempt 1, done in attempt 2
    base = config.load(workdir / "smoke.yaml")
    steps_per_s = engine_rate(workdir / "results/smoke/granulate/f0.1_L0.12/log.liggghts")
    steps = ENGINE_SECONDS * steps_per_s
    revolutions = round(min(100.0, max(5.0, steps * base["simulation"]["timestep"] * base["drum"]["rpm"] / 60)))
    cfg = smoke_config(workdir / "long.yaml", 1, revolutions=revolutions)
    after = last_job_id()
    took, _ = snakemake(workdir, cfg, "results/smoke/granulate/f0.1_L0.12/run.complete.json",
                        "--set-resources", "run_granulate:runtime=1 if attempt == 1 else 10")
    print(f"\nwalltime kill + resume ({revolutions} revolutions): {took:.0f} s")
    jobs = accounting(after)
    granulate = [j for _, j in sorted(jobs.items()) if j.get("rule") == "run_granulate"]
    assert [j["state"] for j in granulate] == ["TIMEOUT", "COMPLETED"], jobs
    assert not any(j.get("rule") == "run_fill" for j in jobs.values())  # the fill does not read revolutions
    record = json.loads((workdir / "results/smoke/granulate/f0.1_L0.12/run.complete.json").read_text())
    assert record["resumed_from_step"] > 0, record
    logs = workdir / "logs/smoke/granulate"
    first, second = (logs / "f0.1_L0.12.log").read_text(), (logs / "f0.1_L0.12.attempt2.log").read_text()
    assert "interrupted" in first and "restart files kept" in first, first[-2000:]
    # at the walltime's SIGTERM LIGGGHTS wrote a restart of the step it stopped at: nothing lost
    assert f"kept LIGGGHTS's restart at step {record['resumed_from_step']}" in first, first[-2000:]
    assert f"from forced.{record['resumed_from_step']}.restart (step {record['resumed_from_step']} of" in second


@slurm
def test_srun_command_in_a_step(cluster, monkeypatch):
    """Inside a job step granuflow's srun overlaps the step (the cluster fixture installs srun)."""
    monkeypatch.setenv("SLURM_JOB_ID", "7")
    monkeypatch.setenv("SLURM_STEP_ID", "0")
    argv = launch.command("in.liggghts", np=1, launcher="srun")
    assert argv[1:4] == ["--overlap", "-n", "1"]
