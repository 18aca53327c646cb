"""Critic match loss landscapes: targets, every grid node, both engines, loss-landscapes, paths,
snapshots, memory."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers.oracles import direct_loss, direct_residual_loss, direct_value
from helpers.runs import run_dataset, write_run_dataset

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.files.io import open_checked, open_file
from critic_landscape.files.ncfile import write_file
from critic_landscape.landscape import (
    TorchCritic,
    batch_from_landscape,
    batch_tensors,
    compute_landscape,
    critic_match_loss,
    full_hessian,
    grid_loss,
    landscape_data_from_run_file,
    loss_formula,
    plane_from_landscape,
    plane_hessian,
    plane_loss,
    reference_batch,
    symmetric_axis,
    target_formula,
)
from critic_landscape.landscape.projection import filter_plane, random_plane

HERE = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("runs")
    return {
        "spacecraft": write_run_dataset(
            d / "sc.nc", model="spacecraft", episodes=24, steps=160, extra_recorded=(2,)
        ),
        "cartpole": write_run_dataset(
            d / "cp.nc", model="cartpole", episodes=20, steps=120, seed=1
        ),
    }


def run_batch(run_path, episode):
    """The recorded rows of one episode straight from the file (no landscape code)."""
    ds = open_checked(run_path)
    sel = ds["record_episode"].values == episode
    order = np.argsort(ds["record_t"].values[sel])
    pick = lambda v: ds[v].values[sel][order]  # noqa: E731
    spec = MLPSpec(**json.loads(ds.attrs["critic_spec"]))
    w = ds["critic_weights"].sel(episode=episode).values
    return (
        spec,
        w,
        pick("record_critic_input"),
        pick("record_prev_critic_input"),
        pick("record_reward"),
        pick("record_failed"),
        ds,
    )


def random_batch(spec, n=300, seed=0, td_form="si2001"):
    rng = np.random.default_rng(seed)
    c = rng.normal(0, 0.6, spec.n_params)
    x = rng.normal(size=(n, spec.n_in))
    xp = np.vstack([x[:1], x[:-1]])
    failed = np.zeros(n)
    failed[-1] = 1
    return c, reference_batch(spec, c, x, xp, rng.random(n), failed, 0.95, td_form)


@pytest.mark.parametrize("system", ["spacecraft", "cartpole"])
@pytest.mark.parametrize("td_form", ["si2001", "semi_gradient"])
def test_targets_frozen_and_every_node_equals_direct_evaluation(runs, system, td_form):
    ds = landscape_data_from_run_file(
        runs[system], "random", "final", resolution=7, seed=2, td_form=td_form
    ).to_xarray()
    spec, w, x, xp, r, f, _ = run_batch(runs[system], int(ds.attrs["reference_episode"]))
    gamma = 0.95
    # targets computed once, with the centre weights, by an independent route
    if td_form == "si2001":
        target, x_pred, s = direct_value(spec, w, xp) - r, x, gamma
    else:
        target, x_pred, s = np.where(f == 1, r, r + gamma * direct_value(spec, w, x)), xp, 1.0
    np.testing.assert_allclose(ds["reference_target"].values, target, rtol=1e-13, atol=1e-15)
    np.testing.assert_array_equal(ds["reference_input"].values, x)
    np.testing.assert_array_equal(ds["reference_prev_input"].values, xp)
    np.testing.assert_array_equal(ds["center"].values, w)
    c, d = ds["center"].values, ds["direction"].sel(axis=["alpha", "beta"]).values
    for a in ds["alpha"].values:
        for b in ds["beta"].values:
            expected = direct_loss(spec, c + a * d[0] + b * d[1], x_pred, target, s)
            got = float(ds["loss"].sel(alpha=a, beta=b))
            assert got == pytest.approx(expected, rel=1e-12)
    centre = float(ds["loss"].sel(alpha=0.0, beta=0.0))
    assert centre == pytest.approx(direct_loss(spec, w, x_pred, target, s), rel=1e-12)
    assert ds.attrs["loss_center"] == centre


def test_semi_gradient_target_at_failure_is_the_reward(runs):
    # episode 2 of the spacecraft run is a failed (recorded) episode
    ds = landscape_data_from_run_file(
        runs["spacecraft"], "random", 2, resolution=3, td_form="semi_gradient"
    ).to_xarray()
    failed = ds["reference_failed"].values == 1
    assert failed.sum() == 1
    np.testing.assert_array_equal(
        ds["reference_target"].values[failed], ds["reference_reward"].values[failed]
    )


def test_si2001_per_sample_gradient_is_the_adhdp_critic_update():
    """Appendix eqs. (A.7)-(A.10): dE/dw2_i = gamma e_c p_i, dE/dw1_ij = gamma e_c w2_i (1 - p_i^2)/2 x_j."""
    spec = MLPSpec(5, 6, 1, bias=False, activation="bipolar")
    rng = np.random.default_rng(0)
    c = rng.uniform(-1, 1, spec.n_params)
    x, xp = rng.normal(size=(1, 5)), rng.normal(size=(1, 5))
    batch = reference_batch(spec, c, x, xp, np.array([0.3]), np.array([0]), 0.95)
    w = c + 0.1 * rng.normal(size=spec.n_params)
    net = TorchCritic(spec)
    wt = torch.tensor(w, requires_grad=True)
    net.loss_tensor(
        wt, torch.tensor(x), torch.tensor(batch.target), batch.prediction_scale
    ).backward()
    W1, W2 = w[:30].reshape(6, 5), w[30:]
    p = np.tanh(0.5 * W1 @ x[0])
    e_c = 0.95 * (W2 @ p) - batch.target[0]
    np.testing.assert_allclose(wt.grad.numpy()[30:], 0.95 * e_c * p, rtol=1e-12)
    np.testing.assert_allclose(
        wt.grad.numpy()[:30],
        ((0.95 * e_c * W2 * 0.5 * (1 - p**2))[:, None] * x[0]).ravel(),
        rtol=1e-12,
    )


def test_residual_per_sample_gradient_is_the_full_bellman_residual_gradient():
    """dE/dw = e (gamma dJ(x)/dw - dJ(x_prev)/dw), e = gamma J(x) - J(x_prev) + r: both terms move."""
    spec = MLPSpec(5, 6, 1, bias=False, activation="bipolar")
    rng = np.random.default_rng(1)
    c = rng.uniform(-1, 1, spec.n_params)
    x, xp = rng.normal(size=(1, 5)), rng.normal(size=(1, 5))
    batch = reference_batch(spec, c, x, xp, np.array([0.3]), np.array([1]), 0.95, "residual")
    w = c + 0.1 * rng.normal(size=spec.n_params)
    net = TorchCritic(spec)
    wt = torch.tensor(w, requires_grad=True)
    net.loss_tensor(wt, *batch_tensors(batch)).backward()
    W1, W2 = w[:30].reshape(6, 5), w[30:]

    def grad_J(v):  # dJ/dw of J = W2 . tanh(W1 v / 2), flat layout (W1 row-major, W2)
        p = np.tanh(0.5 * W1 @ v)
        return np.concatenate([((W2 * 0.5 * (1 - p**2))[:, None] * v).ravel(), p]), W2 @ p

    gx, jx = grad_J(x[0])
    gp, jp = grad_J(xp[0])
    e = 0.95 * jx - jp + 0.3
    np.testing.assert_allclose(wt.grad.numpy(), e * (0.95 * gx - gp), rtol=1e-12)


@pytest.mark.parametrize(("system", "episode"), [("spacecraft", 2), ("cartpole", "final")])
def test_residual_every_node_is_the_live_bellman_residual(runs, system, episode):
    # spacecraft episode 2 ends in a failure step, which keeps the same formula
    ds = landscape_data_from_run_file(
        runs[system], "random", episode, resolution=7, seed=2, td_form="residual"
    ).to_xarray()
    spec, w, x, xp, r, f, _ = run_batch(runs[system], int(ds.attrs["reference_episode"]))
    assert (system, episode) != ("spacecraft", 2) or f[-1] == 1
    np.testing.assert_array_equal(ds["reference_target"].values, -r)
    assert ds.attrs["td_form"] == ds.attrs["td_form_requested"] == "residual"
    assert ds.attrs["critic_update"] == "si2001"  # the synthetic runs predate the setting
    assert ds["loss"].attrs["formula"] == ds.attrs["loss_formula"] == loss_formula("residual")
    assert ds["reference_target"].attrs["formula"] == target_formula("residual")
    c, d = ds["center"].values, ds["direction"].sel(axis=["alpha", "beta"]).values
    for a in ds["alpha"].values:
        for b in ds["beta"].values:
            expected = direct_residual_loss(spec, c + a * d[0] + b * d[1], x, xp, r, 0.95)
            assert float(ds["loss"].sel(alpha=a, beta=b)) == pytest.approx(expected, rel=1e-12)
    e = 0.95 * direct_value(spec, w, x) - direct_value(spec, w, xp) + r
    assert ds.attrs["loss_center"] == pytest.approx(np.mean(0.5 * e**2), rel=1e-12)


@pytest.mark.parametrize(
    ("critic_update", "expected"),
    [(None, "si2001"), ("si2001", "si2001"), ("residual", "si2001"), ("td0", "semi_gradient")],
)
def test_auto_resolves_by_the_runs_critic_update(tmp_path, critic_update, expected):
    from critic_landscape.files.io import write_netcdf

    ds = run_dataset("cartpole", episodes=8, steps=40, critic_update=critic_update)
    run = write_netcdf(ds, tmp_path / "run.nc", kind="run", title="t")
    auto = landscape_data_from_run_file(run, "pca", resolution=5).to_xarray()
    assert auto.attrs["td_form"] == expected and auto.attrs["td_form_requested"] == "auto"
    assert auto.attrs["critic_update"] == (critic_update or "si2001")
    assert auto.attrs["loss_formula"] == loss_formula(expected)
    explicit = landscape_data_from_run_file(run, "pca", resolution=5, td_form=expected).to_xarray()
    assert explicit.attrs["td_form_requested"] == expected
    np.testing.assert_array_equal(auto["loss"].values, explicit["loss"].values)
    np.testing.assert_array_equal(
        auto["reference_target"].values, explicit["reference_target"].values
    )


def test_auto_refuses_an_unknown_critic_update_an_explicit_form_does_not(tmp_path):
    from critic_landscape.files.io import write_netcdf

    ds = run_dataset("cartpole", episodes=6, steps=20, critic_update="monte_carlo")
    run = write_netcdf(ds, tmp_path / "run.nc", kind="run", title="t")
    with pytest.raises(CriticLandscapeError, match="unknown critic_update 'monte_carlo'"):
        landscape_data_from_run_file(run, "pca", resolution=3).to_xarray()
    ok = landscape_data_from_run_file(run, "pca", resolution=3, td_form="residual").to_xarray()
    assert ok.attrs["td_form"] == "residual" and ok.attrs["critic_update"] == "monte_carlo"


def test_batch_form_checks():
    spec = MLPSpec(5, 6, 1)
    c, batch = random_batch(spec, n=20, td_form="residual")
    assert batch.coefficients == (0.95, -1.0)
    assert [coef for coef, _ in batch.terms] == [0.95, -1.0]
    with pytest.raises(CriticLandscapeError, match="two inputs"):
        _ = batch.prediction_input
    _, si = random_batch(spec, n=20)
    assert si.prediction_scale == 0.95 and si.prediction_input is si.critic_input
    x = np.zeros((3, 5))
    with pytest.raises(CriticLandscapeError, match="resolve_td_form"):
        reference_batch(spec, c, x, x, np.zeros(3), np.zeros(3), 0.95, td_form="auto")
    with pytest.raises(CriticLandscapeError, match="unknown td_form 'bellman'"):
        reference_batch(spec, c, x, x, np.zeros(3), np.zeros(3), 0.95, td_form="bellman")
    from critic_landscape.landscape import check_td_form_request

    with pytest.raises(CriticLandscapeError, match=r"unknown td_form \['auto'\]"):
        check_td_form_request(["auto"])  # e.g. a YAML list by mistake


@pytest.mark.parametrize(
    "spec",
    [MLPSpec(9, 10, 1, bias=True), MLPSpec(4, 3, 1, bias=False, activation="tanh")],
)
def test_residual_plane_hessian_equals_finite_differences(spec):
    c, batch = random_batch(spec, n=120, seed=5, td_form="residual")
    plane = random_plane(c, seed=3)
    H = plane_hessian(spec, plane, batch)
    h = 1e-3
    u = np.array([-h, 0.0, h])
    aa, bb = np.meshgrid(u, u, indexing="ij")
    f = plane_loss(spec, plane, aa, bb, batch)  # f[i, j] at (u_i, u_j)
    fd = (
        np.array(
            [
                [f[2, 1] - 2 * f[1, 1] + f[0, 1], (f[2, 2] - f[2, 0] - f[0, 2] + f[0, 0]) / 4],
                [(f[2, 2] - f[2, 0] - f[0, 2] + f[0, 0]) / 4, f[1, 2] - 2 * f[1, 1] + f[1, 0]],
            ]
        )
        / h**2
    )
    # central differences: O(h^2) truncation, ~1e-16 / h^2 rounding
    np.testing.assert_allclose(fd, H, rtol=0, atol=1e-5 * np.max(np.abs(H)))
    # the full-space Hessian restricted to the plane is the same form
    D = plane.directions
    np.testing.assert_allclose(D @ full_hessian(spec, c, batch) @ D.T, H, rtol=1e-10, atol=1e-12)
    # the residual's curvature differs from the frozen si2001 loss's
    si = reference_batch(
        spec, c, batch.critic_input, batch.prev_critic_input, batch.reward, batch.failed, 0.95
    )
    assert not np.allclose(plane_hessian(spec, plane, si), H, rtol=1e-3)


@pytest.mark.parametrize("td_form", ["si2001", "semi_gradient", "residual"])
def test_batch_from_landscape_rebuilds_every_form(runs, tmp_path, td_form):
    from critic_landscape.indices.compute import compute_indices

    ds = landscape_data_from_run_file(
        runs["spacecraft"], "random", resolution=5, td_form=td_form
    ).to_xarray()
    back = open_file(write_file(ds, tmp_path / "l.nc", "landscape"), "landscape")
    batch = batch_from_landscape(back)
    assert batch.td_form == td_form
    plane = plane_from_landscape(back)
    spec = MLPSpec(**json.loads(back.attrs["critic_spec"]))
    np.testing.assert_allclose(
        grid_loss(spec, plane, back["alpha"].values, back["beta"].values, batch),
        back["loss"].values,
        rtol=1e-13,
    )
    eig = np.linalg.eigvalsh(plane_hessian(spec, plane, batch))
    np.testing.assert_allclose(compute_indices(back)["plane_hessian_eigenvalues"], eig, rtol=1e-12)


@pytest.mark.parametrize("td_form", ["si2001", "semi_gradient"])
def test_files_from_before_the_residual_form_still_open(runs, tmp_path, td_form):
    from critic_landscape.files.io import write_netcdf
    from critic_landscape.indices.compute import compute_indices

    ds = landscape_data_from_run_file(
        runs["cartpole"], "pca", resolution=5, td_form=td_form
    ).to_xarray()
    old = ds.copy()
    for key in ("td_form_requested", "critic_update"):
        del old.attrs[key]
    # the target's formula attribute used to repeat the loss formula
    old["reference_target"].attrs["formula"] = old.attrs["loss_formula"]
    path = write_netcdf(old, tmp_path / "old.nc", kind="landscape", title="old")
    back = open_file(path, "landscape")
    batch = batch_from_landscape(back)
    assert batch.td_form == td_form
    spec = MLPSpec(**json.loads(back.attrs["critic_spec"]))
    centre = plane_loss(spec, plane_from_landscape(back), 0.0, 0.0, batch)
    assert float(centre) == back.attrs["loss_center"]
    assert compute_indices(back)["reasons"].get("plane_log_kappa") is None


@pytest.mark.parametrize(
    "spec",
    [
        MLPSpec(9, 10, 1, bias=True, activation="bipolar"),
        MLPSpec(5, 6, 1, bias=False, activation="bipolar"),
        MLPSpec(4, 7, 1, bias=True, activation="tanh"),
        MLPSpec(4, 3, 1, bias=True, activation="tanh", output="bipolar"),
    ],
)
@pytest.mark.parametrize("td_form", ["si2001", "semi_gradient", "residual"])
def test_mlp_engines_equal_the_generic_torch_engine(spec, td_form):
    c, batch = random_batch(spec, n=257, td_form=td_form)  # not a multiple of the kernel block
    plane = random_plane(c, seed=1)
    alpha, beta = symmetric_axis(2.0, 21), symmetric_axis(1.5, 15)
    fast = grid_loss(spec, plane, alpha, beta, batch, engine="mlp")
    generic = grid_loss(spec, plane, alpha, beta, batch, engine="torch")
    assert fast.shape == (21, 15)
    np.testing.assert_allclose(fast, generic, rtol=1e-12)
    np.testing.assert_allclose(
        grid_loss(spec, plane, alpha, beta, batch, engine="numpy"), generic, rtol=1e-12
    )
    # sample blocks much smaller than the batch: same numbers
    from critic_landscape.landscape import mlp_plane_loss

    aa, bb = np.meshgrid(alpha, beta, indexing="ij")
    small = mlp_plane_loss(
        spec, plane, aa.ravel(), bb.ravel(), batch, block_bytes=24 * spec.n_hidden * 16
    )
    np.testing.assert_allclose(small.reshape(fast.shape), generic, rtol=1e-12)


@pytest.mark.parametrize("engine", ["numpy", "mlp", "torch"])
def test_grid_blocks_do_not_change_the_numbers(monkeypatch, engine):
    import critic_landscape.landscape.loss as landscape

    spec = MLPSpec(9, 10, 1, bias=True)
    c, batch = random_batch(spec, n=64)
    plane = random_plane(c, seed=2)
    alpha, beta = symmetric_axis(1.0, 13), symmetric_axis(2.0, 9)
    whole = grid_loss(spec, plane, alpha, beta, batch, engine=engine)
    monkeypatch.setattr(landscape, "GRID_BLOCK_POINTS", 20)  # two alpha rows per block
    np.testing.assert_allclose(
        grid_loss(spec, plane, alpha, beta, batch, engine=engine), whole, rtol=1e-13
    )


def test_generic_engine_any_module_with_tiny_chunks():
    torch.manual_seed(0)
    module = torch.nn.Sequential(
        torch.nn.Linear(4, 8),
        torch.nn.Softplus(),
        torch.nn.Linear(8, 3),
        torch.nn.Tanh(),
        torch.nn.Linear(3, 1),
    )
    P = sum(p.numel() for p in module.parameters())
    rng = np.random.default_rng(0)
    c = torch.nn.utils.parameters_to_vector(module.parameters()).detach().double().numpy()
    x = rng.normal(size=(50, 4))
    batch = reference_batch(module, c, x, x[::-1], rng.random(50), np.zeros(50), 0.9)
    plane = filter_plane(c, module, seed=0)
    alpha = symmetric_axis(1.0, 5)
    big = grid_loss(module, plane, alpha, alpha, batch)
    tiny = grid_loss(
        module, plane, alpha, alpha, batch, torch_chunk_bytes=8 * 100
    )  # forces sample chunks
    np.testing.assert_allclose(tiny, big, rtol=1e-13)
    twin = torch.nn.Sequential(*[m for m in module]).double()
    for i, a in enumerate(alpha):
        for j, b in enumerate(alpha):
            torch.nn.utils.vector_to_parameters(torch.tensor(plane.points(a, b)), twin.parameters())
            with torch.no_grad():
                J = twin(torch.tensor(x)).reshape(-1).numpy()
            assert big[i, j] == pytest.approx(
                np.mean(0.5 * (0.9 * J - batch.target) ** 2), rel=1e-12
            )
    assert P == plane.n_params
    with pytest.raises(CriticLandscapeError, match="engine 'mlp'"):
        grid_loss(module, plane, alpha, alpha, batch, engine="mlp")


def test_chunk_planner_bounds_chunk_memory():
    net = TorchCritic(MLPSpec(9, 10, 1, bias=True))
    per_sample = 8 * net.activation_elements(9)
    for n in (10, 1000, 10_000, 1_000_000):
        points, samples = net.chunks(n, 9, 8 * 1024**2)
        assert 1 <= samples <= n and points >= 1
        assert points * samples * per_sample <= 8 * 1024**2


def test_agrees_with_loss_landscapes_planar_interpolation():
    """loss_landscapes.planar_interpolation on the same plane, batch and nodes.

    Its grid (loss_landscapes/main.py): steps n, dir = (end - start) / n; row i is start + i dir_one
    (i < n); even rows evaluate start + (j + 1) dir_two, odd rows start + j dir_two (j < n), from
    its in-place zig-zag walk. We start at our grid corner with one grid spacing per step.
    """
    import loss_landscapes
    from loss_landscapes.metrics.metric import Metric

    from critic_landscape.adhdp.networks import load_vector, torch_module

    spec = MLPSpec(9, 10, 1, bias=True)
    c, batch = random_batch(spec, n=200, seed=3)
    plane = random_plane(c, seed=0)
    alpha, beta = symmetric_axis(1.2, 9), symmetric_axis(0.8, 9)
    ours = grid_loss(spec, plane, alpha, beta, batch)
    x, y = torch.tensor(batch.prediction_input), torch.tensor(batch.target)

    class CriticMatch(Metric):
        def __call__(self, model_wrapper):
            with torch.no_grad():
                return float(
                    torch.mean(
                        0.5
                        * (batch.prediction_scale * model_wrapper.forward(x).reshape(-1) - y) ** 2
                    )
                )

    n = alpha.size - 1
    start = plane.points(alpha[0], beta[0])
    step_a, step_b = (
        (alpha[1] - alpha[0]) * plane.directions[0],
        (beta[1] - beta[0]) * plane.directions[1],
    )
    models = [
        load_vector(torch_module(spec), w) for w in (start, start + n * step_a, start + n * step_b)
    ]
    theirs = np.asarray(loss_landscapes.planar_interpolation(*models, CriticMatch(), steps=n))
    assert theirs.shape == (n, n)
    for i in range(n):
        cols = np.arange(1, n + 1) if i % 2 == 0 else np.arange(n)
        np.testing.assert_allclose(theirs[i], ours[i, cols], rtol=1e-10)


def test_grid_symmetric_odd_and_covers_the_path(runs):
    ds = landscape_data_from_run_file(runs["spacecraft"], "pca", "final", resolution=11).to_xarray()
    for axis, path in (("alpha", "path_alpha"), ("beta", "path_beta")):
        v = ds[axis].values
        assert v.size == 11 and v[5] == 0.0
        np.testing.assert_array_equal(v, -v[::-1])
        np.testing.assert_allclose(v[-1], 1.25 * np.max(np.abs(ds[path].values)), rtol=1e-14)
    assert ds["path_alpha"].sel(episode=24) == 0 and ds["path_beta"].sel(episode=24) == 0
    assert float(ds["path_offplane"].sel(episode=24)) == 0
    assert ds.attrs["projection"] == "pca" and len(ds.attrs["explained_variance_ratio"]) == 2
    with_margin = landscape_data_from_run_file(
        runs["spacecraft"], "pca", "final", resolution=11, margin=0.0
    ).to_xarray()
    np.testing.assert_allclose(
        with_margin["alpha"].values[-1], np.max(np.abs(ds["path_alpha"].values))
    )


def test_grid_short_axis_floor_for_one_directional_paths():
    spec = MLPSpec(5, 6, 1)
    c, batch = random_batch(spec)
    plane = random_plane(c, seed=0)
    a = np.linspace(-3.0, 0.0, 10)
    ds = compute_landscape(spec, plane, batch, weights=plane.points(a, 1e-7 * a), resolution=5)
    assert ds["alpha"].values[-1] == pytest.approx(3.75)
    assert ds["beta"].values[-1] == pytest.approx(0.375) and ds.attrs["min_aspect"] == 0.1
    raw = compute_landscape(
        spec, plane, batch, weights=plane.points(a, 1e-7 * a), resolution=5, min_aspect=0.0
    )
    assert raw["beta"].values[-1] == pytest.approx(3.75e-7)


def test_path_losses(runs):
    ds = landscape_data_from_run_file(runs["cartpole"], "pca", "final", resolution=5).to_xarray()
    spec, _, x, _, _, _, run = run_batch(runs["cartpole"], 20)
    target = ds["reference_target"].values
    W = run["critic_weights"].transpose("episode", "critic_param").values
    for k in (0, 7, 19):
        assert float(ds["path_loss"][k]) == pytest.approx(
            direct_loss(spec, W[k], x, target, 0.95), rel=1e-12
        )
        on_plane = (
            ds["center"].values
            + float(ds["path_alpha"][k]) * ds["direction"].values[0]
            + float(ds["path_beta"][k]) * ds["direction"].values[1]
        )
        assert float(ds["path_loss_on_plane"][k]) == pytest.approx(
            direct_loss(spec, on_plane, x, target, 0.95), rel=1e-12
        )
        assert float(ds["path_offplane"][k]) == pytest.approx(
            np.linalg.norm(W[k] - on_plane), rel=1e-10
        )


def test_path_coordinates_reproduce_weights_lying_on_the_plane():
    spec = MLPSpec(9, 10, 1, bias=True)
    c, batch = random_batch(spec)
    plane = random_plane(c, seed=4)
    a = np.linspace(-1.0, 0.0, 12) ** 3
    b = np.sin(np.linspace(0, 3, 12)) * 0.4
    ds = compute_landscape(spec, plane, batch, weights=plane.points(a, b), resolution=9)
    np.testing.assert_allclose(ds["path_alpha"].values, a, atol=1e-14)
    np.testing.assert_allclose(ds["path_beta"].values, b, atol=1e-14)
    assert np.all(ds["path_offplane"].values < 1e-14)
    np.testing.assert_allclose(ds["path_loss"].values, ds["path_loss_on_plane"].values, rtol=1e-12)
    np.testing.assert_allclose(ds["beta"].values[-1], 1.25 * np.max(np.abs(b)), rtol=1e-14)


@pytest.mark.parametrize("projection", ["pca", "random"])
def test_snapshot_recentres_the_fixed_plane(runs, projection):
    final = landscape_data_from_run_file(
        runs["spacecraft"], projection, "final", resolution=9, seed=1
    ).to_xarray()
    mid = landscape_data_from_run_file(
        runs["spacecraft"], projection, "mid", resolution=9, seed=1
    ).to_xarray()
    spec, w_mid, x, xp, r, _, run = run_batch(runs["spacecraft"], 12)
    assert mid.attrs["reference_episode"] == 12 == run.attrs["mid_episode"]
    np.testing.assert_array_equal(mid["direction"].values, final["direction"].values)
    np.testing.assert_array_equal(mid["center"].values, w_mid)
    # coordinates are measured from the new centre on the same axes
    for coord in ("path_alpha", "path_beta"):
        np.testing.assert_allclose(
            mid[coord].values, final[coord].values - float(final[coord].sel(episode=12)), atol=1e-13
        )
    assert (
        float(mid["path_offplane"].sel(episode=12)) == 0
        and float(mid["path_alpha"].sel(episode=12)) == 0
    )
    # that episode's data and targets, frozen with that episode's weights
    np.testing.assert_array_equal(mid["reference_input"].values, x)
    target = direct_value(spec, w_mid, xp) - r
    np.testing.assert_allclose(mid["reference_target"].values, target, rtol=1e-13, atol=1e-15)
    assert float(mid["loss"].sel(alpha=0.0, beta=0.0)) == pytest.approx(
        direct_loss(spec, w_mid, x, target, 0.95), rel=1e-12
    )
    # numeric strings and ints name the same episode
    same = landscape_data_from_run_file(
        runs["spacecraft"], projection, " 12", resolution=9, seed=1
    ).to_xarray()
    np.testing.assert_array_equal(same["loss"].values, mid["loss"].values)


def test_hessian_projection_uses_top_full_hessian_eigenvectors(runs):
    ds = landscape_data_from_run_file(
        runs["cartpole"], "hessian", "final", resolution=5
    ).to_xarray()
    spec, w, x, xp, r, f, _ = run_batch(runs["cartpole"], 20)
    batch = reference_batch(spec, w, x, xp, r, f, 0.95)
    H = full_hessian(spec, w, batch)
    lam = np.linalg.eigvalsh(H)
    top = sorted(lam, key=abs)[::-1][:2]
    d = ds["direction"].values
    for k in range(2):
        np.testing.assert_allclose(H @ d[k], top[k] * d[k], atol=1e-9 * abs(top[0]))
    # restricted to its own plane, the Hessian is diagonal with the two eigenvalues
    from critic_landscape.landscape import plane_from_landscape

    np.testing.assert_allclose(
        plane_hessian(spec, plane_from_landscape(ds), batch), np.diag(top), atol=1e-9 * abs(top[0])
    )
    np.testing.assert_allclose(ds.attrs["hessian_top_eigenvalues"], top, rtol=1e-9)


def test_write_open_roundtrip_has_the_contract(runs, tmp_path):
    ds = landscape_data_from_run_file(
        runs["spacecraft"], "filter", "final", resolution=5, seed=3
    ).to_xarray()
    out = write_file(ds, tmp_path / "l.nc", "landscape")
    back = open_file(out, "landscape")
    assert back.attrs["critic_landscape_kind"] == "landscape"
    for name in (
        "loss",
        "path_alpha",
        "path_beta",
        "path_loss",
        "path_loss_on_plane",
        "path_offplane",
        "direction",
        "center",
        "reference_input",
        "reference_target",
        "reference_prev_input",
        "reference_reward",
        "reference_failed",
        "alpha",
        "beta",
    ):
        assert name in back.variables, name
        assert "units" in back[name].attrs and "long_name" in back[name].attrs, name
    assert back["loss"].dims == ("alpha", "beta") and back["direction"].dims == (
        "axis",
        "critic_param",
    )
    for attr in (
        "gamma",
        "td_form",
        "projection",
        "reference_episode",
        "explained_variance_ratio",
        "system",
        "seed",
        "critic_spec",
    ):
        assert attr in back.attrs, attr
    assert back.attrs["projection"] == "filter" and back.attrs["explained_variance_ratio"] == "none"
    np.testing.assert_array_equal(back["loss"].values, ds["loss"].values)
    assert (
        list(back["critic_input"].values) == [str(v) for v in ds["critic_input"].values]
        or "critic_input" not in ds.coords
    )


def test_library_api_plane_loss_and_direct_loss():
    spec = MLPSpec(9, 10, 1, bias=True)
    c, batch = random_batch(spec)
    plane = random_plane(c, seed=0)
    a = np.array([[0.0, 0.3], [-0.2, 1.0]])
    b = np.array([[0.0, 0.1], [0.5, -1.0]])
    got = plane_loss(spec, plane, a, b, batch)
    assert got.shape == (2, 2)
    np.testing.assert_allclose(got, critic_match_loss(spec, plane.points(a, b), batch), rtol=1e-12)
    with pytest.raises(CriticLandscapeError, match="half_extent"):
        compute_landscape(spec, plane, batch)
    assert (
        compute_landscape(spec, plane, batch, half_extent=(1.0, 2.0), resolution=3)["beta"].values[
            -1
        ]
        == 2.0
    )


@pytest.mark.slow
def test_memory_201_grid_10000_samples_under_1_gb(tmp_path):
    """Peak RSS of the whole landscape (fast path) and of the generic torch engine, in subprocesses."""
    run = write_run_dataset(tmp_path / "big.nc", model="spacecraft", episodes=6, steps=10_000)
    fast = f"""
        from critic_landscape.landscape import landscape_data_from_run_file
        from critic_landscape.files.ncfile import write_file
        ds = landscape_data_from_run_file({str(run)!r}, "pca", "final", resolution=201).to_xarray()
        assert ds.sizes["alpha"] == 201 and ds.sizes["sample"] == 10_000
        write_file(ds, {str(tmp_path / "big_l.nc")!r}, "landscape")
        print(open("/proc/self/status").read().split("VmHWM:")[1].split()[0])
    """
    # generic engine: same grid and batch; a narrow critic keeps the test quick, and the chunk
    # planner sizes its chunks from the activations, so the bound does not depend on the width
    generic = """
        import numpy as np
        import torch
        from critic_landscape.landscape import grid_loss, reference_batch, symmetric_axis
        from critic_landscape.landscape.projection import random_plane
        torch.set_num_threads(1)
        m = torch.nn.Sequential(torch.nn.Linear(9, 2), torch.nn.Tanh(), torch.nn.Linear(2, 1)).double()
        rng = np.random.default_rng(0)
        c = rng.normal(size=23)
        x = rng.normal(size=(10_000, 9))
        b = reference_batch(m, c, x, x, rng.random(10_000), np.zeros(10_000), 0.95)
        a = symmetric_axis(1.0, 201)
        L = grid_loss(m, random_plane(c), a, a, b, engine="torch")
        assert L.shape == (201, 201) and np.all(np.isfinite(L))
        print(open("/proc/self/status").read().split("VmHWM:")[1].split()[0])
    """
    # both at once (two cores): each process reports its own peak
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", textwrap.dedent(code)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for code in (fast, generic)
    ]
    for name, proc in zip(("fast path", "generic engine"), procs, strict=True):
        out, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err
        # VmHWM, the peak RSS of this process image in KiB. Not ru_maxrss: Linux carries the
        # parent's high-water mark across fork and exec, so a child of a pytest process that
        # has grown past 1 GB reports that size whatever it used itself.
        peak_mb = int(out.split()[-1]) / 1024
        assert peak_mb < 1024, (name, peak_mb)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"resolution": 2}, "odd integer"),
        ({"resolution": 8}, "odd integer"),
        ({"resolution": 1}, "odd integer"),
        ({"resolution": 5.0}, "odd integer"),
        ({"projection": "tsne"}, "unknown projection"),
        ({"td_form": "monte_carlo"}, "unknown td_form 'monte_carlo'"),
        ({"td_form": "td0"}, "unknown td_form 'td0'.*get 'semi_gradient' from 'auto'"),
        ({"episode": 5}, "episode 5 was not recorded"),
        ({"episode": 99}, "episode 99 is not in the run"),
        ({"episode": "last"}, "'final', 'mid' or an integer"),
        ({"margin": -0.1}, "margin"),
        ({"seed": -1}, "seed"),
        ({"engine": "gpu"}, "unknown engine"),
    ],
)
def test_bad_arguments(runs, kwargs, match):
    args = {"projection": "pca", "episode": "final", **kwargs}
    with pytest.raises(CriticLandscapeError, match=match):
        landscape_data_from_run_file(runs["cartpole"], **args).to_xarray()


def test_bad_run_files(tmp_path):
    from critic_landscape.files.io import write_netcdf

    ds = run_dataset("cartpole", episodes=6, steps=20)
    missing = write_netcdf(
        ds.drop_vars("record_prev_critic_input"), tmp_path / "missing.nc", kind="run", title="t"
    )
    with pytest.raises(CriticLandscapeError, match="record_prev_critic_input"):
        landscape_data_from_run_file(missing, "pca").to_xarray()
    foreign = write_netcdf(ds, tmp_path / "foreign.nc", kind="landscape", title="t")
    with pytest.raises(CriticLandscapeError, match="not a critic-landscape run file"):
        landscape_data_from_run_file(foreign, "pca").to_xarray()
    plain = tmp_path / "plain.nc"
    ds.to_netcdf(plain)
    with pytest.raises(CriticLandscapeError, match="no critic_landscape_kind"):
        landscape_data_from_run_file(plain, "pca").to_xarray()
    corrupt = tmp_path / "corrupt.nc"
    corrupt.write_bytes(b"CDF\x01" + b"\x00garbage" * 20)
    with pytest.raises(CriticLandscapeError, match="not a readable NetCDF"):
        landscape_data_from_run_file(corrupt, "pca").to_xarray()
    with pytest.raises(CriticLandscapeError, match="not found"):
        landscape_data_from_run_file(tmp_path / "nope.nc", "pca").to_xarray()
    bad_spec = ds.copy()
    bad_spec.attrs["critic_spec"] = json.dumps({"n_in": 9, "n_hidden": 10})
    bad_spec = write_netcdf(bad_spec, tmp_path / "spec.nc", kind="run", title="t")
    with pytest.raises(CriticLandscapeError, match="critic_weights has"):
        landscape_data_from_run_file(bad_spec, "pca").to_xarray()
    diverged = ds.copy(deep=True)
    diverged["critic_weights"][-1, 0] = np.nan
    diverged = write_netcdf(diverged, tmp_path / "div.nc", kind="run", title="t")
    with pytest.raises(CriticLandscapeError, match="not finite"):
        landscape_data_from_run_file(diverged, "pca").to_xarray()
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "corrupt.nc",
        "div.nc",
        "foreign.nc",
        "missing.nc",
        "plain.nc",
        "spec.nc",
    ]


def test_a_run_of_one_episode_gets_random_directions_for_pca_and_says_so(tmp_path):
    """A literal-update spacecraft run at 0.02 N m diverges in its first episode
    (config/sensitivity.yaml): one episode-end weight vector has no principal axes. Its
    landscape is data too: random directions, the request and the reason in its attributes."""
    run = write_run_dataset(tmp_path / "run1.nc", episodes=1, steps=50)
    from critic_landscape.landscape.projection import pca_plane
    from critic_landscape.landscape.run_landscape import landscape_data_from_run_file

    ds = landscape_data_from_run_file(run, "pca", resolution=11, seed=3)
    assert ds.attrs["projection"] == "random" and ds.attrs["projection_requested"] == "pca"
    assert "PCA is undefined" in ds.attrs["projection_note"]
    assert ds.attrs["explained_variance_ratio"] is None
    with pytest.raises(CriticLandscapeError, match="at least 2 finite"):
        pca_plane(np.zeros((1, 5)), np.zeros(5))
