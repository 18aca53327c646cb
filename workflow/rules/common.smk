# Helpers shared by the rules: checked settings, wildcard values, file names, input functions.
# Everything here runs when the workflow is parsed, so a bad config stops Snakemake before any
# job is planned, with a message naming the offending key.

import json
import math
import re

from snakemake.exceptions import WorkflowError

from critic_landscape import CriticLandscapeError
from critic_landscape.config import resolve_settings


def canonical(value):
    """A copy of a JSON-like value with sorted keys, so that Snakemake's params record is stable."""
    return json.loads(json.dumps(value, sort_keys=True))


def config_error(key, message):
    """A WorkflowError naming the config key at fault."""
    return WorkflowError(f"config.yaml: {key}: {message}")


def non_finite_numbers(value, key=""):
    """(key, value) of every NaN or infinite number in a JSON-like value, keys dotted."""
    if isinstance(value, float) and not math.isfinite(value):
        return [(key, value)]
    if isinstance(value, dict):
        items = ((f"{key}.{k}" if key else str(k), v) for k, v in value.items())
    elif isinstance(value, list):
        items = ((f"{key}[{i}]", v) for i, v in enumerate(value))
    else:
        return []
    return [found for k, v in items for found in non_finite_numbers(v, k)]


def check_finite(config):
    """Refuse NaN and infinities anywhere in the config.

    YAML reads .nan and .inf as floats, and JSON schema bounds such as minimum: 0 let NaN
    through (every comparison with NaN is false) and inf too; a NaN margin or duration would
    only fail deep inside a job, or not at all.
    """
    found = non_finite_numbers(config)
    if found:
        key, value = found[0]
        also = ", ".join(k for k, _ in found[1:])
        others = f" (also {also})" if also else ""
        raise config_error(key, f"{value} is not a finite number{others}")


def checked_settings(config):
    """Full training settings of every system, validated by resolve_settings.

    Integer snapshots are added to every system's snapshot_episodes, so that the episodes they
    name are recorded during training; with the evolution enabled, evolution.every becomes the
    record_every of every system that does not set its own.
    """
    extra = sorted(e for e in config["snapshots"] if isinstance(e, int))
    evolution = config["evolution"]
    settings = {}
    for name, entry in config["systems"].items():
        entry = dict(entry)
        if extra:
            entry["snapshot_episodes"] = sorted(
                set(entry.get("snapshot_episodes", [])) | set(extra)
            )
        if evolution["enabled"]:
            entry.setdefault("record_every", evolution["every"])
        try:
            settings[name] = canonical(
                resolve_settings(name, {"systems": {name: entry}})
            )
        except CriticLandscapeError as exc:
            raise config_error(f"systems.{name}", exc) from None
    return settings


def check_cross_references(config, settings):
    """Keys that refer to other keys: tables.*, pd.system."""
    tables = config["tables"]
    if tables["projection"] not in config["projections"]:
        raise config_error(
            "tables.projection",
            f"{tables['projection']!r} is not among projections "
            f"({', '.join(config['projections'])})",
        )
    if tables["episode"] not in config["snapshots"]:
        raise config_error(
            "tables.episode",
            f"{tables['episode']!r} is not among snapshots "
            f"({', '.join(map(str, config['snapshots']))})",
        )
    pd_system = config["pd"]["system"]
    if pd_system is not None:
        if pd_system not in settings:
            raise config_error(
                "pd.system",
                f"{pd_system!r} is not among systems ({', '.join(settings)}); "
                "name a spacecraft system or set it to null",
            )
        if settings[pd_system]["model"] != "spacecraft":
            raise config_error(
                "pd.system",
                f"{pd_system!r} has model {settings[pd_system]['model']!r}; "
                "the PD baseline needs a spacecraft system",
            )


check_finite(config)
SETTINGS = checked_settings(config)
check_cross_references(config, SETTINGS)
SYSTEMS = list(config["systems"])
SEEDS = list(config["seeds"])
PROJECTIONS = list(config["projections"])
EPISODES = [str(e) for e in config["snapshots"]]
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


wildcard_constraints:
    system=alternatives(SYSTEMS),
    seed=r"\d+",
    projection=alternatives(PROJECTIONS),
    episode=alternatives(EPISODES),


RUN = "results/runs/{system}/seed{seed}.nc"
EVALUATION = "results/evaluation/{system}/seed{seed}.json"
LANDSCAPE = "results/landscapes/{system}/seed{seed}/{projection}/{episode}.nc"
INDICES = "results/indices/{system}/seed{seed}/{projection}/{episode}.json"
REPRESENTATIVE = "results/representative/{system}.json"
PD_RUN = "results/runs/pd.nc"
EVOLUTION = "results/evolution/{system}.nc"
CURVATURE = "results/curvature/{system}/seed{seed}.json"
FIGURES = "results/figures"
TABLES = "results/tables"
STATS = "results/stats"
AUROC_FIGURE = f"{FIGURES}/auroc_{{system}}.{{ext}}"
# one page for every surface, so that plotly.js (5 MB) is embedded once, in it and in the report
INTERACTIVE = f"{FIGURES}/interactive_surfaces.html"
SURFACES = [
    {"system": system, "projection": projection, "episode": episode}
    for system in SYSTEMS
    for projection in PROJECTIONS
    for episode in EPISODES
]
RUN_FIGURES = (
    "final_states",
    "final_actions",
    "episode_lengths",
    "critic_loss",
    "dJ_du",
)


def system_runs(wildcards):
    """Run files of every seed of the wildcard's system."""
    return expand(RUN, system=wildcards.system, seed=SEEDS)


def system_evaluations(wildcards):
    """Evaluation records of every seed of the wildcard's system."""
    return expand(EVALUATION, system=wildcards.system, seed=SEEDS)


def seed_landscapes(wildcards):
    """Landscapes of every seed for the wildcard's system, projection and episode."""
    return expand(
        LANDSCAPE,
        system=wildcards.system,
        seed=SEEDS,
        projection=wildcards.projection,
        episode=wildcards.episode,
    )


def system_curvatures(wildcards):
    """Curvature reports of every seed of the wildcard's system."""
    return expand(CURVATURE, system=wildcards.system, seed=SEEDS)


def projection_entry(wildcards):
    """Only this projection's settings, so that editing another one reruns nothing here."""
    return canonical(config["projections"][wildcards.projection])


def all_evaluations():
    return expand(EVALUATION, system=SYSTEMS, seed=SEEDS)


def all_indices():
    return expand(
        INDICES, system=SYSTEMS, seed=SEEDS, projection=PROJECTIONS, episode=EPISODES
    )


def run_figure_files(ext):
    return expand(
        f"{FIGURES}/{{system}}/{{name}}.{ext}", system=SYSTEMS, name=RUN_FIGURES
    )


def landscape_figure_files(ext):
    return expand(
        f"{FIGURES}/{{system}}/{{projection}}/{{episode}}_{{kind}}.{ext}",
        system=SYSTEMS,
        projection=PROJECTIONS,
        episode=EPISODES,
        kind=["surface", "contour"],
    )


def pd_figure_files(ext):
    if PD_SYSTEM is None:
        return []
    return expand(f"{FIGURES}/pd/{{name}}.{ext}", name=["states", "actions"])


def evolution_files():
    if not config["evolution"]["enabled"]:
        return []
    return [
        *expand(EVOLUTION, system=SYSTEMS),
        *expand(f"{FIGURES}/{{system}}/evolution.gif", system=SYSTEMS),
    ]


def curvature_files():
    if not config["curvature"]["enabled"]:
        return []
    return [f"{TABLES}/curvature.csv"]


def interactive_files():
    if not config["interactive"]["enabled"]:
        return []
    return [INTERACTIVE]


def every_seed_landscape(wildcards):
    """Landscapes of every seed of every surface in SURFACES, seeds innermost."""
    return [
        LANDSCAPE.format(
            system=surface["system"],
            seed=seed,
            projection=surface["projection"],
            episode=surface["episode"],
        )
        for surface in SURFACES
        for seed in SEEDS
    ]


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
    """Everything `snakemake all` makes."""
    return [
        *table_files(),
        *stats_files(),
        *run_figure_files("png"),
        *run_figure_files("pdf"),
        *landscape_figure_files("png"),
        *landscape_figure_files("pdf"),
        *pd_figure_files("png"),
        *pd_figure_files("pdf"),
        *evolution_files(),
        *curvature_files(),
        *interactive_files(),
    ]
