"""The numpy-only NetCDF reader and writer against xarray's, and its checks of bad files."""

from __future__ import annotations

import os

import numpy as np
import pytest
import xarray as xr

from critic_landscape import CriticLandscapeError
from critic_landscape.files.io import write_netcdf
from critic_landscape.files.ncfile import NcData, read_nc, values_in, write_file, write_nc
from critic_landscape.landscape import landscape_data_from_run_file


def opened(path) -> xr.Dataset:
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    return ds


@pytest.mark.parametrize("td_form", ["auto", "residual"])
def test_the_landscape_jobs_file_is_the_xarray_writers_file(tmp_path, run_file, td_form):
    run = run_file(model="spacecraft", episodes=12, steps=40)
    kw = dict(projection="pca", episode="final", resolution=9, td_form=td_form)
    data = landscape_data_from_run_file(run, **kw)
    assert isinstance(data, NcData)
    write_file(data, tmp_path / "light.nc", "landscape")
    write_file(
        landscape_data_from_run_file(run, **kw).to_xarray(), tmp_path / "xarray.nc", "landscape"
    )
    light, reference = opened(tmp_path / "light.nc"), opened(tmp_path / "xarray.nc")
    xr.testing.assert_identical(light, reference)
    assert set(light.coords) >= {"critic_param_name", "reference_t", "axis_j"}
    # and reading it back without xarray gives the same arrays and attributes
    back = read_nc(tmp_path / "light.nc", kind="landscape")
    for name in reference.variables:
        np.testing.assert_array_equal(
            values_in(back, name, reference[name].dims), reference[name].values
        )
    assert back.attrs["critic_landscape_kind"] == "landscape"
    xr.testing.assert_identical(
        data.to_xarray(), landscape_data_from_run_file(run, **kw).to_xarray()
    )


def test_a_run_file_reads_as_xarray_reads_it(run_file):
    run = run_file(model="cartpole", episodes=8, steps=30)
    light = read_nc(run, kind="run")
    reference = opened(run)
    assert set(light.variables) == set(reference.variables)
    assert set(light.coords) == set(reference.coords)
    for name, var in reference.variables.items():
        np.testing.assert_array_equal(values_in(light, name, var.dims), var.values)
        assert {k: v for k, v in light.variables[name].attrs.items()} == dict(var.attrs)
    only = read_nc(run, kind="run", variables=("critic_weights",))
    assert "critic_weights" in only and "record_state" not in only
    assert set(only.coords) == set(reference.coords)  # coordinates always come along


def test_bad_files_are_named(tmp_path, run_file):
    garbage = tmp_path / "garbage.nc"
    garbage.write_bytes(b"not a netcdf file at all")
    with pytest.raises(CriticLandscapeError, match="garbage.nc is not a readable NetCDF file"):
        read_nc(garbage)
    with pytest.raises(CriticLandscapeError, match="not found"):
        read_nc(tmp_path / "missing.nc", what="landscape file")
    run = run_file(model="cartpole", episodes=4, steps=10)
    with pytest.raises(
        CriticLandscapeError, match="not a critic-landscape landscape file .it is a run file"
    ):
        read_nc(run, kind="landscape")
    foreign = tmp_path / "foreign.nc"
    xr.Dataset({"loss": (("alpha",), np.zeros(3))}).to_netcdf(foreign)
    with pytest.raises(CriticLandscapeError, match="no critic_landscape_kind attribute"):
        read_nc(foreign, kind="landscape")
    with pytest.raises(CriticLandscapeError, match="lacks required variable.s. beta"):
        read_nc(foreign, required=("loss", "beta"), what="loss surface")
    with pytest.raises(CriticLandscapeError, match="run file"):
        landscape_data_from_run_file(foreign, projection="pca")


def test_writer_checks_and_file_mode(tmp_path):
    data = NcData()
    data.add("x", ("n",), np.arange(3.0), {"units": "s", "long_name": "time"}, coord=True)
    data.add("flag", ("n",), np.array([True, False, True]))
    with pytest.raises(CriticLandscapeError, match="no boolean type"):
        write_nc(data, tmp_path / "bool.nc", kind="test", title="t")
    assert not (tmp_path / "bool.nc").exists() and not list(tmp_path.glob(".bool.nc.*"))
    data.add("flag", ("n",), np.array([1, 0, 1], dtype=np.int8))
    data.add("y", ("n",), [1.0, np.nan, 2.0])
    old = os.umask(0o027)
    try:
        path = write_nc(data, tmp_path / "ok.nc", kind="test", title="t")
    finally:
        os.umask(old)
    assert (path.stat().st_mode & 0o777) == 0o640
    ds = opened(path)
    assert ds["x"].attrs["units"] == "s" and np.isnan(ds["y"].values[1])
    assert ds["flag"].dtype == np.int8
    with pytest.raises(ValueError, match="1-D values for dims"):
        data.add("z", ("n", "m"), np.zeros(3))
    data.add("w", ("n",), np.zeros(4))
    with pytest.raises(CriticLandscapeError, match="dimension 'n' has length 3 and 4"):
        _ = data.sizes


def test_values_in_orders_axes_for_both_kinds(tmp_path):
    ds = xr.Dataset({"v": (("a", "b", "c"), np.arange(24.0).reshape(2, 3, 4))})
    write_netcdf(ds, tmp_path / "v.nc", kind="test", title="t")
    light = read_nc(tmp_path / "v.nc")
    for source in (ds, light):
        assert values_in(source, "v", ("c", "a", "b")).shape == (4, 2, 3)
        assert values_in(source, "v", ("b", ...)).shape == (3, 2, 4)
        np.testing.assert_array_equal(
            values_in(source, "v", ("c", ...)), ds["v"].transpose("c", ...).values
        )
        with pytest.raises(CriticLandscapeError, match="has dims"):
            values_in(source, "v", ("a", "b"))


def test_both_writers_refuse_a_landscape_that_breaks_its_declared_contract(tmp_path, run_file):
    """A declared variable of the landscape kind with other dims, units or long name is refused
    by name before a byte is written, by the numpy writer and by the xarray writer."""
    from critic_landscape.files.variables import LANDSCAPE_VARIABLES

    run = run_file(model="cartpole", episodes=6, steps=30)
    good = landscape_data_from_run_file(run, projection="pca", episode="final", resolution=7)
    for name, var in LANDSCAPE_VARIABLES.items():
        if name in good.variables:
            assert good.variables[name].dims == var.dims
            assert good.variables[name].attrs["units"] == var.units
    bad_units = landscape_data_from_run_file(run, projection="pca", episode="final", resolution=7)
    bad_units.variables["loss"].attrs["units"] = "m"
    bad_dims = landscape_data_from_run_file(run, projection="pca", episode="final", resolution=7)
    loss = bad_dims.variables["loss"]
    bad_dims.add("loss", ("beta", "alpha"), loss.values.T, dict(loss.attrs))
    for data, match in ((bad_units, "units 'm'"), (bad_dims, r"dims \('beta', 'alpha'\)")):
        for i, ds in enumerate((data, data.to_xarray())):
            path = tmp_path / f"bad{i}.nc"
            with pytest.raises(CriticLandscapeError, match=f"landscape variable 'loss'.*{match}"):
                write_file(ds, path, "landscape")
            assert not path.exists() and not list(tmp_path.glob(f".bad{i}.nc.*"))
    # a surface made elsewhere, without attributes, is written with the declared ones
    bare = landscape_data_from_run_file(run, projection="pca", episode="final", resolution=7)
    for var in bare.variables.values():
        var.attrs.clear()
    out = opened(write_file(bare, tmp_path / "bare.nc", "landscape"))
    assert out["loss"].attrs["units"] == "1"
    assert out["loss"].attrs["long_name"] == LANDSCAPE_VARIABLES["loss"].long_name
    assert "long_name" not in out["reference_target"].attrs  # its long name is the builder's
