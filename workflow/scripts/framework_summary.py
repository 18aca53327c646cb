"""Rule framework_summary: critic_landscape.figures.framework_summary's figures across the
representative runs."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.analysis.records import read_records
    from critic_landscape.analysis.representatives import representative_seeds
    from critic_landscape.figures.framework_summary import framework_summary_figures
    from critic_landscape.ncfile import read_nc

    # (system, seed) -> outcome, from the representative choices
    outcome_of = {
        (rep["system"], int(seed)): outcome
        for rep in read_records(sm.input.representatives)
        for outcome, seed in representative_seeds(rep).items()
    }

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
