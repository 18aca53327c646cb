"""Rule evolution: critic_landscape.landscape.evolution builds and writes the evolution of a
representative run, critic_landscape.figures.evolution.animate draws it as a GIF."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.figures.evolution import animate, check_gif_path
    from critic_landscape.landscape.evolution import evolution_from_run_file, write_evolution

    timer = Timer()
    check_gif_path(sm.output.gif)
    evo = evolution_from_run_file(
        sm.input.run,
        projection=sm.params.projection,
        resolution=sm.params.resolution,
        seed=sm.params.seed,
        td_form=sm.params.td_form,
        margin=sm.params.margin,
        records=list(sm.input.records),
        outcome=sm.wildcards.outcome,
    )
    write_evolution(evo, sm.output.evolution)
    animate(evo, sm.output.gif)
    snapshots = [int(e) for e in evo["snapshot_episode"].values]
    log.info("evolution of %s: snapshots %s, %s", sm.input.run, snapshots, timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
