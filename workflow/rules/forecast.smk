# The landmark study (docs/forecast_protocol.md): one job across every ADHDP run, reading the
# per-run outputs the other rules made at the landmark episodes.


rule forecast:
    """At each landmark episode, each candidate's gain in AUROC over the baseline of what the
    user already sees, fitted on the training seeds and evaluated on the held-out ones; the
    attribution of each failed run and the findings in words."""
    input:
        **PLAN.forecast_inputs(),
    output:
        files=PLAN.forecast_files(),
    log:
        "logs/forecast.log",
    benchmark:
        "results/benchmarks/forecast.tsv"
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        configurations=PLAN.forecast_configurations(),
        seeds=PLAN.seeds,
        landmarks=PLAN.forecast_landmarks(),
        training_seeds=PLAN.forecast_training_seeds(),
        n_resamples=PLAN.forecast["n_resamples"],
    script:
        "../scripts/forecast.py"
