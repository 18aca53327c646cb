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
# Every rule is single-threaded (threads: 1); resources per job. The runtimes are limits for
# SLURM, about 10x the jobs' measured times (docs/pipeline.md); a group job asks for the sum
# over the layers it runs one after the other, so they are kept close to what the jobs need.
default-resources:
  runtime: 10  # minutes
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
  landscape:
    runtime: 2
  indices:
    runtime: 2
  evaluate:
    runtime: 5
  actor_landscape:
    runtime: 2
  actor_indices:
    runtime: 2
  trajectory:
    runtime: 2
  state_td:
    runtime: 2
# Job groups (docs/pipeline.md, "Job groups"): most jobs take a second or less, and a SLURM job
# costs about 5 s beyond its work, so one SLURM job carries many. `run`: everything made from
# one training run before the representatives are chosen (its landscapes, comparable
# landscapes, indices, evaluation, curvature, TD spectrum); `probe`: the systems' probe batches;
# `rep`: the figures and framework files of each representative run. group-components puts
# that many independent pieces of a group into one SLURM job (run=4: four runs a job). Not
# grouped: the kernel compile (one per network shape, before the runs), and the jobs across
# runs (tables, statistics, diagnosis, summary figures, the interactive page): they are planned
# before the representative choice and depend on it or on jobs that do; Snakemake 9.27
# re-creates such jobs when the choice is made, and a group holding them lost track of its
# running job (a KeyError in its scheduler) or recorded its inputs as they were before the
# choice (both seen in tests/slurm).
groups:
  - train=run
  - record=run
  - evaluate=run
  - landscape=run
  - indices=run
  - curvature=run
  - comparable=run
  - td_spectrum=run
  - probe=probe
  - evolution=rep
  - plot_run=rep
  - plot_offpolicy_run=rep
  - plot_landscape=rep
  - actor_landscape=rep
  - actor_indices=rep
  - trajectory=rep
  - state_td=rep
  - plot_framework=rep
  - plot_td_spectrum=rep
group-components:
  - run=4
  - probe=100
  - rep=1000
# The CPUs a group job asks for. snakemake-executor-plugin-slurm 2.8.0 runs a group's rule jobs
# one after another (its group Snakemake gets --jobs 1; docs/measurements.md M32), so a second
# CPU would be paid for and never used. Snakemake sizes its memory for one job at a time and its
# runtime as the sum of its layers'.
cores: 1
# A shared file system may show a finished job's files late.
latency-wait: 60
# Resubmit a job once if it fails (for example a node failure).
retries: 1
# Keep going with independent jobs when one fails.
keep-going: true
