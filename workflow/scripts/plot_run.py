"""Rule plot_run: critic_landscape.figures.training_run.run_figures of a representative run."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.figures.training_run import RUN_FIGURES, run_figures

    outputs = {
        name: [getattr(sm.output, name), getattr(sm.output, f"{name}_pdf")] for name in RUN_FIGURES
    }
    run_figures(
        sm.input.run,
        outputs,
        loss_scale=sm.params.loss_scale,
        dpi=sm.params.dpi,
        outcome=sm.wildcards.outcome,
    )
    log.info("figures of %s (%s)", sm.input.run, sm.wildcards.outcome)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
