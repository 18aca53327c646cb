"""Where the workflow writes: every ``results/`` path pattern of its rules, in one place.

Each pattern is a ``str.format`` template whose ``{fields}`` are Snakemake's wildcards
(``system``, ``seed``, ``projection``, ``episode``, ``outcome``, ``recording``, ``shape``,
``batch``, ``ext``); the rules take them as outputs and inputs, and
:class:`critic_landscape.settings.plan.Plan` fills them in to list the targets of a config.
Plain strings only: importing this module loads nothing.
"""

from __future__ import annotations

RUN = "results/runs/{system}/seed{seed}.nc"
# the training kernel compiled for one network shape (rule kernel), before the runs of that shape
KERNEL = "results/kernels/{shape}.json"
# episodes recorded after training: a numbered snapshot's, of every run (rule record), and the
# evolution's, of a representative run (rule record_evolution)
RECORD = "results/records/{system}/seed{seed}/{recording}.nc"
EVOLUTION_RECORD = "results/records/{system}/seed{seed}/evolution.nc"
EVALUATION = "results/evaluation/{system}/seed{seed}.json"
LANDSCAPE = "results/landscapes/{system}/seed{seed}/{projection}/{episode}.nc"
INDICES = "results/indices/{system}/seed{seed}/{projection}/{episode}.json"
REPRESENTATIVE = "results/representative/{system}.json"
PD_RUN = "results/runs/pd.nc"
EVOLUTION = "results/evolution/{system}/{outcome}.nc"
CURVATURE = "results/curvature/{system}/seed{seed}.json"
FIGURES = "results/figures"
# figures of the representative run of one outcome of a system
REP_FIGURES = f"{FIGURES}/{{system}}/{{outcome}}"
# two folders of tables: TABLES describes the runs (a row per run, landscape or episode, and
# their summaries per system and outcome, Table 1 among them); STATS holds the statistics across
# seeds (intervals, tests, AUROCs, correlations). No file name is in both.
TABLES = "results/tables"
STATS = "results/stats"
AUROC_FIGURE = f"{FIGURES}/auroc_{{system}}.{{ext}}"
# one page for every surface, so that plotly.js (5 MB) is embedded once, in it and in the report
INTERACTIVE = f"{FIGURES}/interactive_surfaces.html"
# the figures of a representative run, by name in REP_FIGURES (rules plot_run and
# plot_offpolicy_run: an off-policy run's evaluation rollout and its training)
RUN_FIGURES = ("final_states", "final_actions", "episode_lengths", "critic_loss", "dJ_du")
OFFPOLICY_RUN_FIGURES = ("evaluation", "training")

# the follow-up framework (docs/framework.md), by run like the critic landscapes
ACTOR_LANDSCAPE = "results/actor_landscapes/{system}/seed{seed}/{projection}/{episode}.nc"
ACTOR_INDICES = "results/actor_indices/{system}/seed{seed}/{projection}/{episode}.json"
# on the actor plane of the summary episode: the planes of the other snapshots differ from it
# only by their centre (pca, random), which shifts the coordinates by a constant
TRAJECTORY = "results/trajectories/{system}/seed{seed}/{projection}.nc"
STATE_TD = "results/state_td/{system}/seed{seed}/{episode}.nc"
FRAMEWORK_FIGURES = f"{REP_FIGURES}/framework"

# comparable landscapes (docs/landscape.md, "Comparable landscapes"): a system's probe batch and
# every run's landscapes and index JSON files on the batches of comparable.batches
PROBE = "results/probes/{system}.nc"
PROBE_FIGURE = f"{FIGURES}/probe_{{system}}.{{ext}}"
COMPARABLE_LANDSCAPE = "results/landscapes_{batch}/{system}/seed{seed}/{projection}/{episode}.nc"
COMPARABLE_INDICES = "results/indices_{batch}/{system}/seed{seed}/{projection}/{episode}.json"

# the diagnosis (docs/statistics.md, "The diagnosis") and its settings sweep
DIAGNOSIS_FIGURE = f"{FIGURES}/diagnosis_{{system}}.{{ext}}"
SWEEP_TABLE = f"{STATS}/settings_sweep_{{system}}.csv"
SWEEP_RUNS = f"{STATS}/settings_sweep_{{system}}_runs.csv"
SWEEP_FIGURE = f"{FIGURES}/settings_sweep_{{system}}.{{ext}}"

# the stability spectrum of a run's critic update (docs/td_spectrum.md)
TD_SPECTRUM = "results/td_spectrum/{system}/seed{seed}.nc"
# its early-warning AUROCs and its statistics at episodes 1, 5, mid and final (.csv, .md)
TD_WARNING = f"{STATS}/td_warning"
TD_EPISODES = f"{TABLES}/td_spectrum_episodes"

# the critic against the truth and the actor's closed loop at the landmark episodes
# (docs/truth.md, docs/closed_loop.md): a file per batch and a closed-loop file per run
TRUTH = "results/truth/{system}/seed{seed}/{batch}.nc"
CLOSED_LOOP = "results/closed_loop/{system}/seed{seed}.nc"
TRUTH_FIGURE = f"{REP_FIGURES}/truth"
TRUTH_SUMMARY_FIGURE = f"{FIGURES}/truth_{{system}}"
TRUTH_TABLE = f"{TABLES}/truth_{{system}}"

# the landmark study (docs/forecast_protocol.md): one job across runs; the features it reads, a
# table and a figure per configuration (an ADHDP system), the baseline's own AUROC, the
# attribution and the generated findings (critic_landscape.forecast.report.output_files)
FORECAST = "results/forecast"
FORECAST_FEATURES = f"{FORECAST}/features.csv"
FORECAST_TABLE = f"{FORECAST}/{{system}}"
FORECAST_FIGURE = f"{FORECAST}/figures/forecast_{{system}}"
FORECAST_BASELINE = f"{FORECAST}/baseline.csv"
FORECAST_ATTRIBUTION = f"{FORECAST}/attribution"
FORECAST_FINDINGS = f"{FORECAST}/findings"

# one run explained as a page (critic_landscape.explain): a representative run's page, made of
# the files and figures above, and the numbers it shows
EXPLAIN = "results/explain/{system}/{outcome}"
EXPLAIN_PAGE = f"{EXPLAIN}/index.html"
EXPLAIN_SUMMARY = f"{EXPLAIN}/summary.json"
