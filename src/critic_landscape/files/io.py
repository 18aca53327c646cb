"""NetCDF in and out: atomic writes, CF-style global attributes, checked reads.

Every file the project writes goes through :func:`atomic_path` (or :func:`atomic_open`, or the
writers built on them: :func:`write_netcdf`, :func:`write_json`, :func:`write_text`), which
write to a temporary name in the same folder and rename it into place, so that an interrupted
job never leaves a file that looks complete, and which give the result the permissions a plain
``open()`` would (the umask's). :func:`open_checked` names a missing, corrupt or foreign file
as such.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from critic_landscape import CriticLandscapeError, __version__
from critic_landscape.files.contracts import KIND_ATTR, contract
from critic_landscape.files.probe_ref import (
    PROBE_BATCH,
    PROBE_BATCH_COORDS,
    batch_entries,
    holds_probe_by_reference,
    resolve_probe,
)
from critic_landscape.files.variables import check_declared, check_dims

if TYPE_CHECKING:
    import pandas as pd
    import xarray as xr


def publish(tmp: str | Path, path: str | Path) -> None:
    """Move a finished temporary file into place with ordinary file permissions."""
    # mkstemp creates 0600 files; give the result the permissions a plain open() would.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, path)


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary name beside ``path``; publish it to ``path`` if the block succeeds.

    The folder is created. On an exception the temporary file is removed and ``path`` is left
    as it was. The block may write the temporary name by path (netCDF, plotly, PIL) or open it.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        publish(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@contextmanager
def atomic_open(path: str | Path, mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """``open(path, mode)`` through :func:`atomic_path`: the file appears when the block ends."""
    if not mode.startswith("w"):
        raise ValueError(f"atomic_open writes a new file; mode {mode!r} is not a write mode")
    # the file is closed (flushed) before atomic_path renames it into place
    with atomic_path(path) as tmp, open(tmp, mode, **kwargs) as fh:
        yield fh


def write_text(text: str, path: str | Path) -> Path:
    """Write ``text`` atomically to ``path``."""
    with atomic_open(path, "w") as fh:
        fh.write(text)
    return Path(path)


def write_csv(df: pd.DataFrame, path: str | Path, float_format: str | None = None) -> Path:
    """Write ``df`` as CSV without its index, atomically; ``float_format`` as for ``to_csv``."""
    # newline="": pandas writes its own line endings
    with atomic_open(path, "w", newline="") as fh:
        df.to_csv(fh, index=False, float_format=float_format)
    return Path(path)


def json_safe(value: Any) -> Any:
    """NaN / inf -> None (strict JSON), recursively; numpy scalars and arrays -> Python."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [json_safe(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def float_or_nan(value: Any) -> float:
    """A JSON number as float, None (JSON's stand-in for NaN, see :func:`json_safe`) as NaN."""
    return math.nan if value is None else float(value)


def clean_attrs(attrs: dict[str, Any]) -> dict[str, Any]:
    # netCDF attributes take strings, numbers and 1-D numeric arrays; store the rest as JSON.
    out = {}
    for key, value in attrs.items():
        if isinstance(value, bool):
            out[key] = int(value)
        elif isinstance(value, (dict, list, tuple)) and not (
            isinstance(value, (list, tuple))
            and value
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        ):
            out[key] = json.dumps(value)
        elif value is None:
            out[key] = "none"
        else:
            out[key] = value
    return out


def global_attrs(attrs: dict[str, Any], kind: str, title: str) -> dict[str, Any]:
    """A file's global attributes: CF's Conventions, title, source, history, then ``attrs``.

    ``history`` carries no time stamp, so that the same inputs give the same bytes wherever and
    whenever a job runs (a local run and a SLURM run compare byte for byte); when a file was
    made is its modification time, and how long it took the job's benchmark.
    """
    return clean_attrs(
        {
            "Conventions": "CF-1.8",
            "title": title,
            "source": f"critic-landscape {__version__}",
            "history": f"created by critic-landscape {__version__}",
            **attrs,
            KIND_ATTR: kind,
        }
    )


def write_netcdf(ds: xr.Dataset, path: str | Path, kind: str, title: str) -> Path:
    """Write ``ds`` atomically to ``path`` with CF global attributes and the file ``kind``."""
    fill = check_declared(kind, {n: (v.dims, v.attrs) for n, v in ds.variables.items()})
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ds = ds.copy()
    ds.attrs = global_attrs(ds.attrs, kind, title)
    for name in list(ds.variables):
        ds[name].attrs = clean_attrs({**fill.get(name, {}), **ds[name].attrs})
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4")
    return path


def check_contents(
    path: str | Path,
    attrs: Any,
    dims: Mapping[str, tuple[str, ...]],
    kind: str | None,
    required: Iterable[str],
    what: str,
) -> None:
    """Raise unless a file's ``critic_landscape_kind`` is ``kind``, it has ``required``, and
    the variables its kind declares have their declared dimensions (``dims``: each variable's
    dimension names)."""
    if kind is not None and attrs.get(KIND_ATTR) != kind:
        found = attrs.get(KIND_ATTR)
        raise CriticLandscapeError(
            f"{path} is not a critic-landscape {kind} file"
            + (f" (it is a {found} file)" if found else " (no critic_landscape_kind attribute)")
        )
    present = set(dims)
    if holds_probe_by_reference(attrs):  # the batch its readers put back from the probe
        present |= set(PROBE_BATCH)
    missing = [name for name in required if name not in present]
    if missing:
        raise CriticLandscapeError(
            f"{path} lacks required variable(s) {', '.join(missing)} for a {what}"
        )
    if kind is not None:
        check_dims(kind, dims, str(path))


def open_checked(
    path: str | Path,
    kind: str | None = None,
    required: Iterable[str] = (),
    what: str = "file",
) -> xr.Dataset:
    """Open a NetCDF file fully into memory and check it is what the caller expects.

    kind: the expected ``critic_landscape_kind`` attribute (None accepts any file, for
    surfaces made elsewhere). required: variable or coordinate names that must be present. A
    landscape holding its probe by reference gets the probe's batch back, the probe found and
    its sha256 checked (:mod:`critic_landscape.files.probe_ref`).
    """
    import xarray as xr

    path = Path(path)
    if not path.exists():
        raise CriticLandscapeError(f"{what} not found: {path}")
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            ds = ds.load()
    except Exception as exc:  # netCDF4 raises OSError, xarray ValueError on garbage
        raise CriticLandscapeError(
            f"{path} is not a readable NetCDF file ({type(exc).__name__}: {exc})"
        ) from None
    check_contents(
        path, ds.attrs, {n: v.dims for n, v in ds.variables.items()}, kind, required, what
    )
    if holds_probe_by_reference(ds.attrs) and not set(PROBE_BATCH) <= set(ds.variables):
        probe = open_checked(resolve_probe(path, ds.attrs), "probe", PROBE_BATCH.values())
        found = {n: (probe[n].dims, probe[n].values) for n in PROBE_BATCH.values()}
        for name, (dims, values, attrs) in batch_entries(found).items():
            var = xr.Variable(dims, values, attrs)
            if name in PROBE_BATCH_COORDS:
                ds = ds.assign_coords({name: var})
            else:
                ds[name] = var
    return ds


def open_file(path: str | Path, kind: str) -> xr.Dataset:
    """A file of ``kind`` (see :data:`critic_landscape.files.contracts.CONTRACTS`) fully in
    memory as an xarray Dataset, checked against its contract: kind and required variables."""
    spec = contract(kind)
    return open_checked(path, kind=spec.kind, required=spec.required, what=spec.what)


def json_attr(ds: xr.Dataset, name: str) -> Any:
    """Parse a JSON string attribute, naming the file and attribute on failure."""
    try:
        return json.loads(ds.attrs[name])
    except KeyError:
        raise CriticLandscapeError(f"attribute {name!r} missing") from None
    except json.JSONDecodeError:
        raise CriticLandscapeError(f"attribute {name!r} is not valid JSON") from None


def write_json(obj: Any, path: str | Path) -> Path:
    """Write JSON atomically (same rename-into-place rule as NetCDF)."""
    with atomic_open(path, "w") as fh:
        json.dump(obj, fh, indent=2, sort_keys=True)
        fh.write("\n")
    return Path(path)
