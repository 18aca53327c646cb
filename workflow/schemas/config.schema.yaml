$schema: "https://json-schema.org/draft/2020-12/schema"
title: critic-landscape workflow configuration
description: >
  config.yaml of the critic-landscape Snakemake workflow. snakemake.utils.validate checks it
  and fills in every default given here before any job is planned; each system entry is then
  checked in full by critic_landscape.config.resolve_settings (docs/settings.md lists those
  keys). docs/pipeline.md maps every key to the paper.
type: object
additionalProperties: false

definitions:
  projection_entry:
    type: object
    description: Settings of one projection plane.
    additionalProperties: false
    properties:
      seed:
        type: integer
        minimum: 0
        default: 0
        description: >
          Seed of the random directions (random, filter); ignored by pca and hessian.
          Changing it reruns only this projection's landscapes, indices, tables and figures.

properties:
  systems:
    type: object
    description: >
      Named systems to train. Each entry names its dynamics (model) and may choose a preset
      and override any training setting of docs/settings.md; a variant is a new entry, e.g.
      cartpole_siwang: {model: cartpole, preset: si_wang}.
    default:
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
    minProperties: 1
    propertyNames:
      pattern: "^[A-Za-z][A-Za-z0-9_]*$"
      description: A system name is a letter followed by letters, digits or underscores.
    additionalProperties:
      type: object
      description: One system; keys other than model and preset are training settings.
      required: [model]
      properties:
        model:
          enum: [cartpole, spacecraft]
          description: Dynamics of the system (required).
        algorithm:
          enum: [adhdp, sac, td3, ddpg]
          description: >
            Training algorithm: adhdp (the paper's online ADHDP, when absent) or an off-policy
            agent of stable-baselines3 on the system's gymnasium environment
            (docs/offpolicy.md); off-policy systems skip the ADHDP-only steps (record,
            evolution, framework, curvature).
        preset:
          enum: [paper, si_wang]
          default: paper
          description: Named settings group applied over the model defaults (si_wang is cart-pole only).
  seeds:
    type: array
    description: Random seeds; every system is trained once per seed (non-negative integers).
    items:
      type: integer
      minimum: 0
    minItems: 1
    uniqueItems: true
    default: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  projections:
    type: object
    description: >
      Planes through critic weight space. Keys are the projection methods (pca: PCA of the
      episode-end critic weights; random: Gaussian directions, Gram-Schmidt orthonormalized;
      filter: filter-normalized random directions; hessian: top Hessian eigenvectors). An
      entry holds that projection's settings.
    minProperties: 1
    additionalProperties: false
    default:
      pca: {}
      random:
        seed: 0
    properties:
      pca:
        $ref: "#/definitions/projection_entry"
      random:
        $ref: "#/definitions/projection_entry"
      filter:
        $ref: "#/definitions/projection_entry"
      hessian:
        $ref: "#/definitions/projection_entry"
  snapshots:
    type: array
    description: >
      Reference episodes of the landscapes: final (the last executed episode), mid (the
      system's mid_episode) or an episode number (whose steps the rule record adds to every run
      by replaying its training; a number beyond a system's episodes is refused).
    items:
      anyOf:
        - enum: [final, mid]
        - type: integer
          minimum: 1
    minItems: 1
    uniqueItems: true
    default: [final, mid]
  landscape:
    type: object
    description: Grid of the critic match loss landscapes (all systems and projections).
    additionalProperties: false
    default: {}
    properties:
      resolution:
        type: integer
        minimum: 3
        not:
          multipleOf: 2
        default: 51
        description: Grid nodes per axis; odd so that the centre is a node, at least 3.
      margin:
        type: number
        minimum: 0
        default: 0.25
        description: Grid half-extent beyond the path, as a fraction of the path's extent per axis.
      td_form:
        enum: [auto, si2001, semi_gradient, residual]
        default: auto
        description: >
          Loss of the landscapes, evolution and curvature: auto (the paper's frozen-target loss in
          the run's own form: si2001 for si2001 and residual runs, semi_gradient for td0 runs),
          si2001 (z_t = J_centre(t-1) - r(t), prediction gamma J_w(t)), semi_gradient (target
          r(t) + gamma J_centre(t), prediction J_w(t-1)) or residual (the live Bellman residual
          gamma J_w(t) - J_w(t-1) + r(t), both terms from the grid weights, nothing frozen).
  indices:
    type: object
    description: Landscape index settings (paper Section 2.4); null means the relative default.
    additionalProperties: false
    default: {}
    properties:
      epsilon:
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null
        description: Sharpness radius in plane units; null for the default relative to the grid's half-extent.
      rho:
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null
        description: Basin threshold on the IQR-normalized loss; null for the default.
      fit_radius:
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null
        description: Radius of the quadratic fit for log kappa in plane units; null for the relative default.
  evaluation:
    type: object
    description: Frozen-policy rollout for the normalized cost J~_H (paper Section 2.5).
    additionalProperties: false
    default: {}
    properties:
      horizon:
        type: [integer, "null"]
        minimum: 1
        default: null
        description: Horizon H in steps; null for each system's eval_horizon setting.
  pd:
    type: object
    description: Spacecraft PD baseline (paper Fig. 5).
    additionalProperties: false
    default: {}
    properties:
      system:
        type: [string, "null"]
        default: spacecraft
        description: A spacecraft-model entry of systems whose settings the PD run uses; null skips the baseline.
      duration:
        type: number
        exclusiveMinimum: 0
        default: 100.0
        description: Simulated time [s].
  tables:
    type: object
    description: Which landscape the cross-system table (paper Table 1) reports.
    additionalProperties: false
    default: {}
    properties:
      projection:
        enum: [pca, random, filter, hessian]
        default: pca
        description: Projection of the Table 1 indices (must be in projections).
      episode:
        anyOf:
          - enum: [final, mid]
          - type: integer
            minimum: 1
        default: final
        description: Reference episode of the Table 1 indices (must be in snapshots).
  stats:
    type: object
    description: Across-seed statistics (critic_landscape.analysis.stats, docs/statistics.md).
    additionalProperties: false
    default: {}
    properties:
      n_resamples:
        type: integer
        minimum: 100
        default: 10000
        description: Bootstrap resamples of each mean's confidence interval.
      n_permutations:
        type: integer
        minimum: 100
        default: 10000
        description: Permutations of each Spearman test of an index against the normalized cost.
      seed:
        type: integer
        minimum: 0
        default: 0
        description: Seed of the bootstrap and permutation draws.
  evolution:
    type: object
    description: >
      Landscape evolution (docs/evolution_curvature.md): the training of each representative run
      (one per system and outcome) is replayed to record every step of episodes every,
      2 every, ..., and the run gets a landscape at each recorded episode on one fixed plane,
      stacked in a NetCDF file and animated to a GIF.
    additionalProperties: false
    default: {}
    properties:
      enabled:
        type: boolean
        default: true
        description: >
          Make the evolution file and GIF of every representative run (and its replay).
      every:
        type: integer
        minimum: 1
        default: 10
        description: >
          Record every step of every this-many-th episode of the representative runs (a system's
          own record_every setting takes precedence); the evolution has a frame at each recorded
          episode (these, the mid episode, numbered snapshots and the final one). Changing it
          replays the representative runs only, it retrains nothing.
      projection:
        enum: [pca, random]
        default: pca
        description: >
          Plane of the evolution, one for all frames (filter and hessian planes depend on the
          centre, so they cannot be shared); random is seeded by projections.random.seed.
      resolution:
        type: integer
        minimum: 3
        not:
          multipleOf: 2
        default: 51
        description: Grid nodes per axis of every frame; odd, at least 3 (margin and td_form are landscape's).
  framework:
    type: object
    description: >
      The follow-up framework (Liu, Guo, Gill, arXiv 2603.14600; docs/framework.md) for each
      representative run (one per system and outcome) at every snapshot episode: the actor loss
      landscape under the critic frozen at that episode, the time-Bellman-weights trajectory on
      the actor plane, and the state-TD map; with a summary figure per component across systems.
    additionalProperties: false
    default: {}
    properties:
      enabled:
        type: boolean
        default: true
        description: Make the framework's files and figures of every representative run.
      projections:
        type: array
        minItems: 1
        uniqueItems: true
        items:
          enum: [pca, random, filter]
        default: [pca, random]
        description: >
          Planes through actor weight space: PCA of the episode-end actor weights, seeded
          random orthonormal directions, or filter-normalized random directions (Li et al. 2018).
      seed:
        type: integer
        minimum: 0
        default: 0
        description: Seed of the random and filter actor directions.
      resolution:
        type: integer
        minimum: 3
        not:
          multipleOf: 2
        default: 51
        description: Grid nodes per axis of the actor landscape; odd, at least 3.
      u_c:
        type: number
        default: 0.0
        description: >
          The actor's desired critic output U_c of the appendix's actor error J(t) - U_c (the
          paper: 0); the actor loss is mean_t 1/2 (J_frozen(x_t, pi(x_t)) - U_c)^2.
      bins:
        type: integer
        minimum: 2
        default: 25
        description: Bins per state axis of the state-TD map.
  curvature:
    type: object
    description: >
      Full-space Hessian of the critic match loss at every run's final weights and how much of
      its top curvature each plane captures (critic_landscape.landscape.curvature).
    additionalProperties: false
    default: {}
    properties:
      enabled:
        type: boolean
        default: true
        description: Make the curvature report of every run and the table results/tables/curvature.csv.
      projections:
        type: array
        items:
          enum: [pca, random, filter, hessian]
        minItems: 1
        uniqueItems: true
        default: [pca, random, hessian]
        description: >
          Planes to assess, built as the landscapes build them (random and filter seeded by
          projections.random.seed); hessian, the top-2 eigenvector plane, captures all of it.
  comparison:
    type: object
    description: >
      The off-policy follow-up's comparison (docs/offpolicy.md): chosen representative runs
      side by side, as a table (results/tables/comparison.csv, .md) and a figure
      (results/figures/comparison.png, .pdf), e.g. convergent SAC, divergent SAC, divergent ADHDP.
    additionalProperties: false
    default: {}
    properties:
      enabled:
        type: boolean
        default: false
        description: Make the comparison table and figure.
      projection:
        type: string
        default: pca
        description: The plane of the landscapes compared (one of projections).
      episode:
        type: [string, integer]
        default: final
        description: The reference episode of the landscapes compared (one of snapshots).
      runs:
        type: array
        default: []
        description: The runs compared, in order; each the representative run of a system's outcome.
        items:
          type: object
          additionalProperties: false
          required: [system, outcome, label]
          properties:
            system:
              type: string
              description: A system of systems.
            outcome:
              enum: [converged, failed]
              description: Which representative run of the system.
            label:
              type: string
              description: The run's name in the table and the figure.
  interactive:
    type: object
    description: Interactive 3-D landscape views (plotly HTML, plotly.js embedded, opens offline).
    additionalProperties: false
    default: {}
    properties:
      enabled:
        type: boolean
        default: true
        description: One HTML page of every representative landscape (plotly.js embedded once).
  paper_match:
    type: object
    description: >
      The spacecraft against the paper's run (docs/training.md, "Which unstated choices make the
      paper's spacecraft?"): per ADHDP spacecraft system, divergence, episodes run, a loss spike,
      frozen-policy failure, J~_H and the PCA split beside the paper's values, as
      results/tables/paper_match.{csv,md} and results/figures/paper_match.{png,pdf}
      (config/sensitivity.yaml turns it on).
    additionalProperties: false
    default: {}
    properties:
      enabled:
        type: boolean
        default: false
        description: Make the paper-match table and figure.
      spike_factor:
        type: number
        exclusiveMinimum: 1
        default: 10.0
        description: >
          A run's critic loss spikes when the largest per-episode mean critic loss after
          spike_after episodes exceeds spike_factor x the median per-episode mean, and the last
          episode's mean is below spike_factor x that median again (it spiked and fell).
      spike_after:
        type: integer
        minimum: 0
        default: 10
        description: Episodes skipped before a spike may be counted (the initial transient).
  figures:
    type: object
    description: >
      Figure appearance (figures show the representative run of each outcome of each system);
      changing it reruns only the figure jobs.
    additionalProperties: false
    default: {}
    properties:
      dpi:
        type: integer
        minimum: 50
        maximum: 600
        default: 150
        description: PNG resolution; figures are 6.4 x 4.8 in (states 6.4 x 7.2 in).
      loss_scale:
        enum: [linear, log, auto]
        default: linear
        description: Critic loss axis over training (auto - log when the loss spans over three decades).
      landscape_scale:
        enum: [linear, log]
        default: linear
        description: Landscape surface and contour colour scale (log plots log10 L).
      contour_levels:
        type: integer
        minimum: 2
        default: 30
        description: Number of filled contour levels.
      path_dot_every:
        type: [integer, "null"]
        minimum: 1
        default: null
        description: Dots on the 2-D path every this many episodes; null for about 20 dots.
