"""Online ADHDP training of one system and seed, recorded as a run file (docs/architecture.md).

:func:`train` draws the initial weights from ``np.random.default_rng(seed)``, calls the compiled
episode kernel (:func:`critic_landscape.adhdp.kernels.run_episode`) once per episode, and collects the
episode-end weights, the per-step critic loss and dJ/du, and every step of the recorded episodes
(the final one, ``mid_episode`` and ``snapshot_episodes``). Training is deterministic: the same
settings and seed give bit-identical arrays.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.kernels import (
    ACTIVATION_IDS,
    C_ACT,
    C_ACTION_DIM,
    C_ACTOR_CLIP,
    C_ACTOR_DECAY,
    C_ACTOR_EPOCHS,
    C_ACTOR_HIDDEN,
    C_ACTOR_TOL,
    C_BIAS,
    C_CRITIC_CLIP,
    C_CRITIC_DECAY,
    C_CRITIC_EPOCHS,
    C_CRITIC_HIDDEN,
    C_CRITIC_TOL,
    C_CRITIC_UPDATE,
    C_GAMMA,
    C_LR_ACTOR,
    C_LR_CRITIC,
    C_LR_DECAY,
    C_LR_EVERY,
    C_LR_FLOOR,
    C_LR_FLOOR_BELOW,
    C_LR_START,
    C_MAX_STEPS,
    C_MODEL,
    C_RESCALE_MAX,
    C_SCHEDULE,
    C_STATE_DIM,
    C_TARGET_EVERY,
    C_TARGET_TAU,
    C_WEIGHT_LIMIT,
    CRITIC_UPDATE_IDS,
    MODEL_IDS,
    N_CONFIG,
    OK,
    StepTrace,
    network_shape,
    run_episode,
    step_trace,
)
from critic_landscape.adhdp.record_merge import recorded_list
from critic_landscape.adhdp.run_dataset import record_coords, record_variables, run_dataset
from critic_landscape.adhdp.setup import actor_spec, critic_lr_factor, critic_spec, init_weights
from critic_landscape.envs.systems import (
    ACTION_DIM,
    STATE_DIM,
    initial_state,
    network_input_scale,
    system_params,
)
from critic_landscape.files.io import write_netcdf
from critic_landscape.settings.checks import whole_number

# Stall rule of Si & Wang's code: the last STALL_TRIALS trials all failed with lengths within
# STALL_SPREAD steps of each other.
STALL_TRIALS = 6
STALL_SPREAD = 5

_RECORD_FIELDS = (
    "state",
    "action",
    "next_state",
    "reward",
    "failed",
    "input",
    "prev_input",
    "actor_weights",
    "td_error",
    "update_sq",
)


def kernel_settings(settings: Mapping[str, Any]) -> np.ndarray:
    """The packed float64 settings vector of :mod:`.kernels` from resolved settings."""
    model = settings["model"]
    cfg = np.zeros(N_CONFIG)
    cfg[C_MODEL] = MODEL_IDS[model]
    cfg[C_STATE_DIM] = STATE_DIM[model]
    cfg[C_ACTION_DIM] = ACTION_DIM[model]
    cfg[C_CRITIC_HIDDEN] = settings["critic_hidden"]
    cfg[C_ACTOR_HIDDEN] = settings["actor_hidden"]
    cfg[C_BIAS] = 1.0 if settings["bias"] else 0.0
    cfg[C_ACT] = ACTIVATION_IDS[settings["activation"]]
    cfg[C_GAMMA] = settings["gamma"]
    cfg[C_LR_CRITIC] = settings["lr_critic"]
    cfg[C_LR_ACTOR] = settings["lr_actor"]
    cfg[C_SCHEDULE] = {"constant": 0, "si_wang": 1}[settings["lr_schedule"]]
    cfg[C_LR_START] = settings["lr_start"]
    cfg[C_LR_DECAY] = settings["lr_decay"]
    cfg[C_LR_EVERY] = settings["lr_decay_every"]
    cfg[C_LR_FLOOR] = settings["lr_floor"]
    cfg[C_LR_FLOOR_BELOW] = settings["lr_floor_below"]
    cfg[C_CRITIC_EPOCHS] = settings["critic_epochs"]
    cfg[C_ACTOR_EPOCHS] = settings["actor_epochs"]
    cfg[C_CRITIC_TOL] = settings["critic_tolerance"]
    cfg[C_ACTOR_TOL] = settings["actor_tolerance"]
    cfg[C_RESCALE_MAX] = settings["critic_rescale_max"]
    cfg[C_WEIGHT_LIMIT] = settings["weight_limit"]
    cfg[C_MAX_STEPS] = settings["max_steps"]
    cfg[C_CRITIC_UPDATE] = CRITIC_UPDATE_IDS[settings["critic_update"]]
    cfg[C_TARGET_TAU] = settings["target_critic_tau"]
    cfg[C_TARGET_EVERY] = settings["target_critic_every"]
    cfg[C_CRITIC_CLIP] = settings["critic_grad_clip"]
    cfg[C_CRITIC_DECAY] = settings["critic_weight_decay"]
    cfg[C_ACTOR_CLIP] = settings["actor_grad_clip"]
    cfg[C_ACTOR_DECAY] = settings["actor_weight_decay"]
    return cfg


def _trace_rows(trace: StepTrace, n: int) -> dict[str, np.ndarray]:
    """Copies of the first n rows of the step trace, by record field."""
    return {f: getattr(trace, f)[:n].copy() for f in _RECORD_FIELDS}


def _is_stalled(lengths: list[int], failed: list[bool]) -> bool:
    if len(lengths) < STALL_TRIALS:
        return False
    last = lengths[-STALL_TRIALS:]
    return all(failed[-STALL_TRIALS:]) and max(last) - min(last) <= STALL_SPREAD


def _simulate(
    settings: Mapping[str, Any],
    seed: int,
    n_episodes: int,
    keep: set[int],
    progress: bool = False,
    desc: str = "",
) -> dict[str, Any]:
    """Run up to n_episodes; keep the step records of the episodes in ``keep`` and the last."""
    model = settings["model"]
    sd, ad = STATE_DIM[model], ACTION_DIM[model]
    max_steps = int(settings["max_steps"])
    cspec, aspec = critic_spec(settings), actor_spec(settings)
    rng = np.random.default_rng(seed)
    wc = init_weights(cspec, settings, rng)
    wa = init_weights(aspec, settings, rng)
    wt = wc.copy()  # the target critic (used only when a target setting is on)
    out: dict[str, Any] = {"wc0": wc.copy(), "wa0": wa.copy()}
    cfg = kernel_settings(settings)
    p = system_params(settings)
    scale = network_input_scale(settings)
    s0 = initial_state(settings).astype(np.float64)
    # Two alternating buffers: the last executed episode is always still in one of them.
    buffers = [step_trace(max_steps, sd, ad, aspec.n_params) for _ in range(2)]
    wcs, was, lengths, fails, reinit, losses, dJdus = [], [], [], [], [], [], []
    records: dict[int, dict[str, np.ndarray]] = {}
    since_reinit_len: list[int] = []
    since_reinit_failed: list[bool] = []
    status = OK
    t_global = 0
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_episodes, desc=desc, unit="ep")
    last_buf, last_n = buffers[0], 0
    try:
        for ep in range(1, n_episodes + 1):
            buf = buffers[ep % 2]
            n, failed, status = run_episode(
                wc, wa, wt, cfg, p, scale, s0, critic_lr_factor(settings, ep), t_global, buf
            )
            n, failed, status = int(n), bool(failed), int(status)
            t_global += n
            last_buf, last_n = buf, n
            wcs.append(wc.copy())
            was.append(wa.copy())
            lengths.append(n)
            fails.append(failed)
            with np.errstate(over="ignore"):  # a diverging run's loss may pass float32's range
                losses.append(buf.loss[:n].astype(np.float32))
                dJdus.append(buf.dJdu[:n].astype(np.float32))
            if ep in keep:
                records[ep] = _trace_rows(buf, n)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(steps=n, refresh=False)
            if status != OK:
                reinit.append(False)
                break
            success = n == max_steps and not failed
            if settings["stop_at_success"] and success:
                reinit.append(False)
                break
            since_reinit_len.append(n)
            since_reinit_failed.append(failed)
            stalled = settings["reinit_on_stall"] and _is_stalled(
                since_reinit_len, since_reinit_failed
            )
            reinit.append(bool(stalled))
            if stalled:  # re-draw both networks from the same generator: deterministic
                wc[:] = init_weights(cspec, settings, rng)
                wa[:] = init_weights(aspec, settings, rng)
                wt[:] = wc
                since_reinit_len.clear()
                since_reinit_failed.clear()
    finally:
        if bar is not None:
            bar.close()
    episodes_run = len(lengths)
    records.setdefault(episodes_run, _trace_rows(last_buf, last_n))
    out.update(
        wc=np.asarray(wcs),
        wa=np.asarray(was),
        lengths=np.asarray(lengths, dtype=np.int64),
        failed=np.asarray(fails, dtype=np.int8),
        reinit=np.asarray(reinit, dtype=np.int8),
        loss=np.concatenate(losses),
        dJdu=np.concatenate(dJdus),
        records=records,
        status=status,
        episodes_run=episodes_run,
    )
    return out


def warm_kernel(settings: Mapping[str, Any]) -> dict[str, Any]:
    """Compile the training kernel for the network shape of ``settings`` (or load it from
    numba's on-disk cache) by running one episode of it; returns the shape.

    numba compiles each shape once per machine (docs/benchmarks.md B2); run before the training jobs (rule
    kernel), so that two jobs started together do not both compile the same shape. The
    returned record holds no time (rule kernel's benchmark has it), so it is the same bytes on
    every run.
    """
    _simulate({**settings, "episodes": 1}, 0, 1, set())
    return {
        "model": settings["model"],
        "network_shape": [float(v) for v in network_shape(kernel_settings(settings))],
    }


def train(
    settings: Mapping[str, Any], seed: int, system: str | None = None, progress: bool = False
) -> xr.Dataset:
    """Train ADHDP online on ``settings`` (from settings.adhdp.resolve_settings) with ``seed``.

    Returns the run dataset of docs/architecture.md. A diverging run (non-finite weights or
    state, or |w| > weight_limit) stops at that step and is recorded up to it (attrs
    ``diverged = 1``, ``divergence_reason``); it never raises. If the run ends before
    ``mid_episode`` (divergence or stop_at_success), ``mid`` resolves to
    ceil(episodes_run / 2), whose steps are recorded by re-running the (deterministic) training
    up to that episode.
    """
    whole_number(seed, "seed")
    settings = dict(settings)
    system = system or settings["model"]
    mid = settings.get("mid_episode")  # None (not resolved): resolve_settings' episodes // 2 rule
    mid = int(mid) if mid is not None else max(1, int(settings["episodes"]) // 2)
    keep = {mid, *map(int, settings["snapshot_episodes"])}
    every = int(settings.get("record_every", 0) or 0)
    if every > 0:
        keep |= set(range(every, int(settings["episodes"]) + 1, every))
    run = _simulate(settings, int(seed), int(settings["episodes"]), keep, progress, desc=system)
    episodes_run = run["episodes_run"]
    records = run["records"]
    if episodes_run < mid:
        mid = math.ceil(episodes_run / 2)
        if mid not in records:
            again = _simulate(settings, int(seed), mid, {mid})
            # the re-run must retrace the first run exactly (training is deterministic)
            if not np.array_equal(again["wc"][-1], run["wc"][mid - 1]):
                raise RuntimeError("re-run to the mid episode did not reproduce the training")
            records[mid] = again["records"][mid]
    recorded = sorted(e for e in records if e <= episodes_run)
    return run_dataset(settings, int(seed), system, run, recorded, mid)


def write_run(ds: xr.Dataset, path: str | Path) -> Path:
    """Write a run atomically, per-step and record variables zlib-compressed."""
    ds = ds.copy()
    for name in ds.data_vars:
        if ds[name].dtype != object:
            ds[name].encoding.update(zlib=True, complevel=4, shuffle=True)
    title = f"ADHDP training run: {ds.attrs.get('system', '?')} seed {ds.attrs.get('seed', '?')}"
    return write_netcdf(ds, path, kind="run", title=title)


# --- recording episodes of a finished run --------------------------------------------------------


def record_episodes(
    settings: Mapping[str, Any], seed: int, episodes: Sequence[int], run: xr.Dataset
) -> xr.Dataset:
    """Every step of ``episodes`` of a finished run, by replaying its deterministic training.

    run: the run dataset that :func:`train` made from ``settings`` and ``seed``. Episodes it did
    not reach are skipped, and so are the ones it recorded already. The replay is checked to
    reproduce the run's episode-end critic and actor weights and episode lengths bit for bit
    (training is deterministic), else CriticLandscapeError. Returns a record dataset: the
    ``record_*`` variables of docs/architecture.md with attributes ``system``, ``seed``,
    ``recorded_episodes`` and ``requested_episodes``; :func:`with_records` merges it into
    the run.
    """
    requested = sorted({int(e) for e in episodes})
    if any(e < 1 for e in requested):
        raise CriticLandscapeError(f"episodes are 1-based, got {requested}")
    if int(run.attrs["seed"]) != int(seed) or run.attrs["model"] != settings["model"]:
        raise CriticLandscapeError(
            f"run of {run.attrs['model']} seed {run.attrs['seed']} is not the training of "
            f"{settings['model']} seed {seed}"
        )
    reached = int(run.attrs["episodes_run"])
    have = set(recorded_list(run.attrs))
    wanted = [e for e in requested if e <= reached and e not in have]
    records: dict[int, dict[str, np.ndarray]] = {}
    if wanted:
        again = _simulate(settings, int(seed), wanted[-1], set(wanted))
        n = again["episodes_run"]
        same = (
            n == wanted[-1]
            and np.array_equal(again["lengths"], run["episode_length"].values[:n])
            and np.array_equal(again["wc"], run["critic_weights"].values[:n], equal_nan=True)
            and np.array_equal(again["wa"], run["actor_weights"].values[:n], equal_nan=True)
        )
        if not same:
            raise CriticLandscapeError(
                f"replaying {run.attrs.get('system', settings['model'])} seed {seed} did not "
                "reproduce the run's episode-end weights: the settings differ from the run's"
            )
        records = {e: again["records"][e] for e in wanted}
    model = settings["model"]
    if wanted:
        variables = record_variables(model, records, wanted)
    else:  # zero-length variables of the right shapes, from an episode of no steps
        n_actor = actor_spec(settings).n_params
        empty = _trace_rows(step_trace(0, STATE_DIM[model], ACTION_DIM[model], n_actor), 0)
        variables = record_variables(model, {0: empty}, [0])
    ds = xr.Dataset(variables, coords=record_coords(model))
    ds.attrs.update(
        system=run.attrs.get("system", model),
        model=model,
        seed=int(seed),
        recorded_episodes=json.dumps(wanted),
        requested_episodes=json.dumps(requested),
    )
    return ds


def write_records(ds: xr.Dataset, path: str | Path) -> Path:
    """Write a record dataset of :func:`record_episodes` atomically, zlib-compressed."""
    ds = ds.copy()
    for name in ds.data_vars:
        ds[name].encoding.update(zlib=True, complevel=4, shuffle=True)
    title = f"recorded episodes: {ds.attrs.get('system', '?')} seed {ds.attrs.get('seed', '?')}"
    return write_netcdf(ds, path, kind="record", title=title)
