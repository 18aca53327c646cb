"""Rule curvature_table: critic_landscape.analysis.curvature_table.write_curvature_table."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.analysis.curvature_table import write_curvature_table

    df = write_curvature_table(list(sm.input.curvatures), sm.output.table)
    log.info("curvature table: %d rows, planes %s", len(df), sorted(set(df["plane"])))


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
