"""Rule framework_summary: critic_landscape.figures.framework_summary's figures across the
representative runs and critic_landscape.analysis.framework_table's table of their actor
landscapes' indices."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.analysis.framework_table import write_actor_indices_table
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
    records = [
        {**record, "outcome": outcome_of[(record["system"], int(record["seed"]))]}
        for record in read_records(sm.input.actor_indices)
    ]
    write_actor_indices_table(records, sm.output.table_csv, sm.output.table_md)
    log.info("framework summary of %d representative runs", len(records))


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
