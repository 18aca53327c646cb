"""The settings of off-policy systems (``algorithm: sac``, ``td3``, ``ddpg``; docs/offpolicy.md):
their keys, defaults and cross-key checks, merged into critic_landscape.settings.adhdp's schema."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from critic_landscape import CriticLandscapeError
from critic_landscape.settings.schema import (
    NON_NEGATIVE,
    NON_NEGATIVE_INTEGER,
    POSITIVE,
    POSITIVE_INTEGER,
)

# Training algorithms: the paper's online ADHDP (the default), or an off-policy agent of
# stable-baselines3 on the system's gymnasium environment (docs/offpolicy.md).
ALGORITHMS = ("adhdp", "sac", "td3", "ddpg")
OFFPOLICY = ("sac", "td3", "ddpg")
# The settings of an off-policy system, with their defaults; an ADHDP system has none of them,
# so that adding them changed no ADHDP job's settings.
# An off-policy system's discount (stable-baselines3's default), per control period.
OFFPOLICY_GAMMA = 0.99
OFFPOLICY_DEFAULTS: dict[str, Any] = {
    "control_period": None,
    "reward_scale": 1.0,
    "failure_penalty": 1.0,
    "initial_state_noise": 0.0,
    "reward": "quadratic",
    "observation_scale": 1.0,
    "net_arch": [256, 256],
    "actor_bias": True,
    "learning_rate": 3.0e-4,
    "learning_rate_schedule": "constant",
    "buffer_size": 1000000,
    "batch_size": 256,
    "learning_starts": 100,
    "tau": 0.005,
    "train_freq": 1,
    "gradient_steps": 1,
    "ent_coef": "auto",
    "replay_batch": 4096,
}

OFFPOLICY_PROPERTIES: dict[str, dict[str, Any]] = {
    "algorithm": {
        "enum": list(ALGORITHMS),
        "description": "Training algorithm: adhdp (the paper's, the default) or an off-policy agent of stable-baselines3 (sac, td3, ddpg) on the system's gymnasium environment; the keys below are theirs (docs/offpolicy.md).",
    },
    "control_period": {
        "type": ["number", "null"],
        "exclusiveMinimum": 0,
        "description": "off-policy: seconds an action is held, a whole number of dt steps (null: dt).",
    },
    "reward_scale": {
        **POSITIVE,
        "description": "off-policy: reward = -reward_scale x stage cost (spacecraft).",
    },
    "failure_penalty": {
        **NON_NEGATIVE,
        "description": "off-policy: reward -failure_penalty at a failure (state limit) step, which ends the episode.",
    },
    "initial_state_noise": {
        **NON_NEGATIVE,
        "description": "off-policy: training episodes start at the initial state plus U(-this, this) per state (the evaluation starts at the initial state).",
    },
    "reward": {
        "enum": ["quadratic", "absolute", "log"],
        "description": "off-policy spacecraft: the stage cost x'Px + u'Qu (quadratic), its 1-norm analogue state_weight |x|_1 + action_weight |u|_1 (absolute), or state_weight sum_i log(1 + |x_i| / 0.01) + action_weight |u|_1 (log, steepest within the 0.01 rad tolerance), times reward_scale.",
    },
    "observation_scale": {
        **POSITIVE,
        "description": "off-policy spacecraft: the observation is the state divided by this (rad, rad/s).",
    },
    "net_arch": {
        "type": "array",
        "items": POSITIVE_INTEGER,
        "minItems": 1,
        "description": "off-policy: hidden layer widths of the actor and of each Q head.",
    },
    "actor_bias": {
        "type": "boolean",
        "description": "off-policy: false removes the biases of the actor's mean path (its hidden layers and its action head, held at 0), so that the deterministic policy's action at the target (observation 0) is exactly 0 and its rest point cannot sit at an offset from the target (docs/offpolicy.md).",
    },
    "learning_rate": {**POSITIVE, "description": "off-policy: Adam learning rate."},
    "learning_rate_schedule": {
        "enum": ["constant", "linear"],
        "description": "off-policy: constant learning rate, or linear from learning_rate at the start to 0 at the last planned step (episodes x steps per episode), so that the final policy is the settled end of training.",
    },
    "buffer_size": {
        **POSITIVE_INTEGER,
        "description": "off-policy: replay buffer capacity [transitions].",
    },
    "batch_size": {
        **POSITIVE_INTEGER,
        "description": "off-policy: minibatch size of each gradient step.",
    },
    "learning_starts": {
        **NON_NEGATIVE_INTEGER,
        "description": "off-policy: random-action steps before learning.",
    },
    "tau": {
        "type": "number",
        "exclusiveMinimum": 0,
        "maximum": 1,
        "description": "off-policy: soft target update coefficient.",
    },
    "train_freq": {
        **POSITIVE_INTEGER,
        "description": "off-policy: environment steps between training calls.",
    },
    "gradient_steps": {
        **POSITIVE_INTEGER,
        "description": "off-policy: gradient steps per training call.",
    },
    "ent_coef": {
        "anyOf": [{"const": "auto"}, POSITIVE],
        "description": "SAC: entropy coefficient alpha, or auto (learned towards entropy -action_dim).",
    },
    "replay_batch": {
        **POSITIVE_INTEGER,
        "description": "off-policy: samples of each snapshot's fixed replay batch (the landscapes' reference batch).",
    },
}


def control_steps(settings: Mapping[str, Any]) -> tuple[int, int]:
    """(dt steps per action, actions per episode) of ``control_period`` (None: dt) and an
    episode of ``max_steps`` dt steps; a period off the dt grid or longer than an episode is
    refused."""
    dt = float(settings["dt"])
    period = settings.get("control_period") or dt
    k = int(round(period / dt))
    if k < 1 or abs(k * dt - period) > 1e-9 * period:
        raise CriticLandscapeError(
            f"setting 'control_period' ({period} s) is not a whole number of dt = {dt} s steps"
        )
    if k > int(settings["max_steps"]):
        raise CriticLandscapeError(
            f"setting 'control_period' ({period} s) is longer than an episode (max_steps x dt)"
        )
    return k, int(settings["max_steps"]) // k


def validate_offpolicy(settings: Mapping[str, Any], where: str) -> None:
    """The cross-key checks of an off-policy system's settings."""
    if settings["preset"] != "paper":
        raise CriticLandscapeError(
            f"{where}: preset {settings['preset']!r} holds ADHDP settings; algorithm "
            f"{settings['algorithm']!r} takes the paper preset"
        )
    try:
        control_steps(settings)
    except CriticLandscapeError as exc:
        raise CriticLandscapeError(f"{where}: {exc}") from None
    if settings["algorithm"] != "sac" and settings["ent_coef"] != "auto":
        raise CriticLandscapeError(
            f"{where}: setting 'ent_coef' is SAC's, not {settings['algorithm']!r}'s"
        )
