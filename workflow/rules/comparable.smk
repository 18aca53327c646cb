# Comparable landscapes (docs/landscape.md, "Comparable landscapes"): the probe batch of each
# system, and every run's landscapes on the matched batch and on the probe, on the shared scale,
# each index with intervals over random planes and a bootstrap; their index JSON files are what
# the diagnosis reads (Plan.comparable_indices lists them).


rule probe:
    """Seeded rollouts of a fixed behaviour: the probe batch shared by every run of a system."""
    output:
        probe=layout.PROBE,
    log:
        "logs/probe/{system}.log",
    benchmark:
        "results/benchmarks/probe/{system}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        settings=lambda wc: PLAN.settings[wc.system],
        probe=lambda wc: PLAN.probe_settings[wc.system],
    script:
        "../scripts/probe.py"


# One job per run makes all of its comparable landscapes and their index JSON files: the run and
# the probe are read once, and 14 landscapes cost one interpreter start, not 28 (the default
# snakemake -j2 all grows by what they compute, docs/pipeline.md).
rule comparable:
    """A run's landscapes on the comparable batches (matched, probe) and their index JSON files."""
    input:
        run=layout.RUN,
        records=lambda wc: PLAN.comparable_records(wc.system, wc.seed),
        probe=lambda wc: PLAN.comparable_probe(wc.system),
    output:
        landscapes=PLAN.comparable_outputs(layout.COMPARABLE_LANDSCAPE),
        indices=PLAN.comparable_outputs(layout.COMPARABLE_INDICES),
    log:
        "logs/comparable/{system}/seed{seed}.log",
    benchmark:
        "results/benchmarks/comparable/{system}/seed{seed}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        requests=PLAN.comparable_requests(),
        projection_seeds={
            name: entry.get("seed", 0) for name, entry in config["projections"].items()
        },
        resolution=PLAN.comparable["resolution"],
        margin=config["landscape"]["margin"],
        td_form=config["landscape"]["td_form"],
        comparable=PLAN.comparable_params,
        indices=canonical(config["indices"]),
        seed=lambda wc: int(wc.seed),
        # the fused numba kernel: 14 grids and their uncertainty planes repay its import
        engine="mlp",
    script:
        "../scripts/comparable.py"


rule plot_probe:
    """The probe's states over the states every run of the system visits (its coverage)."""
    input:
        probe=layout.PROBE,
        runs=lambda wc: expand(layout.RUN, system=wc.system, seed=PLAN.seeds),
    output:
        png=report_file(
            layout.PROBE_FIGURE.replace("{ext}", "png"),
            "probe",
            "Comparable landscapes",
            subcategory="{system}",
            labels={"system": "{system}", "figure": "probe coverage"},
        ),
        pdf=layout.PROBE_FIGURE.replace("{ext}", "pdf"),
    log:
        "logs/plot_probe/{system}.log",
    benchmark:
        "results/benchmarks/plot_probe/{system}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        dpi=config["figures"]["dpi"],
    script:
        "../scripts/plot_probe.py"
