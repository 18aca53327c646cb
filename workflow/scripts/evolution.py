"""Rule evolution: critic_landscape.evolution.evolution_files for the representative seed."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.evolution import evolution_files
    from critic_landscape.tables import representative_file

    timer = Timer()
    path = representative_file(
        sm.input.representative, dict(zip(sm.params.seeds, sm.input.runs, strict=True))
    )
    summary = evolution_files(
        path,
        sm.output.evolution,
        sm.output.gif,
        projection=sm.params.projection,
        resolution=sm.params.resolution,
        seed=sm.params.seed,
        td_form=sm.params.td_form,
        margin=sm.params.margin,
    )
    log.info("evolution of %s: snapshots %s, %s", path, summary["snapshots"], timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
