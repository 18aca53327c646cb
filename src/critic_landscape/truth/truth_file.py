"""The truth file of a run (kind ``truth``): per episode end and batch sample the true action
value and signal of the frozen actor beside the critic's, and per episode their agreement
(docs/truth.md). File I/O at the edge: :func:`truth_data_from_run_file` reads, validates every
argument before any rollout, and returns an :class:`~critic_landscape.files.ncfile.NcData`.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.envs.systems import ACTION_DIM, STATE_DIM, STATE_NAMES, network_input_scale
from critic_landscape.files.io import json_attr
from critic_landscape.files.ncfile import NcData, file_kind, values_in
from critic_landscape.files.runs import (
    RUN_LANDSCAPE_VARIABLES,
    episode_number,
    episode_weights,
    gamma_of,
    read_run,
    resolve_episode,
)
from critic_landscape.files.variables import declared
from critic_landscape.landscape.batch import critic_update_of
from critic_landscape.truth.compare import batch_cosine, halving_change, sign_agreement, value_stats
from critic_landscape.truth.critic import U_C, actor_direction, critic_values
from critic_landscape.truth.defaults import (
    DEFAULT_H,
    DEFAULT_POOL_SEED,
    DEFAULT_POOL_SIZE,
    DEFAULT_STEP_LIMIT,
    DEFAULT_TOL,
)
from critic_landscape.truth.rollout import (
    actor_params,
    discount_horizon,
    plant_params,
    truncation_bound,
)
from critic_landscape.truth.samples import (
    States,
    coverage,
    onpolicy_pool,
    pool_sources,
    probe_states,
    recorded_states,
    subsample,
)
from critic_landscape.truth.values import ACTUATOR, OBJECTIVE_SENSE, true_values

KIND = "truth"
BATCHES = ("own", "probe", "onpolicy")
COVERAGE_QUANTILES = (0.5, 0.9, 1.0)
CONVENTION = (
    "Q(x, u) = sum_k gamma^k r_(k+1), x_0 = x, u_0 = u, u_k = actor(x_k) for k >= 1, r the "
    "run's reinforcement of the state reached (the fixed point J(x(t-1), u(t-1)) = r(t) + "
    "gamma J(x(t), u(t)) of every critic update form); a failure step's r is summed and ends "
    "the sum; truncated once gamma^T < tol"
)


def _check_request(episode: Any, batch: str, probe: Any, pool_runs: Sequence[Any]) -> None:
    if batch not in BATCHES:
        raise CriticLandscapeError(f"unknown batch {batch!r} (known: {', '.join(BATCHES)})")
    if (batch == "probe") != (probe is not None):
        raise CriticLandscapeError("batch 'probe' needs a probe file, and only it takes one")
    if (batch == "onpolicy") != bool(pool_runs):
        raise CriticLandscapeError(
            "batch 'onpolicy' needs the pool's run files (the system's other seeds), and only "
            "it takes them"
        )
    if probe is not None and not Path(probe).exists():
        raise CriticLandscapeError(f"probe file {probe} does not exist")
    if isinstance(episode, bool):
        raise CriticLandscapeError(
            f"episode must be 'final', 'mid', 'all' or an integer, got {episode!r}"
        )


def _episodes(ds: NcData, episode: Any, where: str, fixed_batch: bool) -> list[int]:
    """The episodes asked for: ``all`` (every recorded one), one (final, mid, N) or a list of
    them, in increasing order. The own batch needs each episode recorded (its states are the
    episode's steps), a fixed batch (probe, onpolicy) only the episode's end weights; an episode
    that does not qualify is refused by name."""
    if isinstance(episode, str) and episode == "all":
        recorded = set(np.unique(values_in(ds, "record_episode")).tolist())
        if "recorded_episodes" in ds.attrs:
            recorded &= set(json_attr(ds, "recorded_episodes"))
        if not recorded:
            raise CriticLandscapeError(f"{where}: no recorded episode")
        return sorted(int(e) for e in recorded)
    asked = list(episode) if isinstance(episode, (list, tuple)) else [episode]
    if not asked:
        raise CriticLandscapeError(f"{where}: no episode asked for")
    if not fixed_batch:
        return sorted({resolve_episode(ds, e, where) for e in asked})
    have = set(values_in(ds, "episode").tolist())
    out = set()
    for e in asked:
        ep = episode_number(ds, e, where)
        if ep not in have:
            raise CriticLandscapeError(
                f"{where}: episode {ep} is not in the run (episodes 1..{max(have)})"
            )
        out.add(ep)
    return sorted(out)


def _check_critic(ds: NcData, settings: dict, where: str) -> MLPSpec:
    from critic_landscape.adhdp.setup import critic_spec
    from critic_landscape.files.contracts import spec_from_attrs

    spec = spec_from_attrs(ds.attrs, "critic_spec", where)
    if not isinstance(spec, MLPSpec) or spec != critic_spec(settings):
        raise CriticLandscapeError(
            f"{where}: critic_spec {spec} is not the ADHDP critic its config makes"
        )
    return spec


def _batch_width_check(states: States, spec: MLPSpec, sd: int, what: str) -> None:
    if states.inputs.shape[1] != spec.n_in or states.states.shape[1] != sd:
        raise CriticLandscapeError(
            f"{what}: critic input of width {states.inputs.shape[1]} and state of width "
            f"{states.states.shape[1]}; the critic takes {spec.n_in} inputs, the state has {sd}"
        )
    if states.states.shape[0] == 0:
        raise CriticLandscapeError(f"{what}: no usable states (all failure steps or non-finite)")


def truth_data_from_run_file(
    run_path: str | Path,
    episode: Any = "final",
    batch: str = "own",
    probe: str | Path | None = None,
    pool_runs: Sequence[str | Path] = (),
    records: Sequence[str | Path] = (),
    tol: float = DEFAULT_TOL,
    step_limit: int = DEFAULT_STEP_LIMIT,
    h: float = DEFAULT_H,
    pool_size: int = DEFAULT_POOL_SIZE,
    pool_seed: int = DEFAULT_POOL_SEED,
    probe_size: int | None = None,
) -> NcData:
    """The truth file of an ADHDP run at the end of ``episode`` (final, mid, N, a list of these,
    or all: every recorded episode; the own batch needs each recorded) on ``batch`` (own, probe
    with ``probe``, onpolicy with ``pool_runs``). ``probe_size``: at most that many probe
    states, drawn by ``pool_seed`` (:func:`~critic_landscape.truth.samples.subsample`); None:
    all of them."""
    _check_request(episode, batch, probe, pool_runs)
    if probe_size is not None and (
        batch != "probe" or isinstance(probe_size, bool) or int(probe_size) < 1
    ):
        raise CriticLandscapeError(
            f"probe_size must be a whole number >= 1 and only with batch 'probe', got "
            f"{probe_size!r} with batch {batch!r}"
        )
    where = f"run file {run_path}"
    if file_kind(run_path, "run file") != "run":
        raise CriticLandscapeError(
            f"{where} is no ADHDP run file: the truth rolls out ADHDP actors"
        )
    ds = read_run(run_path, records, (*RUN_LANDSCAPE_VARIABLES, "actor_weights"))
    settings = json_attr(ds, "config")
    model = settings["model"]
    sd = STATE_DIM[model]
    spec = _check_critic(ds, settings, where)
    gamma = gamma_of(ds, where)
    horizon = discount_horizon(gamma, tol, step_limit)
    if not (h > 0.0):
        raise CriticLandscapeError(f"the difference step h must be positive, got {h}")
    episodes = _episodes(ds, episode, where, fixed_batch=batch != "own")
    weights = {ep: (episode_weights(ds, "actor", ep, where)[2],
                    episode_weights(ds, "critic", ep, where)[2]) for ep in episodes}  # fmt: skip
    system = str(ds.attrs.get("system", model))
    attrs: dict[str, Any] = {}
    fixed: States | None = None
    if batch == "probe":
        from critic_landscape.comparable.probe_file import check_probe_for_run, read_probe

        pr = read_probe(probe)
        check_probe_for_run(pr, ds.attrs, spec, f"probe file {probe}")
        fixed = probe_states(pr)
        _batch_width_check(fixed, spec, sd, f"probe file {probe}")
        attrs.update(batch_source=str(probe), batch_sha256=pr.attrs["sha256"])
        if probe_size is not None:
            fixed = subsample(fixed, int(probe_size), pool_seed)
            attrs.update(probe_sample_size=int(probe_size), probe_sample_seed=int(pool_seed))
    elif batch == "onpolicy":
        sources = pool_sources(pool_runs, system, spec.n_in, own_path=run_path)
        pool = onpolicy_pool(sources, int(ds.attrs.get("seed", -1)), pool_size, pool_seed)
        fixed = States(pool.states, pool.inputs)
        _batch_width_check(fixed, spec, sd, "the on-policy pool")
        own_all = recorded_states(ds)
        dist, spacing = coverage(own_all.inputs, pool.inputs)
        attrs.update(
            batch_sha256=pool.sha256,
            pool_seeds=json.dumps(sorted(int(s) for s in sources if s != int(ds.attrs.get("seed", -1)))),
            pool_size=int(pool.states.shape[0]),
            pool_draw_seed=int(pool_seed),
        )  # fmt: skip
    own = {ep: recorded_states(ds, [ep]) for ep in episodes} if fixed is None else {}
    for ep, st in own.items():
        _batch_width_check(st, spec, sd, f"{where}: episode {ep}'s recorded steps")

    # --- the work: rollouts and the critic, per episode end ---
    from critic_landscape.adhdp.training import kernel_settings

    cfg = kernel_settings(settings)
    plant = plant_params(settings)
    scale = network_input_scale(settings)
    actuator = ACTUATOR[model]
    sense = OBJECTIVE_SENSE[model]
    per_ep = []
    for ep in episodes:
        wa, wc = weights[ep]
        st = fixed if fixed is not None else own[ep]
        theta = actor_params(settings, wa)
        u, tr = true_values("adhdp", plant, "actor", theta, st.states, gamma, horizon,
                            actuator, h)  # fmt: skip
        inputs = np.ascontiguousarray(np.concatenate([st.states / scale, u], axis=1))
        J, dJdu = critic_values(np.ascontiguousarray(wc, np.float64), cfg, inputs)
        per_ep.append((st.states, u, tr, J, dJdu))
    out = _dataset(episodes, per_ep, model, sense, gamma, horizon, actuator)
    if batch == "onpolicy":
        q = np.asarray(COVERAGE_QUANTILES)
        out.add("quantile", *declared(KIND, "quantile", q), coord=True)
        out.add("coverage_distance", *declared(KIND, "coverage_distance", np.quantile(dist, q)))
        out.add("pool_spacing", *declared(KIND, "pool_spacing", np.quantile(spacing, q)))
    out.attrs.update(
        {
            "system": system,
            "model": model,
            "seed": int(ds.attrs.get("seed", -1)),
            "batch": batch,
            **attrs,
            "critic_update": critic_update_of(ds, where),
            "gamma": gamma,
            "tolerance": float(tol),
            "step_limit": int(step_limit),
            "horizon": int(horizon),
            "difference_step": float(h) if actuator == "continuous" else float("nan"),
            "actuator": actuator,
            "objective_sense": sense,
            "u_c": U_C,
            "convention": CONVENTION,
            "run_file": str(run_path),
            "episode_request": str(episode),
            # the run's mid and final episodes, so that a figure can name them
            **{k: int(ds.attrs[k]) for k in ("mid_episode", "final_episode") if k in ds.attrs},
            "diverged": int(ds.attrs.get("diverged", 0)),
            "success": int(ds.attrs.get("success", 0)),
        }
    )
    return out


def _dataset(
    episodes: list[int], per_ep: list, model: str, sense: float, gamma: float, horizon: int,
    actuator: str,
) -> NcData:  # fmt: skip
    """The truth file's variables from each episode's (states, u, Truth, J, dJ/du)."""
    E = len(episodes)
    N = max(p[0].shape[0] for p in per_ep)
    sd, ad = STATE_DIM[model], ACTION_DIM[model]

    def pad(shape_tail: tuple = ()) -> np.ndarray:
        return np.full((E, N, *shape_tail), np.nan)

    v = {k: pad() for k in ("Q", "J", "rollout_steps", "rollout_failed", "signal_jump")}
    v.update({k: pad((ad,)) for k in ("Q_plus", "Q_minus", "true_signal", "true_signal_half",
                                      "dJ_du", "actor_direction", "improvement_direction",
                                      "sample_action")})  # fmt: skip
    v["sample_state"] = pad((sd,))
    s = {k: np.full(E, np.nan) for k in (
        "pearson", "spearman", "bias", "rmse", "rmse_relative", "q_std", "signal_cosine",
        "actor_cosine", "failure_share", "jump_share", "truncation_bound", "halving_change")}  # fmt: skip
    s.update({k: np.full((E, ad), np.nan) for k in (
        "signal_agreement", "signal_strict_share", "actor_agreement", "actor_strict_share")})  # fmt: skip
    n_samples = np.zeros(E, np.int64)
    for i, (x, u, tr, J, dJdu) in enumerate(per_ep):
        n = x.shape[0]
        n_samples[i] = n
        d_a = actor_direction(J, dJdu)
        improve = sense * tr.signal
        for name, val in (("Q", tr.q), ("J", J), ("rollout_steps", tr.steps),
                          ("rollout_failed", tr.failed), ("signal_jump", tr.jump),
                          ("Q_plus", tr.q_plus),
                          ("Q_minus", tr.q_minus), ("true_signal", tr.signal),
                          ("true_signal_half", tr.signal_half), ("dJ_du", dJdu),
                          ("actor_direction", d_a), ("improvement_direction", improve),
                          ("sample_action", u), ("sample_state", x)):  # fmt: skip
            v[name][i, :n] = val
        vs = value_stats(J, tr.q)
        for name in ("pearson", "spearman", "bias", "rmse", "rmse_relative", "q_std"):
            s[name][i] = getattr(vs, name)
        s["signal_agreement"][i], s["signal_strict_share"][i] = sign_agreement(dJdu, tr.signal)
        s["actor_agreement"][i], s["actor_strict_share"][i] = sign_agreement(d_a, improve)
        if actuator == "continuous":
            s["signal_cosine"][i] = batch_cosine(dJdu, tr.signal)
            s["actor_cosine"][i] = batch_cosine(d_a, improve)
            s["halving_change"][i] = halving_change(tr.signal, tr.signal_half)
        s["failure_share"][i] = float(np.mean(tr.failed))
        s["jump_share"][i] = float(np.mean(tr.jump))
        s["truncation_bound"][i] = truncation_bound(gamma, horizon, tr.max_abs_r)
    out = NcData()
    out.add("episode", *declared(KIND, "episode", np.asarray(episodes, np.int64)), coord=True)
    return add_samples(out, KIND, model, ad, N, v, n_samples, s)


def add_samples(
    out: NcData, kind: str, model: str, ad: int, n: int, per_sample: dict, n_samples: np.ndarray,
    per_episode: dict,
) -> NcData:  # fmt: skip
    """``out`` (a truth or off-policy truth file of ``kind``, its episode coordinate and any
    other set) with the sample, state and action coordinates, the per-sample variables
    (``sample_state`` among them, given the model's state units), ``n_samples`` and the
    per-episode statistics."""
    from critic_landscape.envs.systems import STATE_UNITS

    out.add("sample", *declared(kind, "sample", np.arange(n)), coord=True)
    out.add("state_dim", *declared(kind, "state_dim", np.array(STATE_NAMES[model])), coord=True)
    names = ["u"] if ad == 1 else [f"u{k + 1}" for k in range(ad)]
    out.add("action_dim", *declared(kind, "action_dim", np.array(names)), coord=True)
    per_sample = dict(per_sample)
    units = " or ".join(dict.fromkeys(STATE_UNITS[model]))
    out.add("sample_state", *declared(kind, "sample_state", per_sample.pop("sample_state"),
                                      units=units, state_units=json.dumps(STATE_UNITS[model])))  # fmt: skip
    for name, val in per_sample.items():
        out.add(name, *declared(kind, name, val))
    out.add("n_samples", *declared(kind, "n_samples", n_samples))
    for name, val in per_episode.items():
        out.add(name, *declared(kind, name, val))
    return out
