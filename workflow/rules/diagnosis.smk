# The diagnosis (issue 20, docs/statistics.md "The diagnosis"): does a landscape index tell
# converged from failed runs on every batch (own, matched, probe) and snapshot, adjusted for how
# the landscape was measured; and how far each index moves with its settings.


rule diagnosis:
    """AUROC per index x batch x snapshot with Holm, and the logistic regression with covariates."""
    input:
        evaluations=PLAN.all_evaluations(),
        indices=after_choice(PLAN.diagnosis_index_files()),
    output:
        diagnosis=report_file(
            f"{layout.STATS}/diagnosis.csv", "diagnosis", "Across-seed statistics"
        ),
        diagnosis_md=f"{layout.STATS}/diagnosis.md",
        regression=report_file(
            f"{layout.STATS}/diagnosis_regression.csv",
            "diagnosis_regression",
            "Across-seed statistics",
        ),
        regression_md=f"{layout.STATS}/diagnosis_regression.md",
    log:
        "logs/diagnosis.log",
    benchmark:
        "results/benchmarks/diagnosis.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        indices=PLAN.diagnosis["indices"],
        n_resamples=PLAN.diagnosis["n_resamples"],
        n_permutations=PLAN.diagnosis["n_permutations"],
        seed=PLAN.diagnosis["seed"],
    script:
        "../scripts/diagnosis.py"


rule plot_diagnosis:
    """Each system's AUROC per index x batch x snapshot, from diagnosis.csv."""
    input:
        diagnosis=f"{layout.STATS}/diagnosis.csv",
    output:
        figures=report_file(
            expand(layout.DIAGNOSIS_FIGURE, system=PLAN.systems, ext="png"),
            "diagnosis_figure",
            "Across-seed statistics",
        ),
        figures_pdf=expand(layout.DIAGNOSIS_FIGURE, system=PLAN.systems, ext="pdf"),
    log:
        "logs/plot_diagnosis.log",
    benchmark:
        "results/benchmarks/plot_diagnosis.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        systems=PLAN.systems,
        dpi=config["figures"]["dpi"],
    script:
        "../scripts/plot_diagnosis.py"


rule index_sensitivity:
    """One system's indices and AUROC as epsilon, rho, fit radius, margin, resolution and plane seed vary."""
    input:
        runs=lambda wc: PLAN.runs(wc.system, PLAN.sensitivity_seeds),
        evaluations=lambda wc: PLAN.evaluations(wc.system, PLAN.sensitivity_seeds),
        probe=lambda wc: PLAN.sensitivity_probe(wc.system),
    output:
        table=layout.SENSITIVITY_TABLE,
        runs=layout.SENSITIVITY_RUNS,
    log:
        "logs/index_sensitivity/{system}.log",
    benchmark:
        "results/benchmarks/index_sensitivity/{system}.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        seeds=PLAN.sensitivity_seeds,
        projection=PLAN.sensitivity["projection"],
        batch=PLAN.sensitivity["batch"],
        batch_options=PLAN.sensitivity_batch_options(),
        grid=canonical(PLAN.sensitivity["grid"]),
        base=PLAN.sensitivity_base(),
        td_form=config["landscape"]["td_form"],
        indices=PLAN.diagnosis["indices"],
        n_resamples=PLAN.sensitivity["n_resamples"],
        n_permutations=PLAN.sensitivity["n_permutations"],
        seed=PLAN.diagnosis["seed"],
    script:
        "../scripts/index_sensitivity.py"


rule plot_index_sensitivity:
    """One system's index-sensitivity figure, from its table."""
    input:
        table=layout.SENSITIVITY_TABLE,
    output:
        figure=report_file(
            layout.SENSITIVITY_FIGURE.replace("{ext}", "png"),
            "index_sensitivity",
            "Across-seed statistics",
            subcategory="{system}",
            labels={"system": "{system}", "figure": "index sensitivity"},
        ),
        figure_pdf=layout.SENSITIVITY_FIGURE.replace("{ext}", "pdf"),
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
