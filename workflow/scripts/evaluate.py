"""Rule evaluate: critic_landscape.analysis.job_json.evaluation_json (normalized cost of the final
policy); an off-policy run critic_landscape.sb3.training.evaluate_offpolicy_run_file."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.files.io import write_json
    from critic_landscape.files.ncfile import file_kind

    if file_kind(sm.input.run, "run file") == "offpolicy_run":
        from critic_landscape.sb3.training import evaluate_offpolicy_run_file

        record = evaluate_offpolicy_run_file(sm.input.run, horizon=sm.params.horizon)
        record.update(system=sm.wildcards.system, seed=sm.params.seed)
    else:
        from critic_landscape.analysis.job_json import evaluation_json

        record = evaluation_json(
            sm.input.run, horizon=sm.params.horizon, system=sm.wildcards.system, seed=sm.params.seed
        )
    write_json(record, sm.output.evaluation)
    log.info("evaluation: %s", record)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
