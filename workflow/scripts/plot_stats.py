"""Rule plot_stats: critic_landscape.figures.stats.plot_index_vs_cost (index against cost, all runs,
with the rank correlations of critic_landscape.analysis.bootstrap) and
critic_landscape.diagnosis.figures.write_separation_figures (each system's AUROC, from auroc.csv)."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.analysis.bootstrap import as_table, correlations
    from critic_landscape.analysis.job_json import iter_json_files, read_json_files
    from critic_landscape.analysis.stats_job import stats_frame
    from critic_landscape.diagnosis.auroc_table import read_auroc_table
    from critic_landscape.diagnosis.figures import write_separation_figures
    from critic_landscape.figures.stats import plot_index_vs_cost

    records = stats_frame(read_json_files(sm.input.evaluations), iter_json_files(sm.input.indices))
    table = as_table(records)
    corr = correlations(table, n_permutations=sm.params.n_permutations, seed=sm.params.seed)
    path = plot_index_vs_cost(
        table,
        corr,
        sm.output.figure,
        sm.output.figure_pdf,
        episode=str(sm.params.episode),
        dpi=sm.params.dpi,
    )
    figures = {
        system: [png, pdf]
        for system, png, pdf in zip(
            sm.params.systems, sm.output.auroc_figures, sm.output.auroc_figures_pdf, strict=True
        )
    }
    written = write_separation_figures(
        read_auroc_table(sm.input.auroc, "separation"), figures, dpi=sm.params.dpi
    )
    log.info("wrote %s, %s", path, ", ".join(map(str, written.values())))


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
