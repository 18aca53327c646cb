"""Rule diagnosis: critic_landscape.diagnosis.index_table.write_diagnosis (AUROC table and regression)."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.diagnosis.index_table import write_diagnosis

    written = write_diagnosis(
        list(sm.input.evaluations),
        list(sm.input.indices),
        outputs={
            k: getattr(sm.output, k)
            for k in ("diagnosis", "diagnosis_md", "regression", "regression_md")
        },
        names=list(sm.params.indices),
        n_resamples=sm.params.n_resamples,
        n_permutations=sm.params.n_permutations,
        seed=sm.params.seed,
    )
    log.info("wrote %s", ", ".join(map(str, written.values())))


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
