"""Rule landscape: critic_landscape.landscape.landscape_from_run_file, written by write_landscape."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.landscape import landscape_from_run_file, write_landscape

    timer = Timer()
    ds = landscape_from_run_file(
        sm.input.run,
        projection=sm.wildcards.projection,
        episode=sm.wildcards.episode,
        resolution=sm.params.resolution,
        seed=sm.params.projection.get("seed", 0),
        td_form=sm.params.td_form,
        margin=sm.params.margin,
    )
    write_landscape(ds, sm.output.landscape)
    log.info(
        "landscape %s x %s, reference episode %s, %s",
        ds.sizes.get("alpha"),
        ds.sizes.get("beta"),
        ds.attrs.get("reference_episode"),
        timer,
    )


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
