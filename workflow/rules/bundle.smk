# Sweep mode (config sweep.bundle; docs/pipeline.md, "Sweep mode"): each non-representative
# run's files after training in one job, rule bundle, running the fine rules' scripts in one
# interpreter (critic_landscape.settings.bundle lists the steps); the representative runs keep
# the fine rules. Included only with sweep.bundle true: the default DAG has no bundle rule.
#
# How Snakemake picks the job of such a file: the rule order tries bundle first; for a
# representative run, bundle asks for FINE_RULES (bundle_inputs, common.smk), which no rule
# makes, so Snakemake drops it and takes the fine rule. Which runs are representatives is known
# after the checkpoint: every rule that asks for per-run files asks for them after it
# (after_choice, common.smk).


ruleorder: bundle > record > landscape > indices > curvature > comparable > td_spectrum > truth
ruleorder: bundle_offpolicy > landscape > indices


rule bundle:
    """A non-representative ADHDP run's records, landscapes, indices, curvature, comparable
    landscapes, TD spectrum and truth in one job: the fine rules' scripts in turn."""
    input:
        bundle_inputs,
    output:
        PLAN.bundle_outputs(adhdp=True),
    log:
        PLAN.bundle_logs(adhdp=True),
    benchmark:
        "results/benchmarks/bundle/{system}/seed{seed}.tsv"
    wildcard_constraints:
        system=ADHDP_SYSTEM,
    conda:
        "../envs/critic-landscape.yaml"
    threads: 1
    params:
        steps=lambda wc: PLAN.run_steps(wc.system, wc.seed),
    script:
        "../scripts/bundle.py"


use rule bundle as bundle_offpolicy with:
    output:
        PLAN.bundle_outputs(adhdp=False),
    log:
        PLAN.bundle_logs(adhdp=False),
    benchmark:
        "results/benchmarks/bundle_offpolicy/{system}/seed{seed}.tsv"
    wildcard_constraints:
        system=OFFPOLICY_SYSTEM,
