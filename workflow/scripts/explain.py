"""Rule explain: critic_landscape.explain.build.pipeline_explanation of a representative run,
from the files and figures the workflow made of it (input.files and input.figures, by name) and
the landmark study's findings; output.page and output.summary."""

from pathlib import Path

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.explain.build import pipeline_explanation

    timer = Timer()
    names, figure_names = sm.params.names, sm.params.figure_names
    summary = pipeline_explanation(
        sm.input.run,
        dict(zip(names, sm.input.files, strict=True)),
        dict(zip(figure_names, sm.input.figures, strict=True)),
        Path(sm.output.page).parent,
        sm.params.episodes,
        findings=sm.input.findings[0] if sm.input.findings else None,
    )
    log.info("%s: %d figures, absent %s, %s", sm.output.page, len(summary["figures"]),
             [a["section"] for a in summary["absent"]], timer)  # fmt: skip


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
