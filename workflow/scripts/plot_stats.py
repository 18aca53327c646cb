"""Rule plot_stats: critic_landscape.analysis.tables.write_index_vs_cost (index against cost, all runs)
and critic_landscape.analysis.separation.write_separation_figures (each system's AUROC, from auroc.csv)."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.analysis.separation import write_separation_figures
    from critic_landscape.analysis.tables import write_index_vs_cost

    path = write_index_vs_cost(
        list(sm.input.evaluations),
        list(sm.input.indices),
        figure=[sm.output.figure, sm.output.figure_pdf],
        episode=sm.params.episode,
        n_permutations=sm.params.n_permutations,
        seed=sm.params.seed,
        dpi=sm.params.dpi,
    )
    figures = {
        system: [png, pdf]
        for system, png, pdf in zip(
            sm.params.systems, sm.output.auroc_figures, sm.output.auroc_figures_pdf, strict=True
        )
    }
    written = write_separation_figures(sm.input.auroc, figures, dpi=sm.params.dpi)
    log.info("wrote %s, %s", path, ", ".join(map(str, written.values())))


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
