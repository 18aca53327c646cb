"""Rule plot_stats: critic_landscape.tables.write_index_vs_cost (index against cost, all runs)."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.tables import write_index_vs_cost

    path = write_index_vs_cost(
        list(sm.input.evaluations),
        list(sm.input.indices),
        figure=[sm.output.figure, sm.output.figure_pdf],
        episode=sm.params.episode,
        n_permutations=sm.params.n_permutations,
        seed=sm.params.seed,
        dpi=sm.params.dpi,
    )
    log.info("wrote %s", path)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
