"""The curvature report's files: JSON or NetCDF (:func:`write_curvature`), read back as the
report dict (:func:`open_curvature`). The report itself is
:func:`critic_landscape.curvature.hessian.curvature_report`'s.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from critic_landscape import CriticLandscapeError
from critic_landscape.files.io import (
    float_or_nan,
    json_safe,
    open_file,
    write_json,
    write_netcdf,
)
from critic_landscape.files.variables import declared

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
        "hessian": declared("curvature", "hessian", H),
        "eigenvalues": declared("curvature", "eigenvalues", np.asarray([float_or_nan(v) for v in report["eigenvalues"]])),
        "eigenvectors": declared("curvature", "eigenvectors", np.asarray(report["eigenvectors"], dtype=np.float64)),
        "center": declared("curvature", "center", np.asarray(report["center"], dtype=np.float64)),
        "direction": declared("curvature", "direction", np.asarray([planes[n]["direction"] for n in names], dtype=np.float64)),
        "plane_hessian": declared("curvature", "plane_hessian", np.asarray([planes[n]["plane_hessian"] for n in names], dtype=np.float64)),
        "restricted_eigenvalues": declared("curvature", "restricted_eigenvalues", per_list("restricted_eigenvalues")),
        "captured_fraction": declared("curvature", "captured_fraction", per("captured_fraction")),
        "subspace_overlap": declared("curvature", "subspace_overlap", per("subspace_overlap")),
        "frobenius_fraction": declared("curvature", "frobenius_fraction", per("frobenius_fraction")),
        "principal_angles": declared("curvature", "principal_angles", per_list("principal_angles_deg")),
        "rayleigh_quotient": declared("curvature", "rayleigh_quotient", per_list("rayleigh_quotients")),
        "direction_seed": declared("curvature", "direction_seed", np.array([int(planes[n].get("direction_seed", -1)) for n in names], dtype=np.int64)),
    }  # fmt: skip
    coords: dict[str, Any] = {
        "critic_param": declared("curvature", "critic_param", np.arange(P)),
        "critic_param_b": declared("curvature", "critic_param_b", np.arange(P)),
        "eig": declared("curvature", "eig", np.arange(P)),
        "plane": declared("curvature", "plane", np.array(names)),
        "axis": declared("curvature", "axis", np.array(["alpha", "beta"])),
        "axis_b": declared("curvature", "axis_b", np.array(["alpha", "beta"])),
    }  # fmt: skip
    if "critic_param_name" in report:
        coords["critic_param_name"] = declared(
            "curvature", "critic_param_name", np.array(report["critic_param_name"])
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
    return report_from_dataset(open_file(path, "curvature"))
