"""Rule plot_settings_sweep: critic_landscape.diagnosis.figures.plot_settings_sweep (from the table)."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.diagnosis.auroc_table import read_auroc_table
    from critic_landscape.diagnosis.figures import plot_settings_sweep

    path = plot_settings_sweep(
        read_auroc_table(sm.input.table, "settings_sweep"),
        sm.wildcards.system,
        [sm.output.figure, sm.output.figure_pdf],
        dpi=sm.params.dpi,
    )
    log.info("wrote %s", path)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
