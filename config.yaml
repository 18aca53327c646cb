# critic-landscape: the paper's experiments (Liu, Guo, Gill 2026), run with `snakemake -j2 all`.
# Every key is described, with its default, in workflow/schemas/config.schema.yaml;
# docs/pipeline.md maps each one to the paper. Edit this file only: the workflow reruns exactly
# the jobs whose settings changed.

# Systems to train: a name, its dynamics (model) and any training setting of docs/settings.md.
# Add a variant as a new entry, e.g.  cartpole_siwang: {model: cartpole, preset: si_wang}
# The paper's systems train with critic_update: residual (the appendix's critic error with
# J(t-1) recomputed and differentiated, as a plain loss.backward() does); the *_literal systems
# take the appendix's update literally (J(t-1) a stored number), under which every spacecraft
# run diverges within seconds of flight. docs/training.md compares the readings.
systems:
  cartpole:
    model: cartpole
  spacecraft:
    model: spacecraft
  cartpole_literal:
    model: cartpole
    critic_update: si2001
  spacecraft_literal:
    model: spacecraft
    critic_update: si2001

# Every system is trained once per seed (paper: "multiple independent simulation runs").
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]

# Planes through critic weight space (paper Sections 2.3 and 4.4); keys are the methods.
projections:
  pca: {}
  random:
    seed: 0

# Reference episodes of the landscapes (paper Sections 4.1-4.2 and 4.5): final, mid, or numbers.
snapshots: [final, mid]

# Loss grid (paper Section 2.3): 51 x 51 nodes, 25 % margin beyond the path.
landscape:
  resolution: 51
  margin: 0.25
  td_form: auto

# Landscape indices (paper Section 2.4); null = relative to the grid's half-extent.
indices:
  epsilon: null
  rho: null
  fit_radius: null

# Normalized cost J~_H (paper Section 2.5); null = each system's eval_horizon.
evaluation:
  horizon: null

# Spacecraft PD baseline (paper Fig. 5).
pd:
  system: spacecraft
  duration: 100.0

# Paper Table 1 reports the PCA plane under the final policy.
tables:
  projection: pca
  episode: final

# Bootstrap intervals and index-cost rank correlations over all runs (docs/statistics.md).
stats:
  n_resamples: 10000
  n_permutations: 10000
  seed: 0

# Landscape evolution of the representative runs (one per system and outcome): their training is
# replayed to record every step of every 10th episode (changing it replays only those runs, it
# retrains nothing), one frame per recorded episode.
evolution:
  enabled: true
  every: 10
  projection: pca
  resolution: 51

# The follow-up framework (arXiv 2603.14600) for each representative run at every snapshot: the
# actor loss landscape under the critic frozen at that episode, the time-Bellman-weights
# trajectory on the actor plane and the state-TD map, and one summary figure per component
# across systems (docs/framework.md).
framework:
  enabled: true
  projections: [pca, random]
  seed: 0
  resolution: 51
  u_c: 0.0
  bins: 25

# Full-space Hessian at every run's final weights and each plane's share of its top curvature.
curvature:
  enabled: true
  projections: [pca, random, hessian]

# The off-policy follow-up's comparison (docs/offpolicy.md): chosen representative runs side by
# side as a table and a figure; config/offpolicy.yaml compares SAC with ADHDP.
comparison:
  enabled: false

# The diagnosis (docs/statistics.md, "The diagnosis"): AUROC of every index per batch and snapshot
# with Holm, the logistic regression with covariates, a figure per system, and the
# settings sweep (each run's final landscape remade as one setting varies; max_seeds bounds its cost).
diagnosis:
  enabled: true
  batches: [own, matched, probe]
  indices: [sharpness, basin_area_fraction, basin_area_connected_fraction, log_kappa, plane_log_kappa]
  n_resamples: 10000
  n_permutations: 10000
  seed: 0
  # A study, not a default step (config/power.yaml runs it): each setting's landscapes remade
  # for the first max_seeds runs took a ninth of this run's job CPU (docs/benchmarks.md B11).
  settings_sweep:
    enabled: false
    batch: own
    projection: random
    max_seeds: 20
    n_resamples: 2000
    n_permutations: 2000
    grid:
      epsilon: [0.05, 0.1, 0.2]
      rho: [0.05, 0.1, 0.2]
      fit_radius: [0.2, 0.4, 0.8]
      margin: [0.1, 0.25, 0.5]
      resolution: [31, 41, 51]
      plane_seed: [0, 1, 2]

# The stability spectrum of each run's own critic update at every episode end (docs/td_spectrum.md):
# the eigenvalues of the Jacobian of its expected update field, whether they warn before
# divergence (AUROC at the early episodes; pairs: an unstable and a stable reading of a system).
# probe: use the system's probe batch (results/probes/{system}.nc), the same transitions at every
# episode end of every run; false: the run's final episode (known only after the run: hindsight).
td_spectrum:
  enabled: true
  probe: true
  early_episodes: [1, 5]
  pairs: [[spacecraft_literal, spacecraft]]

# The critic against the truth and the actor's closed loop (docs/truth.md, docs/closed_loop.md):
# at the landmark episodes (comparable.early_episodes and the snapshots) of every ADHDP run, the
# frozen actor's true action values and signals beside the critic's J and dJ/du on each batch,
# and the share of a seeded spread of starts its actor holds.
# probe_size and pool_size bound the rollouts' cost: 500 states each keep the 40 runs' truth
# jobs within about 15 % of the default run's wall time (docs/truth.md).
truth:
  enabled: true
  batches: [own, probe, onpolicy]
  starts: 100
  probe_size: 500
  pool_size: 500

# The landmark study (docs/forecast_protocol.md): at each numbered comparable.early_episodes
# episode, does a measurement tell a run that will fail from one that will converge, within each
# ADHDP system, beyond its episode lengths, return and weight norms? Fitted on training_seeds
# ([]: the first half of the seeds), evaluated on the other seeds. Ten seeds give it little
# power (the tables say how little); config/forecast.yaml runs the pre-registered study.
forecast:
  enabled: true
  training_seeds: []
  protocol_ids: {cartpole: C1, cartpole_literal: C2}

# The probe batch of each model (docs/landscape.md, "Comparable landscapes"): seeded rollouts of
# a fixed behaviour (cart-pole: random bang-bang; spacecraft: PD law, gains from 0 to 1, with
# torque noise and offsets) from a seeded spread of initial states, the same for every run of a system.
probe:
  seed: 0
  cartpole: {rollouts: 100, steps: 200, spread: 0.25, stride: 1}
  spacecraft: {rollouts: 24, steps: 500, spread: 0.5, noise: 0.3, bias: 1.5, stride: 4}

# Comparable landscapes of every run (docs/landscape.md): on the matched batch (the reference
# episode's last matched_steps steps) and on the probe, the grid on the shared scale
# (half-extent = shared_extent x |w_centre|), each index with intervals over random planes and a
# bootstrap of the batch; probe landscapes also at the early (prospective) episodes.
comparable:
  enabled: true
  batches: [matched, probe]
  matched_steps: 9
  resolution: 31
  scale: shared
  shared_extent: 0.25
  # the prospective test's early snapshots: the last episodes before a tenth, a quarter and
  # half of the balancing cart-pole runs (seeds 0-9, both readings) first balanced 6000 steps
  # (docs/statistics.md, "The prospective test")
  early_episodes: [1, 4, 11]
  uncertainty:
    planes: 5
    resamples: 100
    resolution: 11
    seed: 1

# A sweep of many seeds: bundle: true makes each non-representative run's per-run files in one
# job (docs/pipeline.md, "Sweep mode"); the representative runs keep a job per file.
sweep:
  bundle: false

# Interactive 3-D surfaces (self-contained HTML) of the representative landscapes.
interactive:
  enabled: true

# The spacecraft runs against the paper's (divergence, loss spike, failure, J~_H, PCA split):
# config/sensitivity.yaml turns it on (docs/training.md, "Which unstated choices").
paper_match:
  enabled: false
  spike_factor: 10.0
  spike_after: 10

figures:
  dpi: 150
  loss_scale: linear
  landscape_scale: linear
  contour_levels: 30
  path_dot_every: null
