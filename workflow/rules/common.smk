# Config validation (once, by granuflow's schema + physics checks) and what the rules share.
# Rules call the granuflow CLI with files; what re-runs a rule is the hash of the config keys
# its scene reads (granuflow.scenes: Scene.reads), so a change of drum.rpm re-runs no fill.
import os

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
# The SLURM profile passes --config launcher=srun: mpirun fails inside the plugin's jobs.
LAUNCHER = config.get("launcher") or STUDY["engine"]["launcher"]
ANALYSIS = STUDY["analysis"]
FILLS = [f"{f:g}" for f in STUDY["sweep"]["fill_levels"]]
LIQUIDS = [f"{q:g}" for q in STUDY["sweep"]["liquid_contents"]]


wildcard_constraints:
    fill=r"[0-9.]+",
    liquid=r"[0-9.]+",
    frame="start|final",
    method="component|leiden",
    param=r"[0-9.]+",


def scene_hash(scene, backend=None):
    """Hash of the config keys a scene reads: a params trigger that re-runs just what they change."""
    return STUDY.restrict(registry.get(scene, backend).reads).hash


def method_params():
    return [("component", f"{z:g}") for z in ANALYSIS["component_zetas"]] + [
        ("leiden", f"{g:g}") for g in ANALYSIS["leiden_resolutions"]]


def network_gsds():
    return [f"{RESULTS}/granules/{frame}/{method}_{param}/f{fill}_L{liquid}/gsd.csv"
            for frame in ANALYSIS["frames"] for method, param in method_params()
            for fill in FILLS for liquid in LIQUIDS]


def sieve_gsds():
    return expand(f"{RESULTS}/sieve/f{{fill}}_L{{liquid}}/gsd.csv", fill=FILLS, liquid=LIQUIDS)


def settle_gsds():
    return expand(f"{RESULTS}/settle/f{{fill}}_L{{liquid}}/gsd.csv", fill=FILLS, liquid=LIQUIDS)
