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

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.files.contracts import KIND_ATTR, RUN_REQUIRED, spec_from_attrs
from critic_landscape.files.io import (
    json_safe,
    open_checked,
)
from critic_landscape.files.runs import resolve_episode
from critic_landscape.indices.compute import PLANE_ZERO_TOL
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


def _report_centre(
    ds: Any, kind: str, where: str, episode: Any, requested: str, names: list[str], spec: Any
) -> dict[str, Any]:
    """The centre of a curvature report: its episode (number and label), TD form and critic
    update, weights, batch, path weights (a run file) or own plane (a landscape file), and the
    samples dropped; a landscape file's episode and TD form checked against the request."""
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
    return {
        "ep": ep, "label": label, "td": td, "update": critic_update, "center": center,
        "batch": batch, "weights": weights, "own": own, "dropped": dropped,
    }  # fmt: skip


def _plane_entry(
    name: str,
    H: np.ndarray,
    eigval: np.ndarray,
    eigvec: np.ndarray,
    own: Plane | None,
    spec: Any,
    center: np.ndarray,
    weights: np.ndarray | None,
    batch: ReferenceBatch,
    seed: int,
) -> dict[str, Any]:
    """One plane's share of H (:func:`plane_capture`) with its seed, PCA variance and
    directions; the plane built as the landscapes build it (a landscape file's own plane for its
    projection, ``hessian`` from H's top-2 eigenvectors)."""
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
    entry["direction"] = plane.directions.tolist()
    return entry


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
    each plane's ``direction`` (2 x P) (needed by :func:`critic_landscape.curvature.curvature_file.write_curvature` for NetCDF).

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
    centre = _report_centre(ds, kind, where, episode, requested, names, spec)
    ep, label, td, critic_update = centre["ep"], centre["label"], centre["td"], centre["update"]
    center, batch, weights, own = (
        centre["center"],
        centre["batch"],
        centre["weights"],
        centre["own"],
    )
    dropped = centre["dropped"]

    from critic_landscape.curvature.lanczos import check_dense_hessian

    check_dense_hessian(spec.n_params, where)
    H = full_hessian(spec, center, batch)
    if not np.all(np.isfinite(H)):
        raise CriticLandscapeError(f"{where}: the Hessian at the centre is not finite")
    eigval, eigvec = hessian_spectrum(H)
    amax = float(np.max(np.abs(eigval))) if eigval.size else 0.0
    tol = ZERO_TOL * amax
    planes = {
        name: _plane_entry(name, H, eigval, eigvec, own, spec, center, weights, batch, seed)
        for name in names
    }
    if not include_matrices:
        for entry in planes.values():
            del entry["direction"]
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
        from critic_landscape.files.ncfile import read_file
        from critic_landscape.landscape.offpolicy import (
            check_head,
            head_trajectory,
            offpolicy_episode,
            replay_reference_batch,
        )

        where = f"off-policy run file {source}"
        ds = read_file(source, "offpolicy_run")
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
