"""The recorder loses nothing (docs/own_agent.md): episodes over several learn() calls, periodic
atomic rewrites that survive a SIGKILL, record_every, compression, a warned skipped batch, and
returns from the Monitor wrapper. Tiny SAC agents on Pendulum-v1 (200-step episodes)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
import xarray as xr
from stable_baselines3 import SAC
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from critic_landscape.cli.main import main as cli
from critic_landscape.files.io import write_netcdf
from critic_landscape.sb3 import CriticRecorder


def opened(path):
    """A NetCDF file loaded into memory and closed (HDF5 must not hold a file a later step
    rewrites)."""
    with xr.open_dataset(path) as ds:
        return ds.load()


SRC = Path(__file__).resolve().parents[1] / "src"
KW = dict(learning_starts=50, batch_size=32, device="cpu", policy_kwargs={"net_arch": [16, 16]})


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def sac(env=None, net=16, **kw):
    env = env if env is not None else gym.make("Pendulum-v1")
    return SAC("MlpPolicy", env, seed=0, **{**KW, **kw, "policy_kwargs": {"net_arch": [net, net]}})


def test_two_learn_calls_keep_the_episodes_of_both(tmp_path):
    model = sac()
    rec = CriticRecorder(tmp_path / "run.nc", replay_batch=32)
    model.learn(400, callback=rec)
    first = opened(tmp_path / "run.nc")
    assert first["episode"].values.tolist() == [1, 2]
    model.learn(400, callback=rec, reset_num_timesteps=False)
    both = opened(tmp_path / "run.nc")
    assert both["episode"].values.tolist() == [1, 2, 3, 4]
    assert both.attrs["total_timesteps"] == 800 and both.attrs["final_episode"] == 4
    # the first call's episodes are kept as they were
    np.testing.assert_array_equal(both["critic_weights"].values[:2], first["critic_weights"].values)


def test_record_every_keeps_every_kth_episode_the_snapshots_and_the_last(tmp_path):
    model = sac()
    rec = CriticRecorder(
        tmp_path / "run.nc", replay_batch=32, record_every=3, snapshot_episodes=[2]
    )
    model.learn(1400, callback=rec)  # 7 episodes
    ds = opened(tmp_path / "run.nc")
    assert ds["episode"].values.tolist() == [2, 3, 6, 7]
    assert ds.attrs["final_episode"] == 7 and ds.attrs["mid_episode"] == 3
    assert ds.attrs["episodes_ended"] == 7 and ds.attrs["record_every"] == 3
    assert json.loads(ds.attrs["recorded_episodes"]) == [2, 3, 7]
    assert ds["has_replay_batch"].values.tolist() == [1, 1, 0, 1]
    # the landscape of a thinned run: its path is the kept episodes
    out = tmp_path / "L.nc"
    assert cli(["landscape", "--run", str(tmp_path / "run.nc"), "--projection", "pca",
                "--resolution", "5", "--out", str(out)]) == 0  # fmt: skip
    assert opened(out)["path_alpha"].sizes["episode"] == 4


def test_the_file_is_compressed_by_a_measured_factor(tmp_path):
    model = sac(net=64)
    rec = CriticRecorder(tmp_path / "run.nc")
    model.learn(600, callback=rec)
    # the same dataset as the recorder wrote it before compression: write_netcdf, no encoding
    plain = write_netcdf(rec.dataset(), tmp_path / "plain.nc", kind="offpolicy_run", title="t")
    factor = plain.stat().st_size / (tmp_path / "run.nc").stat().st_size
    print(f"compression factor {factor:.2f}")
    assert factor > 1.5  # measured 1.70 (64 x 64 SAC, 3 episodes, two 4096-sample batches)
    a, b = opened(plain), opened(tmp_path / "run.nc")
    xr.testing.assert_identical(a.drop_attrs(), b.drop_attrs())


def test_a_skipped_batch_warns_and_the_file_says_which_episodes_have_batches(tmp_path):
    model = sac(buffer_size=500)
    rec = CriticRecorder(tmp_path / "run.nc", replay_batch=32, verbose=0)
    with pytest.warns(
        UserWarning, match="episode 2 gets no replay batch: the replay buffer overwrote"
    ):
        model.learn(1000, callback=rec)
    ds = opened(tmp_path / "run.nc")
    assert json.loads(ds.attrs["recorded_episodes"]) == [5]
    assert json.loads(ds.attrs["snapshot_episodes_without_batch"]) == [2]
    assert ds["has_replay_batch"].values.tolist() == [0, 0, 0, 0, 1]


def test_returns_come_from_the_monitor_or_are_labelled_as_summed(tmp_path):
    model = sac(Monitor(gym.make("Pendulum-v1")))
    model.learn(400, callback=CriticRecorder(tmp_path / "m.nc", replay_batch=32))
    ds = opened(tmp_path / "m.nc")
    assert ds.attrs["episode_return_source"] == "monitor"
    assert "Monitor" in ds["episode_return"].attrs["long_name"]
    # under VecNormalize the model sees normalized rewards; the recorder sums the original ones
    venv = VecNormalize(DummyVecEnv([lambda: gym.make("Pendulum-v1")]), norm_obs=False)
    model = sac(venv)
    model.learn(400, callback=CriticRecorder(tmp_path / "v.nc", replay_batch=32))
    ds = opened(tmp_path / "v.nc")
    assert ds.attrs["episode_return_source"] == "environment"
    assert "original rewards" in ds["episode_return"].attrs["long_name"]
    # Pendulum's rewards lie in [-16.3, 0]: 200 of them sum to hundreds, normalized ones do not
    assert np.all(ds["episode_return"].values < -100)


KILLED = """
import gymnasium as gym, torch
from stable_baselines3 import SAC
from critic_landscape.sb3 import CriticRecorder
torch.set_num_threads(1)
model = SAC("MlpPolicy", gym.make("Pendulum-v1"), seed=0, learning_starts=50, batch_size=32,
            device="cpu", policy_kwargs={{"net_arch": [16, 16]}})
model.learn(1_000_000, callback=CriticRecorder({out!r}, replay_batch=32, save_freq=200))
"""


def test_a_sigkilled_training_leaves_a_file_the_landscape_command_reads(tmp_path):
    out = tmp_path / "run.nc"
    env = {**os.environ, "PYTHONPATH": str(SRC), "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(KILLED.format(out=str(out)))], env=env
    )
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and not out.exists():
            assert proc.poll() is None, "the training process ended early"
            time.sleep(0.2)
        assert out.exists(), "no flush within 240 s"
        time.sleep(2.0)  # more training, perhaps in the middle of a rewrite
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    ds = opened(out)
    assert ds.sizes["episode"] >= 1 and ds.attrs["critic_landscape_kind"] == "offpolicy_run"
    land = tmp_path / "L.nc"
    assert cli(["landscape", "--run", str(out), "--projection", "random", "--resolution", "5",
                "--out", str(land)]) == 0  # fmt: skip
    assert np.all(np.isfinite(opened(land)["loss"].values))
