"""Rule truth: critic_landscape.truth.truth_file.truth_data_from_run_file of one run, one file
per batch (output named by the batch: own, probe, onpolicy), written by files.ncfile.write_file
(kind "truth").

params.episodes: batch -> the episodes of that batch (final, mid or numbers; the own batch's
must be recorded); params.options (optional): keywords of the builder (tol, step_limit, h,
pool_size, pool_seed). input.probe, input.pool: the probe file and the pool's run files (only
for the batches that take them); input.records: record files of the run (optional).
"""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.truth.truth_file import truth_data_from_run_file

    options = dict(sm.params.get("options", {}) or {})
    for batch, episodes in sm.params.episodes.items():
        timer = Timer()
        ds = truth_data_from_run_file(
            sm.input.run,
            episode=list(episodes),
            batch=batch,
            probe=sm.input.probe if batch == "probe" else None,
            pool_runs=list(sm.input.pool) if batch == "onpolicy" else (),
            records=list(sm.input.get("records", [])),
            **options,
        )
        write_file(ds, sm.output[batch], "truth")
        log.info("truth of batch %s at episodes %s, %s", batch, list(episodes), timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
