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
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec, StackSpec
from critic_landscape.files.contracts import cf_attrs
from critic_landscape.files.io import open_file
from critic_landscape.files.ncfile import NcData, values_in, write_file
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
    has_path = weights is not None
    if has_path:
        weights = np.asarray(weights, dtype=np.float64)
        if weights.ndim != 2 or weights.shape[1] != plane.n_params:
            raise CriticLandscapeError(
                f"path weights must have shape (E, {plane.n_params}), got {weights.shape}"
            )
        episodes = np.arange(1, weights.shape[0] + 1) if episodes is None else np.asarray(episodes)
        pa, pb, off = project(plane, weights)
    if half_extent is None:
        if not has_path:
            raise CriticLandscapeError("without path weights, give the grid's half_extent")
        norm = float(np.linalg.norm(plane.center))
        if not (0 <= min_aspect <= 1):
            raise CriticLandscapeError(f"min_aspect must be in [0, 1], got {min_aspect!r}")
        fallback = 0.1 * norm if norm > 0 else 1.0
        ha, hb = grid_half_extents(pa, pb, margin, fallback, min_aspect)
    else:
        ha, hb = (float(v) for v in half_extent)
        if not (ha > 0 and hb > 0 and math.isfinite(ha) and math.isfinite(hb)):
            raise CriticLandscapeError(
                f"half_extent must be two positive numbers, got {half_extent}"
            )
    alpha = symmetric_axis(ha, resolution)
    beta = symmetric_axis(hb, resolution)
    engine = pick_engine(critic, engine, grid_work(critic, alpha.size * beta.size, batch))
    loss = (
        grid_loss(critic, plane, alpha, beta, batch, engine) if grid is None else grid(alpha, beta)
    )
    P = plane.n_params
    coords: dict[str, Any] = {
        "alpha": (
            "alpha",
            alpha,
            cf_attrs("1", "plane coordinate along direction alpha (weight-space units)"),
        ),
        "beta": (
            "beta",
            beta,
            cf_attrs("1", "plane coordinate along direction beta (weight-space units)"),
        ),
        "axis": ("axis", np.array(["alpha", "beta"]), {"long_name": "plane axis"}),
        "critic_param": (
            "critic_param",
            np.arange(P),
            cf_attrs("1", "index into the flat critic weight vector"),
        ),
        "sample": ("sample", np.arange(batch.n_samples), cf_attrs("1", "reference batch sample")),
    }
    if isinstance(critic, MLPSpec):
        coords["critic_param_name"] = (
            "critic_param",
            np.array(critic.param_names()),
            {"long_name": "critic weight label"},
        )
    formula = loss_formula(batch.td_form)
    data: dict[str, Any] = {
        "loss": (("alpha", "beta"), loss, cf_attrs("1", "critic match loss on the plane", formula=formula)),
        "direction": (("axis", "critic_param"), plane.directions, cf_attrs("1", "plane directions d1 (alpha), d2 (beta)")),
        "center": (("critic_param",), plane.center, cf_attrs("1", "critic weights at the plane centre")),
        "reference_input": (
            ("sample", "critic_input"), batch.critic_input,
            cf_attrs("1", "critic input x(t) whose J(t) the critic cycles update"),
        ),
        "reference_prev_input": (
            ("sample", "critic_input"), batch.prev_critic_input,
            cf_attrs("1", "critic input that produced J(t-1)"),
        ),
        "reference_target": (
            ("sample",), batch.target,
            cf_attrs("1", target_long_name(batch.td_form), formula=target_formula(batch.td_form)),
        ),
        "reference_reward": (("sample",), batch.reward, cf_attrs("1", "reward / stage cost r(t)")),
        "reference_failed": (("sample",), batch.failed, cf_attrs("1", "1 at a failure step")),
    }  # fmt: skip
    if has_path:
        coords["episode"] = ("episode", episodes, cf_attrs("1", "training episode (1-based)"))
        finite = np.all(np.isfinite(weights), axis=1)
        path_loss = np.full(weights.shape[0], np.nan)
        if finite.any():
            path_loss[finite] = critic_match_loss(critic, weights[finite], batch)
        on_plane = np.full(weights.shape[0], np.nan)
        if finite.any():
            on_plane[finite] = plane_loss(critic, plane, pa[finite], pb[finite], batch, engine)
        data.update(
            {
                "path_alpha": (("episode",), pa, cf_attrs("1", "alpha of the episode-end critic weights")),
                "path_beta": (("episode",), pb, cf_attrs("1", "beta of the episode-end critic weights")),
                "path_loss": (("episode",), path_loss, cf_attrs("1", "critic match loss of the recorded weights")),
                "path_loss_on_plane": (
                    ("episode",), on_plane, cf_attrs("1", "critic match loss at the weights' projections on the plane"),
                ),
                "path_offplane": (
                    ("episode",), off, cf_attrs("1", "Euclidean distance of the recorded weights from the plane"),
                ),
            }
        )  # fmt: skip
    data["plane_hessian"] = (
        ("axis", "axis_j"),
        plane_hessian(critic, plane, batch),
        cf_attrs(
            "1",
            "exact Hessian of the critic match loss in plane coordinates at the centre",
            formula="H[i, j] = d2 L(c + alpha d1 + beta d2) / d axis_i d axis_j at alpha = beta = 0",
        ),
    )
    coords["axis_j"] = ("axis_j", np.array(["alpha", "beta"]), {"long_name": "plane axis"})
    ds = NcData()
    for mapping, is_coord in ((coords, True), (data, False)):
        for name, (dims, values, attrs) in mapping.items():
            ds.add(name, (dims,) if isinstance(dims, str) else dims, values, attrs, coord=is_coord)
    evr = plane.explained_variance_ratio
    ds.attrs.update(
        {
            "gamma": float(batch.gamma),
            "td_form": batch.td_form,
            # landscape_data_from_run_file records the request (e.g. "auto") and the run's update.
            "td_form_requested": batch.td_form,
            "projection": plane.kind,
            "explained_variance_ratio": None if evr is None else [float(v) for v in evr],
            "direction_seed": -1 if plane.seed is None else int(plane.seed),
            "resolution": resolution,
            "margin": margin,
            "min_aspect": float(min_aspect) if half_extent is None else -1.0,
            "half_extent_alpha": ha,
            "half_extent_beta": hb,
            "loss_center": float(loss[resolution // 2, resolution // 2]),
            "n_samples": batch.n_samples,
            "engine": engine,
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


def write_landscape(ds: xr.Dataset | NcData, path: str | Path) -> Path:
    """Write a landscape (xarray or NcData) atomically (``critic_landscape_kind = "landscape"``)."""
    return write_file(ds, path, "landscape")


def open_landscape(path: str | Path) -> xr.Dataset:
    """Open a landscape file written by :func:`write_landscape`, checked."""
    return open_file(path, "landscape")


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
