"""Rule settings_sweep: critic_landscape.comparable.settings_sweep.system_settings_sweep (the landscapes
of each setting) summarized by critic_landscape.diagnosis.settings_sweep.write_settings_sweep."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.analysis.job_json import read_json_files
    from critic_landscape.comparable.settings_sweep import system_settings_sweep
    from critic_landscape.diagnosis.settings_sweep import write_settings_sweep

    timer = Timer()
    # a comparable batch is made as the comparable landscapes are; the probe is an input
    options = dict(sm.params.batch_options)
    if sm.params.batch == "probe":
        options["probe"] = sm.input.probe[0]
    records = system_settings_sweep(
        list(sm.input.runs),
        [(sm.wildcards.system, seed) for seed in sm.params.seeds],
        projection=sm.params.projection,
        grid=sm.params.grid,
        base=sm.params.base,
        td_form=sm.params.td_form,
        batch=sm.params.batch,
        batch_options=options,
    )
    log.info("%d records of %d runs, %s", len(records), len(sm.params.seeds), timer)
    written = write_settings_sweep(
        records,
        read_json_files(sm.input.evaluations),
        list(sm.params.indices),
        sm.output.table,
        sm.output.runs,
        n_resamples=sm.params.n_resamples,
        n_permutations=sm.params.n_permutations,
        seed=sm.params.seed,
    )
    log.info("wrote %s", ", ".join(map(str, written.values())))


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
