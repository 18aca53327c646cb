rule kernel:
    """Compile the training kernel of one network shape into numba's cache (docs/benchmarks.md B2), once,
    before the runs of that shape: two training jobs started together would each compile it.
    """
    output:
        kernel=layout.KERNEL,
    log:
        "logs/kernel/{shape}.log",
    benchmark:
        "results/benchmarks/kernel/{shape}.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        settings=lambda wc: PLAN.kernel_shapes[wc.shape],
    script:
        "../scripts/kernel.py"


rule train:
    """Train ADHDP online on one system with one seed; record the run (docs/architecture.md).

    The run records every step of its final and mid episodes; rule record adds others.
    """
    input:
        # ancient: the compiled kernel is a cache, not data; a newer one reruns no training
        kernel=ancient(system_kernel),
    output:
        run=layout.RUN,
    log:
        "logs/train/{system}/seed{seed}.log",
    benchmark:
        "results/benchmarks/train/{system}/seed{seed}.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        settings=lambda wc: PLAN.settings[wc.system],
        seed=lambda wc: int(wc.seed),
    script:
        "../scripts/train.py"


rule record:
    """Every step of a numbered snapshot's episode of a finished run, by replaying its
    deterministic training (that snapshot's landscapes)."""
    input:
        run=layout.RUN,
    output:
        records=layout.RECORD,
    log:
        "logs/record/{system}/seed{seed}/{recording}.log",
    benchmark:
        "results/benchmarks/record/{system}/seed{seed}/{recording}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        settings=lambda wc: PLAN.settings[wc.system],
        seed=lambda wc: int(wc.seed),
        episodes=lambda wc: recording_episodes(wc.recording),
    script:
        "../scripts/record.py"


# Every step of every evolution.every-th episode of a representative run, replayed as rule record
# replays (its evolution and the framework's trajectory). A rule of its own, not a recording of
# rule record: it is made after the representative choice, with its figures (the SLURM
# profile's group rep).
use rule record as record_evolution with:
    output:
        records=layout.EVOLUTION_RECORD,
    log:
        "logs/record_evolution/{system}/seed{seed}.log",
    benchmark:
        "results/benchmarks/record_evolution/{system}/seed{seed}.tsv"
    params:
        settings=lambda wc: PLAN.settings[wc.system],
        seed=lambda wc: int(wc.seed),
        episodes=lambda wc: PLAN.evolution_episodes(wc.system),


rule evaluate:
    """Roll the final policy out without learning: normalized cost J~_H (paper Section 2.5)."""
    input:
        run=layout.RUN,
    output:
        evaluation=layout.EVALUATION,
    log:
        "logs/evaluate/{system}/seed{seed}.log",
    benchmark:
        "results/benchmarks/evaluate/{system}/seed{seed}.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        horizon=config["evaluation"]["horizon"],
        seed=lambda wc: int(wc.seed),
    script:
        "../scripts/evaluate.py"


rule pd:
    """Spacecraft PD baseline M = -Kp theta - Kd omega (paper Fig. 5)."""
    output:
        pd=layout.PD_RUN,
    log:
        "logs/pd.log",
    benchmark:
        "results/benchmarks/pd.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        settings=PLAN.settings[PLAN.pd_system] if PLAN.pd_system else {},
        duration=config["pd"]["duration"],
    script:
        "../scripts/pd.py"
