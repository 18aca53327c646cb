# Snakemake profile for running the whole workflow inside one SLURM allocation (docs/pipeline.md,
# "One allocation"): Snakemake runs in the allocation and starts each rule job as a job step
# (`srun`) of it, with snakemake-executor-plugin-slurm-jobstep (installed with
# snakemake-executor-plugin-slurm). The scheduler sees one job, however many rule jobs the sweep
# has; steps start in well under a second, where a job of their own waits for sbatch, the
# scheduler and the plugin's status queries. Submit it as
#
#   sbatch --cpus-per-task=8 --mem=16G --time=4:00:00 --account=... --partition=... \
#       --wrap "snakemake --profile workflow/profiles/slurm-allocation --jobs 8 all"
#
# with --jobs equal to the allocation's CPUs (every rule is single-threaded). A multi-node
# allocation (--nodes=4 --ntasks=32 --cpus-per-task=1, --jobs 32) spreads the steps over its
# nodes; only the single-node case is tested here (tests/slurm).
executor: slurm-jobstep
# Rule jobs at once: the allocation's CPUs. The command line's --jobs overrides it.
jobs: 2
# A shared file system may show a finished step's files late.
latency-wait: 60
# Keep going with independent jobs when one fails; rerun what is missing with
# --rerun-incomplete in a new allocation.
keep-going: true
