"""``from-sb3`` with the replay buffers SB3's own ``CheckpointCallback(save_replay_buffer=True)``
saves (docs/own_agent.md section 2): every checkpoint gets its batch, the last one included,
whether the buffers of every checkpoint or only the last one are given, and the landscape at
``final`` works. A buffer the callback saves at step t holds steps 1..t-1 (SB3 calls callbacks
before it stores the step's transition). Tiny TD3 (16 x 16), 600 steps of Pendulum-v1,
checkpoints at 200, 400 and 600 (the episode ends, so CriticRecorder records the same weights).
"""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
import torch
import xarray as xr
from stable_baselines3 import TD3
from stable_baselines3.common.callbacks import CheckpointCallback
from stable_baselines3.common.save_util import load_from_pkl

from critic_landscape.cli.main import main as cli
from critic_landscape.sb3 import CriticRecorder
from critic_landscape.sb3.heads import replay_batch

KW = dict(learning_starts=50, batch_size=32, device="cpu", seed=0)
BATCH, SEED = ["--replay-batch", "64", "--seed", "3"], 3


def opened(path):
    with xr.open_dataset(path) as ds:
        return ds.load()


def train(tmp, buffer_size):
    """A TD3 run checkpointed with its replay buffer every 200 steps (600 in all), recorded by
    CriticRecorder with batches at every episode, and its buffer saved after learn()."""
    torch.set_num_threads(1)
    model = TD3("MlpPolicy", gym.make("Pendulum-v1"), buffer_size=buffer_size,
                policy_kwargs={"net_arch": [16, 16]}, **KW)  # fmt: skip
    rec = CriticRecorder(tmp / "run.nc", replay_batch=64, seed=SEED, snapshot_episodes=[1, 2, 3])
    ckpt = CheckpointCallback(200, str(tmp / "ckpt"), name_prefix="agent", save_replay_buffer=True)
    model.learn(600, callback=[rec, ckpt])
    model.save_replay_buffer(tmp / "after_learn.pkl")
    return tmp


@pytest.fixture(scope="module")
def kept(tmp_path_factory):
    """Buffer of 10,000 slots: nothing is overwritten."""
    return train(tmp_path_factory.mktemp("kept"), 10_000)


@pytest.fixture(scope="module")
def wrapped(tmp_path_factory):
    """Buffer of 300 slots: wrapped by step 301."""
    return train(tmp_path_factory.mktemp("wrapped"), 300)


def from_sb3(tmp, out, buffer):
    """from-sb3 of the checkpoints with ``--replay-buffer buffer`` (a pickle or a folder)."""
    args = ["from-sb3", str(tmp / "ckpt"), "--replay-buffer", str(buffer), "--out", str(out),
            "--snapshot-episodes", "1", "2", "3", *BATCH]  # fmt: skip
    assert cli(args) == 0
    ds = opened(out)
    return ds, json.loads(ds.attrs["replay_batch_sources"])


def batch_of(ds, ep):
    at = ds["replay_episode"].values == ep
    return ds["replay_critic_input"].values[at], ds["replay_target"].values[at]


def test_the_callbacks_buffer_lacks_its_steps_own_transition(kept):
    for t in (200, 400, 600):
        buffer = load_from_pkl(kept / "ckpt" / f"agent_replay_buffer_{t}_steps.pkl")
        assert (buffer.pos, buffer.full) == (t - 1, False)


def test_the_buffer_of_every_checkpoint_gives_every_checkpoint_its_batch(kept, tmp_path):
    ds, sources = from_sb3(kept, tmp_path / "all.nc", kept / "ckpt")
    assert json.loads(ds.attrs["recorded_episodes"]) == [1, 2, 3]
    assert sources == {
        "1": "agent_replay_buffer_400_steps.pkl: steps 1..200",
        "2": "agent_replay_buffer_600_steps.pkl: steps 1..400",
        "3": "agent_replay_buffer_600_steps.pkl: steps 1..599",
    }
    rec = opened(kept / "run.nc")
    for ep in (1, 2):  # steps 1..t: the recorder's batch, bit for bit
        for mine, its in zip(batch_of(ds, ep), batch_of(rec, ep), strict=True):
            np.testing.assert_array_equal(mine, its)
    # the last checkpoint: steps 1..599 of the buffer saved with it, drawn as the recorder draws
    drawn = replay_batch(load_from_pkl(kept / "ckpt" / "agent_replay_buffer_600_steps.pkl"), 599, 64, SEED + 3)  # fmt: skip
    np.testing.assert_array_equal(batch_of(ds, 3)[0], np.hstack([drawn["obs"], drawn["action"]]))
    assert cli(["landscape", "--run", str(tmp_path / "all.nc"), "--projection", "pca",
                "--episode", "final", "--resolution", "5", "--out", str(tmp_path / "L.nc")]) == 0  # fmt: skip
    assert np.all(np.isfinite(opened(tmp_path / "L.nc")["loss"].values))


def test_the_last_buffer_alone_gives_every_checkpoint_its_batch(kept, tmp_path):
    only_last = kept / "ckpt" / "agent_replay_buffer_600_steps.pkl"
    ds, sources = from_sb3(kept, tmp_path / "last.nc", only_last)
    assert sources == {str(ep): f"{only_last.name}: steps 1..{n}" for ep, n in ((1, 200), (2, 400), (3, 599))}  # fmt: skip
    everything, _ = from_sb3(kept, tmp_path / "all.nc", kept / "ckpt")
    np.testing.assert_array_equal(ds["replay_target"].values, everything["replay_target"].values)
    assert cli(["landscape", "--run", str(tmp_path / "last.nc"), "--projection", "pca",
                "--episode", "final", "--resolution", "5", "--out", str(tmp_path / "L.nc")]) == 0  # fmt: skip


def test_a_buffer_saved_after_learn_gives_the_last_checkpoint_all_its_steps(kept, tmp_path):
    ds, sources = from_sb3(kept, tmp_path / "after.nc", kept / "after_learn.pkl")
    assert sources["3"] == "after_learn.pkl: steps 1..600"
    for mine, its in zip(batch_of(ds, 3), batch_of(opened(kept / "run.nc"), 3), strict=True):
        np.testing.assert_array_equal(mine, its)


def test_a_wrapped_buffer_serves_only_the_checkpoints_it_still_holds(wrapped, tmp_path):
    ds, sources = from_sb3(wrapped, tmp_path / "all.nc", wrapped / "ckpt")
    assert sources == {  # each from its own buffer: later ones overwrote its first steps
        "1": "agent_replay_buffer_200_steps.pkl: steps 1..199",
        "2": "agent_replay_buffer_400_steps.pkl: steps 100..399",
        "3": "agent_replay_buffer_600_steps.pkl: steps 300..599",
    }
    only_last = wrapped / "ckpt" / "agent_replay_buffer_600_steps.pkl"
    with pytest.warns(UserWarning) as caught:
        ds, sources = from_sb3(wrapped, tmp_path / "last.nc", only_last)
    assert [str(w.message) for w in caught] == [
        f"episode {ep} gets no replay batch: no replay buffer given holds the transitions of "
        f"checkpoint {ep} (steps 1..{200 * ep}): {only_last.name} holds steps 300..599"
        for ep in (1, 2)
    ]
    assert json.loads(ds.attrs["snapshot_episodes_without_batch"]) == [1, 2]
    assert list(sources) == ["3"]
    assert cli(["landscape", "--run", str(tmp_path / "last.nc"), "--projection", "pca",
                "--episode", "final", "--resolution", "5", "--out", str(tmp_path / "L.nc")]) == 0  # fmt: skip
