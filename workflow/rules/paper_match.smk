# The spacecraft against the paper's run (docs/training.md, "Which unstated choices make the
# paper's spacecraft?"): config paper_match.enabled (config/sensitivity.yaml turns it on); its
# inputs are the plan's (Plan.paper_match_files), its config check settings.workflow_config's.


rule paper_match:
    """Per spacecraft setting: divergence, episodes, loss spike, failure, J~_H, PCA split, against the paper."""
    input:
        runs=PLAN.paper_match_files("run"),
        evaluations=PLAN.paper_match_files("evaluation"),
        indices=after_choice(PLAN.paper_match_files("indices")),
    output:
        table_csv=report_file(
            f"{layout.TABLES}/paper_match.csv", "paper_match", "Tables"
        ),
        table_md=f"{layout.TABLES}/paper_match.md",
        runs_csv=f"{layout.TABLES}/paper_match_runs.csv",
    log:
        "logs/paper_match.log",
    benchmark:
        "results/benchmarks/paper_match.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        spike_factor=PLAN.paper_match["spike_factor"],
        spike_after=PLAN.paper_match["spike_after"],
    script:
        "../scripts/paper_match.py"


rule plot_paper_match:
    """The paper-match figure: J~_H and the PCA split of every seed of every setting, with the paper's values."""
    input:
        runs_csv=f"{layout.TABLES}/paper_match_runs.csv",
    output:
        figure=report_file(
            f"{layout.FIGURES}/paper_match.png", "paper_match_figure", "Tables"
        ),
        figure_pdf=f"{layout.FIGURES}/paper_match.pdf",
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
