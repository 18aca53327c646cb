"""Rule framework_summary: critic_landscape.framework.summary_figures's figures across the
representative runs."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.analysis.representatives import representative_outcomes
    from critic_landscape.files.ncfile import read_nc
    from critic_landscape.framework.summary_figures import framework_summary_figures

    # (system, seed) -> outcome, from the representative choices
    outcome_of = representative_outcomes(sm.input.representatives)

    def by_run(paths):
        """(system, outcome) -> path, from each file's own system and seed attributes."""
        out = {}
        for path in paths:
            attrs = read_nc(path, variables=()).attrs
            out[(attrs["system"], outcome_of[(attrs["system"], int(attrs["seed"]))])] = path
        return out

    framework_summary_figures(
        {
            "actor_landscapes": [sm.output.actor, sm.output.actor_pdf],
            "trajectories": [sm.output.trajectory, sm.output.trajectory_pdf],
            "state_td": [sm.output.state_td, sm.output.state_td_pdf],
        },
        landscapes=by_run(sm.input.actor_landscapes),
        trajectories=by_run(sm.input.trajectories),
        state_td=by_run(sm.input.state_td),
        dpi=sm.params.dpi,
    )
    log.info("framework summary of %d representative runs", len(outcome_of))


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
