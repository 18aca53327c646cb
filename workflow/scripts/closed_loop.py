"""Rule closed_loop: critic_landscape.closed_loop.closed_loop_file.closed_loop_data_from_run_file
of one run, written by files.ncfile.write_file (kind "closed_loop").

params.episode: final, mid, a number or all; params.options (optional): horizon, starts,
spread, seed.
"""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.closed_loop.closed_loop_file import closed_loop_data_from_run_file
    from critic_landscape.files.ncfile import write_file

    timer = Timer()
    options = dict(sm.params.get("options", {}) or {})
    ds = closed_loop_data_from_run_file(sm.input.run, episode=sm.params.episode, **options)
    write_file(ds, sm.output.closed_loop, "closed_loop")
    log.info("closed loop of %d episodes, %d starts, %s", ds.sizes["episode"],
             int(ds.attrs["starts"]), timer)  # fmt: skip


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
