"""Rule forecast: critic_landscape.forecast.report.run_study over every ADHDP run's files."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.forecast.report import run_study

    timer = Timer()
    inputs = {name: list(sm.input[name]) for name in sm.input.keys()}
    summary = run_study(
        inputs,
        configurations=sm.params.configurations,
        seeds=sm.params.seeds,
        landmarks=sm.params.landmarks,
        training_seeds=sm.params.training_seeds,
        n_resamples=sm.params.n_resamples,
        outputs=list(sm.output.files),
    )
    log.info("%s, %s", summary, timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
