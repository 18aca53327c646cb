"""The recorder of any training loop (critic_landscape.loop_recorder) and ReferenceBatch.from_targets:
a CleanRL-style twin critic recorded by hand, its batches' targets made with each episode's
weights (and the modules restored), a non-stack critic refused, bad batches refused."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F
import xarray as xr
from torch import nn

from critic_landscape import CriticLandscapeError
from critic_landscape.cli.main import main as cli
from critic_landscape.landscape import ReferenceBatch
from critic_landscape.loop_recorder import LoopRecorder, flat_weights, record_offpolicy


class QNetwork(nn.Module):
    def __init__(self, act=F.relu):
        super().__init__()
        self.fc1, self.fc2, self.fc3 = nn.Linear(4, 8), nn.Linear(8, 8), nn.Linear(8, 1)
        self.act = act

    def forward(self, x, a):
        return self.fc3(self.act(self.fc2(self.act(self.fc1(torch.cat([x, a], 1))))))


def loop_parts(seed=0):
    torch.manual_seed(seed)
    q1, q2, t1, t2 = QNetwork(), QNetwork(), QNetwork(), QNetwork()
    actor = nn.Sequential(nn.Linear(3, 8), nn.ReLU(), nn.Linear(8, 1), nn.Tanh())
    rng = np.random.default_rng(seed)
    data = {"s": rng.standard_normal((500, 3)), "a": rng.uniform(-1, 1, (500, 1)),
            "r": rng.standard_normal(500), "s2": rng.standard_normal((500, 3)), "d": np.zeros(500)}  # fmt: skip

    def sample(n, g, stored):
        idx = g.choice(stored, n)
        return data["s"][idx], data["a"][idx], data["r"][idx], data["s2"][idx], data["d"][idx]

    def targets(batch, ent_coef):
        s2 = torch.as_tensor(batch["next_obs"], dtype=torch.float32)
        with torch.no_grad():
            a2 = actor(s2)
            q = torch.min(t1(s2, a2), t2(s2, a2)).reshape(-1).double()
        return torch.as_tensor(batch["reward"]) + 0.9 * q

    kw = dict(critics=[q1, q2], target_critics=[t1, t2], actor=actor, sampler=sample,
              targets=targets, gamma=0.9, obs_dim=3, action_dim=1, replay_batch=50)  # fmt: skip
    return kw, (q1, q2, t1, t2, actor), targets


def nudge(modules, k):
    with torch.no_grad():
        for m in modules:
            for p in m.parameters():
                p.add_(0.01 * k)


def test_a_loop_records_episodes_and_batches_with_each_episodes_weights(tmp_path):
    kw, modules, targets = loop_parts()
    with record_offpolicy(tmp_path / "run.nc", algorithm="td3", **kw) as rec:
        kept = []
        for ep in range(1, 5):
            nudge(modules, ep)  # "training"
            rec.episode_end(-10.0 * ep, 100, False, stored=100 * ep)
            kept.append([flat_weights(m) for m in modules])
        after = [flat_weights(m) for m in modules]
    ds = xr.load_dataset(tmp_path / "run.nc")
    assert ds["episode"].values.tolist() == [1, 2, 3, 4]
    assert ds.attrs["final_episode"] == 4 and ds.attrs["mid_episode"] == 2
    assert ds.attrs["episode_return_source"] == "loop"
    np.testing.assert_array_equal(ds["episode_return"].values, [-10, -20, -30, -40])
    np.testing.assert_array_equal(ds["critic_weights"].values[1, 0], kept[1][0])
    # the modules are as the loop left them after the middle batch was made with episode 2's
    for m, w in zip(modules, after, strict=True):
        np.testing.assert_array_equal(flat_weights(m), w)
    # episode 2's targets are its own target critics' and actor's
    mid = ds["replay_episode"].values == 2
    batch = {"next_obs": ds["replay_next_obs"].values[mid], "reward": ds["replay_reward"].values[mid]}  # fmt: skip
    from critic_landscape.adhdp.networks import load_vector

    for m, w in zip(modules, kept[1], strict=True):
        load_vector(m, w)
    np.testing.assert_allclose(ds["replay_target"].values[mid], targets(batch, 0.0).numpy(), rtol=1e-6)  # fmt: skip
    assert cli(["landscape", "--run", str(tmp_path / "run.nc"), "--projection", "pca",
                "--resolution", "5", "--out", str(tmp_path / "L.nc")]) == 0  # fmt: skip


def test_a_critic_that_is_no_linear_stack_with_the_named_activation_is_refused():
    kw, _, _ = loop_parts()
    kw["critics"] = [QNetwork(act=torch.tanh), QNetwork(act=torch.tanh)]
    with pytest.raises(CriticLandscapeError, match="not the stack of Linear layers"):
        LoopRecorder(None, **kw)
    assert LoopRecorder(None, activation="tanh", **kw).run.critic_spec["activation"] == "tanh"


def test_reference_batch_from_targets_refuses_bad_shapes():
    b = ReferenceBatch.from_targets(np.ones((3, 2)), [1.0, 2.0, 3.0])
    assert b.td_form == "replay" and b.n_samples == 3 and b.coefficients == (1.0, 0.0)
    with pytest.raises(CriticLandscapeError, match=r"\(N, n_in\)"):
        ReferenceBatch.from_targets(np.ones((3, 2)), [1.0, 2.0])
    with pytest.raises(CriticLandscapeError, match="finite"):
        ReferenceBatch.from_targets(np.full((1, 2), np.nan), [1.0])
