"""The workflow config's cross-key checks (critic_landscape.settings.workflow_config), each
refusal by the key it names, on config.yaml with the schema's defaults filled in; and the grid
defaults that config.yaml and the schema state, held to the package's."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml
from helpers.bad_configs import BAD_CONFIGS
from helpers.workflow import plan_of

from critic_landscape.settings.grid_defaults import (
    DEFAULT_MARGIN,
    DEFAULT_RESOLUTION,
    DEFAULT_SHARED_EXTENT,
)
from critic_landscape.settings.workflow_config import ConfigKeyError, checked_config

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "workflow" / "schemas" / "config.schema.yaml"


def workflow_config(path: Path = ROOT / "config.yaml") -> dict:
    """A config as the workflow sees it: the file, validated, the schema's defaults filled in."""
    from snakemake.utils import validate

    config = yaml.safe_load(path.read_text())
    validate(config, str(SCHEMA))
    return config


@pytest.fixture(scope="module")
def default_config() -> dict:
    return workflow_config()


def test_the_default_and_the_small_configs_pass(default_config):
    settings, recordings, probes = checked_config(default_config)
    assert list(settings) == list(default_config["systems"]) == list(recordings)
    assert set(probes) <= set(settings)
    small = workflow_config(ROOT / "tests" / "data" / "config.small.yaml")
    assert list(checked_config(small)[0]) == list(small["systems"])
    assert checked_config(with_edit(default_config, "comparison", comparison()))


def with_edit(config: dict, path: str, value) -> dict:
    """A copy of ``config`` with ``value`` at the dotted ``path``."""
    out = copy.deepcopy(config)
    *parents, last = path.split(".")
    here = out
    for key in parents:
        here = here[key]
    here[last] = value
    return out


def comparison(runs=("cartpole",), projection="pca", episode="final") -> dict:
    """An enabled comparison section of ``runs`` (systems, converged outcome)."""
    runs = [{"system": system, "outcome": "converged"} for system in runs]
    return {"enabled": True, "runs": runs, "projection": projection, "episode": episode}


# (dotted key edited, its new value, the key named by the refusal, a piece of its reason)
REFUSALS = [
    ("landscape.margin", float("nan"), "landscape.margin", "nan is not a finite number"),
    ("indices.rho", float("inf"), "indices.rho", "inf is not a finite number"),
    ("systems.cartpole.episodes", 0, "systems.cartpole", "episodes"),
    ("systems.cartpole.lr_critic", float("nan"), "systems.cartpole.lr_critic", "finite"),
    ("probe.cartpole.rollouts", 0, "probe.cartpole", "rollouts"),
    ("tables.projection", "hessian", "tables.projection", "is not among projections"),
    ("tables.episode", 7, "tables.episode", "is not among snapshots"),
    ("pd.system", "nowhere", "pd.system", "'nowhere' is not among systems"),
    ("pd.system", "cartpole", "pd.system", "needs a spacecraft system"),
    ("comparison", comparison(runs=()), "comparison.runs", "is empty"),
    ("comparison", comparison(runs=("nowhere",)), "comparison.runs[0].system", "not among systems"),
    (
        "comparison",
        comparison(projection="hessian"),
        "comparison.projection",
        "not among projections",
    ),
    ("comparison", comparison(episode=7), "comparison.episode", "is not among snapshots"),
    ("diagnosis.batches", ["matched"], "diagnosis.batches", "must hold own"),
    ("comparable.enabled", False, "diagnosis.batches", "matched, probe not made"),
    (
        "diagnosis.settings_sweep.batch",
        "elsewhere",
        "diagnosis.settings_sweep.batch",
        "is not among",
    ),
    ("diagnosis.settings_sweep.grid", {"rho": []}, "diagnosis.settings_sweep.grid", "no values"),
    ("td_spectrum.pairs", [["cartpole", "cartpole"]], "td_spectrum.pairs[0]", "twice"),
    ("projections", {"random": {"seed": 0}}, "tables.projection", "is not among projections"),
]


@pytest.mark.parametrize("edit, value, key, reason", REFUSALS, ids=[r[2] for r in REFUSALS])
def test_each_refusal_names_its_key(default_config, edit, value, key, reason):
    config = with_edit(default_config, edit, value)
    with pytest.raises(ConfigKeyError) as refused:
        checked_config(config)
    assert refused.value.key == key
    assert reason in refused.value.reason
    assert str(refused.value) == f"{key}: {refused.value.reason}"


def test_comparable_off_needs_the_diagnosis_off_or_its_batches_own(default_config):
    """The diagnosis reads the comparable batches; with it off they need not exist."""
    off = with_edit(default_config, "comparable.enabled", False)
    assert checked_config(with_edit(off, "diagnosis.enabled", False))
    assert checked_config(with_edit(off, "diagnosis.batches", ["own"]))
    with pytest.raises(ConfigKeyError, match="matched, probe not made"):
        checked_config(off)


def test_paper_match_needs_an_adhdp_spacecraft_and_the_pca_final_landscape(default_config):
    config = with_edit(default_config, "paper_match.enabled", True)
    assert checked_config(config)
    cartpoles = {k: v for k, v in config["systems"].items() if v.get("model") == "cartpole"}
    no_spacecraft = with_edit(with_edit(config, "systems", cartpoles), "pd.system", None)
    with pytest.raises(ConfigKeyError, match="no ADHDP spacecraft system") as refused:
        checked_config(no_spacecraft)
    assert refused.value.key == "paper_match.enabled"
    no_final = with_edit(config, "snapshots", ["mid"])
    no_final = with_edit(no_final, "tables.episode", "mid")
    no_final = with_edit(no_final, "comparison.episode", "mid")
    with pytest.raises(ConfigKeyError, match="the final snapshot"):
        checked_config(no_final)


def test_config_and_schema_state_the_package_grid_defaults():
    """config.yaml and the workflow's schema write the grid defaults out; they are the
    package's (settings.grid_defaults, which the command line and the library read)."""
    config = yaml.safe_load((ROOT / "config.yaml").read_text())
    assert config["landscape"]["resolution"] == DEFAULT_RESOLUTION
    assert config["landscape"]["margin"] == DEFAULT_MARGIN
    assert config["evolution"]["resolution"] == DEFAULT_RESOLUTION
    assert config["framework"]["resolution"] == DEFAULT_RESOLUTION
    assert config["comparable"]["shared_extent"] == DEFAULT_SHARED_EXTENT
    schema = yaml.safe_load(SCHEMA.read_text())["properties"]
    landscape = schema["landscape"]["properties"]
    assert landscape["resolution"]["default"] == DEFAULT_RESOLUTION
    assert landscape["margin"]["default"] == DEFAULT_MARGIN
    assert schema["evolution"]["properties"]["resolution"]["default"] == DEFAULT_RESOLUTION
    assert schema["comparable"]["properties"]["shared_extent"]["default"] == DEFAULT_SHARED_EXTENT


@pytest.mark.parametrize("case", sorted(BAD_CONFIGS))
def test_bad_config_is_refused_by_the_schema_or_the_plan_with_its_words(case):
    """What the Snakefile runs on a config before any job, in process: the schema (Snakemake's
    ``validate``), then the plan's cross-key checks, whose refusal workflow/rules/common.smk
    words as ``config.yaml: {key}: {reason}``. tests/test_workflow_checks.py (slow) runs
    Snakemake on the same configs and checks that it stops before any job."""
    from snakemake.exceptions import WorkflowError

    config, messages = BAD_CONFIGS[case]
    with pytest.raises((WorkflowError, ConfigKeyError)) as refused:
        plan_of(copy.deepcopy(config))
    error = refused.value
    text = (
        f"config.yaml: {error.key}: {error.reason}"
        if isinstance(error, ConfigKeyError)
        else str(error)
    )
    for message in messages:
        assert message in text, f"{message!r} not in:\n{text[-3000:]}"
