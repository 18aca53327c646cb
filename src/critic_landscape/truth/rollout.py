"""Batched rollouts of a frozen policy from many (state, first action) pairs, compiled in numba.

The public API, also for other analyses that roll a frozen actor out (closed-loop studies):

* :func:`run_rollouts` (over the compiled loop :func:`rollout_returns`): rollouts of a plant
  under a policy, each named by its kind (:data:`PLANTS`, :data:`POLICIES`) with a float64
  parameter vector: ``adhdp`` the training kernel's own environment step
  (:func:`critic_landscape.adhdp.kernels.env_step`: the same dynamics, failure test and
  reinforcement r(t) as training; :func:`plant_params`), ``linear`` x' = Ax + Bu with a
  quadratic signal (:mod:`critic_landscape.truth.linear`); ``actor`` the kernel's actor forward
  pass (:func:`critic_landscape.adhdp.kernels.actor_forward`) on the scaled state, no noise
  (:func:`actor_params`), ``linear`` u = -Kx. A new plant or policy is a new kind in
  :func:`plant_step` / :func:`policy_action`: numba cannot cache a loop that takes jitted
  functions as arguments, and the kinds keep the one loop compiled once per machine.
* :func:`actions`: u = policy(x) for many states.
* :func:`discount_horizon`: the number of steps T after which gamma^T < tol, refused by name
  when it exceeds the step limit; :func:`truncation_bound` the most the steps beyond T add.

Each rollout n starts at x0[n], applies u0[n] first and then u = policy(x) at every state
reached, summing ``sum_k gamma^k r_{k+1}`` (r_{k+1} the signal of the step from x_k), until the
plant reports a failure (that step's r is included, nothing after it) or T steps have run.
A non-finite state or signal makes the return NaN.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.kernels import (
    C_ACTION_DIM,
    C_ACTOR_HIDDEN,
    MODEL_IDS,
    actor_forward,
    env_step,
)
from critic_landscape.envs.systems import network_input_scale, system_params
from critic_landscape.truth.linear import linear_plant, linear_policy


class Rollouts(NamedTuple):
    """What :func:`run_rollouts` returns, one entry per rollout: ``ret`` (N,) the discounted
    sum, ``steps`` (N,) steps run, ``failed`` (N,) 1 if a failure ended it, ``final_state``
    (N, state_dim) the last state reached, ``max_abs_r`` the largest |r| any rollout met."""

    ret: np.ndarray
    steps: np.ndarray
    failed: np.ndarray
    final_state: np.ndarray
    max_abs_r: float


def discount_horizon(gamma: float, tol: float, step_limit: int) -> int:
    """T = the fewest steps with gamma^T < tol; refused if gamma is not in (0, 1), tol not in
    (0, 1), or T exceeds ``step_limit`` (the tail beyond T weighs at most gamma^T / (1 - gamma)
    per unit of |r|)."""
    if not (0.0 < gamma < 1.0):
        raise CriticLandscapeError(
            f"gamma {gamma} is not in (0, 1): the discounted sum does not converge"
        )
    if not (0.0 < tol < 1.0):
        raise CriticLandscapeError(f"tolerance {tol} is not in (0, 1)")
    T = max(1, math.ceil(math.log(tol) / math.log(gamma)))
    while gamma**T >= tol:  # rounding of the logarithms
        T += 1
    if T > step_limit:
        raise CriticLandscapeError(
            f"horizon: gamma {gamma} needs {T} steps for gamma^T < {tol}, beyond the step limit "
            f"{step_limit}; raise the limit or the tolerance"
        )
    return T


def truncation_bound(gamma: float, horizon: int, max_abs_r: float) -> float:
    """max |r| gamma^T / (1 - gamma): the most the steps beyond T could add to a return."""
    return float(max_abs_r * gamma**horizon / (1.0 - gamma))


# --- plants and policies -----------------------------------------------------------------------
@njit(cache=True)
def adhdp_plant(x, u, plant):
    """The trainer's step (kernels.env_step) with plant = [model id, system params...]."""
    return env_step(x, u, plant[1:], int(plant[0]))


def plant_params(settings: Mapping[str, Any]) -> np.ndarray:
    """[model id, packed system parameters] of resolved settings, for :func:`adhdp_plant`."""
    model = float(MODEL_IDS[settings["model"]])
    return np.concatenate([[model], system_params(settings)])


@njit(cache=True)
def actor_policy(x, theta):
    """The kernel's actor at x / scale; theta = [state_dim, len(cfg), scale, cfg, weights]."""
    sd, nc = int(theta[0]), int(theta[1])
    scale = theta[2 : 2 + sd]
    cfg = theta[2 + sd : 2 + sd + nc]
    wa = theta[2 + sd + nc :]
    g = np.empty(int(cfg[C_ACTOR_HIDDEN]))
    u = np.empty(int(cfg[C_ACTION_DIM]))
    actor_forward(wa, x / scale, cfg, g, u)
    return u


def actor_params(settings: Mapping[str, Any], actor_weights: np.ndarray) -> np.ndarray:
    """theta of :func:`actor_policy` for the actor weights (actor_param,) of a run."""
    from critic_landscape.adhdp.training import kernel_settings

    cfg = kernel_settings(settings)
    scale = network_input_scale(settings)
    w = np.asarray(actor_weights, dtype=np.float64)
    return np.concatenate([[scale.size, cfg.size], scale, cfg, w])


ADHDP, LINEAR = 0, 1
PLANTS = {"adhdp": ADHDP, "linear": LINEAR}
POLICIES = {"actor": ADHDP, "linear": LINEAR}


@njit(cache=True)
def plant_step(kind, x, u, plant):
    """(x_next, failed, r) of the plant of ``kind`` (PLANTS) with parameters ``plant``."""
    if kind == LINEAR:
        return linear_plant(x, u, plant)
    return adhdp_plant(x, u, plant)


@njit(cache=True)
def policy_action(kind, x, theta):
    """u of the policy of ``kind`` (POLICIES) with parameters ``theta`` at state x."""
    if kind == LINEAR:
        return linear_policy(x, theta)
    return actor_policy(x, theta)


# --- the loop ----------------------------------------------------------------------------------
@njit(cache=True)
def rollout_returns(
    plant_kind, plant, policy_kind, theta, x0, u0, gamma, horizon, ret, steps, failed,
    final_state,
) -> float:  # fmt: skip
    """The rollouts (see the module docstring) into ret, steps, failed, final_state (N rows);
    returns the largest |r| met."""
    max_r = 0.0
    for n in range(x0.shape[0]):
        x = x0[n].copy()
        u = u0[n].copy()
        total = 0.0
        disc = 1.0
        k = 0
        f = False
        while k < horizon:
            x, f, r = plant_step(plant_kind, x, u, plant)
            total += disc * r
            if abs(r) > max_r:
                max_r = abs(r)
            disc *= gamma
            k += 1
            finite = math.isfinite(r)
            for i in range(x.shape[0]):
                finite = finite and math.isfinite(x[i])
            if not finite:
                total = np.nan
                break
            if f:
                break
            u = policy_action(policy_kind, x, theta)
        ret[n] = total
        steps[n] = k
        failed[n] = 1 if f else 0
        for i in range(x.shape[0]):
            final_state[n, i] = x[i]
    return max_r


def _kind(table: dict, name: str, what: str) -> int:
    if name not in table:
        raise CriticLandscapeError(f"unknown {what} {name!r} (known: {', '.join(table)})")
    return table[name]


def run_rollouts(
    plant_kind: str,
    plant: np.ndarray,
    policy_kind: str,
    theta: np.ndarray,
    x0: np.ndarray,
    u0: np.ndarray,
    gamma: float,
    horizon: int,
) -> Rollouts:
    """:func:`rollout_returns` on x0 (N, state_dim) and u0 (N, action_dim), buffers made here."""
    pk, qk = _kind(PLANTS, plant_kind, "plant"), _kind(POLICIES, policy_kind, "policy")
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    u0 = np.ascontiguousarray(u0, dtype=np.float64)
    if x0.ndim != 2 or u0.ndim != 2 or x0.shape[0] != u0.shape[0]:
        raise CriticLandscapeError(
            f"rollouts need x0 (N, state_dim) and u0 (N, action_dim), got {x0.shape}, {u0.shape}"
        )
    n = x0.shape[0]
    ret, steps, failed = np.empty(n), np.empty(n, np.int64), np.empty(n, np.int8)
    final = np.empty_like(x0)
    m = rollout_returns(
        pk, np.ascontiguousarray(plant, np.float64), qk, np.ascontiguousarray(theta, np.float64),
        x0, u0, float(gamma), int(horizon), ret, steps, failed, final,
    )  # fmt: skip
    return Rollouts(ret, steps, failed, final, float(m))


@njit(cache=True)
def policy_actions(policy_kind, theta, states):
    """u = policy(x) (N, action_dim) for each row of states (N, state_dim)."""
    first = policy_action(policy_kind, states[0].copy(), theta)
    out = np.empty((states.shape[0], first.shape[0]))
    for n in range(states.shape[0]):
        out[n] = policy_action(policy_kind, states[n].copy(), theta)
    return out


def actions(policy_kind: str, theta: np.ndarray, states: np.ndarray) -> np.ndarray:
    """:func:`policy_actions` of the policy of ``policy_kind`` (POLICIES)."""
    x = np.ascontiguousarray(states, dtype=np.float64)
    qk = _kind(POLICIES, policy_kind, "policy")
    return policy_actions(qk, np.ascontiguousarray(theta, np.float64), x)
