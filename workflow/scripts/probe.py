"""Rule probe: critic_landscape.comparable.probe.probe_data, written by files.ncfile.write_file (kind "probe")."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.comparable.probe import probe_data
    from critic_landscape.files.ncfile import write_file

    timer = Timer()
    ds = probe_data(sm.params.settings, sm.params.probe, sm.wildcards.system)
    write_file(ds, sm.output.probe, "probe")
    log.info(
        "probe of %s: %d samples, %d failures, %s",
        sm.wildcards.system,
        ds.attrs["n_samples"],
        ds.attrs["n_failures"],
        timer,
    )


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
