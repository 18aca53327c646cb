rule plot_run:
    """Control result and training figures of a system's representative run (paper Figs. 3, 4, 6, 7)."""
    input:
        runs=system_runs,
        representative=REPRESENTATIVE,
    output:
        final_states=report(
            f"{FIGURES}/{{system}}/final_states.png",
            caption="../report/final_states.rst",
            category="Control results",
            subcategory="{system}",
            labels={"system": "{system}", "figure": "final episode: states"},
        ),
        final_actions=report(
            f"{FIGURES}/{{system}}/final_actions.png",
            caption="../report/final_actions.rst",
            category="Control results",
            subcategory="{system}",
            labels={"system": "{system}", "figure": "final episode: control"},
        ),
        episode_lengths=report(
            f"{FIGURES}/{{system}}/episode_lengths.png",
            caption="../report/episode_lengths.rst",
            category="Control results",
            subcategory="{system}",
            labels={"system": "{system}", "figure": "steps per trial"},
        ),
        critic_loss=report(
            f"{FIGURES}/{{system}}/critic_loss.png",
            caption="../report/critic_loss.rst",
            category="Training",
            subcategory="{system}",
            labels={"system": "{system}", "figure": "critic loss"},
        ),
        dJ_du=report(
            f"{FIGURES}/{{system}}/dJ_du.png",
            caption="../report/dJ_du.rst",
            category="Training",
            subcategory="{system}",
            labels={"system": "{system}", "figure": "dJ/du"},
        ),
        final_states_pdf=f"{FIGURES}/{{system}}/final_states.pdf",
        final_actions_pdf=f"{FIGURES}/{{system}}/final_actions.pdf",
        episode_lengths_pdf=f"{FIGURES}/{{system}}/episode_lengths.pdf",
        critic_loss_pdf=f"{FIGURES}/{{system}}/critic_loss.pdf",
        dJ_du_pdf=f"{FIGURES}/{{system}}/dJ_du.pdf",
    log:
        "logs/plot_run/{system}.log",
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        seeds=SEEDS,
        dpi=config["figures"]["dpi"],
        loss_scale=config["figures"]["loss_scale"],
    script:
        "../scripts/plot_run.py"


rule plot_landscape:
    """3-D surface and 2-D contour with path of a representative landscape (paper Figs. 8-13)."""
    input:
        landscapes=seed_landscapes,
        representative=REPRESENTATIVE,
    output:
        surface=report(
            f"{FIGURES}/{{system}}/{{projection}}/{{episode}}_surface.png",
            caption="../report/landscape_surface.rst",
            category="Landscapes",
            subcategory="{system}",
            labels={
                "system": "{system}",
                "projection": "{projection}",
                "episode": "{episode}",
                "view": "3-D surface",
            },
        ),
        contour=report(
            f"{FIGURES}/{{system}}/{{projection}}/{{episode}}_contour.png",
            caption="../report/landscape_contour.rst",
            category="Landscapes",
            subcategory="{system}",
            labels={
                "system": "{system}",
                "projection": "{projection}",
                "episode": "{episode}",
                "view": "2-D contour and path",
            },
        ),
        surface_pdf=f"{FIGURES}/{{system}}/{{projection}}/{{episode}}_surface.pdf",
        contour_pdf=f"{FIGURES}/{{system}}/{{projection}}/{{episode}}_contour.pdf",
    log:
        "logs/plot_landscape/{system}/{projection}/{episode}.log",
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        seeds=SEEDS,
        dpi=config["figures"]["dpi"],
        scale=config["figures"]["landscape_scale"],
        levels=config["figures"]["contour_levels"],
        dot_every=config["figures"]["path_dot_every"],
    script:
        "../scripts/plot_landscape.py"


rule plot_pd:
    """Spacecraft PD baseline: attitude, rates and torque (paper Fig. 5)."""
    input:
        pd=PD_RUN,
    output:
        states=report(
            f"{FIGURES}/pd/states.png",
            caption="../report/pd.rst",
            category="Control results",
            subcategory="PD baseline",
            labels={"system": "PD baseline", "figure": "attitude and rates"},
        ),
        actions=report(
            f"{FIGURES}/pd/actions.png",
            caption="../report/pd.rst",
            category="Control results",
            subcategory="PD baseline",
            labels={"system": "PD baseline", "figure": "torque"},
        ),
        states_pdf=f"{FIGURES}/pd/states.pdf",
        actions_pdf=f"{FIGURES}/pd/actions.pdf",
    log:
        "logs/plot_pd.log",
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        dpi=config["figures"]["dpi"],
    script:
        "../scripts/plot_pd.py"


rule interactive:
    """Every representative landscape as one interactive 3-D page (plotly.js embedded once)."""
    input:
        landscapes=every_seed_landscape,
        representatives=expand(REPRESENTATIVE, system=SYSTEMS),
    output:
        html=report(
            INTERACTIVE,
            caption="../report/interactive.rst",
            category="Landscapes",
            subcategory="interactive 3-D",
            labels={"view": "every representative landscape, interactive"},
        ),
    log:
        "logs/interactive.log",
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        systems=SYSTEMS,
        surfaces=SURFACES,
        seeds=SEEDS,
    script:
        "../scripts/interactive.py"
