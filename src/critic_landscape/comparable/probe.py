"""The probe batch of a system: fixed transitions that no run produced (docs/landscape.md,
"Comparable landscapes").

Seeded rollouts of a fixed behaviour from a seeded spread of initial states, stored as the
trainer stores a recorded episode, so that a landscape on the probe scores exactly the loss a
run's critic was trained on, only on other states:

* cart-pole: the actor output u(t) ~ U(-1, 1) drawn afresh every step (a seeded random
  bang-bang policy: the force is +-force from its sign, as the trainer applies an actor
  output), from x(0) = ``spread`` x input_scale x U(-1, 1) per component;
* spacecraft: the PD law with its gains scaled by g_k (evenly from 0 in the first rollout to 1
  in the last), a torque offset b_k ~ U(-``bias``, ``bias``) per axis held over rollout k and
  seeded Gaussian torque noise of standard deviation ``noise``, in actor-output units and
  clipped to the actor's range: u = clip(-g_k (kp theta + kd omega) / torque_scale + b_k +
  noise N(0, 1), -1, 1), from theta(0) = ``spread`` x theta_limit x U(-1, 1), omega(0) =
  ``spread`` x omega_limit x U(-1, 1) / 10.

Each sample is one step t of a rollout, as :func:`critic_landscape.adhdp.kernels.episode_loop`
records it: x(t) the state reached, u(t) the behaviour's action there, the critic input
x_c(t) = [x(t) / scale, u(t)] (``probe_critic_input``), the input of J(t-1)
[x(t-1) / scale, u(t-1)] (``probe_prev_critic_input``), r(t) and the failure flag; a failure
step is kept and ends its rollout. The scale is the trainer's
(:func:`critic_landscape.envs.systems.network_input_scale`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.envs.systems import (
    ACTION_DIM,
    SC_KD,
    SC_KP,
    SC_TSCALE,
    STATE_DIM,
    STATE_NAMES,
    STATE_UNITS,
    cartpole_failed,
    cartpole_reward,
    cartpole_step,
    network_input_scale,
    spacecraft_failed,
    spacecraft_reward,
    spacecraft_step,
    system_params,
)
from critic_landscape.files.ncfile import NcData
from critic_landscape.files.variables import declared
from critic_landscape.settings.adhdp import settings_json
from critic_landscape.settings.probe import probe_settings

# The behaviour of each model's probe (documented in docs/landscape.md).
PROBE_BEHAVIOUR = {
    "cartpole": "random bang-bang: u(t) ~ U(-1, 1) every step, force +-force from its sign",
    "spacecraft": (
        "PD law with gains scaled from 0 to 1 over the rollouts, a held torque offset per "
        "rollout and Gaussian torque noise: u = clip(-g (kp theta + kd omega) / torque_scale "
        "+ b + noise N(0, 1), -1, 1)"
    ),
}


def _initial_states(settings: Mapping[str, Any], n: int, spread: float, rng) -> np.ndarray:
    """(n, state_dim) initial states, uniform in +-spread x the state range."""
    if settings["model"] == "cartpole":
        half = np.asarray(settings["input_scale"], dtype=np.float64)
    else:
        lim_t, lim_w = float(settings["theta_limit"]), float(settings["omega_limit"])
        # rates a tenth of their limit: the PD's own transients reach the rest
        half = np.array([lim_t] * 3 + [lim_w / 10.0] * 3)
    return spread * half * rng.uniform(-1.0, 1.0, size=(n, half.size))


def _action(
    model: str, x: np.ndarray, p: np.ndarray, noise: float, bias: np.ndarray, gain: float, rng
) -> np.ndarray:
    """The behaviour's actor-output-like action u (action_dim,) at state x."""
    if model == "cartpole":
        return rng.uniform(-1.0, 1.0, size=1)
    pd = -gain * (p[SC_KP] * x[:3] + p[SC_KD] * x[3:]) / p[SC_TSCALE]
    return np.clip(pd + bias + noise * rng.standard_normal(3), -1.0, 1.0)


def _step(
    model: str, x: np.ndarray, u: np.ndarray, p: np.ndarray
) -> tuple[np.ndarray, bool, float]:
    """(x(t), failed, r(t)) after applying u to x(t-1), as the trainer's env_step."""
    if model == "cartpole":
        s_new = cartpole_step(x, float(u[0]), p)
        failed = bool(cartpole_failed(s_new, p))
        return s_new, failed, float(cartpole_reward(s_new, failed, p))
    M = p[SC_TSCALE] * u
    s_new = spacecraft_step(x, M, p)
    failed = bool(spacecraft_failed(s_new, p))
    return s_new, failed, float(spacecraft_reward(s_new, M, p))


def probe_rollouts(settings: Mapping[str, Any], probe: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The probe's samples as arrays: critic_input, prev_critic_input (N, n_in), reward (N,),
    failed (N,) int8, state (N, state_dim) = x(t), action (N, action_dim) = u(t), rollout (N,),
    t (N,) the step within the rollout (0-based), initial_state (R, state_dim).

    settings: resolved system settings; probe: :func:`probe_settings` of its model.
    """
    model = settings["model"]
    p = system_params(settings)
    scale = network_input_scale(settings)
    rng = np.random.default_rng(int(probe["seed"]))
    x0 = _initial_states(settings, probe["rollouts"], probe["spread"], rng)
    cols: dict[str, list] = {
        k: [] for k in ("input", "prev", "reward", "failed", "state", "action", "rollout", "t")
    }
    n = probe["rollouts"]
    noise = probe["noise"]
    # a torque offset held over each rollout: its attitude settles near offset x torque_scale /
    # kp, beyond the limit for the larger offsets (failures included)
    bias = probe["bias"] * rng.uniform(-1.0, 1.0, size=(n, ACTION_DIM[model]))
    # the PD gains scaled from 0 (the offset torque alone spins the craft up to its rate limit
    # within 10-100 steps, as the failed runs' saturated actors do) to 1 (the PD law)
    gains = np.linspace(0.0, 1.0, n) if n > 1 else np.ones(1)
    for k in range(n):
        x = x0[k].copy()
        u = _action(model, x, p, noise, bias[k], gains[k], rng)
        for t in range(probe["steps"]):
            s_new, failed, r = _step(model, x, u, p)
            if not np.all(np.isfinite(s_new)):
                break  # as the trainer: nothing to learn from a non-finite state
            u_new = _action(model, s_new, p, noise, bias[k], gains[k], rng)
            # every stride-th transition is kept (and every failure): each sample stays one
            # exact transition, neighbours 0.01 s apart add little but cost
            keep = t % probe["stride"] == 0 or failed
            if keep:
                cols["prev"].append(np.concatenate([x / scale, u]))
                cols["input"].append(np.concatenate([s_new / scale, u_new]))
                cols["reward"].append(r)
                cols["failed"].append(int(failed))
                cols["state"].append(s_new)
                cols["action"].append(u_new)
                cols["rollout"].append(k)
                cols["t"].append(t)
            if failed:
                break
            x, u = s_new, u_new
    if not cols["t"]:
        raise CriticLandscapeError("the probe has no steps (every first step was non-finite)")
    return {
        "critic_input": np.array(cols["input"], dtype=np.float64),
        "prev_critic_input": np.array(cols["prev"], dtype=np.float64),
        "reward": np.array(cols["reward"], dtype=np.float64),
        "failed": np.array(cols["failed"], dtype=np.int8),
        "state": np.array(cols["state"], dtype=np.float64),
        "action": np.array(cols["action"], dtype=np.float64),
        "rollout": np.array(cols["rollout"], dtype=np.int32),
        "t": np.array(cols["t"], dtype=np.int32),
        "initial_state": x0,
    }


def probe_data(settings: Mapping[str, Any], probe: Mapping[str, Any], system: str) -> NcData:
    """The probe file's contents (contracts.PROBE_REQUIRED) for resolved system ``settings``."""
    model = settings["model"]
    probe = probe_settings(model, probe)
    arrays = probe_rollouts(settings, probe)
    sd, ad = STATE_DIM[model], ACTION_DIM[model]
    names = STATE_NAMES[model]
    action_names = ["u"] if ad == 1 else [f"u{i + 1}" for i in range(ad)]
    scale = network_input_scale(settings)
    # one unit per component (attribute state_units); CF has no per-column units
    units = " or ".join(dict.fromkeys(STATE_UNITS[model]))
    ds = NcData()
    ds.add(
        "sample",
        *declared("probe", "sample", np.arange(arrays["t"].size)),
        coord=True,
    )
    ds.add("state_dim", *declared("probe", "state_dim", np.array(names)), coord=True)
    ds.add(
        "action_dim",
        *declared("probe", "action_dim", np.array(action_names)),
        coord=True,
    )
    ds.add(
        "critic_input",
        *declared("probe", "critic_input", np.array([f"{n}/scale" for n in names] + action_names)),
        coord=True,
    )
    ds.add(
        "rollout",
        *declared("probe", "rollout", np.arange(probe["rollouts"])),
        coord=True,
    )
    ds.add(
        "probe_critic_input",
        *declared("probe", "probe_critic_input", arrays["critic_input"]),
    )
    ds.add(
        "probe_prev_critic_input",
        *declared("probe", "probe_prev_critic_input", arrays["prev_critic_input"]),
    )
    ds.add("probe_reward", *declared("probe", "probe_reward", arrays["reward"]))
    ds.add(
        "probe_failed",
        *declared("probe", "probe_failed", arrays["failed"]),
    )
    ds.add(
        "probe_state",
        *declared(
            "probe",
            "probe_state",
            arrays["state"],
            units=units,
            state_units=json.dumps(STATE_UNITS[model]),
        ),
    )
    ds.add(
        "probe_action",
        *declared("probe", "probe_action", arrays["action"]),
    )
    ds.add("probe_rollout", *declared("probe", "probe_rollout", arrays["rollout"]))
    ds.add(
        "probe_t",
        *declared("probe", "probe_t", arrays["t"]),
    )
    ds.add(
        "probe_initial_state",
        *declared("probe", "probe_initial_state", arrays["initial_state"], units=units),
    )
    ds.add(
        "input_scale",
        *declared("probe", "input_scale", scale),
    )
    ds.attrs.update(
        {
            "system": system,
            "model": model,
            "seed": int(probe["seed"]),
            "probe_settings": json.dumps(probe, sort_keys=True),
            "behaviour": PROBE_BEHAVIOUR[model],
            "config": settings_json(settings),
            "n_samples": int(arrays["t"].size),
            "n_failures": int(arrays["failed"].sum()),
            "critic_input_width": sd + ad,
        }
    )
    return ds  # fmt: skip
