"""Rule stats: critic_landscape.analysis.stats_job.write_statistics (stats and separation over all runs)."""

from pathlib import Path

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.analysis.stats_job import write_statistics

    written = write_statistics(
        list(sm.input.evaluations),
        list(sm.input.indices),
        out_dir=Path(sm.output.correlations).parent,
        n_resamples=sm.params.n_resamples,
        n_permutations=sm.params.n_permutations,
        seed=sm.params.seed,
    )
    log.info("wrote %s", ", ".join(map(str, written.values())))


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
