"""The time-Bellman-weights trajectory: times, TD statistics and actor-plane coordinates.

Runs are synthetic (tests/helpers/runs.py, step_records="random") with the per-step record variables made the
way the trainer defines them: actor weights after each step, the signed TD error e with
1/2 e^2 = critic_loss of that step, and the squared norm of the step's critic update.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr
from helpers.runs import STEP_RUN, run_dataset, to_ncdata

from critic_landscape import CriticLandscapeError
from critic_landscape.files.io import open_file, write_netcdf
from critic_landscape.files.ncfile import NcData, write_file
from critic_landscape.framework.tbw_trajectory import read_run_steps, trajectory_data
from critic_landscape.landscape import pca_plane, project, random_plane

STEP_RECORDS = ("record_actor_weights", "record_td_error", "record_critic_update_sq")


def actor_plane(ds: xr.Dataset | NcData, episode: int):
    w = np.asarray(ds["actor_weights"] if isinstance(ds, NcData) else ds["actor_weights"].values)
    return pca_plane(w, w[episode - 1])


@pytest.fixture(scope="module")
def run() -> xr.Dataset:
    return run_dataset(model="cartpole", episodes=12, steps=80, extra_recorded=(2,), **STEP_RUN)


def test_coordinates_are_the_projection_of_the_recorded_weights(run):
    plane = actor_plane(run, 12)
    out = trajectory_data(to_ncdata(run), plane, 12)
    order = np.lexsort((run["record_t"].values, run["record_episode"].values))
    a, b, d = project(plane, run["record_actor_weights"].values[order])
    assert np.array_equal(out["alpha"], a) and np.array_equal(out["beta"], b)
    assert np.array_equal(out["distance"], d)
    ea, eb, ed = project(plane, run["actor_weights"].values)
    assert np.array_equal(out["episode_alpha"], ea) and np.array_equal(out["episode_beta"], eb)
    assert np.array_equal(out["episode_distance"], ed)
    # the centre episode sits at the origin; PCA axes leave it off-plane by 0
    assert out["episode_alpha"][11] == 0 and out["episode_beta"][11] == 0
    assert out["episode_distance"][11] == 0
    # an orthonormal plane: alpha, beta, distance are a Pythagorean split of |w - c|
    delta = np.linalg.norm(run["record_actor_weights"].values[order] - plane.center, axis=1)
    np.testing.assert_allclose(np.hypot(np.hypot(a, b), d), delta, rtol=1e-12)


def test_step_time_is_training_time_at_the_end_of_each_step(run):
    out = trajectory_data(to_ncdata(run), actor_plane(run, 12), 12)
    length = run["episode_length"].values
    expected = []
    for e, t in zip(out["step_episode"], out["step_t"], strict=True):
        expected.append((int(length[: e - 1].sum()) + int(t) + 1) * 0.02)
    np.testing.assert_allclose(out["step_time"], expected, rtol=1e-15)
    assert np.all(np.diff(out["step_time"]) > 0)
    assert list(np.unique(out["step_episode"])) == [2, 6, 12]
    np.testing.assert_allclose(out["episode_time"], np.cumsum(length) * 0.02, rtol=1e-15)
    # the last step of an episode ends when the episode does
    for e in (2, 6, 12):
        last = np.flatnonzero(out["step_episode"] == e)[-1]
        assert out["step_time"][last] == pytest.approx(out["episode_time"][e - 1], rel=1e-15)
    assert out.variables["step_time"].attrs["units"] == "s"
    assert out.variables["episode_time"].attrs["units"] == "s"
    assert out.attrs["dt"] == 0.02


def test_episode_td_rms_and_max_from_critic_loss_by_hand():
    ds = run_dataset(model="cartpole", episodes=9, steps=40, **STEP_RUN)
    loss = ds["critic_loss"].values.copy()
    loss[3] = np.nan  # a step whose new state was not finite: left out
    ds["critic_loss"] = (("step",), loss)
    out = trajectory_data(to_ncdata(ds), actor_plane(ds, 9), 9)
    step_ep = ds["step_episode"].values
    for k, e in enumerate(ds["episode"].values):
        mine = loss[(step_ep == e) & np.isfinite(loss)]
        abs_e = np.sqrt(2.0 * mine)
        assert out["episode_td_rms"][k] == pytest.approx(np.sqrt(np.mean(abs_e**2)), rel=1e-13)
        assert out["episode_td_max"][k] == pytest.approx(abs_e.max(), rel=1e-15)
    assert np.array_equal(out["episode_length"], ds["episode_length"].values)
    # the recorded steps' |td_error| is what their critic_loss says
    idx = out["step_index"]
    np.testing.assert_allclose(0.5 * out["td_error"] ** 2, loss[idx], rtol=1e-14)


def test_steps_are_ordered_by_episode_and_step_whatever_the_stored_order(run):
    rng = np.random.default_rng(5)
    shuffled = run.isel(record=rng.permutation(run.sizes["record"]))
    plane = actor_plane(run, 6)
    a = trajectory_data(to_ncdata(run), plane, 6)
    b = trajectory_data(to_ncdata(shuffled), plane, 6)
    for name in ("step_episode", "step_t", "td_error", "critic_update_sq", "alpha", "step_time"):
        assert np.array_equal(a[name], b[name]), name
    key = a["step_episode"] * 10_000 + a["step_t"]
    assert np.all(np.diff(key) > 0)
    assert a.attrs["reference_episode"] == 6 and a.attrs["recorded_episodes"] == "[2, 6, 12]"


def test_deterministic_and_xarray_input_gives_the_same(run):
    plane = random_plane(run["actor_weights"].values[-1], seed=3)
    a = trajectory_data(to_ncdata(run), plane, 12)
    b = trajectory_data(to_ncdata(run), plane, 12)
    c = trajectory_data(run, plane, 12)
    for name in a.variables:
        assert a[name].tobytes() == b[name].tobytes() == c[name].tobytes(), name
    assert a.attrs["projection"] == "random" and a.attrs["direction_seed"] == 3


def test_missing_step_records_are_named(run):
    for name in STEP_RECORDS:
        with pytest.raises(CriticLandscapeError, match=name):
            trajectory_data(to_ncdata(run.drop_vars(name)), actor_plane(run, 12), 12)
    old = run.drop_vars(list(STEP_RECORDS))
    with pytest.raises(CriticLandscapeError) as err:
        trajectory_data(to_ncdata(old), actor_plane(run, 12), 12)
    assert all(name in str(err.value) for name in STEP_RECORDS)


def test_bad_input_refused_by_name(run):
    plane = actor_plane(run, 12)
    with pytest.raises(CriticLandscapeError, match="episode 13 is not in the run"):
        trajectory_data(to_ncdata(run), plane, 13)
    with pytest.raises(CriticLandscapeError, match="reference_episode"):
        trajectory_data(to_ncdata(run), plane, "final")
    wrong = random_plane(np.ones(plane.n_params + 1))
    with pytest.raises(CriticLandscapeError, match="weights per row, the plane 62"):
        trajectory_data(to_ncdata(run), wrong, 12)
    no_dt = run.copy()
    no_dt.attrs["config"] = json.dumps({"gamma": 0.95})
    with pytest.raises(CriticLandscapeError, match="no dt"):
        trajectory_data(to_ncdata(no_dt), plane, 12)
    beyond = run.copy()
    t = beyond["record_t"].values.copy()
    t[-1] = 10_000
    beyond["record_t"] = (("record",), t)
    with pytest.raises(CriticLandscapeError, match="outside the run's episodes"):
        trajectory_data(to_ncdata(beyond), plane, 12)


def test_file_round_trip_kind_and_corrupt_files(run, tmp_path):
    out = trajectory_data(to_ncdata(run), actor_plane(run, 12), 12)
    path = write_file(out, tmp_path / "t" / "trajectory.nc", "trajectory")
    back = open_file(path, "trajectory")
    assert back.attrs["critic_landscape_kind"] == "trajectory"
    for name in ("alpha", "step_time", "td_error", "episode_td_rms", "direction"):
        np.testing.assert_array_equal(back[name].values, out[name])
    assert back["step_time"].attrs["units"] == "s"
    assert back.attrs["explained_variance_ratio"].shape == (2,)
    # the xarray writer gives the same file contents
    again = open_file(write_file(back, tmp_path / "again.nc", "trajectory"), "trajectory")
    xr.testing.assert_identical(back.drop_attrs(), again.drop_attrs())
    write_netcdf(run, tmp_path / "run.nc", kind="run", title="run")
    with pytest.raises(CriticLandscapeError, match="not a critic-landscape trajectory file"):
        open_file(tmp_path / "run.nc", "trajectory")
    (tmp_path / "junk.nc").write_bytes(b"not a netcdf file")
    with pytest.raises(CriticLandscapeError, match=r"junk\.nc is not a readable NetCDF file"):
        open_file(tmp_path / "junk.nc", "trajectory")
    with pytest.raises(CriticLandscapeError, match="trajectory file not found"):
        open_file(tmp_path / "missing.nc", "trajectory")


def test_read_run_steps_reads_what_the_landscape_reader_leaves_out(run, tmp_path):
    path = write_netcdf(run, tmp_path / "run.nc", kind="run", title="run")
    ds = read_run_steps(path, variables=("actor_weights", "critic_loss"))
    for name in (*STEP_RECORDS, "actor_weights", "critic_loss", "critic_weights"):
        np.testing.assert_array_equal(ds[name], run[name].values)
    old = write_netcdf(
        run.drop_vars(["record_td_error", "record_critic_update_sq"]),
        tmp_path / "old.nc",
        kind="run",
        title="run",
    )
    with pytest.raises(CriticLandscapeError) as err:
        read_run_steps(old)
    assert "old.nc" in str(err.value)
    assert "record_td_error" in str(err.value) and "record_critic_update_sq" in str(err.value)
