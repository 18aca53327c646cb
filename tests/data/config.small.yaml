# A small version of config.yaml for tests/test_workflow.py: every rule runs, in about a minute.
systems:
  cartpole:
    model: cartpole
    episodes: 6
    max_steps: 300
  spacecraft:
    model: spacecraft
    episodes: 4
    max_steps: 300
seeds: [0, 1]
projections:
  pca: {}
  random:
    seed: 0
snapshots: [final, mid]
landscape:
  resolution: 11
  margin: 0.25
  td_form: auto
indices:
  epsilon: null
  rho: null
  fit_radius: null
evaluation:
  horizon: 300
pd:
  system: spacecraft
  duration: 5.0
tables:
  projection: pca
  episode: final
figures:
  dpi: 60
stats:
  n_resamples: 1000
  n_permutations: 1000
  seed: 0
evolution:
  enabled: true
  every: 1
  projection: pca
  resolution: 11
curvature:
  enabled: true
  projections: [pca, random, hessian]
interactive:
  enabled: true
td_spectrum:
  enabled: true
  probe: true
  early_episodes: [1, 2]
  pairs: [[cartpole, spacecraft]]

# small probes; an early episode (5) beyond the spacecraft's 4 gives undefined records, and the
# matched batch's k = 4 exceeds some short episodes' lengths (undefined too)
probe:
  seed: 0
  cartpole: {rollouts: 10, steps: 50}
  spacecraft: {rollouts: 3, steps: 100, stride: 5}
# the settings sweep is off by default (config/power.yaml runs it); the small run covers it
diagnosis:
  settings_sweep:
    enabled: true

comparable:
  enabled: true
  batches: [matched, probe]
  matched_steps: 4
  scale: shared
  shared_extent: 0.5
  early_episodes: [2, 5]
  uncertainty:
    planes: 2
    resamples: 20
    resolution: 7
    seed: 1

# the truth on small batches: a handful of starts and states keeps the job to seconds
truth:
  enabled: true
  batches: [own, probe, onpolicy]
  starts: 10
  probe_size: 50
  pool_size: 100
