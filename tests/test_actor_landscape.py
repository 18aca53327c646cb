"""The actor loss landscape under a frozen critic (arXiv 2603.14600): the engines against torch
and a direct evaluation, a known minimum, the path, the file, the run-file glue and the CLI."""

from __future__ import annotations

import json
import math
import tracemalloc

import numpy as np
import pytest
import torch
from helpers.runs import run_dataset, write_run_dataset

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec, forward, torch_module
from critic_landscape.adhdp.training import record_episodes, train, write_records, write_run
from critic_landscape.cli.main import main
from critic_landscape.files.io import open_file, write_netcdf
from critic_landscape.files.ncfile import read_nc, write_file
from critic_landscape.framework.actor_engine import (
    actor_plane_hessian,
    actor_plane_loss,
    actor_weight_loss,
)
from critic_landscape.framework.actor_landscape import (
    actor_landscape_data,
    actor_landscape_data_from_run_file,
    make_actor_plane,
)
from critic_landscape.indices.compute import compute_indices
from critic_landscape.indices.index_file import indices_from_file
from critic_landscape.landscape import landscape_data_from_run_file
from critic_landscape.landscape.projection import directions_plane, pca_plane, random_plane
from critic_landscape.settings.adhdp import resolve_settings

# (actor, critic): the paper's cart-pole and spacecraft networks, and other activations.
PAIRS = {
    "cartpole": (MLPSpec(4, 4, 1, bias=False, output="bipolar"), MLPSpec(5, 6, 1)),
    "spacecraft": (MLPSpec(6, 10, 3, bias=True, output="bipolar"), MLPSpec(9, 10, 1, bias=True)),
    "tanh_linear": (
        MLPSpec(3, 5, 2, bias=True, activation="tanh", output="linear"),
        MLPSpec(5, 4, 1, bias=True, activation="tanh"),
    ),
}


def problem(name: str, n: int = 157, seed: int = 0):
    """(actor, critic, critic weights, plane, states) of a random instance."""
    actor, critic = PAIRS[name]
    rng = np.random.default_rng(seed)
    center = rng.normal(0.0, 0.7, actor.n_params)
    wc = rng.normal(0.0, 0.7, critic.n_params)
    states = rng.normal(0.0, 0.5, (n, actor.n_in))
    return actor, critic, wc, random_plane(center, seed=seed + 1), states


def direct_loss(actor, critic, wc, w, states, u_c=0.0):
    """mean_t 1/2 (J([s_t, pi_w(s_t)]) - U_c)^2 through adhdp.networks.forward."""
    u = forward(actor, w, states)
    J = forward(critic, wc, np.hstack([states, u]))[:, 0]
    return float(np.mean(0.5 * (J - u_c) ** 2))


@pytest.mark.parametrize("name", sorted(PAIRS))
def test_numpy_engine_equals_a_direct_evaluation(name):
    actor, critic, wc, plane, states = problem(name)
    rng = np.random.default_rng(5)
    a, b = rng.normal(size=23), rng.normal(size=23)
    got = actor_plane_loss(actor, critic, wc, plane, a, b, states, u_c=0.3)
    points = plane.points(a, b)
    want = [direct_loss(actor, critic, wc, w, states, 0.3) for w in points]
    np.testing.assert_allclose(got, want, rtol=1e-13)
    np.testing.assert_allclose(
        actor_weight_loss(actor, critic, wc, points, states, u_c=0.3), want, rtol=1e-13
    )


@pytest.mark.parametrize("name", sorted(PAIRS))
def test_numpy_and_torch_engines_agree(name):
    """The torch engine on the MLPSpecs' torch twins (and on mixed pairs) gives the numpy numbers."""
    actor, critic, wc, plane, states = problem(name, seed=2)
    rng = np.random.default_rng(7)
    a, b = 2.0 * rng.normal(size=41), 2.0 * rng.normal(size=41)
    ta, tc = torch_module(actor), torch_module(critic)
    ref = actor_plane_loss(actor, critic, wc, plane, a, b, states)
    for pair in ((ta, tc), (ta, critic), (actor, tc)):
        np.testing.assert_allclose(
            actor_plane_loss(*pair, wc, plane, a, b, states), ref, rtol=1e-10
        )
    # an explicit torch engine on the specs themselves
    np.testing.assert_allclose(
        actor_plane_loss(actor, critic, wc, plane, a, b, states, engine="torch"), ref, rtol=1e-10
    )
    W = plane.points(a[:5], b[:5]) + 0.1 * rng.normal(size=(5, actor.n_params))
    np.testing.assert_allclose(
        actor_weight_loss(ta, tc, wc, W, states),
        actor_weight_loss(actor, critic, wc, W, states),
        rtol=1e-10,
    )
    H = actor_plane_hessian(actor, critic, wc, plane, states, u_c=0.2)
    Ht = actor_plane_hessian(ta, tc, wc, plane, states, u_c=0.2)
    assert np.array_equal(H, H.T)
    np.testing.assert_allclose(H, Ht, rtol=1e-10, atol=1e-12 * np.abs(Ht).max())


@pytest.mark.parametrize("name", sorted(PAIRS))
def test_plane_hessian_equals_second_differences_of_the_loss(name):
    actor, critic, wc, plane, states = problem(name, seed=3)
    H = actor_plane_hessian(actor, critic, wc, plane, states)
    h = 1e-4
    pts = np.array([[0, 0], [h, 0], [-h, 0], [0, h], [0, -h], [h, h], [h, -h], [-h, h], [-h, -h]])
    f = actor_plane_loss(actor, critic, wc, plane, pts[:, 0], pts[:, 1], states)
    fd = np.array(
        [
            [(f[1] - 2 * f[0] + f[2]) / h**2, (f[5] - f[6] - f[7] + f[8]) / (4 * h**2)],
            [(f[5] - f[6] - f[7] + f[8]) / (4 * h**2), (f[3] - 2 * f[0] + f[4]) / h**2],
        ]
    )
    np.testing.assert_allclose(H, fd, rtol=1e-5, atol=1e-7 * np.abs(H).max())


class SquaredGap(torch.nn.Module):
    """A frozen 'critic' J(x_c) = (u - u*)^2 of the last input u, u* its one parameter."""

    def __init__(self, u_star: float) -> None:
        super().__init__()
        self.u_star = torch.nn.Parameter(torch.tensor([u_star], dtype=torch.float64))

    def forward(self, x):
        return (x[:, -1] - self.u_star) ** 2


def test_known_answer_the_minimum_is_the_actor_whose_output_is_u_star():
    """Under J = (u - u*)^2 the loss is mean 1/2 (u - u*)^4, zero exactly where the actor outputs
    u* on every frozen state: on this plane (alpha on b2, beta on one output weight, W2 = 0 at
    the centre) at b2 = 2 atanh(u*), beta = 0."""
    actor = MLPSpec(4, 3, 1, bias=True, output="bipolar")
    rng = np.random.default_rng(11)
    center = rng.normal(0.0, 0.8, actor.n_params)
    off = actor.offsets()
    w2, b2 = off["W2"][0], off["b2"][0]
    center[off["W2"][0] : off["W2"][1]] = 0.0
    center[b2] = 0.3
    d = np.zeros((2, actor.n_params))
    d[0, b2], d[1, w2] = 1.0, 1.0
    plane = directions_plane(center, d)
    u_star = 0.4
    alpha_star = 2.0 * math.atanh(u_star) - center[b2]  # bipolar output: u = tanh(v / 2)
    critic = SquaredGap(u_star)
    states = rng.normal(0.0, 0.5, (200, 4))
    answer = plane.points(alpha_star, 0.0)
    path = np.array([center + 0.5 * alpha_star * d[0] + 0.3 * d[1], answer, center])
    # resolution 11 and margin 0.25 put a node at alpha = H / 1.25 = alpha_star
    ds = actor_landscape_data(actor, critic, [u_star], plane, states, path, None, 11, 0.25)
    assert ds.attrs["engine"] == "torch"
    loss = ds["loss"]
    i, j = np.unravel_index(np.argmin(loss), loss.shape)
    assert math.isclose(ds["alpha"][i], alpha_star, rel_tol=1e-12) and ds["beta"][j] == 0.0
    assert loss[i, j] < 1e-28 and np.sum(loss < 1e-20) == 1
    assert ds["path_loss"][1] < 1e-28 and ds["path_loss"][[0, 2]].min() > 1e-6
    # every node is mean 1/2 (u - u*)^4 of its weights
    A, B = np.meshgrid(ds["alpha"], ds["beta"], indexing="ij")
    want = [
        np.mean(0.5 * (forward(actor, w, states)[:, 0] - u_star) ** 4)
        for w in plane.points(A, B).reshape(-1, actor.n_params)
    ]
    np.testing.assert_allclose(loss.reshape(-1), want, rtol=1e-12, atol=1e-30)
    # off the grid too: any step from the answer raises the loss
    steps = 1e-3 * rng.normal(size=(20, 2))
    near = actor_plane_loss(
        actor, critic, [u_star], plane, alpha_star + steps[:, 0], steps[:, 1], states
    )
    assert np.all(near > loss[i, j])


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    d = tmp_path_factory.mktemp("synthetic")
    return {
        system: write_run_dataset(d / f"{system}.nc", model=system, episodes=12, steps=60)
        for system in ("cartpole", "spacecraft")
    }


@pytest.mark.parametrize("system", ["cartpole", "spacecraft"])
@pytest.mark.parametrize("episode", ["final", "mid"])
def test_centre_loss_is_the_path_loss_of_the_reference_episode(synthetic, system, episode):
    ds = actor_landscape_data_from_run_file(synthetic[system], "pca", episode, resolution=9)
    ref = ds.attrs["reference_episode"]
    k = int(np.flatnonzero(ds["episode"] == ref)[0])
    centre = ds["loss"][4, 4]
    assert ds["alpha"][4] == 0.0 and ds["beta"][4] == 0.0
    np.testing.assert_allclose(ds["path_loss"][k], centre, rtol=1e-13)
    np.testing.assert_allclose(ds["path_loss_on_plane"][k], centre, rtol=1e-13)
    assert ds["path_alpha"][k] == ds["path_beta"][k] == ds["path_distance"][k] == 0.0
    assert ds.attrs["loss_center"] == centre and ds.attrs["reference_episode_label"] == episode
    # the path's projections lie on the plane: their loss is the plane's there
    on = actor_plane_loss(
        MLPSpec(**json.loads(ds.attrs["actor_spec"])),
        MLPSpec(**json.loads(ds.attrs["critic_spec"])),
        ds["frozen_critic"],
        pca_plane(read_nc(synthetic[system])["actor_weights"], ds["center"]),
        ds["path_alpha"],
        ds["path_beta"],
        ds["actor_input"],
    )
    np.testing.assert_allclose(ds["path_loss_on_plane"], on, rtol=1e-13)


def test_run_file_layout_and_contents(synthetic, tmp_path):
    """The frozen critic, the actor inputs and the centre are the run's, the file has the
    contract's variables and attributes, and two calls give the same bytes."""
    path = synthetic["spacecraft"]
    ds = actor_landscape_data_from_run_file(path, "pca", "mid", resolution=7)
    run = run_dataset("spacecraft", episodes=12, steps=60)
    mid = run.attrs["mid_episode"]
    rows = run["record_episode"].values == mid
    np.testing.assert_array_equal(ds["actor_input"], run["record_critic_input"].values[rows, :6])
    np.testing.assert_array_equal(ds["frozen_critic"], run["critic_weights"].sel(episode=mid))
    np.testing.assert_array_equal(ds["center"], run["actor_weights"].sel(episode=mid))
    for name in ("projection", "reference_episode", "explained_variance_ratio", "u_c"):
        assert name in ds.attrs, name
    assert ds.attrs["reference_episode"] == mid and len(ds.attrs["explained_variance_ratio"]) == 2
    assert ds.attrs["engine"] == "numpy" and ds.attrs["final_episode"] == 12
    again = actor_landscape_data_from_run_file(path, "pca", "mid", resolution=7)
    assert again.attrs == ds.attrs and list(again.variables) == list(ds.variables)
    for name in ds.variables:
        assert again[name].tobytes() == ds[name].tobytes(), name
    out = write_file(ds, tmp_path / "a.nc", "actor_landscape")
    back = open_file(out, "actor_landscape")
    assert back.attrs["critic_landscape_kind"] == "actor_landscape"
    np.testing.assert_array_equal(back["loss"].values, ds["loss"])
    for key in ("actor_spec", "critic_spec", "system", "model", "seed", "loss_formula"):
        assert back.attrs[key] == ds.attrs[key], key
    xr_ds = actor_landscape_data_from_run_file(path, "pca", "mid", resolution=7).to_xarray()
    np.testing.assert_array_equal(xr_ds["loss"].values, ds["loss"])
    # the same file written from xarray opens the same
    back2 = open_file(write_file(xr_ds, tmp_path / "b.nc", "actor_landscape"), "actor_landscape")
    np.testing.assert_array_equal(back2["plane_hessian"].values, back["plane_hessian"].values)


@pytest.mark.parametrize("projection", ["pca", "random", "filter"])
def test_planes_of_the_actor_trajectory(projection):
    actor = MLPSpec(6, 10, 3, bias=True, output="bipolar")
    rng = np.random.default_rng(3)
    weights = rng.normal(size=(9, actor.n_params))
    center = weights[-1]
    with_nan = np.vstack([weights, np.full(actor.n_params, np.nan)])
    plane = make_actor_plane(projection, actor, center, with_nan, seed=4)
    assert plane.kind == projection and np.array_equal(plane.center, center)
    if projection == "pca":  # non-finite episodes are left out
        np.testing.assert_array_equal(plane.directions, pca_plane(weights, center).directions)
    if projection == "random":
        np.testing.assert_array_equal(plane.directions, random_plane(center, 4).directions)
    if projection == "filter":  # each unit's incoming weights scaled to the centre's
        start, stop = actor.offsets()["W1"]
        rows = plane.directions[0, start:stop].reshape(10, 6)
        np.testing.assert_allclose(
            np.linalg.norm(rows, axis=1), np.linalg.norm(center[start:stop].reshape(10, 6), axis=1)
        )


def test_an_actor_that_never_moved_gets_random_directions_and_says_so():
    """A literal-ADHDP spacecraft run can diverge before its actor moves (seed 1 of
    config/offpolicy.yaml: 3 episodes): PCA is undefined, and the run is still data."""
    actor = MLPSpec(6, 10, 3, bias=True, output="bipolar")
    center = np.random.default_rng(0).normal(size=actor.n_params)
    plane = make_actor_plane("pca", actor, center, np.tile(center, (3, 1)), seed=4)
    assert plane.kind == "random" and plane.info["projection_requested"] == "pca"
    assert "never changed" in plane.info["projection_note"]
    np.testing.assert_array_equal(plane.directions, random_plane(center, 4).directions)


def test_indices_of_an_actor_landscape_file(synthetic, tmp_path):
    ds = actor_landscape_data_from_run_file(synthetic["cartpole"], "random", resolution=21, seed=1)
    out = write_file(ds, tmp_path / "a.nc", "actor_landscape")
    result = indices_from_file(out)
    for key in ("sharpness", "basin_area", "log_kappa", "plane_log_kappa"):
        assert result[key] is not None and math.isfinite(result[key]), key
    np.testing.assert_allclose(
        result["plane_hessian_eigenvalues"], np.linalg.eigvalsh(ds["plane_hessian"]), rtol=1e-12
    )
    assert compute_indices(ds)["loss_center"] == ds.attrs["loss_center"]


def test_numpy_engine_memory_is_bounded_whatever_the_batch():
    """400,000 samples (the states alone are 19.2 MB): temporaries stay within a few MB."""
    actor, critic, wc, plane, _ = problem("spacecraft")
    states = np.random.default_rng(0).normal(0.0, 0.5, (400_000, actor.n_in))
    a, b = np.array([0.0, 0.1, -0.2]), np.array([0.0, 0.3, 0.1])
    for run in (
        lambda: actor_plane_loss(actor, critic, wc, plane, a, b, states),
        lambda: actor_weight_loss(actor, critic, wc, plane.points(a, b), states),
        lambda: actor_plane_hessian(actor, critic, wc, plane, states),
    ):
        tracemalloc.start()
        try:
            run()
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        assert peak < 16 * 2**20, peak


def test_bad_inputs_are_refused_by_name(synthetic, tmp_path):
    run = synthetic["cartpole"]
    cases = [
        ({"projection": "hessian"}, "hessian projection is not available"),
        ({"projection": "umap"}, "unknown actor landscape projection"),
        ({"episode": 3}, "episode 3 was not recorded"),
        ({"episode": 99}, "episode 99 is not in the run"),
        ({"engine": "mlp"}, "unknown actor landscape engine"),
        ({"resolution": 4}, "odd integer"),
        ({"u_c": float("nan")}, "u_c must be a finite number"),
        ({"seed": -1}, "seed must be a non-negative integer"),
    ]
    for kwargs, message in cases:
        args = {"projection": "pca", **kwargs}
        with pytest.raises(CriticLandscapeError, match=message):
            actor_landscape_data_from_run_file(run, **args)
    for name in ("actor", "critic"):  # a diverged final episode
        bad = run_dataset("cartpole", episodes=12, steps=60)
        bad[f"{name}_weights"][-1, 0] = np.nan
        path = write_netcdf(bad, tmp_path / f"nan_{name}.nc", kind="run", title="t")
        with pytest.raises(
            CriticLandscapeError, match=f"{name} weights of episode 12 are not finite"
        ):
            actor_landscape_data_from_run_file(path, "pca")
    actor, critic, wc, plane, states = problem("cartpole")
    with pytest.raises(CriticLandscapeError, match="needs an MLPSpec actor"):
        actor_plane_loss(
            torch_module(actor), critic, wc, plane, [0.0], [0.0], states, engine="numpy"
        )
    with pytest.raises(CriticLandscapeError, match="the critic takes 9 inputs"):
        actor_plane_loss(actor, PAIRS["spacecraft"][1], np.zeros(111), plane, [0.0], [0.0], states)
    with pytest.raises(CriticLandscapeError, match="non-finite"):
        actor_plane_loss(actor, critic, wc, plane, [0.0], [0.0], np.full((3, 4), np.nan))
    with pytest.raises(CriticLandscapeError, match="same number of points"):
        actor_plane_loss(actor, critic, wc, plane, [0.0, 1.0], [0.0], states)
    # a file of the other kind, either way round, and a corrupt one
    critic_file = write_file(
        landscape_data_from_run_file(run, "pca", resolution=5), tmp_path / "critic.nc", "landscape"
    )
    with pytest.raises(CriticLandscapeError, match="not a critic-landscape actor_landscape file"):
        open_file(critic_file, "actor_landscape")
    actor_file = write_file(
        actor_landscape_data_from_run_file(run, "pca", resolution=5),
        tmp_path / "actor.nc",
        "actor_landscape",
    )
    with pytest.raises(CriticLandscapeError, match="it is a actor_landscape file"):
        open_file(actor_file, "landscape")
    corrupt = tmp_path / "corrupt.nc"
    corrupt.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(100))
    with pytest.raises(CriticLandscapeError, match="not a readable NetCDF"):
        open_file(corrupt, "actor_landscape")


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A real tiny cart-pole run (episode 2 recorded while training), the same run without it,
    and the record file of episode 2 replayed."""
    d = tmp_path_factory.mktemp("trained")
    over = {"episodes": 6, "max_steps": 200}
    settings = resolve_settings("cartpole", overrides={**over, "snapshot_episodes": [2]})
    plain_settings = resolve_settings("cartpole", overrides=over)
    plain = train(plain_settings, seed=0)
    return {
        "run": write_run(train(settings, seed=0), d / "run.nc"),
        "plain": write_run(plain, d / "plain.nc"),
        "records": write_records(record_episodes(plain_settings, 0, [2], plain), d / "records.nc"),
    }


def test_a_trained_run_gives_a_finite_landscape(trained):
    ds = actor_landscape_data_from_run_file(trained["run"], "pca", resolution=15)
    run = read_nc(trained["run"])
    assert np.all(np.isfinite(ds["loss"])) and np.all(np.isfinite(ds["path_loss"]))
    assert ds.attrs["reference_episode"] == run.attrs["final_episode"]
    assert ds.attrs["system"] == "cartpole" and ds.attrs["engine"] == "numpy"
    assert list(ds["state_dim"]) == ["theta", "theta_dot", "x", "x_dot"]
    final = run["record_episode"] == run.attrs["final_episode"]
    np.testing.assert_array_equal(ds["actor_input"], run["record_critic_input"][final, :4])
    # the grid's centre is the recorded final actor under the recorded final critic
    actor = MLPSpec(**json.loads(run.attrs["actor_spec"]))
    critic = MLPSpec(**json.loads(run.attrs["critic_spec"]))
    want = direct_loss(
        actor, critic, run["critic_weights"][-1], run["actor_weights"][-1], ds["actor_input"]
    )
    np.testing.assert_allclose(ds.attrs["loss_center"], want, rtol=1e-13)
    # a record file's episode gives the landscape of the run that recorded it while training
    replayed = actor_landscape_data_from_run_file(
        trained["plain"], "pca", 2, resolution=9, records=[trained["records"]]
    )
    direct = actor_landscape_data_from_run_file(trained["run"], "pca", 2, resolution=9)
    assert replayed["loss"].tobytes() == direct["loss"].tobytes()
    with pytest.raises(CriticLandscapeError, match="not recorded"):
        actor_landscape_data_from_run_file(trained["plain"], "pca", 2, resolution=9)


def test_cli_actor_landscape_then_indices(trained, tmp_path, capsys):
    out = tmp_path / "out" / "actor.nc"
    args = ["actor-landscape", "--run", str(trained["plain"]), "--out", str(out)]
    rc = main(
        [*args, "--projection", "random", "--episode", "2", "--records", str(trained["records"])]
        + ["--resolution", "7", "--seed", "3", "--margin", "0.5", "--u-c", "-0.1"]
    )
    assert rc == 0
    ds = open_file(out, "actor_landscape")
    assert ds.sizes["alpha"] == 7 and ds.attrs["reference_episode"] == 2
    assert ds.attrs["projection"] == "random" and ds.attrs["direction_seed"] == 3
    assert ds.attrs["u_c"] == -0.1 and ds.attrs["margin"] == 0.5
    capsys.readouterr()
    assert main(["indices", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["plane_log_kappa"] is not None and printed["sharpness"] is not None
    for extra, message in [
        (["--projection", "hessian"], "hessian projection is not available"),
        (["--projection", "pca", "--episode", "2"], "episode 2 was not recorded"),
        (["--projection", "pca", "--engine", "cuda"], "unknown actor landscape engine"),
    ]:
        bad = tmp_path / "bad" / "a.nc"
        command = ["actor-landscape", "--run", str(trained["plain"]), "--out", str(bad)]
        assert main([*command, *extra]) == 2
        assert message in capsys.readouterr().err
        assert not bad.parent.exists() or not any(bad.parent.iterdir())
