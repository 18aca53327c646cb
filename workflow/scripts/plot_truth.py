"""Rule plot_truth: critic_landscape.truth.figures.write_truth_run_figure of one run's truth
files (one per batch); output.png and output.pdf. params.episodes (optional): the panels'
episodes (default: the first, the run's mid and its final episode the files hold)."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.truth.figures import write_truth_run_figure

    timer = Timer()
    episodes = sm.params.get("episodes", None)
    made = write_truth_run_figure(
        list(sm.input.truth),
        [sm.output.png, sm.output.pdf],
        episodes,
        dpi=sm.params.get("dpi", 150),
    )
    log.info("%s, %s", ", ".join(map(str, made)), timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
