"""Rule plot_run: critic_landscape.plotting.run_figures for the representative seed."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.plotting import RUN_FIGURES, run_figures
    from critic_landscape.tables import representative_file

    run = representative_file(
        sm.input.representative, dict(zip(sm.params.seeds, sm.input.runs, strict=True))
    )
    outputs = {
        name: [getattr(sm.output, name), getattr(sm.output, f"{name}_pdf")] for name in RUN_FIGURES
    }
    run_figures(run, outputs, loss_scale=sm.params.loss_scale, dpi=sm.params.dpi)
    log.info("figures of %s", run)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
