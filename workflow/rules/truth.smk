# The critic against the truth by simulation and the actor's closed loop (docs/truth.md,
# docs/closed_loop.md): per ADHDP run at the landmark episodes, a table and a figure per system,
# a J-against-Q figure per representative run.


rule truth:
    """The run's critic beside the frozen actor's true action values and signals on each batch,
    and the share of starts each landmark episode's actor holds."""
    input:
        run=layout.RUN,
        records=lambda wc: PLAN.truth_inputs(wc.system, wc.seed)["records"],
        probe=lambda wc: PLAN.truth_inputs(wc.system, wc.seed)["probe"],
        pool=fine_only(lambda wc: PLAN.truth_inputs(wc.system, wc.seed)["pool"]),
    output:
        files=PLAN.truth_outputs(),
    log:
        "logs/truth/{system}/seed{seed}.log",
    benchmark:
        "results/benchmarks/truth/{system}/seed{seed}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        batches=PLAN.truth["batches"],
        episodes=PLAN.truth_episodes,
        own_episodes=PLAN.episodes,
        settings=canonical(
            {k: v for k, v in PLAN.truth.items() if k not in ("enabled", "batches")}
        ),
    script:
        "../scripts/truth.py"


rule truth_summary:
    """Every run's agreement with the truth, region of attraction and closed-loop radius over
    the landmark episodes, converged and failed runs apart."""
    input:
        truth=after_choice(lambda wc: PLAN.truth_summary_inputs(wc.system)["truth"]),
        closed_loop=after_choice(
            lambda wc: PLAN.truth_summary_inputs(wc.system)["closed_loop"]
        ),
        evaluation=system_evaluations,
    output:
        png=report_file(
            f"{layout.TRUTH_SUMMARY_FIGURE}.png", "truth", "Truth and closed loop"
        ),
        pdf=f"{layout.TRUTH_SUMMARY_FIGURE}.pdf",
    log:
        "logs/truth_summary/{system}.log",
    benchmark:
        "results/benchmarks/truth_summary/{system}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        batch=lambda wc: PLAN.truth_summary_inputs(wc.system)["batch"][0],
        dpi=config["figures"]["dpi"],
    script:
        "../scripts/truth_summary.py"


rule truth_table:
    """The same numbers per seed, episode and batch, with each outcome's median and quartiles."""
    input:
        truth=after_choice(lambda wc: PLAN.truth_summary_inputs(wc.system)["truth"]),
        closed_loop=after_choice(
            lambda wc: PLAN.truth_summary_inputs(wc.system)["closed_loop"]
        ),
        evaluation=system_evaluations,
    output:
        csv=report_file(f"{layout.TRUTH_TABLE}.csv", "truth", "Truth and closed loop"),
        md=f"{layout.TRUTH_TABLE}.md",
    log:
        "logs/truth_table/{system}.log",
    benchmark:
        "results/benchmarks/truth_table/{system}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        batch=lambda wc: PLAN.truth_summary_inputs(wc.system)["batch"][0],
    script:
        "../scripts/truth_table.py"


rule plot_truth:
    """A representative run's critic J against the true Q at an early, the mid and the final
    episode."""
    input:
        truth=lambda wc: [
            path.format(system=wc.system, seed=representative_seed(wc))
            for path in PLAN.truth_outputs()[:-1]
        ],
    output:
        png=report_file(
            f"{layout.TRUTH_FIGURE}.png",
            "truth",
            "Truth and closed loop",
            subcategory="{system}",
            labels={
                "system": "{system}",
                "outcome": "{outcome}",
                "figure": "J against Q",
            },
        ),
        pdf=f"{layout.TRUTH_FIGURE}.pdf",
    log:
        "logs/plot_truth/{system}/{outcome}.log",
    benchmark:
        "results/benchmarks/plot_truth/{system}/{outcome}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
        outcome=alternatives(OUTCOMES),
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        dpi=config["figures"]["dpi"],
    script:
        "../scripts/plot_truth.py"
