"""Rule plot_offpolicy_run: critic_landscape.figures.offpolicy.offpolicy_run_figures."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.figures.offpolicy import OFFPOLICY_RUN_FIGURES, offpolicy_run_figures

    outputs = {
        name: [getattr(sm.output, name), getattr(sm.output, f"{name}_pdf")]
        for name in OFFPOLICY_RUN_FIGURES
    }
    offpolicy_run_figures(sm.input.run, outputs, dpi=sm.params.dpi, outcome=sm.wildcards.outcome)
    log.info("figures of %s (%s)", sm.input.run, sm.wildcards.outcome)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
