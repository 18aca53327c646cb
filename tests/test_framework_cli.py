"""The trajectory and the state-TD map of a real (tiny) training run, from its files and the CLI.

These need the trainer's per-step record variables (record_actor_weights, record_td_error,
record_critic_update_sq) and the actor landscape's plane (landscape.actor.make_actor_plane).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers.imports import HEAVY, loaded_after

from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.adhdp.training import record_episodes, train, write_records
from critic_landscape.adhdp.training import write_run as write_run_file
from critic_landscape.cli.main import main
from critic_landscape.files.io import open_file, write_netcdf
from critic_landscape.files.runs import open_run
from critic_landscape.framework.state_td import state_td_data_from_run_file
from critic_landscape.framework.tbw_trajectory import trajectory_data_from_run_file
from critic_landscape.landscape import landscape_data_from_run_file, project
from critic_landscape.settings.adhdp import resolve_settings

STEP_RECORDS = ("record_actor_weights", "record_td_error", "record_critic_update_sq")
SETTINGS = resolve_settings("cartpole", overrides={"episodes": 6, "max_steps": 200})
SEED = 3


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """(run file, record file of episodes 2 and 4, the run dataset)."""
    tmp = tmp_path_factory.mktemp("framework")
    run = train(SETTINGS, seed=SEED, system="cartpole")
    assert json.loads(run.attrs["recorded_episodes"]) == [3, 6]
    run_path = write_run_file(run, tmp / "run.nc")
    rec_path = write_records(record_episodes(SETTINGS, SEED, [2, 4], run), tmp / "rec.nc")
    return run_path, rec_path, open_run(run_path)


def ordered(run, name):
    order = np.lexsort((run["record_t"].values, run["record_episode"].values))
    return run[name].values[order]


@pytest.mark.parametrize("projection", ["pca", "random", "filter"])
def test_trajectory_cli_is_the_projection_of_the_recorded_actor_weights(
    files, projection, tmp_path, capsys
):
    run_path, _, run = files
    out = tmp_path / "trajectory.nc"
    args = ["trajectory", "--run", str(run_path), "--projection", projection, "--seed", "2"]
    assert main([*args, "--out", str(out)]) == 0
    assert json.loads(capsys.readouterr().out)["reference_episode"] == 6
    from critic_landscape.framework.actor_landscape import make_actor_plane

    ds = open_file(out, "trajectory")
    spec = MLPSpec(**json.loads(run.attrs["actor_spec"]))
    weights = run["actor_weights"].values
    plane = make_actor_plane(projection, spec, weights[-1], weights, seed=2)
    a, b, d = project(plane, ordered(run, "record_actor_weights"))
    np.testing.assert_allclose(ds["alpha"].values, a, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(ds["beta"].values, b, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(ds["distance"].values, d, rtol=1e-13, atol=1e-15)
    # the trainer's identity: 1/2 e^2 is the step's critic_loss
    loss = run["critic_loss"].values[ds["step_index"].values]
    # (critic_loss is stored as float32: the identity holds to its precision)
    np.testing.assert_allclose(0.5 * ds["td_error"].values ** 2, loss, rtol=1e-6)
    assert np.all(np.diff(ds["step_time"].values) > 0)
    dt = json.loads(run.attrs["config"])["dt"]
    total = int(run["episode_length"].values.sum())
    assert ds["episode_time"].values[-1] == pytest.approx(total * dt, rel=1e-15)
    upd = ds["critic_update_sq"].values
    assert np.all(upd[np.isfinite(upd)] >= 0) and np.isfinite(upd).any()
    assert ds.attrs["projection"] == projection and ds.attrs["reference_episode_label"] == "final"


def test_records_add_their_episodes_to_both(files, tmp_path):
    run_path, rec_path, run = files
    traj = trajectory_data_from_run_file(run_path, episode="mid", records=[rec_path])
    assert traj.attrs["recorded_episodes"] == "[2, 3, 4, 6]"
    lengths = run["episode_length"].values
    assert traj.attrs["n_steps"] == int(lengths[[1, 2, 3, 5]].sum())
    assert traj.attrs["reference_episode"] == 3
    maps = state_td_data_from_run_file(run_path, episode=4, records=[rec_path], bins=11)
    assert maps.attrs["recorded_episodes"] == "[2, 3, 4, 6]"
    assert np.all(maps["visits"].sum(axis=(1, 2)) == maps.attrs["n_steps"])
    for name in ("update_share_live", "update_share_frozen"):
        np.testing.assert_allclose(maps[name].sum(axis=(1, 2)), 1.0, rtol=1e-12)


def test_state_td_cli_frozen_residual_is_the_landscape_loss(files, tmp_path):
    run_path, _, _ = files
    out = tmp_path / "state_td.nc"
    assert main(["state-td", "--run", str(run_path), "--episode", "mid", "--out", str(out)]) == 0
    ds = open_file(out, "state_td")
    land = landscape_data_from_run_file(run_path, "random", episode="mid", resolution=3)
    ref = land.attrs["reference_episode"]
    frozen = ds["td_frozen"].values[ds["step_episode"].values == ref]
    assert np.mean(0.5 * frozen**2) == pytest.approx(land.attrs["loss_center"], rel=1e-12)
    assert ds.attrs["td_form"] == land.attrs["td_form"]
    assert np.all(ds["visits"].values.sum(axis=(1, 2)) == ds.attrs["n_steps"])


def test_both_deterministic(files, tmp_path):
    run_path, rec_path, _ = files
    for make in (trajectory_data_from_run_file, state_td_data_from_run_file):
        a, b = make(run_path, records=[rec_path]), make(run_path, records=[rec_path])
        for name in a.variables:
            assert a[name].tobytes() == b[name].tobytes(), (make.__name__, name)


def test_refusals_name_the_problem_and_leave_nothing(files, tmp_path, capsys):
    run_path, _, run = files
    out = tmp_path / "out.nc"
    base = ["--run", str(run_path), "--out", str(out)]
    cases = [
        (["trajectory", *base, "--projection", "hessian"], "hessian"),
        (["trajectory", *base, "--episode", "99"], "episode 99"),
        (["trajectory", *base, "--episode", "1"], "episode 1 was not recorded"),
        (["state-td", *base, "--bins", "1"], "bins must be an integer >= 2"),
        (["state-td", *base, "--episode", "99"], "episode 99"),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        assert message in capsys.readouterr().err, argv
    assert not out.exists()
    old = write_netcdf(run.drop_vars(list(STEP_RECORDS)), tmp_path / "old.nc", "run", "old")
    for command in ("trajectory", "state-td"):
        assert main([command, "--run", str(old), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "old.nc" in err and all(name in err for name in STEP_RECORDS), err
    assert not out.exists()


def test_the_jobs_load_only_what_they_compute(files, tmp_path):
    run_path, rec_path, _ = files
    trajectory_job = f"""
        from critic_landscape.framework.tbw_trajectory import (
            trajectory_data_from_run_file,
        )
        from critic_landscape.files.ncfile import write_file
        data = trajectory_data_from_run_file({str(run_path)!r}, records=[{str(rec_path)!r}])
        write_file(data, {str(tmp_path / "t.nc")!r}, "trajectory")
    """
    assert not loaded_after(trajectory_job) & HEAVY
    state_td_job = f"""
        from critic_landscape.framework.state_td import state_td_data_from_run_file
        from critic_landscape.files.ncfile import write_file
        data = state_td_data_from_run_file({str(run_path)!r}, records=[{str(rec_path)!r}])
        write_file(data, {str(tmp_path / "s.nc")!r}, "state_td")
    """
    assert not loaded_after(state_td_job) & HEAVY
