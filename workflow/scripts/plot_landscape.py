"""Rule plot_landscape: critic_landscape.plotting.landscape_figures for the representative seed."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.plotting import landscape_figures
    from critic_landscape.tables import representative_file

    path = representative_file(
        sm.input.representative, dict(zip(sm.params.seeds, sm.input.landscapes, strict=True))
    )
    landscape_figures(
        path,
        surface=[sm.output.surface, sm.output.surface_pdf],
        contour=[sm.output.contour, sm.output.contour_pdf],
        episode=sm.wildcards.episode,
        scale=sm.params.scale,
        levels=sm.params.levels,
        dot_every=sm.params.dot_every,
        dpi=sm.params.dpi,
    )
    log.info("figures of %s", path)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
