"""The file kinds' contracts and declared variables: every kind has both, the builders' helper
(``declared``) refuses what the declaration fixes, both writers refuse a declared variable with
other dimensions, both readers name a file whose declared variable has other dimensions, and
docs/architecture.md states the declared dimensions."""

from __future__ import annotations

import re
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import xarray as xr

from critic_landscape import CriticLandscapeError
from critic_landscape.files.contracts import CONTRACTS, KIND_ATTR
from critic_landscape.files.io import open_file, write_netcdf
from critic_landscape.files.ncfile import NcData, read_file, write_nc
from critic_landscape.files.variables import VARIABLES, declared, declared_attrs

ROOT = Path(__file__).resolve().parents[1]


def test_every_file_kind_has_a_contract_and_declared_variables():
    assert set(CONTRACTS) == set(VARIABLES)
    for kind, table in VARIABLES.items():
        assert table, kind
        for name, var in table.items():
            assert var.dims and all(isinstance(d, str) for d in var.dims), (kind, name)
            assert var.units is None or var.units.strip(), (kind, name)


def test_declared_gives_the_declaration_and_refuses_what_it_fixes():
    dims, values, attrs = declared("run", "critic_weights", np.zeros((2, 3)), comment="x")
    assert dims == ("episode", "critic_param") and values.shape == (2, 3)
    assert list(attrs) == ["units", "long_name", "comment"] and attrs["units"] == "1"
    with pytest.raises(CriticLandscapeError, match="has a declared long_name"):
        declared_attrs("run", "critic_weights", long_name="something else")
    with pytest.raises(CriticLandscapeError, match="has a declared units"):
        declared_attrs("run", "critic_weights", units="m")
    # A long name the file decides, and units a system decides, come from the builder.
    with pytest.raises(CriticLandscapeError, match="give its long_name"):
        declared_attrs("landscape", "reference_target")
    assert declared_attrs("landscape", "reference_target", long_name="y")["long_name"] == "y"
    probe_state = declared_attrs("probe", "probe_state", units="m or m s-1")
    assert list(probe_state) == ["units", "long_name"] and probe_state["units"] == "m or m s-1"
    # A string label without units has none.
    assert declared_attrs("evolution", "axis") == {"long_name": "plane axis"}


def _wrong_dims(kind: str) -> tuple[str, tuple[str, ...]]:
    """A declared variable of ``kind`` with at least one dimension, and dimensions it must not have."""
    name, var = next((n, v) for n, v in VARIABLES[kind].items() if v.dims)
    return name, (*var.dims, "extra_dim")


@pytest.mark.parametrize("kind", sorted(VARIABLES))
def test_both_writers_refuse_a_declared_variable_with_other_dimensions(tmp_path, kind):
    name, dims = _wrong_dims(kind)
    values = np.zeros((2,) * len(dims))
    data = NcData()
    data.add(name, dims, values, {})
    with pytest.raises(CriticLandscapeError, match=f"{kind} variable '{name}' has dims"):
        write_nc(data, tmp_path / "a.nc", kind=kind, title="t")
    ds = xr.Dataset({name: (dims, values)})
    with pytest.raises(CriticLandscapeError, match=f"{kind} variable '{name}' has dims"):
        write_netcdf(ds, tmp_path / "b.nc", kind=kind, title="t")
    assert not list(tmp_path.iterdir())  # nothing written, not even a temporary file


def _file_with(path: Path, kind: str, wrong: str | None) -> Path:
    """A file of ``kind`` with every required variable, each declared one with its declared
    dimensions but ``wrong``, which gets one dimension more."""
    sizes: dict[str, int] = {}
    with netCDF4.Dataset(path, "w") as nc:
        nc.setncattr(KIND_ATTR, kind)
        for name in CONTRACTS[kind].required:
            var = VARIABLES[kind].get(name)
            dims = var.dims if var else (f"{name}_dim",)
            if name == wrong:
                dims = (*dims, "extra_dim")
            for d in dims:
                if d not in sizes:
                    sizes[d] = 2
                    nc.createDimension(d, 2)
            nc.createVariable(name, "f8", dims)[...] = np.zeros((2,) * len(dims))
    return path


@pytest.mark.parametrize("kind", sorted(CONTRACTS))
def test_both_readers_name_a_file_whose_declared_variable_has_other_dimensions(tmp_path, kind):
    good = _file_with(tmp_path / "good.nc", kind, None)
    assert set(CONTRACTS[kind].required) <= set(read_file(good, kind).variables)
    assert set(CONTRACTS[kind].required) <= set(open_file(good, kind).variables)
    wrong = next(n for n in CONTRACTS[kind].required if n in VARIABLES[kind])
    bad = _file_with(tmp_path / "bad.nc", kind, wrong)
    message = f"bad.nc is not a valid {kind} file: its variable '{wrong}' has dimensions"
    with pytest.raises(CriticLandscapeError, match=message):
        read_file(bad, kind)
    with pytest.raises(CriticLandscapeError, match=message):
        open_file(bad, kind)


def _documented_dims() -> list[tuple[str, str, tuple[str, ...]]]:
    """(section heading, variable, dims) of every ``name(d1, d2)`` and every table row
    ``| `name` | (d1, d2) | ...`` in docs/architecture.md's file sections."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    start = text.index("## Declared variables")
    found = []
    for section in re.split(r"^## ", text[start:], flags=re.M)[1:]:
        heading = section.splitlines()[0]
        for name, dims in re.findall(r"`(\w+)\(([\w, ]+)\)`", section):
            found.append((heading, name, tuple(d.strip() for d in dims.split(","))))
        for names, dims in re.findall(
            r"^\| ((?:`\w+`(?:, )?)+) \| (?:coord )?\(([\w, ]+)\) \|", section, flags=re.M
        ):
            for name in re.findall(r"`(\w+)`", names):
                found.append((heading, name, tuple(d.strip() for d in dims.split(","))))
    return found


def test_docs_state_the_declared_dimensions():
    documented = _documented_dims()
    assert len(documented) > 50  # the file sections' tables and inline shapes were found
    checked = 0
    for heading, name, dims in documented:
        kinds = re.findall(r'critic_landscape_kind = "(\w+)"', heading) or list(VARIABLES)
        declared_dims = {VARIABLES[k][name].dims for k in kinds if name in VARIABLES.get(k, {})}
        if declared_dims:
            assert dims in declared_dims, (heading, name, dims, declared_dims)
            checked += 1
    assert checked > 40
