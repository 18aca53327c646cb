"""Rules record and record_evolution: critic_landscape.adhdp.training.record_episodes, written by write_records."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.adhdp.training import record_episodes, write_records
    from critic_landscape.files.runs import open_run

    timer = Timer()
    ds = record_episodes(
        sm.params.settings, sm.params.seed, sm.params.episodes, open_run(sm.input.run)
    )
    write_records(ds, sm.output.records)
    log.info(
        "replayed %s seed %s: recorded episodes %s of the requested %s, %s",
        sm.wildcards.system,
        sm.params.seed,
        ds.attrs["recorded_episodes"],
        ds.attrs["requested_episodes"],
        timer,
    )


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
