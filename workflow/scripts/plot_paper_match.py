"""Rule plot_paper_match: critic_landscape.figures.paper_match.plot_paper_match."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.figures.paper_match import plot_paper_match

    paths = plot_paper_match(
        sm.input.runs_csv, [sm.output.figure, sm.output.figure_pdf], dpi=sm.params.dpi
    )
    log.info("wrote %s", ", ".join(map(str, paths)))


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
