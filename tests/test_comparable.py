"""Comparable landscapes: the probe batch, the matched batch, the shared scale, the uncertainty
(docs/landscape.md, "Comparable landscapes")."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from helpers.runs import run_dataset

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec, forward
from critic_landscape.analysis.job_json import indices_json
from critic_landscape.comparable.landscapes import (
    UNDEFINED_KIND,
    comparable_landscape_data,
    write_comparable,
)
from critic_landscape.comparable.probe import probe_data
from critic_landscape.comparable.probe_file import probe_reference_batch, read_probe
from critic_landscape.comparable.uncertainty import surface_indices
from critic_landscape.envs.systems import (
    cartpole_failed,
    cartpole_params,
    cartpole_step,
    network_input_scale,
    spacecraft_params,
    spacecraft_reward,
    spacecraft_step,
)
from critic_landscape.files.contracts import spec_from_attrs
from critic_landscape.files.io import open_file, write_netcdf
from critic_landscape.files.ncfile import NcData, file_kind, read_nc, write_file
from critic_landscape.files.probe_ref import PROBE_BATCH, PROBE_FILE_ATTR, file_sha256
from critic_landscape.indices.compute import INTERVAL_INDICES, compute_indices
from critic_landscape.landscape.dataset import batch_from_landscape, plane_from_landscape
from critic_landscape.landscape.grid import symmetric_axis
from critic_landscape.landscape.loss import grid_loss, plane_hessian, plane_loss, reference_batch
from critic_landscape.landscape.mlp_numpy import mlp_center_gradient, mlp_weight_loss
from critic_landscape.settings.adhdp import resolve_settings
from critic_landscape.settings.probe import probe_settings

SMALL_PROBE = {"rollouts": 6, "steps": 40}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A cart-pole probe and synthetic cart-pole runs: a and b with identical critic weights
    (every episode) but reference episodes of 200 and 37 steps, c another run."""
    tmp = tmp_path_factory.mktemp("comparable")
    settings = resolve_settings("cartpole", None)
    probe = write_file(probe_data(settings, SMALL_PROBE, "cartpole"), tmp / "probe.nc", "probe")
    a = run_dataset("cartpole", episodes=12, steps=200, seed=1)
    b = run_dataset("cartpole", episodes=12, steps=37, seed=2)
    b["critic_weights"] = a["critic_weights"]
    c = run_dataset("cartpole", episodes=12, steps=80, seed=3, critic_update="residual")
    paths = {}
    for name, ds in (("a", a), ("b", b), ("c", c)):
        paths[name] = write_netcdf(ds, tmp / f"run_{name}.nc", kind="run", title="run")
    return {"tmp": tmp, "probe": probe, **paths}


def landscape(run, probe, **kw):
    args = {"projection": "pca", "batch": "probe", "probe": probe, "resolution": 11}
    return comparable_landscape_data(run, **{**args, **kw})


# --- the probe file ----------------------------------------------------------------------------


def test_the_probe_is_the_same_bytes_every_time(tmp_path):
    settings = resolve_settings("cartpole", None)
    one = write_file(probe_data(settings, SMALL_PROBE, "cartpole"), tmp_path / "1.nc", "probe")
    two = write_file(probe_data(settings, SMALL_PROBE, "cartpole"), tmp_path / "2.nc", "probe")
    assert one.read_bytes() == two.read_bytes()
    other = write_file(
        probe_data(settings, {**SMALL_PROBE, "seed": 1}, "cartpole"), tmp_path / "3.nc", "probe"
    )
    assert other.read_bytes() != one.read_bytes()


@pytest.mark.parametrize("system", ["cartpole", "spacecraft"])
def test_probe_samples_are_the_trainers_transitions(system):
    """Each sample is one transition as the trainer records it: x_c(t) = [x(t)/scale, u(t)],
    the prev input [x(t-1)/scale, u(t-1)], x(t) the dynamics' step of x(t-1) under u(t-1), r(t)
    and the failure flag of x(t); consecutive samples chain (input t = prev input t+1)."""
    settings = resolve_settings(system, None)
    probe = probe_settings(settings["model"], {"rollouts": 4, "steps": 60, "stride": 1})
    ds = probe_data(settings, probe, system)
    scale = network_input_scale(settings)
    sd = scale.size
    x, xp = ds["probe_critic_input"], ds["probe_prev_critic_input"]
    state, action = ds["probe_state"], ds["probe_action"]
    np.testing.assert_array_equal(x, np.hstack([state / scale, action]))
    rollout = ds["probe_rollout"]
    same = rollout[1:] == rollout[:-1]
    np.testing.assert_array_equal(x[:-1][same], xp[1:][same])
    np.testing.assert_array_equal(ds["probe_t"][1:][same], ds["probe_t"][:-1][same] + 1)
    p = cartpole_params(settings) if system == "cartpole" else spacecraft_params(settings)
    for i in range(x.shape[0]):
        s_prev, u_prev = xp[i, :sd] * scale, xp[i, sd:]
        if system == "cartpole":
            s_new = cartpole_step(s_prev, float(u_prev[0]), p)
            assert ds["probe_failed"][i] == int(cartpole_failed(s_new, p))
            assert ds["probe_reward"][i] == (-1.0 if ds["probe_failed"][i] else 0.0)
        else:
            s_new = spacecraft_step(s_prev, settings["torque_scale"] * u_prev, p)
            assert ds["probe_reward"][i] == pytest.approx(
                spacecraft_reward(s_new, settings["torque_scale"] * u_prev, p), rel=1e-12
            )
        np.testing.assert_allclose(state[i], s_new, rtol=1e-12, atol=1e-12)
    # a failure ends its rollout, and every rollout ends by failure or after `steps`
    ends = np.r_[~same, True]
    assert np.all(ds["probe_failed"][~ends] == 0)
    assert np.all(ds["probe_failed"][ends] | (ds["probe_t"][ends] == probe["steps"] - 1))


def test_cartpole_probe_has_failures_and_spacecraft_probe_reaches_the_limits():
    cp = probe_data(resolve_settings("cartpole", None), {}, "cartpole")
    assert cp["probe_failed"].sum() == 100  # every random bang-bang rollout falls
    sc = probe_data(resolve_settings("spacecraft", None), {}, "spacecraft")
    # the low-gain rollouts' offsets drive the attitude past its limits, the PD-held ones not
    assert 0 < sc["probe_failed"].sum() < 24


def test_probe_settings_refuse_bad_values_by_name():
    for bad, name in (
        ({"rollouts": 0}, "rollouts"),
        ({"steps": 1.5}, "steps"),
        ({"spread": 0.0}, "spread"),
        ({"spread": 2.0}, "spread"),
        ({"seed": -1}, "seed"),
        ({"stride": 0}, "stride"),
        ({"noise": 0.5}, "noise"),  # the cart-pole's actions are random already
        ({"colour": 1}, "colour"),
    ):
        with pytest.raises(CriticLandscapeError, match=name):
            probe_settings("cartpole", bad)


def test_read_probe_names_foreign_and_corrupt_files(files, tmp_path):
    with pytest.raises(CriticLandscapeError, match="not a probe file"):
        read_probe(files["a"])
    garbage = tmp_path / "garbage.nc"
    garbage.write_bytes(b"not netcdf at all")
    with pytest.raises(CriticLandscapeError, match="not a readable NetCDF"):
        read_probe(garbage)
    ds = read_probe(files["probe"])
    assert len(ds.attrs["sha256"]) == 64


# --- known answers -----------------------------------------------------------------------------


@pytest.mark.parametrize("projection", ["pca", "random"])
@pytest.mark.parametrize("scale", ["path", "shared"])
def test_identical_centres_give_identical_probe_landscapes_whatever_the_episode(
    files, projection, scale
):
    """Runs a and b share every critic weight but not their reference episodes (200 and 37
    steps): their probe landscapes and indices agree bit for bit."""
    la = landscape(files["a"], files["probe"], projection=projection, scale=scale, uncertainty={})
    lb = landscape(files["b"], files["probe"], projection=projection, scale=scale, uncertainty={})
    assert set(la.variables) == set(lb.variables)
    for name in la.variables:
        np.testing.assert_array_equal(la[name], lb[name], err_msg=name)
    differ = {k for k in la.attrs if la.attrs[k] != lb.attrs.get(k)}
    assert differ <= {"run_file", "seed"}
    ra = indices_json(
        write_comparable(la, files["tmp"] / "la.nc"),
        None,
        None,
        None,
        "cartpole",
        0,
        projection,
        "final",
    )
    rb = indices_json(
        write_comparable(lb, files["tmp"] / "lb.nc"),
        None,
        None,
        None,
        "cartpole",
        0,
        projection,
        "final",
    )
    ra.pop("file"), rb.pop("file")
    assert json.dumps(ra, sort_keys=True) == json.dumps(rb, sort_keys=True)
    assert ra["sharpness_bootstrap_interval"] is not None


def test_probe_inputs_are_the_same_bytes_in_every_landscape(files):
    probe = read_nc(files["probe"])
    for run in ("a", "c"):
        for episode in ("final", "mid", 3):
            data = landscape(files[run], files["probe"], episode=episode)
            for ours, theirs in (
                ("reference_input", "probe_critic_input"),
                ("reference_prev_input", "probe_prev_critic_input"),
                ("reference_reward", "probe_reward"),
                ("reference_failed", "probe_failed"),
            ):
                assert data[ours].tobytes() == probe[theirs].tobytes(), (run, episode, ours)
            assert data.attrs["probe_sha256"] == read_probe(files["probe"]).attrs["sha256"]


def test_the_reward_implied_by_every_landscapes_targets_is_the_probes(files):
    """si2001 (run a): J_centre(x_{t-1}) - target_t = r_t; residual (run c, td_form residual):
    target_t = -r_t; both for the same probe, whatever the run."""
    probe = read_nc(files["probe"])
    spec = MLPSpec(5, 6, 1, bias=False, activation="bipolar")
    for run, td_form in (("a", "auto"), ("c", "residual"), ("c", "si2001")):
        data = landscape(files[run], files["probe"], td_form=td_form, episode="mid")
        target, prev = data["reference_target"], data["reference_prev_input"]
        if data.attrs["td_form"] == "residual":
            implied = -target
        else:
            implied = forward(spec, data["center"], prev).reshape(-1) - target
        np.testing.assert_allclose(implied, probe["probe_reward"], rtol=0, atol=1e-12)


# --- refused by name, before any work ---------------------------------------------------------


def test_a_probe_of_another_system_or_model_or_width_is_refused(files, tmp_path):
    sc = probe_data(resolve_settings("spacecraft", None), {"rollouts": 2, "steps": 5}, "spacecraft")
    other_system = write_file(sc, tmp_path / "sc.nc", "probe")
    with pytest.raises(CriticLandscapeError, match="of system 'spacecraft'"):
        landscape(files["a"], other_system)
    cp = probe_data(resolve_settings("cartpole", None), {"rollouts": 2, "steps": 5}, "cartpole")
    cp.attrs["model"] = "spacecraft"
    with pytest.raises(CriticLandscapeError, match="of model 'spacecraft'"):
        landscape(files["a"], write_file(cp, tmp_path / "model.nc", "probe"))
    # right system and model, but inputs of another width (the spacecraft's 9)
    sc.attrs.update(system="cartpole", model="cartpole")
    with pytest.raises(CriticLandscapeError, match="width 9, the critic takes 5"):
        landscape(files["a"], write_file(sc, tmp_path / "width.nc", "probe"))
    with pytest.raises(CriticLandscapeError, match="not a probe file"):
        landscape(files["a"], files["b"])


@pytest.mark.parametrize("k", [1, 0, -3, True, 2.5, None])
def test_matched_steps_below_two_are_refused_before_reading_anything(k, tmp_path):
    with pytest.raises(CriticLandscapeError, match="matched_steps"):
        comparable_landscape_data(tmp_path / "missing.nc", "pca", batch="matched", matched_steps=k)


def test_the_cli_refuses_k_below_two_and_writes_nothing(files, tmp_path):
    out = tmp_path / "l.nc"
    proc = subprocess.run(
        [sys.executable, "-m", "critic_landscape.cli.main", "landscape", "--run", str(files["a"]),
         "--projection", "pca", "--matched-steps", "1", "--out", str(out)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode != 0 and "matched_steps (k) must be an integer >= 2" in proc.stderr
    assert not out.exists()


# --- matched batch, undefined landscapes, shared scale ---------------------------------------


def test_the_matched_batch_is_the_last_k_steps_never_padded(files, tmp_path):
    data = comparable_landscape_data(
        files["a"], "pca", batch="matched", matched_steps=9, resolution=11
    )
    run = read_nc(files["a"])
    rec = run["record_episode"] == 12
    np.testing.assert_array_equal(data["reference_input"], run["record_critic_input"][rec][-9:])
    np.testing.assert_array_equal(data["reference_t"], np.arange(191, 200))
    assert data.attrs["n_samples"] == 9 and data.attrs["matched_steps"] == 9
    # run b's final episode has 37 steps: k = 40 is undefined, with the reason, no surface
    short = comparable_landscape_data(files["b"], "pca", batch="matched", matched_steps=40)
    assert "fewer than matched_steps = 40" in short.attrs["undefined_reason"]
    path = write_comparable(short, tmp_path / "short.nc")
    assert file_kind(path) == UNDEFINED_KIND
    record = indices_json(path, None, None, None, "cartpole", 2, "pca", "final")
    assert record["defined"] is False and record["sharpness"] is None
    assert "fewer than matched_steps" in record["undefined_reason"]
    assert record["batch"] == "matched" and record["matched_steps"] == 40


def test_an_episode_beyond_the_run_gives_an_undefined_probe_landscape(files):
    data = landscape(files["a"], files["probe"], episode=50)
    assert data.attrs["undefined_reason"] == "episode 50 is beyond the run (episodes 1..12)"
    assert not data.variables


def test_the_shared_scale_is_a_fraction_of_the_centres_norm(files):
    data = landscape(
        files["a"], files["probe"], projection="random", scale="shared", shared_extent=0.3
    )
    h = 0.3 * np.linalg.norm(data["center"])
    assert data.attrs["half_extent_alpha"] == data.attrs["half_extent_beta"] == pytest.approx(h)
    assert data["alpha"][-1] == pytest.approx(h)
    record = compute_indices(data)
    assert record["epsilon"] == pytest.approx(0.1 * h)


def test_covariates_are_carried_into_the_record(files, tmp_path):
    data = landscape(files["a"], files["probe"], uncertainty={"planes": 3, "resamples": 10})
    batch = reference_batch(
        MLPSpec(5, 6), data["center"], data["reference_input"], data["reference_prev_input"],
        data["reference_reward"], data["reference_failed"], 0.95, "si2001",
    )  # fmt: skip
    g = np.linalg.norm(mlp_center_gradient(MLPSpec(5, 6), data["center"], batch))
    record = indices_json(
        write_comparable(data, tmp_path / "l.nc"), None, None, None, "cartpole", 1, "pca", "final"
    )
    assert record["center_gradient_norm"] == pytest.approx(g, rel=1e-12)
    assert record["batch"] == "probe" and record["scale"] == "path"
    assert record["n_samples"] == data.attrs["n_samples"] and record["defined"] is True
    assert record["uncertainty_planes"] == 3 and record["uncertainty_resamples"] == 10
    for index in INTERVAL_INDICES:
        assert f"{index}_plane_interval" in record and f"{index}_bootstrap_interval" in record
        assert f"{index}_coarse" in record


# --- numerics ---------------------------------------------------------------------------------


@pytest.mark.parametrize("bias", [False, True])
@pytest.mark.parametrize("td_form", ["si2001", "semi_gradient", "residual"])
def test_center_gradient_matches_finite_differences(bias, td_form):
    rng = np.random.default_rng(4)
    spec = MLPSpec(5, 6, bias=bias)
    w = rng.standard_normal(spec.n_params)
    x, xp = rng.standard_normal((30, 5)), rng.standard_normal((30, 5))
    batch = reference_batch(spec, w, x, xp, rng.standard_normal(30), np.zeros(30), 0.95, td_form)
    h, eye = 1e-6, np.eye(spec.n_params)
    numeric = [
        (mlp_weight_loss(spec, (w + h * e)[None], batch)[0] - mlp_weight_loss(spec, (w - h * e)[None], batch)[0]) / (2 * h)
        for e in eye
    ]  # fmt: skip
    np.testing.assert_allclose(mlp_center_gradient(spec, w, batch), numeric, atol=1e-8)


def test_vectorized_indices_equal_compute_indices():
    rng = np.random.default_rng(0)
    a, b = symmetric_axis(0.7, 15), symmetric_axis(0.5, 15)
    aa, bb = np.meshgrid(a, b, indexing="ij")
    losses = np.array(
        [
            (1 + rng.random()) * aa**2 + rng.random() * bb**2
            + 0.3 * np.sin(5 * aa + 3 * rng.random()) * np.cos(4 * bb)
            for _ in range(30)
        ]
    )  # fmt: skip
    hessians = rng.standard_normal((30, 2, 2))
    values = surface_indices(a, b, losses, hessians, {})
    for k in range(30):
        surface = NcData()
        surface.add("alpha", ("alpha",), a, coord=True)
        surface.add("beta", ("beta",), b, coord=True)
        surface.add("loss", ("alpha", "beta"), losses[k])
        surface.add("plane_hessian", ("axis", "axis_j"), hessians[k])
        expected = compute_indices(surface)
        for name in INTERVAL_INDICES:
            want = expected[name]
            want = want if np.isfinite(want) else np.nan
            np.testing.assert_allclose(values[name][k], want, rtol=1e-12, err_msg=name)


def test_the_cli_makes_a_probe_and_landscapes_on_it(files, tmp_path):
    def cli(*args):
        proc = subprocess.run(
            [sys.executable, "-m", "critic_landscape.cli.main", *map(str, args)],
            capture_output=True, text=True,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        return proc.stdout

    probe = tmp_path / "probe.nc"
    summary = json.loads(
        cli("probe", "--system", "cartpole", "--out", probe, "--rollouts", 6, "--steps", 40)
    )
    assert summary["n_samples"] == read_nc(probe).attrs["n_samples"]
    assert probe.read_bytes() == files["probe"].read_bytes()  # the same settings, the same bytes
    out = tmp_path / "l.nc"
    cli("landscape", "--run", files["a"], "--projection", "random", "--probe", probe,
        "--scale", "shared", "--resolution", 11, "--out", out)  # fmt: skip
    data = read_nc(out, kind="landscape")
    assert data.attrs["batch"] == "probe" and data.attrs["scale"] == "shared"
    undefined = tmp_path / "u.nc"
    line = cli("landscape", "--run", files["b"], "--projection", "pca", "--matched-steps", 40,
               "--out", undefined)  # fmt: skip
    assert "undefined_reason" in json.loads(line) and file_kind(undefined) == UNDEFINED_KIND
    actor = tmp_path / "a.nc"
    cli("actor-landscape", "--run", files["a"], "--projection", "pca", "--episode", 3,
        "--probe", probe, "--resolution", 11, "--out", actor)  # fmt: skip
    a = read_nc(actor)
    np.testing.assert_array_equal(a["actor_input"], read_nc(probe)["probe_critic_input"][:, :4])
    assert a.attrs["batch"] == "probe"


def test_own_landscape_records_carry_the_covariates_too(files, tmp_path):
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.landscape.run_landscape import landscape_data_from_run_file

    data = landscape_data_from_run_file(files["a"], "pca", resolution=11)
    path = write_file(data, tmp_path / "own.nc", "landscape")
    record = indices_json(path, None, None, None, "cartpole", 1, "pca", "final")
    assert record["batch"] == "own" and record["scale"] == "path" and record["defined"]
    assert record["n_samples"] == 200 and record["center_gradient_norm"] > 0
    assert record["probe_sha256"] is None and "sharpness_plane_interval" not in record


def test_non_finite_centre_weights_give_an_undefined_landscape(files, tmp_path):
    ds = run_dataset("cartpole", episodes=12, steps=50, seed=5)
    w = ds["critic_weights"].values.copy()
    w[4, 0] = np.nan
    ds["critic_weights"] = (("episode", "critic_param"), w)
    run = write_netcdf(ds, tmp_path / "diverged.nc", kind="run", title="run")
    data = landscape(run, files["probe"], episode=5)
    assert "not finite" in data.attrs["undefined_reason"]


# --- the probe by reference -------------------------------------------------------------------


@pytest.fixture
def results_tree(files, tmp_path):
    """A results/ tree as the workflow lays it out: results/probes/cartpole.nc and a probe
    landscape of run a at results/landscapes_probe/cartpole/seed1/pca/final.nc (with its
    uncertainty), and the landscape as computed (NcData)."""
    root = tmp_path / "results"
    probe = root / "probes" / "cartpole.nc"
    probe.parent.mkdir(parents=True)
    shutil.copy(files["probe"], probe)
    data = landscape(files["a"], probe, uncertainty={"planes": 2, "resamples": 5})
    path = write_comparable(
        data, root / "landscapes_probe" / "cartpole" / "seed1" / "pca" / "final.nc"
    )
    return {"root": root, "probe": probe, "landscape": path, "data": data}


def test_a_probe_landscape_stores_the_probes_path_and_hash_not_its_batch(results_tree):
    import netCDF4

    path, probe = results_tree["landscape"], results_tree["probe"]
    with netCDF4.Dataset(path) as nc:
        stored = set(nc.variables)
        assert nc.getncattr(PROBE_FILE_ATTR) == "probes/cartpole.nc"
        assert nc.getncattr("probe_sha256") == file_sha256(probe)
    assert not stored & set(PROBE_BATCH) and "reference_target" in stored
    # both readers give the landscape as the job computed it, batch included
    data, back = results_tree["data"], read_nc(path, kind="landscape")
    assert set(back.variables) == set(data.variables) and set(back.coords) == set(data.coords)
    for name in PROBE_BATCH:
        theirs = data.variables[name]
        ours = back.variables[name]
        assert ours.dims == theirs.dims and ours.attrs == theirs.attrs, name
        assert ours.values.dtype == theirs.values.dtype, name
        np.testing.assert_array_equal(ours.values, theirs.values, err_msg=name)
    inline = write_file(data, results_tree["root"] / "inline.nc", "landscape")
    a, b = open_file(path, "landscape"), open_file(inline, "landscape")
    assert a.attrs.pop(PROBE_FILE_ATTR) == "probes/cartpole.nc"
    b.attrs.pop(PROBE_FILE_ATTR)
    xr.testing.assert_identical(a, b)
    # a reader of other variables does not need the probe (the indices job reads the surface)
    assert "reference_input" not in read_nc(path, variables=["loss"]).variables


def test_a_landscape_is_recomputed_from_its_file_and_its_probe(results_tree, files):
    """Every value of a probe landscape from the file and its probe: the targets (the run's
    centre critic in its TD form), the loss grid, the path's losses, the plane Hessian."""
    ds = read_nc(results_tree["landscape"], kind="landscape")
    spec = spec_from_attrs(ds.attrs)
    plane, batch = plane_from_landscape(ds), batch_from_landscape(ds)
    probe = read_probe(results_tree["probe"])
    again = probe_reference_batch(probe, spec, ds["center"], ds.attrs["td_form"], ds.attrs["gamma"])
    np.testing.assert_allclose(again.target, ds["reference_target"], rtol=0, atol=1e-14)
    np.testing.assert_allclose(
        grid_loss(spec, plane, ds["alpha"], ds["beta"], batch, "numpy"), ds["loss"], rtol=1e-12
    )
    np.testing.assert_allclose(
        plane_loss(spec, plane, ds["path_alpha"], ds["path_beta"], batch, "numpy"),
        ds["path_loss_on_plane"],
        rtol=1e-12,
    )
    np.testing.assert_allclose(plane_hessian(spec, plane, batch), ds["plane_hessian"], rtol=1e-10)


def test_a_changed_byte_of_the_probe_is_refused_by_name(results_tree):
    path, probe = results_tree["landscape"], results_tree["probe"]
    expected = file_sha256(probe)
    raw = bytearray(probe.read_bytes())
    raw[len(raw) // 2] ^= 0x01
    probe.write_bytes(bytes(raw))
    actual = file_sha256(probe)
    for read in (lambda: read_nc(path, kind="landscape"), lambda: open_file(path, "landscape")):
        with pytest.raises(CriticLandscapeError) as err:
            read()
        message = str(err.value)
        assert str(path) in message and str(probe) in message, message
        assert expected in message and actual in message and "changed" in message
    # the indices step reads the surface only: it does not need the probe, and still runs
    assert indices_json(path, None, None, None, "cartpole", 1, "pca", "final")["defined"]


def test_a_missing_probe_is_refused_by_name(results_tree):
    path = results_tree["landscape"]
    results_tree["probe"].unlink()
    with pytest.raises(CriticLandscapeError, match="probe file is missing") as err:
        read_nc(path)
    assert str(path) in str(err.value) and "'probes/cartpole.nc'" in str(err.value)
    assert results_tree["data"].attrs["probe_sha256"] in str(err.value)


def test_a_results_tree_moved_whole_keeps_its_probe(results_tree, tmp_path):
    moved = shutil.copytree(results_tree["root"], tmp_path / "elsewhere" / "results")
    shutil.rmtree(results_tree["root"])
    back = read_nc(moved / "landscapes_probe" / "cartpole" / "seed1" / "pca" / "final.nc")
    np.testing.assert_array_equal(back["reference_input"], results_tree["data"]["reference_input"])


def test_an_undefined_probe_landscape_names_its_probe_relative_to_the_root(results_tree, files):
    data = landscape(files["a"], results_tree["probe"], episode=50)
    path = write_comparable(data, results_tree["root"] / "landscapes_probe" / "u" / "50.nc")
    assert read_nc(path).attrs[PROBE_FILE_ATTR] == "probes/cartpole.nc"


def test_a_landscape_whose_batch_is_not_the_probes_is_not_written_by_reference(results_tree):
    data = results_tree["data"]
    bad = NcData(dict(data.variables), list(data.coords), dict(data.attrs))
    bad.add(
        "reference_reward",
        ("sample",),
        data["reference_reward"] + 1.0,
        data.variables["reference_reward"].attrs,
    )
    out = results_tree["root"] / "landscapes_probe" / "bad.nc"
    with pytest.raises(CriticLandscapeError, match="'reference_reward' is not the probe's"):
        write_comparable(bad, out)
    assert not out.exists()


def test_a_landscape_written_with_its_batch_inline_is_read_as_it_is(results_tree):
    """write_file (not write_comparable) keeps the batch: the file needs no probe."""
    inline = write_file(results_tree["data"], results_tree["root"] / "inline.nc", "landscape")
    results_tree["probe"].unlink()
    back = read_nc(inline, kind="landscape")
    np.testing.assert_array_equal(back["reference_input"], results_tree["data"]["reference_input"])
    assert "reference_input" in open_file(inline, "landscape")
