"""Rule td_spectrum_stats: critic_landscape.td_spectrum.warning.write_td_warning."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.td_spectrum.warning import write_td_warning

    timer = Timer()
    write_td_warning(
        list(sm.input.spectra),
        sm.output.warning,
        sm.output.episodes,
        pairs=sm.params.pairs,
        episodes=sm.params.episodes,
        n_resamples=sm.params.n_resamples,
        n_permutations=sm.params.n_permutations,
        seed=sm.params.seed,
    )
    log.info("TD spectrum warning table of %d runs, %s", len(sm.input.spectra), timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
