rule comparison:
    """Chosen representative runs side by side (docs/offpolicy.md): a table and a figure."""
    input:
        representatives=expand(REPRESENTATIVE, system=SYSTEMS),
        landscapes=comparison_files(LANDSCAPE),
        indices=comparison_files(INDICES),
        evaluations=comparison_files(EVALUATION),
    output:
        csv=report_file(f"{TABLES}/comparison.csv", "comparison", "Tables"),
        md=f"{TABLES}/comparison.md",
        figure=report_file(
            f"{FIGURES}/comparison.png", "comparison", "Off-policy comparison"
        ),
        figure_pdf=f"{FIGURES}/comparison.pdf",
    log:
        "logs/comparison.log",
    benchmark:
        "results/benchmarks/comparison.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        runs=comparison_runs,
        dpi=config["figures"]["dpi"],
    script:
        "../scripts/comparison.py"
