"""Rule plot_probe: critic_landscape.comparable.figures.probe_coverage_figure."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.comparable.figures import probe_coverage_figure

    probe_coverage_figure(
        sm.input.probe, sm.input.runs, [sm.output.png, sm.output.pdf], dpi=sm.params.dpi
    )
    log.info("probe coverage of %s over %d runs", sm.wildcards.system, len(sm.input.runs))


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
