# Helpers shared by the rules: checked settings, wildcard values, file names, input functions.
# Everything here runs when the workflow is parsed, so a bad config stops Snakemake before any
# job is planned, with a message naming the offending key.

import json
import re

from snakemake.exceptions import WorkflowError

from critic_landscape.settings.adhdp import is_offpolicy
from critic_landscape.settings.workflow_config import (
    ConfigKeyError,
    canonical,
    checked_config,
)

# the cross-key checks (critic_landscape.settings.workflow_config); the schema checked each key
try:
    SETTINGS, RECORDINGS, PROBE_SETTINGS = checked_config(config)
except ConfigKeyError as exc:
    raise WorkflowError(f"config.yaml: {exc.key}: {exc.reason}") from None


def report_file(path, caption, category, subcategory=None, labels=None):
    """``path`` flagged for the report, captioned by workflow/report/{caption}.rst (relative to
    the rule files, all in workflow/rules), in ``category`` (and ``subcategory``)."""
    return report(
        path,
        caption=f"../report/{caption}.rst",
        category=category,
        subcategory=subcategory,
        labels=labels,
    )


SYSTEMS = list(config["systems"])
# ADHDP systems (the paper's trainer) and off-policy ones (stable-baselines3, docs/offpolicy.md):
# the replay-based steps (record, evolution, framework, curvature) are ADHDP's
OFFPOLICY_SYSTEMS = [s for s in SYSTEMS if is_offpolicy(SETTINGS[s])]
ADHDP_SYSTEMS = [s for s in SYSTEMS if s not in OFFPOLICY_SYSTEMS]
SEEDS = list(config["seeds"])
PROJECTIONS = list(config["projections"])
EPISODES = [str(e) for e in config["snapshots"]]
NUMBERED = [str(e) for e in config["snapshots"] if isinstance(e, int)]
# converged: the frozen final policy runs the evaluation horizon without failure; failed: not
# (a diverged run is failed); critic_landscape.analysis.tables.OUTCOMES
OUTCOMES = ["converged", "failed"]
PD_SYSTEM = config["pd"]["system"]
# random (and filter) directions of the evolution and curvature use the random landscapes' seed;
# 0 when they have no such plane, so that editing the seed reruns only what it changes
DIRECTION_SEED = config["projections"].get("random", {}).get("seed", 0)
EVOLUTION_SEED = DIRECTION_SEED if config["evolution"]["projection"] == "random" else 0
CURVATURE_SEED = (
    DIRECTION_SEED
    if {"random", "filter"} & set(config["curvature"]["projections"])
    else 0
)


def alternatives(values):
    """A wildcard regex matching exactly one of ``values``."""
    return "|".join(re.escape(str(v)) for v in values)


def only(systems):
    """A system wildcard regex matching ``systems`` (and nothing if there are none)."""
    return alternatives(systems) if systems else "(?!x)x"


# per-rule constraints of the steps that only one kind of system has
ADHDP_SYSTEM = only(ADHDP_SYSTEMS)
OFFPOLICY_SYSTEM = only(OFFPOLICY_SYSTEMS)


wildcard_constraints:
    system=alternatives(SYSTEMS),
    seed=r"\d+",
    projection=alternatives(PROJECTIONS),
    episode=alternatives(EPISODES),
    outcome=alternatives(OUTCOMES),
    recording=r"episode\d+",
    shape=r"[A-Za-z0-9_.-]+",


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
TABLES = "results/tables"
STATS = "results/stats"
AUROC_FIGURE = f"{FIGURES}/auroc_{{system}}.{{ext}}"
# one page for every surface, so that plotly.js (5 MB) is embedded once, in it and in the report
INTERACTIVE = f"{FIGURES}/interactive_surfaces.html"
# an off-policy run's: its evaluation rollout and its training (rule plot_offpolicy_run)
OFFPOLICY_RUN_FIGURES = ("evaluation", "training")
RUN_FIGURES = (
    "final_states",
    "final_actions",
    "episode_lengths",
    "critic_loss",
    "dJ_du",
)

# the follow-up framework (docs/framework.md), by run like the critic landscapes
FRAMEWORK = config["framework"]
FRAMEWORK_PROJECTIONS = list(FRAMEWORK["projections"])
ACTOR_LANDSCAPE = (
    "results/actor_landscapes/{system}/seed{seed}/{projection}/{episode}.nc"
)
ACTOR_INDICES = "results/actor_indices/{system}/seed{seed}/{projection}/{episode}.json"
# on the actor plane of the summary episode: the planes of the other snapshots differ from it
# only by their centre (pca, random), which shifts the coordinates by a constant
TRAJECTORY = "results/trajectories/{system}/seed{seed}/{projection}.nc"
STATE_TD = "results/state_td/{system}/seed{seed}/{episode}.nc"
FRAMEWORK_FIGURES = f"{REP_FIGURES}/framework"
FRAMEWORK_FIGURE_NAMES = [
    *(
        f"actor_{projection}_{episode}_{view}"
        for projection in FRAMEWORK_PROJECTIONS
        for episode in EPISODES
        for view in ("surface", "contour")
    ),
    *(f"trajectory_{projection}" for projection in FRAMEWORK_PROJECTIONS),
    *(f"state_td_{episode}" for episode in EPISODES),
]
# the summary figures compare the systems at one plane and episode: the final policy's if asked
SUMMARY_EPISODE = "final" if "final" in EPISODES else EPISODES[0]


def kernel_shape(settings):
    """The network shape the training kernel is compiled for (agents.kernels.network_shape)."""
    bias = "bias" if settings["bias"] else "nobias"
    return (
        f"{settings['model']}-critic{settings['critic_hidden']}"
        f"-actor{settings['actor_hidden']}-{bias}-{settings['activation']}"
    )


# shape -> the settings that make it (and nothing else, so that editing a learning rate reruns
# no kernel job): one kernel job per shape
SHAPE_KEYS = ("model", "critic_hidden", "actor_hidden", "bias", "activation")
KERNEL_SHAPES = {}
for _system in ADHDP_SYSTEMS:
    KERNEL_SHAPES.setdefault(
        kernel_shape(SETTINGS[_system]), {k: SETTINGS[_system][k] for k in SHAPE_KEYS}
    )


def system_kernel(wildcards):
    if wildcards.system in OFFPOLICY_SYSTEMS:
        return []
    return KERNEL.format(shape=kernel_shape(SETTINGS[wildcards.system]))


def system_evaluations(wildcards):
    """Evaluation records of every seed of the wildcard's system."""
    return expand(EVALUATION, system=wildcards.system, seed=SEEDS)


def snapshot_records(wildcards):
    """The record file of a numbered snapshot (none for final and mid: train records those, nor
    for an off-policy run: it samples every snapshot's replay batch while it trains)."""
    if wildcards.episode in NUMBERED and wildcards.system in ADHDP_SYSTEMS:
        return [
            RECORD.format(
                system=wildcards.system,
                seed=wildcards.seed,
                recording=f"episode{wildcards.episode}",
            )
        ]
    return []


def recording_episodes(wildcards):
    """The episode a numbered snapshot's record file holds (episodeN)."""
    return [int(wildcards.recording.removeprefix("episode"))]


def evolution_episodes(wildcards):
    """The episodes the evolution's record file holds: every record_every-th and the system's
    own snapshot_episodes."""
    own = RECORDINGS[wildcards.system]
    every = own["record_every"]
    last = SETTINGS[wildcards.system]["episodes"]
    return sorted(set(range(every, last + 1, every)) | set(own["snapshot_episodes"]))


def projection_entry(wildcards):
    """Only this projection's settings, so that editing another one reruns nothing here."""
    return canonical(config["projections"][wildcards.projection])


# --- the representative runs (checkpoint representative) -----------------------------------------


def representatives(system):
    """outcome -> seed of the system's representative runs, once its checkpoint has run."""
    path = checkpoints.representative.get(system=system).output.representative
    with open(path) as fh:
        chosen = json.load(fh)["outcomes"]
    return {
        outcome: int(chosen[outcome]["seed"])
        for outcome in OUTCOMES
        if outcome in chosen
    }


def representative_seed(wildcards):
    seeds = representatives(wildcards.system)
    if wildcards.outcome not in seeds:
        raise WorkflowError(
            f"{wildcards.system} has no {wildcards.outcome} run, so no figure of one "
            f"(its outcomes: {', '.join(seeds)}); `snakemake all` asks only for those"
        )
    return seeds[wildcards.outcome]


def representative_run(wildcards):
    return RUN.format(system=wildcards.system, seed=representative_seed(wildcards))


def representative_landscape(wildcards):
    return LANDSCAPE.format(
        system=wildcards.system,
        seed=representative_seed(wildcards),
        projection=wildcards.projection,
        episode=wildcards.episode,
    )


def representative_records(wildcards):
    """Record files of the evolution: its own and the numbered snapshots' of the seed."""
    seed = representative_seed(wildcards)
    return [
        EVOLUTION_RECORD.format(system=wildcards.system, seed=seed),
        *(
            RECORD.format(system=wildcards.system, seed=seed, recording=f"episode{e}")
            for e in NUMBERED
        ),
    ]


def representative_landscapes(wildcards):
    """Landscapes of every representative run, by system, outcome, projection, episode."""
    return [
        LANDSCAPE.format(
            system=system, seed=seed, projection=projection, episode=episode
        )
        for system in SYSTEMS
        for seed in representatives(system).values()
        for projection in PROJECTIONS
        for episode in EPISODES
    ]


def representative_outputs(wildcards):
    """Everything `snakemake all` makes of the representative runs of every outcome."""
    out = []
    for system in SYSTEMS:
        for outcome, seed in representatives(system).items():
            where = {"system": system, "outcome": outcome}
            names = RUN_FIGURES if system in ADHDP_SYSTEMS else OFFPOLICY_RUN_FIGURES
            out += [
                f"{REP_FIGURES.format(**where)}/{name}.{ext}"
                for name in names
                for ext in ("png", "pdf")
            ]
            out += [
                f"{REP_FIGURES.format(**where)}/{projection}/{episode}_{kind}.{ext}"
                for projection in PROJECTIONS
                for episode in EPISODES
                for kind in ("surface", "contour")
                for ext in ("png", "pdf")
            ]
            if system in OFFPOLICY_SYSTEMS:
                continue
            if config["evolution"]["enabled"]:
                out += [
                    EVOLUTION_RECORD.format(system=system, seed=seed),
                    EVOLUTION.format(**where),
                    f"{REP_FIGURES.format(**where)}/evolution.gif",
                ]
            if FRAMEWORK["enabled"]:
                out += [
                    f"{FRAMEWORK_FIGURES.format(**where)}/{name}.{ext}"
                    for name in FRAMEWORK_FIGURE_NAMES
                    for ext in ("png", "pdf")
                ]
    adhdp_runs = any(representatives(system) for system in ADHDP_SYSTEMS)
    if FRAMEWORK["enabled"] and adhdp_runs:
        out += [
            f"{FIGURES}/framework/{name}.{ext}"
            for name in ("actor_landscapes", "trajectories", "state_td")
            for ext in ("png", "pdf")
        ]
        out += [f"{TABLES}/framework_actor_indices.{ext}" for ext in ("csv", "md")]
    return out


# --- the comparison (docs/offpolicy.md) ---------------------------------------------------------

COMPARISON = config["comparison"]


def comparison_runs(wildcards):
    """The compared runs that exist, each with its representative seed; a system outcome
    without runs is listed as missing (the table says so) rather than failing the workflow.
    """
    out = []
    for run in COMPARISON["runs"]:
        seeds = representatives(run["system"])
        out.append({**run, "seed": seeds.get(run["outcome"])})
    return out


def comparison_files(pattern):
    """Input function: ``pattern`` (LANDSCAPE, INDICES, EVALUATION) of each compared run."""

    def files(wildcards):
        return [
            pattern.format(
                system=run["system"],
                seed=run["seed"],
                projection=COMPARISON["projection"],
                episode=COMPARISON["episode"],
            )
            for run in comparison_runs(wildcards)
            if run["seed"] is not None
        ]

    return files


def comparison_outputs():
    if not COMPARISON["enabled"]:
        return []
    return [
        *(f"{TABLES}/comparison.{ext}" for ext in ("csv", "md")),
        *(f"{FIGURES}/comparison.{ext}" for ext in ("png", "pdf")),
    ]


# --- comparable landscapes (docs/landscape.md, "Comparable landscapes") -----------------------

COMPARABLE = config["comparable"]
PROBE = "results/probes/{system}.nc"
PROBE_FIGURE = f"{FIGURES}/probe_{{system}}.{{ext}}"
COMPARABLE_LANDSCAPE = (
    "results/landscapes_{batch}/{system}/seed{seed}/{projection}/{episode}.nc"
)
COMPARABLE_INDICES = (
    "results/indices_{batch}/{system}/seed{seed}/{projection}/{episode}.json"
)
COMPARABLE_BATCHES = list(COMPARABLE["batches"])
# the prospective snapshots: probe landscapes (only) at these early episodes
EARLY_EPISODES = [
    str(e) for e in COMPARABLE["early_episodes"] if str(e) not in EPISODES
]
# what the comparable landscape job reads of the config (its params: editing it reruns them)
COMPARABLE_PARAMS = canonical(
    {
        "matched_steps": COMPARABLE["matched_steps"],
        "scale": COMPARABLE["scale"],
        "shared_extent": COMPARABLE["shared_extent"],
        "uncertainty": COMPARABLE["uncertainty"],
    }
)


def comparable_requests():
    """(batch, projection, episode) of every comparable landscape of one run, in the order of
    the comparable rule's outputs: each batch at every snapshot, the probe also at the early
    episodes."""
    if not COMPARABLE["enabled"]:
        return []
    return [
        (batch, projection, episode)
        for batch in COMPARABLE_BATCHES
        for projection in PROJECTIONS
        for episode in EPISODES + (EARLY_EPISODES if batch == "probe" else [])
    ]


def comparable_outputs(pattern):
    """``pattern`` (COMPARABLE_LANDSCAPE or COMPARABLE_INDICES) of every request, the system and
    seed left as wildcards: the outputs of one comparable job."""
    return [
        pattern.format(
            batch=batch,
            projection=projection,
            episode=episode,
            system="{system}",
            seed="{seed}",
        )
        for batch, projection, episode in comparable_requests()
    ]


def comparable_records(wildcards):
    """The numbered snapshots' record files (the matched batch's episodes); a probe landscape
    needs none (only the episode-end weights, which the run file holds for every episode).
    """
    if "matched" not in COMPARABLE_BATCHES:
        return []
    return [
        RECORD.format(
            system=wildcards.system, seed=wildcards.seed, recording=f"episode{e}"
        )
        for e in NUMBERED
    ]


def comparable_probe(wildcards):
    if "probe" not in COMPARABLE_BATCHES:
        return []
    return [PROBE.format(system=wildcards.system)]


def comparable_indices(batches=None, systems=None):
    """Every comparable index record: each batch of ``batches`` (default comparable.batches)
    x ADHDP system of ``systems`` (default all) x seed x projection x snapshot, and the probe
    batch's at comparable.early_episodes too. [] when comparable.enabled is false."""
    batches = COMPARABLE_BATCHES if batches is None else list(batches)
    systems = ADHDP_SYSTEMS if systems is None else list(systems)
    return [
        COMPARABLE_INDICES.format(
            batch=batch,
            system=system,
            seed=seed,
            projection=projection,
            episode=episode,
        )
        for system in systems
        for seed in SEEDS
        for batch, projection, episode in comparable_requests()
        if batch in batches
    ]


def comparable_files():
    """The probes, their coverage figures and every comparable landscape and index record
    (targets of all)."""
    if not comparable_requests():
        return []
    landscapes = [
        COMPARABLE_LANDSCAPE.format(
            batch=batch,
            system=system,
            seed=seed,
            projection=projection,
            episode=episode,
        )
        for system in ADHDP_SYSTEMS
        for seed in SEEDS
        for batch, projection, episode in comparable_requests()
    ]
    probes = []
    if "probe" in COMPARABLE_BATCHES:
        probes = [
            *expand(PROBE, system=ADHDP_SYSTEMS),
            *expand(PROBE_FIGURE, system=ADHDP_SYSTEMS, ext=["png", "pdf"]),
        ]
    return [*probes, *landscapes, *comparable_indices()]


# --- the framework's inputs ----------------------------------------------------------------------


def framework_direction_seed(wildcards):
    """The seed of random and filter actor planes; 0 for PCA, so that editing it reruns no PCA job."""
    return FRAMEWORK["seed"] if wildcards.projection in ("random", "filter") else 0


def framework_records(wildcards):
    """Record files whose every step the trajectory and the state-TD map add to the run's: the
    evolution's replay (every evolution.every-th episode) and the numbered snapshots'.
    """
    where = {"system": wildcards.system, "seed": wildcards.seed}
    evolution = (
        [EVOLUTION_RECORD.format(**where)] if config["evolution"]["enabled"] else []
    )
    return evolution + [
        RECORD.format(**where, recording=f"episode{e}") for e in NUMBERED
    ]


def _framework_files(kind, system, seed, projections, episodes):
    pattern = {
        "actor_landscape": ACTOR_LANDSCAPE,
        "actor_indices": ACTOR_INDICES,
        "trajectory": TRAJECTORY,
        "state_td": STATE_TD,
    }[kind]
    if kind == "state_td":
        return [pattern.format(system=system, seed=seed, episode=e) for e in episodes]
    if kind == "trajectory":
        return [
            pattern.format(system=system, seed=seed, projection=p) for p in projections
        ]
    return [
        pattern.format(system=system, seed=seed, projection=p, episode=e)
        for p in projections
        for e in episodes
    ]


def representative_framework(kind):
    """Input function: the framework files of ``kind`` of the wildcards' representative run."""

    def files(wildcards):
        return _framework_files(
            kind,
            wildcards.system,
            representative_seed(wildcards),
            FRAMEWORK_PROJECTIONS,
            EPISODES,
        )

    return files


def summary_framework(kind):
    """Input function: the files of ``kind`` of every representative at the summary's plane and
    episode, ordered by system and outcome."""

    def files(wildcards):
        return [
            path
            for system in ADHDP_SYSTEMS
            for seed in representatives(system).values()
            for path in _framework_files(
                kind, system, seed, FRAMEWORK_PROJECTIONS[:1], [SUMMARY_EPISODE]
            )
        ]

    return files


def representative_actor_indices(wildcards):
    return [
        path
        for system in ADHDP_SYSTEMS
        for seed in representatives(system).values()
        for path in _framework_files(
            "actor_indices", system, seed, FRAMEWORK_PROJECTIONS, EPISODES
        )
    ]


# --- static targets ------------------------------------------------------------------------------


def all_evaluations():
    return expand(EVALUATION, system=SYSTEMS, seed=SEEDS)


def all_indices():
    return expand(
        INDICES, system=SYSTEMS, seed=SEEDS, projection=PROJECTIONS, episode=EPISODES
    )


def per_run_files():
    """Every run, record, evaluation, landscape, index and curvature file: targets of all, so
    that a deleted one is planned again with its dependants."""
    files = [
        *expand(KERNEL, shape=list(KERNEL_SHAPES)),
        *expand(RUN, system=SYSTEMS, seed=SEEDS),
        *expand(
            RECORD,
            system=ADHDP_SYSTEMS,
            seed=SEEDS,
            recording=[f"episode{e}" for e in NUMBERED],
        ),
        *all_evaluations(),
        *expand(
            LANDSCAPE,
            system=SYSTEMS,
            seed=SEEDS,
            projection=PROJECTIONS,
            episode=EPISODES,
        ),
        *all_indices(),
        *expand(REPRESENTATIVE, system=SYSTEMS),
    ]
    if config["curvature"]["enabled"]:
        files += expand(CURVATURE, system=ADHDP_SYSTEMS, seed=SEEDS)
    if PD_SYSTEM is not None:
        files.append(PD_RUN)
    return files


def pd_figure_files(ext):
    if PD_SYSTEM is None:
        return []
    return expand(f"{FIGURES}/pd/{{name}}.{ext}", name=["states", "actions"])


def curvature_files():
    if not config["curvature"]["enabled"] or not ADHDP_SYSTEMS:
        return []
    return [f"{TABLES}/curvature.csv"]


def interactive_files():
    if not config["interactive"]["enabled"]:
        return []
    return [INTERACTIVE]


def table_files():
    return expand(
        f"{TABLES}/{{name}}",
        name=[
            "cross_system.csv",
            "cross_system.md",
            "cross_system.tex",
            "runs.csv",
            "indices_long.csv",
            "indices_summary.csv",
        ],
    )


def stats_files():
    return [
        *expand(
            f"{STATS}/{{name}}",
            name=[
                "runs.csv",
                "index_summary.csv",
                "correlations.csv",
                "correlations.md",
            ],
        ),
        f"{FIGURES}/index_vs_cost.png",
        f"{FIGURES}/index_vs_cost.pdf",
        f"{STATS}/auroc.csv",
        f"{STATS}/auroc.md",
        *expand(AUROC_FIGURE, system=SYSTEMS, ext=["png", "pdf"]),
    ]


def final_outputs():
    """Everything `snakemake all` makes that does not depend on the representative choice
    (representative_outputs adds the rest)."""
    return [
        *per_run_files(),
        *table_files(),
        *stats_files(),
        *pd_figure_files("png"),
        *pd_figure_files("pdf"),
        *curvature_files(),
        *interactive_files(),
        *comparison_outputs(),
        *comparable_files(),
        *diagnosis_outputs(),
    ]


# =================================================================================================
# --- the diagnosis (docs/statistics.md, "The diagnosis"): settings, files, input functions ------
# It reads the own batch's index records and the comparable ones (comparable_indices()).
# =================================================================================================

DIAGNOSIS = config["diagnosis"]
SENSITIVITY = DIAGNOSIS["sensitivity"]
# the batches other than the run's own reference episode that the diagnosis tests: each must be
# one of comparable.batches (matched: its last k steps; probe: the system's probe transitions)
DIAGNOSIS_BATCHES = [b for b in DIAGNOSIS["batches"] if b != "own"]
DIAGNOSIS_FIGURE = f"{FIGURES}/diagnosis_{{system}}.{{ext}}"
SENSITIVITY_TABLE = f"{STATS}/index_sensitivity_{{system}}.csv"
SENSITIVITY_RUNS = f"{STATS}/index_sensitivity_{{system}}_runs.csv"
SENSITIVITY_FIGURE = f"{FIGURES}/index_sensitivity_{{system}}.{{ext}}"
# the first max_seeds seeds of the config: the sensitivity's cost is bounded by it
SENSITIVITY_SEEDS = SEEDS[: SENSITIVITY["max_seeds"]]


def comparable_index_files():
    """The comparable index files the diagnosis tests: each batch of diagnosis.batches but own,
    every ADHDP run x plane x snapshot, and the probe's at comparable.early_episodes too.
    """
    if not DIAGNOSIS_BATCHES:
        return []
    return comparable_indices(batches=DIAGNOSIS_BATCHES)


def diagnosis_index_files():
    """Every index file the diagnosis tests: the own batch's and the comparable batches'."""
    return [*all_indices(), *comparable_index_files()]


def probe_table_indices():
    """The probe-batch index files of Table 1's plane and episode (none without a probe batch)."""
    if "probe" not in DIAGNOSIS_BATCHES:
        return []
    return expand(
        COMPARABLE_INDICES,
        batch="probe",
        system=ADHDP_SYSTEMS,
        seed=SEEDS,
        projection=config["tables"]["projection"],
        episode=str(config["tables"]["episode"]),
    )


def sensitivity_runs(wildcards):
    return expand(RUN, system=wildcards.system, seed=SENSITIVITY_SEEDS)


def sensitivity_evaluations(wildcards):
    return expand(EVALUATION, system=wildcards.system, seed=SENSITIVITY_SEEDS)


def sensitivity_probe(wildcards):
    """The system's probe file when the sensitivity is measured on the probe batch."""
    if SENSITIVITY["batch"] != "probe":
        return []
    return [PROBE.format(system=wildcards.system)]


def sensitivity_batch_options(wildcards):
    """The comparable landscapes' settings when the sensitivity is measured on their batch
    (the probe file itself is an input)."""
    batch = SENSITIVITY["batch"]
    if batch == "own":
        return {}
    options = {
        "scale": COMPARABLE["scale"],
        "shared_extent": COMPARABLE["shared_extent"],
    }
    if batch == "matched":
        options["matched_steps"] = COMPARABLE["matched_steps"]
    return options


def sensitivity_base(wildcards):
    """The pipeline's grid, the base every sensitivity setting varies from."""
    projection = SENSITIVITY["projection"]
    return {
        "resolution": config["landscape"]["resolution"],
        "margin": config["landscape"]["margin"],
        "plane_seed": config["projections"].get(projection, {}).get("seed", 0),
    }


def diagnosis_outputs():
    if not DIAGNOSIS["enabled"]:
        return []
    out = [
        f"{STATS}/{name}"
        for name in (
            "diagnosis.csv",
            "diagnosis.md",
            "diagnosis_regression.csv",
            "diagnosis_regression.md",
        )
    ]
    out += expand(DIAGNOSIS_FIGURE, system=SYSTEMS, ext=["png", "pdf"])
    if SENSITIVITY["enabled"]:
        out += expand(SENSITIVITY_TABLE, system=SYSTEMS)
        out += expand(SENSITIVITY_FIGURE, system=SYSTEMS, ext=["png", "pdf"])
    return out


# --- TD spectrum (docs/td_spectrum.md; rules in td_spectrum.smk) ------------------------------

TD_SPECTRUM_CONFIG = config["td_spectrum"]
TD_SPECTRUM = "results/td_spectrum/{system}/seed{seed}.nc"
# PROBE, the system's probe batch (made by the probe rule), is defined in the section above


def td_spectrum_pairs():
    """The configured pairs whose two systems are both trained."""
    return [
        list(pair)
        for pair in TD_SPECTRUM_CONFIG["pairs"]
        if all(system in config["systems"] for system in pair)
    ]


def td_spectrum_probe(wildcards):
    """The system's probe batch when td_spectrum.probe is set, else none (the run's final
    episode is the fixed batch)."""
    if not TD_SPECTRUM_CONFIG["probe"]:
        return []
    return [PROBE.format(system=wildcards.system)]


def td_spectrum_all(wildcards):
    """The spectrum of every seed of every ADHDP system."""
    return expand(TD_SPECTRUM, system=ADHDP_SYSTEMS, seed=SEEDS)


def representative_td_spectrum(wildcards):
    return TD_SPECTRUM.format(
        system=wildcards.system, seed=representative_seed(wildcards)
    )


def td_spectrum_files():
    """What `snakemake all` makes of the TD spectrum before the representative choice:
    per-seed files, tables, the summary figure."""
    if not TD_SPECTRUM_CONFIG["enabled"] or not ADHDP_SYSTEMS:
        return []
    return [
        *td_spectrum_all(None),
        *(f"{STATS}/td_spectrum.{ext}" for ext in ("csv", "md")),
        *(f"{TABLES}/td_spectrum.{ext}" for ext in ("csv", "md")),
        *(f"{FIGURES}/td_spectrum_summary.{ext}" for ext in ("png", "pdf")),
    ]


def td_spectrum_figures(wildcards):
    """The TD spectrum figure of each representative ADHDP run."""
    if not TD_SPECTRUM_CONFIG["enabled"]:
        return []
    out = []
    for system in ADHDP_SYSTEMS:
        for outcome in representatives(system):
            where = {"system": system, "outcome": outcome}
            out += [
                f"{REP_FIGURES.format(**where)}/td_spectrum.{ext}"
                for ext in ("png", "pdf")
            ]
    return out
