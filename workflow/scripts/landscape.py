"""Rule landscape: critic_landscape.landscape.run_landscape.landscape_data_from_run_file, written by files.ncfile.write_file (kind "landscape")."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.landscape.run_landscape import landscape_data_from_run_file

    timer = Timer()
    data = landscape_data_from_run_file(
        sm.input.run,
        projection=sm.wildcards.projection,
        episode=sm.wildcards.episode,
        resolution=sm.params.resolution,
        seed=sm.params.projection.get("seed", 0),
        td_form=sm.params.td_form,
        margin=sm.params.margin,
        records=sm.input.records,
    )
    write_file(data, sm.output.landscape, "landscape")
    log.info(
        "landscape %s x %s, reference episode %s, engine %s, %s",
        data.sizes.get("alpha"),
        data.sizes.get("beta"),
        data.attrs.get("reference_episode"),
        data.attrs.get("engine"),
        timer,
    )


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
