"""Rule actor_landscape: critic_landscape.framework.actor_landscape.actor_landscape_data_from_run_file,
written by files.ncfile.write_file (kind "actor_landscape")."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.framework.actor_landscape import actor_landscape_data_from_run_file

    timer = Timer()
    data = actor_landscape_data_from_run_file(
        sm.input.run,
        projection=sm.wildcards.projection,
        episode=sm.wildcards.episode,
        resolution=sm.params.resolution,
        seed=sm.params.seed,
        margin=sm.params.margin,
        records=list(sm.input.records),
        u_c=sm.params.u_c,
    )
    write_file(data, sm.output.landscape, "actor_landscape")
    log.info(
        "actor landscape, reference episode %s, engine %s, %s",
        data.attrs.get("reference_episode"),
        data.attrs.get("engine"),
        timer,
    )


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
