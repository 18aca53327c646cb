"""Rule truth_summary: one system's truth and closed-loop files of every seed, with each seed's
outcome from its evaluation JSON: critic_landscape.truth.figures.write_truth_summary_figure
(output.png, output.pdf; params.batch, the batch the agreement is read on)."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.truth.figures import write_truth_summary_figure
    from critic_landscape.truth.table import seed_outcomes

    timer = Timer()
    outcomes = seed_outcomes(sm.input.evaluation)
    made = write_truth_summary_figure(
        list(sm.input.truth),
        list(sm.input.closed_loop),
        outcomes,
        [sm.output.png, sm.output.pdf],
        batch=sm.params.get("batch", "probe"),
        dpi=sm.params.get("dpi", 150),
    )
    log.info("%s, %s", ", ".join(map(str, made)), timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
