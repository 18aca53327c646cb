rule landscape:
    """Critic match loss over a plane through critic weight space (paper Sections 2.1, 2.3)."""
    input:
        run=layout.RUN,
        records=snapshot_records,
    output:
        landscape=layout.LANDSCAPE,
    log:
        "logs/landscape/{system}/seed{seed}/{projection}/{episode}.log",
    benchmark:
        "results/benchmarks/landscape/{system}/seed{seed}/{projection}/{episode}.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        projection=lambda wc: PLAN.projection_entry(wc.projection),
        resolution=config["landscape"]["resolution"],
        margin=config["landscape"]["margin"],
        td_form=config["landscape"]["td_form"],
    script:
        "../scripts/landscape.py"


rule indices:
    """Sharpness, basin areas and local anisotropy of one landscape (paper Section 2.4)."""
    input:
        landscape=layout.LANDSCAPE,
    output:
        indices=layout.INDICES,
    log:
        "logs/indices/{system}/seed{seed}/{projection}/{episode}.log",
    benchmark:
        "results/benchmarks/indices/{system}/seed{seed}/{projection}/{episode}.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        epsilon=config["indices"]["epsilon"],
        rho=config["indices"]["rho"],
        fit_radius=config["indices"]["fit_radius"],
        seed=lambda wc: int(wc.seed),
    script:
        "../scripts/indices.py"


rule evolution:
    """Landscapes of a representative run at every recorded episode on one plane, animated."""
    input:
        run=representative(layout.RUN),
        records=representative_records,
    output:
        evolution=layout.EVOLUTION,
        gif=report_file(
            f"{layout.REP_FIGURES}/evolution.gif",
            "evolution",
            "Landscape evolution",
            subcategory="{system}",
            labels={
                "system": "{system}",
                "outcome": "{outcome}",
                "figure": "evolution",
            },
        ),
    log:
        "logs/evolution/{system}/{outcome}.log",
    benchmark:
        "results/benchmarks/evolution/{system}/{outcome}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        projection=config["evolution"]["projection"],
        resolution=config["evolution"]["resolution"],
        seed=PLAN.evolution_seed,
        margin=config["landscape"]["margin"],
        td_form=config["landscape"]["td_form"],
    script:
        "../scripts/evolution.py"


rule curvature:
    """Full-space Hessian at a run's final weights and each plane's share of its top curvature."""
    input:
        run=layout.RUN,
    output:
        curvature=layout.CURVATURE,
    log:
        "logs/curvature/{system}/seed{seed}.log",
    benchmark:
        "results/benchmarks/curvature/{system}/seed{seed}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        projections=config["curvature"]["projections"],
        seed=PLAN.curvature_seed,
        td_form=config["landscape"]["td_form"],
    script:
        "../scripts/curvature.py"
