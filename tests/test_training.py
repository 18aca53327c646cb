"""Training runs: determinism, divergence, the run-file contract, recorded episodes."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from critic_landscape.adhdp.training import train, write_run
from critic_landscape.files.contracts import RUN_REQUIRED
from critic_landscape.files.io import KIND_ATTR
from critic_landscape.files.runs import open_run
from critic_landscape.settings.adhdp import resolve_settings

RUN_ATTRS = [
    "system",
    "model",
    "seed",
    "config",
    "episodes_run",
    "diverged",
    "divergence_reason",
    "final_episode",
    "mid_episode",
    "recorded_episodes",
    "critic_spec",
    "actor_spec",
    "success",
]


def _cartpole(**over):
    return resolve_settings("cartpole", overrides={"episodes": 6, **over})


def _assert_identical_files(a, b):
    da, db = open_run(a), open_run(b)
    assert set(da.variables) == set(db.variables)
    for name in da.variables:
        va, vb = da[name].values, db[name].values
        assert va.dtype == vb.dtype and va.shape == vb.shape, name
        if va.dtype.kind == "f":
            assert va.tobytes() == vb.tobytes(), name  # bit for bit, NaNs included
        else:
            assert np.array_equal(va, vb), name
    assert da.attrs == db.attrs
    # and the files themselves: no time stamp or wall time is stored
    assert Path(a).read_bytes() == Path(b).read_bytes()


@pytest.mark.parametrize(
    "system,over",
    [
        ("cartpole", {"episodes": 6}),
        ("cartpole", {"preset": "si_wang", "episodes": 30, "snapshot_episodes": [3]}),
        ("spacecraft", {"episodes": 4, "max_steps": 300, "critic_rescale_max": 1.5}),
    ],
)
def test_same_seed_gives_bit_identical_run_files(tmp_path, system, over):
    st = resolve_settings(system, overrides=over)
    write_run(train(st, seed=3, system=system), tmp_path / "a.nc")
    write_run(train(st, seed=3, system=system), tmp_path / "b.nc")
    _assert_identical_files(tmp_path / "a.nc", tmp_path / "b.nc")


def test_different_seeds_differ():
    st = _cartpole()
    a, b = train(st, seed=0), train(st, seed=1)
    assert not np.array_equal(a["critic_weights_initial"], b["critic_weights_initial"])
    assert not np.array_equal(a["critic_weights"], b["critic_weights"])
    assert not np.array_equal(a["actor_weights"].values[-1], b["actor_weights"].values[-1])


def test_run_file_has_the_contract(tmp_path):
    st = _cartpole(snapshot_episodes=[1])
    path = write_run(train(st, seed=0, system="cartpole"), tmp_path / "run.nc")
    ds = open_run(path)
    assert ds.attrs[KIND_ATTR] == "run"
    for name in RUN_REQUIRED:
        assert name in ds.variables, name
        if name != "episode":
            assert "units" in ds[name].attrs and "long_name" in ds[name].attrs, name
    for name in RUN_ATTRS:
        assert name in ds.attrs, name
    for name in ("Conventions", "title", "source", "history"):
        assert name in ds.attrs
    n_ep = int(ds.attrs["episodes_run"])
    assert ds["critic_weights"].dims == ("episode", "critic_param")
    assert ds["actor_weights"].dims == ("episode", "actor_param")
    assert ds["dJ_du"].dims == ("step", "action_dim")
    assert ds["record_state"].dims == ("record", "state_dim")
    assert ds["record_critic_input"].dims == ("record", "critic_input")
    assert ds["record_prev_critic_input"].dims == ("record", "critic_input")
    np.testing.assert_array_equal(ds["episode"], np.arange(1, n_ep + 1))
    assert ds.sizes["critic_param"] == 36 and ds.sizes["actor_param"] == 20
    assert ds.sizes["step"] == int(ds["episode_length"].sum())
    np.testing.assert_array_equal(
        np.bincount(ds["step_episode"].values, minlength=n_ep + 1)[1:], ds["episode_length"]
    )
    assert json.loads(ds.attrs["config"]) == st
    assert json.loads(ds.attrs["critic_spec"])["n_in"] == 5
    assert ds.attrs["system"] == "cartpole" and ds.attrs["seed"] == 0
    assert ds.attrs["diverged"] == 0 and ds.attrs["divergence_reason"] == ""


def test_mid_final_and_snapshots_recorded_with_the_failure_step():
    st = _cartpole(snapshot_episodes=[2])
    ds = train(st, seed=0)
    recorded = json.loads(ds.attrs["recorded_episodes"])
    final, mid = ds.attrs["final_episode"], ds.attrs["mid_episode"]
    assert final == 6 and mid == st["mid_episode"] == 3
    assert recorded == sorted({2, mid, final})
    lengths = dict(zip(ds["episode"].values, ds["episode_length"].values, strict=True))
    for ep in recorded:
        sel = ds["record_episode"].values == ep
        assert sel.sum() == lengths[ep]
        np.testing.assert_array_equal(ds["record_t"].values[sel], np.arange(lengths[ep]))
        reward, failed = ds["record_reward"].values[sel], ds["record_failed"].values[sel]
        if ds["episode_failed"].sel(episode=ep):
            # the failure step is the last recorded step, with the only non-zero reinforcement
            assert failed[-1] == 1 and reward[-1] == -1.0
            assert np.all(failed[:-1] == 0) and np.all(reward[:-1] == 0.0)
        # consecutive steps chain: next_state(t) = state(t+1)
        st_rec = ds["record_state"].values[sel]
        nxt = ds["record_next_state"].values[sel]
        np.testing.assert_array_equal(nxt[:-1], st_rec[1:])
    assert ds["episode_failed"].values.all()


def test_divergence_is_recorded_not_raised(tmp_path):
    st = _cartpole(episodes=40, lr_critic=50.0, weight_limit=1e3)
    ds = train(st, seed=0)
    assert ds.attrs["diverged"] == 1
    assert "weight" in ds.attrs["divergence_reason"]
    n = ds.attrs["episodes_run"]
    assert 1 <= n < 40 and ds.sizes["episode"] == n and ds.attrs["final_episode"] == n
    assert np.abs(ds["critic_weights"].values[-1]).max() > 1e3
    # ended before mid_episode = 20: mid resolves to ceil(n / 2), recorded by a re-run
    assert ds.attrs["mid_episode"] == math.ceil(n / 2)
    assert ds.attrs["mid_episode"] in json.loads(ds.attrs["recorded_episodes"])
    assert n in json.loads(ds.attrs["recorded_episodes"])
    path = write_run(ds, tmp_path / "div.nc")
    back = open_run(path)
    assert back.attrs["diverged"] == 1 and back.sizes["episode"] == n


def test_spacecraft_state_limit_is_episode_failure_not_divergence():
    st = resolve_settings(
        "spacecraft", overrides={"episodes": 3, "max_steps": 400, "critic_rescale_max": 1.5}
    )
    ds = train(st, seed=0, system="spacecraft")
    assert ds.attrs["diverged"] == 0 and ds.attrs["episodes_run"] == 3
    failed = ds["episode_failed"].values
    assert failed[0] == 1 and ds["episode_length"].values[0] < 400  # limit hit, episode ended
    sel = ds["record_episode"].values == 3
    s = ds["record_next_state"].values[sel]
    if failed[-1]:
        assert np.abs(s[-1, :3]).max() > 1.0 or np.abs(s[-1, 3:]).max() > 1.0
    assert np.all(ds["record_reward"].values >= 0.0)
    assert ds["dJ_du"].shape[1] == 3


def test_si_wang_stops_at_success_and_resolves_mid_by_rerun():
    st = resolve_settings("cartpole", overrides={"preset": "si_wang"})
    ds = train(st, seed=1)
    n = ds.attrs["episodes_run"]
    assert ds.attrs["success"] == 1 and ds["episode_length"].values[-1] == 6000
    assert n < st["episodes"] and ds.attrs["mid_episode"] == math.ceil(n / 2)
    sel = ds["record_episode"].values == ds.attrs["mid_episode"]
    assert sel.sum() == ds["episode_length"].sel(episode=ds.attrs["mid_episode"])


def test_stall_reinitialization_follows_the_rule():
    st = resolve_settings("cartpole", overrides={"preset": "si_wang", "episodes": 40})
    for seed in range(6):
        ds = train(st, seed=seed)
        reinit = np.flatnonzero(ds["episode_reinitialized"].values)
        if len(reinit):
            break
    else:
        pytest.fail("no seed of 0..5 re-drew its weights")
    lengths = ds["episode_length"].values
    k = reinit[0]
    last6 = lengths[k - 5 : k + 1]
    assert len(last6) == 6 and last6.max() - last6.min() <= 5
    assert ds["episode_failed"].values[k - 5 : k + 1].all()


def test_progress_bar_runs(capsys):
    ds = train(_cartpole(episodes=2), seed=0, progress=True)
    assert ds.attrs["episodes_run"] == 2
    assert "2/2" in capsys.readouterr().err


def test_open_run_refuses_foreign_files(tmp_path):
    xr.Dataset({"x": ("a", [1.0])}).to_netcdf(tmp_path / "x.nc")
    with pytest.raises(ValueError, match="not a critic-landscape run file"):
        open_run(tmp_path / "x.nc")


def test_record_every_records_each_kth_episode():
    from critic_landscape.adhdp.training import train as _train
    from critic_landscape.settings.adhdp import resolve_settings as _resolve

    st = _resolve("cartpole", overrides={"episodes": 12, "max_steps": 100, "record_every": 5})
    ds = _train(st, seed=0)
    recorded = sorted(set(int(e) for e in ds["record_episode"].values))
    assert {5, 10}.issubset(recorded)
    assert int(ds.attrs["final_episode"]) in recorded and int(ds.attrs["mid_episode"]) in recorded
    for ep in (5, 10):
        n = int((ds["record_episode"] == ep).sum())
        assert n == int(ds["episode_length"].sel(episode=ep))


def test_record_episodes_replays_the_training_exactly(tmp_path):
    from critic_landscape.adhdp.training import record_episodes, write_records
    from critic_landscape.files.contracts import RECORD_VARIABLES
    from critic_landscape.files.runs import open_run

    plain = _cartpole(episodes=6, max_steps=200)
    run = train(plain, seed=3)
    # the same training with episodes 2 and 4 recorded during training
    reference = train({**plain, "snapshot_episodes": [2, 4]}, seed=3)
    assert json.loads(run.attrs["recorded_episodes"]) == [3, 6]

    rec = record_episodes(plain, 3, [4, 2, 3, 9], run)
    # 3 is in the run already; 9 is beyond the run
    assert json.loads(rec.attrs["recorded_episodes"]) == [2, 4]
    assert json.loads(rec.attrs["requested_episodes"]) == [2, 3, 4, 9]
    write_run(run, tmp_path / "run.nc")
    write_records(rec, tmp_path / "rec.nc")
    merged = open_run(tmp_path / "run.nc", [tmp_path / "rec.nc"])
    assert merged.attrs["recorded_episodes"] == reference.attrs["recorded_episodes"]
    for name in RECORD_VARIABLES:
        assert merged[name].values.tobytes() == reference[name].values.tobytes(), name
    assert merged["critic_weights"].values.tobytes() == run["critic_weights"].values.tobytes()

    nothing = record_episodes(plain, 3, [3, 6], run)  # all recorded already: an empty record
    assert nothing.sizes["record"] == 0 and json.loads(nothing.attrs["recorded_episodes"]) == []


def test_record_episodes_refuses_other_settings_or_seed():
    from critic_landscape import CriticLandscapeError
    from critic_landscape.adhdp.training import record_episodes

    plain = _cartpole(episodes=4, max_steps=200)
    run = train(plain, seed=1)
    with pytest.raises(CriticLandscapeError, match="did not reproduce"):
        record_episodes({**plain, "lr_actor": 2.0e-3}, 1, [1], run)
    with pytest.raises(CriticLandscapeError, match="seed 2"):
        record_episodes(plain, 2, [1], run)
