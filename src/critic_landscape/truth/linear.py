"""A linear plant under a linear policy with a quadratic signal: the known answer of the
rollouts (tests/test_truth.py).

x_{k+1} = A x_k + B u_k, u_k = -K x_k after the first action, r_{k+1} = x_{k+1}' P x_{k+1} +
u_k' R u_k (the signal of the state reached and the action that reached it, as the
spacecraft's). Then Q(x, u) = r_1 + gamma V(x_1) with x_1 = A x + B u and V(x) = x' S x, S the
solution of the discrete Lyapunov equation S = gamma Acl' S Acl + Acl' P Acl + K' R K,
Acl = A - B K (scipy.linalg.solve_discrete_lyapunov), when sqrt(gamma) Acl is stable.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def linear_plant_params(A: np.ndarray, B: np.ndarray, P: np.ndarray, R: np.ndarray) -> np.ndarray:
    """[n, m, A, B, P, R] flat (row-major) for :func:`linear_plant`."""
    n, m = B.shape
    return np.concatenate([[n, m], *(np.ravel(M).astype(np.float64) for M in (A, B, P, R))])


@njit(cache=True)
def linear_plant(x, u, plant):
    """(A x + B u, False, x1' P x1 + u' R u) for plant = [n, m, A, B, P, R]."""
    n, m = int(plant[0]), int(plant[1])
    A = plant[2 : 2 + n * n].reshape((n, n))
    B = plant[2 + n * n : 2 + n * n + n * m].reshape((n, m))
    o = 2 + n * n + n * m
    P = plant[o : o + n * n].reshape((n, n))
    R = plant[o + n * n : o + n * n + m * m].reshape((m, m))
    x1 = A @ x + B @ u
    return x1, False, x1 @ (P @ x1) + u @ (R @ u)


@njit(cache=True)
def linear_policy(x, theta):
    """-K x for theta = [m, n, K] (K row-major, m x n)."""
    m, n = int(theta[0]), int(theta[1])
    return -(theta[2 : 2 + m * n].reshape((m, n)) @ x)


def linear_policy_params(K: np.ndarray) -> np.ndarray:
    """theta of :func:`linear_policy` for the gain K (m, n)."""
    m, n = K.shape
    return np.concatenate([[m, n], np.ravel(K).astype(np.float64)])


def linear_q(A, B, P, R, K, gamma: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Q(x, u) in closed form for states x (N, n) and first actions u (N, m)."""
    from scipy.linalg import solve_discrete_lyapunov

    Acl = A - B @ K
    S = solve_discrete_lyapunov(np.sqrt(gamma) * Acl.T, Acl.T @ P @ Acl + K.T @ R @ K)
    x1 = x @ A.T + u @ B.T
    r1 = np.einsum("ni,ij,nj->n", x1, P, x1) + np.einsum("ni,ij,nj->n", u, R, u)
    return r1 + gamma * np.einsum("ni,ij,nj->n", x1, S, x1)


def linear_dq_du(A, B, P, R, K, gamma: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """dQ/du (N, m) in closed form: 2 B' (P + gamma S) x1 + 2 R u."""
    from scipy.linalg import solve_discrete_lyapunov

    Acl = A - B @ K
    S = solve_discrete_lyapunov(np.sqrt(gamma) * Acl.T, Acl.T @ P @ Acl + K.T @ R @ K)
    x1 = x @ A.T + u @ B.T
    return 2.0 * x1 @ (P + gamma * S) @ B + 2.0 * u @ R
