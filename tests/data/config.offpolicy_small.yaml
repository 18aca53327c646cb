# A small off-policy workflow for tests/test_offpolicy_workflow.py: an ADHDP and a SAC spacecraft
# side by side, with the comparison; the ADHDP-only steps (evolution, framework) are tested on
# config.small.yaml, curvature stays on to show it is planned for the ADHDP system only.
systems:
  spacecraft:
    model: spacecraft
    episodes: 4
    max_steps: 300
  spacecraft_sac:
    model: spacecraft
    algorithm: sac
    episodes: 4
    max_steps: 300
    eval_horizon: 300
    control_period: 0.1
    torque_scale: 0.02
    net_arch: [16, 16]
    learning_starts: 10
    replay_batch: 64
seeds: [0, 1]
projections:
  pca: {}
  random:
    seed: 0
snapshots: [final, mid]
landscape:
  resolution: 11
evaluation:
  horizon: 300
pd:
  system: spacecraft
  duration: 5.0
figures:
  dpi: 60
stats:
  n_resamples: 200
  n_permutations: 200
evolution:
  enabled: false
framework:
  enabled: false
# the truth of the ADHDP system runs in config.small.yaml's test
truth:
  enabled: false
curvature:
  enabled: true
  projections: [pca, random]
interactive:
  enabled: true
comparison:
  enabled: true
  runs:
    - {system: spacecraft_sac, outcome: failed, label: SAC (16 x 16)}
    - {system: spacecraft, outcome: failed, label: ADHDP}
