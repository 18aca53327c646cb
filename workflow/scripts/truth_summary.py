"""Rule truth_summary: one system's truth and closed-loop files of every seed, with each seed's
outcome from its evaluation JSON: critic_landscape.truth.figures.write_truth_summary_figure
(output.png, output.pdf; params.batch, default probe) and
critic_landscape.truth.table.write_truth_table (output.csv, output.md)."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.truth.figures import write_truth_summary_figure
    from critic_landscape.truth.table import seed_outcomes, write_truth_table

    timer = Timer()
    outcomes = seed_outcomes(sm.input.evaluation)
    truth, loops = list(sm.input.truth), list(sm.input.closed_loop)
    made = write_truth_summary_figure(truth, loops, outcomes, [sm.output.png, sm.output.pdf],
                                      batch=sm.params.get("batch", "probe"),
                                      dpi=sm.params.get("dpi", 150))  # fmt: skip
    table = write_truth_table(truth, loops, outcomes, sm.output.csv, sm.output.md)
    log.info("%s, %s, %s", ", ".join(map(str, made)), ", ".join(map(str, table.values())), timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
