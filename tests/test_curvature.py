"""Full-space Hessian of the critic match loss: finite differences, the plane restriction, the
captured-curvature fraction and subspace overlap, and the report files."""

import json

import numpy as np
import pytest
import xarray as xr
from helpers.runs import run_dataset, write_run_dataset

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.curvature.curvature_file import (
    curvature_dataset,
    open_curvature,
    write_curvature,
)
from critic_landscape.curvature.hessian import curvature_report, hessian_spectrum, plane_capture
from critic_landscape.files.io import KIND_ATTR, open_checked, write_netcdf
from critic_landscape.files.ncfile import write_file
from critic_landscape.landscape import (
    critic_match_loss,
    full_hessian,
    landscape_data_from_run_file,
    plane_hessian,
    run_reference_batch,
)
from critic_landscape.landscape.projection import Plane, directions_plane

ALL = ("pca", "random", "filter", "hessian")


@pytest.fixture(scope="module")
def runs(tmp_path_factory, trained_cartpole_run):
    d = tmp_path_factory.mktemp("runs")
    return {
        # train(cartpole: 8 episodes of at most 200, recording 2, 4, 6; seed 0): P = 36, no biases
        "cartpole": trained_cartpole_run,
        "spacecraft": write_run_dataset(
            d / "sc.nc", model="spacecraft", episodes=10, steps=60
        ),  # P = 111
    }


@pytest.fixture(scope="module")
def reports(runs):
    return {name: curvature_report(path, projections=ALL, seed=2) for name, path in runs.items()}


def _centre(path, episode="final"):
    ds = open_checked(path)
    spec = MLPSpec(**json.loads(ds.attrs["critic_spec"]))
    ep = int(ds.attrs["final_episode"]) if episode == "final" else int(episode)
    c = ds["critic_weights"].sel(episode=ep).values.astype(float)
    batch, _, _ = run_reference_batch(ds, ep, spec, c, "si2001")
    return spec, c, batch


@pytest.mark.parametrize("system", ["cartpole", "spacecraft"])
def test_eigenvalues_match_second_differences_of_the_loss(runs, reports, system):
    """u^T H u = central second difference of L along u, for eigenvectors and random u."""
    spec, c, batch = _centre(runs[system])
    r = reports[system]
    lam = np.asarray(r["eigenvalues"])
    V = np.asarray(r["eigenvectors"])
    rng = np.random.default_rng(7)
    U = np.vstack([V[:, :4].T, rng.standard_normal((4, c.size))])
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    h = 1e-3
    L = critic_match_loss(spec, np.concatenate([c + h * U, c - h * U, c[None]]), batch)
    n = len(U)
    second = (L[:n] + L[n : 2 * n] - 2.0 * L[-1]) / h**2
    H = np.asarray(r["hessian"])
    exact = np.einsum("ip,pq,iq->i", U, H, U)
    scale = abs(lam[0])
    assert np.max(np.abs(second - exact)) < 1e-6 * scale
    # Along the eigenvectors the second difference is the eigenvalue itself.
    assert np.max(np.abs(second[:4] - lam[:4])) < 1e-6 * scale
    assert abs(r["loss_center"] - L[-1]) <= 1e-12 * L[-1]


def test_full_finite_difference_hessian_small_critic(runs, reports):
    """Every entry of H against a four-point finite difference of the loss (P = 36)."""
    spec, c, batch = _centre(runs["cartpole"])
    P = c.size
    assert P == 36
    h = 1e-3
    E = np.eye(P) * h
    pp = c + E[:, None, :] + E[None, :, :]
    pm = c + E[:, None, :] - E[None, :, :]
    L = critic_match_loss(spec, np.stack([pp, pm, 2 * c - pm, 2 * c - pp]), batch)
    H_fd = (L[0] - L[1] - L[2] + L[3]) / (4 * h * h)
    H = np.asarray(reports["cartpole"]["hessian"])
    assert np.max(np.abs(H_fd - H)) < 1e-6 * np.max(np.abs(H))
    np.testing.assert_array_equal(H, H.T)


@pytest.mark.parametrize("system", ["cartpole", "spacecraft"])
def test_eigenvalues_real_sorted_and_a_decomposition(reports, system):
    r = reports[system]
    lam = np.asarray(r["eigenvalues"])
    V = np.asarray(r["eigenvectors"])
    H = np.asarray(r["hessian"])
    assert lam.dtype == np.float64 and np.all(np.isfinite(lam)) and lam.size == r["n_params"]
    assert np.all(np.diff(np.abs(lam)) <= 0)
    np.testing.assert_allclose(V.T @ V, np.eye(lam.size), atol=1e-12)
    np.testing.assert_allclose(H @ V, V * lam, atol=1e-12 * np.abs(lam).max())
    assert r["n_positive"] + r["n_negative"] + r["n_zero"] == lam.size
    assert r["top2_norm"] == pytest.approx(np.hypot(lam[0], lam[1]), rel=1e-15)


@pytest.mark.parametrize("system", ["cartpole", "spacecraft"])
def test_plane_hessian_is_the_restriction_of_the_full_hessian(runs, reports, system):
    """landscape.plane_hessian on each plane = D H D^T of the report."""
    spec, c, batch = _centre(runs[system])
    r = reports[system]
    for name in ALL:
        D = np.asarray(r["planes"][name]["direction"])
        exact = plane_hessian(spec, Plane(center=c, directions=D), batch)
        np.testing.assert_allclose(
            r["planes"][name]["plane_hessian"], exact, rtol=1e-10, atol=1e-12 * abs(exact).max()
        )
    # The landscape's own (independently built) planes are the same planes.
    for name in ("pca", "random", "hessian"):
        s = landscape_data_from_run_file(runs[system], name, resolution=3, seed=2).to_xarray()
        np.testing.assert_array_equal(r["planes"][name]["direction"], s["direction"].values)


@pytest.mark.parametrize("system", ["cartpole", "spacecraft"])
def test_captured_fraction(reports, system):
    planes = reports[system]["planes"]
    hes = planes["hessian"]
    assert hes["captured_fraction"] == pytest.approx(1.0, abs=1e-10)
    assert hes["subspace_overlap"] == pytest.approx(1.0, abs=1e-10)
    assert max(hes["principal_angles_deg"]) < 1e-4
    lam = np.asarray(reports[system]["eigenvalues"])
    np.testing.assert_allclose(hes["restricted_eigenvalues"], lam[:2], rtol=1e-10)
    for name in ("pca", "random", "filter"):
        p = planes[name]
        assert 0.0 <= p["captured_fraction"] <= 1.0 + 1e-12
        assert 0.0 <= p["subspace_overlap"] <= 1.0 + 1e-12
        assert 0.0 <= p["frobenius_fraction"] <= p["captured_fraction"] + 1e-12
        assert 0.0 <= p["principal_angles_deg"][0] <= p["principal_angles_deg"][1] <= 90.0
        assert p["captured_fraction"] < hes["captured_fraction"]
    assert not planes["filter"]["directions_orthonormal"]


def test_plane_capture_definitions_on_known_matrices():
    H = np.diag([3.0, -2.0, 1.0, 0.5])
    lam, V = hessian_spectrum(H)
    np.testing.assert_array_equal(lam, [3.0, -2.0, 1.0, 0.5])
    e = np.eye(4)
    c = plane_capture(H, e[[0, 2]])  # contains v1, misses v2
    assert c["captured_fraction"] == pytest.approx(np.sqrt(10 / 13), rel=1e-14)
    assert c["subspace_overlap"] == pytest.approx(0.5, rel=1e-14)
    np.testing.assert_allclose(c["principal_angles_deg"], [0.0, 90.0], atol=1e-6)
    assert c["frobenius_fraction"] == pytest.approx(np.sqrt(10 / 14.25), rel=1e-14)
    np.testing.assert_allclose(c["rayleigh_quotients"], [3.0, 1.0])
    # Ties in magnitude: the larger value first.
    lam_t, _ = hessian_spectrum(np.diag([-2.0, 2.0, 1.0]))
    np.testing.assert_array_equal(lam_t, [2.0, -2.0, 1.0])


def test_plane_capture_bounds_and_basis_invariance():
    rng = np.random.default_rng(0)
    for _ in range(50):
        P = int(rng.integers(3, 40))
        A = rng.standard_normal((P, P))
        H = A + A.T
        D = rng.standard_normal((2, P))
        M = rng.standard_normal((2, 2)) + 3 * np.eye(2)  # an invertible change of basis
        a, b = plane_capture(H, D), plane_capture(H, M @ D)
        assert 0.0 <= a["captured_fraction"] <= 1.0 + 1e-12
        assert 0.0 <= a["subspace_overlap"] <= 1.0 + 1e-12
        for key in ("captured_fraction", "subspace_overlap", "frobenius_fraction"):
            assert a[key] == pytest.approx(b[key], rel=1e-9, abs=1e-12)
        np.testing.assert_allclose(a["restricted_eigenvalues"], b["restricted_eigenvalues"], rtol=1e-9, atol=1e-12)  # fmt: skip
        # D H D^T transforms as a bilinear form.
        np.testing.assert_allclose(b["plane_hessian"], M @ np.asarray(a["plane_hessian"]) @ M.T, rtol=1e-9, atol=1e-9)  # fmt: skip
        # The top-2 eigenvector plane reaches 1.
        lam, V = hessian_spectrum(H)
        top = plane_capture(H, V[:, :2].T, lam, V)
        assert top["captured_fraction"] == pytest.approx(1.0, abs=1e-12)


def test_report_files_round_trip(reports, tmp_path):
    r = reports["spacecraft"]
    js = write_curvature(r, tmp_path / "c.json")
    nc = write_curvature(r, tmp_path / "c.nc")
    assert json.loads(js.read_text()) == r
    ds = open_checked(nc, kind="curvature")
    assert ds.attrs[KIND_ATTR] == "curvature"
    assert ds["hessian"].dims == ("critic_param", "critic_param_b")
    assert ds["eigenvalues"].dims == ("eig",) and ds["eigenvectors"].dims == ("critic_param", "eig")  # fmt: skip
    assert list(ds["plane"].values) == list(ALL)
    assert ds["captured_fraction"].dims == ("plane",)
    back = open_curvature(nc)
    for key in ("eigenvalues", "hessian", "episode", "n_params", "td_form"):
        assert back[key] == r[key]
    for name in ALL:
        for key in ("captured_fraction", "subspace_overlap", "plane_hessian", "principal_angles_deg"):  # fmt: skip
            assert back["planes"][name][key] == r["planes"][name][key]
    assert open_curvature(js) == r
    # From the dataset to JSON too.
    write_curvature(curvature_dataset(r), tmp_path / "d.json")
    assert open_curvature(tmp_path / "d.json")["planes"]["pca"] == back["planes"]["pca"]
    with pytest.raises(CriticLandscapeError, match=r"\.json or \.nc"):
        write_curvature(r, tmp_path / "c.txt")
    assert not (tmp_path / "c.txt").exists()
    small = curvature_report(r["source"], include_matrices=False)
    assert "hessian" not in small
    with pytest.raises(CriticLandscapeError, match="include_matrices"):
        curvature_dataset(small)


def test_landscape_file_as_source(runs, reports, tmp_path):
    path = write_file(
        landscape_data_from_run_file(
            runs["cartpole"], "random", episode="mid", resolution=3, seed=2
        ).to_xarray(),
        tmp_path / "l.nc",
        "landscape",
    )
    r = curvature_report(path, projections=("random", "hessian"))
    direct = curvature_report(runs["cartpole"], projections=("random", "hessian"), episode="mid", seed=2)  # fmt: skip
    assert r["source_kind"] == "landscape" and r["episode"] == direct["episode"] == 4
    np.testing.assert_array_equal(r["hessian"], direct["hessian"])
    assert r["planes"]["random"]["captured_fraction"] == direct["planes"]["random"]["captured_fraction"]  # fmt: skip
    with pytest.raises(CriticLandscapeError, match="needs the run's trajectory"):
        curvature_report(path, projections=("pca",))
    with pytest.raises(CriticLandscapeError, match="td_form"):
        curvature_report(path, projections=("random",), td_form="semi_gradient")
    with pytest.raises(CriticLandscapeError, match="centred on episode 4"):
        curvature_report(path, projections=("random",), episode="final")


def test_td_form_of_run_and_landscape_sources(tmp_path):
    ds = run_dataset("spacecraft", episodes=6, steps=30, critic_update="residual")
    run = write_netcdf(ds, tmp_path / "res.nc", kind="run", title="t")
    auto = curvature_report(run, projections=("random",))
    assert auto["td_form"] == "si2001" and auto["td_form_requested"] == "auto"
    assert auto["critic_update"] == "residual"
    live = curvature_report(run, projections=("random", "hessian"), td_form="residual")
    spec, c, _ = _centre(run)
    batch, _, _ = run_reference_batch(open_checked(run), 6, spec, c, "residual")
    np.testing.assert_array_equal(live["hessian"], full_hessian(spec, c, batch))
    assert live["loss_center"] == pytest.approx(critic_match_loss(spec, c, batch), rel=1e-14)
    assert not np.allclose(live["eigenvalues"], auto["eigenvalues"], rtol=1e-3)
    path = write_file(
        landscape_data_from_run_file(run, "random", resolution=3, td_form="residual").to_xarray(),
        tmp_path / "l.nc",
        "landscape",
    )
    for requested in (None, "auto", "residual"):
        r = curvature_report(path, projections=("random",), td_form=requested)
        assert r["td_form"] == "residual" and r["critic_update"] == "residual"
        np.testing.assert_array_equal(r["hessian"], live["hessian"])
    with pytest.raises(CriticLandscapeError, match="made with td_form 'residual'"):
        curvature_report(path, projections=("random",), td_form="si2001")
    with pytest.raises(CriticLandscapeError, match="unknown td_form 'td0'"):
        curvature_report(run, td_form="td0")


def test_bad_inputs(runs, tmp_path):
    with pytest.raises(CriticLandscapeError, match="unknown projection"):
        curvature_report(runs["cartpole"], projections=("pca", "umap"))
    with pytest.raises(CriticLandscapeError, match="not recorded"):
        curvature_report(runs["cartpole"], episode=3)
    with pytest.raises(CriticLandscapeError, match="not found"):
        curvature_report(tmp_path / "missing.nc")
    other = write_netcdf(xr.Dataset({"x": ("t", [1.0])}), tmp_path / "o.nc", kind="pd", title="t")
    with pytest.raises(CriticLandscapeError, match="neither a run nor a landscape"):
        curvature_report(other)
    with pytest.raises(CriticLandscapeError, match="linearly dependent"):
        plane_capture(np.eye(3), np.array([[1.0, 0, 0], [2.0, 0, 0]]))
    d = directions_plane(np.ones(3), np.array([[1.0, 0, 0], [0, 1.0, 0]]))
    assert plane_capture(np.eye(3), d.directions)["captured_fraction"] == pytest.approx(1.0)
