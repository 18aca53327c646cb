# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm >= 2.8, Snakemake >= 9).
#   pip install snakemake-executor-plugin-slurm
#   snakemake --profile workflow/profiles/slurm all
# For a site, copy this profile and fill in your account and partition below, not on the
# command line: --default-resources there replaces this whole list (memory, runtime and CPUs
# included). docs/pipeline.md explains.
# slurm-groups (src/snakemake_executor_plugin_slurm_groups, installed with this package): the
# SLURM plugin's submission, queries and settings (prefix slurm-groups-), with each SLURM job's
# rules run side by side by Snakemake's local executor inside the allocation, not one after
# another as nested job steps (docs/pipeline.md, "Job groups").
executor: slurm-groups
# Job states from squeue, not sacct: snakemake-executor-plugin-slurm 2.8.0 compares sacct's state
# with plain names, and sacct reports a job killed with scancel as "CANCELLED by <uid>", so the
# workflow would wait for that job forever; squeue reports "CANCELLED". squeue knows a finished
# job for the cluster's MinJobAge (300 s by default), longer than the plugin's longest wait
# between status queries (180 s). docs/pipeline.md explains.
slurm-groups-status-command: squeue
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
# The jobs across runs (tables, statistics, diagnosis, summary figures) yield to the others in
# the queue (sbatch --nice): nothing waits for them but `all`, while the representatives' record
# and figures are the longest chain after the training (docs/pipeline.md, "Job groups").
set-resources:
  train:
    runtime: 60
    mem_mb: 4000
  aggregate:
    mem_mb: 4000
    slurm_extra: "'--nice=100'"
  stats: &yield
    slurm_extra: "'--nice=100'"
  plot_stats: *yield
  curvature_table: *yield
  interactive: *yield
  comparison: *yield
  pd: *yield
  plot_pd: *yield
  plot_probe: *yield
  framework_summary: *yield
  framework_table: *yield
  td_spectrum_stats: *yield
  td_spectrum_summary: *yield
  diagnosis: *yield
  plot_diagnosis: *yield
  settings_sweep: *yield
  plot_settings_sweep: *yield
  paper_match: *yield
  plot_paper_match: *yield
  truth_summary: *yield
  truth_table: *yield
  forecast: *yield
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
# `truth`: every run's truth job (each reads the system's other runs, its on-policy pool, so in
# `run` it would join every run into one component);
# `rep`: the evolution's record, the figures, framework files and page of each representative run
# (what the representative choice starts, in one job, so that no SLURM job waits for another
# there). group-components puts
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
  - truth=truth
  - record_evolution=rep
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
  - plot_truth=rep
  - explain=rep
  # sweep mode (docs/pipeline.md, "Sweep mode"): planned after the representative choice, as
  # the rep group's jobs are; four runs a SLURM job, as the run group (not yet run on SLURM)
  - bundle=bundle
  - bundle_offpolicy=bundle
group-components:
  - run=4
  - bundle=4
  - probe=100
  - truth=1000
  - rep=1000
# The CPUs a group job runs its rules on: its Snakemake gets --cores 2 and runs two rule jobs
# at a time.
cores: 2
# A shared file system may show a finished job's files late.
latency-wait: 60
# Resubmit a job once if it fails (for example a node failure).
retries: 1
# Keep going with independent jobs when one fails.
keep-going: true
