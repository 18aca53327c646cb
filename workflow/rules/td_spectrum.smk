# The stability spectrum of each run's own critic update (docs/td_spectrum.md): the Jacobian of
# the update field at every episode end, whether it separates diverging runs from bounded ones,
# its figures.


rule td_spectrum:
    """Eigenvalues of A = dg/dw of the run's critic update at every episode end, on one fixed
    batch (the system's probe batch if td_spectrum.probe, else the run's final episode).
    """
    input:
        run=layout.RUN,
        probe=lambda wc: PLAN.td_spectrum_probe(wc.system),
    output:
        spectrum=layout.TD_SPECTRUM,
    log:
        "logs/td_spectrum/{system}/seed{seed}.log",
    benchmark:
        "results/benchmarks/td_spectrum/{system}/seed{seed}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        episode="all",
    script:
        "../scripts/td_spectrum.py"


rule td_spectrum_stats:
    """Early-warning AUROCs and lead times, and the statistics at episodes 1, 5, mid, final."""
    input:
        spectra=after_choice(PLAN.td_spectrum_all()),
    output:
        warning=report_file(f"{layout.TD_WARNING}.csv", "td_spectrum", "TD spectrum"),
        warning_md=f"{layout.TD_WARNING}.md",
        episodes=f"{layout.TD_EPISODES}.csv",
        episodes_md=f"{layout.TD_EPISODES}.md",
    log:
        "logs/td_spectrum_stats.log",
    benchmark:
        "results/benchmarks/td_spectrum_stats.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        pairs=PLAN.td_spectrum_pairs,
        episodes=PLAN.td_spectrum["early_episodes"],
        n_resamples=config["stats"]["n_resamples"],
        n_permutations=config["stats"]["n_permutations"],
        seed=config["stats"]["seed"],
    script:
        "../scripts/td_spectrum_stats.py"


rule plot_td_spectrum:
    """A representative run's spectral abscissa, step radius and relative abscissa over its
    episodes beside its critic loss and weight norm."""
    input:
        spectrum=representative(layout.TD_SPECTRUM),
    output:
        png=report_file(
            f"{layout.REP_FIGURES}/td_spectrum.png",
            "td_spectrum",
            "TD spectrum",
            subcategory="{system}",
            labels={
                "system": "{system}",
                "outcome": "{outcome}",
                "figure": "TD spectrum",
            },
        ),
        pdf=f"{layout.REP_FIGURES}/td_spectrum.pdf",
    log:
        "logs/plot_td_spectrum/{system}/{outcome}.log",
    benchmark:
        "results/benchmarks/plot_td_spectrum/{system}/{outcome}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
        outcome=alternatives(OUTCOMES),
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        dpi=config["figures"]["dpi"],
    script:
        "../scripts/plot_td_spectrum.py"


rule td_spectrum_summary:
    """Every seed's relative spectral abscissa over episodes, one panel per system."""
    input:
        spectra=after_choice(PLAN.td_spectrum_all()),
    output:
        png=report_file(
            f"{layout.FIGURES}/td_spectrum_summary.png", "td_spectrum", "TD spectrum"
        ),
        pdf=f"{layout.FIGURES}/td_spectrum_summary.pdf",
    log:
        "logs/td_spectrum_summary.log",
    benchmark:
        "results/benchmarks/td_spectrum_summary.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        dpi=config["figures"]["dpi"],
    script:
        "../scripts/plot_td_spectrum.py"
