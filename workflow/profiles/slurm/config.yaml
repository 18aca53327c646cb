# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm >= 1.0, Snakemake >= 8).
#   pip install snakemake-executor-plugin-slurm
#   snakemake --profile workflow/profiles/slurm all
# For a site, copy this profile and fill in your account and partition below, not on the
# command line: --default-resources there replaces this whole list (memory, runtime and CPUs
# included). docs/pipeline.md explains.
executor: slurm
# Job states from squeue, not sacct: snakemake-executor-plugin-slurm 2.8.0 compares sacct's state
# with plain names, and sacct reports a job killed with scancel as "CANCELLED by <uid>", so the
# workflow would wait for that job forever; squeue reports "CANCELLED". squeue knows a finished
# job for the cluster's MinJobAge (300 s by default), longer than the plugin's longest wait
# between status queries (180 s). docs/pipeline.md explains.
slurm-status-command: squeue
# At most this many jobs queued or running at once.
jobs: 100
# Every rule is single-threaded (threads: 1); resources per job:
default-resources:
  runtime: 20  # minutes
  mem_mb: 2000
  cpus_per_task: 1
  # slurm_account: abc123
  # slurm_partition: short
set-resources:
  train:
    runtime: 60
    mem_mb: 4000
  aggregate:
    mem_mb: 4000
# A shared file system may show a finished job's files late.
latency-wait: 60
# Resubmit a job once if it fails (for example a node failure).
retries: 1
# Keep going with independent jobs when one fails.
keep-going: true
