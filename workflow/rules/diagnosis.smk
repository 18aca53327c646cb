# The diagnosis (issue 20, docs/statistics.md "The diagnosis"): does a landscape index tell
# converged from failed runs on every batch (own, matched, probe) and snapshot, adjusted for how
# the landscape was measured; and how far each index moves with its settings.


rule diagnosis:
    """AUROC per index x batch x snapshot with Holm, and the logistic regression with covariates."""
    input:
        evaluations=all_evaluations(),
        indices=diagnosis_index_files(),
    output:
        diagnosis=report_file(
            f"{STATS}/diagnosis.csv", "diagnosis", "Across-seed statistics"
        ),
        diagnosis_md=f"{STATS}/diagnosis.md",
        regression=report_file(
            f"{STATS}/diagnosis_regression.csv",
            "diagnosis_regression",
            "Across-seed statistics",
        ),
        regression_md=f"{STATS}/diagnosis_regression.md",
    log:
        "logs/diagnosis.log",
    benchmark:
        "results/benchmarks/diagnosis.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        indices=DIAGNOSIS["indices"],
        n_resamples=DIAGNOSIS["n_resamples"],
        n_permutations=DIAGNOSIS["n_permutations"],
        seed=DIAGNOSIS["seed"],
    script:
        "../scripts/diagnosis.py"


rule plot_diagnosis:
    """Each system's AUROC per index x batch x snapshot, from diagnosis.csv."""
    input:
        diagnosis=f"{STATS}/diagnosis.csv",
    output:
        figures=report_file(
            expand(DIAGNOSIS_FIGURE, system=SYSTEMS, ext="png"),
            "diagnosis_figure",
            "Across-seed statistics",
        ),
        figures_pdf=expand(DIAGNOSIS_FIGURE, system=SYSTEMS, ext="pdf"),
    log:
        "logs/plot_diagnosis.log",
    benchmark:
        "results/benchmarks/plot_diagnosis.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        systems=SYSTEMS,
        dpi=config["figures"]["dpi"],
    script:
        "../scripts/plot_diagnosis.py"


rule index_sensitivity:
    """One system's indices and AUROC as epsilon, rho, fit radius, margin, resolution and plane seed vary."""
    input:
        runs=sensitivity_runs,
        evaluations=sensitivity_evaluations,
        probe=sensitivity_probe,
    output:
        table=SENSITIVITY_TABLE,
        runs=SENSITIVITY_RUNS,
    log:
        "logs/index_sensitivity/{system}.log",
    benchmark:
        "results/benchmarks/index_sensitivity/{system}.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        seeds=SENSITIVITY_SEEDS,
        projection=SENSITIVITY["projection"],
        batch=SENSITIVITY["batch"],
        batch_options=sensitivity_batch_options,
        grid=canonical(SENSITIVITY["grid"]),
        base=sensitivity_base,
        td_form=config["landscape"]["td_form"],
        indices=DIAGNOSIS["indices"],
        n_resamples=SENSITIVITY["n_resamples"],
        n_permutations=SENSITIVITY["n_permutations"],
        seed=DIAGNOSIS["seed"],
    script:
        "../scripts/index_sensitivity.py"


rule plot_index_sensitivity:
    """One system's index-sensitivity figure, from its table."""
    input:
        table=SENSITIVITY_TABLE,
    output:
        figure=report_file(
            SENSITIVITY_FIGURE.replace("{ext}", "png"),
            "index_sensitivity",
            "Across-seed statistics",
            subcategory="{system}",
            labels={"system": "{system}", "figure": "index sensitivity"},
        ),
        figure_pdf=SENSITIVITY_FIGURE.replace("{ext}", "pdf"),
    log:
        "logs/plot_index_sensitivity/{system}.log",
    benchmark:
        "results/benchmarks/plot_index_sensitivity/{system}.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        dpi=config["figures"]["dpi"],
    script:
        "../scripts/plot_index_sensitivity.py"
