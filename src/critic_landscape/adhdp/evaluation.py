"""Frozen-policy rollout and the normalized system cost J~_H (paper Section 2.5).

The final actor is rolled out without learning for H steps. The stage cost is normalized to
[0, 1] by a system bound (see :mod:`critic_landscape.envs.systems`); from a failure to the horizon
c = 1. ``J~_H = sum_t gamma^t c_t / sum_t gamma^t``. With gamma = 0.95 this weighs only the
first ~100 steps, so the undiscounted mean of c_t over the horizon is reported as well.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec, forward
from critic_landscape.envs.systems import (
    cartpole_failed,
    cartpole_normalized_cost,
    cartpole_step,
    initial_state,
    network_input_scale,
    normalized_cost,
    spacecraft_failed,
    spacecraft_normalized_cost,
    spacecraft_reward,
    spacecraft_step,
    system_params,
)
from critic_landscape.files.contracts import spec_from_attrs
from critic_landscape.files.ncfile import NcData, values_in
from critic_landscape.files.runs import read_run

if TYPE_CHECKING:
    import xarray as xr

# What the evaluation reads of a run file (besides its attributes): the final actor's weights.
EVALUATION_VARIABLES = ("actor_weights", "episode")


def rollout(
    settings: Mapping[str, Any], actor: MLPSpec, actor_weights: np.ndarray, horizon: int
) -> dict[str, np.ndarray]:
    """Roll the frozen actor out for up to ``horizon`` steps from the episode's initial state.

    Returns ``state`` (n+1, state_dim), ``action`` (n, action_dim) actor outputs, ``cost``
    (horizon,) normalized stage costs with the failure penalty filled to the horizon,
    ``raw_cost`` (n,) the system's own stage cost (cart-pole: reinforcement), and
    ``failed_at`` (step index of failure, or -1).
    """
    if horizon < 1:
        raise CriticLandscapeError(f"horizon must be a positive number of steps, got {horizon}")
    model = settings["model"]
    p = system_params(settings)
    scale = network_input_scale(settings)
    x = initial_state(settings).copy()
    states = [x.copy()]
    actions, cost, raw = [], np.ones(horizon), []
    failed_at = -1
    for t in range(horizon):
        u = forward(actor, actor_weights, (x / scale)[None, :])[0]
        if model == "cartpole":
            c = cartpole_normalized_cost(x, False, p)
            x = cartpole_step(x, float(u[0]), p)
            failed = cartpole_failed(x, p)
            raw.append(-1.0 if failed else 0.0)
        else:
            M = settings["torque_scale"] * u
            c = spacecraft_normalized_cost(x, M, False, p)
            raw.append(spacecraft_reward(x, M, p))
            x = spacecraft_step(x, M, p)
            failed = spacecraft_failed(x, p)
        cost[t] = 1.0 if failed else c
        actions.append(u)
        states.append(x.copy())
        if failed:
            failed_at = t
            break
    return {
        "state": np.asarray(states),
        "action": np.asarray(actions),
        "cost": cost,
        "raw_cost": np.asarray(raw),
        "failed_at": failed_at,
    }


def evaluate_run(run: NcData | xr.Dataset, horizon: int | None = None) -> dict[str, Any]:
    """Normalized cost of a run's final actor; JSON-ready dict."""
    try:
        settings = json.loads(run.attrs["config"])
        actor = spec_from_attrs(run.attrs, "actor_spec", "run file")
        w = values_in(run, "actor_weights", ("episode", ...))[-1]
    except KeyError as exc:
        raise CriticLandscapeError(f"run file lacks {exc} needed for evaluation") from None
    H = int(horizon if horizon is not None else settings["eval_horizon"])
    out = rollout(settings, actor, w, H)
    steps = len(out["action"]) if out["failed_at"] < 0 else out["failed_at"] + 1
    return {
        "normalized_cost": normalized_cost(out["cost"], settings["gamma"]),
        "mean_cost": float(np.mean(out["cost"])),
        "failed": bool(out["failed_at"] >= 0),
        "steps": int(steps),
        "horizon": H,
        "gamma": float(settings["gamma"]),
        "final_episode": int(values_in(run, "episode")[-1]),
        "system": run.attrs.get("system", settings["model"]),
        "seed": int(run.attrs.get("seed", -1)),
        "diverged": bool(int(run.attrs.get("diverged", 0))),
    }


def evaluate_run_file(path: str | Path, horizon: int | None = None) -> dict[str, Any]:
    """:func:`evaluate_run` on a run file, checked to be one."""
    return evaluate_run(
        read_run(path, variables=EVALUATION_VARIABLES, required=EVALUATION_VARIABLES), horizon
    )
