"""Rule plot_diagnosis: critic_landscape.diagnosis.figures.write_diagnosis_figures (from diagnosis.csv)."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.diagnosis.auroc_table import read_auroc_table
    from critic_landscape.diagnosis.figures import write_diagnosis_figures

    figures = {
        system: [png, pdf]
        for system, png, pdf in zip(
            sm.params.systems, sm.output.figures, sm.output.figures_pdf, strict=True
        )
    }
    written = write_diagnosis_figures(
        read_auroc_table(sm.input.diagnosis, "diagnosis"), figures, dpi=sm.params.dpi
    )
    log.info("wrote %s", ", ".join(map(str, written.values())))


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
