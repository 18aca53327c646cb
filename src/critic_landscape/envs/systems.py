"""Cart-pole and spacecraft attitude dynamics, as numba functions on packed parameter arrays.

Every ``@njit`` function takes a float64 parameter vector ``p`` built by ``*_params(settings)``
so that the compiled training loop can call it without Python objects. Integration is classic
RK4 with the input held over the step.

Cart-pole (Barto, Sutton, Anderson 1983 with friction; Si & Wang 2001 settings):
state ``[theta (rad), theta_dot (rad/s), x (m), x_dot (m/s)]``, theta = 0 upright; bang-bang
force +-force [N] from the sign of the actor output; reinforcement -1 at failure, else 0.

Spacecraft: state ``[theta1, theta2, theta3 (rad, 3-2-1 Euler), omega1, omega2, omega3 (rad/s)]``,
``J w_dot = M - w x (J w)``; torque M [N m]; stage cost ``r = x'Px + u'Qu`` (a cost, >= 0).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numba import njit

STATE_DIM = {"cartpole": 4, "spacecraft": 6}
ACTION_DIM = {"cartpole": 1, "spacecraft": 3}
STATE_NAMES = {
    "cartpole": ["theta", "theta_dot", "x", "x_dot"],
    "spacecraft": ["theta1", "theta2", "theta3", "omega1", "omega2", "omega3"],
}
STATE_UNITS = {
    "cartpole": ["rad", "rad s-1", "m", "m s-1"],
    "spacecraft": ["rad", "rad", "rad", "rad s-1", "rad s-1", "rad s-1"],
}
ACTION_UNITS = {"cartpole": "N", "spacecraft": "N m"}

# --- cart-pole -------------------------------------------------------------------------------
# Packed layout of the cart-pole parameter vector.
CP_G, CP_MC, CP_M, CP_L, CP_MUC, CP_MUP, CP_FORCE, CP_THLIM, CP_XLIM, CP_DT = range(10)


def cartpole_params(settings: Mapping[str, Any]) -> np.ndarray:
    """Packed float64 parameters (10,) of the cart-pole from resolved settings."""
    return np.array(
        [
            settings["gravity"],
            settings["cart_mass"],
            settings["pole_mass"],
            settings["half_length"],
            settings["mu_cart"],
            settings["mu_pole"],
            settings["force"],
            math.radians(settings["theta_limit_deg"]),
            settings["x_limit"],
            settings["dt"],
        ],
        dtype=np.float64,
    )


def cartpole_scale(settings: Mapping[str, Any]) -> np.ndarray:
    """Divisors (4,) that bring the cart-pole state to the network input range."""
    return np.asarray(settings["input_scale"], dtype=np.float64)


@njit(cache=True)
def _sgn(v: float) -> float:
    if v > 0.0:
        return 1.0
    if v < 0.0:
        return -1.0
    return 0.0


@njit(cache=True)
def cartpole_derivs(s: np.ndarray, f: float, p: np.ndarray) -> np.ndarray:
    """Time derivative (4,) of the cart-pole state under force f [N] (Barto 1983, g > 0)."""
    g, mc, m, l = p[CP_G], p[CP_MC], p[CP_M], p[CP_L]
    muc, mup = p[CP_MUC], p[CP_MUP]
    th, thd, xd = s[0], s[1], s[3]
    st, ct = math.sin(th), math.cos(th)
    mt = mc + m
    tmp = (-f - m * l * thd * thd * st + muc * _sgn(xd)) / mt
    thdd = (g * st + ct * tmp - mup * thd / (m * l)) / (l * (4.0 / 3.0 - m * ct * ct / mt))
    xdd = (f + m * l * (thd * thd * st - thdd * ct) - muc * _sgn(xd)) / mt
    out = np.empty(4)
    out[0] = thd
    out[1] = thdd
    out[2] = xd
    out[3] = xdd
    return out


@njit(cache=True)
def cartpole_force(u: float, p: np.ndarray) -> float:
    """Bang-bang force [N] from the actor output u: +force if u >= 0 else -force."""
    return p[CP_FORCE] if u >= 0.0 else -p[CP_FORCE]


@njit(cache=True)
def cartpole_step(s: np.ndarray, u: float, p: np.ndarray) -> np.ndarray:
    """State after one RK4 step of dt with the bang-bang force of actor output u held."""
    return cartpole_rk4(s, cartpole_force(u, p), p)


@njit(cache=True)
def cartpole_rk4(s: np.ndarray, f: float, p: np.ndarray) -> np.ndarray:
    """State after one RK4 step of dt with the force f [N] held."""
    dt = p[CP_DT]
    k1 = cartpole_derivs(s, f, p)
    k2 = cartpole_derivs(s + 0.5 * dt * k1, f, p)
    k3 = cartpole_derivs(s + 0.5 * dt * k2, f, p)
    k4 = cartpole_derivs(s + dt * k3, f, p)
    return s + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@njit(cache=True)
def cartpole_failed(s: np.ndarray, p: np.ndarray) -> bool:
    """Failure: |theta| beyond the limit, |x| beyond the track, or a non-finite state."""
    for i in range(4):
        if not math.isfinite(s[i]):
            return True
    return abs(s[0]) > p[CP_THLIM] or abs(s[2]) > p[CP_XLIM]


@njit(cache=True)
def cartpole_reward(s_new: np.ndarray, failed: bool, p: np.ndarray) -> float:
    """Reinforcement r(t): -1 at failure, else 0 (Si & Wang 2001)."""
    return -1.0 if failed else 0.0


@njit(cache=True)
def cartpole_normalized_cost(s: np.ndarray, failed: bool, p: np.ndarray) -> float:
    """Stage cost in [0, 1] for the system cost index: 1 at failure, else the mean squared
    fraction of the angle and position limits used, ((theta/theta_max)^2 + (x/x_max)^2) / 2."""
    if failed:
        return 1.0
    a = s[0] / p[CP_THLIM]
    b = s[2] / p[CP_XLIM]
    c = 0.5 * (a * a + b * b)
    return c if c < 1.0 else 1.0


# --- spacecraft ------------------------------------------------------------------------------
# Packed layout: J (9, row-major), J^-1 (9), then scalars.
SC_J = 0
SC_JINV = 9
SC_DT, SC_THLIM, SC_WLIM, SC_P, SC_Q, SC_TSCALE, SC_KP, SC_KD = range(18, 26)
# The failure signal: SC_FAIL_ON = 1 when failure_reward is set, SC_FAIL_R its value.
SC_FAIL_ON, SC_FAIL_R = 26, 27


def spacecraft_params(settings: Mapping[str, Any]) -> np.ndarray:
    """Packed float64 parameters (28,) of the spacecraft from resolved settings."""
    J = np.asarray(settings["inertia"], dtype=np.float64)
    if J.shape != (3, 3):
        raise ValueError("inertia must be a 3 x 3 matrix")
    if np.any(np.linalg.eigvalsh(0.5 * (J + J.T)) <= 0):
        raise ValueError("inertia must be symmetric positive definite")
    scalars = [
        settings["dt"],
        settings["theta_limit"],
        settings["omega_limit"],
        settings["state_weight"],
        settings["action_weight"],
        settings["torque_scale"],
        settings["kp"],
        settings["kd"],
    ]
    # settings of runs made before failure_reward existed lack it: no failure signal, as then
    failure = settings.get("failure_reward")
    scalars += [0.0, 0.0] if failure is None else [1.0, float(failure)]
    return np.concatenate(
        [J.ravel(), np.linalg.inv(J).ravel(), np.asarray(scalars, dtype=np.float64)]
    )


@njit(cache=True)
def spacecraft_derivs(s: np.ndarray, M: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Time derivative (6,): 3-2-1 Euler kinematics and J w_dot = M - w x (J w)."""
    t1, t2 = s[0], s[1]
    w1, w2, w3 = s[3], s[4], s[5]
    s1, c1 = math.sin(t1), math.cos(t1)
    s2, c2 = math.sin(t2), math.cos(t2)
    out = np.empty(6)
    out[0] = (c2 * w1 + s1 * s2 * w2 + c1 * s2 * w3) / c2
    out[1] = c1 * w2 - s1 * w3
    out[2] = (s1 * w2 + c1 * w3) / c2
    Jw0 = p[SC_J + 0] * w1 + p[SC_J + 1] * w2 + p[SC_J + 2] * w3
    Jw1 = p[SC_J + 3] * w1 + p[SC_J + 4] * w2 + p[SC_J + 5] * w3
    Jw2 = p[SC_J + 6] * w1 + p[SC_J + 7] * w2 + p[SC_J + 8] * w3
    # rhs = M - w x (J w)
    r0 = M[0] - (w2 * Jw2 - w3 * Jw1)
    r1 = M[1] - (w3 * Jw0 - w1 * Jw2)
    r2 = M[2] - (w1 * Jw1 - w2 * Jw0)
    out[3] = p[SC_JINV + 0] * r0 + p[SC_JINV + 1] * r1 + p[SC_JINV + 2] * r2
    out[4] = p[SC_JINV + 3] * r0 + p[SC_JINV + 4] * r1 + p[SC_JINV + 5] * r2
    out[5] = p[SC_JINV + 6] * r0 + p[SC_JINV + 7] * r1 + p[SC_JINV + 8] * r2
    return out


@njit(cache=True)
def spacecraft_step(s: np.ndarray, M: np.ndarray, p: np.ndarray) -> np.ndarray:
    """State after one RK4 step of dt with torque M (3,) [N m] held."""
    dt = p[SC_DT]
    k1 = spacecraft_derivs(s, M, p)
    k2 = spacecraft_derivs(s + 0.5 * dt * k1, M, p)
    k3 = spacecraft_derivs(s + 0.5 * dt * k2, M, p)
    k4 = spacecraft_derivs(s + dt * k3, M, p)
    return s + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@njit(cache=True)
def spacecraft_failed(s: np.ndarray, p: np.ndarray) -> bool:
    """State limit hit: any |theta_i| > theta_limit, |omega_i| > omega_limit, or non-finite."""
    for i in range(6):
        if not math.isfinite(s[i]):
            return True
    for i in range(3):
        if abs(s[i]) > p[SC_THLIM] or abs(s[3 + i]) > p[SC_WLIM]:
            return True
    return False


@njit(cache=True)
def spacecraft_reward(s: np.ndarray, M: np.ndarray, p: np.ndarray) -> float:
    """Stage cost r = x'Px + u'Qu with P = state_weight I, Q = action_weight I (desired x = 0)."""
    xs = 0.0
    for i in range(6):
        xs += s[i] * s[i]
    us = 0.0
    for i in range(3):
        us += M[i] * M[i]
    return p[SC_P] * xs + p[SC_Q] * us


@njit(cache=True)
def spacecraft_training_reward(s: np.ndarray, M: np.ndarray, failed: bool, p: np.ndarray) -> float:
    """r(t) the ADHDP critic learns from: failure_reward at a state-limit step if set, else the
    stage cost x'Px + u'Qu of the state reached (a cost: the actor drives J towards 0)."""
    if failed and p[SC_FAIL_ON] > 0.0:
        return p[SC_FAIL_R]
    return spacecraft_reward(s, M, p)


@njit(cache=True)
def spacecraft_cost_bound(p: np.ndarray) -> float:
    """Largest stage cost inside the state limits at full torque: the normalizer of c."""
    return p[SC_P] * 3.0 * (p[SC_THLIM] ** 2 + p[SC_WLIM] ** 2) + p[SC_Q] * 3.0 * p[SC_TSCALE] ** 2


@njit(cache=True)
def spacecraft_normalized_cost(s: np.ndarray, M: np.ndarray, failed: bool, p: np.ndarray) -> float:
    """Stage cost in [0, 1]: 1 at failure, else r / (r at the state limits and full torque)."""
    if failed:
        return 1.0
    bound = spacecraft_cost_bound(p)
    c = spacecraft_reward(s, M, p) / bound if bound > 0.0 else 0.0
    return c if c < 1.0 else 1.0


@njit(cache=True)
def spacecraft_pd_torque(s: np.ndarray, p: np.ndarray) -> np.ndarray:
    """PD baseline torque M = -Kp theta - Kd omega [N m]."""
    M = np.empty(3)
    for i in range(3):
        M[i] = -p[SC_KP] * s[i] - p[SC_KD] * s[3 + i]
    return M


def system_params(settings: Mapping[str, Any]) -> np.ndarray:
    """Packed parameters of the settings' model."""
    return (
        cartpole_params(settings)
        if settings["model"] == "cartpole"
        else spacecraft_params(settings)
    )


def network_input_scale(settings: Mapping[str, Any]) -> np.ndarray:
    """Divisors of the state before it enters the actor and critic (state_dim,).

    Cart-pole: ``input_scale`` (Si & Wang). Spacecraft: its ``input_scale``, ones by default
    (the paper states no scaling; settings of runs made before the key existed lack it)."""
    if settings["model"] == "cartpole":
        return cartpole_scale(settings)
    return np.asarray(settings.get("input_scale", [1.0] * 6), dtype=np.float64)


def initial_state(settings: Mapping[str, Any]) -> np.ndarray:
    """Initial state of every episode: zero for cart-pole, ``initial_state`` for spacecraft."""
    if settings["model"] == "cartpole":
        return np.zeros(4)
    return np.asarray(settings["initial_state"], dtype=np.float64)


def normalized_cost(cost: np.ndarray, gamma: float) -> float:
    """J~_H = sum gamma^t c_t / sum gamma^t for normalized stage costs c (H,)."""
    w = gamma ** np.arange(len(cost))
    return float(np.sum(w * cost) / np.sum(w))
