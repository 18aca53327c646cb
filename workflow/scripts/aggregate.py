"""Rule aggregate: critic_landscape.analysis.tables.aggregate (Table 1 and the tidy tables)."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.analysis.tables import TABLE_FILES, aggregate

    written = aggregate(
        list(sm.input.evaluations),
        list(sm.input.indices),
        list(sm.input.representatives),
        outputs={name: getattr(sm.output, name) for name in TABLE_FILES},
        projection=sm.params.projection,
        episode=sm.params.episode,
        systems=sm.params.systems,
        index_settings=sm.params.index_settings,
        horizon=sm.params.horizon,
        probe_indices_paths=list(sm.input.probe_indices),
    )
    log.info("wrote %s", ", ".join(map(str, written.values())))


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
