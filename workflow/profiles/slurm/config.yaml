# SLURM via snakemake-executor-plugin-slurm: one job per rule instance.
# Set engine.launcher: srun and engine.np in the study config; `tasks` follows engine.np.
executor: slurm
jobs: 50
keep-going: true
printshellcmds: true
rerun-incomplete: true
latency-wait: 60
default-resources:
  slurm_partition: ""   # your partition
  runtime: 720          # minutes
  mem_mb_per_cpu: 2000
