"""Rule truth_table: critic_landscape.truth.table.write_truth_table of one system's truth and
closed-loop files of every seed (output.csv, output.md)."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.truth.table import seed_outcomes, write_truth_table

    timer = Timer()
    outcomes = seed_outcomes(sm.input.evaluation)
    table = write_truth_table(
        list(sm.input.truth), list(sm.input.closed_loop), outcomes, sm.output.csv, sm.output.md
    )
    log.info("%s, %s", ", ".join(map(str, table.values())), timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
