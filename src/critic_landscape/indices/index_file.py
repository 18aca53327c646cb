"""The indices of a surface file, and the intervals a comparable landscape file stores.

The file edge of :mod:`critic_landscape.indices.compute`: :func:`read_surface` reads a
landscape (or any file with ``loss(alpha, beta)``) with netCDF4 alone, :func:`indices_from_file`
gives its indices as strict JSON, and :func:`uncertainty_fields` turns a comparable landscape's
stored per-plane and per-resample values (:mod:`critic_landscape.comparable.uncertainty`) into
intervals.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from critic_landscape.files.io import json_safe
from critic_landscape.files.ncfile import NcData, read_nc, values_in
from critic_landscape.indices.compute import (
    DEFAULT_EPSILON_REL,
    DEFAULT_FIT_RADIUS_REL,
    INTERVAL_INDICES,
    compute_indices,
)

if TYPE_CHECKING:
    import xarray as xr

# An interval is the central 95 % of the finite values (linear percentiles).
INTERVAL_PERCENTILES = (2.5, 97.5)


def read_surface(path: str | Path) -> NcData:
    """A surface file's loss, axes, stored plane Hessian and attributes, read without xarray.

    The reference batch and plane are read too only when the file holds no ``plane_hessian``
    (a landscape from before it was stored, or a surface made elsewhere).
    """
    need = ("loss", "alpha", "beta")
    extra = [
        f"uncertainty_{k}_{i}" for k in ("plane", "bootstrap", "coarse") for i in INTERVAL_INDICES
    ]
    ds = read_nc(
        path, required=need, what="loss surface", variables=(*need, "plane_hessian", *extra)
    )
    if "plane_hessian" not in ds.variables:
        ds = read_nc(path, required=need, what="loss surface")
    return ds


def indices_from_file(
    path: str | Path,
    epsilon: float | None = None,
    rho: float | None = None,
    fit_radius: float | None = None,
    epsilon_rel: float = DEFAULT_EPSILON_REL,
    fit_radius_rel: float = DEFAULT_FIT_RADIUS_REL,
    surface: NcData | None = None,
) -> dict[str, Any]:
    """Indices of any NetCDF file with ``loss(alpha, beta)`` and its coordinates, as strict JSON.

    Non-finite values become None (``reasons`` explains each); log kappa = inf (a zero
    eigenvalue) also becomes None. The exact plane Hessian is the file's ``plane_hessian``, or
    computed when the file carries the critic spec, plane and reference batch. surface: the
    file as :func:`read_surface` read it, when the caller has it already.
    """
    ds = read_surface(path) if surface is None else surface
    result = compute_indices(ds, epsilon, rho, fit_radius, epsilon_rel, fit_radius_rel)
    result["file"] = str(path)
    return json_safe(result)


def index_interval(values: np.ndarray) -> list[float] | None:
    """[lo, hi]: the central 95 % (INTERVAL_PERCENTILES) of the finite values, None below 2."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size < 2:
        return None
    lo, hi = np.percentile(v, INTERVAL_PERCENTILES)
    return [float(lo), float(hi)]


def uncertainty_fields(ds: NcData | xr.Dataset) -> dict[str, Any]:
    """The intervals a comparable landscape file stores the values of (landscape.uncertainty):
    ``{index}_plane_interval``, ``{index}_bootstrap_interval`` ([lo, hi] or None) and
    ``{index}_coarse`` (the own plane on the planes' coarse grid) for every index of
    INTERVAL_INDICES, with the numbers of planes and resamples; {} for a file without."""
    if "uncertainty_planes" not in ds.attrs:
        return {}
    out: dict[str, Any] = {
        "uncertainty_planes": int(ds.attrs["uncertainty_planes"]),
        "uncertainty_resamples": int(ds.attrs["uncertainty_resamples"]),
        "uncertainty_resolution": int(ds.attrs["uncertainty_resolution"]),
        "uncertainty_seed": int(ds.attrs["uncertainty_seed"]),
    }
    for index in INTERVAL_INDICES:
        for kind in ("plane", "bootstrap"):
            name = f"uncertainty_{kind}_{index}"
            values = values_in(ds, name) if name in ds.variables else np.empty(0)
            out[f"{index}_{kind}_interval"] = index_interval(values)
        # the own plane on the random planes' coarse grid: what the plane interval compares with
        name = f"uncertainty_coarse_{index}"
        coarse = values_in(ds, name) if name in ds.variables else np.empty(0)
        out[f"{index}_coarse"] = (
            float(coarse[0]) if coarse.size and np.isfinite(coarse[0]) else None
        )
    return out
