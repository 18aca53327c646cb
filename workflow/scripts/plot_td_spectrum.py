"""Rules plot_td_spectrum and td_spectrum_summary:
critic_landscape.td_spectrum.figures.write_td_spectrum_figures."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.td_spectrum.figures import write_td_spectrum_figures

    timer = Timer()
    paths = [sm.output.png, sm.output.pdf]
    if sm.rule == "plot_td_spectrum":
        made = write_td_spectrum_figures(sm.input.spectrum, [], paths, [])
    else:
        made = write_td_spectrum_figures(None, list(sm.input.spectra), [], paths)
    log.info("%s, %s", ", ".join(map(str, made)), timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
