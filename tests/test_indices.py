"""Landscape indices on surfaces with known answers, invariances, plane Hessian, bad input."""

import json
import math

import numpy as np
import pytest
import xarray as xr
from helpers.oracles import direct_loss
from helpers.runs import write_run_dataset

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.files.ncfile import write_file
from critic_landscape.indices.compute import compute_indices
from critic_landscape.indices.index_file import indices_from_file
from critic_landscape.landscape import landscape_data_from_run_file, symmetric_axis


def surface(fn, half=(2.0, 2.0), n=(101, 101)):
    a, b = symmetric_axis(half[0], n[0]), symmetric_axis(half[1], n[1])
    aa, bb = np.meshgrid(a, b, indexing="ij")
    return xr.Dataset({"loss": (("alpha", "beta"), fn(aa, bb))}, coords={"alpha": a, "beta": b})


def iqr_of(ds):
    v = ds["loss"].values - float(ds["loss"].sel(alpha=0.0, beta=0.0))
    q25, q75 = np.percentile(v, [25, 75])
    return q75 - q25


def rotated_quadratic(p, q, angle, shift=(0.0, 0.0)):
    c, s = math.cos(angle), math.sin(angle)

    def fn(a, b):
        u = c * (a - shift[0]) + s * (b - shift[1])
        v = -s * (a - shift[0]) + c * (b - shift[1])
        return p * u**2 + q * v**2

    return fn


@pytest.mark.parametrize(
    ("p", "q", "angle"), [(1.0, 1.0, 0.0), (1.0, 4.0, 0.3), (0.2, 5.0, 1.1), (3.0, 0.5, -0.7)]
)
def test_log_kappa_of_quadratic_bowls(p, q, angle):
    ds = surface(rotated_quadratic(p, q, angle))
    res = compute_indices(ds)
    assert res["log_kappa"] == pytest.approx(abs(math.log(q / p)), abs=1e-9)
    np.testing.assert_allclose(
        sorted(res["hessian_eigenvalues_raw"]), sorted([2 * p, 2 * q]), rtol=1e-9
    )
    iqr = iqr_of(ds)
    assert res["iqr"] == pytest.approx(iqr, rel=1e-12)
    np.testing.assert_allclose(
        sorted(res["hessian_eigenvalues"]), sorted([2 * p / iqr, 2 * q / iqr]), rtol=1e-9
    )
    assert res["hessian_eigenvalue_signs"] == [1, 1] and res["curvature"] == "minimum"
    assert res["loss_center"] == 0.0


def test_saddle_signs_and_log_kappa():
    res = compute_indices(surface(lambda a, b: 3 * a**2 - 0.5 * b**2))
    np.testing.assert_allclose(res["hessian_eigenvalues_raw"], [-1.0, 6.0], rtol=1e-9)
    assert res["hessian_eigenvalue_signs"] == [-1, 1] and res["curvature"] == "saddle"
    assert res["log_kappa"] == pytest.approx(math.log(6.0), rel=1e-9)


@pytest.mark.parametrize("deg", [30.0, 137.0, 30.5])
def test_sharpness_of_tilted_planes(deg):
    g = 2.5 * np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])
    ds = surface(lambda a, b: 7.0 + g[0] * a + g[1] * b, half=(2.0, 3.0), n=(41, 61))
    res = compute_indices(ds, epsilon=0.3)
    iqr = iqr_of(ds)
    exact = 0.3 * np.linalg.norm(g) / iqr  # bilinear interpolation of a plane is exact
    if deg == round(deg):  # the maximizing direction is one of the 360 sample angles
        assert res["sharpness"] == pytest.approx(exact, rel=1e-12)
    else:  # half a degree off: the nearest samples see cos(0.5 deg) of it
        assert exact * math.cos(math.radians(0.5)) * (1 - 1e-12) <= res["sharpness"] <= exact
    assert res["epsilon"] == 0.3 and res["epsilon_relative"] == pytest.approx(0.15)


def test_basin_area_total_vs_connected_with_separate_basins():
    centres = [(0.0, 0.0), (1.3, 1.1), (-1.2, 0.9)]

    def fn(a, b):
        return np.min([(a - x) ** 2 + (b - y) ** 2 for x, y in centres], axis=0)

    ds = surface(fn, half=(2.0, 2.0), n=(201, 201))
    iqr = iqr_of(ds)
    r = 0.3
    res = compute_indices(ds, rho=r**2 / iqr)  # the sublevel set: three discs of radius r
    assert res["basin_regions"] == 3
    h = 4.0 / 200
    # node-cell discretization error of a disc: about its perimeter x h / 4
    tol = 2 * math.pi * r * h / 2
    assert res["basin_area"] == pytest.approx(3 * math.pi * r**2, abs=3 * tol)
    assert res["basin_area_connected"] == pytest.approx(math.pi * r**2, abs=tol)
    # a threshold so high everything qualifies: the whole grid rectangle (the cells tile it)
    assert compute_indices(ds, rho=1e9)["basin_area"] == pytest.approx(16.0, rel=1e-12)


def test_indices_invariant_to_scaling_and_shifting_the_loss():
    base = surface(
        lambda a, b: np.sin(2 * a) * np.cos(b) + 0.3 * a**2 + 0.1 * a * b + 0.2 * b**2,
        half=(2.0, 1.5),
        n=(61, 45),
    )
    scaled = base.copy()
    scaled["loss"] = 37.0 * base["loss"] - 1234.5
    r0, r1 = compute_indices(base), compute_indices(scaled)
    for key in ("sharpness", "basin_area", "basin_area_connected", "log_kappa"):
        assert r1[key] == pytest.approx(r0[key], rel=1e-9), key
    np.testing.assert_allclose(r1["hessian_eigenvalues"], r0["hessian_eigenvalues"], rtol=1e-8)
    np.testing.assert_allclose(
        r1["hessian_eigenvalues_raw"], 37.0 * np.array(r0["hessian_eigenvalues_raw"]), rtol=1e-8
    )
    assert r1["iqr"] == pytest.approx(37.0 * r0["iqr"], rel=1e-12)


def test_defaults_relative_to_the_smaller_half_extent_and_overrides():
    ds = surface(rotated_quadratic(1.0, 2.0, 0.2), half=(4.0, 1.0), n=(81, 41))
    res = compute_indices(ds)
    assert res["reference_half_extent"] == 1.0
    assert (
        res["epsilon"] == pytest.approx(0.1)
        and res["fit_radius"] == pytest.approx(0.2)
        and res["rho"] == 0.1
    )
    res2 = compute_indices(ds, epsilon=0.5, rho=0.3, fit_radius=0.4)
    assert (res2["epsilon"], res2["rho"], res2["fit_radius"]) == (0.5, 0.3, 0.4)
    assert res2["epsilon_relative"] == pytest.approx(0.5) and res2[
        "fit_radius_relative"
    ] == pytest.approx(0.4)
    res3 = compute_indices(ds, epsilon_rel=0.3, fit_radius_rel=0.5)
    assert res3["epsilon"] == pytest.approx(0.3) and res3["fit_radius"] == pytest.approx(0.5)


def test_default_fit_radius_grows_on_strongly_anisotropic_grids():
    # a 1000:1 grid: 0.2 x the short half-extent is far below the long axis' node spacing
    ds = surface(rotated_quadratic(0.01, 5.0, 0.0), half=(100.0, 0.1), n=(51, 51))
    res = compute_indices(ds)
    assert "fit_radius" in res["notes"] and res["fit_radius"] > 4.0  # one alpha spacing
    np.testing.assert_allclose(res["hessian_eigenvalues_raw"], [0.02, 10.0], rtol=1e-8)
    # an absolute radius is taken as given, even when too small: NaN with a reason
    res = compute_indices(ds, fit_radius=0.02)
    assert math.isnan(res["log_kappa"]) and "fit_radius" in res["reasons"]["log_kappa"]
    assert "fit_radius" not in res["notes"]


def test_flat_surface_reports_instead_of_crashing(tmp_path):
    ds = surface(lambda a, b: np.full_like(a, 3.0), n=(11, 11))
    res = compute_indices(ds)
    for key in ("sharpness", "basin_area", "basin_area_connected", "log_kappa"):
        assert math.isnan(res[key]), key
    assert "IQR" in res["reasons"]["sharpness"] and "log_kappa" in res["reasons"]
    path = tmp_path / "flat.nc"
    ds.to_netcdf(path)
    out = indices_from_file(path)
    assert out["sharpness"] is None and out["log_kappa"] is None
    json.dumps(out, allow_nan=False)  # strict JSON


def test_unavailable_indices_are_nan_with_reasons():
    ds = surface(rotated_quadratic(1.0, 2.0, 0.0), n=(5, 5))
    res = compute_indices(ds, epsilon=5.0, fit_radius=0.1)
    assert math.isnan(res["sharpness"]) and "leaves the grid" in res["reasons"]["sharpness"]
    assert math.isnan(res["log_kappa"]) and "fit" in res["reasons"]["log_kappa"]
    # a centre that is not in the set (rho below zero): connected area 0
    res = compute_indices(surface(rotated_quadratic(1.0, 2.0, 0.0)), rho=-0.1)
    assert (
        res["basin_area_connected"] == 0.0 and "above rho" in res["reasons"]["basin_area_connected"]
    )


def test_foreign_surface_file_with_descending_coords_and_no_centre_node(tmp_path):
    a = np.linspace(1.5, -1.5, 40)  # descending, no node at 0
    b = np.linspace(-1.0, 1.0, 30)
    aa, bb = np.meshgrid(a, b, indexing="ij")
    ds = xr.Dataset(
        {"loss": (("beta", "alpha"), (aa**2 + 3 * bb**2).T + 2.0)}, coords={"alpha": a, "beta": b}
    )
    path = tmp_path / "made_elsewhere.nc"
    ds.to_netcdf(path)
    out = indices_from_file(path)
    assert out["log_kappa"] == pytest.approx(math.log(3.0), abs=1e-6)
    assert "interpolated" in out["notes"]["loss_center"]
    assert "plane_hessian_eigenvalues" in out["reasons"] and "plane_hessian_eigenvalues" not in out


def test_plane_hessian_matches_finite_differences_and_the_fit(tmp_path):
    run = write_run_dataset(tmp_path / "run.nc", model="spacecraft", episodes=16, steps=150)
    ds = landscape_data_from_run_file(run, "pca", "final", resolution=101).to_xarray()
    path = write_file(ds, tmp_path / "l.nc", "landscape")
    res = indices_from_file(path)
    spec = MLPSpec(**json.loads(ds.attrs["critic_spec"]))
    c, d = ds["center"].values, ds["direction"].values
    x, y = ds["reference_input"].values, ds["reference_target"].values

    def f(a, b):
        return direct_loss(spec, c + a * d[0] + b * d[1], x, y, 0.95)

    h = 1e-3
    H = np.empty((2, 2))
    H[0, 0] = (f(h, 0) - 2 * f(0, 0) + f(-h, 0)) / h**2
    H[1, 1] = (f(0, h) - 2 * f(0, 0) + f(0, -h)) / h**2
    H[0, 1] = H[1, 0] = (f(h, h) - f(h, -h) - f(-h, h) + f(-h, -h)) / (4 * h**2)
    fd = np.linalg.eigvalsh(H)
    np.testing.assert_allclose(
        res["plane_hessian_eigenvalues"], fd, rtol=1e-5, atol=1e-8 * np.abs(fd).max()
    )
    np.testing.assert_allclose(
        res["plane_hessian_eigenvalues_normalized"], fd / res["iqr"], rtol=1e-5, atol=1e-8
    )
    # the quadratic fit over the default disc (0.2 x the half-extent) sees nearly the same curvature
    assert res["hessian_fit_points"] >= 30
    np.testing.assert_allclose(
        res["hessian_eigenvalues_raw"], fd, rtol=0.05, atol=0.01 * np.abs(fd).max()
    )


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (
            lambda: xr.Dataset(
                {"loss": (("x", "y"), np.zeros((3, 3)))}, coords={"x": [0, 1, 2], "y": [0, 1, 2]}
            ),
            "alpha",
        ),
        (
            lambda: xr.Dataset(
                {"loss": (("alpha", "beta"), np.zeros((3, 3)))},
                coords={"alpha": [1.0, 2, 3], "beta": [-1.0, 0, 1]},
            ),
            "centre",
        ),
        (
            lambda: xr.Dataset(
                {"loss": (("alpha", "beta"), np.array([[1, 2, np.nan]] * 3))},
                coords={"alpha": [-1.0, 0, 1], "beta": [-1.0, 0, 1]},
            ),
            "non-finite",
        ),
        (
            lambda: xr.Dataset(
                {"loss": (("alpha", "beta"), np.zeros((3, 3)))},
                coords={"alpha": [-1.0, 1, 0], "beta": [-1.0, 0, 1]},
            ),
            "monotonic",
        ),
    ],
)
def test_bad_surfaces(make, match):
    with pytest.raises(CriticLandscapeError, match=match):
        compute_indices(make())


def test_bad_parameters_and_files(tmp_path):
    ds = surface(rotated_quadratic(1.0, 2.0, 0.0), n=(11, 11))
    for kwargs, match in (
        ({"epsilon": 0}, "epsilon"),
        ({"fit_radius": -1}, "fit_radius"),
        ({"rho": "x"}, "rho"),
        ({"rho": math.inf}, "rho"),
    ):
        with pytest.raises(CriticLandscapeError, match=match):
            compute_indices(ds, **kwargs)
    bad = tmp_path / "bad.nc"
    bad.write_text("not netcdf")
    with pytest.raises(CriticLandscapeError, match="not a readable NetCDF"):
        indices_from_file(bad)
    other = tmp_path / "other.nc"
    xr.Dataset({"x": ("t", [1.0])}).to_netcdf(other)
    with pytest.raises(CriticLandscapeError, match="lacks required variable"):
        indices_from_file(other)


def test_basin_fractions_are_areas_over_the_grid_area():
    import numpy as _np
    import xarray as _xr

    from critic_landscape.indices.compute import compute_indices as _ci

    a = _np.linspace(-2.0, 2.0, 41)
    b = _np.linspace(-1.0, 1.0, 21)
    aa, bb = _np.meshgrid(a, b, indexing="ij")
    ds = _xr.Dataset(
        {"loss": (("alpha", "beta"), aa**2 + 3 * bb**2)}, coords={"alpha": a, "beta": b}
    )
    out = _ci(ds, plane_hessian=False)
    assert out["basin_area_fraction"] == pytest.approx(out["basin_area"] / 8.0)
    assert out["basin_area_connected_fraction"] == pytest.approx(out["basin_area_connected"] / 8.0)
    big = ds.assign_coords(alpha=a * 1e6, beta=b * 1e6)
    assert _ci(big, plane_hessian=False)["basin_area_fraction"] == pytest.approx(
        out["basin_area_fraction"]
    )


def test_bilinear_and_regions_equal_scipy():
    """The indices step's own interpolation and labelling, against the scipy it no longer imports."""
    from scipy.interpolate import RegularGridInterpolator
    from scipy.ndimage import label

    from critic_landscape.indices.compute import bilinear, label_regions

    rng = np.random.default_rng(7)
    alpha = np.sort(rng.uniform(-2, 2, 17))
    beta = np.sort(rng.uniform(-1, 3, 11))
    values = rng.normal(size=(17, 11))
    pts = np.column_stack([rng.uniform(-2.5, 2.5, 500), rng.uniform(-1.5, 3.5, 500)])
    pts = np.vstack([pts, [[alpha[0], beta[0]], [alpha[-1], beta[-1]], [alpha[3], beta[5]]]])
    ref = RegularGridInterpolator(
        (alpha, beta), values, method="linear", bounds_error=False, fill_value=np.nan
    )(pts)
    ours = bilinear(alpha, beta, values, pts)
    np.testing.assert_array_equal(np.isnan(ours), np.isnan(ref))
    np.testing.assert_allclose(ours[~np.isnan(ref)], ref[~np.isnan(ref)], rtol=1e-13, atol=1e-14)
    for density in (0.2, 0.5, 0.8):
        mask = rng.random((31, 23)) < density
        labels, n = label_regions(mask)
        ref_labels, ref_n = label(mask)
        assert n == ref_n
        np.testing.assert_array_equal(labels, ref_labels)  # both number regions in scan order


@pytest.mark.parametrize(
    ("small", "zero"), [(1e-20, True), (4e-13, True), (1e-9, False), (0.0, True)]
)
def test_a_plane_hessian_eigenvalue_at_rounding_level_counts_as_zero(small, zero):
    """A diverged run's plane can have an eigenvalue of 1e-20 x the other: its log kappa of ~50
    is rounding noise, so it is reported as undefined (inf, None in JSON) with the reason."""
    ds = surface(lambda a, b: a**2 + 0.5 * b**2)
    big = 9.9
    H = np.diag([small * big, big])
    ds["plane_hessian"] = (("axis", "axis_j"), H)
    ds = ds.assign_coords(axis=["alpha", "beta"], axis_j=["alpha", "beta"])
    res = compute_indices(ds)
    if zero:
        assert res["plane_log_kappa"] == math.inf
        assert res["plane_hessian_eigenvalue_signs"] == [0, 1]
        assert "0" in res["reasons"]["plane_log_kappa"]
    else:
        assert res["plane_log_kappa"] == pytest.approx(math.log(1 / small), rel=1e-9)
        assert res["plane_hessian_eigenvalue_signs"] == [1, 1]
    # the values themselves are reported as computed
    np.testing.assert_allclose(sorted(res["plane_hessian_eigenvalues"]), sorted([small * big, big]))


def test_a_fitted_eigenvalue_of_rounding_noise_counts_as_zero():
    """A diverged spacecraft critic's surface: L ~ 1e11, curved along alpha, and along beta only
    float64 rounding of L. The fit's beta curvature is noise; its log kappa is undefined with the
    rounding rule's reason (the plane Hessian's rule, applied to the fit)."""
    rng = np.random.default_rng(0)

    def fn(a, b):
        return 1e11 * (1.0 + 1e-3 * a**2) * (1.0 + 1e-16 * rng.standard_normal(a.shape))

    res = compute_indices(surface(fn, n=(51, 51)))
    assert res["log_kappa"] == math.inf
    assert "rounding" in res["reasons"]["log_kappa"]
    assert res["hessian_eigenvalue_signs"].count(0) == 1
    assert res["hessian_fit_rounding_floor"] > 0
    # the same curvatures on a surface of order 1 are well above rounding: log kappa is defined
    ok = compute_indices(surface(lambda a, b: 1.0 + a**2 + 0.01 * b**2, n=(51, 51)))
    assert ok["log_kappa"] == pytest.approx(math.log(100.0), rel=1e-6)
    assert "log_kappa" not in ok["reasons"]


def test_landscape_shape_single_slope_single_basin_multi_basin():
    """Table 1's landscape shape: a tilted plane descends off the grid, a bowl holds its lowest
    node inside, two separate wells below rho are two basins."""
    slope = compute_indices(surface(lambda a, b: 2.0 * a + 0.5 * b, n=(51, 51)))
    assert slope["landscape_shape"] == "single-slope"
    assert slope["local_minima"] == 1 and slope["local_minima_interior"] == 0
    assert slope["basin_regions"] == 1
    bowl = compute_indices(surface(rotated_quadratic(1.0, 3.0, 0.4, (0.3, -0.2)), n=(51, 51)))
    assert bowl["landscape_shape"] == "single-basin"
    assert bowl["local_minima_interior"] == 1 and bowl["basin_regions"] == 1

    def wells(a, b):
        return np.minimum((a - 0.96) ** 2 + b**2, (a + 0.96) ** 2 + b**2 + 0.05)  # at nodes

    ds = surface(wells, n=(51, 51))
    # L* = 1 at the centre, between the wells: rho below it keeps two discs around the wells
    two = compute_indices(ds, rho=-0.7 / iqr_of(ds))
    assert two["landscape_shape"] == "multi-basin"
    assert two["basin_regions"] == 2 and two["local_minima_interior"] == 2


def test_flat_surface_has_no_shape():
    res = compute_indices(surface(lambda a, b: np.zeros_like(a), n=(11, 11)))
    assert res["landscape_shape"] is None and res["local_minima"] is None
    assert "landscape_shape" in res["reasons"]
