"""Rule comparable: critic_landscape.comparable.landscapes.comparable_landscapes, each written by
write_comparable (an undefined landscape as its own kind), and its index JSON by
critic_landscape.analysis.job_json.indices_json."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.analysis.job_json import indices_json
    from critic_landscape.comparable.landscapes import comparable_landscapes, write_comparable
    from critic_landscape.files.io import write_json

    timer = Timer()
    c = sm.params.comparable
    requests = [tuple(r) for r in sm.params.requests]
    made = comparable_landscapes(
        sm.input.run,
        requests,
        probe=sm.input.probe[0] if sm.input.probe else None,
        records=tuple(sm.input.records),
        projection_seeds=sm.params.projection_seeds,
        matched_steps=c["matched_steps"],
        scale=c["scale"],
        shared_extent=c["shared_extent"],
        resolution=sm.params.resolution,
        td_form=sm.params.td_form,
        margin=sm.params.margin,
        uncertainty=c["uncertainty"],
        indices=sm.params.indices,
        engine=sm.params.engine,
    )
    for (batch, projection, episode, data), landscape, indices in zip(
        made, sm.output.landscapes, sm.output.indices, strict=True
    ):
        write_comparable(data, landscape)
        record = indices_json(
            landscape,
            epsilon=sm.params.indices["epsilon"],
            rho=sm.params.indices["rho"],
            fit_radius=sm.params.indices["fit_radius"],
            system=sm.wildcards.system,
            seed=sm.params.seed,
            projection=projection,
            episode=episode,
        )
        write_json(record, indices)
        log.info(
            "%s %s %s: %s",
            batch,
            projection,
            episode,
            record["undefined_reason"] or f"{data.attrs.get('n_samples')} samples",
        )
    log.info("%d comparable landscapes, %s", len(requests), timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
