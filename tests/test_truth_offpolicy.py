"""The truth of an SB3 off-policy run (truth.offpolicy, envs.gym_batch; docs/truth.md): the
batched environment step against env.step, a two-step known answer, the halving check, the
refusal of an environment that cannot be set to a state, and the command line."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
import torch
import xarray as xr
from helpers.offpolicy import spacecraft_env

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import load_vector
from critic_landscape.cli.main import main as cli
from critic_landscape.envs.gym_batch import env_params, env_period
from critic_landscape.envs.gym_envs import CartPoleEnv
from critic_landscape.files.ncfile import read_file
from critic_landscape.files.offpolicy_run import write_offpolicy_run
from critic_landscape.settings.adhdp import resolve_settings, settings_json
from critic_landscape.truth import offpolicy
from critic_landscape.truth.offpolicy import offpolicy_truth_data


def _run_copy(src, dst, **attrs):
    """The run file ``src`` written to ``dst`` with its attributes updated (None drops one)."""
    with xr.open_dataset(src) as ds:
        ds = ds.load()
    for key, value in attrs.items():
        if value is None:
            ds.attrs.pop(key, None)
        else:
            ds.attrs[key] = value
    write_offpolicy_run(ds, dst)
    return dst


@pytest.fixture
def configured_run(sac_spacecraft_300, tmp_path):
    """The SAC fixture's run with the 'config' of its environment, as the trainer writes it."""
    path, _ = sac_spacecraft_300
    return _run_copy(path, tmp_path / "run.nc", config=settings_json(spacecraft_env().settings))


@pytest.mark.parametrize(
    "env",
    [spacecraft_env(), spacecraft_env(reward="absolute"), spacecraft_env(reward="log"),
     CartPoleEnv(resolve_settings("cartpole"), control_period=0.06)],
    ids=["quadratic", "absolute", "log", "cartpole"],
)  # fmt: skip
def test_env_period_equals_env_step(env):
    rng = np.random.default_rng(0)
    lim = env.observation_space.high * np.asarray(env.obs_divisor) / 10.0
    X = rng.uniform(-0.9, 0.9, (12, env.state_dim)) * lim
    X[0] = 0.999 * lim  # at the limits: this one fails within the period
    A = rng.uniform(-1.5, 1.5, (12, env.action_space.shape[0]))  # clipped beyond [-1, 1]
    Xn, failed, r = env_period(X, A, env_params(env))
    assert failed.any() and not failed.all()
    for i in range(X.shape[0]):
        env.state, env.steps = X[i].copy(), 0
        _, reward, terminated, _, info = env.step(A[i])
        np.testing.assert_allclose(Xn[i], info["state"], rtol=1e-14, atol=1e-15)
        assert (bool(failed[i]), r[i]) == (terminated, pytest.approx(reward, rel=1e-13, abs=1e-15))


@pytest.fixture(scope="module")
def td3_spacecraft(tmp_path_factory):
    """(run file, model) of a 300-step TD3 run on the tests' spacecraft, on one torch thread."""
    from helpers.offpolicy import learn
    from stable_baselines3 import TD3

    path = tmp_path_factory.mktemp("td3") / "td3.nc"
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        model, _ = learn(TD3, path)
    finally:
        torch.set_num_threads(before)
    return path, model


@pytest.mark.parametrize("agent", ["sac_spacecraft_300", "td3_spacecraft"])
def test_two_steps_by_hand_and_the_heads_at_the_final_snapshot(agent, request):
    """tol = 0.985 with the run's gamma 0.99 gives the horizon 2: Q = r1 + gamma r2 from two
    env.step calls under the model's own deterministic predict, and each Q head equals SB3's
    own critic at the final episode's weights (SAC's squashed mean, TD3's mu)."""
    path, model = request.getfixturevalue(agent)
    env = spacecraft_env()
    ds = offpolicy_truth_data(path, env=env, tol=0.985, samples=12)
    assert ds.attrs["horizon"] == 2 and ds.attrs["gamma"] == pytest.approx(0.99)
    run = xr.open_dataset(path)
    row = int(np.flatnonzero(run["episode"].values == run.attrs["final_episode"])[0])
    load_vector(model.actor, run["actor_weights"].values[row])
    for q, w in zip(model.critic.q_networks, run["critic_weights"].values[row], strict=True):
        load_vector(q, w)
    n = int(ds["n_samples"][0])
    x, u = ds["sample_state"][0, :n], ds["sample_action"][0, :n]
    for i in range(n):
        env.state, env.steps = x[i].copy(), 0
        obs = (x[i] / env.obs_divisor).astype(np.float32)
        a, _ = model.predict(obs, deterministic=True)
        np.testing.assert_allclose(u[i], a, atol=1e-5)
        obs, r1, term, _, _ = env.step(u[i])
        q = r1
        if not term:
            a2, _ = model.predict(obs, deterministic=True)
            q += 0.99 * env.step(a2)[1]
        assert ds["Q"][0, i] == pytest.approx(q, rel=1e-4, abs=1e-6)
    obs = torch.as_tensor(x / env.obs_divisor, dtype=torch.float32)
    with torch.no_grad():
        heads = model.critic(obs, torch.as_tensor(u, dtype=torch.float32))
    for j, head in enumerate(heads):
        np.testing.assert_allclose(ds["Q_head"][0, j, :n], head.numpy()[:, 0], rtol=1e-5, atol=1e-5)  # fmt: skip


def test_the_true_gradient_is_stable_to_halving_h(configured_run):
    ds = offpolicy_truth_data(configured_run, samples=16)
    assert ds.attrs["horizon"] > 1000  # gamma 0.99 to tol 1e-8: the full truth
    finite = np.isfinite(ds["true_signal"][0])
    assert finite.mean() > 0.5
    assert ds["halving_change"][0] < 1e-3
    assert ds["truncation_bound"][0] < 1e-5
    assert ds["pearson"].shape == (1, 2) and ds["signal_agreement"].shape == (1, 2, 3)


def test_an_environment_that_cannot_be_set_to_a_state_is_refused_by_name(
    sac_spacecraft_300, tmp_path, monkeypatch, capsys
):
    path, _ = sac_spacecraft_300

    def no_rollout(*args, **kwargs):
        raise AssertionError("a rollout ran before the refusal")

    monkeypatch.setattr(offpolicy, "gym_rollouts", no_rollout)
    pendulum = _run_copy(path, tmp_path / "pendulum.nc", env_id="Pendulum-v1", config=None)
    with pytest.raises(CriticLandscapeError, match="Pendulum-v1 cannot be set to a given state"):
        offpolicy_truth_data(pendulum)
    with pytest.raises(CriticLandscapeError, match="Pendulum-v1 cannot be set to a given state"):
        offpolicy_truth_data(path, env=gym.make("Pendulum-v1"))
    out = tmp_path / "x.nc"
    assert cli(["truth", "--run", str(pendulum), "--out", str(out)]) == 2
    assert "Pendulum-v1 cannot be set to a given state" in capsys.readouterr().err
    assert not out.exists()
    # the fixture's own file names no environment: refused too, unless it is given
    with pytest.raises(CriticLandscapeError, match="unknown cannot be set to a given state"):
        offpolicy_truth_data(path)
    with pytest.raises(CriticLandscapeError, match="episode 99 has no replay batch"):
        offpolicy_truth_data(path, env=spacecraft_env(), episode=99)


def test_the_command_writes_the_offpolicy_truth_file(configured_run, tmp_path, capsys):
    out = tmp_path / "T.nc"
    assert cli(["truth", "--run", str(configured_run), "--samples", "6", "--episode", "mid,final",
                "--out", str(out)]) == 0  # fmt: skip
    summary = json.loads(capsys.readouterr().out)
    ds = read_file(out, "offpolicy_truth")
    assert summary["heads"] == ["q1", "q2"] and summary["n_samples"] == [6] * len(ds["episode"])
    assert ds.attrs["algorithm"] == "sac" and ds.attrs["batch"] == "replay"
    assert np.all(np.isfinite(ds["Q"])) and np.all(np.isfinite(ds["Q_head"]))
    assert cli(["truth", "--run", str(configured_run), "--batch", "probe",
                "--out", str(tmp_path / "x.nc")]) == 2  # fmt: skip
    assert "--batch probe/onpolicy" in capsys.readouterr().err
    assert not (tmp_path / "x.nc").exists()
