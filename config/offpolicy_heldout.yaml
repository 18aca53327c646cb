# Held-out seeds for the off-policy result (docs/offpolicy.md, "Held-out seeds"): the final
# spacecraft_sac settings of config/offpolicy.yaml (copied unchanged: keep the two in step) on
# seeds 3, 4 and 5, which took no part in the settings search (seeds 0 and 1 did; seed 2 was
# run after it). Run it over config.yaml in a separate copy of the repository with
#
#     snakemake -j1 all --configfile config/offpolicy_heldout.yaml
#
# (one 10-minute SAC training per seed on one core). Only `systems` is replaced; the optional
# steps are off, as the question is the final policy's convergence and its critic's indices.
systems:
  spacecraft_sac:
    model: spacecraft
    algorithm: sac
    episodes: 500
    max_steps: 2000
    eval_horizon: 10000
    control_period: 0.1
    torque_scale: 0.02
    reward: absolute
    reward_scale: 100.0
    failure_penalty: 100.0
    observation_scale: 0.1
    initial_state_noise: 0.05
    net_arch: [64, 64]
    actor_bias: false
    batch_size: 512
    ent_coef: 0.005
    learning_rate: 0.0005
    learning_rate_schedule: linear
    learning_starts: 1000
    replay_batch: 4096
seeds: [3, 4, 5]
evolution:
  enabled: false
framework:
  enabled: false
curvature:
  enabled: false
interactive:
  enabled: false
pd:
  system: null
comparison:
  enabled: false
