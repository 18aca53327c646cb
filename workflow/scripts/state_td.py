"""Rule state_td: critic_landscape.framework.state_td.state_td_data_from_run_file, written by
files.ncfile.write_file (kind "state_td")."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.framework.state_td import state_td_data_from_run_file

    timer = Timer()
    data = state_td_data_from_run_file(
        sm.input.run,
        episode=sm.wildcards.episode,
        td_form=sm.params.td_form,
        bins=sm.params.bins,
        records=list(sm.input.records),
    )
    write_file(data, sm.output.state_td, "state_td")
    log.info("state-TD map of %s steps, %s", data.attrs.get("n_steps"), timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
