# On a cluster the representative choice runs where Snakemake runs: it reads a few JSON files,
# and as a SLURM job it would cost more than its work and hold up every job after it.
localrules:
    representative,


checkpoint representative:
    """The representative seeds of a system: median cost per outcome (critic_landscape.analysis.tables).

    A checkpoint: which outcomes a system has (converged, failed) decides which figures exist.
    """
    input:
        evaluations=system_evaluations,
    output:
        representative=layout.REPRESENTATIVE,
    log:
        "logs/representative/{system}.log",
    benchmark:
        "results/benchmarks/representative/{system}.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    script:
        "../scripts/representative.py"


rule aggregate:
    """Cross-system table (paper Table 1) and the tidy tables of every run and landscape."""
    input:
        evaluations=PLAN.all_evaluations(),
        indices=after_choice(PLAN.all_indices()),
        representatives=PLAN.representative_files(),
        # Table 1's probe-batch indices beside the own batch's (none without a probe batch)
        probe_indices=after_choice(PLAN.probe_table_indices()),
    output:
        cross_system_csv=report_file(
            f"{layout.TABLES}/cross_system.csv", "cross_system", "Tables"
        ),
        cross_system_md=f"{layout.TABLES}/cross_system.md",
        cross_system_tex=f"{layout.TABLES}/cross_system.tex",
        runs=report_file(f"{layout.TABLES}/runs.csv", "runs", "Tables"),
        indices_long=report_file(
            f"{layout.TABLES}/indices_long.csv", "indices_long", "Tables"
        ),
        indices_summary=report_file(
            f"{layout.TABLES}/indices_summary.csv", "indices_summary", "Tables"
        ),
    log:
        "logs/aggregate.log",
    benchmark:
        "results/benchmarks/aggregate.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        systems=PLAN.systems,
        projection=config["tables"]["projection"],
        episode=str(config["tables"]["episode"]),
        index_settings=canonical(config["indices"]),
        horizon=config["evaluation"]["horizon"],
    script:
        "../scripts/aggregate.py"


rule stats:
    """Across-seed statistics: bootstrap intervals, index-cost rank correlations, within-system AUROCs (docs/statistics.md)."""
    input:
        evaluations=PLAN.all_evaluations(),
        indices=after_choice(PLAN.all_indices()),
    output:
        runs=f"{layout.STATS}/run_indices.csv",
        # not "Statistics": Snakemake's report defines that link target for its own panel, and
        # a category of the same name duplicates it in every caption (docutils warnings)
        index_summary=report_file(
            f"{layout.STATS}/index_summary.csv",
            "index_summary",
            "Across-seed statistics",
        ),
        correlations=report_file(
            f"{layout.STATS}/correlations.csv",
            "correlations",
            "Across-seed statistics",
        ),
        correlations_md=f"{layout.STATS}/correlations.md",
        auroc=report_file(
            f"{layout.STATS}/auroc.csv", "auroc", "Across-seed statistics"
        ),
        auroc_md=f"{layout.STATS}/auroc.md",
    log:
        "logs/stats.log",
    benchmark:
        "results/benchmarks/stats.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        episode=str(config["tables"]["episode"]),
        n_resamples=config["stats"]["n_resamples"],
        n_permutations=config["stats"]["n_permutations"],
        seed=config["stats"]["seed"],
    script:
        "../scripts/stats.py"


rule curvature_table:
    """One row per system x seed x plane: the planes' share of the full-space curvature."""
    input:
        curvatures=after_choice(
            expand(layout.CURVATURE, system=PLAN.adhdp_systems, seed=PLAN.seeds)
        ),
    output:
        table=report_file(f"{layout.TABLES}/curvature.csv", "curvature", "Tables"),
    log:
        "logs/curvature_table.log",
    benchmark:
        "results/benchmarks/curvature_table.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    script:
        "../scripts/curvature_table.py"
