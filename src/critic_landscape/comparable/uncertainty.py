"""Per-landscape uncertainty of the indices (docs/landscape.md, "Comparable landscapes").

Two spreads:

* planes: the indices on ``planes`` seeded random planes (orthonormal Gaussian directions,
  seeds ``seed``, ``seed + 1``, ...) through the same centre, on the same batch, on a coarser
  grid of the landscape's own half-extents (``resolution`` nodes per axis, default 11: the cost
  stays a fraction of the landscape's), beside the landscape's own plane on that grid;
* bootstrap: the indices on the landscape's own plane and grid with the batch's samples resampled
  (multinomial weights, ``resamples`` times, seeded): the loss at every node is a weighted mean
  of per-sample squared errors, and the exact plane Hessian a weighted mean of its per-sample
  terms, so each resample costs a matrix product, not a new grid.

The landscape file stores the values per plane and per resample
(``uncertainty_plane_{index}``, ``uncertainty_bootstrap_{index}``); the indices step turns them
into intervals (:func:`critic_landscape.indices.index_file.index_interval`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.files.ncfile import NcData
from critic_landscape.indices.compute import (
    INTERVAL_INDICES,
    N_ANGLES,
    PLANE_ZERO_TOL,
    compute_indices,
    quadratic_fit,
)
from critic_landscape.landscape.batch import ReferenceBatch
from critic_landscape.landscape.grid import check_resolution, symmetric_axis
from critic_landscape.landscape.loss import plane_loss, plane_squared_errors
from critic_landscape.landscape.mlp_numpy import mlp_plane_hessian
from critic_landscape.landscape.projection import Plane, random_plane
from critic_landscape.settings.checks import known_name, whole_number

UNCERTAINTY_DEFAULTS = {"planes": 5, "resamples": 100, "resolution": 11, "seed": 1}
#: The settings a landscape file stores as ``uncertainty_{setting}`` attributes.
UNCERTAINTY_SETTINGS = tuple(UNCERTAINTY_DEFAULTS)


def check_uncertainty(settings: Mapping[str, Any] | None) -> dict[str, int]:
    """Uncertainty settings with defaults: planes, resamples >= 0, odd resolution >= 3, seed >= 0."""
    out = dict(UNCERTAINTY_DEFAULTS)
    for key, value in (settings or {}).items():
        known_name(key, out, "uncertainty setting")
        out[key] = value
    for key in ("planes", "resamples", "seed"):
        out[key] = whole_number(out[key], f"uncertainty setting {key!r}")
    out["resolution"] = check_resolution(out["resolution"])
    return out


def surface_indices(
    alpha: np.ndarray,
    beta: np.ndarray,
    losses: np.ndarray,
    hessians: np.ndarray,
    indices: Mapping[str, Any],
) -> dict[str, np.ndarray]:
    """The indices of INTERVAL_INDICES (B,) of B surfaces losses (B, Na, Nb) on one grid, with
    their exact plane Hessians (B, 2, 2): :func:`compute_indices`'s definitions, vectorized
    over the surfaces (tests hold them to it); NaN where compute_indices gives NaN or inf.
    """
    B = losses.shape[0]
    # The radii as compute_indices resolves them (its defaults, its enlargement note).
    first = NcData()
    first.add("alpha", ("alpha",), alpha, coord=True)
    first.add("beta", ("beta",), beta, coord=True)
    first.add("loss", ("alpha", "beta"), losses[0])
    ref = compute_indices(
        first, indices.get("epsilon"), indices.get("rho"), indices.get("fit_radius"),
        plane_hessian=False,
    )  # fmt: skip
    eps, rho, fr = ref["epsilon"], ref["rho"], ref["fit_radius"]
    i0, j0 = alpha.size // 2, beta.size // 2
    dL = losses - losses[:, i0 : i0 + 1, j0 : j0 + 1]
    q25, q75 = np.percentile(dL.reshape(B, -1), [25.0, 75.0], axis=1)
    iqr = q75 - q25
    ok = (iqr > 0) & np.isfinite(iqr)
    Ln = dL / np.where(ok, iqr, 1.0)[:, None, None]
    out = {k: np.full(B, np.nan) for k in INTERVAL_INDICES}
    # sharpness: the ring's bilinear interpolation is linear in the surface
    theta = 2.0 * np.pi * np.arange(N_ANGLES) / N_ANGLES
    pts = np.column_stack([eps * np.cos(theta), eps * np.sin(theta)])
    G = alpha.size * beta.size
    ring_w = _bilinear_weights(alpha, beta, pts)
    if ring_w is not None:
        out["sharpness"] = np.where(ok, (Ln.reshape(B, G) @ ring_w.T).max(axis=1), np.nan)
    edges_a = np.concatenate([[alpha[0]], 0.5 * (alpha[1:] + alpha[:-1]), [alpha[-1]]])
    edges_b = np.concatenate([[beta[0]], 0.5 * (beta[1:] + beta[:-1]), [beta[-1]]])
    cells = np.outer(np.diff(edges_a), np.diff(edges_b))
    area = float((alpha[-1] - alpha[0]) * (beta[-1] - beta[0]))
    mask = Ln <= rho
    out["basin_area_fraction"] = np.where(ok, (cells * mask).sum(axis=(1, 2)) / area, np.nan)
    # the connected basin of compute_indices (label_regions' region of the centre node)
    region = _centre_region(mask, i0, j0)
    out["basin_area_connected_fraction"] = np.where(
        ok, (cells * region).sum(axis=(1, 2)) / area, np.nan
    )
    fit = quadratic_fit(alpha, beta, dL[0], fr)
    if fit["hessian"] is not None:
        aa, bb = np.meshgrid(alpha, beta, indexing="ij")
        inside = aa**2 + bb**2 <= fr**2 * (1 + 1e-12)
        u, v = aa[inside] / fr, bb[inside] / fr
        X = np.column_stack([np.ones(u.size), u, v, 0.5 * u**2, u * v, 0.5 * v**2])
        coef, *_ = np.linalg.lstsq(X, dL[:, inside].T, rcond=None)  # (6, B)
        H = np.stack([[coef[3], coef[4]], [coef[4], coef[5]]]).transpose(2, 0, 1) / fr**2
        out["log_kappa"] = _log_kappa(H, 0.0)
    out["plane_log_kappa"] = _log_kappa(hessians, PLANE_ZERO_TOL)
    return out


def _bilinear_weights(alpha: np.ndarray, beta: np.ndarray, pts: np.ndarray) -> np.ndarray | None:
    """(M, Na Nb) weights W with W @ values.ravel() = bilinear(alpha, beta, values, pts) for every
    surface on the grid; None when a point lies outside it (bilinear's NaN)."""
    a, b = pts[:, 0], pts[:, 1]
    if not np.all((a >= alpha[0]) & (a <= alpha[-1]) & (b >= beta[0]) & (b <= beta[-1])):
        return None
    i = np.clip(np.searchsorted(alpha, a, side="right") - 1, 0, alpha.size - 2)
    j = np.clip(np.searchsorted(beta, b, side="right") - 1, 0, beta.size - 2)
    u = (a - alpha[i]) / (alpha[i + 1] - alpha[i])
    v = (b - beta[j]) / (beta[j + 1] - beta[j])
    W = np.zeros((pts.shape[0], alpha.size, beta.size))
    rows = np.arange(pts.shape[0])
    for di, dj, w in (
        (0, 0, (1 - u) * (1 - v)),
        (1, 0, u * (1 - v)),
        (0, 1, (1 - u) * v),
        (1, 1, u * v),
    ):
        np.add.at(W, (rows, i + di, j + dj), w)
    return W.reshape(pts.shape[0], -1)


def _centre_region(mask: np.ndarray, i0: int, j0: int) -> np.ndarray:
    """The 4-connected region of each mask (B, Na, Nb) holding node (i0, j0) (empty where that
    node is outside the mask): label_regions' region of the centre, grown for all B at once."""
    region = np.zeros_like(mask)
    region[:, i0, j0] = mask[:, i0, j0]
    while True:
        grown = region.copy()
        grown[:, 1:, :] |= region[:, :-1, :]
        grown[:, :-1, :] |= region[:, 1:, :]
        grown[:, :, 1:] |= region[:, :, :-1]
        grown[:, :, :-1] |= region[:, :, 1:]
        grown &= mask
        if np.array_equal(grown, region):
            return region
        region = grown


def _log_kappa(H: np.ndarray, zero_tol: float) -> np.ndarray:
    """ln(max |lambda| / min |lambda|) of 2 x 2 matrices (B, 2, 2); NaN where it is not finite."""
    lam = np.abs(np.linalg.eigvalsh(0.5 * (H + H.transpose(0, 2, 1))))
    big, small = lam.max(axis=1), lam.min(axis=1)
    good = (big > 0) & (small > zero_tol * big) & (small > 0)
    return np.where(good, np.log(np.where(good, big / np.where(good, small, 1.0), 1.0)), np.nan)


def landscape_uncertainty(
    critic: MLPSpec,
    plane: Plane,
    batch: ReferenceBatch,
    half_extent: tuple[float, float],
    settings: Mapping[str, Any] | None = None,
    indices: Mapping[str, Any] | None = None,
    engine: str = "numpy",
    grid: tuple[np.ndarray, np.ndarray] | None = None,
    squared_errors: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Index values over random planes and bootstrap resamples: ``plane_{index}`` (planes,),
    ``bootstrap_{index}`` (resamples,) for every index of INTERVAL_INDICES, NaN where undefined,
    and ``coarse_{index}`` (1,): the index on the landscape's own plane on the planes' coarse
    grid, the value the plane spread is to be read against.

    grid: the landscape's own axes (alpha, beta): the bootstrap resamples its surface there, so
    that its spread is around the landscape's own values (None: the coarse grid too).

    half_extent: the landscape's (alpha, beta) half-extents; indices: its epsilon, rho,
    fit_radius (None: the relative defaults, so the same fractions of the coarser grid);
    engine: of the grids (landscape.loss.plane_loss, plane_squared_errors); squared_errors: the
    per-sample 1/2 e^2 (Na Nb, N) of ``plane`` on ``grid`` if the landscape's own loss was made
    from them (:func:`~critic_landscape.landscape.loss.plane_squared_errors`), else None.
    """
    if not isinstance(critic, MLPSpec):
        raise CriticLandscapeError("landscape uncertainty needs an MLPSpec critic (numpy engine)")
    s = check_uncertainty(settings)
    indices = dict(indices or {})
    alpha = symmetric_axis(float(half_extent[0]), s["resolution"])
    beta = symmetric_axis(float(half_extent[1]), s["resolution"])
    aa, bb = np.meshgrid(alpha, beta, indexing="ij")
    shape = aa.shape
    out: dict[str, np.ndarray] = {}
    losses, hessians = [], []
    if s["planes"]:
        # the landscape's own plane first: the reference the random planes are compared with
        losses.append(plane_loss(critic, plane, aa, bb, batch, engine))
        hessians.append(mlp_plane_hessian(critic, plane, batch))
    for i in range(s["planes"]):
        p = random_plane(plane.center, s["seed"] + i)
        losses.append(plane_loss(critic, p, aa, bb, batch, engine))
        hessians.append(mlp_plane_hessian(critic, p, batch))
    values = (
        surface_indices(alpha, beta, np.array(losses), np.array(hessians), indices)
        if losses
        else {k: np.empty(0) for k in INTERVAL_INDICES}
    )
    for k in INTERVAL_INDICES:
        out[f"coarse_{k}"] = values[k][:1]
        out[f"plane_{k}"] = values[k][1:]
    values = {k: np.empty(0) for k in INTERVAL_INDICES}
    if s["resamples"]:
        if grid is not None:
            alpha, beta = (np.asarray(g, dtype=np.float64) for g in grid)
            aa, bb = np.meshgrid(alpha, beta, indexing="ij")
            shape = aa.shape
        sq = squared_errors
        if sq is None:
            sq = plane_squared_errors(critic, plane, aa.ravel(), bb.ravel(), batch, engine)
        if sq.shape != (aa.size, batch.n_samples):
            raise CriticLandscapeError(
                f"squared errors {sq.shape} do not fit the grid and batch {(aa.size, batch.n_samples)}"
            )
        terms = mlp_plane_hessian(critic, plane, batch, per_sample=True)  # (2, 2, N)
        n = batch.n_samples
        rng = np.random.default_rng(s["seed"])
        # multinomial counts of n draws with replacement (bincount of the drawn indices: a
        # multinomial over n categories draws one binomial per category, far slower)
        draws = rng.integers(0, n, size=(s["resamples"], n))
        offsets = (np.arange(s["resamples"]) * n)[:, None]
        counts = np.bincount((draws + offsets).ravel(), minlength=s["resamples"] * n)
        weights = counts.reshape(s["resamples"], n) / n  # (B, N)
        boot_losses = (weights @ sq.T).reshape(s["resamples"], *shape)
        boot_hessians = (weights @ terms.reshape(4, n).T).reshape(s["resamples"], 2, 2)
        values = surface_indices(alpha, beta, boot_losses, boot_hessians, indices)
    for k in INTERVAL_INDICES:
        out[f"bootstrap_{k}"] = values[k]
    return out
