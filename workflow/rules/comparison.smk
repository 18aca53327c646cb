rule comparison:
    """Chosen representative runs side by side (docs/offpolicy.md): a table and a figure."""
    input:
        representatives=PLAN.representative_files(),
        landscapes=chosen(PLAN.comparison_files, layout.LANDSCAPE),
        indices=chosen(PLAN.comparison_files, layout.INDICES),
        evaluations=chosen(PLAN.comparison_files, layout.EVALUATION),
    output:
        csv=report_file(f"{layout.TABLES}/comparison.csv", "comparison", "Tables"),
        md=f"{layout.TABLES}/comparison.md",
        figure=report_file(
            f"{layout.FIGURES}/comparison.png", "comparison", "Off-policy comparison"
        ),
        figure_pdf=f"{layout.FIGURES}/comparison.pdf",
    log:
        "logs/comparison.log",
    benchmark:
        "results/benchmarks/comparison.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        runs=chosen(PLAN.comparison_runs),
        dpi=config["figures"]["dpi"],
    script:
        "../scripts/comparison.py"
