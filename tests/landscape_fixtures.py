"""Synthetic run files in the exact run-file contract of docs/architecture.md, for landscape tests.

The training code is written in parallel; these files carry everything the landscape relies on:
``critic_weights(episode, critic_param)`` along a smooth noisy path, ``record_*`` arrays for the
recorded episodes, and the attributes ``config`` (with ``gamma``), ``critic_spec``,
``mid_episode``, ``final_episode``, ``recorded_episodes``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
import xarray as xr

from critic_landscape.agents.networks import MLPSpec, load_vector, torch_module
from critic_landscape.io import write_netcdf

SYSTEMS = {
    # name: (critic spec, state_dim, action_dim)
    "spacecraft": (MLPSpec(9, 10, 1, bias=True, activation="bipolar"), 6, 3),
    "cartpole": (MLPSpec(5, 6, 1, bias=False, activation="bipolar"), 4, 1),
}


def weight_path(spec: MLPSpec, episodes: int, rng: np.random.Generator) -> np.ndarray:
    """(episodes, P) smooth, curved, noisy trajectory of episode-end weights."""
    P = spec.n_params
    w0 = rng.normal(0.0, 0.5, P)
    w1 = w0 + rng.normal(0.0, 0.5, P)
    bend = rng.normal(0.0, 0.25, P)
    s = 1.0 - np.exp(-3.0 * np.arange(1, episodes + 1) / episodes)
    s = s / s[-1]
    path = w0 + s[:, None] * (w1 - w0) + np.sin(np.pi * s)[:, None] * bend
    return path + 0.01 * rng.normal(size=path.shape)


def episode_records(
    state_dim: int, action_dim: int, steps: int, failed: bool, rng: np.random.Generator
) -> dict:
    """One episode's record_* rows: damped oscillating states, squashed actions."""
    t = np.arange(steps) * 0.01
    amp = rng.uniform(0.05, 0.5, state_dim)
    omega = rng.uniform(0.5, 3.0, state_dim)
    phase = rng.uniform(0, 2 * np.pi, state_dim)
    state = amp * np.exp(-t[:, None] / 2.0) * np.cos(omega * t[:, None] + phase)
    state = state + 0.01 * rng.normal(size=state.shape)
    next_state = np.vstack([state[1:], state[-1:] * 0.99])
    gain = rng.normal(0.0, 1.0, (state_dim, action_dim))
    action = np.tanh(0.5 * state @ gain)
    critic_input = np.hstack([state, action])
    prev = np.vstack([critic_input[:1], critic_input[:-1]])
    reward = 0.01 * np.sum(state**2, axis=1)
    fail = np.zeros(steps, dtype=np.int8)
    if failed:
        fail[-1] = 1
        reward[-1] = 1.0
    return {
        "t": np.arange(steps),
        "state": state,
        "action": action,
        "next_state": next_state,
        "reward": reward,
        "failed": fail,
        "critic_input": critic_input,
        "prev_critic_input": prev,
    }


def synthetic_run_dataset(
    system: str = "spacecraft",
    episodes: int = 30,
    steps: int = 200,
    mid: int | None = None,
    extra_recorded: tuple[int, ...] = (),
    seed: int = 0,
    critic_update: str | None = None,
) -> xr.Dataset:
    """A run dataset obeying the run-file contract (not written).

    critic_update: the training setting stored in ``config`` (None: absent, as in run files
    made before the setting existed).
    """
    spec, sdim, adim = SYSTEMS[system]
    rng = np.random.default_rng(seed)
    mid = mid or max(1, episodes // 2)
    weights = weight_path(spec, episodes, rng)
    actor_spec = MLPSpec(sdim, 10, adim, bias=True, output="bipolar")
    actor = rng.normal(0, 0.3, (episodes, actor_spec.n_params))
    lengths = np.full(episodes, steps)
    lengths[: episodes // 3] = steps // 4
    failed_eps = (np.arange(1, episodes + 1) <= episodes // 3).astype(np.int8)
    recorded = sorted({mid, episodes, *extra_recorded})
    rows = {
        k: []
        for k in (
            "episode",
            "t",
            "state",
            "action",
            "next_state",
            "reward",
            "failed",
            "critic_input",
            "prev_critic_input",
        )
    }
    for ep in recorded:
        rec = episode_records(sdim, adim, int(lengths[ep - 1]), bool(failed_eps[ep - 1]), rng)
        rows["episode"].append(np.full(lengths[ep - 1], ep))
        for k, v in rec.items():
            rows[k].append(v)
    rows = {k: np.concatenate(v) for k, v in rows.items()}
    n_steps = int(lengths.sum())
    critic_loss = rng.random(n_steps)
    dJ_du = rng.normal(size=(n_steps, adim))
    # per-step records (contracts.RUN_REQUIRED), drawing nothing more from rng: actor weights
    # that end at the episode's end weights, a signed TD error whose 1/2 e^2 is the step's
    # critic_loss, a decaying critic update norm
    first = np.concatenate([[0], np.cumsum(lengths)[:-1]])  # the step index of each t = 0
    rec_ep, rec_t = rows["episode"], rows["t"]
    td_error = np.where(rec_t % 2 == 0, 1.0, -1.0) * np.sqrt(
        2.0 * critic_loss[first[rec_ep - 1] + rec_t]
    )
    rec_actor = actor[rec_ep - 1] + 1e-3 * (rec_t - lengths[rec_ep - 1] + 1)[:, None]
    update_sq = 1e-4 * np.exp(-rec_t / 50.0)
    config = {
        "gamma": 0.95,
        "episodes": episodes,
        "mid_episode": mid,
        "critic_hidden": spec.n_hidden,
    }
    if critic_update is not None:
        config["critic_update"] = critic_update
    ds = xr.Dataset(
        {
            "critic_weights": (("episode", "critic_param"), weights),
            "actor_weights": (("episode", "actor_param"), actor),
            "critic_weights_initial": (("critic_param",), weights[0] - 0.01),
            "actor_weights_initial": (("actor_param",), actor[0]),
            "episode_length": (("episode",), lengths),
            "episode_failed": (("episode",), failed_eps),
            "critic_loss": (("step",), critic_loss),
            "dJ_du": (("step", "action_dim"), dJ_du),
            "step_episode": (("step",), np.repeat(np.arange(1, episodes + 1), lengths)),
            "record_episode": (("record",), rows["episode"]),
            "record_t": (("record",), rows["t"]),
            "record_state": (("record", "state_dim"), rows["state"]),
            "record_action": (("record", "action_dim"), rows["action"]),
            "record_next_state": (("record", "state_dim"), rows["next_state"]),
            "record_reward": (("record",), rows["reward"]),
            "record_failed": (("record",), rows["failed"]),
            "record_critic_input": (("record", "critic_input"), rows["critic_input"]),
            "record_prev_critic_input": (("record", "critic_input"), rows["prev_critic_input"]),
            "record_actor_weights": (("record", "actor_param"), rec_actor),
            "record_td_error": (("record",), td_error),
            "record_critic_update_sq": (("record",), update_sq),
        },
        coords={"episode": np.arange(1, episodes + 1)},
        attrs={
            "system": system,
            "model": system,
            "seed": seed,
            "config": json.dumps(config),
            "episodes_run": episodes,
            "diverged": 0,
            "divergence_reason": "",
            "final_episode": episodes,
            "mid_episode": mid,
            "recorded_episodes": json.dumps(recorded),
            "critic_spec": json.dumps(spec.to_dict()),
            "actor_spec": json.dumps(actor_spec.to_dict()),
            "success": 1,
        },
    )
    return ds


def write_synthetic_run(path: str | Path, **kwargs) -> Path:
    """Write :func:`synthetic_run_dataset` with io.write_netcdf(kind="run")."""
    return write_netcdf(
        synthetic_run_dataset(**kwargs), path, kind="run", title="synthetic run for tests"
    )


def direct_loss(
    spec: MLPSpec, w: np.ndarray, x_pred: np.ndarray, target: np.ndarray, scale: float
) -> float:
    """Critic match loss of one weight vector through the torch twin, independent of the engines."""
    net = load_vector(torch_module(spec, torch.float64), np.asarray(w, dtype=np.float64))
    with torch.no_grad():
        j = net(torch.as_tensor(x_pred, dtype=torch.float64)).reshape(-1).numpy()
    return float(np.mean(0.5 * (scale * j - target) ** 2))


def direct_value(spec: MLPSpec, w: np.ndarray, x: np.ndarray) -> np.ndarray:
    """J (N,) through the torch twin."""
    net = load_vector(torch_module(spec, torch.float64), np.asarray(w, dtype=np.float64))
    with torch.no_grad():
        return net(torch.as_tensor(x, dtype=torch.float64)).reshape(-1).numpy()


def direct_residual_loss(
    spec: MLPSpec,
    w: np.ndarray,
    x: np.ndarray,
    x_prev: np.ndarray,
    reward: np.ndarray,
    gamma: float,
) -> float:
    """mean_t 1/2 (gamma J_w(x_t) - J_w(x_prev_t) + r_t)^2, both J from w, through the torch twin."""
    e = gamma * direct_value(spec, w, x) - direct_value(spec, w, x_prev) + reward
    return float(np.mean(0.5 * e**2))
