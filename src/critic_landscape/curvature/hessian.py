"""Curvature of the critic match loss beyond the plane: the full-space Hessian and what a plane sees.

A landscape shows L on a 2-D slice ``c + alpha d1 + beta d2`` of a P-dimensional weight space
(P = 36 for the cart-pole critic, 111 for the spacecraft critic). This module computes the exact
Hessian H (P x P) of L at the centre c (torch autograd, :func:`~critic_landscape.landscape.
full_hessian`), its spectrum, and how much of the strongest curvature each plane captures.

Definitions (docs/evolution_curvature.md). Eigenvalues lambda_1..lambda_P of H are sorted by
decreasing magnitude (|lambda_1| >= |lambda_2| >= ...), eigenvectors v_i. For a plane with
directions D (2, P) (rows d1, d2; any two independent vectors) let Q (2, P) be an orthonormal
basis of span(D) (QR of D^T):

* ``plane_hessian`` = D H D^T (2, 2): the Hessian of f(a, b) = L(c + a d1 + b d2) at 0, in the
  plane's own coordinates (what :func:`~critic_landscape.landscape.plane_hessian` returns);
* ``restricted_eigenvalues``: eigenvalues of Q H Q^T (the Ritz values of H on the plane), sorted
  by decreasing magnitude; basis-independent, so comparable between planes;
* ``captured_fraction`` = ||Q H Q^T||_F / sqrt(lambda_1^2 + lambda_2^2), in [0, 1]: the singular
  values of a compression never exceed those of H (Cauchy interlacing), so only the plane of the
  top-2 |eigenvalue| eigenvectors (the ``hessian`` projection) reaches 1;
* ``subspace_overlap`` = ||V2^T Q^T||_F^2 / 2 in [0, 1] with V2 = [v_1, v_2]: the mean squared
  cosine of the two ``principal_angles`` between span(D) and span(v_1, v_2);
* ``frobenius_fraction`` = ||Q H Q^T||_F / ||H||_F: the share of all curvature the plane sees;
* ``rayleigh_quotients`` = d_i^T H d_i / d_i^T d_i: the curvature along each axis.

The top-2 eigenspace is well defined only when |lambda_2| > |lambda_3|; ``eigengap_23`` =
(|lambda_2| - |lambda_3|) / |lambda_1| says how well (the overlap is meaningless near 0).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.curvature.indices import PLANE_ZERO_TOL
from critic_landscape.files.contracts import KIND_ATTR, RUN_REQUIRED, cf_attrs, spec_from_attrs
from critic_landscape.files.io import (
    float_or_nan,
    json_safe,
    open_checked,
    write_json,
    write_netcdf,
)
from critic_landscape.files.runs import resolve_episode
from critic_landscape.landscape.batch import (
    DEFAULT_CRITIC_UPDATE,
    ReferenceBatch,
    check_td_form_request,
    critic_update_of,
    resolve_td_form,
)
from critic_landscape.landscape.dataset import batch_from_landscape, plane_from_landscape
from critic_landscape.landscape.loss import full_hessian
from critic_landscape.landscape.projection import PROJECTIONS, Plane, hessian_plane
from critic_landscape.landscape.run_landscape import make_plane, run_reference_batch
from critic_landscape.settings.checks import whole_number

DEFAULT_PROJECTIONS = ("pca", "random", "hessian")
_LANDSCAPE_REQUIRED = (
    "center",
    "direction",
    "reference_input",
    "reference_prev_input",
    "reference_target",
    "reference_reward",
    "reference_failed",
)
# An eigenvalue counts as zero when |lambda| <= ZERO_TOL x max |lambda| (rounding of a P ~ 100
# float64 Hessian is ~1e-14 relative): the indices' tolerance for the plane Hessian.
ZERO_TOL = PLANE_ZERO_TOL
PLANE_KEYS = (
    "captured_fraction",
    "subspace_overlap",
    "frobenius_fraction",
    "principal_angles_deg",
    "plane_hessian",
    "restricted_eigenvalues",
    "rayleigh_quotients",
    "directions_orthonormal",
)


# --------------------------------------------------------------------------------------------
# Linear algebra
# --------------------------------------------------------------------------------------------


def _sign_fixed(v: np.ndarray) -> np.ndarray:
    # As projection._deterministic_sign: the largest-|entry| (first on ties) is positive.
    return v if v[np.argmax(np.abs(v))] >= 0 else -v


def hessian_spectrum(hessian: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigen-decomposition of a symmetric (P, P) matrix, sorted by decreasing |eigenvalue|.

    Returns eigenvalues (P,) (ties in magnitude: the larger value first) and eigenvectors (P, P)
    as columns, each signed so that its largest-magnitude entry is positive.
    """
    H = np.asarray(hessian, dtype=np.float64)
    if H.ndim != 2 or H.shape[0] != H.shape[1] or not np.all(np.isfinite(H)):
        raise CriticLandscapeError(f"Hessian must be a finite square matrix, got shape {H.shape}")
    w, V = np.linalg.eigh(0.5 * (H + H.T))
    order = np.lexsort((-w, -np.abs(w)))
    w, V = w[order], V[:, order]
    V = np.column_stack([_sign_fixed(V[:, k]) for k in range(V.shape[1])])
    return w, V


def _orthonormal_basis(directions: np.ndarray) -> np.ndarray:
    D = np.asarray(directions, dtype=np.float64)
    q, r = np.linalg.qr(D.T)
    if np.min(np.abs(np.diag(r))) <= 1e-12 * np.max(np.abs(np.diag(r))):
        raise CriticLandscapeError("plane directions are zero or linearly dependent")
    return q.T


def plane_capture(
    hessian: np.ndarray,
    directions: np.ndarray,
    eigenvalues: np.ndarray | None = None,
    eigenvectors: np.ndarray | None = None,
) -> dict[str, Any]:
    """How much of the Hessian's top curvature a plane with directions (2, P) captures.

    eigenvalues, eigenvectors: :func:`hessian_spectrum` of ``hessian`` (computed if None).
    Returns the quantities of the module docstring (floats and lists; angles in degrees).
    """
    H = np.asarray(hessian, dtype=np.float64)
    D = np.asarray(directions, dtype=np.float64)
    if D.shape != (2, H.shape[0]):
        raise CriticLandscapeError(f"directions must have shape (2, {H.shape[0]}), got {D.shape}")
    if eigenvalues is None or eigenvectors is None:
        eigenvalues, eigenvectors = hessian_spectrum(H)
    Q = _orthonormal_basis(D)
    R = Q @ H @ Q.T
    R = 0.5 * (R + R.T)
    ritz = np.linalg.eigvalsh(R)
    ritz = ritz[np.lexsort((-ritz, -np.abs(ritz)))]
    top = math.hypot(float(eigenvalues[0]), float(eigenvalues[1]))
    fro_H = float(np.linalg.norm(H))
    fro_R = float(np.linalg.norm(R))
    V2 = eigenvectors[:, :2]
    cosines = np.clip(np.linalg.svd(V2.T @ Q.T, compute_uv=False), 0.0, 1.0)
    angles = np.degrees(np.arccos(cosines))  # svd: cosines descending, so angles ascending
    PH = D @ H @ D.T
    PH = 0.5 * (PH + PH.T)
    norms2 = np.einsum("ij,ij->i", D, D)
    return {
        "captured_fraction": fro_R / top if top > 0 else math.nan,
        "subspace_overlap": float(np.sum(cosines**2) / 2.0),
        "frobenius_fraction": fro_R / fro_H if fro_H > 0 else math.nan,
        "principal_angles_deg": [float(a) for a in angles],
        "plane_hessian": PH.tolist(),
        "restricted_eigenvalues": [float(v) for v in ritz],
        "rayleigh_quotients": [float(v) for v in np.diag(PH) / norms2],
        "directions_orthonormal": bool(np.allclose(D @ D.T, np.eye(2), rtol=0, atol=1e-12)),
    }


# --------------------------------------------------------------------------------------------
# Reports from run or landscape files
# --------------------------------------------------------------------------------------------


def _check_projections(projections: Any) -> list[str]:
    if isinstance(projections, str):
        projections = [projections]
    try:
        names = [str(p) for p in projections]
    except TypeError:
        raise CriticLandscapeError(f"projections must be a list of names, got {projections!r}") from None  # fmt: skip
    if not names:
        raise CriticLandscapeError("give at least one projection")
    unknown = [p for p in names if p not in PROJECTIONS]
    if unknown:
        raise CriticLandscapeError(
            f"unknown projection(s) {', '.join(unknown)} (known: {', '.join(PROJECTIONS)})"
        )
    return list(dict.fromkeys(names))


def _centre_from_run(
    ds: xr.Dataset, where: str, episode: Any, td_form: str, spec: MLPSpec
) -> tuple[int, np.ndarray, ReferenceBatch, np.ndarray, int]:
    ep = resolve_episode(ds, episode, where)
    weights = ds["critic_weights"].transpose("episode", ...).values.astype(np.float64)
    if weights.ndim != 2 or weights.shape[1] != spec.n_params:
        raise CriticLandscapeError(
            f"{where}: critic_weights has {weights.shape[1:]} weights per episode, critic_spec needs {spec.n_params}"
        )
    center = weights[int(np.flatnonzero(ds["episode"].values == ep)[0])]
    if not np.all(np.isfinite(center)):
        raise CriticLandscapeError(
            f"{where}: the critic weights of episode {ep} are not finite (diverged run)"
        )
    batch, _, dropped = run_reference_batch(ds, ep, spec, center, td_form)
    return ep, center, batch, weights, dropped


def curvature_report(
    source: str | Path,
    projections: Sequence[str] = DEFAULT_PROJECTIONS,
    episode: Any = None,
    seed: int = 0,
    td_form: str | None = None,
    include_matrices: bool = True,
) -> dict[str, Any]:
    """Full-space Hessian of the critic match loss at a centre and the planes' share of it.

    source: a run file (the centre is ``episode``'s end weights, default ``final``; its batch
    and targets as for ``landscape_data_from_run_file``; ``td_form`` None or ``auto``: the
    frozen-target form of the run's critic_update) or a landscape file (its centre, stored batch
    and targets; ``episode`` and a ``td_form`` other than None/``auto``, if given, must match the
    file). projections: planes to assess, built exactly as the landscapes build them
    (``random``/``filter`` seeded by ``seed``; ``hessian`` = the top-2 |eigenvalue| eigenvectors
    of this H). From a landscape file, its own plane stands for its projection;
    ``pca`` needs the trajectory, so it is available only as the file's own plane.
    include_matrices: also return ``hessian`` (P x P), ``eigenvectors`` (P x P, columns) and
    each plane's ``direction`` (2 x P) (needed by :func:`write_curvature` for NetCDF).

    Returns a JSON-ready dict (non-finite numbers as None); see the module docstring.
    """
    names = _check_projections(projections)
    whole_number(seed, "seed")
    requested = "auto" if td_form is None else check_td_form_request(td_form)
    ds = open_checked(source, kind=None, what="run or landscape file")
    kind = ds.attrs.get(KIND_ATTR)
    if kind not in ("run", "landscape"):
        raise CriticLandscapeError(
            f"{source} is neither a run nor a landscape file (critic_landscape_kind = {kind!r})"
        )
    where = f"{kind} file {source}"
    need = RUN_REQUIRED if kind == "run" else _LANDSCAPE_REQUIRED
    missing = [n for n in need if n not in ds.variables]
    if missing:
        raise CriticLandscapeError(f"{where} lacks required variable(s) {', '.join(missing)}")
    spec = spec_from_attrs(ds.attrs, "critic_spec", where)
    weights = None
    own: Plane | None = None
    if kind == "run":
        critic_update = critic_update_of(ds, where)
        td = resolve_td_form(requested, critic_update)
        ep, center, batch, weights, dropped = _centre_from_run(
            ds, where, "final" if episode is None else episode, td, spec
        )
        label = "final" if episode is None else str(episode)
    else:
        td = str(ds.attrs.get("td_form", ""))
        # Files from before the critic_update setting come from si2001 runs.
        critic_update = str(ds.attrs.get("critic_update", DEFAULT_CRITIC_UPDATE))
        if requested != "auto" and requested != td:
            raise CriticLandscapeError(
                f"{where} was made with td_form {td!r}; its stored targets cannot give {requested!r}"
            )
        ep = int(ds.attrs.get("reference_episode", -1))
        label = str(ds.attrs.get("reference_episode_label", ep))
        if episode is not None and str(episode) not in (label, str(ep)):
            raise CriticLandscapeError(
                f"{where} is centred on episode {ep} ({label}), not {episode!r}; use the run file"
            )
        own = plane_from_landscape(ds)
        center = np.array(own.center)  # writable: torch warns on read-only arrays
        batch = batch_from_landscape(ds)
        dropped = int(ds.attrs.get("samples_dropped", 0))
        if "pca" in names and own.kind != "pca":
            raise CriticLandscapeError(
                f"{where} is a {own.kind} landscape: the pca plane needs the run's trajectory, "
                "give the run file instead"
            )
    if center.size != spec.n_params:
        raise CriticLandscapeError(
            f"{where}: the centre has {center.size} weights, critic_spec needs {spec.n_params}"
        )

    from critic_landscape.curvature.lanczos import check_dense_hessian

    check_dense_hessian(spec.n_params, where)
    H = full_hessian(spec, center, batch)
    if not np.all(np.isfinite(H)):
        raise CriticLandscapeError(f"{where}: the Hessian at the centre is not finite")
    eigval, eigvec = hessian_spectrum(H)
    amax = float(np.max(np.abs(eigval))) if eigval.size else 0.0
    tol = ZERO_TOL * amax
    planes: dict[str, dict[str, Any]] = {}
    for name in names:
        if own is not None and name == own.kind:
            plane = own
        elif name == "hessian":
            plane = hessian_plane(center, H)
        else:
            plane = make_plane(name, spec, center, weights, batch, seed)
        entry = plane_capture(H, plane.directions, eigval, eigvec)
        entry["direction_seed"] = -1 if plane.seed is None else int(plane.seed)
        if plane.explained_variance_ratio is not None:
            entry["explained_variance_ratio"] = [float(v) for v in plane.explained_variance_ratio]
        if include_matrices:
            entry["direction"] = plane.directions.tolist()
        planes[name] = entry
    abs_sorted = np.abs(eigval)
    gap = (abs_sorted[1] - abs_sorted[2]) / abs_sorted[0] if eigval.size > 2 and amax > 0 else None
    from critic_landscape.landscape.loss import critic_match_loss

    report: dict[str, Any] = {
        "critic_landscape_kind": "curvature",
        "source": str(source),
        "source_kind": kind,
        "system": ds.attrs.get("system", "unknown"),
        "model": ds.attrs.get("model", "unknown"),
        "seed": int(ds.attrs.get("seed", -1)),
        "episode": int(ep),
        "episode_label": label,
        "td_form": td,
        "td_form_requested": requested,
        "critic_update": critic_update,
        "gamma": float(batch.gamma),
        "n_params": int(spec.n_params),
        "n_samples": int(batch.n_samples),
        "samples_dropped": dropped,
        "loss_center": float(critic_match_loss(spec, center, batch)),
        "critic_spec": spec.to_dict(),
        "critic_param_name": spec.param_names()
        if hasattr(spec, "param_names")
        else [f"w{i}" for i in range(spec.n_params)],
        "eigenvalue_order": "decreasing |lambda| (ties: larger value first)",
        "eigenvalues": [float(v) for v in eigval],
        "n_positive": int(np.sum(eigval > tol)),
        "n_negative": int(np.sum(eigval < -tol)),
        "n_zero": int(np.sum(np.abs(eigval) <= tol)),
        "zero_tolerance": tol,
        "trace": float(np.trace(H)),
        "frobenius_norm": float(np.linalg.norm(H)),
        "top2_norm": math.hypot(float(eigval[0]), float(eigval[1])),
        "eigengap_23": None if gap is None else float(gap),
        "hessian_symmetry_error": float(np.max(np.abs(H - H.T))),
        "projections": names,
        "planes": planes,
        "units": "loss per (weight unit)^2; angles in degrees; fractions dimensionless",
    }
    if include_matrices:
        report["hessian"] = H.tolist()
        report["eigenvectors"] = eigvec.tolist()
        report["center"] = center.tolist()
    return json_safe(report)


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------

_SCALARS = (
    "source",
    "source_kind",
    "system",
    "model",
    "seed",
    "episode",
    "episode_label",
    "td_form",
    "td_form_requested",
    "critic_update",
    "gamma",
    "n_params",
    "n_samples",
    "samples_dropped",
    "loss_center",
    "eigenvalue_order",
    "n_positive",
    "n_negative",
    "n_zero",
    "zero_tolerance",
    "trace",
    "frobenius_norm",
    "top2_norm",
    "eigengap_23",
    "hessian_symmetry_error",
    "units",
)


def curvature_dataset(report: dict[str, Any]) -> xr.Dataset:
    """The curvature report as a NetCDF-ready dataset (needs ``include_matrices=True``).

    hessian(critic_param, critic_param_b), eigenvalues(eig), eigenvectors(critic_param, eig),
    center(critic_param), and per plane: direction(plane, axis, critic_param),
    plane_hessian(plane, axis, axis_b), restricted_eigenvalues(plane, plane_eig),
    captured_fraction(plane), subspace_overlap(plane), frobenius_fraction(plane),
    principal_angles(plane, angle) [degree], rayleigh_quotient(plane, axis).
    """
    for key in ("hessian", "eigenvectors", "center"):
        if key not in report:
            raise CriticLandscapeError(
                f"the curvature report lacks {key!r}: build it with include_matrices=True"
            )
    planes = report["planes"]
    names = list(planes)
    if any("direction" not in planes[n] for n in names):
        raise CriticLandscapeError("the curvature report lacks plane directions")
    H = np.asarray(report["hessian"], dtype=np.float64)
    P = H.shape[0]

    def per(key: str) -> np.ndarray:
        return np.array([float_or_nan(planes[n][key]) for n in names])

    def per_list(key: str) -> np.ndarray:
        return np.array([[float_or_nan(v) for v in planes[n][key]] for n in names])

    data: dict[str, Any] = {
        "hessian": (("critic_param", "critic_param_b"), H, cf_attrs("1", "exact Hessian of the critic match loss at the centre")),
        "eigenvalues": (("eig",), np.asarray([float_or_nan(v) for v in report["eigenvalues"]]), cf_attrs("1", "Hessian eigenvalues, decreasing |lambda|")),
        "eigenvectors": (("critic_param", "eig"), np.asarray(report["eigenvectors"], dtype=np.float64), cf_attrs("1", "unit eigenvectors (columns), largest-|entry| positive")),
        "center": (("critic_param",), np.asarray(report["center"], dtype=np.float64), cf_attrs("1", "critic weights at the centre")),
        "direction": (("plane", "axis", "critic_param"), np.asarray([planes[n]["direction"] for n in names], dtype=np.float64), cf_attrs("1", "plane directions d1 (alpha), d2 (beta)")),
        "plane_hessian": (("plane", "axis", "axis_b"), np.asarray([planes[n]["plane_hessian"] for n in names], dtype=np.float64), cf_attrs("1", "D H D^T: Hessian of L(c + a d1 + b d2) in plane coordinates")),
        "restricted_eigenvalues": (("plane", "plane_eig"), per_list("restricted_eigenvalues"), cf_attrs("1", "eigenvalues of Q H Q^T (Q orthonormal basis of the plane), decreasing |.|")),
        "captured_fraction": (("plane",), per("captured_fraction"), cf_attrs("1", "||Q H Q^T||_F / sqrt(lambda_1^2 + lambda_2^2)")),
        "subspace_overlap": (("plane",), per("subspace_overlap"), cf_attrs("1", "||V2^T Q^T||_F^2 / 2, V2 = top-2 |eigenvalue| eigenvectors")),
        "frobenius_fraction": (("plane",), per("frobenius_fraction"), cf_attrs("1", "||Q H Q^T||_F / ||H||_F")),
        "principal_angles": (("plane", "angle"), per_list("principal_angles_deg"), cf_attrs("degree", "principal angles between the plane and span(v_1, v_2), ascending")),
        "rayleigh_quotient": (("plane", "axis"), per_list("rayleigh_quotients"), cf_attrs("1", "d_i^T H d_i / d_i^T d_i")),
        "direction_seed": (("plane",), np.array([int(planes[n].get("direction_seed", -1)) for n in names], dtype=np.int64), cf_attrs("1", "seed of random/filter directions, -1 otherwise")),
    }  # fmt: skip
    coords: dict[str, Any] = {
        "critic_param": ("critic_param", np.arange(P), cf_attrs("1", "index into the flat critic weight vector")),
        "critic_param_b": ("critic_param_b", np.arange(P), cf_attrs("1", "index into the flat critic weight vector (second Hessian index)")),
        "eig": ("eig", np.arange(P), cf_attrs("1", "eigenvalue rank by decreasing magnitude")),
        "plane": ("plane", np.array(names), {"long_name": "projection of the plane"}),
        "axis": ("axis", np.array(["alpha", "beta"]), {"long_name": "plane axis"}),
        "axis_b": ("axis_b", np.array(["alpha", "beta"]), {"long_name": "plane axis (second index)"}),
    }  # fmt: skip
    if "critic_param_name" in report:
        coords["critic_param_name"] = (
            "critic_param",
            np.array(report["critic_param_name"]),
            {"long_name": "critic weight label"},
        )
    ds = xr.Dataset(data, coords=coords)
    attrs = {k: report[k] for k in _SCALARS if k in report}
    attrs["critic_spec"] = json.dumps(report.get("critic_spec", {}))
    attrs["projections"] = json.dumps(names)
    evr = {n: planes[n]["explained_variance_ratio"] for n in names if "explained_variance_ratio" in planes[n]}  # fmt: skip
    attrs["explained_variance_ratio"] = json.dumps(evr)
    ds.attrs.update({k: ("none" if v is None else v) for k, v in attrs.items()})
    return ds


def report_from_dataset(ds: xr.Dataset) -> dict[str, Any]:
    """Inverse of :func:`curvature_dataset` (a curvature NetCDF back to the report dict)."""
    need = ("hessian", "eigenvalues", "eigenvectors", "center", "direction", "captured_fraction")
    missing = [n for n in need if n not in ds.variables]
    if missing:
        raise CriticLandscapeError(f"curvature dataset lacks {', '.join(missing)}")
    names = [str(n) for n in ds["plane"].values]
    evr = json.loads(ds.attrs.get("explained_variance_ratio", "{}"))
    planes: dict[str, dict[str, Any]] = {}
    for i, n in enumerate(names):
        entry = {
            "captured_fraction": float(ds["captured_fraction"].values[i]),
            "subspace_overlap": float(ds["subspace_overlap"].values[i]),
            "frobenius_fraction": float(ds["frobenius_fraction"].values[i]),
            "principal_angles_deg": ds["principal_angles"].values[i].tolist(),
            "plane_hessian": ds["plane_hessian"].values[i].tolist(),
            "restricted_eigenvalues": ds["restricted_eigenvalues"].values[i].tolist(),
            "rayleigh_quotients": ds["rayleigh_quotient"].values[i].tolist(),
            "direction_seed": int(ds["direction_seed"].values[i]),
            "direction": ds["direction"].values[i].tolist(),
        }
        D = ds["direction"].values[i]
        entry["directions_orthonormal"] = bool(np.allclose(D @ D.T, np.eye(2), rtol=0, atol=1e-12))
        if n in evr:
            entry["explained_variance_ratio"] = evr[n]
        planes[n] = entry
    report: dict[str, Any] = {"critic_landscape_kind": "curvature"}
    for k in _SCALARS:
        if k in ds.attrs:
            v = ds.attrs[k]
            v = None if isinstance(v, str) and v == "none" else v
            report[k] = v.item() if isinstance(v, np.generic) else v
    report.update(
        {
            "critic_spec": json.loads(ds.attrs.get("critic_spec", "{}")),
            "eigenvalues": ds["eigenvalues"].values.tolist(),
            "hessian": ds["hessian"].values.tolist(),
            "eigenvectors": ds["eigenvectors"].values.tolist(),
            "center": ds["center"].values.tolist(),
            "projections": names,
            "planes": planes,
        }
    )
    if "critic_param_name" in ds.coords:
        report["critic_param_name"] = [str(v) for v in ds["critic_param_name"].values]
    return json_safe(report)


def write_curvature(report: dict[str, Any] | xr.Dataset, path: str | Path) -> Path:
    """Write a curvature report atomically: ``.json`` (the dict) or ``.nc`` (kind "curvature").

    report: the dict of :func:`curvature_report` or the dataset of :func:`curvature_dataset`.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".json", ".nc"):
        raise CriticLandscapeError(f"curvature output must end in .json or .nc, got {path}")
    if isinstance(report, xr.Dataset):
        if suffix == ".json":
            return write_json(report_from_dataset(report), path)
        ds = report
    else:
        if suffix == ".json":
            return write_json(json_safe(report), path)
        ds = curvature_dataset(report)
    title = f"critic match loss Hessian and plane curvature ({ds.attrs.get('system', 'critic')})"
    return write_netcdf(ds, path, kind="curvature", title=title)


def open_curvature(path: str | Path) -> dict[str, Any]:
    """Read a curvature file (``.json`` or ``.nc``) back as the report dict."""
    path = Path(path)
    if path.suffix.lower() == ".json":
        if not path.exists():
            raise CriticLandscapeError(f"curvature file not found: {path}")
        try:
            report = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise CriticLandscapeError(f"{path} is not valid JSON ({exc})") from None
        if not isinstance(report, dict) or report.get("critic_landscape_kind") != "curvature":
            raise CriticLandscapeError(f"{path} is not a critic-landscape curvature file")
        return report
    return report_from_dataset(open_checked(path, kind="curvature", what="curvature file"))


def lanczos_report(
    source: str | Path,
    top_k: int = 4,
    seed: int = 0,
    episode: Any = None,
    head: str | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """The top-k Lanczos curvature (landscape.lanczos.lanczos_curvature) of a landscape file
    (its centre, batch and plane; any critic, ADHDP or off-policy) or of an off-policy run file
    (``head``'s or the heads' mean loss at ``episode``, default final, with no plane)."""
    from critic_landscape.curvature.lanczos import lanczos_curvature
    from critic_landscape.files.ncfile import file_kind, read_nc

    whole_number(top_k, "--top-k", 1)
    kind = file_kind(source, "run or landscape file")
    if kind == "landscape":
        ds = read_nc(source, kind="landscape", required=_LANDSCAPE_REQUIRED, what="landscape file")
        if head is not None:
            raise CriticLandscapeError("--head applies to an off-policy run file; a landscape file has its own")  # fmt: skip
        spec = spec_from_attrs(ds.attrs, "critic_spec", f"landscape file {source}")
        plane = plane_from_landscape(ds)
        center, batch = np.array(plane.center), batch_from_landscape(ds)
        ep = int(ds.attrs.get("reference_episode", -1))
    elif kind == "offpolicy_run":
        from critic_landscape.landscape.offpolicy import (
            check_head,
            head_trajectory,
            offpolicy_episode,
            read_offpolicy_run,
            replay_reference_batch,
        )

        where = f"off-policy run file {source}"
        ds = read_offpolicy_run(source)
        head = check_head(ds, head, where)
        ep = offpolicy_episode(ds, "final" if episode is None else episode, where)
        spec, weights = head_trajectory(ds, head, where)
        center = weights[int(np.flatnonzero(ds["episode"] == ep)[0])]
        batch = replay_reference_batch(ds, ep, getattr(spec, "heads", 1))
        plane = None
    else:
        raise CriticLandscapeError(
            f"{source} is a {kind} file: the Lanczos mode reads a landscape file or an off-policy run file"  # fmt: skip
        )
    report = lanczos_curvature(spec, center, batch, plane, int(top_k), seed, progress)
    report.update({"source": str(source), "source_kind": kind, "episode": ep, "seed": int(seed),
                   "system": ds.attrs.get("system", ds.attrs.get("env_id", "unknown"))})  # fmt: skip
    return json_safe(report)
