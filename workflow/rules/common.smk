# Glue between the rules and the plan of the config (critic_landscape.settings.plan: its derived
# settings, file lists and job counts; the path patterns are critic_landscape.files.layout's).
# Everything here runs when the workflow is parsed, so a bad config stops Snakemake before any
# job is planned, with a message naming the offending key.

import json
import re
from collections.abc import Mapping

from snakemake.exceptions import WorkflowError

from critic_landscape.analysis.representatives import OUTCOMES
from critic_landscape.files import layout
from critic_landscape.settings.plan import Plan, recording_episodes
from critic_landscape.settings.workflow_config import ConfigKeyError, canonical

# the cross-key checks (critic_landscape.settings.workflow_config); the schema checked each key
try:
    PLAN = Plan.from_config(config)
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


def alternatives(values):
    """A wildcard regex matching exactly one of ``values``."""
    return "|".join(re.escape(str(v)) for v in values)


def only(systems):
    """A system wildcard regex matching ``systems`` (and nothing if there are none)."""
    return alternatives(systems) if systems else "(?!x)x"


# per-rule constraints of the steps that only one kind of system has
ADHDP_SYSTEM = only(PLAN.adhdp_systems)
OFFPOLICY_SYSTEM = only(PLAN.offpolicy_systems)


wildcard_constraints:
    system=alternatives(PLAN.systems),
    seed=r"\d+",
    projection=alternatives(PLAN.projections),
    episode=alternatives(PLAN.episodes),
    outcome=alternatives(OUTCOMES),
    recording=r"episode\d+",
    shape=r"[A-Za-z0-9_.-]+",


# --- input functions of the wildcards ------------------------------------------------------------


def system_kernel(wildcards):
    return PLAN.system_kernel(wildcards.system)


def system_evaluations(wildcards):
    return PLAN.evaluations(wildcards.system)


def snapshot_records(wildcards):
    return PLAN.snapshot_records(wildcards.system, wildcards.seed, wildcards.episode)


def framework_records(wildcards):
    return PLAN.framework_records(wildcards.system, wildcards.seed)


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


class Chosen(Mapping):
    """system -> outcome -> seed of every system, each read when it is looked up (so that an
    input function asks only for the checkpoints of the systems it needs)."""

    def __getitem__(self, system):
        return representatives(system)

    def __iter__(self):
        return iter(PLAN.systems)

    def __len__(self):
        return len(PLAN.systems)


CHOSEN = Chosen()


def representative_seed(wildcards):
    seeds = representatives(wildcards.system)
    if wildcards.outcome not in seeds:
        raise WorkflowError(
            f"{wildcards.system} has no {wildcards.outcome} run, so no figure of one "
            f"(its outcomes: {', '.join(seeds)}); `snakemake all` asks only for those"
        )
    return seeds[wildcards.outcome]


def representative(pattern):
    """Input function: ``pattern`` of the wildcards' representative run."""
    return lambda wc: pattern.format(**dict(wc.items()), seed=representative_seed(wc))


def representative_records(wildcards):
    return PLAN.evolution_records(wildcards.system, representative_seed(wildcards))


def representative_framework(kind):
    """Input function: the framework files of ``kind`` of the wildcards' representative run."""
    return lambda wc: PLAN.framework_files(kind, wc.system, representative_seed(wc))


def chosen(targets, *args):
    """Input function: the plan's ``targets`` method given ``args`` and the chosen runs."""
    return lambda wildcards: targets(*args, CHOSEN)


def after_choice(files):
    """Input: ``files`` (a list, or a function of the wildcards) of per-run files. In sweep mode
    asked for after every system's representative choice, when Snakemake can tell which runs'
    files rule bundle makes (workflow/rules/bundle.smk); as given otherwise."""
    if not PLAN.sweep_bundle:
        return files

    def after(wildcards):
        for system in PLAN.systems:
            CHOSEN[system]  # the checkpoint: planned after it
        return files(wildcards) if callable(files) else files

    return after


# --- sweep mode (workflow/rules/bundle.smk) -------------------------------------------------------

# never made: asked for by the bundle of a representative run, so that its fine rules make it
FINE_RULES = "results/representative/{system}.json: seed {seed} is a representative run"


def fine_only(inputs):
    """Input function ``inputs`` of a fine per-run rule; in sweep mode none for a run that is
    not a representative: Snakemake builds the fine rule's job for every per-run file before
    the rule order picks the bundle, and keeps it (a truth job's N - 1 pool runs, at 1,000 seeds
    4,000 such jobs, took more than 4 GB)."""
    if not PLAN.sweep_bundle:
        return inputs
    return lambda wc: (inputs(wc) if int(wc.seed) in CHOSEN[wc.system].values() else [])


def bundle_inputs(wildcards):
    """The bundle's inputs; for a representative run, one that no rule makes."""
    if int(wildcards.seed) in CHOSEN[wildcards.system].values():
        return [FINE_RULES.format(**dict(wildcards.items()))]
    return PLAN.bundle_inputs(wildcards.system, wildcards.seed)
