# SLURM via snakemake-executor-plugin-slurm: one SLURM job per rule instance (README "HPC (SLURM)").
# Needs engine.launcher: srun in the config. Engine jobs ask for engine.np tasks of one CPU on one node
# (np >= 2 as MPI jobs), walltime and memory estimated per job from particles x steps
# (granuflow.engine.resources); analysis jobs take the default-resources below.
__use_yte__: true
__definitions__:
  - import shutil, subprocess
  - |
    def status_command():
        # The plugin asks sacct whenever the binary exists; where accounting is off, sacct fails on every
        # query and the plugin waits forever without a word. squeue then (it needs MinJobAge >= ~120 s).
        if shutil.which("sacct") is None:
            return "squeue"
        try:
            probe = subprocess.run(["sacct", "-n", "-X", "-S", "now", "-E", "now"], capture_output=True, timeout=30)
        except (OSError, subprocess.TimeoutExpired):
            return "squeue"
        return "sacct" if probe.returncode == 0 else "squeue"

executor: slurm
jobs: 50
keep-going: true
printshellcmds: true
rerun-incomplete: true
# What re-runs a finished job: its inputs and its params (each rule's params hold the hash of the config
# keys its scene reads). Not an edit of a rule's code: a new flag in a shell command must not re-run hours.
rerun-triggers: [mtime, params, input]
latency-wait: 60
# A job killed at its walltime (TIMEOUT) or by a node failure runs again, with attempt x the walltime;
# fill, granulate, sieve and settle resume from their last restart file. Each attempt keeps its own rule log
# (logs/<name>/<stage>/<point>.log, then .attempt2.log, .attempt3.log).
retries: 2
slurm-status-command: ?status_command()
default-resources:
  slurm_partition: ""        # your partition; "" = the cluster's default partition
  # slurm_account: "myproject"   # your account, where the cluster has them (needs slurmdbd: sacctmgr)
  runtime: 60                # minutes, analysis jobs (granules, report); engine jobs: estimated per job
  mem_mb_per_cpu: 2000       # analysis jobs; engine jobs: estimated per job
