"""The landscape dataset: the loss grid, the plane, the path and the reference batch, in one file.

:func:`landscape_data` builds it as numpy arrays (:class:`~critic_landscape.files.ncfile.NcData`,
what the landscape job writes without importing xarray); :func:`compute_landscape` returns the
same as an :class:`xarray.Dataset`. The file also stores the plane's exact 2 x 2 Hessian at the
centre, so that the indices step reads it instead of recomputing it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec, StackSpec
from critic_landscape.files.ncfile import NcData, values_in
from critic_landscape.files.variables import declared
from critic_landscape.landscape.batch import (
    Critic,
    ReferenceBatch,
    check_td_form,
    loss_formula,
    target_formula,
    target_long_name,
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
from critic_landscape.landscape.loss import (
    check_engine,
    critic_match_loss,
    grid_loss,
    grid_work,
    pick_engine,
    plane_hessian,
    plane_loss,
)
from critic_landscape.landscape.projection import Plane, project

if TYPE_CHECKING:
    import xarray as xr

# The file kind landscape_data assembles (its declared variables: files.contracts).
KIND = "landscape"


def landscape_data(
    critic: Critic,
    plane: Plane,
    batch: ReferenceBatch,
    weights: np.ndarray | None = None,
    episodes: np.ndarray | None = None,
    resolution: int = DEFAULT_RESOLUTION,
    margin: float = DEFAULT_MARGIN,
    half_extent: tuple[float, float] | None = None,
    engine: str = "auto",
    min_aspect: float = DEFAULT_MIN_ASPECT,
    grid: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> NcData:
    """The landscape of any critic on a plane, as numpy arrays (the landscape file contract).

    weights: (E, P) recorded weights (the optimization path), episodes: (E,) their labels
    (default 1..E). The grid covers the path with ``margin`` (shorter axis >= ``min_aspect`` x
    the longer, see :func:`grid_half_extents`); give ``half_extent`` (alpha, beta) to fix it
    instead (required when there is no path). grid: a function (alpha (Na,), beta (Nb,)) ->
    loss (Na, Nb) of this critic, plane and batch computed otherwise (e.g. the mean of a twin
    critic's per-head grids); None: :func:`grid_loss`.
    """
    resolution = check_resolution(resolution)
    margin = check_margin(margin)
    check_engine(engine)
    path = path_projection(plane, weights, episodes)
    ha, hb = grid_extent(plane, path, margin, half_extent, min_aspect)
    alpha = symmetric_axis(ha, resolution)
    beta = symmetric_axis(hb, resolution)
    engine = pick_engine(critic, engine, grid_work(critic, alpha.size * beta.size, batch))
    loss = (
        grid_loss(critic, plane, alpha, beta, batch, engine) if grid is None else grid(alpha, beta)
    )
    if path is not None:
        path["loss"], path["loss_on_plane"] = critic_path_losses(critic, plane, batch, path, engine)
    settings = {
        "resolution": resolution,
        "margin": margin,
        "min_aspect": float(min_aspect) if half_extent is None else -1.0,
        "half_extent_alpha": ha,
        "half_extent_beta": hb,
        "engine": engine,
    }
    hessian = plane_hessian(critic, plane, batch)
    return assemble_landscape(critic, plane, batch, alpha, beta, loss, path, hessian, settings)


def path_projection(
    plane: Plane, weights: np.ndarray | None, episodes: np.ndarray | None
) -> dict[str, np.ndarray] | None:
    """The recorded path on the plane: weights (E, P), episodes (E,), alpha, beta and the
    distance off the plane (E,) each; None without weights."""
    if weights is None:
        return None
    weights = np.asarray(weights, dtype=np.float64)
    if weights.ndim != 2 or weights.shape[1] != plane.n_params:
        raise CriticLandscapeError(
            f"path weights must have shape (E, {plane.n_params}), got {weights.shape}"
        )
    episodes = np.arange(1, weights.shape[0] + 1) if episodes is None else np.asarray(episodes)
    pa, pb, off = project(plane, weights)
    return {"weights": weights, "episodes": episodes, "alpha": pa, "beta": pb, "offplane": off}


def grid_extent(
    plane: Plane,
    path: dict[str, np.ndarray] | None,
    margin: float,
    half_extent: tuple[float, float] | None,
    min_aspect: float,
) -> tuple[float, float]:
    """The grid's (alpha, beta) half-extents: ``half_extent`` as given, or the path's with
    ``margin`` (:func:`grid_half_extents`; 0.1 |centre| where the path has no extent)."""
    if half_extent is None:
        if path is None:
            raise CriticLandscapeError("without path weights, give the grid's half_extent")
        norm = float(np.linalg.norm(plane.center))
        if not (0 <= min_aspect <= 1):
            raise CriticLandscapeError(f"min_aspect must be in [0, 1], got {min_aspect!r}")
        fallback = 0.1 * norm if norm > 0 else 1.0
        return grid_half_extents(path["alpha"], path["beta"], margin, fallback, min_aspect)
    ha, hb = (float(v) for v in half_extent)
    if not (ha > 0 and hb > 0 and math.isfinite(ha) and math.isfinite(hb)):
        raise CriticLandscapeError(f"half_extent must be two positive numbers, got {half_extent}")
    return ha, hb


def critic_path_losses(
    critic: Critic, plane: Plane, batch: ReferenceBatch, path: dict[str, np.ndarray], engine: str
) -> tuple[np.ndarray, np.ndarray]:
    """The loss (E,) of the recorded weights and at their projections on the plane; NaN for a
    non-finite weight vector (a diverged run's tail)."""
    weights = path["weights"]
    finite = np.all(np.isfinite(weights), axis=1)
    loss = np.full(weights.shape[0], np.nan)
    on_plane = np.full(weights.shape[0], np.nan)
    if finite.any():
        loss[finite] = critic_match_loss(critic, weights[finite], batch)
        pa, pb = path["alpha"][finite], path["beta"][finite]
        on_plane[finite] = plane_loss(critic, plane, pa, pb, batch, engine)
    return loss, on_plane


def assemble_landscape(
    critic: Critic,
    plane: Plane,
    batch: ReferenceBatch,
    alpha: np.ndarray,
    beta: np.ndarray,
    loss: np.ndarray,
    path: dict[str, np.ndarray] | None,
    hessian: np.ndarray,
    settings: dict[str, Any],
) -> NcData:
    """The landscape file's dataset (its declared variables, files.contracts) from computed
    arrays: the grid axes (Na,), (Nb,), the loss (Na, Nb), the path (:func:`path_projection`
    with ``loss`` and ``loss_on_plane``) or None, the plane Hessian (2, 2); ``settings`` the
    grid's resolution, margin, min_aspect, half-extents and engine (attributes)."""
    coords: dict[str, Any] = {
        "alpha": declared(KIND, "alpha", alpha),
        "beta": declared(KIND, "beta", beta),
        "axis": ("axis", np.array(["alpha", "beta"]), {"long_name": "plane axis"}),
        "critic_param": declared(KIND, "critic_param", np.arange(plane.n_params)),
        "sample": declared(KIND, "sample", np.arange(batch.n_samples)),
    }
    if isinstance(critic, MLPSpec):
        coords["critic_param_name"] = (
            "critic_param",
            np.array(critic.param_names()),
            {"long_name": "critic weight label"},
        )
    formula = loss_formula(batch.td_form)
    data: dict[str, Any] = {
        "loss": declared(KIND, "loss", loss, formula=formula),
        "direction": declared(KIND, "direction", plane.directions),
        "center": declared(KIND, "center", plane.center),
        "reference_input": declared(KIND, "reference_input", batch.critic_input),
        "reference_prev_input": declared(KIND, "reference_prev_input", batch.prev_critic_input),
        "reference_target": declared(
            KIND, "reference_target", batch.target, long_name=target_long_name(batch.td_form),
            formula=target_formula(batch.td_form),
        ),
        "reference_reward": declared(KIND, "reference_reward", batch.reward),
        "reference_failed": declared(KIND, "reference_failed", batch.failed),
    }  # fmt: skip
    if path is not None:
        coords["episode"] = declared(KIND, "episode", path["episodes"])
        for name, key in (
            ("path_alpha", "alpha"),
            ("path_beta", "beta"),
            ("path_loss", "loss"),
            ("path_loss_on_plane", "loss_on_plane"),
            ("path_offplane", "offplane"),
        ):
            data[name] = declared(KIND, name, path[key])
    data["plane_hessian"] = declared(
        KIND, "plane_hessian", hessian,
        formula="H[i, j] = d2 L(c + alpha d1 + beta d2) / d axis_i d axis_j at alpha = beta = 0",
    )  # fmt: skip
    coords["axis_j"] = ("axis_j", np.array(["alpha", "beta"]), {"long_name": "plane axis"})
    ds = NcData()
    for mapping, is_coord in ((coords, True), (data, False)):
        for name, (dims, values, attrs) in mapping.items():
            ds.add(name, (dims,) if isinstance(dims, str) else dims, values, attrs, coord=is_coord)
    evr = plane.explained_variance_ratio
    res = settings["resolution"]
    ds.attrs.update(
        {
            "gamma": float(batch.gamma),
            "td_form": batch.td_form,
            # landscape_data_from_run_file records the request (e.g. "auto") and the run's update.
            "td_form_requested": batch.td_form,
            "projection": plane.kind,
            "explained_variance_ratio": None if evr is None else [float(v) for v in evr],
            "direction_seed": -1 if plane.seed is None else int(plane.seed),
            "resolution": res,
            "margin": settings["margin"],
            "min_aspect": settings["min_aspect"],
            "half_extent_alpha": settings["half_extent_alpha"],
            "half_extent_beta": settings["half_extent_beta"],
            "loss_center": float(loss[res // 2, res // 2]),
            "n_samples": batch.n_samples,
            "engine": settings["engine"],
            "loss_formula": formula,
            "directions_orthonormal": int(plane.orthonormal),
            **{k: v for k, v in plane.info.items()},
        }
    )
    if isinstance(critic, (MLPSpec, StackSpec)):
        ds.attrs["critic_spec"] = json.dumps(critic.to_dict())
    return ds


def compute_landscape(*args: Any, **kwargs: Any) -> xr.Dataset:
    """:func:`landscape_data` (same arguments) as an :class:`xarray.Dataset`."""
    return landscape_data(*args, **kwargs).to_xarray()


def batch_from_landscape(ds: xr.Dataset | NcData) -> ReferenceBatch:
    """The reference batch stored in a landscape dataset (targets as stored), any td_form.

    Files written before the residual form have td_form ``si2001`` or ``semi_gradient``.
    """
    if "td_form" not in ds.attrs:
        raise CriticLandscapeError("landscape lacks the attribute 'td_form'")
    td_form = str(ds.attrs["td_form"])
    check_td_form(td_form)
    need = [
        "reference_input",
        "reference_prev_input",
        "reference_target",
        "reference_reward",
        "reference_failed",
    ]
    missing = [n for n in need if n not in ds.variables]
    if missing:
        raise CriticLandscapeError(f"landscape lacks {', '.join(missing)}")
    return ReferenceBatch(
        critic_input=np.ascontiguousarray(
            values_in(ds, "reference_input", ("sample", ...)), dtype=np.float64
        ),
        prev_critic_input=np.ascontiguousarray(
            values_in(ds, "reference_prev_input", ("sample", ...)), dtype=np.float64
        ),
        reward=values_in(ds, "reference_reward").astype(np.float64),
        failed=values_in(ds, "reference_failed").astype(np.int8),
        target=values_in(ds, "reference_target").astype(np.float64),
        gamma=float(ds.attrs["gamma"]),
        td_form=td_form,
    )


def plane_from_landscape(ds: xr.Dataset | NcData) -> Plane:
    """The plane stored in a landscape dataset (rows in alpha, beta order)."""
    d = values_in(ds, "direction", ("axis", "critic_param"))
    if "axis" in ds.variables:
        labels = [str(v) for v in values_in(ds, "axis")]
        if sorted(labels) == ["alpha", "beta"]:
            d = d[[labels.index("alpha"), labels.index("beta")]]
    return Plane(
        center=values_in(ds, "center"), directions=d, kind=str(ds.attrs.get("projection", "custom"))
    )
