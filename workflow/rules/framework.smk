# The follow-up framework (Liu, Guo, Gill, arXiv 2603.14600; docs/framework.md): actor loss
# landscape under a frozen critic, time-Bellman-weights trajectory, state-TD map.


rule actor_landscape:
    """Actor loss under the critic frozen at the episode's end, over a plane in actor weights."""
    input:
        run=layout.RUN,
        records=snapshot_records,
    output:
        landscape=layout.ACTOR_LANDSCAPE,
    log:
        "logs/actor_landscape/{system}/seed{seed}/{projection}/{episode}.log",
    benchmark:
        "results/benchmarks/actor_landscape/{system}/seed{seed}/{projection}/{episode}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
        projection=alternatives(PLAN.framework_projections),
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        seed=lambda wc: PLAN.framework_direction_seed(wc.projection),
        resolution=config["framework"]["resolution"],
        margin=config["landscape"]["margin"],
        u_c=config["framework"]["u_c"],
    script:
        "../scripts/actor_landscape.py"


rule actor_indices:
    """Sharpness, basin areas and local anisotropy of one actor landscape (as rule indices)."""
    input:
        landscape=layout.ACTOR_LANDSCAPE,
    output:
        indices=layout.ACTOR_INDICES,
    log:
        "logs/actor_indices/{system}/seed{seed}/{projection}/{episode}.log",
    benchmark:
        "results/benchmarks/actor_indices/{system}/seed{seed}/{projection}/{episode}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
        projection=alternatives(PLAN.framework_projections),
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        epsilon=config["indices"]["epsilon"],
        rho=config["indices"]["rho"],
        fit_radius=config["indices"]["fit_radius"],
        seed=lambda wc: int(wc.seed),
    script:
        "../scripts/indices.py"


rule trajectory:
    """Time, TD error and actor-plane coordinates of every recorded step and episode end, on
    the actor plane of the final episode (or the first snapshot)."""
    input:
        run=layout.RUN,
        records=framework_records,
    output:
        trajectory=layout.TRAJECTORY,
    log:
        "logs/trajectory/{system}/seed{seed}/{projection}.log",
    benchmark:
        "results/benchmarks/trajectory/{system}/seed{seed}/{projection}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
        projection=alternatives(PLAN.framework_projections),
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        # the actor landscape's plane of the summary episode: the same construction and seed
        episode=PLAN.summary_episode,
        seed=lambda wc: PLAN.framework_direction_seed(wc.projection),
    script:
        "../scripts/trajectory.py"


rule state_td:
    """Binned TD error and critic-update share over the state space, live and frozen critic."""
    input:
        run=layout.RUN,
        records=framework_records,
    output:
        state_td=layout.STATE_TD,
    log:
        "logs/state_td/{system}/seed{seed}/{episode}.log",
    benchmark:
        "results/benchmarks/state_td/{system}/seed{seed}/{episode}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        td_form=config["landscape"]["td_form"],
        bins=config["framework"]["bins"],
    script:
        "../scripts/state_td.py"


rule plot_framework:
    """The framework's figures of one representative run (one job: matplotlib loads once)."""
    input:
        actor_landscapes=representative_framework("actor_landscape"),
        trajectories=representative_framework("trajectory"),
        state_td=representative_framework("state_td"),
    output:
        figures=expand(
            f"{layout.FRAMEWORK_FIGURES}/{{name}}.{{ext}}",
            name=PLAN.framework_figure_names,
            ext=["png", "pdf"],
            allow_missing=True,
        ),
    log:
        "logs/plot_framework/{system}/{outcome}.log",
    benchmark:
        "results/benchmarks/plot_framework/{system}/{outcome}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        projections=PLAN.framework_projections,
        episodes=PLAN.episodes,
        trajectory_episode=PLAN.summary_episode,
        dpi=config["figures"]["dpi"],
        levels=config["figures"]["contour_levels"],
    script:
        "../scripts/plot_framework.py"


rule framework_summary:
    """One figure per framework component across every system's representatives."""
    input:
        representatives=PLAN.representative_files(),
        actor_landscapes=chosen(PLAN.summary_framework, "actor_landscape"),
        trajectories=chosen(PLAN.summary_framework, "trajectory"),
        state_td=chosen(PLAN.summary_framework, "state_td"),
    output:
        actor=report_file(
            f"{layout.FIGURES}/framework/actor_landscapes.png",
            "framework_actor",
            "Framework (arXiv 2603.14600)",
            labels={"figure": "actor landscapes"},
        ),
        trajectory=report_file(
            f"{layout.FIGURES}/framework/trajectories.png",
            "framework_trajectory",
            "Framework (arXiv 2603.14600)",
            labels={"figure": "time-Bellman-weights trajectories"},
        ),
        state_td=report_file(
            f"{layout.FIGURES}/framework/state_td.png",
            "framework_state_td",
            "Framework (arXiv 2603.14600)",
            labels={"figure": "state-TD maps"},
        ),
        actor_pdf=f"{layout.FIGURES}/framework/actor_landscapes.pdf",
        trajectory_pdf=f"{layout.FIGURES}/framework/trajectories.pdf",
        state_td_pdf=f"{layout.FIGURES}/framework/state_td.pdf",
    log:
        "logs/framework_summary.log",
    benchmark:
        "results/benchmarks/framework_summary.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        dpi=config["figures"]["dpi"],
    script:
        "../scripts/framework_summary.py"


rule framework_table:
    """The indices of every representative's actor landscapes, as CSV and Markdown."""
    input:
        representatives=PLAN.representative_files(),
        actor_indices=chosen(PLAN.representative_actor_indices),
    output:
        csv=report_file(
            f"{layout.TABLES}/framework_actor_indices.csv", "framework_table", "Tables"
        ),
        md=f"{layout.TABLES}/framework_actor_indices.md",
    log:
        "logs/framework_table.log",
    benchmark:
        "results/benchmarks/framework_table.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    script:
        "../scripts/framework_table.py"
