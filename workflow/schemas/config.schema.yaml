$schema: "https://json-schema.org/draft/2020-12/schema"
title: critic-landscape workflow configuration
description: >
  config.yaml of the critic-landscape Snakemake workflow. snakemake.utils.validate checks it
  and fills in every default given here before any job is planned; each system entry is then
  checked in full by critic_landscape.settings.adhdp.resolve_settings (docs/settings.md lists those
  keys). docs/pipeline.md maps every key to the paper.
type: object
additionalProperties: false

definitions:
  probe_model:
    type: object
    description: Probe settings of one model (critic_landscape.comparable.probe.probe_settings).
    additionalProperties: false
    default: {}
    properties:
      rollouts:
        type: integer
        minimum: 1
        description: Number of rollouts.
      steps:
        type: integer
        minimum: 1
        description: Most steps per rollout (a failure step ends one sooner).
      spread:
        type: number
        exclusiveMinimum: 0
        maximum: 1
        description: Initial states within +- spread x the state range (cart-pole input_scale; spacecraft limits, rates a tenth).
      noise:
        type: number
        minimum: 0
        description: Spacecraft only, standard deviation of the torque noise per step (actor-output units; cart-pole 0).
      stride:
        type: integer
        minimum: 1
        description: Every stride-th transition of a rollout is kept, and its failure step (each sample stays one exact transition).
      bias:
        type: number
        minimum: 0
        description: Spacecraft only, torque offsets held over each rollout, uniform in +- bias (actor-output units; cart-pole 0).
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
    description: Across-seed statistics (critic_landscape.analysis.bootstrap, docs/statistics.md).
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
      its top curvature each plane captures (critic_landscape.curvature.hessian).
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
  td_spectrum:
    type: object
    description: >
      The stability spectrum of each ADHDP run's own critic update (docs/td_spectrum.md): the
      eigenvalues of the Jacobian of the expected update field at every episode end
      (results/td_spectrum/{system}/seed{seed}.nc), the early-warning AUROCs and lead times
      (results/stats/td_warning.csv, .md), the statistics at episodes 1, 5, mid and final
      (results/tables/td_spectrum_episodes.csv, .md), a figure per representative run and a summary.
    additionalProperties: false
    default: {}
    properties:
      enabled:
        type: boolean
        default: true
        description: Make the TD spectra, their tables and figures.
      probe:
        type: boolean
        default: true
        description: >
          Use the system's probe batch (results/probes/{system}.nc, rule probe) at every episode
          end (the same transitions for every run: no later data leaks into an early episode's
          spectrum); false uses the run's final recorded episode as the fixed batch.
      early_episodes:
        type: array
        default: [1, 5]
        description: Episode ends at which the early-warning AUROC is computed.
        items:
          type: integer
          minimum: 1
      pairs:
        type: array
        default: []
        description: >
          (unstable, stable) pairs of systems compared by the warning (every run of the first
          against every run of the second), e.g. [spacecraft_literal, spacecraft]; a pair naming a
          system the config does not train is left out.
        items:
          type: array
          minItems: 2
          maxItems: 2
          items:
            type: string
  truth:
    type: object
    description: >
      The critic against the truth by simulation and the actor's closed loop (docs/truth.md,
      docs/closed_loop.md), for every ADHDP run at the landmark episodes (comparable.early_episodes
      and the snapshots): a truth file per batch (results/truth/{system}/seed{seed}/{batch}.nc), a
      closed-loop file (results/closed_loop/{system}/seed{seed}.nc), a table and a figure per
      system, a J-against-Q figure per representative run.
    additionalProperties: false
    default: {}
    properties:
      enabled:
        type: boolean
        default: true
        description: Make the truth and closed-loop files, their tables and figures.
      batches:
        type: array
        default: [own, probe, onpolicy]
        description: >
          own (the snapshot's recorded steps, at the snapshots only), probe (the system's probe
          states), onpolicy (states pooled from the system's other seeds' episodes).
        minItems: 1
        uniqueItems: true
        items:
          type: string
          enum: [own, probe, onpolicy]
      tol:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 1.0e-8
        description: Each rollout runs until failure or until gamma^T < tol.
      step_limit:
        type: integer
        minimum: 1
        default: 100000
        description: The most steps of a rollout; a tolerance it cannot reach is refused.
      h:
        type: number
        exclusiveMinimum: 0
        default: 1.0e-3
        description: Central-difference step of dQ/du in actor-output units (continuous actuators).
      pool_size:
        type: integer
        minimum: 1
        default: 2000
        description: The most states of the on-policy pool.
      probe_size:
        type: [integer, "null"]
        minimum: 1
        default: null
        description: >
          The most probe states, a seeded draw (pool_seed) of the probe batch; null takes them
          all.
      pool_seed:
        type: integer
        minimum: 0
        default: 0
        description: Seed of the on-policy pool's draw.
      starts:
        type: integer
        minimum: 1
        default: 100
        description: Starts of the region of attraction, the evaluation's nominal start included.
  forecast:
    type: object
    description: >
      The landmark study (docs/forecast_protocol.md): at each numbered early episode of
      comparable.early_episodes (the landmarks), what tells a run that will fail from one that
      will converge, within each ADHDP system, beyond what the user already sees. Fitted on the
      training seeds, evaluated on the others; results/forecast/ and one figure per system.
    additionalProperties: false
    default: {}
    properties:
      enabled:
        type: boolean
        default: true
        description: Run the study (one job across runs; it reads the per-run outputs).
      training_seeds:
        type: array
        default: []
        description: >
          The seeds every threshold and fitted model uses; every other seed of `seeds` is
          held out, for evaluation only. Each must be one of `seeds`.
        uniqueItems: true
        items:
          type: integer
      protocol_ids:
        type: object
        default: {}
        description: >
          system -> the protocol's configuration id (C1 ... C6), which fixes its primary
          endpoint; a system without one has secondary rows only.
        additionalProperties:
          type: string
          enum: [C1, C2, C3, C4, C5, C6]
      n_resamples:
        type: integer
        minimum: 100
        default: 2000
        description: >
          Paired bootstrap resamples of the held-out runs, stratified by outcome (seed 0, as
          the protocol fixes).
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
  probe:
    type: object
    description: >
      The probe batch of each model (rule probe, results/probes/{system}.nc; docs/landscape.md,
      "Comparable landscapes"): seeded rollouts of a fixed behaviour from a seeded spread of
      initial states. A key left out takes the model's default (critic_landscape.comparable.probe.PROBE_DEFAULTS).
    additionalProperties: false
    default: {}
    properties:
      seed:
        type: integer
        minimum: 0
        default: 0
        description: Seed of the initial states and the behaviour's actions, shared by both models.
      cartpole:
        $ref: "#/definitions/probe_model"
      spacecraft:
        $ref: "#/definitions/probe_model"
  comparable:
    type: object
    description: >
      Comparable landscapes (rules comparable_landscape, comparable_indices; docs/landscape.md):
      every ADHDP run's landscape on the matched batch and on the probe, on a scale shared by
      all runs of a system, each index with intervals over random planes and a bootstrap.
    additionalProperties: false
    default: {}
    properties:
      enabled:
        type: boolean
        default: true
        description: Make the probes and the comparable landscapes and index JSON files.
      batches:
        type: array
        items:
          enum: [matched, probe]
        uniqueItems: true
        default: [matched, probe]
        description: Which comparable batches to make (the own batch is results/landscapes/).
      matched_steps:
        type: integer
        minimum: 2
        default: 9
        description: >
          k of the matched batch, the same for every run: the reference episode's last k finite
          steps; a run whose episode is shorter gets an undefined index with that reason.
      resolution:
        type: integer
        minimum: 3
        not:
          multipleOf: 2
        default: 31
        description: >
          Grid nodes per axis of the comparable landscapes (odd): 31, not landscape.resolution's
          51, so that 14 landscapes per run with their uncertainty stay within the pipeline's
          cost budget (docs/landscape.md, "Cost").
      scale:
        enum: [path, shared]
        default: shared
        description: >
          Grid extent of the comparable landscapes: shared (both half-extents shared_extent x
          |w_centre|, epsilon and fit radius the indices' fractions of it) or path (as the own
          landscapes: covering the optimization path).
      shared_extent:
        type: number
        exclusiveMinimum: 0
        default: 0.25
        description: Half-extent of the shared scale in units of the centre's norm |w_centre|.
      early_episodes:
        type: array
        items:
          type: integer
          minimum: 1
        uniqueItems: true
        default: [1, 4, 11]
        description: >
          Prospective snapshots: probe landscapes (only) at these episodes' end weights; an
          episode beyond a run's episodes gives an undefined index JSON with the reason.
      uncertainty:
        type: object
        description: Per-landscape intervals of every index (docs/landscape.md, "Uncertainty").
        additionalProperties: false
        default: {}
        properties:
          planes:
            type: integer
            minimum: 0
            default: 5
            description: Seeded random planes through the same centre (0 skips the plane interval).
          resamples:
            type: integer
            minimum: 0
            default: 100
            description: Bootstrap resamples of the batch's samples (0 skips the bootstrap interval).
          resolution:
            type: integer
            minimum: 3
            not:
              multipleOf: 2
            default: 11
            description: Grid nodes per axis of the uncertainty grids (odd), same extent as the landscape.
          seed:
            type: integer
            minimum: 0
            default: 1
            description: >
              Seed of the uncertainty planes (seed, seed + 1, ...; 1 so that they differ from
              the random projection's seed-0 plane) and of the bootstrap.
  diagnosis:
    type: object
    description: >
      The diagnosis (docs/statistics.md "The diagnosis"): the AUROC of every index
      between converged and failed runs per batch and snapshot with Holm over the table
      (results/stats/diagnosis.csv, .md), the logistic regression with covariates
      (results/stats/diagnosis_regression.csv, .md), one figure per system
      (results/figures/diagnosis_{system}.png, .pdf) and the settings sweep.
    additionalProperties: false
    default: {}
    properties:
      enabled:
        type: boolean
        default: true
        description: Make the diagnosis tables and figures (and the settings sweep, if enabled).
      batches:
        type: array
        items:
          enum: [own, matched, probe]
        minItems: 1
        uniqueItems: true
        default: [own]
        description: >
          Batches whose indices are tested: own (the run's reference episode, today's
          landscapes), matched (its last k steps) and probe (the system's probe transitions),
          read from results/indices_{batch}/...; own must be among them.
      indices:
        type: array
        items:
          enum: [sharpness, basin_area_fraction, basin_area_connected_fraction, log_kappa, plane_log_kappa, basin_area, basin_area_connected]
        minItems: 1
        uniqueItems: true
        default: [sharpness, basin_area_fraction, basin_area_connected_fraction, log_kappa, plane_log_kappa]
        description: The indices tested (grid fractions rather than plane-unit areas, so that basins compare across grids).
      n_resamples:
        type: integer
        minimum: 1
        default: 10000
        description: Bootstrap resamples of each AUROC interval.
      n_permutations:
        type: integer
        minimum: 1
        default: 10000
        description: Permutations of each AUROC p-value (exact when fewer relabellings exist).
      seed:
        type: integer
        minimum: 0
        default: 0
        description: Seed of the bootstrap and permutation draws.
      settings_sweep:
        type: object
        description: >
          Settings sweep: each run's final-episode landscape remade with one setting changed
          at a time (results/stats/settings_sweep_{system}.csv, results/figures/settings_sweep_{system}.png).
        additionalProperties: false
        default: {}
        properties:
          enabled:
            type: boolean
            default: false
            description: >
              Make the settings-sweep tables and figures (a study: config/power.yaml turns it on;
              on the default config it took a ninth of the run's job CPU).
          batch:
            enum: [own, matched, probe]
            default: own
            description: The batch the landscapes are remade on (one of diagnosis.batches).
          projection:
            enum: [pca, random, filter, hessian]
            default: random
            description: The plane of the landscapes (plane_seed is varied on random and filter planes only).
          max_seeds:
            type: integer
            minimum: 1
            default: 20
            description: The first this many seeds of seeds are used, bounding the cost (each run remakes up to 7 landscapes).
          n_resamples:
            type: integer
            minimum: 1
            default: 2000
            description: Bootstrap resamples of each AUROC interval (descriptive, no Holm).
          n_permutations:
            type: integer
            minimum: 1
            default: 2000
            description: Permutations of each AUROC p-value.
          grid:
            type: object
            description: The values of each setting; the pipeline's value is the base of the others.
            additionalProperties: false
            default: {}
            properties:
              epsilon:
                type: array
                items: {type: number, exclusiveMinimum: 0}
                minItems: 1
                default: [0.05, 0.1, 0.2]
                description: Sharpness radius as a fraction of the grid's smaller half-extent (default 0.1).
              rho:
                type: array
                items: {type: number}
                minItems: 1
                default: [0.05, 0.1, 0.2]
                description: Basin threshold in IQR units (default 0.1).
              fit_radius:
                type: array
                items: {type: number, exclusiveMinimum: 0}
                minItems: 1
                default: [0.2, 0.4, 0.8]
                description: Quadratic-fit radius as a fraction of the grid's smaller half-extent (default 0.2).
              margin:
                type: array
                items: {type: number, minimum: 0}
                minItems: 1
                default: [0.1, 0.25, 0.5]
                description: Grid margin beyond the path (a new landscape per value).
              resolution:
                type: array
                items: {type: integer, minimum: 3}
                minItems: 1
                default: [31, 41, 51]
                description: Grid nodes per axis, odd (a new landscape per value; cost grows with its square).
              plane_seed:
                type: array
                items: {type: integer, minimum: 0}
                minItems: 1
                default: [0, 1, 2]
                description: Seeds of the random plane (a new landscape per value).
  sweep:
    type: object
    description: >
      Settings of a sweep of many seeds (docs/pipeline.md, "Sweep mode").
    additionalProperties: false
    default: {}
    properties:
      bundle:
        type: boolean
        default: false
        description: >
          Make each non-representative run's per-run files after training (records,
          landscapes, indices, curvature, comparable landscapes, TD spectrum, truth) in one job
          per run (rule bundle), the same files as the fine rules make; the representative runs
          keep a job per file. About 3 jobs a run instead of 13 (planning times:
          docs/benchmarks.md B25); an edit reruns a non-representative run's whole bundle. The
          files are planned after the representative choice, so a dry run before it lists only
          training, evaluation and the choice.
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
