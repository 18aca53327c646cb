"""The one-step closed-loop map F(x) = f(x, pi(x)) linearised at its fixed point, for any plant
and policy given as callables, and the LQR yardstick.

``plant(x, a)`` is the simulator's step and ``plant_jacobian(x, a)`` its (df/dx, df/da);
``policy(x)`` the action and ``policy_jacobian(x)`` its da/dx. Then DF = df/dx + df/da da/dx
(:func:`closed_loop_jacobian`); :func:`central_difference_jacobian` is the check that needs
nothing but F. A linear plant x' = A x + B a with a = -K x gives DF = A - B K exactly.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Plant = Callable[[np.ndarray, np.ndarray], np.ndarray]
PlantJacobian = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
Policy = Callable[[np.ndarray], np.ndarray]
PolicyJacobian = Callable[[np.ndarray], np.ndarray]

# A fixed point is found when |F(x*) - x*|_inf is at most this (state units per step).
FIXED_POINT_TOLERANCE = 1e-10
# The central-difference step, relative to max(1, |x_i|).
DIFFERENCE_STEP = 1e-6


def closed_loop_map(plant: Plant, policy: Policy) -> Callable[[np.ndarray], np.ndarray]:
    """F(x) = plant(x, policy(x))."""
    return lambda x: plant(x, policy(x))


def closed_loop_jacobian(
    plant_jacobian: PlantJacobian, policy: Policy, policy_jacobian: PolicyJacobian, x: np.ndarray
) -> np.ndarray:
    """DF (state_dim, state_dim) at x by the chain rule: df/dx + df/da da/dx."""
    a = policy(x)
    fx, fa = plant_jacobian(x, a)
    return fx + fa @ policy_jacobian(x)


def central_difference_jacobian(
    F: Callable[[np.ndarray], np.ndarray], x: np.ndarray, step: float = DIFFERENCE_STEP
) -> np.ndarray:
    """DF (n, n) at x by central differences, column j from F(x +- h_j e_j)."""
    x = np.asarray(x, dtype=np.float64)
    cols = []
    for j in range(x.size):
        h = step * max(1.0, abs(x[j]))
        e = np.zeros_like(x)
        e[j] = h
        cols.append((F(x + e) - F(x - e)) / (2.0 * h))
    return np.stack(cols, axis=1)


def fixed_point(
    F: Callable[[np.ndarray], np.ndarray],
    jacobian: Callable[[np.ndarray], np.ndarray],
    start: np.ndarray,
    tolerance: float = FIXED_POINT_TOLERANCE,
) -> tuple[np.ndarray, bool, float]:
    """(x*, found, |F(x*) - x*|_inf): scipy.optimize.root (hybr, with the closed-form Jacobian)
    of F(x) - x from ``start`` (the target); found when the residual is within ``tolerance``."""
    from scipy.optimize import root

    eye = np.eye(np.asarray(start).size)
    with np.errstate(all="ignore"):
        sol = root(lambda x: F(x) - x, np.asarray(start, dtype=np.float64),
                   jac=lambda x: jacobian(x) - eye, method="hybr")  # fmt: skip
        x = np.asarray(sol.x, dtype=np.float64)
        residual = float(np.max(np.abs(F(x) - x)))
    found = bool(np.isfinite(residual) and residual <= tolerance)
    return x, found, residual


def spectrum(jacobian: np.ndarray) -> tuple[np.ndarray, float]:
    """(eigenvalues, complex, by decreasing modulus; spectral radius) of a square matrix."""
    eig = np.linalg.eigvals(jacobian)
    eig = eig[np.argsort(-np.abs(eig), kind="stable")]
    return eig, float(np.abs(eig[0]))


def lqr_gain(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray
) -> tuple[np.ndarray, float]:
    """(K (action_dim, state_dim), spectral radius of A - B K): the discrete LQR of x' = A x +
    B a with stage cost x'Qx + a'Ra (scipy.linalg.solve_discrete_are)."""
    from scipy.linalg import solve_discrete_are

    P = solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return K, spectrum(A - B @ K)[1]
