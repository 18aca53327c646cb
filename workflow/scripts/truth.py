"""Rule truth: critic_landscape.truth.landmarks.landmark_truth, a truth file per batch and the
closed-loop file of one run at the landmark episodes."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.truth.landmarks import landmark_truth

    timer = Timer()
    batches = list(sm.params.batches)
    done = landmark_truth(
        sm.input.run,
        dict(zip(batches, sm.output.files[: len(batches)], strict=True)),
        sm.output.files[len(batches)],
        episodes=list(sm.params.episodes),
        own_episodes=list(sm.params.own_episodes),
        records=list(sm.input.records),
        probe=sm.input.probe[0] if len(sm.input.probe) else None,
        pool_runs=list(sm.input.pool),
        settings=dict(sm.params.settings),
    )
    for name, what in done.items():
        log.info("%s: episodes %s, left out %s", name, what["episodes"], what["left_out"])
    log.info("truth and closed loop, %s", timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
