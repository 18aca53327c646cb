"""The state-TD map: where in state space the Bellman error and the critic's updates fall.

Liu, Guo, Gill (arXiv 2603.14600) bin the states a run visits and ask, per bin, how large the
TD error is and how much of the critic's learning happens there. Every recorded step with a
finite x(t) (``record_next_state``, the state in the step's critic input x_c) is binned on
pairs of state components (cart-pole (theta, theta_dot), (x, x_dot); spacecraft (theta_i,
omega_i)), with per bin:

* live: the mean |e| of ``record_td_error`` (the run's own update, live critic) and the share
  of the total ``record_critic_update_sq`` (squared norm of each step's critic weight change);
* frozen: the same for the frozen centre critic, e_t the residual of the landscape's TD form at
  the centre weights (targets frozen there: the critic match loss is mean_t 1/2 e_t^2) and the
  squared norm of its per-sample gradient e_t de_t/dw.

The per-sample gradient of the one-hidden-layer MLPSpec critic is closed form in numpy
(:func:`mlp_sample_gradients`); a torch.nn.Module critic goes through torch.func.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec, unflatten
from critic_landscape.files.ncfile import NcData, values_in
from critic_landscape.files.runs import episode_weights, gamma_of, resolve_episode
from critic_landscape.files.variables import cf_attrs, declared
from critic_landscape.framework.tbw_trajectory import (
    check_step_records,
    read_run_steps,
    record_order,
)
from critic_landscape.landscape.batch import (
    Critic,
    ReferenceBatch,
    check_td_form,
    check_td_form_request,
    critic_update_of,
    resolve_td_form,
)
from critic_landscape.landscape.loss import reference_batch
from critic_landscape.landscape.mlp_numpy import ACT_SCALE, CHUNK_FLOATS
from critic_landscape.settings.checks import whole_number

if TYPE_CHECKING:
    import xarray as xr

DEFAULT_BINS = 25
# State components of the known models: (name, UDUNITS units), in the run's state order.
MODEL_STATES = {
    "cartpole": (("theta", "rad"), ("theta_dot", "rad s-1"), ("x", "m"), ("x_dot", "m s-1")),
    "spacecraft": (
        ("theta1", "rad"),
        ("theta2", "rad"),
        ("theta3", "rad"),
        ("omega1", "rad s-1"),
        ("omega2", "rad s-1"),
        ("omega3", "rad s-1"),
    ),
}
# Each angle with its rate; other models pair state i with state i + n/2.
MODEL_PAIRS = {"cartpole": ((0, 1), (2, 3)), "spacecraft": ((0, 3), (1, 4), (2, 5))}


def check_bins(bins: Any) -> int:
    """Bins per pair axis: an integer >= 2."""
    return whole_number(bins, "bins", 2)


def state_labels(ds: NcData | xr.Dataset, n_state: int) -> tuple[list[str], list[str]]:
    """(names, units) of the state components: the run's ``state_dim`` coordinate and the
    ``component_units`` of ``record_next_state`` where present, else the model's, else x1.. / 1."""
    model = str(ds.attrs.get("model", ""))
    known = MODEL_STATES.get(model)
    known = known if known is not None and len(known) == n_state else None
    names = [n for n, _ in known] if known else [f"x{i + 1}" for i in range(n_state)]
    units = [u for _, u in known] if known else ["1"] * n_state
    if "state_dim" in ds.variables and values_in(ds, "state_dim").shape == (n_state,):
        names = [str(v) for v in values_in(ds, "state_dim")]
    stated = ds.variables["record_next_state"].attrs.get("component_units")
    if stated is not None:
        try:
            parsed = json.loads(stated) if isinstance(stated, str) else list(stated)
        except json.JSONDecodeError:
            parsed = None
        if isinstance(parsed, list) and len(parsed) == n_state:
            units = [str(u) for u in parsed]
    return names, units


def state_pairs(
    model: str, names: Sequence[str], pairs: Sequence[tuple[Any, Any]] | None = None
) -> list[tuple[int, int]]:
    """State index pairs (x, y) to bin: ``pairs`` (indices or names) or the model's default."""
    n = len(names)
    if pairs is None:
        if model in MODEL_PAIRS and n == len(MODEL_STATES[model]):
            return [tuple(p) for p in MODEL_PAIRS[model]]
        if n < 2 or n % 2:
            raise CriticLandscapeError(
                f"a {model!r} state of {n} components has no default pairs: give pairs"
            )
        return [(i, i + n // 2) for i in range(n // 2)]

    def index(v: Any) -> int:
        if isinstance(v, str):
            if v not in names:
                raise CriticLandscapeError(f"unknown state {v!r} (states: {', '.join(names)})")
            return list(names).index(v)
        if isinstance(v, (int, np.integer)) and not isinstance(v, bool) and 0 <= v < n:
            return int(v)
        raise CriticLandscapeError(f"a pair names a state by name or index 0..{n - 1}, got {v!r}")

    out = []
    for p in pairs:
        if len(p) != 2:
            raise CriticLandscapeError(f"a pair has two states, got {p!r}")
        i, j = index(p[0]), index(p[1])
        if i == j:
            raise CriticLandscapeError(f"a pair needs two different states, got {p!r}")
        out.append((i, j))
    if not out:
        raise CriticLandscapeError("pairs is empty")
    return out


def bin_edges(values: np.ndarray, bins: int) -> np.ndarray:
    """``bins + 1`` equal-width edges spanning the finite values (a point-like range: +-0.5)."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        raise CriticLandscapeError("no finite values to bin")
    lo, hi = float(v.min()), float(v.max())
    if hi == lo:
        lo, hi = lo - 0.5, hi + 0.5
    return np.linspace(lo, hi, bins + 1)


def bin_index(values: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Bin of each value: [e_k, e_k+1), the last bin closed (numpy.histogram's rule)."""
    k = np.searchsorted(edges, values, side="right") - 1
    return np.clip(k, 0, edges.size - 2)


def mlp_sample_gradients(
    spec: MLPSpec, weights: np.ndarray, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """J (N,) and its per-sample gradient dJ/dw (N, P) of an MLPSpec at weights (P,), closed form.

    With z = W1 x + b1, h = tanh(k z), o = w2 . h + b2, J = psi(o): dJ/dw2 = psi' h, dJ/db2 =
    psi', dJ/dz = psi' w2 k (1 - h^2), dJ/db1 = dJ/dz, dJ/dW1 = dJ/dz x^T (flat layout of
    :mod:`critic_landscape.adhdp.networks`).
    """
    if spec.n_out != 1:
        raise CriticLandscapeError(f"a critic has one output, this MLPSpec has {spec.n_out}")
    w = np.asarray(weights, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    if w.shape != (spec.n_params,) or x.ndim != 2 or x.shape[1] != spec.n_in:
        raise CriticLandscapeError(
            f"the critic takes weights ({spec.n_params},) and inputs (N, {spec.n_in}), got "
            f"{w.shape} and {x.shape}"
        )
    W1, b1, W2, b2 = unflatten(spec, w)
    k = ACT_SCALE[spec.activation]
    h = np.tanh(k * (x @ W1.T + b1))
    o = h @ W2[0] + b2[0]
    if spec.output == "linear":
        J, slope = o, np.ones_like(o)
    else:
        ko = ACT_SCALE[spec.output]
        J = np.tanh(ko * o)
        slope = ko * (1.0 - J * J)
    dz = slope[:, None] * W2[0] * (k * (1.0 - h * h))
    G = np.empty((x.shape[0], spec.n_params))
    off = spec.offsets()
    G[:, slice(*off["W1"])] = (dz[:, :, None] * x[:, None, :]).reshape(x.shape[0], -1)
    G[:, slice(*off["W2"])] = slope[:, None] * h
    if spec.bias:
        G[:, slice(*off["b1"])] = dz
        G[:, slice(*off["b2"])] = slope[:, None]
    return J, G


def torch_sample_gradients(
    critic: Critic, weights: np.ndarray, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """J (N,) and dJ/dw (N, P) of any critic (an nn.Module or MLPSpec) by torch.func per sample."""
    import torch
    from torch.func import grad, vmap

    from critic_landscape.landscape.torch_engine import TorchCritic

    net = TorchCritic(critic)
    w = torch.as_tensor(net.check_weights(weights))
    xt = torch.as_tensor(np.asarray(x, dtype=np.float64))

    def one(v, xi):
        return net.output(v, xi[None, :])[0]

    G = vmap(grad(one), in_dims=(None, 0))(w, xt)
    with torch.no_grad():
        J = net.output(w, xt)
    return J.numpy().copy(), G.detach().numpy().copy()


def frozen_td(
    critic: Critic, center: np.ndarray, batch: ReferenceBatch
) -> tuple[np.ndarray, np.ndarray]:
    """(e (N,), |e de/dw|^2 (N,)) of a reference batch at the centre weights (P,).

    e_t = sum_k a_k J_c(input_k,t) - y_t, the batch's residual (its targets frozen at the
    centre, so mean_t 1/2 e_t^2 is the critic match loss there); e_t de_t/dw is the gradient
    of the sample's 1/2 e_t^2, through every J term of the form (both for ``residual``).
    MLPSpec: closed form in numpy; other critics: torch.
    """
    gradients = mlp_sample_gradients if isinstance(critic, MLPSpec) else torch_sample_gradients
    center = np.asarray(center, dtype=np.float64)
    e = -np.asarray(batch.target, dtype=np.float64).copy()
    update_sq = np.empty(batch.n_samples)
    rows = max(64, 4 * CHUNK_FLOATS // max(1, center.size))  # one (rows, P) block: 2 MB
    for s0 in range(0, batch.n_samples, rows):
        sl = slice(s0, min(batch.n_samples, s0 + rows))
        de = None
        for c, x in batch.terms:
            J, G = gradients(critic, center, x[sl])
            e[sl] += c * J
            de = c * G if de is None else de + c * G
        update_sq[sl] = e[sl] ** 2 * np.einsum("np,np->n", de, de)
    return e, update_sq


def binned_maps(
    ix: np.ndarray, iy: np.ndarray, bins: int, td: np.ndarray, update_sq: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(visits, mean |td| (NaN where no finite td), update share (0 where none), total update).

    All (bins, bins) over [x bin, y bin]; non-finite td or update values are left out.
    """
    flat = ix * bins + iy
    size = bins * bins
    visits = np.bincount(flat, minlength=size)
    ok = np.isfinite(td)
    n_td = np.bincount(flat[ok], minlength=size)
    abs_td = np.bincount(flat[ok], weights=np.abs(td[ok]), minlength=size)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_td = np.where(n_td > 0, abs_td / np.maximum(n_td, 1), np.nan)
    ok = np.isfinite(update_sq)
    upd = np.bincount(flat[ok], weights=update_sq[ok], minlength=size)
    total = float(upd.sum())
    share = upd / total if total > 0 else np.zeros(size)
    shape = (bins, bins)
    return visits.reshape(shape), mean_td.reshape(shape), share.reshape(shape), total


def frozen_centre_td(
    run: NcData | xr.Dataset,
    sel: np.ndarray,
    critic: Critic,
    center: np.ndarray,
    td_form: str,
    where: str = "run",
) -> tuple[np.ndarray, np.ndarray, float]:
    """(e_t, |e_t de_t/dw|^2) of the frozen centre critic at the recorded steps ``sel``, one
    reference batch per recorded episode (NaN where a step's inputs are not finite), and the
    run's gamma."""
    rec_ep = values_in(run, "record_episode")[sel].astype(np.int64)
    x = values_in(run, "record_critic_input", ("record", ...))[sel].astype(np.float64)
    xp = values_in(run, "record_prev_critic_input", ("record", ...))[sel].astype(np.float64)
    r = values_in(run, "record_reward")[sel].astype(np.float64)
    f = values_in(run, "record_failed")[sel]
    if isinstance(critic, MLPSpec) and x.shape[1] != critic.n_in:
        raise CriticLandscapeError(
            f"{where}: record_critic_input has {x.shape[1]} entries per step, the critic takes {critic.n_in}"
        )
    gamma = gamma_of(run, where)
    td_frozen = np.full(sel.size, np.nan)
    upd_frozen = np.full(sel.size, np.nan)
    usable = np.all(np.isfinite(x), axis=1) & np.all(np.isfinite(xp), axis=1) & np.isfinite(r)
    for ep in np.unique(rec_ep):
        rows = np.flatnonzero((rec_ep == ep) & usable)
        if rows.size:
            batch = reference_batch(
                critic, center, x[rows], xp[rows], r[rows], f[rows], gamma, td_form
            )
            td_frozen[rows], upd_frozen[rows] = frozen_td(critic, center, batch)
    return td_frozen, upd_frozen, gamma


def pair_maps(
    state: np.ndarray,
    pair_list: Sequence[tuple[int, int]],
    bins: int,
    live: tuple[np.ndarray, np.ndarray],
    frozen: tuple[np.ndarray, np.ndarray],
) -> dict[str, Any]:
    """The binned maps of every state pair: bin edges, visits, mean |e| and update shares of
    the live (``live``: record_td_error, record_critic_update_sq) and the frozen centre critic
    (``frozen``: :func:`frozen_centre_td`), and the total squared updates."""
    td_live, upd_live = live
    td_frozen, upd_frozen = frozen
    n_pairs = len(pair_list)
    maps = {
        k: np.empty((n_pairs, bins, bins))
        for k in ("td_live", "share_live", "td_frozen", "share_frozen")
    }
    visits = np.empty((n_pairs, bins, bins), dtype=np.int64)
    x_edges, y_edges = np.empty((n_pairs, bins + 1)), np.empty((n_pairs, bins + 1))
    totals = {"live": 0.0, "frozen": 0.0}
    for p, (i, j) in enumerate(pair_list):
        x_edges[p], y_edges[p] = bin_edges(state[:, i], bins), bin_edges(state[:, j], bins)
        ix, iy = bin_index(state[:, i], x_edges[p]), bin_index(state[:, j], y_edges[p])
        visits[p], maps["td_live"][p], maps["share_live"][p], totals["live"] = binned_maps(
            ix, iy, bins, td_live, upd_live
        )
        _, maps["td_frozen"][p], maps["share_frozen"][p], totals["frozen"] = binned_maps(
            ix, iy, bins, td_frozen, upd_frozen
        )

    return {
        "x_edges": x_edges,
        "y_edges": y_edges,
        "visits": visits,
        "maps": maps,
        "totals": totals,
    }


def state_td_variables(
    pair_list: Sequence[tuple[int, int]],
    names: Sequence[str],
    units: Sequence[str],
    binned: Mapping[str, Any],
    steps: Mapping[str, np.ndarray],
    td_form: str,
) -> NcData:
    """The state-TD file's variables (attributes to be added): the pairs, their bin edges and
    maps (``binned``: :func:`pair_maps`) and the binned steps (``steps``: step_episode, step_t,
    td_frozen, update_sq_frozen)."""
    x_edges, y_edges, visits = binned["x_edges"], binned["y_edges"], binned["visits"]
    maps = binned["maps"]
    rec_ep, rec_t = steps["step_episode"], steps["step_t"]
    td_frozen, upd_frozen = steps["td_frozen"], steps["update_sq_frozen"]
    out = NcData()
    labels = np.array([f"{names[i]},{names[j]}" for i, j in pair_list])
    out.add("pair", *declared("state_td", "pair", labels), coord=True)
    x_units = [units[i] for i, _ in pair_list]
    y_units = [units[j] for _, j in pair_list]
    for axis, edges, unit_list, idx in (
        ("x", x_edges, x_units, [i for i, _ in pair_list]),
        ("y", y_edges, y_units, [j for _, j in pair_list]),
    ):
        common = unit_list[0] if len(set(unit_list)) == 1 else f"mixed (see {axis}_units)"
        out.add(
            f"{axis}_edge",
            ("pair", f"{axis}_bin_edge"),
            edges,
            cf_attrs(
                common,
                f"{axis} bin edges of each pair (SI units: {axis}_units)",
                component_units=json.dumps(unit_list),
            ),
        )
        out.add(f"{axis}_units", ("pair",), np.array(unit_list), {"long_name": f"units of {axis}"})
        out.add(
            f"{axis}_name",
            ("pair",),
            np.array([names[k] for k in idx]),
            {"long_name": f"state on the {axis} axis"},
        )
        out.add(
            f"{axis}_index",
            ("pair",),
            np.array(idx, dtype=np.int64),
            cf_attrs("1", f"index of the {axis} state in the run's state vector"),
        )
    frozen_e = f"e_t of the {td_form} form at the centre critic weights (targets frozen there)"
    out.add("visits", *declared("state_td", "visits", visits))
    out.add(
        "mean_abs_td_live",
        *declared("state_td", "mean_abs_td_live", maps["td_live"]),
    )
    out.add(
        "update_share_live",
        *declared("state_td", "update_share_live", maps["share_live"]),
    )
    out.add(
        "mean_abs_td_frozen",
        *declared("state_td", "mean_abs_td_frozen", maps["td_frozen"], formula=frozen_e),
    )
    out.add(
        "update_share_frozen",
        *declared("state_td", "update_share_frozen", maps["share_frozen"], formula=frozen_e),
    )
    out.add("step_episode", *declared("state_td", "step_episode", rec_ep))
    out.add("step_t", *declared("state_td", "step_t", rec_t))
    out.add(
        "td_frozen",
        *declared("state_td", "td_frozen", td_frozen, formula=frozen_e),
    )
    out.add(
        "update_sq_frozen",
        *declared("state_td", "update_sq_frozen", upd_frozen),
    )
    return out


def state_td_data(
    run: NcData | xr.Dataset,
    critic: Critic,
    center: np.ndarray,
    td_form: str,
    reference_episode: int,
    bins: int = DEFAULT_BINS,
    pairs: Sequence[tuple[Any, Any]] | None = None,
    where: str = "run",
) -> NcData:
    """The state-TD map of a run read with its records (:func:`read_run_steps`).

    critic: MLPSpec (numpy) or nn.Module (torch); center (P,): the frozen critic's weights (the
    reference episode's end weights); td_form: the concrete form of the frozen residual
    (TD_FORMS); pairs: state pairs by index or name (default: the model's).
    """
    check_step_records(run, where)
    check_td_form(td_form)
    bins = check_bins(bins)
    episodes = values_in(run, "episode")
    whole_number(reference_episode, "reference_episode", None, what="an episode number")
    if int(reference_episode) not in set(episodes.tolist()):
        raise CriticLandscapeError(f"{where}: episode {reference_episode} is not in the run")
    center = np.asarray(center, dtype=np.float64)
    if isinstance(critic, MLPSpec) and center.shape != (critic.n_params,):
        raise CriticLandscapeError(
            f"centre has shape {center.shape}, the critic {critic.n_params} weights"
        )
    if center.ndim != 1 or not np.all(np.isfinite(center)):
        raise CriticLandscapeError("the centre critic weights must be a finite vector")
    order = record_order(run)
    state = values_in(run, "record_next_state", ("record", ...))[order].astype(np.float64)
    finite = np.all(np.isfinite(state), axis=1)
    if not finite.any():
        raise CriticLandscapeError(f"{where}: no recorded step has a finite state")
    sel, state = order[finite], state[finite]
    names, units = state_labels(run, state.shape[1])
    model = str(run.attrs.get("model", "unknown"))
    pair_list = state_pairs(model, names, pairs)
    rec_ep = values_in(run, "record_episode")[sel].astype(np.int64)
    rec_t = values_in(run, "record_t")[sel].astype(np.int64)
    td_live = values_in(run, "record_td_error")[sel].astype(np.float64)
    upd_live = values_in(run, "record_critic_update_sq")[sel].astype(np.float64)

    td_frozen, upd_frozen, gamma = frozen_centre_td(run, sel, critic, center, td_form, where)
    binned = pair_maps(state, pair_list, bins, (td_live, upd_live), (td_frozen, upd_frozen))
    totals = binned["totals"]
    steps = {
        "step_episode": rec_ep,
        "step_t": rec_t,
        "td_frozen": td_frozen,
        "update_sq_frozen": upd_frozen,
    }
    out = state_td_variables(pair_list, names, units, binned, steps, td_form)
    out.attrs.update(
        {
            "td_form": td_form,
            "td_form_requested": td_form,
            "critic_update": critic_update_of(run, where),
            "gamma": gamma,
            "reference_episode": int(reference_episode),
            "bins": bins,
            "binned_state": "record_next_state: x(t), the state in the step's critic input",
            "system": run.attrs.get("system", "unknown"),
            "model": model,
            "seed": int(run.attrs.get("seed", -1)),
            "n_steps": int(sel.size),
            "steps_nonfinite_state": int((~finite).sum()),
            "steps_nonfinite_td_live": int((~np.isfinite(td_live)).sum()),
            "steps_nonfinite_frozen": int((~np.isfinite(td_frozen)).sum()),
            "update_sq_total_live": totals["live"],
            "update_sq_total_frozen": totals["frozen"],
            "recorded_episodes": json.dumps(np.unique(rec_ep).tolist()),
            "final_episode": int(run.attrs.get("final_episode", episodes.max())),
        }
    )
    if isinstance(critic, MLPSpec):
        out.attrs["critic_spec"] = json.dumps(critic.to_dict())
    return out


def state_td_data_from_run_file(
    run_path: str | Path,
    episode: Any = "final",
    td_form: str = "auto",
    bins: int = DEFAULT_BINS,
    records: Sequence[str | Path] = (),
) -> NcData:
    """The state-TD map of a run file, the frozen critic the end weights of ``episode``.

    episode: final, mid or a recorded number; td_form: ``auto`` (the landscape's form for the
    run's critic_update) or a form of TD_FORMS; records: record files added to the run's.
    """
    check_td_form_request(td_form)
    bins = check_bins(bins)
    ds = read_run_steps(run_path, records)
    where = f"run file {run_path}"
    critic_update = critic_update_of(ds, where)
    resolved = resolve_td_form(td_form, critic_update)
    ep = resolve_episode(ds, episode, where)
    spec, _, center = episode_weights(ds, "critic", ep, where)
    out = state_td_data(ds, spec, center, resolved, ep, bins, where=where)
    out.attrs.update(
        {
            "td_form_requested": td_form,
            "reference_episode_label": str(episode),
            "run_file": str(run_path),
        }
    )
    return out
