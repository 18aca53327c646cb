"""Off-policy runs (docs/offpolicy.md): the gymnasium environments, CriticRecorder on SAC, TD3 and
DDPG, the replay-batch landscapes per head and of the heads' mean, and bad input refused by name.

Every SB3 run here is tiny (16 x 16 networks, a few hundred steps), so the file runs in well
under a minute on one core.
"""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
import torch
import xarray as xr
from gymnasium.utils.env_checker import check_env
from helpers.offpolicy import KW, learn, spacecraft_env
from stable_baselines3 import DDPG, PPO, SAC, TD3

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import StackSpec, load_vector, torch_module
from critic_landscape.cli.main import main as cli
from critic_landscape.envs.gym_envs import (
    CARTPOLE_ID,
    SPACECRAFT_ID,
    CartPoleEnv,
    SpacecraftAttitudeEnv,
)
from critic_landscape.envs.systems import (
    cartpole_params,
    cartpole_rk4,
    spacecraft_params,
    spacecraft_reward,
    spacecraft_step,
)
from critic_landscape.landscape.run_landscape import landscape_data_from_run_file
from critic_landscape.sb3 import CriticRecorder
from critic_landscape.settings.adhdp import resolve_settings


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


# --- environments --------------------------------------------------------------------------------


@pytest.mark.parametrize("make", [spacecraft_env, lambda: CartPoleEnv(control_period=0.04)])
def test_environments_pass_gymnasiums_checker(make):
    check_env(make(), skip_render_check=True)


def test_registered_ids_make_the_environments():
    for env_id, cls in ((SPACECRAFT_ID, SpacecraftAttitudeEnv), (CARTPOLE_ID, CartPoleEnv)):
        env = gym.make(env_id)
        assert isinstance(env.unwrapped, cls)
        assert env.action_space.low.tolist() == [-1.0] * env.action_space.shape[0]
        assert env.action_space.high.tolist() == [1.0] * env.action_space.shape[0]


def test_spacecraft_env_integrates_the_adhdp_dynamics_over_its_control_period():
    settings = resolve_settings("spacecraft")
    env = SpacecraftAttitudeEnv(settings, control_period=0.05, torque_scale=0.3)
    obs, info = env.reset(seed=0)
    a = np.array([0.5, -0.25, 1.0], dtype=np.float32)
    obs, reward, term, trunc, info = env.step(a)
    p = spacecraft_params({**settings, "torque_scale": 0.3})
    x = np.asarray(settings["initial_state"], float)
    M = 0.3 * a.astype(float)
    for _ in range(5):
        x = spacecraft_step(x, M, p)
    np.testing.assert_array_equal(info["state"], x)
    assert len(info["substep_states"]) == 5
    assert reward == pytest.approx(-float(spacecraft_reward(x, M, p)), rel=1e-15)
    assert not term and not trunc


def test_cartpole_env_is_the_continuous_force_version_of_the_same_dynamics():
    settings = resolve_settings("cartpole")
    env = CartPoleEnv(settings, control_period=0.04)
    env.reset(seed=0)
    _, reward, term, _, info = env.step(np.array([0.3], np.float32))
    x = np.zeros(4)
    p = cartpole_params(settings)
    for _ in range(2):
        x = cartpole_rk4(x, 10.0 * float(np.float32(0.3)), p)
    np.testing.assert_array_equal(info["state"], x)
    assert reward == 0.0 and not term


def test_state_limit_terminates_with_the_penalty_and_the_horizon_truncates():
    env = spacecraft_env(failure_penalty=7.0)
    env.reset(seed=1)
    for _ in range(2000):
        _, r, term, trunc, _ = env.step(np.ones(3, np.float32))
        if term or trunc:
            break
    assert term and not trunc and r == -7.0
    env = spacecraft_env()
    env.reset(seed=1)
    steps = 0
    while True:
        steps += 1
        _, _, term, trunc, _ = env.step(np.zeros(3, np.float32))
        if term or trunc:
            break
    assert trunc and not term and steps == 500 * 0.01 / 0.05


def test_a_control_period_off_the_integration_grid_is_refused():
    with pytest.raises(CriticLandscapeError, match="whole number of dt"):
        SpacecraftAttitudeEnv(control_period=0.015)


# --- the recorder --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sac_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("sac") / "run.nc"
    model, cb = learn(SAC, path, steps=500, snapshot_episodes=[2])
    return path, model, cb


def test_recorder_writes_the_offpolicy_run_schema(sac_run):
    path, model, _ = sac_run
    ds = xr.open_dataset(path)
    assert ds.attrs["critic_landscape_kind"] == "offpolicy_run"
    assert ds.attrs["algorithm"] == "sac"
    assert list(ds["critic"].values) == ["q1", "q2"]
    E = ds.sizes["episode"]
    spec = StackSpec(**json.loads(ds.attrs["critic_spec"]))
    assert spec.sizes == (9, 16, 16, 1)
    assert ds["critic_weights"].shape == (E, 2, spec.head_params)
    assert ds["target_critic_weights"].shape == (E, 2, spec.head_params)
    assert ds["actor_weights"].shape[0] == E
    recorded = json.loads(ds.attrs["recorded_episodes"])
    assert recorded == sorted({2, E // 2, E})
    for ep in recorded:
        assert int((ds["replay_episode"] == ep).sum()) == 48
    # The episodes' steps add up to the training's (an episode may still run at the end).
    assert ds["episode_timesteps"].values[-1] == ds["episode_length"].values.sum()
    assert ds["episode_timesteps"].values[-1] <= model.num_timesteps


def test_recorder_does_not_change_training(sac_spacecraft_300):
    _, on = sac_spacecraft_300  # learn(SAC, path): the recorder on
    off, _ = learn(SAC, None, recorder=False)
    for p, q in zip(on.policy.parameters(), off.policy.parameters(), strict=True):
        assert torch.equal(p, q)


def test_same_seed_same_file(tmp_path, sac_run):
    learn(SAC, tmp_path / "b.nc", steps=500, snapshot_episodes=[2])
    a, b = xr.open_dataset(sac_run[0]), xr.open_dataset(tmp_path / "b.nc")
    xr.testing.assert_identical(a.drop_attrs(), b.drop_attrs())


def test_stack_spec_module_reproduces_the_sb3_heads(sac_run):
    _, model, _ = sac_run
    spec = StackSpec((9, 16, 16, 1), "relu")
    obs = torch.randn(7, 6)
    act = torch.rand(7, 3) * 2 - 1
    sb3 = model.critic(obs, act)
    twin = torch_module(StackSpec(spec.sizes, "relu", heads=2), torch.float32)
    flat = torch.cat(
        [torch.nn.utils.parameters_to_vector(q.parameters()) for q in model.critic.q_networks]
    )
    load_vector(twin, flat.detach().numpy())
    x = torch.cat([obs, act], 1)
    rows = torch.cat([torch.cat([x, torch.full((7, 1), h)], 1) for h in (1, 0)])  # q2 rows first
    out = twin(rows).reshape(2, 7)
    torch.testing.assert_close(out[1], sb3[0].reshape(-1), rtol=0, atol=1e-6)
    torch.testing.assert_close(out[0], sb3[1].reshape(-1), rtol=0, atol=1e-6)


@pytest.mark.parametrize("algo", [TD3, DDPG])
def test_td3_and_ddpg_targets_match_a_hand_computation(tmp_path, algo):
    path = tmp_path / "run.nc"
    model, _ = learn(algo, path, steps=250)
    ds = xr.open_dataset(path)
    ep = int(ds.attrs["final_episode"])
    rows = ds["replay_episode"].values == ep
    spec = StackSpec(**json.loads(ds.attrs["critic_spec"]))
    heads = ds.sizes["critic"]
    targ = torch_module(spec, torch.float64)
    qs = []
    actor = model.actor_target
    torch.nn.utils.vector_to_parameters(
        torch.as_tensor(ds["target_actor_weights"].values[ep - 1]), actor.parameters()
    )
    s2 = torch.as_tensor(ds["replay_next_obs"].values[rows])
    torch.manual_seed(5 + ep)  # the recorder's draw for this batch
    with torch.no_grad():
        a2 = actor(s2)
        if algo is TD3:
            noise = (torch.randn_like(a2) * model.target_policy_noise).clamp(
                -model.target_noise_clip, model.target_noise_clip
            )
            a2 = (a2 + noise).clamp(-1, 1)
        for j in range(heads):
            load_vector(targ, ds["target_critic_weights"].values[ep - 1, j])
            qs.append(targ(torch.cat([s2, a2], 1).double()).reshape(-1).numpy())
    r = ds["replay_reward"].values[rows]
    d = ds["replay_done"].values[rows]
    y = r + model.gamma * (1 - d) * np.min(qs, axis=0)
    assert heads == (2 if algo is TD3 else 1)
    np.testing.assert_allclose(ds["replay_target"].values[rows], y, rtol=1e-5, atol=1e-6)


def test_a_model_without_a_q_critic_is_refused_by_name(tmp_path):
    model = PPO("MlpPolicy", spacecraft_env(), n_steps=64, batch_size=32, device="cpu")
    with pytest.raises(CriticLandscapeError, match="PPO has no Q critic"):
        model.learn(64, callback=CriticRecorder(tmp_path / "x.nc"))
    assert not (tmp_path / "x.nc").exists()


def test_bad_recorder_keywords_are_refused():
    with pytest.raises(CriticLandscapeError, match="replay_batch"):
        CriticRecorder("x.nc", replay_batch=0)
    with pytest.raises(CriticLandscapeError, match="snapshot episodes"):
        CriticRecorder("x.nc", snapshot_episodes=[0])


# --- landscapes of off-policy runs --------------------------------------------------------------


def test_mean_landscape_is_the_mean_of_the_head_landscapes_on_the_joint_plane(sac_run):
    path = sac_run[0]
    mean = landscape_data_from_run_file(path, "pca", "final", resolution=7).to_xarray()
    assert mean.attrs["head"] == "mean" and mean.attrs["td_form"] == "replay"
    np.testing.assert_allclose(mean["loss"], mean["head_loss"].mean("critic"), rtol=1e-14)
    # The file's twin critic recomputes the stored mean: the path loss at the centre episode.
    ep = int(mean.attrs["reference_episode"])
    assert float(mean["path_loss"].sel(episode=ep)) == pytest.approx(
        float(mean.attrs["loss_center"]), rel=1e-12
    )
    for j, head in enumerate(("q1", "q2")):
        one = landscape_data_from_run_file(path, "random", "final", resolution=7, head=head)
        # the head's own loss at its episode-end weights equals its slice of the joint centre
        assert float(one.attrs["loss_center"]) == pytest.approx(
            float(mean["head_loss"].isel(critic=j, alpha=3, beta=3)), rel=1e-12
        )


def test_hessian_plane_of_a_head_from_lanczos(sac_run):
    ds = landscape_data_from_run_file(sac_run[0], "hessian", "final", resolution=5, head="q1")
    assert ds.attrs["hessian_method"] == "lanczos"
    lam = np.asarray(ds.attrs["hessian_top_eigenvalues"])
    h = ds["plane_hessian"]
    np.testing.assert_allclose(np.diag(h), lam, rtol=1e-6)


def test_an_unknown_head_and_an_adhdp_run_with_a_head_are_refused_by_name(sac_run, tmp_path):
    with pytest.raises(CriticLandscapeError, match="unknown head 'q3'.*q1, q2, mean"):
        landscape_data_from_run_file(sac_run[0], "pca", head="q3")
    from helpers.runs import write_run_dataset

    adhdp = write_run_dataset(tmp_path / "adhdp.nc", model="spacecraft", episodes=4, steps=20)
    with pytest.raises(CriticLandscapeError, match="ADHDP run with one critic: head 'q2'"):
        landscape_data_from_run_file(adhdp, "pca", head="q2")
    ds = xr.open_dataset(sac_run[0])
    recorded = json.loads(ds.attrs["recorded_episodes"])
    missing = next(e for e in ds["episode"].values.tolist() if e not in recorded)
    with pytest.raises(CriticLandscapeError, match=f"episode {missing} has no replay batch"):
        landscape_data_from_run_file(sac_run[0], "pca", episode=missing)


def test_cli_landscape_of_a_recorded_sb3_run(sac_run, tmp_path, capsys):
    out = tmp_path / "l.nc"
    args = ["landscape", "--run", str(sac_run[0]), "--projection", "pca", "--out", str(out)]
    assert cli([*args, "--resolution", "5"]) == 0
    assert xr.open_dataset(out).attrs["critic_landscape_kind"] == "landscape"
    assert cli([*args, "--head", "qq"]) == 2
    assert "unknown head 'qq'" in capsys.readouterr().err


# --- settings ------------------------------------------------------------------------------------


def test_offpolicy_settings_are_checked_by_name():
    def sac(**kw):
        return resolve_settings(
            "s", {"systems": {"s": {"model": "spacecraft", "algorithm": "sac", **kw}}}
        )

    s = sac(control_period=0.1)
    assert s["algorithm"] == "sac" and "lr_critic" not in s and s["gamma"] == 0.99
    with pytest.raises(CriticLandscapeError, match="'lr_critic' are ADHDP's"):
        sac(lr_critic=0.1)
    with pytest.raises(CriticLandscapeError, match="control_period"):
        sac(control_period=0.015)
    with pytest.raises(CriticLandscapeError, match="not finite|finite"):
        sac(learning_rate=float("nan"))
    with pytest.raises(CriticLandscapeError, match="'net_arch' are for the off-policy"):
        resolve_settings("s", {"systems": {"s": {"model": "spacecraft", "net_arch": [8]}}})
    # ADHDP systems' settings are unchanged by the off-policy keys' existence
    assert "algorithm" not in resolve_settings("spacecraft")


def test_the_landscape_of_an_offpolicy_run_loads_no_stable_baselines3(sac_run):
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from critic_landscape.landscape.run_landscape import landscape_data_from_run_file\n"
        f"landscape_data_from_run_file({str(sac_run[0])!r}, 'pca', resolution=3)\n"
        "print(sorted(m for m in ('stable_baselines3', 'gymnasium', 'numba') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_readme_example_on_a_gymnasium_task(tmp_path):
    """README's example (Pendulum-v1, shorter and smaller): record, then the CLI's landscape."""
    model = SAC(
        "MlpPolicy",
        gym.make("Pendulum-v1"),
        seed=0,
        learning_starts=50,
        batch_size=32,
        policy_kwargs={"net_arch": [16, 16]},
        device="cpu",
    )
    model.learn(450, callback=CriticRecorder(tmp_path / "run.nc", replay_batch=64))
    run = xr.open_dataset(tmp_path / "run.nc")
    assert run.attrs["env_id"] == "Pendulum-v1" and run.sizes["episode"] == 2
    out = tmp_path / "L.nc"
    args = ["landscape", "--run", str(tmp_path / "run.nc"), "--projection", "random"]
    assert cli([*args, "--out", str(out), "--resolution", "5"]) == 0
    assert cli(["indices", str(out)]) == 0


def test_a_diverged_agent_is_recorded_up_to_its_last_finite_episode(tmp_path):
    """NaN weights stop SB3 with a ValueError (torch's Normal refuses them): the run is data."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Poison(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps == 250:  # within episode 3 (100 control steps each)
                with torch.no_grad():
                    for p in self.model.critic.parameters():
                        p.fill_(float("nan"))
            return True

    path = tmp_path / "run.nc"
    model = SAC("MlpPolicy", spacecraft_env(), seed=0, policy_kwargs={"net_arch": [16, 16]}, **KW)
    recorder = CriticRecorder(path, replay_batch=32)
    with pytest.raises(ValueError):
        model.learn(600, callback=[recorder, Poison()])
    recorder.finish(diverged=True)
    ds = xr.open_dataset(path)
    assert int(ds.attrs["diverged"]) == 1
    final = int(ds.attrs["final_episode"])
    assert np.all(np.isfinite(ds["critic_weights"].sel(episode=final)))
    assert final == 2 and ds.sizes["episode"] >= 2
    ds.close()
    mean = landscape_data_from_run_file(path, "pca", "final", resolution=5)
    assert np.isfinite(mean.attrs["loss_center"])


def test_a_dict_observation_space_is_refused_by_name(tmp_path):
    env = spacecraft_env()
    space = gym.spaces.Dict({"x": env.observation_space})
    wrapped = gym.wrappers.TransformObservation(env, lambda o: {"x": o}, space)
    model = SAC("MultiInputPolicy", wrapped, learning_starts=5, batch_size=8, device="cpu")
    with pytest.raises(CriticLandscapeError, match="Box observation space, not Dict"):
        model.learn(10, callback=CriticRecorder(tmp_path / "x.nc"))


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_actor_bias_false_gives_exactly_zero_action_at_the_target_after_training(algo):
    from critic_landscape.sb3.training import actor_mean_layers, build_model

    settings = resolve_settings(
        "s",
        {
            "systems": {
                "s": {
                    "model": "spacecraft",
                    "algorithm": algo,
                    "control_period": 0.1,
                    "max_steps": 100,
                    "net_arch": [16, 16],
                    "learning_starts": 20,
                    "actor_bias": False,
                }
            }
        },
    )
    model = build_model(settings, seed=0)
    layers = actor_mean_layers(model)
    assert len(layers) == (3 if algo == "sac" else 6)  # TD3: the actor and its target
    before = layers[0].weight.detach().clone()
    model.learn(200)
    assert not torch.equal(layers[0].weight, before)  # the weights learn, the biases stay 0
    zero_obs = np.zeros(model.observation_space.shape, np.float32)
    action, _ = model.predict(zero_obs, deterministic=True)
    assert np.all(action == 0.0)
    assert all(not torch.any(layer.bias) for layer in layers)
    # with biases (the default) the action at the target is not 0
    biased = build_model({**settings, "actor_bias": True}, seed=0)
    biased.learn(200)
    assert np.any(biased.predict(zero_obs, deterministic=True)[0] != 0.0)


def test_the_trainer_leaves_no_sb3_log_folder(tmp_path, monkeypatch):
    """SB3's default logger makes an empty SB3-<time> folder in the temp directory at every
    learn(); the pipeline's models log nowhere."""
    import tempfile

    from critic_landscape.sb3.training import build_model

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    settings = resolve_settings(
        "s",
        {
            "systems": {
                "s": {
                    "model": "spacecraft",
                    "algorithm": "sac",
                    "control_period": 0.1,
                    "max_steps": 20,
                    "net_arch": [8],
                    "learning_starts": 10,
                }
            }
        },
    )
    build_model(settings, seed=0).learn(30)
    assert [p.name for p in tmp_path.glob("SB3-*")] == []
