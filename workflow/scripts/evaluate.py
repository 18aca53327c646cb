"""Rule evaluate: critic_landscape.analysis.records.evaluation_record (normalized cost of the final policy)."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.analysis.records import evaluation_record
    from critic_landscape.io import write_json

    record = evaluation_record(
        sm.input.run, horizon=sm.params.horizon, system=sm.wildcards.system, seed=sm.params.seed
    )
    write_json(record, sm.output.evaluation)
    log.info("evaluation: %s", record)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
