"""Settings resolution and validation; NetCDF writing and checked reading."""

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from critic_landscape import CriticLandscapeError
from critic_landscape.files.io import open_checked, write_json, write_netcdf
from critic_landscape.settings.adhdp import MODEL_DEFAULTS, load_yaml, parse_set, resolve_settings


def test_defaults_follow_the_paper():
    cp = resolve_settings("cartpole")
    assert (
        cp["episodes"],
        cp["lr_critic"],
        cp["lr_actor"],
        cp["critic_hidden"],
        cp["actor_hidden"],
    ) == (100, 1e-2, 1e-3, 6, 4)
    assert (
        cp["gravity"] == 9.8
        and cp["dt"] == 0.02
        and cp["gamma"] == 0.95
        and cp["mid_episode"] == 50
        and resolve_settings("cartpole", overrides={"episodes": 9})["mid_episode"] == 4
    )
    sc = resolve_settings("spacecraft")
    assert (sc["episodes"], sc["critic_epochs"], sc["actor_epochs"], sc["mid_episode"]) == (
        300,
        30,
        30,
        150,
    )
    assert sc["inertia"] == [[1.0, 0.1, 0.1], [0.1, 0.1, 0.1], [0.1, 0.1, 0.9]]
    assert sc["critic_lr_growth"] == 1.01 and sc["critic_lr_cap"] == 1.2


def test_update_forms_default_and_literal_reading():
    """The paper's systems train with the residual reading; Si & Wang's preset and the
    *_literal systems of config.yaml keep the appendix's update taken literally."""
    assert resolve_settings("cartpole")["critic_update"] == "residual"
    assert resolve_settings("spacecraft")["critic_update"] == "residual"
    sw = resolve_settings("cartpole", overrides={"preset": "si_wang"})
    assert sw["critic_update"] == "si2001"
    config = load_yaml(Path(__file__).resolve().parents[1] / "config.yaml")
    for name in ("cartpole_literal", "spacecraft_literal"):
        assert resolve_settings(name, config)["critic_update"] == "si2001"
    for key in ("target_critic_tau", "target_critic_every", "critic_grad_clip"):
        assert resolve_settings("spacecraft")[key] == 0


def test_variant_from_config_and_preset():
    config = {"systems": {"cp_sw": {"model": "cartpole", "preset": "si_wang", "episodes": 20}}}
    st = resolve_settings("cp_sw", config)
    assert st["model"] == "cartpole" and st["lr_schedule"] == "si_wang" and st["episodes"] == 20
    assert st["critic_rescale_max"] == 1.5 and st["stop_at_success"] is True


def test_set_values_are_typed():
    assert parse_set(["episodes=5", "lr_critic=1e-3", "bias=true", "snapshot_episodes=[2, 3]"]) == {
        "episodes": 5,
        "lr_critic": 1e-3,
        "bias": True,
        "snapshot_episodes": [2, 3],
    }


@pytest.mark.parametrize(
    ("system", "config", "overrides", "match"),
    [
        ("pendulum", None, {}, "unknown system 'pendulum'"),
        ("x", {"systems": {"x": {"model": "rocket"}}}, {}, "unknown model 'rocket'"),
        ("cartpole", None, {"episodes": 0}, "'episodes'"),
        ("cartpole", None, {"max_steps": -3}, "'max_steps'"),
        ("cartpole", None, {"episodes": "many"}, "'episodes'"),
        ("cartpole", None, {"lr_critic": "fast"}, "'lr_critic'"),
        ("cartpole", None, {"mid_episode": 500}, "'mid_episode'"),
        ("spacecraft", None, {"preset": "si_wang"}, "preset 'si_wang'"),
        ("x", {"systems": {"x": {"model": "cartpole", "episodez": 3}}}, {}, "'episodez'"),
        # non-finite numbers, from a config entry or an override (YAML reads .nan and .inf)
        (
            "x",
            {"systems": {"x": {"model": "cartpole", "lr_actor": float("nan")}}},
            {},
            "'lr_actor' is nan",
        ),
        ("cartpole", None, {"weight_limit": float("inf")}, "'weight_limit' is inf"),
        ("cartpole", None, {"input_scale": [1.0, 1.0, float("-inf"), 1.0]}, r"'input_scale\[2\]'"),
        # update forms and their options
        ("cartpole", None, {"critic_update": "sarsa"}, "'critic_update'"),
        (
            "cartpole",
            None,
            {"critic_update": "td0", "target_critic_tau": 1.5},
            "'target_critic_tau'",
        ),
        (
            "cartpole",
            None,
            {"critic_update": "td0", "target_critic_tau": -0.1},
            "'target_critic_tau'",
        ),
        (
            "cartpole",
            None,
            {"critic_update": "td0", "target_critic_every": -2},
            "'target_critic_every'",
        ),
        ("cartpole", None, {"critic_grad_clip": -1.0}, "'critic_grad_clip'"),
        ("cartpole", None, {"actor_grad_clip": -1.0}, "'actor_grad_clip'"),
        ("cartpole", None, {"critic_weight_decay": -1e-3}, "'critic_weight_decay'"),
        ("cartpole", None, {"actor_weight_decay": -1e-3}, "'actor_weight_decay'"),
        # a target critic does nothing for the residual form, whose J(t-1) is the live critic's
        (
            "spacecraft",
            None,
            {"target_critic_tau": 0.01},
            "'target_critic_tau' is not used by critic_update 'residual'",
        ),
        ("spacecraft", None, {"target_critic_every": 100}, "'target_critic_every' is not used by"),
        (
            "spacecraft",
            None,
            {"critic_update": "td0", "target_critic_tau": 0.01, "target_critic_every": 10},
            "exclusive",
        ),
        # the spacecraft's failure signal and input scaling (one divisor per state)
        (
            "spacecraft",
            None,
            {"input_scale": [0.1] * 4},
            "has 4 values; model 'spacecraft' needs 6",
        ),
        ("cartpole", None, {"input_scale": [0.1] * 6}, "has 6 values; model 'cartpole' needs 4"),
        ("spacecraft", None, {"input_scale": [0.1] * 5 + [0.0]}, r"'input_scale\.5'"),
        ("spacecraft", None, {"failure_reward": float("nan")}, "'failure_reward' is nan"),
        ("spacecraft", None, {"failure_reward": "high"}, "'failure_reward'"),
        (
            "x",
            {"systems": {"x": {"model": "spacecraft", "algorithm": "sac", "input_scale": [1] * 6}}},
            {},
            "'input_scale' is the ADHDP spacecraft's",
        ),
        (
            "x",
            {"systems": {"x": {"model": "spacecraft", "algorithm": "sac", "failure_reward": 1.0}}},
            {},
            "are ADHDP's",
        ),
    ],
)
def test_bad_settings_are_named(system, config, overrides, match):
    with pytest.raises(CriticLandscapeError, match=match):
        resolve_settings(system, config, overrides)


def test_unknown_set_key_is_named():
    with pytest.raises(CriticLandscapeError, match="unknown setting 'epochs'"):
        parse_set(["epochs=3"])
    with pytest.raises(CriticLandscapeError, match="key=value"):
        parse_set(["episodes"])


def test_every_default_key_is_in_the_schema():
    for defaults in MODEL_DEFAULTS.values():
        resolve_settings(defaults["model"])  # validates against additionalProperties: false


RESOLVED = Path(__file__).parent / "data" / "resolved_settings.json"


def test_resolved_settings_of_every_model_preset_and_algorithm_are_unchanged():
    """tests/data/resolved_settings.json holds the resolved settings of every model x preset x
    algorithm as the one-table-per-model defaults gave them, before the shared defaults table
    and the per-model overrides: the split changed no value."""
    expected = json.loads(RESOLVED.read_text())
    assert len(expected) == 9
    for name, settings in expected.items():
        model, preset, algorithm = name.split("/")
        entry = {"model": model, "preset": preset}
        if algorithm != "adhdp":
            entry["algorithm"] = algorithm
        resolved = resolve_settings("x", {"systems": {"x": entry}})
        assert json.loads(json.dumps(resolved)) == settings, name


def test_the_shared_defaults_are_the_models_common_values():
    """SHARED_DEFAULTS holds what both models share, MODEL_OVERRIDES only what differs."""
    from critic_landscape.settings.adhdp import MODEL_OVERRIDES, SHARED_DEFAULTS

    cartpole, spacecraft = MODEL_OVERRIDES["cartpole"], MODEL_OVERRIDES["spacecraft"]
    assert not set(SHARED_DEFAULTS) & (set(cartpole) | set(spacecraft))
    same = [k for k in set(cartpole) & set(spacecraft) if cartpole[k] == spacecraft[k]]
    assert not same, same


def test_netcdf_roundtrip_attrs_and_kind(tmp_path):
    ds = xr.Dataset(
        {"a": (("x",), np.arange(3.0), {"units": "m"})}, attrs={"config": {"k": 1}, "flag": True}
    )
    path = write_netcdf(ds, tmp_path / "f.nc", kind="thing", title="test")
    back = open_checked(path, kind="thing", required=["a"])
    assert back.attrs["Conventions"] == "CF-1.8" and json.loads(back.attrs["config"]) == {"k": 1}
    assert back.attrs["flag"] == 1 and back["a"].attrs["units"] == "m"
    assert list(tmp_path.iterdir()) == [path]  # no temporary left behind
    assert (path.stat().st_mode & 0o777) != 0o600


def test_open_checked_names_the_problem(tmp_path):
    with pytest.raises(CriticLandscapeError, match="not found"):
        open_checked(tmp_path / "missing.nc")
    bad = tmp_path / "corrupt.nc"
    bad.write_bytes(b"CDF\x01 this is not really netcdf")
    with pytest.raises(CriticLandscapeError, match="not a readable NetCDF"):
        open_checked(bad)
    foreign = tmp_path / "foreign.nc"
    xr.Dataset({"a": ("x", [1.0])}).to_netcdf(foreign)
    with pytest.raises(CriticLandscapeError, match="not a critic-landscape run file"):
        open_checked(foreign, kind="run")
    other = write_netcdf(xr.Dataset({"a": ("x", [1.0])}), tmp_path / "o.nc", kind="pd", title="t")
    with pytest.raises(CriticLandscapeError, match="it is a pd file"):
        open_checked(other, kind="run")
    with pytest.raises(CriticLandscapeError, match="lacks required variable"):
        open_checked(other, kind="pd", required=["critic_weights"])


def test_write_json_is_atomic(tmp_path):
    path = write_json({"b": 1.5}, tmp_path / "sub" / "x.json")
    assert json.loads(path.read_text()) == {"b": 1.5}
    assert [p.name for p in path.parent.iterdir()] == ["x.json"]


def test_settings_reference_is_current():
    from pathlib import Path

    from critic_landscape.settings.adhdp import settings_markdown

    doc = Path(__file__).resolve().parents[1] / "docs" / "settings.md"
    assert doc.read_text() == settings_markdown(), (
        "regenerate: python -m critic_landscape.settings.adhdp > docs/settings.md"
    )


def test_heldout_sac_config_is_the_final_offpolicy_setting_on_unsearched_seeds():
    """config/offpolicy_heldout.yaml repeats spacecraft_sac of config/offpolicy.yaml unchanged,
    on seeds that took no part in the settings search (0 and 1 did)."""
    root = Path(__file__).resolve().parents[1] / "config"
    held = yaml.safe_load((root / "offpolicy_heldout.yaml").read_text())
    off = yaml.safe_load((root / "offpolicy.yaml").read_text())
    assert held["systems"] == {"spacecraft_sac": off["systems"]["spacecraft_sac"]}
    assert len(held["seeds"]) >= 3 and not {0, 1} & set(held["seeds"])
