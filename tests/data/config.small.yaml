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
  probe: false
  early_episodes: [1, 2]
  pairs: [[cartpole, spacecraft]]
