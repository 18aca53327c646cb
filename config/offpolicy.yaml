# The off-policy follow-up's experiment (arXiv 2603.14589; docs/offpolicy.md section 6): SAC on the
# spacecraft, a divergent SAC setting and the divergent ADHDP reading, compared side by side.
# Run it over config.yaml in a separate copy of the repository (its tables and figures replace the
# default run's) with
#
#     snakemake -j2 all --configfile config/offpolicy.yaml
#
# Only `systems` is replaced (the Snakefile does that for a command-line config naming systems);
# seeds, snapshots and comparison are set here, every other key keeps config.yaml's value.
#
# The SAC settings fit a training budget of 100,000 environment steps (500 episodes of 20 s at a
# 0.1 s control period), which one core runs in about 10 minutes with 64 x 64 networks and
# 512-sample minibatches (docs/offpolicy.md explains each choice): an actor without biases on
# its mean path acts exactly 0 at the target, so the policy cannot come to rest beside it (with
# biases it did, 0.02-0.06 rad away); a 0.1 s period puts a 100 s evaluation at 1000
# actions; 0.02 N m of torque keeps one action's change of the weakest axis' rate (inertia
# eigenvalue 0.079 kg m^2) at 0.025 rad/s, where 1 N m would make the policy chatter; the 1-norm
# reward keeps a slope at the target that x'Px loses; the observation scale brings the O(0.1)
# states to O(1); a fixed entropy coefficient keeps the exploration noise at a size this axis
# tolerates; the learning rate decays to 0 so that the final policy is the end of training,
# not a sample of its fluctuation.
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
    learning_rate: 5.0e-4
    learning_rate_schedule: linear
    learning_starts: 1000
    replay_batch: 4096
  # The same agent with the deadly triad made explicit: no discount (gamma = 1, every return
  # bootstrapped through time-limit truncations), no target smoothing (tau = 1: the target
  # critics are the critics) and a 6x larger learning rate (3e-3 against 5e-4). It differs from
  # spacecraft_sac in four more settings, left as they were when both were tuned (a rerun with
  # spacecraft_sac's values is not done; docs/offpolicy.md section 6): 200 episodes against 500
  # (40 % of the budget), actor_bias true (the default) against false, batch_size 256 (the
  # default) against 512, and a constant learning rate (the default) against the linear decay.
  spacecraft_sac_divergent:
    model: spacecraft
    algorithm: sac
    episodes: 200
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
    ent_coef: 0.005
    learning_rate: 3.0e-3
    gamma: 1.0
    tau: 1.0
    learning_starts: 1000
    replay_batch: 4096
  # The paper's ADHDP with the appendix's update taken literally: every run diverges within
  # seconds of flight (docs/training.md).
  spacecraft_literal:
    model: spacecraft
    critic_update: si2001
seeds: [0, 1, 2]
comparison:
  enabled: true
  projection: pca
  episode: final
  runs:
    - {system: spacecraft_sac, outcome: converged, label: convergent SAC}
    - {system: spacecraft_sac, outcome: failed, label: SAC not converged}
    - {system: spacecraft_sac_divergent, outcome: failed, label: divergent SAC}
    - {system: spacecraft_literal, outcome: failed, label: divergent ADHDP}
pd:
  system: spacecraft_literal
