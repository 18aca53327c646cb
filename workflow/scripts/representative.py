"""Rule representative: critic_landscape.analysis.representatives.write_representative (median cost per outcome)."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.analysis.representatives import write_representative

    rep = write_representative(list(sm.input.evaluations), sm.output.representative)
    log.info("representative runs of %s: %s", sm.wildcards.system, rep)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
