"""Training settings: per-model defaults, presets, a JSON schema, and ``--set`` overrides.

A *system* in ``config.yaml`` is a named entry under ``systems:`` with a ``model`` (the
dynamics: ``cartpole`` or ``spacecraft``), an optional ``preset`` and any overrides, so that a
variant (``cartpole_siwang: {model: cartpole, preset: si_wang}``) is an edit of the config alone.
:func:`resolve_settings` merges model defaults, preset, config entry and ``--set`` pairs, in
that order, and validates the result before any work is done.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from critic_landscape import CriticLandscapeError
from critic_landscape.files.markdown import format_number, markdown_table
from critic_landscape.settings.checks import known_name, non_finite_numbers
from critic_landscape.settings.offpolicy import (
    OFFPOLICY,
    OFFPOLICY_DEFAULTS,
    OFFPOLICY_GAMMA,
    OFFPOLICY_PROPERTIES,
    validate_offpolicy,
)
from critic_landscape.settings.schema import ADHDP_PROPERTIES, MODELS

# Settings that only some critic update forms use (validate_settings refuses the others).
TARGET_SETTINGS = ("target_critic_tau", "target_critic_every")
TARGET_FORMS = ("si2001", "td0")

# The critic update form and its options, the same for both models (docs/training.md, "Critic
# update forms"): the residual reading, no target critic, no stabilizer.
UPDATE_DEFAULTS: dict[str, Any] = {
    "critic_update": "residual",
    "target_critic_tau": 0.0,
    "target_critic_every": 0,
    "critic_grad_clip": 0.0,
    "critic_weight_decay": 0.0,
    "actor_grad_clip": 0.0,
    "actor_weight_decay": 0.0,
}

# Defaults shared by both models. Every value is the paper's or a documented choice
# (docs/design.md); see docs/settings.md.
SHARED_DEFAULTS: dict[str, Any] = {
    "preset": "paper",
    "gamma": 0.95,
    "mid_episode": None,
    "snapshot_episodes": [],
    "record_every": 0,
    "activation": "bipolar",
    "init_range": 1.0,
    "lr_critic": 1.0e-2,
    "lr_actor": 1.0e-3,
    "critic_epochs": 30,
    "actor_epochs": 30,
    "critic_tolerance": 0.0,
    "actor_tolerance": 0.0,
    "lr_schedule": "constant",
    "lr_start": 0.3,
    "lr_decay": 0.05,
    "lr_decay_every": 5,
    "lr_floor": 0.005,
    "lr_floor_below": 0.01,
    "critic_lr_growth_every": 1,
    "critic_rescale_max": 0.0,
    **UPDATE_DEFAULTS,
    "reinit_on_stall": False,
    "stop_at_success": False,
    "weight_limit": 1.0e6,
}

# What each model sets over SHARED_DEFAULTS: its dynamics, its networks and its horizons.
MODEL_OVERRIDES: dict[str, dict[str, Any]] = {
    "cartpole": {
        "model": "cartpole",
        "episodes": 100,
        "max_steps": 6000,
        "dt": 0.02,
        "critic_hidden": 6,
        "actor_hidden": 4,
        "bias": False,
        "init": "uniform",
        "critic_lr_growth": 1.0,
        "critic_lr_cap": 1.0,
        "force": 10.0,
        "gravity": 9.8,
        "cart_mass": 1.0,
        "pole_mass": 0.1,
        "half_length": 0.5,
        "mu_cart": 5.0e-4,
        "mu_pole": 2.0e-6,
        "theta_limit_deg": 12.0,
        "x_limit": 2.4,
        "input_scale": [12.0 * math.pi / 180.0, 120.0 * math.pi / 180.0, 2.4, 1.5],
        "eval_horizon": 6000,
    },
    "spacecraft": {
        "model": "spacecraft",
        "episodes": 300,
        "max_steps": 10000,
        "dt": 0.01,
        "critic_hidden": 10,
        "actor_hidden": 10,
        "bias": True,
        "init": "torch_default",
        "critic_lr_growth": 1.01,
        "critic_lr_cap": 1.2,
        "inertia": [[1.0, 0.1, 0.1], [0.1, 0.1, 0.1], [0.1, 0.1, 0.9]],
        "initial_state": [0.08, -0.06, 0.05, 0.0, 0.0, 0.0],
        "torque_scale": 1.0,
        "theta_limit": 1.0,
        "omega_limit": 1.0,
        "state_weight": 0.01,
        "action_weight": 0.0,
        "failure_reward": None,
        "input_scale": [1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
        "kp": 1.0,
        "kd": 10.0,
        "eval_horizon": 10000,
    },
}


def model_defaults(model: str) -> dict[str, Any]:
    """The defaults of ``model``: SHARED_DEFAULTS with its MODEL_OVERRIDES over them, keys in
    the schema's order."""
    merged = {**SHARED_DEFAULTS, **MODEL_OVERRIDES[model]}
    return {key: merged[key] for key in ADHDP_PROPERTIES if key in merged}


MODEL_DEFAULTS: dict[str, dict[str, Any]] = {model: model_defaults(model) for model in MODELS}

# The settings only the ADHDP trainer reads: an off-policy system refuses them and drops them.
ADHDP_ONLY = (
    "critic_hidden", "actor_hidden", "bias", "activation", "init", "init_range", "lr_critic",
    "lr_actor", "critic_epochs", "actor_epochs", "critic_tolerance", "actor_tolerance",
    "lr_schedule", "lr_start", "lr_decay", "lr_decay_every", "lr_floor", "lr_floor_below",
    "critic_lr_growth", "critic_lr_growth_every", "critic_lr_cap", "critic_rescale_max",
    *UPDATE_DEFAULTS, "reinit_on_stall", "stop_at_success", "weight_limit", "record_every",
    "failure_reward",
)  # fmt: skip
# The network input divisors per model's state; the off-policy spacecraft scales its
# observation with observation_scale instead, so it refuses and drops input_scale.
INPUT_SCALE_LENGTH = {"cartpole": 4, "spacecraft": 6}

# Si & Wang (2001) reference settings for cart-pole (docs/design.md section 4).
PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "cartpole": {
        "paper": {},
        "si_wang": {
            "lr_schedule": "si_wang",
            "critic_epochs": 50,
            "actor_epochs": 100,
            "critic_tolerance": 0.05,
            "actor_tolerance": 0.005,
            "critic_rescale_max": 1.5,
            "critic_update": "si2001",
            "reinit_on_stall": True,
            "stop_at_success": True,
        },
    },
    "spacecraft": {"paper": {}},
}

SETTINGS_PROPERTIES: dict[str, dict[str, Any]] = {**ADHDP_PROPERTIES, **OFFPOLICY_PROPERTIES}

SETTINGS_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "critic-landscape training settings",
    "type": "object",
    "properties": SETTINGS_PROPERTIES,
    "required": ["model"],
    "additionalProperties": False,
}


def load_yaml(path: str | Path) -> dict:
    """Read a YAML mapping, with an error that names the file."""
    path = Path(path)
    try:
        with open(path) as fh:
            data = yaml.safe_load(fh)
    except FileNotFoundError:
        raise CriticLandscapeError(f"config file not found: {path}") from None
    except yaml.YAMLError as exc:
        raise CriticLandscapeError(f"config file {path} is not valid YAML: {exc}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise CriticLandscapeError(f"config file {path} must hold a mapping at top level")
    return data


def parse_set(pairs: Iterable[str]) -> dict[str, Any]:
    """Parse ``key=value`` pairs; values are read as YAML (``30``, ``1e-2``, ``true``, ``[1, 2]``)."""
    out: dict[str, Any] = {}
    for pair in pairs:
        if "=" not in pair:
            raise CriticLandscapeError(f"--set expects key=value, got {pair!r}")
        key, raw = pair.split("=", 1)
        key = key.strip()
        if key not in SETTINGS_PROPERTIES:
            raise CriticLandscapeError(
                f"unknown setting {key!r} in --set (known: {', '.join(sorted(SETTINGS_PROPERTIES))})"
            )
        try:
            out[key] = yaml.safe_load(raw)
        except yaml.YAMLError:
            raise CriticLandscapeError(f"--set {key}: cannot parse value {raw!r}") from None
    return _coerce(out)


def _coerce(settings: dict[str, Any]) -> dict[str, Any]:
    # YAML reads 1e-2 as a string; accept it where a number is expected.
    for key, value in settings.items():
        prop = SETTINGS_PROPERTIES.get(key, {})
        if prop.get("type") == "number" and isinstance(value, str):
            try:
                settings[key] = float(value)
            except ValueError:
                pass
    return settings


def validate_settings(settings: Mapping[str, Any], where: str = "settings") -> None:
    """Raise CriticLandscapeError naming the first offending key."""
    found = non_finite_numbers(dict(settings))
    if found:
        key, value = found[0]
        raise CriticLandscapeError(f"{where}: setting {key!r} is {value} (numbers must be finite)")
    validator = jsonschema.Draft202012Validator(SETTINGS_SCHEMA)
    errors = sorted(validator.iter_errors(dict(settings)), key=lambda e: list(e.path))
    if errors:
        err = errors[0]
        key = ".".join(str(p) for p in err.path) or "(top level)"
        if err.validator == "additionalProperties":
            extra = sorted(set(settings) - set(SETTINGS_PROPERTIES))
            raise CriticLandscapeError(f"{where}: unknown setting(s) {', '.join(map(repr, extra))}")
        raise CriticLandscapeError(f"{where}: setting {key!r}: {err.message}")
    if settings["mid_episode"] > settings["episodes"]:
        raise CriticLandscapeError(
            f"{where}: setting 'mid_episode' ({settings['mid_episode']}) exceeds 'episodes' ({settings['episodes']})"
        )
    for ep in settings.get("snapshot_episodes", []):
        if ep > settings["episodes"]:
            raise CriticLandscapeError(
                f"{where}: snapshot episode {ep} exceeds 'episodes' ({settings['episodes']})"
            )
    scale = settings.get("input_scale")
    if scale is not None and len(scale) != INPUT_SCALE_LENGTH[settings["model"]]:
        raise CriticLandscapeError(
            f"{where}: setting 'input_scale' has {len(scale)} values; model "
            f"{settings['model']!r} needs {INPUT_SCALE_LENGTH[settings['model']]} (one per state)"
        )
    if settings.get("algorithm", "adhdp") in OFFPOLICY:
        validate_offpolicy(settings, where)
        return
    if settings["critic_update"] not in TARGET_FORMS:
        for key in TARGET_SETTINGS:
            if settings[key]:
                raise CriticLandscapeError(
                    f"{where}: setting {key!r} is not used by critic_update "
                    f"{settings['critic_update']!r} (a target critic serves {' and '.join(TARGET_FORMS)})"
                )
    if settings["target_critic_tau"] and settings["target_critic_every"]:
        raise CriticLandscapeError(
            f"{where}: settings 'target_critic_tau' and 'target_critic_every' are exclusive "
            "(a soft or a hard target update, not both)"
        )
    if settings["preset"] not in PRESETS[settings["model"]]:
        raise CriticLandscapeError(
            f"{where}: preset {settings['preset']!r} does not exist for model {settings['model']!r}"
        )


def is_offpolicy(settings: Mapping[str, Any]) -> bool:
    """Whether resolved settings train an off-policy agent (sac, td3, ddpg) rather than ADHDP."""
    return settings.get("algorithm", "adhdp") in OFFPOLICY


def default_systems() -> dict[str, dict[str, Any]]:
    """The systems known without a config file: the paper's two."""
    return {"cartpole": {"model": "cartpole"}, "spacecraft": {"model": "spacecraft"}}


def resolve_settings(
    system: str,
    config: Mapping[str, Any] | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Full, validated settings of ``system``.

    config: the parsed ``config.yaml`` (its ``systems`` mapping is used) or None for the
    built-in systems. overrides: e.g. from :func:`parse_set`.
    """
    systems = dict(default_systems())
    if config and config.get("systems"):
        systems = dict(config["systems"])
    known_name(system, sorted(systems), "system")
    entry = dict(systems[system] or {})
    model = entry.get("model", system)
    known_name(model, MODELS, "model", f"system {system!r}")
    preset = (overrides or {}).get("preset", entry.get("preset", "paper"))
    if preset not in PRESETS[model]:
        raise CriticLandscapeError(
            f"system {system!r}: preset {preset!r} does not exist for model {model!r}"
        )
    settings = copy.deepcopy(MODEL_DEFAULTS[model])
    settings.update(copy.deepcopy(PRESETS[model][preset]))
    unknown = sorted(set(entry) - set(SETTINGS_PROPERTIES))
    if unknown:
        raise CriticLandscapeError(
            f"system {system!r}: unknown setting(s) {', '.join(map(repr, unknown))}"
        )
    algorithm = (overrides or {}).get("algorithm", entry.get("algorithm", "adhdp"))
    if algorithm in OFFPOLICY:
        given = sorted((set(entry) | set(overrides or {})) & set(ADHDP_ONLY))
        if given:
            raise CriticLandscapeError(
                f"system {system!r}: setting(s) {', '.join(map(repr, given))} are ADHDP's, "
                f"not used by algorithm {algorithm!r} (its settings: {', '.join(OFFPOLICY_DEFAULTS)})"
            )
        if model == "spacecraft" and "input_scale" in (set(entry) | set(overrides or {})):
            raise CriticLandscapeError(
                f"system {system!r}: setting 'input_scale' is the ADHDP spacecraft's; "
                f"algorithm {algorithm!r} scales its observation with 'observation_scale'"
            )
        dropped = set(ADHDP_ONLY) | ({"input_scale"} if model == "spacecraft" else set())
        settings = {k: v for k, v in settings.items() if k not in dropped}
        settings.update(copy.deepcopy(OFFPOLICY_DEFAULTS))
        settings["gamma"] = OFFPOLICY_GAMMA
    elif algorithm == "adhdp":
        given = sorted((set(entry) | set(overrides or {})) & set(OFFPOLICY_DEFAULTS))
        if given:
            raise CriticLandscapeError(
                f"system {system!r}: setting(s) {', '.join(map(repr, given))} are for the "
                f"off-policy algorithms ({', '.join(OFFPOLICY)}), not adhdp"
            )
    settings.update(entry)
    settings.update(overrides or {})
    settings["model"] = model
    settings["preset"] = preset
    settings = _coerce(settings)
    if settings.get("mid_episode") is None and isinstance(settings.get("episodes"), int):
        settings["mid_episode"] = max(1, settings["episodes"] // 2)
    validate_settings(settings, where=f"system {system!r}")
    return settings


def settings_json(settings: Mapping[str, Any]) -> str:
    """Canonical JSON string of settings (stored as a NetCDF attribute)."""
    return json.dumps(settings, sort_keys=True)


def settings_markdown() -> str:
    """The settings reference (docs/settings.md): key, cart-pole and spacecraft defaults, meaning."""

    def fmt(v: Any) -> str:
        # a setting as config.yaml spells it: null, true, [a, b], numbers to 6 digits
        if isinstance(v, bool):
            return str(v).lower()
        if isinstance(v, list):
            return "[" + ", ".join(fmt(x) for x in v) + "]"
        return format_number(v, ".6g", missing="null")

    rows = []
    for key, prop in SETTINGS_PROPERTIES.items():
        cp = MODEL_DEFAULTS["cartpole"].get(key, "-")
        sc = MODEL_DEFAULTS["spacecraft"].get(key, "-")
        if key == "algorithm":
            cp = sc = "adhdp"
            off: Any = "sac"
        elif key in ADHDP_ONLY:
            off = "-"
        elif key == "gamma":
            off = OFFPOLICY_GAMMA
        else:
            off = OFFPOLICY_DEFAULTS.get(key, "as the model")
        rows.append([f"`{key}`", fmt(cp), fmt(sc), fmt(off), prop["description"]])
    lines = [
        "# Training settings",
        "",
        "Generated from `critic_landscape.settings.adhdp` (`python -m critic_landscape.settings.adhdp > docs/settings.md`).",
        "A system entry in `config.yaml` or `--set key=value` may override any of these.",
        "",
        "The off-policy column is the default of a system with `algorithm: sac` (td3, ddpg);"
        " `-` marks a key it refuses (ADHDP's) or does not have.",
        "",
        *markdown_table(["key", "cart-pole", "spacecraft", "off-policy", "meaning"], rows),
    ]
    lines += ["", "Presets (applied over the model defaults):", ""]
    for model, presets in PRESETS.items():
        for name, values in presets.items():
            body = ", ".join(f"`{k}` = {fmt(v)}" for k, v in values.items()) or "(the defaults)"
            lines.append(f"- {model} `{name}`: {body}")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(settings_markdown(), end="")
