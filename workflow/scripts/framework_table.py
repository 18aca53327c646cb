"""Rule framework_table: critic_landscape.analysis.framework_table.write_actor_indices_table of
the representative runs' actor landscapes."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.analysis.framework_table import write_actor_indices_table
    from critic_landscape.analysis.job_json import read_json_files
    from critic_landscape.analysis.representatives import representative_outcomes

    # (system, seed) -> outcome, from the representative choices
    outcome_of = representative_outcomes(sm.input.representatives)
    records = [
        {**record, "outcome": outcome_of[(record["system"], int(record["seed"]))]}
        for record in read_json_files(sm.input.actor_indices)
    ]
    write_actor_indices_table(records, sm.output.csv, sm.output.md)
    log.info("actor landscape indices of %d landscapes", len(records))


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
