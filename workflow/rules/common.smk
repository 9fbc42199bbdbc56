# Config validation (once, by granuflow's schema + physics checks) and what the rules share.
# Rules call the granuflow CLI with files; what re-runs a rule is the hash of the config keys
# its scene reads (granuflow.scenes: Scene.reads), so a change of drum.rpm re-runs no fill.
import os
import sys

from granuflow import config as gf_config
from granuflow.scenes import registry

# The YAML that Snakemake loaded; granuflow re-reads it with its own loader (5.7e6 is a float there).
# --configfile on the command line wins over the Snakefile's default.
CONFIG_PATH = (list(workflow.overwrite_configfiles) or workflow.configfiles or ["config/config.yaml"])[-1]
STUDY = gf_config.load(CONFIG_PATH)
# Shell commands read the config file from $GRANUFLOW_CONFIG, not from a param: the same content
# at another path re-runs nothing (what re-runs a rule is the hash of the keys its scene reads).
# Set here, so that every job (local, or a SLURM job re-reading this file) sees it.
os.environ["GRANUFLOW_CONFIG"] = os.path.abspath(CONFIG_PATH)
RESULTS = f"results/{STUDY['name']}"
LOGS = f"logs/{STUDY['name']}"
NP = STUDY["engine"]["np"]
# engine.launcher as configured (README: mpirun locally, srun under SLURM); nothing overrides it.
LAUNCHER = STUDY["engine"]["launcher"]
ANALYSIS = STUDY["analysis"]
FILLS = [f"{f:g}" for f in STUDY["sweep"]["fill_levels"]]
LIQUIDS = [f"{q:g}" for q in STUDY["sweep"]["liquid_contents"]]
# Replicates of every point (sweep.replicates): folder suffix '' for the config's seed, _r1, _r2, ...
REPS = [""] + [f"_r{k}" for k in range(1, STUDY["sweep"]["replicates"])]


wildcard_constraints:
    fill=r"[0-9.]+",
    liquid=r"[0-9.]+",
    rep=r"(_r[1-9][0-9]*)?",
    frame="start|final",
    method="component|leiden|cpm",
    param=r"[0-9.]+",


def scene_hash(scene, backend=None):
    """Hash of the config keys a scene reads: a params trigger that re-runs just what they change."""
    return STUDY.restrict(registry.get(scene, backend).reads).hash


def method_params():
    return [("component", f"{z:g}") for z in ANALYSIS["component_zetas"]] + [
        ("leiden", f"{g:g}") for g in ANALYSIS["leiden_resolutions"]] + [
        ("cpm", f"{c:g}") for c in ANALYSIS["cpm_resolutions"]]


def claim_points():
    """The points where the study's claims compare the physical methods (claims 3, 4, 6): every fill
    level at the lowest liquid content, every liquid content at the highest fill level."""
    low, high = min(LIQUIDS, key=float), max(FILLS, key=float)
    return sorted({(f, low) for f in FILLS} | {(high, q) for q in LIQUIDS}, key=lambda p: (float(p[0]), float(p[1])))


def claim_gsds():
    """What the claims need beyond the network methods (every point, every replicate): sieving and
    settling at the claim points, first insertion only (the claims' minimum, docs/study.md)."""
    return [f"{RESULTS}/{method}/f{f}_L{q}/gsd.csv" for method in ("sieve", "settle") for f, q in claim_points()]


def network_gsds():
    return [f"{RESULTS}/granules/{frame}/{method}_{param}/f{fill}_L{liquid}{rep}/gsd.csv"
            for frame in ANALYSIS["frames"] for method, param in method_params()
            for fill in FILLS for liquid in LIQUIDS for rep in REPS]


def over_time_tables():
    return [f"{RESULTS}/over_time/{method}_{param}/f{fill}_L{liquid}{rep}/over_time.csv"
            for method, param in method_params() for fill in FILLS for liquid in LIQUIDS for rep in REPS]


def sieve_gsds():
    return expand(f"{RESULTS}/sieve/f{{fill}}_L{{liquid}}{{rep}}/gsd.csv", fill=FILLS, liquid=LIQUIDS, rep=REPS)


def settle_gsds():
    return expand(f"{RESULTS}/settle/f{{fill}}_L{{liquid}}{{rep}}/gsd.csv", fill=FILLS, liquid=LIQUIDS, rep=REPS)


def engine_resources(scene):
    """Resources of an engine job (granuflow.engine.resources, README "HPC (SLURM)"): engine.np tasks of one
    CPU on one node (np >= 2: mpi=srun), walltime and memory estimated from the scene's particles x steps
    at this fill level; a retry (--retries, after a TIMEOUT) asks for attempt x the walltime."""
    from granuflow.engine import resources as gf_resources

    np_ = gf_resources.ranks(scene, NP)

    def estimate(key):
        return lambda wildcards, attempt: gf_resources.job(STUDY, scene, float(wildcards.fill), np_, attempt)[key]

    return {**gf_resources.slurm_tasks(np_),
            **{key: estimate(key) for key in ("runtime", "mem_mb", "mem_mb_per_cpu")}}


def job_attempt(argv=None):
    """The attempt this Snakemake process runs: under the SLURM executor every attempt of a job is its own
    Snakemake process, started with `--attempt N` (an internal option; the settings object that holds it
    is set only after the Snakefile is read). 1 in the main process and in local runs."""
    argv = sys.argv if argv is None else argv
    for i, arg in enumerate(argv):
        if arg == "--attempt" and i + 1 < len(argv):
            return int(argv[i + 1])
        if arg.startswith("--attempt="):
            return int(arg.split("=", 1)[1])
    return 1


def attempt_log(pattern):
    """A log per attempt: `pattern`.log, then `pattern`.attempt2.log, ...: a retry (after a TIMEOUT, resuming
    from the restart files) keeps the log of the attempt before it. Snakemake deletes a job's log when the
    job starts, so one name per attempt is the only way to keep both."""
    attempt = job_attempt()
    return pattern + (".log" if attempt == 1 else f".attempt{attempt}.log")
