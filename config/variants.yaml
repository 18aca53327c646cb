# The follow-up's comparison of ADHDP variants on the spacecraft (arXiv 2603.14600;
# docs/framework.md, "The variants"): the three critic update forms and the stabilized and
# target variants of the literal update, each with the whole framework. Run it over config.yaml
# in a separate copy of the repository (its tables and figures replace the default run's) with
#
#     snakemake -j2 all --configfile config/variants.yaml
#
# Only `systems` is replaced (the Snakefile does that for a command-line config naming systems);
# every other key keeps config.yaml's value. The variants are the ones docs/training.md measured
# over 10 seeds ("The critic update forms side by side"): the literal update diverges, a target
# critic keeps it bounded, a gradient clip bounds it at a large scale, L2 decay does not stop it.
systems:
  spacecraft:
    model: spacecraft
  spacecraft_literal:
    model: spacecraft
    critic_update: si2001
  spacecraft_td0:
    model: spacecraft
    critic_update: td0
  spacecraft_literal_target:
    model: spacecraft
    critic_update: si2001
    target_critic_tau: 0.01
  spacecraft_literal_clip:
    model: spacecraft
    critic_update: si2001
    critic_grad_clip: 1.0
  spacecraft_decay:
    model: spacecraft
    critic_weight_decay: 0.001
