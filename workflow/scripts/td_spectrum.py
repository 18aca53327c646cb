"""Rule td_spectrum: critic_landscape.td_spectrum.spectrum.td_spectrum_data_from_run_file at
every episode end, written by files.ncfile.write_file (kind "td_spectrum")."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.td_spectrum.spectrum import td_spectrum_data_from_run_file

    timer = Timer()
    probe = sm.input.probe[0] if len(sm.input.probe) else None
    data = td_spectrum_data_from_run_file(sm.input.run, episode=sm.params.episode, probe=probe)
    write_file(data, sm.output.spectrum, "td_spectrum")
    log.info(
        "TD spectrum of %d episode ends, batch %s, %s",
        data.sizes["episode"],
        data.attrs["batch"],
        timer,
    )


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
