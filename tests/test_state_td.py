"""The state-TD map: per-sample gradients, the frozen residual, binning, shares, the file."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from helpers.runs import STEP_RUN, run_dataset, to_ncdata

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec, forward, load_vector, torch_module
from critic_landscape.cli.main import main
from critic_landscape.files.io import open_file, write_netcdf
from critic_landscape.files.ncfile import write_file
from critic_landscape.framework.state_td import (
    bin_edges,
    frozen_td,
    mlp_sample_gradients,
    state_td_data,
    state_td_data_from_run_file,
    torch_sample_gradients,
)
from critic_landscape.landscape import (
    TD_FORMS,
    critic_match_loss,
    landscape_data_from_run_file,
    mlp_weight_loss,
    reference_batch,
    run_reference_batch,
)

SPECS = [
    MLPSpec(5, 6, 1, bias=False, activation="bipolar"),
    MLPSpec(9, 10, 1, bias=True, activation="bipolar"),
    MLPSpec(4, 3, 1, bias=True, activation="tanh", output="tanh"),
]
MAPS = ("mean_abs_td_live", "update_share_live", "mean_abs_td_frozen", "update_share_frozen")


def autograd_rows(spec: MLPSpec, w: np.ndarray, x: np.ndarray) -> np.ndarray:
    """dJ/dw of each sample (N, P), one torch.autograd.grad call per sample."""
    net = load_vector(torch_module(spec, torch.float64), w)
    rows = []
    for xi in torch.as_tensor(x):
        J = net(xi[None]).sum()
        grads = torch.autograd.grad(J, list(net.parameters()))
        rows.append(torch.cat([g.reshape(-1) for g in grads]).numpy())
    return np.array(rows)


def batch_for(spec: MLPSpec, form: str, n: int = 30, seed: int = 0):
    rng = np.random.default_rng(seed)
    c = rng.normal(0, 0.7, spec.n_params)
    x = rng.normal(size=(n, spec.n_in))
    xp = rng.normal(size=(n, spec.n_in))
    r = rng.normal(0, 0.1, n)
    f = (rng.random(n) < 0.2).astype(np.int8)
    return c, reference_batch(spec, c, x, xp, r, f, 0.95, form)


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: f"{s.n_in}-{s.n_hidden}-{s.output}")
def test_closed_form_sample_gradients_match_torch_autograd(spec):
    rng = np.random.default_rng(1)
    w = rng.normal(0, 0.8, spec.n_params)
    x = rng.normal(size=(25, spec.n_in))
    J, G = mlp_sample_gradients(spec, w, x)
    np.testing.assert_allclose(J, forward(spec, w, x).reshape(-1), rtol=0, atol=1e-14)
    np.testing.assert_allclose(G, autograd_rows(spec, w, x), rtol=1e-10, atol=1e-12)
    # the torch.func path (any module critic) gives the same
    Jt, Gt = torch_sample_gradients(torch_module(spec, torch.float64), w, x)
    np.testing.assert_allclose(Jt, J, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Gt, G, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("form", TD_FORMS)
def test_frozen_update_is_the_norm_of_each_samples_loss_gradient(form):
    spec = SPECS[1]
    c, batch = batch_for(spec, form)
    e, update_sq = frozen_td(spec, c, batch)
    net = load_vector(torch_module(spec, torch.float64), c)
    expected_e, expected_sq = [], []
    for t in range(batch.n_samples):
        pred = sum(coef * net(torch.as_tensor(x[t : t + 1])).sum() for coef, x in batch.terms)
        err = pred - float(batch.target[t])
        grads = torch.autograd.grad(0.5 * err**2, list(net.parameters()))
        expected_e.append(float(err.detach()))
        expected_sq.append(float(sum((g**2).sum() for g in grads)))
    np.testing.assert_allclose(e, expected_e, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(update_sq, expected_sq, rtol=1e-10, atol=1e-14)
    # mean 1/2 e^2 is the critic match loss at the centre, the landscape's value there
    assert np.mean(0.5 * e**2) == pytest.approx(float(critic_match_loss(spec, c, batch)), rel=1e-13)
    # a module critic (torch path) gives the same residuals and update norms
    et, st = frozen_td(torch_module(spec, torch.float64), c, batch)
    np.testing.assert_allclose(et, e, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(st, update_sq, rtol=1e-10, atol=1e-16)


@pytest.fixture(scope="module")
def run():
    return run_dataset(model="cartpole", episodes=12, steps=80, extra_recorded=(3,), **STEP_RUN)


def center_of(run, episode: int) -> np.ndarray:
    return run["critic_weights"].values[episode - 1]


def spec_of(run) -> MLPSpec:
    return MLPSpec(**json.loads(run.attrs["critic_spec"]))


@pytest.mark.parametrize("form", TD_FORMS)
def test_frozen_residual_is_the_critic_match_loss_of_the_reference_episode(run, form):
    nc, spec = to_ncdata(run), spec_of(run)
    for ep in (6, 12):
        center = center_of(run, ep)
        out = state_td_data(nc, spec, center, form, ep)
        batch, t, dropped = run_reference_batch(nc, ep, spec, center, form)
        mine = out["step_episode"] == ep
        assert dropped == 0 and np.array_equal(out["step_t"][mine], t)
        loss = np.mean(0.5 * out["td_frozen"][mine] ** 2)
        assert loss == pytest.approx(float(critic_match_loss(spec, center, batch)), rel=1e-12)
        assert loss == pytest.approx(float(mlp_weight_loss(spec, center, batch)[0]), rel=1e-12)
        assert out.attrs["td_form"] == form and out.attrs["reference_episode"] == ep


def test_constant_td_error_gives_a_flat_live_map(run):
    flat = run.copy()
    flat["record_td_error"] = (("record",), np.full(run.sizes["record"], -0.7))
    flat["record_critic_update_sq"] = (("record",), np.full(run.sizes["record"], 2.0))
    out = state_td_data(to_ncdata(flat), spec_of(run), center_of(run, 12), "si2001", 12, bins=7)
    visited = out["visits"] > 0
    assert visited.sum() > 4  # a map, not one bin
    np.testing.assert_allclose(out["mean_abs_td_live"][visited], 0.7, rtol=1e-15)
    assert np.all(np.isnan(out["mean_abs_td_live"][~visited]))
    # equal updates: each bin's share is its share of the visits
    for p in range(out["visits"].shape[0]):
        share = out["visits"][p] / out["visits"][p].sum()
        np.testing.assert_allclose(out["update_share_live"][p], share, rtol=1e-13, atol=1e-16)


def test_visits_count_the_finite_steps_and_shares_sum_to_one(run):
    broken = run.copy()
    state = run["record_next_state"].values.copy()
    state[[4, 90, 91], 2] = np.nan  # steps whose new state is not finite: not binned
    td = run["record_td_error"].values.copy()
    td[[10, 11]] = np.nan  # visited, but no td: left out of the mean
    broken["record_next_state"] = (("record", "state_dim"), state)
    broken["record_td_error"] = (("record",), td)
    out = state_td_data(to_ncdata(broken), spec_of(run), center_of(run, 12), "si2001", 12)
    n_finite = run.sizes["record"] - 3
    assert out.attrs["n_steps"] == n_finite and out.attrs["steps_nonfinite_state"] == 3
    assert out.attrs["steps_nonfinite_td_live"] == 2
    finite = np.all(np.isfinite(state), axis=1)
    order = np.lexsort((run["record_t"].values, run["record_episode"].values))
    kept = order[finite[order]]
    for p, (i, j) in enumerate([(0, 1), (2, 3)]):
        assert out["visits"][p].sum() == n_finite
        for name in ("update_share_live", "update_share_frozen"):
            assert out[name][p].sum() == pytest.approx(1.0, rel=1e-13)
            assert np.all(out[name][p][out["visits"][p] == 0] == 0)
        xs, ys = state[kept, i], state[kept, j]
        expected, _, _ = np.histogram2d(xs, ys, bins=[out["x_edge"][p], out["y_edge"][p]])
        assert np.array_equal(out["visits"][p], expected.astype(int))
        assert out["x_edge"][p][0] == xs.min() and out["x_edge"][p][-1] == xs.max()
        # one bin's mean |td| by hand (the two NaN td steps left out)
        live = np.abs(td[kept])
        ix = np.clip(np.searchsorted(out["x_edge"][p], xs, side="right") - 1, 0, 24)
        iy = np.clip(np.searchsorted(out["y_edge"][p], ys, side="right") - 1, 0, 24)
        busiest = np.unravel_index(np.argmax(out["visits"][p]), (25, 25))
        inside = (ix == busiest[0]) & (iy == busiest[1]) & np.isfinite(live)
        assert out["mean_abs_td_live"][p][busiest] == pytest.approx(live[inside].mean(), rel=1e-13)


def test_pairs_names_and_units():
    cart = state_td_data(*_args(run_dataset("cartpole", episodes=6, steps=40, **STEP_RUN)))
    assert list(cart["pair"]) == ["theta,theta_dot", "x,x_dot"]
    assert list(cart["x_units"]) == ["rad", "m"] and list(cart["y_units"]) == ["rad s-1", "m s-1"]
    assert cart.variables["x_edge"].attrs["units"] == "mixed (see x_units)"
    assert json.loads(cart.variables["x_edge"].attrs["component_units"]) == ["rad", "m"]
    space = state_td_data(*_args(run_dataset("spacecraft", episodes=6, steps=40, **STEP_RUN)))
    assert list(space["x_name"]) == ["theta1", "theta2", "theta3"]
    assert list(space["y_name"]) == ["omega1", "omega2", "omega3"]
    assert space.variables["x_edge"].attrs["units"] == "rad"
    assert space.variables["y_edge"].attrs["units"] == "rad s-1"
    assert space["visits"].shape == (3, 25, 25)
    chosen = state_td_data(
        *_args(run_dataset("cartpole", episodes=6, steps=40, **STEP_RUN)), pairs=[("theta", 2)]
    )
    assert list(chosen["pair"]) == ["theta,x"] and list(chosen["y_index"]) == [2]
    # another model: state i with state i + n/2, names and units from the run where it has them
    other = run_dataset("cartpole", episodes=6, steps=40, **STEP_RUN)
    other.attrs["model"] = "rover"
    nc = to_ncdata(other)
    plain = state_td_data(*_args(other, nc))
    assert list(plain["pair"]) == ["x1,x3", "x2,x4"] and list(plain["x_units"]) == ["1", "1"]
    nc.add("state_dim", ("state_dim",), np.array(["p", "q", "v", "w"]), coord=True)
    nc.variables["record_next_state"].attrs["component_units"] = '["m", "rad", "m s-1", "rad s-1"]'
    named = state_td_data(*_args(other, nc))
    assert list(named["pair"]) == ["p,v", "q,w"] and list(named["y_units"]) == ["m s-1", "rad s-1"]
    for pairs, message in (
        ([("theta", "theta")], "two different"),
        ([("psi", 0)], "unknown state 'psi'"),
        ([(0, 9)], "index 0..3"),
    ):
        with pytest.raises(CriticLandscapeError, match=message):
            state_td_data(
                *_args(run_dataset("cartpole", episodes=6, steps=40, **STEP_RUN)), pairs=pairs
            )


def _args(ds, nc=None):
    """(run, critic, centre, td_form, reference episode) of a synthetic run's final episode."""
    final = int(ds.attrs["final_episode"])
    return (nc or to_ncdata(ds), spec_of(ds), center_of(ds, final), "si2001", final)


def test_bad_bins_episode_and_missing_variables_refused_by_name(run, tmp_path):
    args = _args(run)
    for bins in (1, 0, 2.5, True, "25", None):
        with pytest.raises(CriticLandscapeError, match="bins must be an integer >= 2"):
            state_td_data(*args, bins=bins)
        # checked before the run file is read
        with pytest.raises(CriticLandscapeError, match="bins must be an integer >= 2"):
            state_td_data_from_run_file(tmp_path / "absent.nc", bins=bins)
    with pytest.raises(CriticLandscapeError, match="episode 99 is not in the run"):
        state_td_data(*args[:4], 99)
    with pytest.raises(CriticLandscapeError, match="unknown td_form 'td0'"):
        state_td_data(*args[:3], "td0", 12)
    path = write_netcdf(run, tmp_path / "run.nc", kind="run", title="run")
    with pytest.raises(CriticLandscapeError, match="episode 99 is not in the run"):
        state_td_data_from_run_file(path, episode=99)
    with pytest.raises(
        CriticLandscapeError,
        match=r"episode 4 was not recorded \(recorded episodes: \[3, 6, 12\]\)",
    ):
        state_td_data_from_run_file(path, episode=4)
    with pytest.raises(CriticLandscapeError, match="record_critic_update_sq"):
        state_td_data(to_ncdata(run.drop_vars("record_critic_update_sq")), *args[1:])
    old = write_netcdf(
        run.drop_vars("record_td_error"), tmp_path / "old.nc", kind="run", title="run"
    )
    with pytest.raises(CriticLandscapeError, match=r"old\.nc lacks .*record_td_error"):
        state_td_data_from_run_file(old)


def test_from_run_file_matches_the_landscape_of_the_same_episode(tmp_path):
    ds = run_dataset("spacecraft", episodes=10, steps=60, critic_update="td0", **STEP_RUN)
    path = write_netcdf(ds, tmp_path / "run.nc", kind="run", title="run")
    for episode in ("final", "mid"):
        out = state_td_data_from_run_file(path, episode=episode, bins=9)
        land = landscape_data_from_run_file(path, "random", episode=episode, resolution=3)
        ep = land.attrs["reference_episode"]
        assert out.attrs["reference_episode"] == ep
        assert out.attrs["td_form"] == land.attrs["td_form"] == "semi_gradient"
        assert out.attrs["td_form_requested"] == "auto" and out.attrs["critic_update"] == "td0"
        frozen = out["td_frozen"][out["step_episode"] == ep]
        assert np.mean(0.5 * frozen**2) == pytest.approx(land.attrs["loss_center"], rel=1e-12)
        assert out["visits"].shape == (3, 9, 9)


def test_deterministic_file_round_trip_kind_and_corrupt_files(run, tmp_path):
    a = state_td_data(*_args(run), bins=11)
    b = state_td_data(*_args(run), bins=11)
    for name in a.variables:
        assert a[name].tobytes() == b[name].tobytes(), name
    back = open_file(write_file(a, tmp_path / "s" / "state_td.nc", "state_td"), "state_td")
    assert back.attrs["critic_landscape_kind"] == "state_td"
    assert back["visits"].dims == ("pair", "x_bin", "y_bin")
    assert back["x_edge"].dims == ("pair", "x_bin_edge")
    for name in (*MAPS, "visits", "x_edge", "y_edge", "td_frozen"):
        np.testing.assert_array_equal(back[name].values, a[name])
    assert list(back["x_units"].values) == ["rad", "m"]
    write_netcdf(run, tmp_path / "run.nc", kind="run", title="run")
    with pytest.raises(CriticLandscapeError, match="not a critic-landscape state_td file"):
        open_file(tmp_path / "run.nc", "state_td")
    (tmp_path / "junk.nc").write_bytes(b"\x89HDF garbage")
    with pytest.raises(CriticLandscapeError, match=r"junk\.nc is not a readable NetCDF file"):
        open_file(tmp_path / "junk.nc", "state_td")


def test_bin_edges_of_a_point_like_range():
    edges = bin_edges(np.array([0.3, 0.3, np.nan]), 4)
    np.testing.assert_allclose(edges, [-0.2, 0.05, 0.3, 0.55, 0.8])
    with pytest.raises(CriticLandscapeError, match="no finite values"):
        bin_edges(np.array([np.nan]), 4)


def test_cli_state_td_writes_the_map_and_refusals_leave_nothing(run, tmp_path, capsys):
    path = write_netcdf(run, tmp_path / "run.nc", kind="run", title="run")
    out = tmp_path / "maps" / "state_td.nc"
    rc = main(
        ["state-td", "--run", str(path), "--episode", "mid", "--bins", "9", "--out", str(out)]
    )
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["pairs"] == ["theta,theta_dot", "x,x_dot"] and summary["td_form"] == "si2001"
    ds = open_file(out, "state_td")
    assert ds.attrs["reference_episode"] == 6 and ds.attrs["bins"] == 9
    assert ds.attrs["reference_episode_label"] == "mid"
    bad = tmp_path / "bad.nc"
    assert main(["state-td", "--run", str(path), "--bins", "1", "--out", str(bad)]) == 2
    assert "bins must be an integer >= 2" in capsys.readouterr().err
    assert main(["state-td", "--run", str(path), "--episode", "99", "--out", str(bad)]) == 2
    assert "episode 99" in capsys.readouterr().err
    assert not bad.exists()
