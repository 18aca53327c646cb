"""Frozen-policy rollouts of many starts at once, compiled with numba.

The policy is either the run's actor (no learning, no noise) on the flat layout of
:mod:`critic_landscape.adhdp.networks`, evaluated here with ``math.tanh`` as
:func:`critic_landscape.adhdp.networks.forward` does (the training kernel's own forward takes its
settings vector, which this package does not build), or a linear law in physical units
``a = -K x`` (the spacecraft's PD baseline, the tests' known answers). Each step is the
simulator's: cart-pole force +-force from the sign of the actor output, spacecraft torque
``torque_scale * u``, RK4 over dt (:mod:`critic_landscape.envs.systems`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.envs.systems import (
    SC_TSCALE,
    cartpole_failed,
    cartpole_step,
    spacecraft_failed,
    spacecraft_step,
)

# Squashing functions by id: linear, bipolar tanh(q/2), tanh(q).
SQUASH_IDS = {"linear": 0, "bipolar": 1, "tanh": 2}
ACTOR, LINEAR = 0, 1


def actor_layout(spec: MLPSpec) -> np.ndarray:
    """(n_in, n_hidden, n_out, bias, hidden squash id, output squash id) of an actor spec."""
    return np.array(
        [spec.n_in, spec.n_hidden, spec.n_out, int(spec.bias),
         SQUASH_IDS[spec.activation], SQUASH_IDS[spec.output]],
        dtype=np.int64,
    )  # fmt: skip


@njit(cache=True)
def _squash(q: float, kind: int) -> float:
    if kind == 1:
        return math.tanh(0.5 * q)
    if kind == 2:
        return math.tanh(q)
    return q


@njit(cache=True)
def actor_output(w: np.ndarray, xs: np.ndarray, layout: np.ndarray) -> np.ndarray:
    """u (n_out,) of the actor with flat weights w at the scaled state xs (n_in,)."""
    n_in, nh, n_out, bias = layout[0], layout[1], layout[2], layout[3]
    o_w2 = nh * n_in + (nh if bias else 0)
    g = np.empty(nh)
    for i in range(nh):
        s = w[nh * n_in + i] if bias else 0.0
        for j in range(n_in):
            s += w[i * n_in + j] * xs[j]
        g[i] = _squash(s, layout[4])
    u = np.empty(n_out)
    for k in range(n_out):
        s = w[o_w2 + n_out * nh + k] if bias else 0.0
        for i in range(nh):
            s += w[o_w2 + k * nh + i] * g[i]
        u[k] = _squash(s, layout[5])
    return u


@njit(cache=True)
def plant_action(
    x: np.ndarray, mode: int, w: np.ndarray, layout: np.ndarray, scale: np.ndarray,
    gain: np.ndarray, model: int, p: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """What the plant receives at x: the cart-pole's actor output (its sign picks the force),
    the spacecraft's torque [N m]; a LINEAR law gives -gain @ x directly."""
    if mode == LINEAR:
        return -(gain @ x)
    u = actor_output(w, x / scale, layout)
    return u if model == 0 else p[SC_TSCALE] * u


@njit(cache=True)
def simulator_step(x: np.ndarray, a: np.ndarray, model: int, p: np.ndarray) -> np.ndarray:
    """The simulator's step of x under the action a of :func:`plant_action` (model: the
    training kernel's MODEL_IDS)."""
    if model == 0:
        return cartpole_step(x, a[0], p)
    return spacecraft_step(x, a, p)


@njit(cache=True)
def plant_failed(x: np.ndarray, model: int, p: np.ndarray) -> bool:
    if model == 0:
        return cartpole_failed(x, p)
    return spacecraft_failed(x, p)


@njit(cache=True)
def batch_rollouts(
    x0: np.ndarray, horizon: int, mode: int, w: np.ndarray, layout: np.ndarray,
    scale: np.ndarray, gain: np.ndarray, model: int, p: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Every start of x0 (n, state_dim) run for ``horizon`` steps (stopping at a failure):
    (failed_at (n,) the step whose new state failed, -1 if none; final (n, state_dim) the last
    state reached)."""
    n = x0.shape[0]
    failed_at = np.full(n, -1, dtype=np.int64)
    final = np.empty_like(x0)
    for i in range(n):
        x = x0[i].copy()
        for t in range(horizon):
            x = simulator_step(x, plant_action(x, mode, w, layout, scale, gain, model, p), model, p)
            if plant_failed(x, model, p):
                failed_at[i] = t
                break
        final[i] = x
    return failed_at, final


@njit(cache=True)
def trajectory(
    x0: np.ndarray, horizon: int, mode: int, w: np.ndarray, layout: np.ndarray,
    scale: np.ndarray, gain: np.ndarray, model: int, p: np.ndarray,
) -> tuple[np.ndarray, int]:  # fmt: skip
    """(states (horizon + 1, state_dim), failed_at) of one start; rows after a failure NaN."""
    states = np.full((horizon + 1, x0.size), np.nan)
    x = x0.copy()
    states[0] = x
    for t in range(horizon):
        x = simulator_step(x, plant_action(x, mode, w, layout, scale, gain, model, p), model, p)
        states[t + 1] = x
        if plant_failed(x, model, p):
            return states, t
    return states, -1
