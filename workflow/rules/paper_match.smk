# The spacecraft against the paper's run (docs/training.md, "Which unstated choices make the
# paper's spacecraft?"); its inputs and the config check are in paper_match_inputs.smk.


rule paper_match:
    """Per spacecraft setting: divergence, episodes, loss spike, failure, J~_H, PCA split, against the paper."""
    input:
        runs=paper_match_files("run"),
        evaluations=paper_match_files("evaluation"),
        indices=paper_match_files("indices"),
    output:
        table_csv=report_file(f"{TABLES}/paper_match.csv", "paper_match", "Tables"),
        table_md=f"{TABLES}/paper_match.md",
        runs_csv=f"{TABLES}/paper_match_runs.csv",
    log:
        "logs/paper_match.log",
    benchmark:
        "results/benchmarks/paper_match.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        spike_factor=PAPER_MATCH["spike_factor"],
        spike_after=PAPER_MATCH["spike_after"],
    script:
        "../scripts/paper_match.py"


rule plot_paper_match:
    """The paper-match figure: J~_H and the PCA split of every seed of every setting, with the paper's values."""
    input:
        runs_csv=f"{TABLES}/paper_match_runs.csv",
    output:
        figure=report_file(f"{FIGURES}/paper_match.png", "paper_match_figure", "Tables"),
        figure_pdf=f"{FIGURES}/paper_match.pdf",
    log:
        "logs/plot_paper_match.log",
    benchmark:
        "results/benchmarks/plot_paper_match.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        dpi=config["figures"]["dpi"],
    script:
        "../scripts/plot_paper_match.py"
