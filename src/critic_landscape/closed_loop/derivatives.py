"""Closed-form derivatives of the loop's two halves: the actor's Jacobian du/dx (chain rule
through its squashing layers) and the spacecraft's one-step Jacobians dx'/dx, dx'/dM (chain rule
through the four RK4 stages of :func:`critic_landscape.envs.systems.spacecraft_step`, with the
attitude dynamics' own Jacobian), and over a control period of several steps. numpy; shapes in
the docstrings."""

from __future__ import annotations

import numpy as np

from critic_landscape.adhdp.networks import MLPSpec, unflatten
from critic_landscape.envs.systems import SC_DT, SC_J, SC_JINV, spacecraft_derivs, spacecraft_step


def _squash_and_slope(name: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(y, dy/dq) of the squashing function ``name`` at q."""
    if name == "bipolar":
        y = np.tanh(0.5 * q)
        return y, 0.5 * (1.0 - y * y)
    if name == "tanh":
        y = np.tanh(q)
        return y, 1.0 - y * y
    return q, np.ones_like(q)


def actor_jacobian(spec: MLPSpec, w: np.ndarray, x: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """du/dx (n_out, n_in) of u = s_o(W2 s_h(W1 x/scale + b1) + b2) at the state x (n_in,):
    diag(s_o') W2 diag(s_h') W1 diag(1/scale)."""
    W1, b1, W2, b2 = unflatten(spec, np.asarray(w, dtype=np.float64))
    g, dg = _squash_and_slope(spec.activation, W1 @ (x / scale) + b1)
    _, du = _squash_and_slope(spec.output, W2 @ g + b2)
    return (du[:, None] * W2) @ (dg[:, None] * W1) / scale[None, :]


def spacecraft_derivs_jacobian(s: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(d s_dot/d s (6, 6), d s_dot/d M (6, 3)) of the attitude dynamics at s (the torque enters
    linearly, so the Jacobians do not depend on it)."""
    t1, t2 = s[0], s[1]
    w = s[3:]
    s1, c1, s2, c2 = np.sin(t1), np.cos(t1), np.sin(t2), np.cos(t2)
    a = s1 * w[1] + c1 * w[2]  # enters theta1_dot (times tan t2) and theta3_dot (over cos t2)
    b = c1 * w[1] - s1 * w[2]  # d a / d t1
    fx = np.zeros((6, 6))
    # 3-2-1 Euler kinematics: theta1_dot = w1 + tan(t2) a, theta2_dot = b, theta3_dot = a / c2
    fx[0, 0], fx[0, 1] = s2 / c2 * b, a / (c2 * c2)
    fx[0, 3:] = [1.0, s2 / c2 * s1, s2 / c2 * c1]
    fx[1, 0] = -a
    fx[1, 3:] = [0.0, c1, -s1]
    fx[2, 0], fx[2, 1] = b / c2, a * s2 / (c2 * c2)
    fx[2, 3:] = [0.0, s1 / c2, c1 / c2]
    # w_dot = J^-1 (M - w x (J w)): d(w x Jw)/dw = [w]x J - [Jw]x
    J = p[SC_J : SC_J + 9].reshape(3, 3)
    Jinv = p[SC_JINV : SC_JINV + 9].reshape(3, 3)
    fx[3:, 3:] = -Jinv @ (_cross_matrix(w) @ J - _cross_matrix(J @ w))
    fm = np.zeros((6, 3))
    fm[3:] = Jinv
    return fx, fm


def _cross_matrix(v: np.ndarray) -> np.ndarray:
    """[v]x (3, 3): [v]x y = v x y."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def spacecraft_step_jacobian(
    s: np.ndarray, M: np.ndarray, p: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(dx'/dx (6, 6), dx'/dM (6, 3)) of one RK4 step of dt with the torque M [N m] held."""
    dt = p[SC_DT]
    eye = np.eye(6)
    k1 = spacecraft_derivs(s, M, p)
    a1, b1 = spacecraft_derivs_jacobian(s, p)
    d1x, d1m = a1, b1
    s2 = s + 0.5 * dt * k1
    k2 = spacecraft_derivs(s2, M, p)
    a2, b2 = spacecraft_derivs_jacobian(s2, p)
    d2x, d2m = a2 @ (eye + 0.5 * dt * d1x), a2 @ (0.5 * dt * d1m) + b2
    s3 = s + 0.5 * dt * k2
    a3, b3 = spacecraft_derivs_jacobian(s3, p)
    d3x, d3m = a3 @ (eye + 0.5 * dt * d2x), a3 @ (0.5 * dt * d2m) + b3
    s4 = s + dt * spacecraft_derivs(s3, M, p)
    a4, b4 = spacecraft_derivs_jacobian(s4, p)
    d4x, d4m = a4 @ (eye + dt * d3x), a4 @ (dt * d3m) + b4
    jx = eye + dt / 6.0 * (d1x + 2.0 * d2x + 2.0 * d3x + d4x)
    jm = dt / 6.0 * (d1m + 2.0 * d2m + 2.0 * d3m + d4m)
    return jx, jm


def spacecraft_period(s: np.ndarray, M: np.ndarray, p: np.ndarray, substeps: int) -> np.ndarray:
    """The state after ``substeps`` RK4 steps with the torque M held (a control period of the
    gymnasium environment; 1: the ADHDP simulator's step)."""
    for _ in range(int(substeps)):
        s = spacecraft_step(s, M, p)
    return s


def spacecraft_period_jacobian(
    s: np.ndarray, M: np.ndarray, p: np.ndarray, substeps: int
) -> tuple[np.ndarray, np.ndarray]:
    """(dx'/dx (6, 6), dx'/dM (6, 3)) of :func:`spacecraft_period`, chained step by step:
    d x_k+1 = jx_k d x_k + jm_k dM."""
    dx, dm = np.eye(6), np.zeros((6, 3))
    for _ in range(int(substeps)):
        jx, jm = spacecraft_step_jacobian(s, M, p)
        dx, dm = jx @ dx, jx @ dm + jm
        s = spacecraft_step(s, M, p)
    return dx, dm
