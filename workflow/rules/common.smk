# Config validation (once, by granuflow's schema + physics checks) and input helpers.
import hashlib
import json
import shlex

from granuflow import config as gf_config

# The YAML that Snakemake loaded; granuflow re-reads it with its own loader (5.7e6 is a float there).
# --configfile on the command line wins over the Snakefile's default.
CONFIG_PATH = (list(workflow.overwrite_configfiles) or workflow.configfiles or ["config/config.yaml"])[-1]
STUDY = gf_config.load(CONFIG_PATH)
RESULTS = f"results/{STUDY['name']}"
LOGS = f"logs/{STUDY['name']}"
NP = STUDY["engine"]["np"]
# The SLURM profile passes --config launcher=srun: mpirun fails inside the plugin's jobs.
LAUNCHER = config.get("launcher") or STUDY["engine"]["launcher"]
FILLS = [f"{f:g}" for f in STUDY["sweep"]["fill_levels"]]
LIQUIDS = [f"{q:g}" for q in STUDY["sweep"]["liquid_contents"]]


wildcard_constraints:
    fill=r"[0-9.]+",
    liquid=r"[0-9.]+",
    frame="start|final",
    method="component|leiden",
    param=r"[0-9.]+",


def section_hash(*keys):
    """Hash of the config sections a rule depends on: a change re-runs just those rules (params trigger)."""
    part = {k: STUDY.cfg.get(k) for k in keys}
    return hashlib.sha256(json.dumps(part, sort_keys=True).encode()).hexdigest()[:12]


def model_flags():
    q = STUDY["liquid"]
    return (f"--surface-tension {q['surface_tension']!r} --viscosity {q['viscosity']!r} "
            f"--contact-angle {q['contact_angle']!r} --min-sep-ratio {q['min_separation_ratio']!r} "
            f"--max-sep-ratio {q['max_separation_ratio']!r} --bridge-volume-fraction {q['bridge_volume_fraction']!r}")


def method_params():
    a = STUDY["analysis"]
    return [("component", f"{z:g}") for z in a["component_zetas"]] + [
        ("leiden", f"{g:g}") for g in a["leiden_resolutions"]]


def network_gsds():
    return [f"{RESULTS}/granules/{frame}/{method}_{param}/f{fill}_L{liquid}/gsd.csv"
            for frame in STUDY["analysis"]["frames"] for method, param in method_params()
            for fill in FILLS for liquid in LIQUIDS]


CFG = shlex.quote(str(CONFIG_PATH))
