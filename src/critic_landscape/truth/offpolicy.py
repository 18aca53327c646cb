"""The truth of a stable-baselines3 off-policy run (SAC, TD3, DDPG) on the project's own
environments: each Q head against the true action value of the frozen deterministic actor
(kind ``offpolicy_truth``; docs/truth.md).

At a snapshot episode's end the actor and the Q heads are rebuilt from the run file
(:func:`critic_landscape.sb3.rollout.model_for_run`). The batch is the snapshot's replay batch
(its observations times the environment's observation scale, at most ``samples`` of them).
From each state x the environment (:func:`critic_landscape.envs.gym_batch.env_period`, equal to ``env.step``; :func:`gym_rollouts`, the loop over time with the batch vectorised, the policy evaluated once per control step) runs under the
deterministic actor (SAC's squashed mean tanh(mu), TD3's and DDPG's mu), in float64:

    Q(x, u) = sum_{k >= 0} gamma^k r_{k+1},  u_0 = u, u_k = pi(x_k) for k >= 1,

r the environment's reward of the control period (higher is better), gamma the agent's; a
failure's reward (``-failure_penalty``) is summed and ends the sum, as SB3's terminal flag ends
its target; a time limit does not (SB3 bootstraps through it). No entropy bonus: SAC's soft Q
heads learn the stochastic policy's return plus alpha times its discounted future entropies
(the target's -alpha log pi(a'|s')), so a bias of the heads against this truth is expected.
dQ/du by central differences at h and h/2 (:func:`.values.truth_of_rollouts`), NaN where
u +- h leaves [-1, 1] (the environment clips the action there); each head's dQ_j/du by torch
autograd. An environment the truth cannot set to a state is refused by name before any work.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.files.ncfile import NcData, file_kind, read_file, values_in
from critic_landscape.files.variables import declared
from critic_landscape.truth.compare import batch_cosine, halving_change, sign_agreement, value_stats
from critic_landscape.truth.defaults import (
    DEFAULT_H,
    DEFAULT_OFFPOLICY_SAMPLES,
    DEFAULT_POOL_SEED,
    DEFAULT_STEP_LIMIT,
    DEFAULT_TOL,
)
from critic_landscape.truth.rollout import Rollouts, discount_horizon, truncation_bound
from critic_landscape.truth.truth_file import add_samples

KIND = "offpolicy_truth"
CONVENTION = (
    "Q(x, u) = sum_k gamma^k r_(k+1), u_0 = u, u_k = pi(x_k) for k >= 1, pi the deterministic "
    "actor, r the environment's reward (no entropy bonus); a failure's reward is summed and ends "
    "the sum, a time limit does not; truncated once gamma^T < tol"
)


def truth_env(attrs: dict, where: str, env: Any = None):
    """The environment the run's truth rolls out on: ``env`` if given (one of the project's own,
    :data:`critic_landscape.envs.gym_envs.ENV_CLASSES`), else the one the run's ``config``
    attribute makes (runs of the trainer, ``algorithm: sac|td3|ddpg``). Any other environment
    is refused by name: the truth sets the plant to each batch state."""
    from critic_landscape.envs.gym_envs import ENV_CLASSES, make_env

    own = ", ".join(cls.__name__ for cls in ENV_CLASSES.values())
    if env is not None:
        inner = getattr(env, "unwrapped", env)
        if not isinstance(inner, tuple(ENV_CLASSES.values())):
            name = getattr(getattr(inner, "spec", None), "id", None) or type(inner).__name__
            raise CriticLandscapeError(
                f"environment {name} cannot be set to a given state: the truth rolls out from "
                f"set states on the project's own environments only ({own})"
            )
        return inner
    env_id = str(attrs.get("env_id", "unknown"))
    settings = json.loads(attrs["config"]) if "config" in attrs else {}
    if settings.get("model") not in ENV_CLASSES:
        raise CriticLandscapeError(
            f"{where}: environment {env_id} cannot be set to a given state: the truth rolls out "
            f"from set states on the project's own environments ({own}), rebuilt from the run's "
            "'config' attribute (runs of the trainer, algorithm sac, td3 or ddpg), which this "
            "run lacks"
        )
    return make_env(settings)


def _snapshot_episodes(ds: NcData, episode: Any, where: str) -> list[int]:
    """The snapshot episodes asked for (final, mid, N, a list, or all: every one with a
    replay batch), each refused by name if the run holds no replay batch of it."""
    from critic_landscape.landscape.offpolicy import offpolicy_episode

    if isinstance(episode, bool):
        raise CriticLandscapeError(f"episode must be 'final', 'mid', 'all' or an integer, got {episode!r}")  # fmt: skip
    if isinstance(episode, str) and episode == "all":
        have = sorted({int(e) for e in values_in(ds, "replay_episode")})
        if not have:
            raise CriticLandscapeError(f"{where}: no replay batch")
        return have
    asked = list(episode) if isinstance(episode, (list, tuple)) else [episode]
    if not asked:
        raise CriticLandscapeError(f"{where}: no episode asked for")
    return sorted({offpolicy_episode(ds, e, where) for e in asked})


def _weights(ds: NcData, name: str, ep: int, where: str) -> np.ndarray:
    row = np.flatnonzero(values_in(ds, "episode") == ep)[0]
    w = values_in(ds, name, ("episode", ...))[row].astype(np.float64)
    if not np.all(np.isfinite(w)):
        raise CriticLandscapeError(f"{where}: the {name} of episode {ep} are not finite")
    return w


def offpolicy_truth_data(
    run_path: str | Path,
    episode: Any = "final",
    env: Any = None,
    tol: float = DEFAULT_TOL,
    step_limit: int = DEFAULT_STEP_LIMIT,
    h: float = DEFAULT_H,
    samples: int = DEFAULT_OFFPOLICY_SAMPLES,
    seed: int = DEFAULT_POOL_SEED,
) -> NcData:
    """The ``offpolicy_truth`` file of an off-policy run at ``episode`` (final, mid, N, a list
    or all: every episode with a replay batch) on at most ``samples`` states of its replay
    batch, drawn by ``seed``; ``env``: the run's environment, if its file has no ``config``."""
    import torch

    from critic_landscape.adhdp.networks import load_vector
    from critic_landscape.envs.gym_batch import env_params
    from critic_landscape.sb3.heads import deterministic_action
    from critic_landscape.sb3.rollout import model_for_run
    from critic_landscape.settings.checks import whole_number
    from critic_landscape.truth.samples import States, subsample
    from critic_landscape.truth.values import check_actuator, difference_starts, truth_of_rollouts

    where = f"run file {run_path}"
    if file_kind(run_path, "run file") != "offpolicy_run":
        raise CriticLandscapeError(f"{where} is no off-policy run file")
    ds = read_file(run_path, "offpolicy_run")
    env = truth_env(ds.attrs, where, env)
    gamma = float(ds.attrs["gamma"])
    horizon = discount_horizon(gamma, tol, step_limit)
    check_actuator("continuous", h)
    whole_number(samples, "samples", 1)
    episodes = _snapshot_episodes(ds, episode, where)
    model = model_for_run(ds.attrs, env)  # refuses another observation or action layout
    heads = [str(c) for c in values_in(ds, "critic")]
    div = np.asarray(env.obs_divisor, np.float64)
    low, high = env.observation_space.low, env.observation_space.high
    q = env_params(env)

    head_params = sum(p.numel() for p in model.critic.q_networks[0].parameters())
    snapshots = {}  # everything checked before the first rollout
    for ep in episodes:
        wa = _weights(ds, "actor_weights", ep, where)
        wc = _weights(ds, "critic_weights", ep, where).reshape(len(heads), -1)
        if wc.shape[1] != head_params:
            raise CriticLandscapeError(
                f"{where}: a Q head has {wc.shape[1]} weights, the environment's head "
                f"[obs, action] -> Q of this layout {head_params}"
            )
        rows = values_in(ds, "replay_episode") == ep
        obs = values_in(ds, "replay_obs", ("sample", ...))[rows].astype(np.float64)
        if not np.all(np.isfinite(obs)):
            raise CriticLandscapeError(f"{where}: episode {ep}'s replay observations are not finite")  # fmt: skip
        snapshots[ep] = (wa, wc, subsample(States(obs * div, obs), int(samples), seed).states)

    per_ep = []
    for ep, (wa, wc, x) in snapshots.items():
        load_vector(model.actor, wa)
        act = deterministic_action(model.actor)

        def policy(states: np.ndarray, act=act) -> np.ndarray:
            o = torch.as_tensor(np.clip(states / div, low, high), dtype=torch.float64)
            with torch.no_grad():
                return act(o).numpy()

        u = policy(x)
        starts = difference_starts(u, "continuous", h)
        out = gym_rollouts(q, policy, np.tile(x, (len(starts), 1)), np.concatenate(starts),
                           gamma, horizon)  # fmt: skip
        tr = truth_of_rollouts(u, out, "continuous", h)
        edge = np.abs(u) + h > 1.0  # the environment clips u + h e_k there
        tr.signal[edge], tr.signal_half[edge] = np.nan, np.nan
        qh, dq = _head_values(model, wc, np.clip(x / div, low, high), u)
        ent = float(values_in(ds, "entropy_coefficient")[values_in(ds, "episode") == ep][0])
        per_ep.append((x, u, tr, qh, dq, ent, float(np.mean(edge))))
    out_ds = _offpolicy_dataset(episodes, heads, per_ep, env, gamma, horizon)
    out_ds.attrs.update(
        {
            "system": str(ds.attrs.get("system", env.model)),
            "model": env.model,
            "algorithm": str(ds.attrs.get("algorithm")),
            "env_id": str(ds.attrs.get("env_id", "unknown")),
            "seed": int(ds.attrs.get("seed", -1)),
            "batch": "replay",
            "sample_draw_seed": int(seed),
            "gamma": gamma,
            "tolerance": float(tol),
            "step_limit": int(step_limit),
            "horizon": int(horizon),
            "difference_step": float(h),
            "control_period": float(env.control_period),
            "convention": CONVENTION,
            "run_file": str(run_path),
            "episode_request": str(episode),
            **{k: int(ds.attrs[k]) for k in ("mid_episode", "final_episode") if k in ds.attrs},
            "diverged": int(ds.attrs.get("diverged", 0)),
        }
    )
    return out_ds


def gym_rollouts(
    q: np.ndarray,
    policy: Callable[[np.ndarray], np.ndarray],
    x0: np.ndarray,
    a0: np.ndarray,
    gamma: float,
    horizon: int,
) -> Rollouts:
    """Rollouts from states x0 (N, state_dim), first actions a0 (N, action_dim), then
    a = policy(x) (states (M, state_dim) -> actions (M, action_dim)) at every state reached:
    sum_k gamma^k r_{k+1} of :func:`critic_landscape.envs.gym_batch.env_period` (q its
    ``env_params``) until a failure (its
    reward summed, nothing after it) or ``horizon`` control steps; NaN at a non-finite state:
    the sum and stop rules of :func:`critic_landscape.truth.rollout.run_rollouts`."""
    from critic_landscape.envs.gym_batch import env_period

    x = np.array(x0, dtype=np.float64)
    a = np.array(a0, dtype=np.float64)
    n = x.shape[0]
    ret = np.zeros(n)
    steps = np.zeros(n, np.int64)
    failed = np.zeros(n, np.int8)
    alive = np.ones(n, bool)
    disc, max_r = 1.0, 0.0
    for _ in range(int(horizon)):
        idx = np.flatnonzero(alive)
        if not idx.size:
            break
        xn, f, r = env_period(x[idx], np.ascontiguousarray(a[idx]), q)
        ret[idx] += disc * r
        steps[idx] += 1
        x[idx] = xn
        finite = np.isfinite(r) & np.all(np.isfinite(xn), axis=1)
        if finite.any():
            max_r = max(max_r, float(np.max(np.abs(r[finite]))))
        ret[idx[~finite]] = np.nan
        failed[idx[f]] = 1
        alive[idx[f | ~finite]] = False
        disc *= gamma
        live = np.flatnonzero(alive)
        if live.size:
            a[live] = policy(x[live])
    return Rollouts(ret, steps, failed, x, max_r)


def _head_values(model: Any, wc: np.ndarray, obs: np.ndarray, u: np.ndarray):
    """(Q_j (heads, N), dQ_j/du (heads, N, action_dim)) of each head's weights wc (heads, P) at
    [obs, u], float64, by torch autograd."""
    import copy

    import torch

    from critic_landscape.adhdp.networks import load_vector

    o = torch.as_tensor(obs, dtype=torch.float64)
    values, grads = [], []
    for j, w in enumerate(wc):
        net = load_vector(copy.deepcopy(model.critic.q_networks[j]).double(), w)
        a = torch.as_tensor(u, dtype=torch.float64).requires_grad_(True)
        val = net(torch.cat([o, a], dim=1))[:, 0]
        (g,) = torch.autograd.grad(val.sum(), a)
        values.append(val.detach().numpy())
        grads.append(g.numpy())
    return np.stack(values), np.stack(grads)


def _offpolicy_dataset(
    episodes: Sequence[int], heads: list[str], per_ep: list, env: Any, gamma: float, horizon: int
) -> NcData:
    """The file's variables from each episode's (x, u, Truth, Q_j, dQ_j/du, alpha, edge share)."""
    E, H = len(episodes), len(heads)
    N = max(p[0].shape[0] for p in per_ep)
    sd, ad = per_ep[0][0].shape[1], per_ep[0][1].shape[1]
    nan = lambda *shape: np.full(shape, np.nan)  # noqa: E731
    v = {k: nan(E, N) for k in ("Q", "rollout_steps", "rollout_failed", "signal_jump")}
    v.update({k: nan(E, N, ad) for k in ("Q_plus", "Q_minus", "true_signal", "true_signal_half", "sample_action")})  # fmt: skip
    v["sample_state"] = nan(E, N, sd)
    v["Q_head"], v["dQ_head_du"] = nan(E, H, N), nan(E, H, N, ad)
    s = {k: nan(E, H) for k in ("pearson", "spearman", "bias", "rmse", "rmse_relative", "signal_cosine")}  # fmt: skip
    s["signal_agreement"] = nan(E, H, ad)
    s.update({k: nan(E) for k in ("q_std", "failure_share", "jump_share", "edge_share", "truncation_bound", "halving_change", "entropy_coefficient")})  # fmt: skip
    s["signal_strict_share"] = nan(E, ad)
    n_samples = np.zeros(E, np.int64)
    for i, (x, u, tr, qh, dq, ent, edge) in enumerate(per_ep):
        n = x.shape[0]
        n_samples[i] = n
        for name, val in (("Q", tr.q), ("rollout_steps", tr.steps), ("rollout_failed", tr.failed),
                          ("signal_jump", tr.jump), ("Q_plus", tr.q_plus), ("Q_minus", tr.q_minus),
                          ("true_signal", tr.signal), ("true_signal_half", tr.signal_half),
                          ("sample_action", u), ("sample_state", x)):  # fmt: skip
            v[name][i, :n] = val
        v["Q_head"][i, :, :n], v["dQ_head_du"][i, :, :n] = qh, dq
        for j in range(H):
            vs = value_stats(qh[j], tr.q)
            for name in ("pearson", "spearman", "bias", "rmse", "rmse_relative"):
                s[name][i, j] = getattr(vs, name)
            s["signal_agreement"][i, j], s["signal_strict_share"][i] = sign_agreement(dq[j], tr.signal)  # fmt: skip
            s["signal_cosine"][i, j] = batch_cosine(dq[j], tr.signal)
        s["q_std"][i] = (
            float(np.std(tr.q[np.isfinite(tr.q)])) if np.isfinite(tr.q).any() else np.nan
        )
        s["halving_change"][i] = halving_change(tr.signal, tr.signal_half)
        s["failure_share"][i] = float(np.mean(tr.failed))
        s["jump_share"][i] = float(np.mean(tr.jump))
        s["edge_share"][i] = edge
        s["truncation_bound"][i] = truncation_bound(gamma, horizon, tr.max_abs_r)
        s["entropy_coefficient"][i] = ent
    out = NcData()
    out.add("episode", *declared(KIND, "episode", np.asarray(episodes, np.int64)), coord=True)
    out.add("head", *declared(KIND, "head", np.array(heads)), coord=True)
    return add_samples(out, KIND, env.model, ad, N, v, n_samples, s)
