"""Rule paper_match: critic_landscape.analysis.paper_match.paper_match (the spacecraft settings
against the paper's run)."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.analysis.paper_match import PAPER_MATCH_FILES, paper_match

    table, _ = paper_match(
        list(sm.input.runs),
        list(sm.input.evaluations),
        list(sm.input.indices),
        outputs={name: getattr(sm.output, name) for name in PAPER_MATCH_FILES},
        spike_factor=sm.params.spike_factor,
        spike_after=sm.params.spike_after,
    )
    log.info(
        "%d settings, %d reproduce the paper's run", len(table), int(table["reproduces"].sum())
    )


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
