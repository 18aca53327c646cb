"""Rule evolution: critic_landscape.landscape.evolution.evolution_files of a representative run."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.landscape.evolution import evolution_files

    timer = Timer()
    summary = evolution_files(
        sm.input.run,
        sm.output.evolution,
        sm.output.gif,
        projection=sm.params.projection,
        resolution=sm.params.resolution,
        seed=sm.params.seed,
        td_form=sm.params.td_form,
        margin=sm.params.margin,
        records=list(sm.input.records),
        outcome=sm.wildcards.outcome,
    )
    log.info("evolution of %s: snapshots %s, %s", sm.input.run, summary["snapshots"], timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
