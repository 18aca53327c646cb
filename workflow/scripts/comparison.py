"""Rule comparison: critic_landscape.analysis.comparison and critic_landscape.figures.comparison."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.analysis.comparison import (
        comparison_frame,
        head_losses_at_centre,
        write_comparison_table,
    )
    from critic_landscape.figures.comparison import comparison_figure

    runs = [run for run in sm.params.runs if run["seed"] is not None]
    missing = [run for run in sm.params.runs if run["seed"] is None]
    frame = comparison_frame(
        runs,
        list(sm.input.indices),
        list(sm.input.evaluations),
        [head_losses_at_centre(path) for path in sm.input.landscapes],
    )
    note = (
        "Each row is the representative run of its system's outcome (results/representative); "
        "indices on the landscape of the compared plane and episode (the mean of the Q heads "
        "for an off-policy run)."
    )
    for run in missing:
        note += f" {run['label']}: {run['system']} has no {run['outcome']} run among its seeds."
    write_comparison_table(frame, sm.output.csv, sm.output.md, note)
    comparison_figure(
        list(sm.input.landscapes),
        [run["label"] for run in runs],
        [sm.output.figure, sm.output.figure_pdf],
        dpi=sm.params.dpi,
    )
    log.info("comparison of %s runs (%s missing)", len(runs), len(missing))


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
