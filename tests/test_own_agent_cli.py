"""A user's own SB3 agent through the CLI (docs/own_agent.md): from-sb3 checkpoints give the
recorder's landscapes, plot draws any landscape file, evaluate --env-id, the algorithms' actor
landscapes, refusals by name, the dense-Hessian size check and the Lanczos mode, the grid memory
check, and the parser's help and choices. Tiny agents (16 x 16), 800 steps of Pendulum-v1."""

from __future__ import annotations

import argparse
import json

import gymnasium as gym
import numpy as np
import pytest
import torch
import xarray as xr
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.callbacks import CheckpointCallback

from critic_landscape.cli.main import build_parser
from critic_landscape.cli.main import main as cli
from critic_landscape.curvature import lanczos
from critic_landscape.sb3 import CriticRecorder


def opened(path):
    """A NetCDF file loaded into memory and closed (HDF5 must not hold a file a later step
    rewrites)."""
    with xr.open_dataset(path) as ds:
        return ds.load()


KW = dict(learning_starts=50, batch_size=32, device="cpu", seed=0)


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def train(algo, tmp, steps=800):
    model = algo("MlpPolicy", gym.make("Pendulum-v1"), policy_kwargs={"net_arch": [16, 16]}, **KW)
    rec = CriticRecorder(tmp / "run.nc", replay_batch=64, seed=3)
    ckpt = CheckpointCallback(200, str(tmp / "ckpt"), name_prefix="agent")
    model.learn(steps, callback=[rec, ckpt])
    model.save_replay_buffer(tmp / "rb.pkl")
    return model


@pytest.fixture(scope="module")
def sac_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sac")
    return tmp, train(SAC, tmp)


@pytest.fixture(scope="module")
def td3_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("td3")
    return tmp, train(TD3, tmp, steps=600)


def at_final(model, run):
    """The model holding the run's final actor and Q heads (the model itself took one more
    gradient step after the last episode ended); the final entropy coefficient."""
    from critic_landscape.adhdp.networks import load_vector

    ds = opened(run)
    load_vector(model.actor, ds["actor_weights"].values[-1])
    for q, w in zip(model.critic.q_networks, ds["critic_weights"].values[-1], strict=True):
        load_vector(q, w)
    return float(ds["entropy_coefficient"].values[-1])


def landscape(run, out, *extra):
    args = ["landscape", "--run", str(run), "--out", str(out), "--resolution", "7", *extra]
    assert cli(args) == 0
    return opened(out)


@pytest.mark.parametrize("algo_run", ["sac_run", "td3_run"])
def test_from_sb3_checkpoints_give_the_recorders_landscapes(algo_run, request, tmp_path):
    tmp, _ = request.getfixturevalue(algo_run)
    out = tmp_path / "ck.nc"
    assert cli(["from-sb3", str(tmp / "ckpt"), "--replay-buffer", str(tmp / "rb.pkl"),
                "--replay-batch", "64", "--seed", "3", "--out", str(out)]) == 0  # fmt: skip
    rec, ck = opened(tmp / "run.nc"), opened(out)
    assert ck["episode"].values.tolist() == rec["episode"].values.tolist()
    for name in ("critic_weights", "target_critic_weights", "actor_weights", "replay_target"):
        np.testing.assert_array_equal(ck[name].values, rec[name].values)
    for extra in (["--projection", "pca"], ["--projection", "random", "--head", "q1"]):
        a = landscape(tmp / "run.nc", tmp_path / "a.nc", *extra)
        b = landscape(out, tmp_path / "b.nc", *extra)
        np.testing.assert_allclose(b["loss"].values, a["loss"].values, rtol=1e-10, atol=0)


def test_plot_draws_sb3_critic_and_actor_landscapes_and_adhdp_ones(sac_run, tmp_path):
    from helpers.runs import write_run_dataset

    tmp, _ = sac_run
    critic = landscape(tmp / "run.nc", tmp_path / "L.nc", "--projection", "pca")
    assert critic.attrs["head"] == "mean"
    assert cli(["actor-landscape", "--run", str(tmp / "run.nc"), "--projection", "pca",
                "--resolution", "7", "--out", str(tmp_path / "A.nc")]) == 0  # fmt: skip
    adhdp_run = write_run_dataset(tmp_path / "adhdp.nc", model="cartpole", episodes=8, steps=30)
    landscape(adhdp_run, tmp_path / "adhdp_L.nc", "--projection", "pca")
    for name, interactive in (("L", ["--interactive"]), ("A", []), ("adhdp_L", [])):
        out = tmp_path / f"fig_{name}"
        assert cli(["plot", str(tmp_path / f"{name}.nc"), "--out", str(out), *interactive]) == 0
        for png in ("contour.png", "surface.png"):
            assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "plotly" in (tmp_path / "fig_L" / "surface.html").read_text()[:2_000_000]


def test_plot_refuses_a_file_that_is_no_landscape(sac_run, tmp_path, capsys):
    tmp, _ = sac_run
    assert cli(["plot", str(tmp / "run.nc"), "--out", str(tmp_path / "f")]) == 2
    assert "lacks required variable" in capsys.readouterr().err
    assert not (tmp_path / "f").exists()


def test_evaluate_rolls_the_final_actor_out_on_a_gymnasium_env(sac_run, capsys):
    tmp, model = sac_run
    assert cli(["evaluate", "--run", str(tmp / "run.nc"), "--env-id", "Pendulum-v1",
                "--episodes", "2"]) == 0  # fmt: skip
    record = json.loads(capsys.readouterr().out)
    assert record["env_id"] == "Pendulum-v1" and len(record["returns"]) == 2
    # the same rollout by the trained model itself, holding the recorded final actor (the
    # model took one more gradient step after the last episode ended)
    at_final(model, tmp / "run.nc")
    env = gym.make("Pendulum-v1")
    obs, _ = env.reset(seed=0)
    total, done = 0.0, False
    while not done:
        obs, r, term, trunc, _ = env.step(model.predict(obs, deterministic=True)[0])
        total, done = total + float(r), term or trunc
    assert record["returns"][0] == pytest.approx(total, rel=1e-12)


def test_sac_actor_loss_is_sb3s_own_at_the_centre(sac_run, tmp_path):
    tmp, model = sac_run
    out = tmp_path / "A.nc"
    assert cli(["actor-landscape", "--run", str(tmp / "run.nc"), "--projection", "random",
                "--resolution", "3", "--out", str(out)]) == 0  # fmt: skip
    ds = opened(out)
    alpha = at_final(model, tmp / "run.nc")
    obs = torch.as_tensor(ds["actor_input"].values, dtype=torch.float32)
    eps = torch.as_tensor(ds["actor_noise"].values, dtype=torch.float32)
    with torch.no_grad():
        mean, log_std, _ = model.actor.get_action_dist_params(obs)
        gauss = mean + torch.exp(log_std) * eps
        act = torch.tanh(gauss)
        dist = model.actor.action_dist.proba_distribution(mean, log_std)
        log_prob = dist.log_prob(act, gauss)
        q = torch.cat(model.critic(obs, act), dim=1).min(dim=1).values
        expected = float((alpha * log_prob - q).mean())
    assert float(ds["loss"].values[1, 1]) == pytest.approx(expected, rel=1e-5)


def test_td3_actor_loss_is_minus_q1_of_the_deterministic_action(td3_run, tmp_path):
    tmp, model = td3_run
    out = tmp_path / "A.nc"
    assert cli(["actor-landscape", "--run", str(tmp / "run.nc"), "--projection", "filter",
                "--resolution", "3", "--out", str(out)]) == 0  # fmt: skip
    ds = opened(out)
    at_final(model, tmp / "run.nc")
    obs = torch.as_tensor(ds["actor_input"].values, dtype=torch.float32)
    with torch.no_grad():
        expected = -float(model.critic.q1_forward(obs, model.actor(obs)).mean())
    assert float(ds["loss"].values[1, 1]) == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize("command", ["evolution", "trajectory", "state-td"])
def test_subcommands_without_the_data_refuse_an_offpolicy_run_by_name(sac_run, tmp_path, capsys, command):  # fmt: skip
    tmp, _ = sac_run
    assert cli([command, "--run", str(tmp / "run.nc"), "--out", str(tmp_path / "x.nc")]) == 2
    err = capsys.readouterr().err
    assert "is an off-policy run file" in err and command in err
    assert not (tmp_path / "x.nc").exists()


def test_curvature_refuses_a_dense_hessian_above_the_size_and_offers_lanczos(sac_run, tmp_path, capsys, monkeypatch):  # fmt: skip
    tmp, _ = sac_run
    land = tmp_path / "L.nc"
    landscape(tmp / "run.nc", land, "--projection", "pca")
    dense = tmp_path / "dense.json"
    assert cli(["curvature", "--run", str(land), "--projections", "pca", "--out", str(dense)]) == 0
    monkeypatch.setattr(lanczos, "DENSE_HESSIAN_MAX_PARAMS", 100)
    assert cli(["curvature", "--run", str(land), "--out", str(tmp_path / "no.json")]) == 2
    err = capsys.readouterr().err
    assert "GB" in err and "--method lanczos" in err and "P = 738" in err
    out = tmp_path / "lz.json"
    assert cli(["curvature", "--run", str(land), "--method", "lanczos", "--top-k", "3",
                "--quiet", "--out", str(out)]) == 0  # fmt: skip
    lz, full = json.loads(out.read_text()), json.loads(dense.read_text())
    top = abs(full["eigenvalues"][0])
    np.testing.assert_allclose(lz["eigenvalues"], full["eigenvalues"][:3], rtol=0, atol=1e-8 * top)
    assert lz["plane"]["captured_fraction"] == pytest.approx(
        full["planes"]["pca"]["captured_fraction"], rel=1e-8
    )
    # an off-policy run file directly: the final episode's mean-of-heads loss
    assert cli(["curvature", "--run", str(tmp / "run.nc"), "--method", "lanczos", "--quiet",
                "--top-k", "2", "--out", str(tmp_path / "run_lz.json")]) == 0  # fmt: skip
    assert json.loads((tmp_path / "run_lz.json").read_text())["eigenvalues"] == pytest.approx(
        lz["eigenvalues"][:2], rel=1e-8
    )


def test_a_grid_too_large_for_memory_is_refused_by_name_before_any_work(sac_run, tmp_path, capsys):  # fmt: skip
    tmp, _ = sac_run
    out = tmp_path / "L.nc"
    args = ["landscape", "--run", str(tmp / "run.nc"), "--projection", "pca", "--out", str(out)]
    assert cli([*args, "--resolution", "100001"]) == 2
    err = capsys.readouterr().err
    assert "100001 x 100001 grid needs about 320.0 GB" in err and "--resolution" in err
    assert not out.exists()


def test_every_option_has_help_and_fixed_values_are_choices():
    parser = build_parser()
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    fixed = {"--projection", "--td-form", "--engine", "--method", "--scale", "--format"}
    for name, sub in [("critic-landscape", parser), *subs.choices.items()]:
        for action in sub._actions:
            if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            label = action.option_strings[0] if action.option_strings else action.dest
            assert action.help, f"{name} {label} has no help text"
            if fixed & set(action.option_strings):
                assert action.choices, f"{name} {label} takes fixed values but has no choices="


def test_the_core_runs_without_stable_baselines3_and_gymnasium(tmp_path):
    """The core install (no sb3 extra): the CLI, ADHDP landscapes and the loop recorder import
    and run with both packages unimportable; an SB3 subcommand says which extra it needs."""
    import subprocess
    import sys
    import textwrap

    from helpers.runs import write_run_dataset

    run = write_run_dataset(tmp_path / "run.nc", model="cartpole", episodes=6, steps=20)
    code = textwrap.dedent(f"""
        import sys
        sys.modules["stable_baselines3"] = None
        sys.modules["gymnasium"] = None
        import critic_landscape.loop_recorder
        from critic_landscape.cli.main import main
        assert main(["landscape", "--run", {str(run)!r}, "--projection", "pca",
                     "--resolution", "5", "--out", {str(tmp_path / "L.nc")!r}]) == 0
        assert main(["from-sb3", {str(tmp_path)!r}, "--out", {str(tmp_path / "x.nc")!r}]) == 2
    """)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "pip install 'critic-landscape[sb3]'" in done.stderr


def test_threads_are_asked_for_and_a_bad_count_is_refused(monkeypatch, capsys):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    assert cli(["--threads", "0", "indices", "x.nc"]) == 2
    assert "--threads must be >= 1" in capsys.readouterr().err
    before = torch.get_num_threads()
    try:
        assert cli(["--threads", "2", "indices", "missing.nc"]) == 2  # the file is refused after
        assert torch.get_num_threads() == 2
        import os

        assert os.environ["OMP_NUM_THREADS"] == "2"
    finally:
        torch.set_num_threads(before)


def test_progress_bars_only_for_long_work_and_never_when_quiet(monkeypatch):
    from critic_landscape.landscape.torch_engine import QUIET_ENV, progress_bar

    monkeypatch.delenv(QUIET_ENV, raising=False)
    assert progress_bar(10, 1e3).disable  # short work: no bar
    monkeypatch.setenv(QUIET_ENV, "1")
    assert progress_bar(2601, 1e12).disable  # --quiet
