"""The true action value Q(x, u) of a frozen policy and its true action signal (docs/truth.md).

The convention is the one the ADHDP critic J estimates under every update form of the trainer
(adhdp/kernels.py): the critic error e_c = gamma J(x_c(t)) - J(x_p) + r(t) is zero when
J(x(t-1), u(t-1)) = r(t) + gamma J(x(t), u(t)), r(t) the signal of the step from x(t-1) under
u(t-1) (td0 states the same fixed point forwards). Unrolled under the frozen actor pi:

    Q(x, u) = sum_{k >= 0} gamma^k r_{k+1},   x_0 = x, u_0 = u, u_k = pi(x_k) for k >= 1,

r_{k+1} the run's own reinforcement of the state reached (envs/systems.py through
kernels.env_step): cart-pole -1 at the failure step and 0 before it, so Q = -gamma^(K-1) if the
K-th step fails and 0 if none does (Q in [-1, 0], higher is better); spacecraft the stage cost
x'Px + M'QM of the state reached (or ``failure_reward`` at a state-limit step, if set), so Q >= 0
is a discounted cost (lower is better). A failure step's r is summed and nothing after it:
the episode ends there (td0's target is r alone at a failure; si2001 and residual bootstrap
gamma J(x_c) even at the failure step, a value no return contains, see docs/truth.md).
The sum runs until failure or T steps with gamma^T < tol (:func:`~.rollout.discount_horizon`);
the steps beyond T could add at most max |r| gamma^T / (1 - gamma).

The true action signal at u = pi(x): continuous actuators (spacecraft torques) dQ/du by central
differences, (Q(u + h e_k) - Q(u - h e_k)) / 2h per control dimension k, and again at h / 2 to
show the estimate stable; bang-bang (cart-pole, force +-F by the sign of u) the preference
sign(Q(x, +F) - Q(x, -F)), 0 for a tie.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.truth.defaults import DEFAULT_H
from critic_landscape.truth.rollout import Rollouts, actions, run_rollouts

# How each model's actuator turns the actor output into a control.
ACTUATOR = {"cartpole": "bang_bang", "spacecraft": "continuous"}
# +1: Q is a reinforcement to raise (cart-pole, r = -1 at failure); -1: a cost to lower
# (spacecraft). The actor's update (J - U_c) dJ/du, U_c = 0, ascends a J below 0 and descends
# one above it; the true improvement direction of u is OBJECTIVE_SENSE x the true signal.
OBJECTIVE_SENSE = {"cartpole": 1.0, "spacecraft": -1.0}


class Truth(NamedTuple):
    """The truth on N samples with action_dim controls.

    q (N,): Q(x, pi(x)). q_plus, q_minus (N, action_dim): Q at u + h e_k and u - h e_k
    (continuous) or at u = +1 and -1 in every column (bang-bang). signal (N, action_dim): dQ/du
    (continuous) or sign(q_plus - q_minus) (bang-bang). signal_half (N, action_dim): dQ/du at
    h / 2 (continuous; NaN for bang-bang). jump (N,): 1 where a continuous sample's variant
    rollouts did not all end at the same step with the same failure flag as the base rollout:
    the differences cross a jump of Q (the failure step moved), so signal and signal_half are
    NaN there (0 for bang-bang, whose two pushes are compared as they are). steps, failed (N,):
    the base rollout's steps and failure flag; final_state (N, state_dim) its last state.
    max_abs_r: largest |r| met.
    """

    q: np.ndarray
    q_plus: np.ndarray
    q_minus: np.ndarray
    signal: np.ndarray
    signal_half: np.ndarray
    jump: np.ndarray
    steps: np.ndarray
    failed: np.ndarray
    final_state: np.ndarray
    max_abs_r: float


def true_values(
    plant_kind: str,
    plant: np.ndarray,
    policy_kind: str,
    theta: np.ndarray,
    states: np.ndarray,
    gamma: float,
    horizon: int,
    actuator: str,
    h: float = DEFAULT_H,
) -> tuple[np.ndarray, Truth]:
    """(u = pi(x) (N, action_dim), :class:`Truth`) for states (N, state_dim) under the plant and
    policy of those kinds (truth.rollout.PLANTS, POLICIES): all rollouts of the batch (the base, and per control dimension its two or four variants) in one call."""
    check_actuator(actuator, h)
    x = np.ascontiguousarray(states, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] == 0:
        raise CriticLandscapeError(f"states must be (N, state_dim) with N >= 1, got {x.shape}")
    u = actions(policy_kind, theta, x)
    starts = difference_starts(u, actuator, h)
    out = run_rollouts(
        plant_kind, plant, policy_kind, theta, np.tile(x, (len(starts), 1)), np.concatenate(starts),
        gamma, horizon,
    )  # fmt: skip
    return u, truth_of_rollouts(u, out, actuator, h)


def check_actuator(actuator: str, h: float) -> None:
    """Refuse an unknown actuator or a difference step h <= 0."""
    if actuator not in ("continuous", "bang_bang"):
        raise CriticLandscapeError(f"unknown actuator {actuator!r} (continuous or bang_bang)")
    if not (h > 0.0):
        raise CriticLandscapeError(f"the difference step h must be positive, got {h}")


def difference_starts(u: np.ndarray, actuator: str, h: float) -> list[np.ndarray]:
    """The first actions (each (N, action_dim)) of the rollouts :func:`truth_of_rollouts`
    reads, in its order: bang-bang +1 and -1; continuous u, then u +- h e_k and u +- h/2 e_k
    (step size, dimension, sign)."""
    if actuator == "bang_bang":
        return [np.ones_like(u), -np.ones_like(u)]
    starts = [u]
    for step_size in (h, h / 2.0):
        for k in range(u.shape[1]):
            for sign in (1.0, -1.0):
                v = u.copy()
                v[:, k] += sign * step_size
                starts.append(v)
    return starts


def truth_of_rollouts(u: np.ndarray, out: Rollouts, actuator: str, h: float) -> Truth:
    """The :class:`Truth` at u (N, action_dim) of the rollouts ``out`` from the starts of
    :func:`difference_starts` (stacked in its order, N rows each)."""
    n, ad = u.shape
    n_starts = out.ret.shape[0] // n
    ret = out.ret.reshape(n_starts, n)
    steps = out.steps.reshape(n_starts, n)
    failed = out.failed.reshape(n_starts, n)
    final = out.final_state.reshape(n_starts, n, -1)
    if actuator == "bang_bang":
        plus, minus = ret[0], ret[1]
        base = np.where(u[:, 0] >= 0.0, 0, 1)  # the actor's own push (force from its sign)
        idx = np.arange(n)
        q_plus, q_minus = np.tile(plus[:, None], (1, ad)), np.tile(minus[:, None], (1, ad))
        return Truth(
            q=np.where(base == 0, plus, minus),
            q_plus=q_plus,
            q_minus=q_minus,
            signal=np.sign(q_plus - q_minus),
            signal_half=np.full((n, ad), np.nan),
            jump=np.zeros(n, np.int8),
            steps=steps[base, idx],
            failed=failed[base, idx],
            final_state=final[base, idx],
            max_abs_r=out.max_abs_r,
        )
    pairs = ret[1:].reshape(2, ad, 2, n)  # (step size, dimension, sign, sample)
    diff = (pairs[:, :, 0] - pairs[:, :, 1]) / (2.0 * np.array([h, h / 2.0]))[:, None, None]
    jump = np.any((steps[1:] != steps[0]) | (failed[1:] != failed[0]), axis=0)
    signal, signal_half = diff[0].T.copy(), diff[1].T.copy()
    signal[jump], signal_half[jump] = np.nan, np.nan
    return Truth(
        q=ret[0],
        q_plus=pairs[0, :, 0].T.copy(),
        q_minus=pairs[0, :, 1].T.copy(),
        signal=signal,
        signal_half=signal_half,
        jump=jump.astype(np.int8),
        steps=steps[0],
        failed=failed[0],
        final_state=final[0],
        max_abs_r=out.max_abs_r,
    )
