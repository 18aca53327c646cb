"""Synthetic run, PD and landscape datasets in exactly the file contracts of docs/architecture.md.

They let the figures (critic_landscape.figures) and tables be tested without training anything.
Values are smooth and plausible (a pole that wobbles, a loss bowl with a path spiralling into
it) so that a figure made from them can be looked at, but nothing here is physics.
"""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from critic_landscape.config import resolve_settings
from critic_landscape.io import write_netcdf

SPECS = {
    "cartpole": {
        "critic": {
            "n_in": 5,
            "n_hidden": 6,
            "n_out": 1,
            "bias": False,
            "activation": "bipolar",
            "output": "linear",
        },
        "actor": {
            "n_in": 4,
            "n_hidden": 4,
            "n_out": 1,
            "bias": False,
            "activation": "bipolar",
            "output": "bipolar",
        },
        "state_dim": 4,
        "action_dim": 1,
        "settings": {
            "model": "cartpole",
            "dt": 0.02,
            "force": 10.0,
            "max_steps": 300,
            "theta_limit_deg": 12.0,
            "x_limit": 2.4,
            "gamma": 0.95,
        },
    },
    "spacecraft": {
        "critic": {
            "n_in": 9,
            "n_hidden": 10,
            "n_out": 1,
            "bias": True,
            "activation": "bipolar",
            "output": "linear",
        },
        "actor": {
            "n_in": 6,
            "n_hidden": 10,
            "n_out": 3,
            "bias": True,
            "activation": "bipolar",
            "output": "bipolar",
        },
        "state_dim": 6,
        "action_dim": 3,
        "settings": {
            "model": "spacecraft",
            "dt": 0.01,
            "torque_scale": 1.0,
            "max_steps": 300,
            "theta_limit": 1.0,
            "omega_limit": 1.0,
            "gamma": 0.95,
        },
    },
}


def _n_params(spec: dict) -> int:
    n = spec["n_hidden"] * spec["n_in"] + spec["n_out"] * spec["n_hidden"]
    return n + (spec["n_hidden"] + spec["n_out"] if spec["bias"] else 0)


def make_run(
    model: str = "cartpole",
    episodes: int = 12,
    seed: int = 0,
    system: str | None = None,
    success: bool = True,
) -> xr.Dataset:
    """A run dataset: episode-end weights, per-step logs and records of the mid and final episodes."""
    rng = np.random.default_rng(seed)
    spec = SPECS[model]
    settings = resolve_settings(
        model,
        overrides={"episodes": episodes, "max_steps": 300, "mid_episode": max(1, episodes // 2)},
    )
    max_steps = settings["max_steps"]
    nc, na = _n_params(spec["critic"]), _n_params(spec["actor"])
    ep = np.arange(1, episodes + 1)
    # Weights converge towards a fixed point along two dominant directions.
    target = rng.normal(size=nc)
    d1, d2 = rng.normal(size=nc), rng.normal(size=nc)
    decay = np.exp(-ep / (episodes / 3))[:, None]
    critic = (
        target
        + 2.0 * decay * d1
        + 0.6 * decay * np.sin(ep)[:, None] * d2
        + 0.02 * rng.normal(size=(episodes, nc))
    )
    actor = rng.normal(size=(episodes, na)) * 0.1 + np.linspace(0, 1, episodes)[:, None]
    length = np.minimum(max_steps, (20 + 300 * (ep / episodes) ** 2).astype(int))
    if success:
        length[-1] = max_steps
    failed = (length < max_steps).astype(np.int8)
    steps = int(length.sum())
    step_episode = np.repeat(ep, length)
    t = np.arange(steps)
    critic_loss = 0.5 * (np.exp(-t / (steps / 4)) * (0.2 + 0.1 * np.sin(t / 7.0))) ** 2
    critic_loss[steps // 2] = 0.3  # a spike that the envelope must keep
    dJ_du = np.exp(-t / (steps / 3))[:, None] * np.cos(
        t[:, None] / 11.0 + np.arange(spec["action_dim"])
    )
    mid = settings["mid_episode"]
    rec_eps = sorted({mid, episodes})
    rec_episode, rec_t = [], []
    for e in rec_eps:
        n = int(length[e - 1])
        rec_episode.append(np.full(n, e))
        rec_t.append(np.arange(n))
    rec_episode = np.concatenate(rec_episode)
    rec_t = np.concatenate(rec_t)
    nrec = len(rec_t)
    phase = rec_t * settings["dt"]
    sd = spec["state_dim"]
    amp = 0.05 * (1 + np.arange(sd))
    state = (
        amp
        * np.sin(phase[:, None] * (1.0 + np.arange(sd)) + rec_episode[:, None])
        * np.exp(-phase[:, None] / 3.0)
    )
    next_state = np.roll(state, -1, axis=0)
    action = np.tanh(np.sin(phase[:, None] * 3.0 + np.arange(spec["action_dim"])))
    reward = np.zeros(nrec) if model == "cartpole" else 0.01 * np.sum(state**2, axis=1)
    rec_failed = np.zeros(nrec, dtype=np.int8)
    for e in rec_eps:
        last = np.flatnonzero(rec_episode == e)[-1]
        rec_failed[last] = failed[e - 1]
        if model == "cartpole" and failed[e - 1]:
            reward[last] = -1.0
    ci = spec["critic"]["n_in"]
    critic_input = np.concatenate([state, action], axis=1)[:, :ci]
    # per-step records (contracts.RUN_REQUIRED), drawing nothing from rng: actor weights that
    # end at the episode's end weights, a signed TD error whose 1/2 e^2 is the step's
    # critic_loss, a decaying critic update norm
    first = np.concatenate([[0], np.cumsum(length)[:-1]])  # the step index of each t = 0
    td_error = np.where(rec_t % 2 == 0, 1.0, -1.0) * np.sqrt(
        2.0 * critic_loss[first[rec_episode - 1] + rec_t]
    )
    rec_actor = actor[rec_episode - 1] + 1e-3 * (rec_t - length[rec_episode - 1] + 1)[:, None]
    update_sq = 1e-4 * np.exp(-rec_t / 50.0)
    settings_full = dict(settings)
    ds = xr.Dataset(
        {
            "critic_weights": (("episode", "critic_param"), critic),
            "actor_weights": (("episode", "actor_param"), actor),
            "critic_weights_initial": (("critic_param",), critic[0] + d1),
            "actor_weights_initial": (("actor_param",), actor[0]),
            "episode_length": (("episode",), length.astype(np.int64)),
            "episode_failed": (("episode",), failed),
            "critic_loss": (("step",), critic_loss),
            "dJ_du": (("step", "action_dim"), dJ_du),
            "step_episode": (("step",), step_episode.astype(np.int64)),
            "record_episode": (("record",), rec_episode.astype(np.int64)),
            "record_t": (("record",), rec_t.astype(np.int64)),
            "record_state": (("record", "state_dim"), state),
            "record_action": (("record", "action_dim"), action),
            "record_next_state": (("record", "state_dim"), next_state),
            "record_reward": (("record",), reward),
            "record_failed": (("record",), rec_failed),
            "record_critic_input": (("record", "critic_input"), critic_input),
            "record_prev_critic_input": (
                ("record", "critic_input"),
                np.roll(critic_input, 1, axis=0),
            ),
            "record_actor_weights": (("record", "actor_param"), rec_actor),
            "record_td_error": (("record",), td_error),
            "record_critic_update_sq": (("record",), update_sq),
        },
        coords={"episode": ep},
        attrs={
            "system": system or model,
            "model": model,
            "seed": seed,
            "config": json.dumps(settings_full),
            "episodes_run": episodes,
            "diverged": 0,
            "divergence_reason": "",
            "final_episode": episodes,
            "mid_episode": mid,
            "recorded_episodes": json.dumps(rec_eps),
            "critic_spec": json.dumps(spec["critic"]),
            "actor_spec": json.dumps(spec["actor"]),
            "success": int(bool(success)),
        },
    )
    return ds


def make_pd(duration: float = 20.0, dt: float = 0.01) -> xr.Dataset:
    """A PD-like trajectory: damped attitude, rates and torque (baseline.pd_run's layout)."""
    t = np.arange(int(round(duration / dt)) + 1) * dt
    x0 = np.array([0.08, -0.06, 0.05])
    theta = x0 * np.exp(-t[:, None] / 10.0)
    omega = -theta / 10.0
    torque = -theta - 10.0 * omega
    return xr.Dataset(
        {
            "state": (("time", "state_dim"), np.concatenate([theta, omega], axis=1)),
            "action": (("time", "action_dim"), torque, {"units": "N m"}),
        },
        coords={
            "time": ("time", t, {"units": "s"}),
            "state_dim": ["theta1", "theta2", "theta3", "omega1", "omega2", "omega3"],
            "action_dim": ["M1", "M2", "M3"],
        },
        attrs={"kp": 1.0, "kd": 10.0, "config": json.dumps({"model": "spacecraft", "dt": dt})},
    )


def make_landscape(
    projection: str = "pca",
    resolution: int = 21,
    episodes: int = 12,
    reference_episode: int | None = None,
    system: str = "cartpole",
    seed: int = 0,
    n_params: int = 36,
) -> xr.Dataset:
    """A landscape: a tilted bowl L(alpha, beta) >= 0 and a path spiralling into its centre."""
    rng = np.random.default_rng(seed + 1)
    ep = np.arange(1, episodes + 1)
    r = 1.5 * np.exp(-(ep - 1) / (episodes / 3))
    ang = ep * 0.9
    pa, pb = r * np.cos(ang), 0.4 * r * np.sin(ang)
    ref = int(reference_episode or episodes)
    pa, pb = pa - pa[ref - 1], pb - pb[ref - 1]
    ha = 1.25 * max(np.abs(pa).max(), 1e-3)
    hb = 1.25 * max(np.abs(pb).max(), 1e-3)
    alpha = np.linspace(-ha, ha, resolution)
    beta = np.linspace(-hb, hb, resolution)
    A, B = np.meshgrid(alpha, beta, indexing="ij")
    loss = (
        0.02 + 0.5 * (A / ha) ** 2 + 2.0 * (B / hb) ** 2 + 0.3 * A / ha + 0.1 * np.sin(3 * A / ha)
    )
    loss = loss - loss.min() + 0.01

    def f(a, b):
        return (
            0.02
            + 0.5 * (a / ha) ** 2
            + 2.0 * (b / hb) ** 2
            + 0.3 * a / ha
            + 0.1 * np.sin(3 * a / ha)
        )

    offset = loss.min() - np.min(f(A, B))
    ev = [0.699, 0.257] if projection == "pca" else None
    n_samples = 40
    ds = xr.Dataset(
        {
            "loss": (("alpha", "beta"), loss),
            "path_alpha": (("episode",), pa),
            "path_beta": (("episode",), pb),
            "path_loss": (("episode",), f(pa, pb) + offset + 0.01),
            "path_loss_on_plane": (("episode",), f(pa, pb) + offset),
            "path_offplane": (("episode",), 0.01 * r),
            "direction": (
                ("axis", "critic_param"),
                np.linalg.qr(rng.normal(size=(n_params, 2)))[0].T,
            ),
            "center": (("critic_param",), rng.normal(size=n_params)),
            "reference_input": (("sample", "critic_input"), rng.normal(size=(n_samples, 5))),
            "reference_target": (("sample",), rng.normal(size=n_samples)),
            "reference_prev_input": (("sample", "critic_input"), rng.normal(size=(n_samples, 5))),
            "reference_reward": (("sample",), np.zeros(n_samples)),
            "reference_failed": (("sample",), np.zeros(n_samples, dtype=np.int8)),
        },
        coords={"alpha": alpha, "beta": beta, "episode": ep, "axis": [0, 1]},
        attrs={
            "gamma": 0.95,
            "td_form": "si2001",
            "projection": projection,
            "reference_episode": ref,
            "explained_variance_ratio": ev,
            "system": system,
            "seed": seed,
            "critic_spec": json.dumps(SPECS["cartpole"]["critic"]),
        },
    )
    return ds


def write(ds: xr.Dataset, path, kind: str) -> None:
    """Write a synthetic dataset as the project would (atomic, CF attrs, kind)."""
    write_netcdf(ds, path, kind=kind, title=f"synthetic {kind}")
