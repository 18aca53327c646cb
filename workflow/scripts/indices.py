"""Rule indices: critic_landscape.analysis.job_json.indices_json (indices of one landscape, with its identity)."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.analysis.job_json import indices_json
    from critic_landscape.files.io import write_json

    record = indices_json(
        sm.input.landscape,
        epsilon=sm.params.epsilon,
        rho=sm.params.rho,
        fit_radius=sm.params.fit_radius,
        system=sm.wildcards.system,
        seed=sm.params.seed,
        projection=sm.wildcards.projection,
        episode=sm.wildcards.episode,
    )
    write_json(record, sm.output.indices)
    log.info("indices: %s", record)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
