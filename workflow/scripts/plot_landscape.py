"""Rule plot_landscape: critic_landscape.figures.surfaces.landscape_figures of a representative run."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.figures.surfaces import landscape_figures

    landscape_figures(
        sm.input.landscape,
        surface=[sm.output.surface, sm.output.surface_pdf],
        contour=[sm.output.contour, sm.output.contour_pdf],
        episode=sm.wildcards.episode,
        scale=sm.params.scale,
        levels=sm.params.levels,
        dot_every=sm.params.dot_every,
        dpi=sm.params.dpi,
        outcome=sm.wildcards.outcome,
    )
    log.info("figures of %s (%s)", sm.input.landscape, sm.wildcards.outcome)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
