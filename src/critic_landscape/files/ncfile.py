"""A NetCDF file as numpy arrays, read and written with netCDF4 alone.

The landscape and indices jobs compute in tens of milliseconds; importing xarray (and with it
pandas) costs them ~0.7 s each. :class:`NcData` holds what they read and write: variables as
(dims, values, attrs), which of them are coordinates, and the global attributes. It writes the
layout xarray's netCDF4 backend writes (float variables with a NaN ``_FillValue``,
variable-length strings, non-dimension coordinates named in each variable's ``coordinates``
attribute), so that :func:`xarray.open_dataset` gives the same dataset as for a file
:func:`critic_landscape.files.io.write_netcdf` wrote (tests/test_ncfile.py holds the two to
``xarray.testing.assert_identical``). :meth:`NcData.to_xarray` converts for everything else.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.files.contracts import KIND_ATTR, contract
from critic_landscape.files.io import (
    atomic_path,
    check_contents,
    clean_attrs,
    global_attrs,
    write_netcdf,
)
from critic_landscape.files.probe_ref import (
    PROBE_BATCH,
    PROBE_BATCH_COORDS,
    batch_entries,
    holds_probe_by_reference,
    probe_names,
    resolve_probe,
)
from critic_landscape.files.variables import check_declared

if TYPE_CHECKING:
    import xarray as xr


@dataclass
class NcVar:
    """One variable: dimension names, values (numpy, shape = the dims' sizes), attributes."""

    dims: tuple[str, ...]
    values: np.ndarray
    attrs: dict[str, Any] = field(default_factory=dict)


@dataclass
class NcData:
    """A dataset of named numpy variables; ``coords`` names the ones that are coordinates."""

    variables: dict[str, NcVar] = field(default_factory=dict)
    coords: list[str] = field(default_factory=list)
    attrs: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.variables[name].values

    def __contains__(self, name: object) -> bool:
        return name in self.variables

    def add(
        self, name: str, dims: Iterable[str], values: Any, attrs: Mapping[str, Any] | None = None,
        coord: bool = False,
    ) -> None:  # fmt: skip
        """Add (or replace) a variable; ``coord`` marks it a coordinate."""
        values = np.asarray(values)
        dims = tuple(dims)
        if values.ndim != len(dims):
            raise ValueError(f"{name}: {values.ndim}-D values for dims {dims}")
        self.variables[name] = NcVar(dims, values, dict(attrs or {}))
        if coord and name not in self.coords:
            self.coords.append(name)
        elif not coord and name in self.coords:
            self.coords.remove(name)

    @property
    def sizes(self) -> dict[str, int]:
        """Length of each dimension."""
        out: dict[str, int] = {}
        for name, var in self.variables.items():
            for dim, n in zip(var.dims, var.values.shape, strict=True):
                if out.setdefault(dim, n) != n:
                    raise CriticLandscapeError(
                        f"dimension {dim!r} has length {out[dim]} and {n} (variable {name!r})"
                    )
        return out

    def to_xarray(self) -> xr.Dataset:
        """The same data as an :class:`xarray.Dataset`."""
        import xarray as xr

        def entry(name: str) -> tuple:
            var = self.variables[name]
            return (var.dims, var.values, var.attrs)

        data = {n: entry(n) for n in self.variables if n not in self.coords}
        coords = {n: entry(n) for n in self.coords}
        return xr.Dataset(data, coords=coords, attrs=dict(self.attrs))


def _decoded(var: Any) -> np.ndarray:
    var.set_auto_maskandscale(False)
    values = var[...]
    if isinstance(values, str):  # a scalar string variable
        return np.array(values, dtype=object)
    values = np.asarray(values)
    fill = getattr(var, "_FillValue", None)
    if values.dtype.kind == "f" and fill is not None and not np.isnan(fill):
        values = np.where(values == fill, np.nan, values)  # as xarray's CF decoding masks it
    return values


def file_kind(path: str | Path, what: str = "file") -> str | None:
    """The ``critic_landscape_kind`` of a NetCDF file (None if it has none), from its header."""
    import netCDF4

    path = Path(path)
    if not path.exists():
        raise CriticLandscapeError(f"{what} not found: {path}")
    try:
        with netCDF4.Dataset(path, "r") as nc:
            return nc.getncattr(KIND_ATTR) if KIND_ATTR in nc.ncattrs() else None
    except Exception as exc:  # netCDF4 raises OSError (or others) on garbage
        raise CriticLandscapeError(
            f"{path} is not a readable NetCDF file ({type(exc).__name__}: {exc})"
        ) from None


def header_attrs(path: str | Path) -> dict[str, Any]:
    """A NetCDF file's global attributes, read without its variables."""
    import netCDF4

    with netCDF4.Dataset(path, "r") as nc:
        return {k: nc.getncattr(k) for k in nc.ncattrs()}


def read_nc(
    path: str | Path,
    kind: str | None = None,
    required: Iterable[str] = (),
    what: str = "file",
    variables: Iterable[str] | None = None,
) -> NcData:
    """Read a NetCDF file into memory, checked as :func:`critic_landscape.files.io.open_checked` checks.

    kind: the expected ``critic_landscape_kind`` (None: any). required: names that must be
    present. variables: read only these (and the coordinates); None reads everything. A
    landscape holding its probe by reference gets the probe's batch back, the probe found and
    its sha256 checked (:mod:`critic_landscape.files.probe_ref`).
    """
    import netCDF4

    path = Path(path)
    if not path.exists():
        raise CriticLandscapeError(f"{what} not found: {path}")
    try:
        nc = netCDF4.Dataset(path, "r")
    except Exception as exc:  # netCDF4 raises OSError (or others) on garbage
        raise CriticLandscapeError(
            f"{path} is not a readable NetCDF file ({type(exc).__name__}: {exc})"
        ) from None
    with nc:
        attrs = {k: nc.getncattr(k) for k in nc.ncattrs()}
        dims = {n: v.dimensions for n, v in nc.variables.items()}
        check_contents(path, attrs, dims, kind, required, what)
        coords = set(nc.dimensions) & set(nc.variables)
        for var in nc.variables.values():
            coords.update(str(getattr(var, "coordinates", "")).split())
        coords.update(str(attrs.pop("coordinates", "")).split())
        wanted = set(nc.variables) if variables is None else set(variables) | coords
        out = NcData(attrs=attrs)
        try:
            for name, var in nc.variables.items():
                if name not in wanted:
                    continue
                var_attrs = {
                    k: var.getncattr(k)
                    for k in var.ncattrs()
                    if k not in ("_FillValue", "coordinates")
                }
                out.add(name, var.dimensions, _decoded(var), var_attrs, coord=name in coords)
        except (OSError, RuntimeError, ValueError) as exc:
            raise CriticLandscapeError(
                f"{path} is not a readable NetCDF file ({type(exc).__name__}: {exc})"
            ) from None
    # a file that holds its batch (written inline) is read as it is
    names = [n for n in probe_names(variables) if n not in out.variables]
    if holds_probe_by_reference(out.attrs) and names:
        probe = read_file(resolve_probe(path, out.attrs), "probe", [PROBE_BATCH[n] for n in names])
        found = {n: (v.dims, v.values) for n, v in probe.variables.items()}
        for name, (dims, values, attrs) in batch_entries(found, names).items():
            out.add(name, dims, values, attrs, coord=name in PROBE_BATCH_COORDS)
    return out


def read_file(path: str | Path, kind: str, variables: Iterable[str] | None = None) -> NcData:
    """A file of ``kind`` read with netCDF4 alone, checked against its contract
    (:data:`critic_landscape.files.contracts.CONTRACTS`); variables: as for :func:`read_nc`."""
    spec = contract(kind)
    return read_nc(path, spec.kind, spec.required, spec.what, variables)


def _nc_type(values: np.ndarray) -> Any:
    if values.dtype.kind in "UOS":
        return str
    if values.dtype.kind == "b":
        raise CriticLandscapeError("NetCDF has no boolean type: store booleans as int8")
    return values.dtype


def write_nc(data: NcData, path: str | Path, kind: str, title: str) -> Path:
    """Write ``data`` atomically, with the global attributes of ``io.write_netcdf``."""
    import netCDF4

    path = Path(path)
    missing_attrs = check_declared(kind, {n: (v.dims, v.attrs) for n, v in data.variables.items()})
    sizes = data.sizes
    # A non-dimension coordinate is named by every variable that has all its dimensions.
    extra = [c for c in data.coords if data.variables[c].dims != (c,)]
    with atomic_path(path) as tmp:
        with netCDF4.Dataset(tmp, "w", format="NETCDF4") as nc:
            for dim, n in sizes.items():
                nc.createDimension(dim, n)
            attached: set[str] = set()
            order = [n for n in data.coords] + [n for n in data.variables if n not in data.coords]
            for name in order:
                var = data.variables[name]
                values = var.values
                nc_type = _nc_type(values)
                fill = np.nan if values.dtype.kind == "f" else None
                v = nc.createVariable(name, nc_type, var.dims, fill_value=fill)
                attrs = {**missing_attrs.get(name, {}), **var.attrs}
                if name not in data.coords:
                    names = [c for c in extra if set(data.variables[c].dims) <= set(var.dims)]
                    if names:
                        attrs["coordinates"] = " ".join(names)
                        attached.update(names)
                if attrs:
                    v.setncatts(clean_attrs(attrs))
                if nc_type is str:
                    v[...] = np.asarray(values, dtype=object)
                else:
                    v[...] = values
            file_attrs = global_attrs(data.attrs, kind, title)
            loose = [c for c in extra if c not in attached]
            if loose:
                file_attrs["coordinates"] = " ".join(loose)
            nc.setncatts(file_attrs)
    return path


def write_file(ds: NcData | xr.Dataset, path: str | Path, kind: str) -> Path:
    """Write a file of ``kind`` (NcData with netCDF4, an xarray Dataset with xarray) atomically,
    titled by its contract (:data:`critic_landscape.files.contracts.CONTRACTS`)."""
    title = contract(kind).title_of(ds.attrs)
    if isinstance(ds, NcData):
        return write_nc(ds, path, kind=kind, title=title)
    return write_netcdf(ds, path, kind=kind, title=title)


def values_in(
    ds: NcData | xr.Dataset, name: str, dims: tuple[Any, ...] | None = None
) -> np.ndarray:
    """The values of ``name`` in an NcData or an xarray Dataset, axes ordered as ``dims``.

    dims: dimension names, optionally ending in ``...`` for the rest in stored order; None
    keeps the stored order.
    """
    if isinstance(ds, NcData):
        var = ds.variables[name]
        stored, values = var.dims, var.values
    else:
        stored, values = tuple(ds[name].dims), ds[name].values
    if dims is None:
        return values
    lead = [d for d in dims if d is not Ellipsis]
    missing = [d for d in lead if d not in stored]
    if missing or (Ellipsis not in dims and len(lead) != len(stored)):
        raise CriticLandscapeError(f"variable {name!r} has dims {stored}, expected {dims}")
    order = [stored.index(d) for d in lead] + [i for i, d in enumerate(stored) if d not in lead]
    return np.transpose(values, order)
