# SLURM via snakemake-executor-plugin-slurm: one job per rule instance, engine jobs on
# engine.np tasks launched with srun (mpirun fails inside the plugin's jobs: it strips SLURM_*).
executor: slurm
jobs: 50
keep-going: true
printshellcmds: true
rerun-incomplete: true
latency-wait: 60
config:
  - launcher=srun
default-resources:
  slurm_partition: ""   # your partition
  runtime: 720          # minutes per job (paper-scale granulation: 1.5-7 h on 2 cores)
  mem_mb_per_cpu: 2000
# Clusters without slurmdbd accounting: uncomment, or the plugin waits on sacct forever.
# slurm-status-command: squeue
