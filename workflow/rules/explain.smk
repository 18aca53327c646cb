# One run explained as a page (critic_landscape.explain; docs/cli.md): each representative run's
# outcome, landscapes, TD spectrum, truth and closed loop with their numbers, assembled from the
# files and figures the other rules made of it (nothing recomputed).


rule explain:
    """A representative run's page: the verdict table, its figures with captions, the sections
    absent and why."""
    input:
        run=representative(layout.RUN),
        files=lambda wc: list(
            PLAN.explain_inputs(wc.system, representative_seed(wc)).values()
        ),
        figures=lambda wc: list(PLAN.explain_figures(wc.system, wc.outcome).values()),
        # what the landmark study found each measurement to mean (its verdict column)
        findings=[f"{layout.FORECAST_FINDINGS}.csv"] if PLAN.forecast_files() else [],
    output:
        page=report_file(
            layout.EXPLAIN_PAGE,
            "explain",
            "Explained runs",
            subcategory="{system}",
            labels={
                "system": "{system}",
                "outcome": "{outcome}",
                "figure": "explained run",
            },
        ),
        summary=layout.EXPLAIN_SUMMARY,
    log:
        "logs/explain/{system}/{outcome}.log",
    benchmark:
        "results/benchmarks/explain/{system}/{outcome}.tsv"
    wildcard_constraints:
        outcome=alternatives(OUTCOMES),
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        names=lambda wc: list(PLAN.explain_inputs(wc.system, representative_seed(wc))),
        figure_names=lambda wc: list(PLAN.explain_figures(wc.system, wc.outcome)),
        episodes=lambda wc: ",".join(PLAN.explain_episodes(wc.system)),
    script:
        "../scripts/explain.py"
