"""Landscape indices of any surface ``loss(alpha, beta)``.

Paper Section 2.4; the choices are those of docs/design.md section 6.

All indices are computed on the relative surface dL = L - L* (L* the loss at the centre,
alpha = beta = 0), normalized by the interquartile range of dL over the grid nodes
(``numpy.percentile``, linear interpolation), so they do not change when the loss is scaled by a
positive factor or shifted:

* ``sharpness``: max of the normalized surface over 360 equally spaced points of the circle of
  radius ``epsilon`` around the centre, bilinear interpolation (:func:`bilinear`).
  Dimensionless.
* ``basin_area``: area of every grid cell whose node has normalized loss <= ``rho`` (node-centred
  cells: edges at the midpoints between nodes, clipped to the grid; the cells tile the grid's
  rectangle exactly). ``basin_area_connected``: the same restricted to the 4-connected region
  (:func:`label_regions`) holding the centre node. Units: (alpha-beta units)^2.
* ``log_kappa``: ln(|lambda|max / |lambda|min) of the 2 x 2 Hessian of a least-squares quadratic
  fit to the surface at the nodes within ``fit_radius`` of the centre; eigenvalues (and signs)
  are reported for the normalized surface (``hessian_eigenvalues``) and the raw one.
* ``plane_hessian_eigenvalues``: the exact Hessian of L(c + a d1 + b d2) at the centre, as the
  landscape job stored it (``plane_hessian``), or computed from the critic, plane and reference
  batch of a file that holds them but not it.

The step reads its file with netCDF4 alone and needs neither scipy, xarray nor torch
(docs/architecture.md, "Per-job cost").

Defaults: ``epsilon = 0.1 h``, ``fit_radius = 0.2 h`` with h the smaller of the two grid
half-extents (so the circle and the fit disc stay inside the grid on both axes), ``rho = 0.1``
(IQR units). Every value used is returned, absolute and relative. An index that cannot be
computed (a flat surface with IQR = 0, a circle leaving the grid, too few fit nodes) is NaN and
``reasons`` says why; ``notes`` records adjustments (a default fit radius enlarged on a strongly
anisotropic grid to reach the centre's diagonal neighbours, a centre loss interpolated).
"""

from __future__ import annotations

import math
from collections import deque
from typing import TYPE_CHECKING, Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.files.contracts import spec_from_attrs
from critic_landscape.files.ncfile import NcData, values_in

if TYPE_CHECKING:
    import xarray as xr

DEFAULT_EPSILON_REL = 0.1
DEFAULT_FIT_RADIUS_REL = 0.2
DEFAULT_RHO = 0.1
N_ANGLES = 360
# An eigenvalue of the exact plane Hessian counts as zero when |lambda| <= PLANE_ZERO_TOL x
# max |lambda|: float64 rounding of the Hessian is ~1e-14 relative, and the landscapes of
# diverged spacecraft runs (saturated hidden units) have such eigenvalues (1e-25 to 1e-13
# relative), whose log kappa of 30-58 was noise. The curvature step uses the same tolerance.
PLANE_ZERO_TOL = 1e-10
# The indices that get per-landscape intervals (landscape.uncertainty; their record names).
INTERVAL_INDICES = (
    "sharpness",
    "basin_area_fraction",
    "basin_area_connected_fraction",
    "log_kappa",
    "plane_log_kappa",
)
# The fitted Hessian's rounding rule, the same tolerance applied to a fit: an eigenvalue of the
# quadratic fit counts as zero when |lambda| <= PLANE_ZERO_TOL x max |lambda|, or when the loss
# change it makes at the edge of the fit disc, |lambda| r^2 / 2, is at most FIT_ROUNDING_TOL x
# max |L| over the fit nodes: below that the surface itself is float64 rounding of L (1e-16
# relative, amplified by the fit), and the diverged spacecraft critics' surfaces (L ~ 1e11 on a
# 1e6-wide grid) are rounding along one direction, where the fit returned noise.
FIT_ROUNDING_TOL = 1e-10
# Landscape shape (Table 1's "landscape shape" row), from the IQR-normalized grid surface:
SHAPE_RULE = (
    "multi-basin: two or more 4-connected regions of the grid at or below rho; single-basin: one "
    "such region, whose lowest node is inside the grid (a bowl); single-slope: one region whose "
    "lowest node is on the grid's edge (the surface keeps descending off the grid)"
)
_PLANE_HESSIAN_NEEDS = (
    "direction",
    "center",
    "reference_input",
    "reference_prev_input",
    "reference_target",
)


def _surface(ds: NcData | xr.Dataset) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """alpha (Na,), beta (Nb,) ascending and loss (Na, Nb), checked."""
    for name in ("loss", "alpha", "beta"):
        if name not in ds.variables:
            raise CriticLandscapeError(
                f"surface lacks {name!r}: need loss(alpha, beta) and its coordinates"
            )
    dims = tuple(ds.variables["loss"].dims)
    if set(dims) != {"alpha", "beta"}:
        raise CriticLandscapeError(f"loss must have dims (alpha, beta), has {dims}")
    alpha = np.asarray(values_in(ds, "alpha"), dtype=np.float64)
    beta = np.asarray(values_in(ds, "beta"), dtype=np.float64)
    values = np.asarray(values_in(ds, "loss", ("alpha", "beta")), dtype=np.float64)
    for name, axis in (("alpha", alpha), ("beta", beta)):
        if axis.ndim != 1 or axis.size < 2:
            raise CriticLandscapeError(f"coordinate {name} must be 1-D with at least 2 nodes")
        if not np.all(np.isfinite(axis)):
            raise CriticLandscapeError(f"coordinate {name} has non-finite values")
        step = np.diff(axis)
        if not (np.all(step > 0) or np.all(step < 0)):
            raise CriticLandscapeError(f"coordinate {name} must be strictly monotonic")
    if alpha[0] > alpha[-1]:
        alpha, values = alpha[::-1], values[::-1, :]
    if beta[0] > beta[-1]:
        beta, values = beta[::-1], values[:, ::-1]
    bad = int(np.sum(~np.isfinite(values)))
    if bad:
        raise CriticLandscapeError(f"loss has {bad} non-finite values")
    if not (alpha[0] <= 0 <= alpha[-1] and beta[0] <= 0 <= beta[-1]):
        raise CriticLandscapeError("the grid does not contain the centre alpha = beta = 0")
    return alpha, beta, np.ascontiguousarray(values)


def _cell_widths(x: np.ndarray) -> np.ndarray:
    """Widths of node-centred cells: edges at midpoints, the outer edges at the end nodes."""
    edges = np.concatenate([[x[0]], 0.5 * (x[1:] + x[:-1]), [x[-1]]])
    return np.diff(edges)


def _nearest(x: np.ndarray, value: float = 0.0) -> int:
    return int(np.argmin(np.abs(x - value)))


def _positive(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise CriticLandscapeError(f"{name} must be a positive number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise CriticLandscapeError(f"{name} must be a positive number, got {value!r}")
    return v


def bilinear(
    alpha: np.ndarray, beta: np.ndarray, values: np.ndarray, points: np.ndarray
) -> np.ndarray:
    """Bilinear interpolation of values (Na, Nb) on ascending axes at points (M, 2); NaN outside."""
    a, b = points[:, 0], points[:, 1]
    inside = (a >= alpha[0]) & (a <= alpha[-1]) & (b >= beta[0]) & (b <= beta[-1])
    i = np.clip(np.searchsorted(alpha, a, side="right") - 1, 0, alpha.size - 2)
    j = np.clip(np.searchsorted(beta, b, side="right") - 1, 0, beta.size - 2)
    u = (a - alpha[i]) / (alpha[i + 1] - alpha[i])
    v = (b - beta[j]) / (beta[j + 1] - beta[j])
    out = (
        values[i, j] * (1 - u) * (1 - v)
        + values[i + 1, j] * u * (1 - v)
        + values[i, j + 1] * (1 - u) * v
        + values[i + 1, j + 1] * u * v
    )
    return np.where(inside, out, np.nan)


def label_regions(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """4-connected regions of a boolean grid: labels (0 outside, 1..n in scan order) and n."""
    labels = np.zeros(mask.shape, dtype=np.int64)
    n = 0
    rows, cols = mask.shape
    for start in zip(*np.nonzero(mask), strict=True):
        if labels[start]:
            continue
        n += 1
        labels[start] = n
        queue = deque([start])
        while queue:
            i, j = queue.popleft()
            for k, m in ((i - 1, j), (i + 1, j), (i, j - 1), (i, j + 1)):
                if 0 <= k < rows and 0 <= m < cols and mask[k, m] and not labels[k, m]:
                    labels[k, m] = n
                    queue.append((k, m))
    return labels, n


def quadratic_fit(
    alpha: np.ndarray, beta: np.ndarray, values: np.ndarray, radius: float
) -> dict[str, Any]:
    """Least-squares f ~ c + g.x + 1/2 x^T H x at the nodes with |x| <= radius.

    Returns hessian (2, 2) (units of values per coordinate^2), gradient (2,), points, rmse; or
    hessian None with a reason when fewer than 6 nodes, or a degenerate set, lie in the disc.
    """
    aa, bb = np.meshgrid(alpha, beta, indexing="ij")
    inside = aa**2 + bb**2 <= radius**2 * (1 + 1e-12)
    n = int(inside.sum())
    # Scaled coordinates keep the normal equations well conditioned whatever the units.
    u, v, f = aa[inside] / radius, bb[inside] / radius, values[inside]
    X = np.column_stack([np.ones(n), u, v, 0.5 * u**2, u * v, 0.5 * v**2])
    if n < 6 or np.linalg.matrix_rank(X) < 6:
        return {
            "hessian": None,
            "points": n,
            "reason": f"only {n} grid nodes (rank {np.linalg.matrix_rank(X) if n else 0}) within fit_radius {radius:g}; "
            "a quadratic fit needs 6 in general position: increase fit_radius or the resolution",
        }
    coef, *_ = np.linalg.lstsq(X, f, rcond=None)
    H = np.array([[coef[3], coef[4]], [coef[4], coef[5]]]) / radius**2
    rmse = float(np.sqrt(np.mean((X @ coef - f) ** 2)))
    return {"hessian": H, "gradient": coef[1:3] / radius, "points": n, "rmse": rmse}


def _eig_summary(H: np.ndarray, zero_tol: float = 0.0, abs_floor: float = 0.0) -> dict[str, Any]:
    """Eigenvalues, signs, log kappa and kind of a 2 x 2 Hessian.

    zero_tol: an eigenvalue with |lambda| <= zero_tol x max |lambda| counts as 0 (its sign 0,
    log kappa inf): for an exact Hessian such a value is rounding, and its log kappa noise.
    abs_floor: an eigenvalue with |lambda| <= abs_floor counts as 0 too (a fit's rounding floor).
    """
    lam = np.linalg.eigvalsh(0.5 * (H + H.T))
    mag = np.abs(lam)
    zero = (mag <= zero_tol * mag.max()) | (mag <= abs_floor)
    signs = [0 if z else int(s) for s, z in zip(np.sign(lam), zero, strict=True)]
    if mag.max() == 0:
        log_kappa, why = math.nan, "both curvature eigenvalues are 0"
    elif mag.min() == 0:
        log_kappa, why = math.inf, "one curvature eigenvalue is exactly 0"
    elif zero.all():
        log_kappa = math.nan
        why = (
            f"both curvature eigenvalues are 0 to rounding (|lambda| <= {abs_floor:.3g}, the "
            "surface's rounding floor)"
        )
    elif zero.any():
        log_kappa = math.inf
        bound = (
            f"{zero_tol:g} x max |lambda|"
            if mag.min() <= zero_tol * mag.max()
            else f"the rounding floor {abs_floor:.3g}"
        )
        why = f"one curvature eigenvalue is 0 to rounding (|lambda| = {mag.min():.3g} <= {bound})"
    else:
        log_kappa, why = float(np.log(mag.max() / mag.min())), None
    if 0 in signs:
        kind = "degenerate"
    elif signs == [1, 1]:
        kind = "minimum"
    elif signs == [-1, -1]:
        kind = "maximum"
    else:
        kind = "saddle"
    return {
        "eigenvalues": [float(x) for x in lam],
        "signs": signs,
        "log_kappa": log_kappa,
        "kind": kind,
        "reason": why,
    }


def fit_rounding_floor(
    values: np.ndarray, alpha: np.ndarray, beta: np.ndarray, radius: float
) -> float:
    """The smallest curvature a quadratic fit within ``radius`` can tell from float64 rounding.

    2 FIT_ROUNDING_TOL max |L| / r^2 over the fit nodes (L: the surface, not L - L*): a curvature
    lambda changes the loss by |lambda| r^2 / 2 at the disc's edge, and a change below
    FIT_ROUNDING_TOL x |L| is rounding of L.
    """
    aa, bb = np.meshgrid(alpha, beta, indexing="ij")
    inside = aa**2 + bb**2 <= radius**2 * (1 + 1e-12)
    if not inside.any():
        return 0.0
    return 2.0 * FIT_ROUNDING_TOL * float(np.abs(values[inside]).max()) / radius**2


def landscape_shape(normalized: np.ndarray | None, n_regions: int) -> dict[str, Any]:
    """Table 1's landscape shape, measured on the IQR-normalized grid surface (Na, Nb).

    local_minima: nodes strictly below each of their (up to 8) grid neighbours, edge nodes
    included; local_minima_interior: those not on the grid's edge; landscape_shape: the class of
    :data:`SHAPE_RULE` from the basins, the 4-connected regions at or below rho (n_regions of
    :func:`label_regions`, reported as ``basin_regions``); all None for a flat surface.
    """
    if normalized is None:
        return {
            "local_minima": None,
            "local_minima_interior": None,
            "landscape_shape": None,
        }
    L = normalized
    na, nb = L.shape
    padded = np.pad(L, 1, constant_values=np.inf)
    lower = np.ones(L.shape, dtype=bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                lower &= L < padded[1 + di : 1 + di + na, 1 + dj : 1 + dj + nb]
    edge = np.zeros(L.shape, dtype=bool)
    edge[0, :] = edge[-1, :] = edge[:, 0] = edge[:, -1] = True
    if n_regions >= 2:
        shape = "multi-basin"
    else:
        lowest = np.unravel_index(int(np.argmin(L)), L.shape)
        shape = "single-slope" if edge[lowest] else "single-basin"
    return {
        "local_minima": int(lower.sum()),
        "local_minima_interior": int((lower & ~edge).sum()),
        "landscape_shape": shape,
    }


def _plane_hessian_of(ds: NcData | xr.Dataset) -> tuple[np.ndarray | None, str | None]:
    """The exact plane Hessian of a landscape file, or None and the reason it cannot be had."""
    if "plane_hessian" in ds.variables:
        return np.asarray(
            values_in(ds, "plane_hessian", ("axis", "axis_j")), dtype=np.float64
        ), None
    missing = [n for n in _PLANE_HESSIAN_NEEDS if n not in ds.variables]
    missing += [a for a in ("critic_spec", "td_form", "gamma") if a not in ds.attrs]
    if missing:
        return None, f"the file lacks {', '.join(missing)} (needed for the exact plane Hessian)"
    from critic_landscape.landscape.dataset import batch_from_landscape, plane_from_landscape
    from critic_landscape.landscape.loss import plane_hessian

    try:
        spec = spec_from_attrs(ds.attrs, "critic_spec", "landscape")
        return plane_hessian(spec, plane_from_landscape(ds), batch_from_landscape(ds)), None
    except (CriticLandscapeError, TypeError, ValueError) as exc:
        return None, f"cannot rebuild the critic and batch from the file ({exc})"


def index_radii(
    alpha: np.ndarray,
    beta: np.ndarray,
    epsilon: float | None,
    rho: float | None,
    fit_radius: float | None,
    epsilon_rel: float,
    fit_radius_rel: float,
) -> tuple[float, float, float, dict[str, str]]:
    """(epsilon, rho, fit radius, notes) of a grid, the radii in plane units.

    epsilon, fit_radius: absolute (None: ``*_rel`` x the smaller grid half-extent); rho: on the
    IQR-normalized loss (None: DEFAULT_RHO). A default fit radius that cannot reach the centre's
    diagonal grid neighbours (a strongly anisotropic grid, whose default disc can hold a single
    column) is enlarged to reach them, with a note.
    """
    ref = min(0.5 * (alpha[-1] - alpha[0]), 0.5 * (beta[-1] - beta[0]))
    eps = (
        _positive("epsilon", epsilon)
        if epsilon is not None
        else _positive("epsilon_rel", epsilon_rel) * ref
    )
    fr = (
        _positive("fit_radius", fit_radius)
        if fit_radius is not None
        else _positive("fit_radius_rel", fit_radius_rel) * ref
    )
    if rho is None:
        rho_v = DEFAULT_RHO
    else:
        try:
            rho_v = float(rho)
        except (TypeError, ValueError):
            raise CriticLandscapeError(f"rho must be a number, got {rho!r}") from None
        if not math.isfinite(rho_v):
            raise CriticLandscapeError(f"rho must be finite, got {rho!r}")
    notes: dict[str, str] = {}
    if fit_radius is None:
        i0, j0 = _nearest(alpha), _nearest(beta)
        step_a = max(abs(alpha[max(i0 - 1, 0)]), abs(alpha[min(i0 + 1, alpha.size - 1)]))
        step_b = max(abs(beta[max(j0 - 1, 0)]), abs(beta[min(j0 + 1, beta.size - 1)]))
        needed = math.hypot(step_a, step_b) * (1 + 1e-9)
        if fr < needed:
            notes["fit_radius"] = (
                f"default fit radius {fr:g} enlarged to {needed:g} to reach the centre's diagonal "
                "grid neighbours (anisotropic grid)"
            )
            fr = needed
    return eps, rho_v, fr, notes


def ring_sharpness(
    alpha: np.ndarray, beta: np.ndarray, Ln: np.ndarray, eps: float
) -> tuple[float, str | None]:
    """Sharpness: the largest normalized loss on the circle of radius ``eps`` about the centre
    (N_ANGLES points, bilinear); NaN and the reason where the circle leaves the grid."""
    theta = 2.0 * np.pi * np.arange(N_ANGLES) / N_ANGLES
    pts = np.column_stack([eps * np.cos(theta), eps * np.sin(theta)])
    ring = bilinear(alpha, beta, Ln, pts)
    if np.all(np.isfinite(ring)):
        return float(ring.max()), None
    return math.nan, f"the circle of radius epsilon = {eps:g} leaves the grid"


def basin_areas(
    alpha: np.ndarray, beta: np.ndarray, Ln: np.ndarray, rho: float
) -> tuple[float, float, int, str | None]:
    """Basin areas (plane units^2): of every node with normalized loss <= rho, and of the
    4-connected region of those that holds the centre node (0 and a reason if the centre is above
    rho); with the number of regions."""
    i0, j0 = _nearest(alpha), _nearest(beta)
    cells = np.outer(_cell_widths(alpha), _cell_widths(beta))
    mask = Ln <= rho
    basin = float(cells[mask].sum())
    labels, n_regions = label_regions(mask)
    if mask[i0, j0]:
        return basin, float(cells[labels == labels[i0, j0]].sum()), n_regions, None
    return basin, 0.0, n_regions, "the centre node is above rho"


def fit_curvature(
    alpha: np.ndarray, beta: np.ndarray, L: np.ndarray, dL: np.ndarray, fr: float, iqr: float
) -> tuple[dict[str, Any], str | None, str | None]:
    """The quadratic fit's curvature within radius ``fr``: log kappa, the Hessian's eigenvalues
    (raw, and over ``iqr`` unless the surface is flat), signs and kind, the fit's node count,
    rounding floor and RMSE; with the reasons of log kappa and of the eigenvalues (None where
    they are defined)."""
    flat = not (iqr > 0 and math.isfinite(iqr))
    fit = quadratic_fit(alpha, beta, dL, fr)
    out: dict[str, Any] = {"hessian_fit_points": fit["points"]}
    if fit["hessian"] is None:
        out.update(log_kappa=math.nan, eigenvalues=[math.nan] * 2, eigenvalues_raw=[math.nan] * 2)
        out.update(signs=[0, 0], kind="unknown")
        return out, fit["reason"], fit["reason"]
    floor = fit_rounding_floor(L, alpha, beta, fr)
    raw = _eig_summary(fit["hessian"], PLANE_ZERO_TOL, floor)
    out["hessian_fit_rounding_floor"] = floor
    out["log_kappa"] = raw["log_kappa"]  # the same for the normalized surface: scale-free
    out["eigenvalues_raw"] = raw["eigenvalues"]
    out["signs"], out["kind"] = raw["signs"], raw["kind"]
    out["eigenvalues"] = [v / iqr for v in raw["eigenvalues"]] if not flat else [math.nan] * 2
    out["hessian_fit_rmse"] = fit["rmse"] / iqr if not flat else math.nan
    out["hessian_fit_rmse_raw"] = fit["rmse"]
    return out, raw["reason"] or None, None


def plane_curvature(ds: NcData | xr.Dataset, iqr: float) -> tuple[dict[str, Any], dict[str, str]]:
    """The exact plane Hessian's eigenvalues (raw and over ``iqr``), signs and plane log kappa,
    or the reasons they are undefined."""
    H, why = _plane_hessian_of(ds)
    if H is None:
        return {}, {"plane_hessian_eigenvalues": why}
    flat = not (iqr > 0 and math.isfinite(iqr))
    ph = _eig_summary(H, PLANE_ZERO_TOL)
    out = {
        "plane_hessian_eigenvalues": ph["eigenvalues"],
        "plane_hessian_eigenvalues_normalized": (
            [v / iqr for v in ph["eigenvalues"]] if not flat else [math.nan] * 2
        ),
        "plane_hessian_eigenvalue_signs": ph["signs"],
        "plane_log_kappa": ph["log_kappa"],
    }
    return out, ({"plane_log_kappa": ph["reason"]} if ph["reason"] else {})


def compute_indices(
    ds: NcData | xr.Dataset,
    epsilon: float | None = None,
    rho: float | None = None,
    fit_radius: float | None = None,
    epsilon_rel: float = DEFAULT_EPSILON_REL,
    fit_radius_rel: float = DEFAULT_FIT_RADIUS_REL,
    plane_hessian: bool = True,
) -> dict[str, Any]:
    """Indices of the surface ``ds.loss(alpha, beta)`` (a landscape dataset or any such surface).

    epsilon, fit_radius: absolute radii in plane units (None: ``*_rel`` x the smaller grid
    half-extent). rho: threshold on the IQR-normalized loss (None: 0.1). Non-computable
    values are NaN (or inf for log kappa with a zero eigenvalue), explained in ``reasons``.
    Each index has its helper: :func:`ring_sharpness`, :func:`basin_areas`,
    :func:`landscape_shape`, :func:`fit_curvature`, :func:`plane_curvature`.
    """
    alpha, beta, L = _surface(ds)
    half_a = 0.5 * (alpha[-1] - alpha[0])
    half_b = 0.5 * (beta[-1] - beta[0])
    ref = min(half_a, half_b)
    eps, rho_v, fr, notes = index_radii(
        alpha, beta, epsilon, rho, fit_radius, epsilon_rel, fit_radius_rel
    )
    reasons: dict[str, str] = {}
    i0, j0 = _nearest(alpha), _nearest(beta)
    if alpha[i0] == 0 and beta[j0] == 0:
        L_star = float(L[i0, j0])
    else:  # a surface made elsewhere, without a node at the centre
        L_star = float(bilinear(alpha, beta, L, np.zeros((1, 2)))[0])
        notes["loss_center"] = "no grid node at alpha = beta = 0: L* interpolated bilinearly"
    dL = L - L_star
    q25, q75 = np.percentile(dL, [25.0, 75.0])
    iqr = float(q75 - q25)
    flat = not (iqr > 0 and math.isfinite(iqr))
    Ln = dL / iqr if not flat else None

    sharpness = basin = basin_conn = math.nan
    n_regions = 0
    if flat:
        why = f"the IQR of dL over the grid is {iqr:g} (flat surface): the normalized surface is undefined"
        for key in ("sharpness", "basin_area", "basin_area_connected", "hessian_eigenvalues"):
            reasons[key] = why
    else:
        sharpness, why = ring_sharpness(alpha, beta, Ln, eps)
        if why:
            reasons["sharpness"] = why
        basin, basin_conn, n_regions, why = basin_areas(alpha, beta, Ln, rho_v)
        if why:
            reasons["basin_area_connected"] = why

    shape = landscape_shape(Ln, n_regions)
    if flat:
        reasons["landscape_shape"] = reasons["sharpness"]

    curv, why_kappa, why_eig = fit_curvature(alpha, beta, L, dL, fr, iqr)
    if why_kappa:
        reasons["log_kappa"] = why_kappa
    if why_eig:
        reasons["hessian_eigenvalues"] = why_eig
    out_fit = {k: v for k, v in curv.items() if k.startswith("hessian_fit")}

    grid_area = float((alpha[-1] - alpha[0]) * (beta[-1] - beta[0]))
    result: dict[str, Any] = {
        "sharpness": sharpness,
        "basin_area": basin,
        "basin_area_connected": basin_conn,
        # Areas are in plane units^2 and scale with the weights; the fractions of the grid's
        # area compare across systems whose weights differ by orders of magnitude.
        "basin_area_fraction": basin / grid_area if math.isfinite(basin) else math.nan,
        "basin_area_connected_fraction": (
            basin_conn / grid_area if math.isfinite(basin_conn) else math.nan
        ),
        "basin_regions": int(n_regions),
        **shape,
        "log_kappa": curv["log_kappa"],
        "hessian_eigenvalues": curv["eigenvalues"],
        "hessian_eigenvalues_raw": curv["eigenvalues_raw"],
        "hessian_eigenvalue_signs": curv["signs"],
        "curvature": curv["kind"],
        **out_fit,
        "epsilon": eps,
        "epsilon_relative": eps / ref,
        "rho": rho_v,
        "fit_radius": fr,
        "fit_radius_relative": fr / ref,
        "n_angles": N_ANGLES,
        "half_extent_alpha": float(half_a),
        "half_extent_beta": float(half_b),
        "reference_half_extent": float(ref),
        "loss_center": L_star,
        "iqr": iqr,
        "n_alpha": int(alpha.size),
        "n_beta": int(beta.size),
    }
    if plane_hessian:
        plane, why = plane_curvature(ds, iqr)
        result.update(plane)
        reasons.update(why)
    result["reasons"] = reasons
    result["notes"] = notes
    return result
