# The diagnosis (docs/statistics.md "The diagnosis"): does a landscape index tell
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


rule settings_sweep:
    """One system's indices and AUROC as epsilon, rho, fit radius, margin, resolution and plane seed vary."""
    input:
        runs=lambda wc: PLAN.runs(wc.system, PLAN.sweep_seeds),
        evaluations=lambda wc: PLAN.evaluations(wc.system, PLAN.sweep_seeds),
        probe=lambda wc: PLAN.sweep_probe(wc.system),
    output:
        table=layout.SWEEP_TABLE,
        runs=layout.SWEEP_RUNS,
    log:
        "logs/settings_sweep/{system}.log",
    benchmark:
        "results/benchmarks/settings_sweep/{system}.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        seeds=PLAN.sweep_seeds,
        projection=PLAN.settings_sweep["projection"],
        batch=PLAN.settings_sweep["batch"],
        batch_options=PLAN.sweep_batch_options(),
        grid=canonical(PLAN.settings_sweep["grid"]),
        base=PLAN.sweep_base(),
        td_form=config["landscape"]["td_form"],
        indices=PLAN.diagnosis["indices"],
        n_resamples=PLAN.settings_sweep["n_resamples"],
        n_permutations=PLAN.settings_sweep["n_permutations"],
        seed=PLAN.diagnosis["seed"],
    script:
        "../scripts/settings_sweep.py"


rule plot_settings_sweep:
    """One system's settings-sweep figure, from its table."""
    input:
        table=layout.SWEEP_TABLE,
    output:
        figure=report_file(
            layout.SWEEP_FIGURE.replace("{ext}", "png"),
            "settings_sweep",
            "Across-seed statistics",
            subcategory="{system}",
            labels={"system": "{system}", "figure": "settings sweep"},
        ),
        figure_pdf=layout.SWEEP_FIGURE.replace("{ext}", "pdf"),
    log:
        "logs/plot_settings_sweep/{system}.log",
    benchmark:
        "results/benchmarks/plot_settings_sweep/{system}.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        dpi=config["figures"]["dpi"],
    script:
        "../scripts/plot_settings_sweep.py"
