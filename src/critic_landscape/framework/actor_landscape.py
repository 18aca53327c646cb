"""The actor loss landscape under a frozen critic (Liu, Guo, Gill, arXiv 2603.14600).

``L_a(theta) = mean_t 1/2 (J_frozen([s_t, pi_theta(s_t)]) - U_c)^2`` over a plane in actor
weight space: s_t are the reference episode's recorded actor inputs (the scaled states
``record_critic_input[:, :state_dim]`` of its finite steps), the critic is frozen at that
episode's end weights, and the plane is centred at its end actor weights, through the
episode-end actor weights of the whole run (pca, random or filter directions).

:func:`actor_landscape_data` builds the file's contents as numpy arrays (kind
``actor_landscape``, the critic landscape's layout, so that ``landscape.indices`` and the figures
read it), :func:`actor_landscape_data_from_run_file` from a run file, with netCDF4 alone: the
job imports neither torch nor xarray for MLPSpec networks. The engines are in
:mod:`critic_landscape.framework.actor_engine`.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.comparable.probe_file import check_probe_for_run, read_probe
from critic_landscape.files.ncfile import NcData, values_in
from critic_landscape.files.runs import (
    RUN_LANDSCAPE_VARIABLES,
    episode_number,
    episode_weights,
    read_run,
    resolve_episode,
)
from critic_landscape.files.variables import cf_attrs, declared_attrs
from critic_landscape.framework.actor_engine import (
    ACTOR_LOSS_FORMULA,
    Net,
    actor_plane_hessian,
    actor_plane_loss,
    actor_weight_loss,
    check_actor_engine,
    check_states,
    check_u_c,
    pick_actor_engine,
)
from critic_landscape.landscape.grid import (
    DEFAULT_MARGIN,
    DEFAULT_MIN_ASPECT,
    DEFAULT_RESOLUTION,
    check_margin,
    check_resolution,
    grid_half_extents,
    symmetric_axis,
)
from critic_landscape.landscape.projection import Plane, project, random_plane
from critic_landscape.landscape.run_landscape import make_plane
from critic_landscape.settings.checks import whole_number

if TYPE_CHECKING:
    import xarray as xr

ACTOR_LANDSCAPE_KIND = "actor_landscape"
KIND = ACTOR_LANDSCAPE_KIND
ACTOR_PROJECTIONS = ("pca", "random", "filter")


def check_actor_projection(projection: str) -> str:
    """Raise unless ``projection`` is one of ACTOR_PROJECTIONS (``hessian`` is refused by name)."""
    if projection == "hessian":
        raise CriticLandscapeError(
            "the hessian projection is not available for the actor landscape "
            f"(use one of {', '.join(ACTOR_PROJECTIONS)})"
        )
    if projection not in ACTOR_PROJECTIONS:
        raise CriticLandscapeError(
            f"unknown actor landscape projection {projection!r} (known: {', '.join(ACTOR_PROJECTIONS)})"
        )
    return projection


def make_actor_plane(
    projection: str, spec: MLPSpec | Any, center: np.ndarray, weights: np.ndarray, seed: int = 0
) -> Plane:
    """The actor plane named ``projection`` (pca, random, filter) through ``center`` (P,).

    spec: the actor's MLPSpec (or a torch module / parameter shapes, for filter); weights: the
    episode-end actor weights (E, P) whose PCA makes the pca plane (non-finite rows dropped).
    """
    check_actor_projection(projection)
    if projection == "pca":
        w = np.asarray(weights, dtype=np.float64)
        w = w[np.all(np.isfinite(w), axis=1)]
        if w.shape[0] < 2 or not np.any(np.ptp(w, axis=0) > 0):
            # A run whose actor never moved (a critic that diverged at once) has no principal
            # axes: its actor landscape is data too, drawn on random directions and saying so.
            plane = random_plane(center, seed)
            note = (
                "the actor weights never changed over the recorded episodes, so PCA is "
                f"undefined: random directions (seed {seed}) instead"
            )
            return replace(
                plane, info={**plane.info, "projection_requested": "pca", "projection_note": note}
            )
    return make_plane(projection, spec, center, weights, None, seed)


def actor_grid(
    plane: Plane, weights: np.ndarray, margin: float, resolution: int, min_aspect: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float, np.ndarray, np.ndarray]:
    """The grid of an actor landscape over the path's projection: (path alpha, path beta, path
    distance from the plane, the half-extents, the alpha and beta axes); the shorter half-extent
    is at least ``min_aspect`` x the longer, and a path of one point gets 0.1 |centre| (or 1)."""
    pa, pb, dist = project(plane, weights)
    norm = float(np.linalg.norm(plane.center))
    ha, hb = grid_half_extents(pa, pb, margin, 0.1 * norm if norm > 0 else 1.0, min_aspect)
    return pa, pb, dist, ha, hb, symmetric_axis(ha, resolution), symmetric_axis(hb, resolution)


def path_losses(
    weights: np.ndarray,
    pa: np.ndarray,
    pb: np.ndarray,
    at_weights: Any,
    on_plane: Any,
) -> tuple[np.ndarray, np.ndarray]:
    """(actor loss of each finite recorded weight vector, loss at its projection on the plane),
    NaN for the others; ``at_weights(W)`` and ``on_plane(alpha, beta)`` evaluate the loss."""
    finite = np.all(np.isfinite(weights), axis=1)
    path_loss = np.full(weights.shape[0], np.nan)
    projected = np.full(weights.shape[0], np.nan)
    if finite.any():
        path_loss[finite] = at_weights(weights[finite])
        projected[finite] = on_plane(pa[finite], pb[finite])
    return path_loss, projected


def plane_attrs(plane: Plane, resolution: int, margin: float) -> dict[str, Any]:
    """The plane's and the grid's first attributes of an actor landscape file."""
    evr = plane.explained_variance_ratio
    return {
        "projection": plane.kind,
        "explained_variance_ratio": None if evr is None else [float(v) for v in evr],
        "direction_seed": -1 if plane.seed is None else int(plane.seed),
        "resolution": resolution,
        "margin": margin,
    }


def _variables(
    actor: Net, critic: Net, plane: Plane, states: np.ndarray, critic_weights: np.ndarray
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Coordinates and variables of the plane, the frozen critic and the actor inputs."""
    coords: dict[str, Any] = {
        "axis": ("axis", np.array(["alpha", "beta"]), {"long_name": "plane axis"}),
        "axis_j": ("axis_j", np.array(["alpha", "beta"]), {"long_name": "plane axis"}),
        "actor_param": (
            "actor_param",
            np.arange(plane.n_params),
            cf_attrs("1", "index into the flat actor weight vector"),
        ),
        "critic_param": (
            "critic_param",
            np.arange(critic_weights.size),
            cf_attrs("1", "index into the flat critic weight vector"),
        ),
        "sample": (
            "sample",
            np.arange(states.shape[0]),
            cf_attrs("1", "frozen actor input sample"),
        ),
    }
    for name, net in (("actor", actor), ("critic", critic)):
        if isinstance(net, MLPSpec):
            coords[f"{name}_param_name"] = (
                f"{name}_param",
                np.array(net.param_names()),
                {"long_name": f"{name} weight label"},
            )
    data: dict[str, Any] = {
        "direction": (("axis", "actor_param"), plane.directions, declared_attrs(KIND, "direction")),
        "center": (("actor_param",), plane.center, declared_attrs(KIND, "center")),
        "frozen_critic": (("critic_param",), critic_weights, cf_attrs("1", "frozen critic weights")),
        "actor_input": (("sample", "state_dim"), states, cf_attrs("1", "frozen actor input s_t = x(t)/scale")),
    }  # fmt: skip
    return coords, data


def actor_landscape_data(
    actor: Net,
    critic: Net,
    critic_weights: np.ndarray,
    plane: Plane,
    states: np.ndarray,
    weights: np.ndarray,
    episodes: np.ndarray | None = None,
    resolution: int = DEFAULT_RESOLUTION,
    margin: float = DEFAULT_MARGIN,
    u_c: float = 0.0,
    engine: str = "auto",
    min_aspect: float = DEFAULT_MIN_ASPECT,
) -> NcData:
    """The actor landscape on ``plane`` as numpy arrays (kind ``actor_landscape``).

    actor, critic: MLPSpecs (numpy engine) or torch modules; critic_weights: the frozen
    critic's flat weights; states (N, state_dim): the frozen actor inputs; weights (E, P): the
    recorded actor weights (the path), episodes (E,) their labels (default 1..E). The grid
    covers the path's projection with ``margin`` (shorter axis >= ``min_aspect`` x the longer).
    """
    resolution = check_resolution(resolution)
    margin = check_margin(margin)
    check_actor_engine(engine)
    u_c = check_u_c(u_c)
    if not (0 <= min_aspect <= 1):
        raise CriticLandscapeError(f"min_aspect must be in [0, 1], got {min_aspect!r}")
    chosen = pick_actor_engine(actor, critic, engine)
    states = check_states(states, actor.n_in if isinstance(actor, MLPSpec) else None)
    wc = np.asarray(critic_weights, dtype=np.float64).reshape(-1)
    weights = np.asarray(weights, dtype=np.float64)
    if weights.ndim != 2 or weights.shape[1] != plane.n_params:
        raise CriticLandscapeError(
            f"path weights must have shape (E, {plane.n_params}), got {weights.shape}"
        )
    episodes = np.arange(1, weights.shape[0] + 1) if episodes is None else np.asarray(episodes)
    if episodes.shape != (weights.shape[0],):
        raise CriticLandscapeError(
            f"episodes must label the {weights.shape[0]} path weights, got shape {episodes.shape}"
        )
    pa, pb, dist, ha, hb, alpha, beta = actor_grid(plane, weights, margin, resolution, min_aspect)
    aa, bb = np.meshgrid(alpha, beta, indexing="ij")
    args = (actor, critic, wc)
    loss = actor_plane_loss(*args, plane, aa, bb, states, u_c, chosen).reshape(aa.shape)
    path_loss, on_plane = path_losses(
        weights, pa, pb,
        lambda w: actor_weight_loss(*args, w, states, u_c, chosen),
        lambda a, b: actor_plane_loss(*args, plane, a, b, states, u_c, chosen),
    )  # fmt: skip
    coords, data = _variables(actor, critic, plane, states, wc)
    coords.update(
        {
            "alpha": ("alpha", alpha, declared_attrs(KIND, "alpha")),
            "beta": ("beta", beta, declared_attrs(KIND, "beta")),
            "episode": ("episode", episodes, declared_attrs(KIND, "episode")),
        }
    )  # fmt: skip
    data.update(
        {
            "loss": (("alpha", "beta"), loss, declared_attrs(KIND, "loss", formula=ACTOR_LOSS_FORMULA)),
            "path_alpha": (("episode",), pa, declared_attrs(KIND, "path_alpha")),
            "path_beta": (("episode",), pb, declared_attrs(KIND, "path_beta")),
            "path_loss": (("episode",), path_loss, declared_attrs(KIND, "path_loss")),
            "path_loss_on_plane": (("episode",), on_plane, declared_attrs(KIND, "path_loss_on_plane")),
            "path_distance": (("episode",), dist, declared_attrs(KIND, "path_distance")),
            "plane_hessian": (
                ("axis", "axis_j"), actor_plane_hessian(*args, plane, states, u_c, chosen),
                declared_attrs(KIND, "plane_hessian",
                         formula="H[i, j] = d2 L_a(c + alpha d1 + beta d2) / d axis_i d axis_j at alpha = beta = 0"),
            ),
        }
    )  # fmt: skip
    ds = NcData()
    for mapping, is_coord in ((coords, True), (data, False)):
        for name, (dims, values, attrs) in mapping.items():
            ds.add(name, (dims,) if isinstance(dims, str) else dims, values, attrs, coord=is_coord)
    ds.attrs.update(
        {
            **plane_attrs(plane, resolution, margin),
            "min_aspect": float(min_aspect),
            "half_extent_alpha": ha,
            "half_extent_beta": hb,
            "loss_center": float(loss[resolution // 2, resolution // 2]),
            "n_samples": int(states.shape[0]),
            "u_c": u_c,
            "engine": chosen,
            "loss_formula": ACTOR_LOSS_FORMULA,
            "directions_orthonormal": int(plane.orthonormal),
            **dict(plane.info),
        }
    )
    for name, net in (("actor", actor), ("critic", critic)):
        if isinstance(net, MLPSpec):
            ds.attrs[f"{name}_spec"] = json.dumps(net.to_dict())
    return ds


def actor_run_states(
    ds: NcData | xr.Dataset, episode: int, n_state: int, where: str = "run file"
) -> tuple[np.ndarray, np.ndarray, int]:
    """The frozen actor inputs of a recorded episode: (states (N, n_state), record_t (N,), dropped).

    The first ``n_state`` columns of ``record_critic_input`` (the scaled states the actor cycles
    trained on), rows ordered by ``record_t``; rows with non-finite entries are dropped (counted).
    """
    order = np.flatnonzero(values_in(ds, "record_episode") == episode)
    t = values_in(ds, "record_t")[order]
    order, t = order[np.argsort(t, kind="stable")], np.sort(t, kind="stable")
    x = values_in(ds, "record_critic_input", ("record", ...))[order]
    if x.ndim != 2 or x.shape[1] < n_state:
        raise CriticLandscapeError(
            f"{where}: record_critic_input has shape {x.shape[1:]} per step, the actor takes {n_state} inputs"
        )
    keep = np.all(np.isfinite(x), axis=1)
    if not keep.any():
        raise CriticLandscapeError(f"{where}: episode {episode} has no finite recorded steps")
    return np.ascontiguousarray(x[keep, :n_state]), t[keep], int((~keep).sum())


def actor_landscape_data_from_run_file(
    run_path: str | Path,
    projection: str,
    episode: Any = "final",
    resolution: int = DEFAULT_RESOLUTION,
    seed: int = 0,
    margin: float = DEFAULT_MARGIN,
    engine: str = "auto",
    records: Sequence[str | Path] = (),
    u_c: float = 0.0,
    probe: str | Path | None = None,
) -> NcData:
    """Actor landscape of a run: the critic frozen at ``episode``'s end, the plane through it.

    episode: ``final``, ``mid`` or a recorded episode number. The frozen actor inputs are that
    episode's recorded scaled states; the plane (``pca``, ``random`` or ``filter``; seed for
    the last two) is centred at its end actor weights, the PCA made from every episode's.
    records: record files whose episodes are added to the run's. probe: a probe file of the
    run's system (:mod:`critic_landscape.comparable.probe_file`): its scaled states x(t)/scale (the
    first columns of ``probe_critic_input``) replace the episode's, the same for every run, and
    the episode needs no record (only its end weights).
    """
    check_actor_projection(projection)
    resolution = check_resolution(resolution)
    margin = check_margin(margin)
    check_actor_engine(engine)
    u_c = check_u_c(u_c)
    whole_number(seed, "seed")
    probe_ds = read_probe(probe) if probe is not None else None
    ds = read_run(run_path, records, (*RUN_LANDSCAPE_VARIABLES, "actor_weights"))
    where = f"run file {run_path}"
    episodes = values_in(ds, "episode")
    if probe_ds is None:
        ep = resolve_episode(ds, episode, where)
    else:
        ep = episode_number(ds, episode, where)
        if ep not in set(episodes.tolist()):
            raise CriticLandscapeError(
                f"{where}: episode {ep} is not in the run (episodes 1..{int(episodes.max())})"
            )
    actor, actor_weights, center = episode_weights(ds, "actor", ep, where)
    critic, _, frozen = episode_weights(ds, "critic", ep, where)
    if probe_ds is None:
        states, t, dropped = actor_run_states(ds, ep, actor.n_in, where)
    else:
        check_probe_for_run(probe_ds, ds.attrs, critic, where)
        x = values_in(probe_ds, "probe_critic_input", ("sample", "critic_input"))
        states, t, dropped = (
            np.ascontiguousarray(x[:, : actor.n_in]),
            values_in(probe_ds, "probe_t"),
            0,
        )
    plane = make_actor_plane(projection, actor, center, actor_weights, seed)
    out = actor_landscape_data(
        actor,
        critic,
        frozen,
        plane,
        states,
        actor_weights,
        episodes,
        resolution,
        margin,
        u_c,
        engine,
    )
    out.add("reference_t", ("sample",), t, cf_attrs("1", "step index of the sample within its episode (0-based)"), coord=True)  # fmt: skip
    if "state_dim" in ds.variables and ds.variables["state_dim"].values.size == actor.n_in:
        labels = values_in(ds, "state_dim").astype(str)
        out.add("state_dim", ("state_dim",), labels, ds.variables["state_dim"].attrs, coord=True)
    out.attrs.update(
        {
            "reference_episode": ep,
            "reference_episode_label": str(episode),
            "system": ds.attrs.get("system", "unknown"),
            "model": ds.attrs.get("model", "unknown"),
            "seed": int(ds.attrs.get("seed", -1)),
            "final_episode": int(ds.attrs.get("final_episode", episodes.max())),
            "samples_dropped": dropped,
            "run_file": str(run_path),
            "batch": "own" if probe_ds is None else "probe",
        }
    )
    if probe_ds is not None:
        out.attrs["probe_sha256"] = str(probe_ds.attrs["sha256"])
    return out
