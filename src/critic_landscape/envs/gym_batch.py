"""The project's gymnasium environments (:mod:`critic_landscape.envs.gym_envs`) stepped for many
states at once (the off-policy truth's rollouts, docs/truth.md section 10).

:func:`env_period` is one ``env.step`` of every row: the action clipped to [-1, 1] and held
for the environment's control period (``substeps`` RK4 steps of dt, stopping at a failure), the
environment's own reward of the period (spacecraft: ``-reward_scale`` x the quadratic, absolute
or log stage cost of the state reached, cart-pole 0; ``-failure_penalty`` at a failure, which
terminates). The ADHDP plant of :mod:`critic_landscape.truth.rollout` differs (one dt per action, the stage cost as a
positive signal), so the environments get this step of their own, on the same numba dynamics
(tests/test_truth_offpolicy.py checks it equal to ``env.step``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from critic_landscape.envs.systems import (
    SC_P,
    SC_Q,
    cartpole_failed,
    cartpole_rk4,
    spacecraft_failed,
    spacecraft_reward,
    spacecraft_step,
)

SPACECRAFT, CARTPOLE = 0, 1
REWARDS = {"quadratic": 0, "absolute": 1, "log": 2}


def env_params(env: Any) -> np.ndarray:
    """[model, substeps, actuator scale, reward kind, reward_scale, failure_penalty, log
    reference, system params...] of a SpacecraftAttitudeEnv or CartPoleEnv, for
    :func:`env_period`."""
    from critic_landscape.envs.gym_envs import LOG_REWARD_REF

    if env.model == "spacecraft":
        head = [SPACECRAFT, env.substeps, env.torque_scale, REWARDS[env.reward_kind]]
    else:
        head = [CARTPOLE, env.substeps, env.force, 0]
    tail = [env.reward_scale, env.failure_penalty, LOG_REWARD_REF]
    return np.concatenate([np.asarray(head + tail, np.float64), env.p])


@njit(cache=True)
def env_period(X, A, q):
    """(X' (N, state_dim), failed (N,) bool, reward (N,)) of one env.step from each row of X
    under action A (N, action_dim) in [-1, 1] (clipped), with q = :func:`env_params`."""
    model, substeps, scale = int(q[0]), int(q[1]), q[2]
    kind, reward_scale, penalty, ref = int(q[3]), q[4], q[5], q[6]
    p = q[7:]
    n = X.shape[0]
    Xn = np.empty_like(X)
    failed = np.zeros(n, np.bool_)
    reward = np.empty(n)
    for i in range(n):
        x = X[i].copy()
        a = np.minimum(np.maximum(A[i], -1.0), 1.0)
        M = scale * a
        f = False
        for _ in range(substeps):
            if model == SPACECRAFT:
                x = spacecraft_step(x, M, p)
                f = spacecraft_failed(x, p)
            else:
                x = cartpole_rk4(x, M[0], p)
                f = cartpole_failed(x, p)
            if f:
                break
        Xn[i] = x
        failed[i] = f
        if f:
            reward[i] = -penalty
        elif model == CARTPOLE:
            reward[i] = 0.0
        elif kind == 1:
            reward[i] = -reward_scale * (p[SC_P] * np.abs(x).sum() + p[SC_Q] * np.abs(M).sum())
        elif kind == 2:
            cost = p[SC_P] * np.log1p(np.abs(x) / ref).sum() + p[SC_Q] * np.abs(M).sum()
            reward[i] = -reward_scale * cost
        else:
            reward[i] = -reward_scale * spacecraft_reward(x, M, p)
    return Xn, failed, reward
