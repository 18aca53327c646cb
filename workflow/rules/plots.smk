rule plot_run:
    """Control result and training figures of a representative run (paper Figs. 3, 4, 6, 7)."""
    input:
        run=representative(layout.RUN),
    output:
        final_states=report_file(
            f"{layout.REP_FIGURES}/final_states.png",
            "final_states",
            "Control results",
            subcategory="{system}",
            labels={
                "system": "{system}",
                "outcome": "{outcome}",
                "figure": "final episode: states",
            },
        ),
        final_actions=report_file(
            f"{layout.REP_FIGURES}/final_actions.png",
            "final_actions",
            "Control results",
            subcategory="{system}",
            labels={
                "system": "{system}",
                "outcome": "{outcome}",
                "figure": "final episode: control",
            },
        ),
        episode_lengths=report_file(
            f"{layout.REP_FIGURES}/episode_lengths.png",
            "episode_lengths",
            "Control results",
            subcategory="{system}",
            labels={
                "system": "{system}",
                "outcome": "{outcome}",
                "figure": "steps per trial",
            },
        ),
        critic_loss=report_file(
            f"{layout.REP_FIGURES}/critic_loss.png",
            "critic_loss",
            "Training",
            subcategory="{system}",
            labels={
                "system": "{system}",
                "outcome": "{outcome}",
                "figure": "critic loss",
            },
        ),
        dJ_du=report_file(
            f"{layout.REP_FIGURES}/dJ_du.png",
            "dJ_du",
            "Training",
            subcategory="{system}",
            labels={"system": "{system}", "outcome": "{outcome}", "figure": "dJ/du"},
        ),
        final_states_pdf=f"{layout.REP_FIGURES}/final_states.pdf",
        final_actions_pdf=f"{layout.REP_FIGURES}/final_actions.pdf",
        episode_lengths_pdf=f"{layout.REP_FIGURES}/episode_lengths.pdf",
        critic_loss_pdf=f"{layout.REP_FIGURES}/critic_loss.pdf",
        dJ_du_pdf=f"{layout.REP_FIGURES}/dJ_du.pdf",
    log:
        "logs/plot_run/{system}/{outcome}.log",
    benchmark:
        "results/benchmarks/plot_run/{system}/{outcome}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        dpi=config["figures"]["dpi"],
        loss_scale=config["figures"]["loss_scale"],
    script:
        "../scripts/plot_run.py"


rule plot_offpolicy_run:
    """Evaluation rollout and training of a representative off-policy run (docs/offpolicy.md)."""
    input:
        run=representative(layout.RUN),
    output:
        evaluation=report_file(
            f"{layout.REP_FIGURES}/evaluation.png",
            "offpolicy_run",
            "Control results",
            subcategory="{system}",
            labels={
                "system": "{system}",
                "outcome": "{outcome}",
                "figure": "final policy",
            },
        ),
        training=report_file(
            f"{layout.REP_FIGURES}/training.png",
            "offpolicy_run",
            "Training",
            subcategory="{system}",
            labels={
                "system": "{system}",
                "outcome": "{outcome}",
                "figure": "returns",
            },
        ),
        evaluation_pdf=f"{layout.REP_FIGURES}/evaluation.pdf",
        training_pdf=f"{layout.REP_FIGURES}/training.pdf",
    log:
        "logs/plot_offpolicy_run/{system}/{outcome}.log",
    benchmark:
        "results/benchmarks/plot_offpolicy_run/{system}/{outcome}.tsv"
    wildcard_constraints:
        system=OFFPOLICY_SYSTEM,
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        dpi=config["figures"]["dpi"],
    script:
        "../scripts/plot_offpolicy_run.py"


rule plot_landscape:
    """3-D surface and 2-D contour with path of a representative landscape (paper Figs. 8-13)."""
    input:
        landscape=representative(layout.LANDSCAPE),
    output:
        surface=report_file(
            f"{layout.REP_FIGURES}/{{projection}}/{{episode}}_surface.png",
            "landscape_surface",
            "Landscapes",
            subcategory="{system}",
            labels={
                "system": "{system}",
                "outcome": "{outcome}",
                "projection": "{projection}",
                "episode": "{episode}",
                "view": "3-D surface",
            },
        ),
        contour=report_file(
            f"{layout.REP_FIGURES}/{{projection}}/{{episode}}_contour.png",
            "landscape_contour",
            "Landscapes",
            subcategory="{system}",
            labels={
                "system": "{system}",
                "outcome": "{outcome}",
                "projection": "{projection}",
                "episode": "{episode}",
                "view": "2-D contour and path",
            },
        ),
        surface_pdf=f"{layout.REP_FIGURES}/{{projection}}/{{episode}}_surface.pdf",
        contour_pdf=f"{layout.REP_FIGURES}/{{projection}}/{{episode}}_contour.pdf",
    log:
        "logs/plot_landscape/{system}/{outcome}/{projection}/{episode}.log",
    benchmark:
        "results/benchmarks/plot_landscape/{system}/{outcome}/{projection}/{episode}.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        dpi=config["figures"]["dpi"],
        scale=config["figures"]["landscape_scale"],
        levels=config["figures"]["contour_levels"],
        dot_every=config["figures"]["path_dot_every"],
    script:
        "../scripts/plot_landscape.py"


rule plot_pd:
    """Spacecraft PD baseline: attitude, rates and torque (paper Fig. 5)."""
    input:
        pd=layout.PD_RUN,
    output:
        states=report_file(
            f"{layout.FIGURES}/pd/states.png",
            "pd",
            "Control results",
            subcategory="PD baseline",
            labels={"system": "PD baseline", "figure": "attitude and rates"},
        ),
        actions=report_file(
            f"{layout.FIGURES}/pd/actions.png",
            "pd",
            "Control results",
            subcategory="PD baseline",
            labels={"system": "PD baseline", "figure": "torque"},
        ),
        states_pdf=f"{layout.FIGURES}/pd/states.pdf",
        actions_pdf=f"{layout.FIGURES}/pd/actions.pdf",
    log:
        "logs/plot_pd.log",
    benchmark:
        "results/benchmarks/plot_pd.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        dpi=config["figures"]["dpi"],
    script:
        "../scripts/plot_pd.py"


rule plot_stats:
    """Each index against the normalized cost over every run, and each system's AUROC (docs/statistics.md)."""
    input:
        evaluations=PLAN.all_evaluations(),
        indices=after_choice(PLAN.all_indices()),
        auroc=f"{layout.STATS}/auroc.csv",
    output:
        figure=report_file(
            f"{layout.FIGURES}/index_vs_cost.png",
            "index_vs_cost",
            "Across-seed statistics",
        ),
        figure_pdf=f"{layout.FIGURES}/index_vs_cost.pdf",
        auroc_figures=report_file(
            expand(layout.AUROC_FIGURE, system=PLAN.systems, ext="png"),
            "auroc_figure",
            "Across-seed statistics",
        ),
        auroc_figures_pdf=expand(layout.AUROC_FIGURE, system=PLAN.systems, ext="pdf"),
    log:
        "logs/plot_stats.log",
    benchmark:
        "results/benchmarks/plot_stats.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        episode=str(config["tables"]["episode"]),
        n_permutations=config["stats"]["n_permutations"],
        seed=config["stats"]["seed"],
        dpi=config["figures"]["dpi"],
        systems=PLAN.systems,
    script:
        "../scripts/plot_stats.py"


rule interactive:
    """Every representative landscape as one interactive 3-D page (plotly.js embedded once)."""
    input:
        landscapes=chosen(PLAN.representative_landscapes),
        representatives=PLAN.representative_files(),
    output:
        html=report_file(
            layout.INTERACTIVE,
            "interactive",
            "Landscapes",
            subcategory="interactive 3-D",
            labels={"view": "every representative landscape, interactive"},
        ),
    log:
        "logs/interactive.log",
    benchmark:
        "results/benchmarks/interactive.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    script:
        "../scripts/interactive.py"
