"""Rule plot_pd: critic_landscape.figures.episode.pd_figures."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.figures.episode import pd_figures

    pd_figures(
        sm.input.pd,
        states=[sm.output.states, sm.output.states_pdf],
        actions=[sm.output.actions, sm.output.actions_pdf],
        dpi=sm.params.dpi,
    )
    log.info("PD figures written")


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
