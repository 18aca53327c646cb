rule kernel:
    """Compile the training kernel of one network shape into numba's cache (docs/benchmarks.md B2), once,
    before the runs of that shape: two training jobs started together would each compile it.
    """
    output:
        kernel=KERNEL,
    log:
        "logs/kernel/{shape}.log",
    benchmark:
        "results/benchmarks/kernel/{shape}.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        settings=lambda wc: KERNEL_SHAPES[wc.shape],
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
        run=RUN,
    log:
        "logs/train/{system}/seed{seed}.log",
    benchmark:
        "results/benchmarks/train/{system}/seed{seed}.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        settings=lambda wc: SETTINGS[wc.system],
        seed=lambda wc: int(wc.seed),
    script:
        "../scripts/train.py"


rule record:
    """Every step of a numbered snapshot's episode of a finished run, by replaying its
    deterministic training (that snapshot's landscapes)."""
    input:
        run=RUN,
    output:
        records=RECORD,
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
        settings=lambda wc: SETTINGS[wc.system],
        seed=lambda wc: int(wc.seed),
        episodes=recording_episodes,
    script:
        "../scripts/record.py"


# Every step of every evolution.every-th episode of a representative run, replayed as rule record
# replays (its evolution and the framework's trajectory). A rule of its own, not a recording of
# rule record: it is made after the representative choice, with its figures (the SLURM
# profile's group rep).
use rule record as record_evolution with:
    output:
        records=EVOLUTION_RECORD,
    log:
        "logs/record_evolution/{system}/seed{seed}.log",
    benchmark:
        "results/benchmarks/record_evolution/{system}/seed{seed}.tsv"
    params:
        settings=lambda wc: SETTINGS[wc.system],
        seed=lambda wc: int(wc.seed),
        episodes=evolution_episodes,


rule evaluate:
    """Roll the final policy out without learning: normalized cost J~_H (paper Section 2.5)."""
    input:
        run=RUN,
    output:
        evaluation=EVALUATION,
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
        pd=PD_RUN,
    log:
        "logs/pd.log",
    benchmark:
        "results/benchmarks/pd.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        settings=SETTINGS[PD_SYSTEM] if PD_SYSTEM else {},
        duration=config["pd"]["duration"],
    script:
        "../scripts/pd.py"
