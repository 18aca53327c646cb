"""The spacecraft PD baseline of the paper (Kp = I, Kd = 10 I; paper Fig. 5)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr
from numba import njit

from critic_landscape import CriticLandscapeError
from critic_landscape.envs.systems import (
    STATE_NAMES,
    STATE_UNITS,
    normalized_cost,
    spacecraft_failed,
    spacecraft_normalized_cost,
    spacecraft_params,
    spacecraft_pd_torque,
    spacecraft_step,
)
from critic_landscape.settings.adhdp import settings_json


@njit(cache=True)
def _pd_loop(x0: np.ndarray, p: np.ndarray, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
    states = np.empty((n_steps + 1, 6))
    actions = np.empty((n_steps + 1, 3))
    x = x0.copy()
    for k in range(n_steps + 1):
        M = spacecraft_pd_torque(x, p)
        states[k] = x
        actions[k] = M
        if k < n_steps:
            x = spacecraft_step(x, M, p)
    return states, actions


def pd_run(settings: Mapping[str, Any], duration: float = 100.0) -> xr.Dataset:
    """Simulate M = -Kp theta - Kd omega from the initial state for ``duration`` seconds.

    Returns state(time, state_dim) and action(time, action_dim) at every step (dt of the
    settings), time in s.
    """
    if settings["model"] != "spacecraft":
        raise CriticLandscapeError(
            f"the PD baseline is for the spacecraft model, not {settings['model']!r}"
        )
    if not duration > 0:
        raise CriticLandscapeError(f"--duration must be positive, got {duration}")
    p = spacecraft_params(settings)
    n = int(round(duration / settings["dt"]))
    states, actions = _pd_loop(np.asarray(settings["initial_state"], dtype=np.float64), p, n)
    time = np.arange(n + 1) * settings["dt"]
    # The paper's system cost index of the PD controller, on the same footing as ADHDP's.
    H = min(int(settings["eval_horizon"]), n)
    cost = np.ones(int(settings["eval_horizon"]))
    for t in range(H):
        failed = spacecraft_failed(states[t + 1], p)
        cost[t] = 1.0 if failed else spacecraft_normalized_cost(states[t], actions[t], False, p)
        if failed:
            break
    ds = xr.Dataset(
        {
            "state": (
                ("time", "state_dim"),
                states,
                {"long_name": "spacecraft state", "units": "rad or rad s-1"},
            ),
            "action": (
                ("time", "action_dim"),
                actions,
                {"long_name": "control torque", "units": "N m"},
            ),
        },
        coords={
            "time": ("time", time, {"units": "s", "long_name": "time"}),
            "state_dim": ("state_dim", STATE_NAMES["spacecraft"]),
            "action_dim": ("action_dim", ["M1", "M2", "M3"]),
            "state_units": ("state_dim", STATE_UNITS["spacecraft"]),
        },
        attrs={
            "kp": float(settings["kp"]),
            "kd": float(settings["kd"]),
            "config": settings_json(settings),
            "normalized_cost": normalized_cost(cost, settings["gamma"]),
            "mean_cost": float(np.mean(cost)),
            "eval_horizon": int(settings["eval_horizon"]),
        },
    )
    return ds
