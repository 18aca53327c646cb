"""The one generator of synthetic run files of the tests, in the run-file contract of
docs/architecture.md (the variables ``contracts.RUN_REQUIRED`` names, the attributes ``config``,
``critic_spec``, ``actor_spec``, ``mid_episode``, ``final_episode``, ``recorded_episodes``...).

:func:`run_dataset` makes a run dataset, :func:`write_run_dataset` writes one as the trainer does
(``io.write_netcdf(kind="run")``); ``tests/conftest.py`` offers the same as the ``run_file``
fixture. Two styles of run, both smooth and plausible but nothing of physics or training:

- ``style="landscape"`` (the default): critic weights along a curved noisy path, records of the
  mid and final episodes (and ``extra_recorded``) with damped oscillating states, a minimal
  ``config`` (``gamma``, ``episodes``, ``mid_episode``, ``critic_hidden``); the landscape,
  curvature, indices and framework tests read these.
- ``style="training"``: the trainer's settings (``resolve_settings``) and network shapes
  (SPECS), episodes growing longer and the final one lasting ``steps`` when ``success``, a
  critic loss with a spike that an envelope must keep; the figure and table tests read these.

``step_records="random"`` (with ``dt``; :data:`STEP_RUN` holds the pair the trajectory and
state-TD tests use) replaces the per-step records by the trainer's identity with a random TD
error: actor weights moving linearly through each episode, 1/2 e^2 = critic_loss of the step,
a random squared update norm. Without it the per-step records draw nothing from the random
generator (actor weights ending at the episode's end weights, a signed TD error whose 1/2 e^2 is
the step's critic_loss, a decaying critic update norm).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import xarray as xr

from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.files.io import write_netcdf
from critic_landscape.files.ncfile import NcData
from critic_landscape.settings.adhdp import resolve_settings

# style="training": the trainer's default network shapes and settings per model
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

# style="landscape": (critic spec, state_dim, action_dim) per model
SYSTEMS = {
    "spacecraft": (MLPSpec(9, 10, 1, bias=True, activation="bipolar"), 6, 3),
    "cartpole": (MLPSpec(5, 6, 1, bias=False, activation="bipolar"), 4, 1),
}

# the per-step records of the trajectory and state-TD tests: run_dataset(..., **STEP_RUN)
STEP_RUN = {"dt": 0.02, "step_records": "random"}
DEFAULT_STEPS = {"landscape": 200, "training": 300}


def run_dataset(
    model: str = "spacecraft",
    episodes: int = 30,
    steps: int | None = None,
    *,
    seed: int = 0,
    style: str = "landscape",
    system: str | None = None,
    mid: int | None = None,
    extra_recorded: tuple[int, ...] = (),
    critic_update: str | None = None,
    dt: float | None = None,
    step_records: str = "derived",
    success: bool = True,
) -> xr.Dataset:
    """A run dataset obeying the run-file contract (not written).

    model: ``cartpole`` or ``spacecraft`` (the networks' shapes); system: the run's system name
    (default: the model's). steps: the episodes' length (``landscape``) or the horizon
    (``training``; default 300). mid: the mid episode (default episodes // 2). critic_update: the
    TD form of training stored in ``config`` (None: absent from a ``landscape`` run, as in run
    files made before the setting existed; the trainer's default in a ``training`` run). dt: the
    time step stored in ``config`` (None: absent from a ``landscape`` run). success: whether the
    final episode of a ``training`` run lasts the horizon (a ``landscape`` run always succeeds).
    """
    if style not in DEFAULT_STEPS:
        raise ValueError(f"style must be one of {sorted(DEFAULT_STEPS)}, not {style!r}")
    if step_records not in ("derived", "random"):
        raise ValueError(f"step_records must be 'derived' or 'random', not {step_records!r}")
    steps = DEFAULT_STEPS[style] if steps is None else steps
    overrides = {"critic_update": critic_update, "dt": dt}
    overrides = {k: v for k, v in overrides.items() if v is not None}
    if style == "training":
        ds = _training_run(
            model, episodes, steps, seed, system, success, mid, tuple(extra_recorded), overrides
        )
    else:
        if not success:
            raise ValueError('a style="landscape" run always succeeds')
        ds = _landscape_run(
            model, episodes, steps, seed, system, mid, tuple(extra_recorded), overrides
        )
    if step_records == "random":
        ds = _random_step_records(ds, seed)
    return ds


def write_run_dataset(path: str | Path, **kwargs) -> Path:
    """Write :func:`run_dataset` (its keywords) with io.write_netcdf(kind="run")."""
    return write_netcdf(run_dataset(**kwargs), path, kind="run", title="synthetic run for tests")


def to_ncdata(ds: xr.Dataset) -> NcData:
    """The same run as the numpy reader's NcData."""
    out = NcData(attrs=dict(ds.attrs))
    for name, var in ds.variables.items():
        out.add(name, var.dims, var.values, dict(var.attrs), coord=name in ds.coords)
    return out


def _n_params(spec: dict) -> int:
    n = spec["n_hidden"] * spec["n_in"] + spec["n_out"] * spec["n_hidden"]
    return n + (spec["n_hidden"] + spec["n_out"] if spec["bias"] else 0)


def _training_run(
    model: str,
    episodes: int,
    steps: int,
    seed: int,
    system: str | None,
    success: bool,
    mid: int | None,
    extra_recorded: tuple[int, ...],
    overrides: dict,
) -> xr.Dataset:
    """style="training": the trainer's settings and network shapes (SPECS), episodes that grow
    longer as the pole wobbles less, a critic loss with a spike."""
    rng = np.random.default_rng(seed)
    spec = SPECS[model]
    settings = resolve_settings(
        model,
        overrides={
            "episodes": episodes,
            "max_steps": steps,
            "mid_episode": mid or max(1, episodes // 2),
            **overrides,
        },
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
    rec_eps = sorted({mid, episodes, *extra_recorded})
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


def _weight_path(spec: MLPSpec, episodes: int, rng: np.random.Generator) -> np.ndarray:
    """(episodes, P) smooth, curved, noisy trajectory of episode-end weights."""
    P = spec.n_params
    w0 = rng.normal(0.0, 0.5, P)
    w1 = w0 + rng.normal(0.0, 0.5, P)
    bend = rng.normal(0.0, 0.25, P)
    s = 1.0 - np.exp(-3.0 * np.arange(1, episodes + 1) / episodes)
    s = s / s[-1]
    path = w0 + s[:, None] * (w1 - w0) + np.sin(np.pi * s)[:, None] * bend
    return path + 0.01 * rng.normal(size=path.shape)


def _episode_records(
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


def _landscape_run(
    model: str,
    episodes: int,
    steps: int,
    seed: int,
    system: str | None,
    mid: int | None,
    extra_recorded: tuple[int, ...],
    overrides: dict,
) -> xr.Dataset:
    """style="landscape": a smooth curved noisy path of critic weights (SYSTEMS' shapes), the
    first third of the episodes failing at a quarter of ``steps``, the rest ``steps`` long, and
    a minimal ``config``."""
    spec, sdim, adim = SYSTEMS[model]
    rng = np.random.default_rng(seed)
    mid = mid or max(1, episodes // 2)
    weights = _weight_path(spec, episodes, rng)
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
        rec = _episode_records(sdim, adim, int(lengths[ep - 1]), bool(failed_eps[ep - 1]), rng)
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
    config.update(overrides)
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
            "system": system or model,
            "model": model,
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


def _random_step_records(ds: xr.Dataset, seed: int) -> xr.Dataset:
    """step_records="random": the trainer's per-step record variables with a random TD error."""
    rng = np.random.default_rng(seed + 100)
    ep = ds["record_episode"].values.astype(int)
    t = ds["record_t"].values.astype(int)
    length = ds["episode_length"].values.astype(int)
    end = ds["actor_weights"].values
    start = np.vstack([ds["actor_weights_initial"].values[None], end[:-1]])
    frac = ((t + 1) / length[ep - 1])[:, None]
    weights = start[ep - 1] + frac * (end[ep - 1] - start[ep - 1])
    td = rng.normal(0.0, 0.3, ep.size)
    update = rng.random(ep.size) ** 2
    loss = ds["critic_loss"].values.copy()
    loss[(np.cumsum(length) - length)[ep - 1] + t] = 0.5 * td**2  # the trainer's identity
    ds["critic_loss"] = (("step",), loss)
    ds["record_actor_weights"] = (("record", "actor_param"), weights, {"units": "1"})
    ds["record_td_error"] = (("record",), td, {"units": "1"})
    ds["record_critic_update_sq"] = (("record",), update, {"units": "1"})
    return ds
