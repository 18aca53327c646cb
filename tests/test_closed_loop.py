"""The closed-loop study (docs/closed_loop.md): known answers of the linearisation (a linear
plant with a linear law, the spacecraft under its PD baseline), of the region of attraction (the
PD baseline holds every start, a constant-force cart-pole none), closed form against central
differences, the compiled actor against the flat layout's forward, the file and the refusals."""

from __future__ import annotations

import json

import netCDF4
import numpy as np
import pytest

from critic_landscape.adhdp.networks import MLPSpec, flatten, forward
from critic_landscape.adhdp.setup import actor_spec
from critic_landscape.cli.main import main as cli
from critic_landscape.closed_loop.closed_loop_file import closed_loop_data_from_run_file
from critic_landscape.closed_loop.derivatives import (
    actor_jacobian,
    spacecraft_period,
    spacecraft_period_jacobian,
    spacecraft_step_jacobian,
)
from critic_landscape.closed_loop.linearise import (
    central_difference_jacobian,
    closed_loop_jacobian,
    closed_loop_map,
    lqr_gain,
    spectrum,
)
from critic_landscape.closed_loop.measure import (
    actor_law,
    actor_torque,
    linear_law,
    lqr_yardstick,
    pd_gain,
    region_of_attraction,
    spacecraft_loop,
    wilson_interval,
)
from critic_landscape.closed_loop.rollouts import actor_layout, actor_output
from critic_landscape.closed_loop.starts import CLOSED_LOOP_DEFAULTS, initial_states
from critic_landscape.envs.systems import initial_state, spacecraft_step, system_params
from critic_landscape.files.contracts import KIND_ATTR
from critic_landscape.files.ncfile import read_file
from critic_landscape.settings.adhdp import resolve_settings


def _spread(settings):
    d = CLOSED_LOOP_DEFAULTS[settings["model"]]
    return initial_states(settings, d["starts"], d["spread"], d["seed"])


def _trained_like_actor(spec: MLPSpec, seed: int) -> np.ndarray:
    """Weights of the size a trained actor has (O(1), not saturating everywhere)."""
    return np.random.default_rng(seed).normal(scale=0.7, size=spec.n_params)


def test_a_linear_plant_under_a_linear_law_closes_to_a_minus_bk_exactly():
    rng = np.random.default_rng(0)
    A, B, K = rng.normal(size=(4, 4)), rng.normal(size=(4, 2)), rng.normal(size=(2, 4))
    plant = lambda x, a: A @ x + B @ a  # noqa: E731
    policy = lambda x: -K @ x  # noqa: E731
    x = rng.normal(size=4)
    DF = closed_loop_jacobian(lambda x, a: (A, B), policy, lambda x: -K, x)
    np.testing.assert_array_equal(DF, A - B @ K)
    fd = central_difference_jacobian(closed_loop_map(plant, policy), x)
    np.testing.assert_allclose(fd, A - B @ K, rtol=0, atol=1e-8)
    eig, radius = spectrum(DF)
    assert radius == pytest.approx(np.max(np.abs(np.linalg.eigvals(A - B @ K))), rel=1e-12)
    assert np.all(np.diff(np.abs(eig)) <= 1e-12)  # by decreasing modulus


def test_the_lqr_gain_satisfies_the_riccati_equation_and_stabilizes():
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.005], [0.1]])
    K, radius = lqr_gain(A, B, np.eye(2), np.eye(1))
    # the optimal gain is a fixed point of the Riccati iteration that defines it
    P = np.eye(2)
    for _ in range(5000):
        Kp = np.linalg.solve(np.eye(1) + B.T @ P @ B, B.T @ P @ A)
        P = np.eye(2) + A.T @ P @ (A - B @ Kp)
    np.testing.assert_allclose(K, Kp, rtol=1e-9)
    assert radius < 1.0


def test_the_spacecraft_step_jacobian_in_closed_form_matches_central_differences():
    s = resolve_settings("spacecraft")
    p = system_params(s)
    rng = np.random.default_rng(1)
    for _ in range(5):
        x, M = rng.uniform(-0.8, 0.8, 6), rng.uniform(-1, 1, 3)
        jx, jm = spacecraft_step_jacobian(x, M, p)
        fx = central_difference_jacobian(lambda y, M=M: spacecraft_step(y, M, p), x)
        fm = central_difference_jacobian(lambda m, x=x: spacecraft_step(x, m, p), M)
        np.testing.assert_allclose(jx, fx, rtol=0, atol=1e-8)
        np.testing.assert_allclose(jm, fm, rtol=0, atol=1e-8)


def test_the_pd_baseline_closes_the_plant_linearisation_with_its_gain_and_holds_every_start():
    s = resolve_settings("spacecraft")
    K = pd_gain(s)
    np.testing.assert_array_equal(K[:, :3], s["kp"] * np.eye(3))
    np.testing.assert_array_equal(K[:, 3:], s["kd"] * np.eye(3))
    loop = spacecraft_loop(s, lambda x: -K @ x, lambda x: -K)
    assert loop["found"] and np.array_equal(loop["fixed_point"], np.zeros(6))
    lin = lqr_yardstick(s)  # A, B: the plant's one-step linearisation at the target
    np.testing.assert_allclose(loop["jacobian"], lin["A"] - lin["B"] @ K, rtol=0, atol=1e-15)
    assert loop["difference"] < 1e-8  # closed form against central differences
    assert loop["spectral_radius"] < 1.0
    x0 = _spread(s)
    assert x0.shape == (100, 6) and np.array_equal(x0[0], initial_state(s))
    roa = region_of_attraction(s, linear_law(K), x0, s["eval_horizon"])
    assert roa["share"] == 1.0 and roa["successes"] == 100 and roa["high"] == 1.0
    assert roa["low"] == pytest.approx(wilson_interval(100, 100)[0]) and roa["low"] < 1.0


def test_a_cartpole_actor_whose_output_is_always_plus_one_keeps_no_start():
    s = resolve_settings("cartpole")
    spec = MLPSpec(n_in=4, n_hidden=4, n_out=1, bias=True, output="bipolar")
    w = flatten(spec, np.zeros((4, 4)), np.zeros(4), np.zeros((1, 4)), np.array([80.0]))
    assert forward(spec, w, np.random.default_rng(0).normal(size=(20, 4))).min() == 1.0
    roa = region_of_attraction(s, actor_law(s, spec, w), _spread(s), s["eval_horizon"])
    assert roa["share"] == 0.0 and roa["low"] == 0.0 and np.all(roa["failed_at"] >= 0)
    assert roa["high"] == pytest.approx(wilson_interval(0, 100)[1])


def test_the_wilson_interval_is_the_score_interval():
    z = 1.959963984540054  # the 97.5 % normal quantile
    for k, n in [(0, 100), (37, 100), (100, 100), (3, 7)]:
        centre = (k + z * z / 2) / (n + z * z)
        half = z / (n + z * z) * np.sqrt(k * (n - k) / n + z * z / 4)
        np.testing.assert_allclose(wilson_interval(k, n), (centre - half, centre + half), atol=1e-9)


@pytest.mark.parametrize("activation", ["bipolar", "tanh"])
@pytest.mark.parametrize("bias", [False, True])
def test_the_compiled_actor_is_the_flat_layouts_forward(activation, bias):
    spec = MLPSpec(
        n_in=6, n_hidden=10, n_out=3, bias=bias, activation=activation, output=activation
    )
    w = _trained_like_actor(spec, 2)
    for x in np.random.default_rng(3).normal(size=(10, 6)):
        np.testing.assert_allclose(actor_output(w, x, actor_layout(spec)), forward(spec, w, x[None])[0], rtol=0, atol=1e-15)  # fmt: skip


@pytest.mark.parametrize("activation", ["bipolar", "tanh"])
def test_the_closed_form_jacobian_of_a_trained_like_actor_loop_matches_central_differences(
    activation,
):
    s = resolve_settings(
        "spacecraft", overrides={"activation": activation, "input_scale": [0.1] * 6}
    )
    spec = actor_spec(s)
    assert spec.activation == activation
    w = _trained_like_actor(spec, 4)
    scale = np.full(6, 0.1)
    law, jac = actor_torque(s, spec, w)
    p = system_params(s)
    F = closed_loop_map(lambda x, M: spacecraft_step(x, M, p), law)
    for x in np.random.default_rng(5).uniform(-0.1, 0.1, size=(4, 6)):
        du = central_difference_jacobian(lambda y: forward(spec, w, (y / scale)[None])[0], x)
        np.testing.assert_allclose(actor_jacobian(spec, w, x, scale), du, rtol=0, atol=1e-7)
        DF = closed_loop_jacobian(lambda y, M: spacecraft_step_jacobian(y, M, p), law, jac, x)
        np.testing.assert_allclose(DF, central_difference_jacobian(F, x), rtol=0, atol=1e-8)


def test_the_starts_are_seeded_and_refuse_bad_options():
    s = resolve_settings("cartpole")
    a, b = initial_states(s, 10, 0.25, 3), initial_states(s, 10, 0.25, 3)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, initial_states(s, 10, 0.25, 4))
    assert np.all(np.abs(a) <= 0.25 * np.asarray(s["input_scale"]))
    from critic_landscape import CriticLandscapeError

    with pytest.raises(CriticLandscapeError, match="--spread"):
        initial_states(s, 10, 1.5, 0)
    with pytest.raises(CriticLandscapeError, match="--starts"):
        initial_states(s, 0, 0.25, 0)


@pytest.mark.parametrize("model", ["spacecraft", "cartpole"])
def test_the_cli_writes_every_episodes_closed_loop_file(run_file, tmp_path, capsys, model):
    run = run_file(model=model, episodes=3, style="training")
    out = tmp_path / "C.nc"
    args = ["closed-loop", "--run", str(run), "--episode", "all", "--horizon", "40",
            "--starts", "5", "--out", str(out)]  # fmt: skip
    assert cli(args) == 0
    printed = json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(c))
    assert printed["episodes"] == 3 and printed["starts"] == 5
    ds = read_file(out, "closed_loop")
    assert printed["roa_share"] == float(ds["roa_share"][-1])
    assert ds["episode"].tolist() == [1, 2, 3] and ds["start_kept"].shape == (3, 5)
    assert np.all((ds["roa_low"] <= ds["roa_share"]) & (ds["roa_share"] <= ds["roa_high"]))
    np.testing.assert_array_equal(ds["roa_kept"], ds["start_kept"].sum(axis=1))
    assert ds.variables["limit_cycle_theta_amplitude"].attrs["units"] == "rad"
    assert ds.variables["limit_cycle_x_amplitude"].attrs["units"] == "m"
    assert ds.attrs["interval_method"].startswith("Wilson")
    if model == "spacecraft":
        assert ds["eigenvalue_real"].shape == (3, 6) and ds["lqr_gain"].shape == (3, 6)
        assert 0 < float(ds.attrs["lqr_spectral_radius"]) < 1
        found = ds["fixed_point_found"].astype(bool)
        assert np.all(np.isfinite(ds["spectral_radius"][found]))
        assert np.all(np.isnan(ds["spectral_radius"][~found]))
        assert np.all(ds["jacobian_difference"][found] < 1e-7)
    else:
        assert (
            np.all(np.isnan(ds["spectral_radius"])) and "no Jacobian" in ds.attrs["linearisation"]
        )
    again = closed_loop_data_from_run_file(run, episode="all", horizon=40, starts=5)
    np.testing.assert_array_equal(again["start_kept"].values, ds["start_kept"])  # deterministic


def test_the_cli_refuses_an_unrecorded_episode_and_a_file_that_is_no_adhdp_run(
    run_file, tmp_path, capsys
):
    run = run_file(model="spacecraft", episodes=3, style="training")
    out = tmp_path / "C.nc"
    assert cli(["closed-loop", "--run", str(run), "--episode", "7", "--out", str(out)]) == 2
    assert "episode 7 was not recorded" in capsys.readouterr().err and not out.exists()
    offpolicy = tmp_path / "sac.nc"
    with netCDF4.Dataset(offpolicy, "w") as nc:
        nc.setncattr(KIND_ATTR, "offpolicy_run")
    assert cli(["closed-loop", "--run", str(offpolicy), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "is an off-policy run file" in err and "ADHDP run files only" in err
    other = tmp_path / "land.nc"
    with netCDF4.Dataset(other, "w") as nc:
        nc.setncattr(KIND_ATTR, "landscape")
    assert cli(["closed-loop", "--run", str(other), "--out", str(out)]) == 2
    assert "is not a critic-landscape run file" in capsys.readouterr().err
    assert not out.exists()


def test_a_control_periods_jacobian_chains_its_steps():
    s = resolve_settings("spacecraft")
    p = system_params(s)
    x, M = np.array([0.3, -0.2, 0.1, 0.05, -0.02, 0.04]), np.array([0.2, -0.1, 0.05])
    np.testing.assert_array_equal(
        spacecraft_period_jacobian(x, M, p, 1)[0], spacecraft_step_jacobian(x, M, p)[0]
    )
    jx, jm = spacecraft_period_jacobian(x, M, p, 5)
    fx = central_difference_jacobian(lambda y: spacecraft_period(y, M, p, 5), x)
    fm = central_difference_jacobian(lambda m: spacecraft_period(x, m, p, 5), M)
    np.testing.assert_allclose(jx, fx, rtol=0, atol=1e-8)
    np.testing.assert_allclose(jm, fm, rtol=0, atol=1e-8)


@pytest.mark.parametrize("algorithm", ["td3", "sac"])
def test_an_sb3_actors_loop_on_the_spacecraft_environment_is_linearised_by_the_chain_rule(
    algorithm,
):
    from stable_baselines3 import SAC, TD3

    from critic_landscape.closed_loop.offpolicy import sb3_spacecraft_loop, sb3_torque_law
    from critic_landscape.envs.gym_envs import SpacecraftAttitudeEnv

    settings = resolve_settings("spacecraft")
    env = SpacecraftAttitudeEnv(settings, control_period=0.05, torque_scale=0.05)
    cls = {"td3": TD3, "sac": SAC}[algorithm]
    model = cls("MlpPolicy", env, seed=1, policy_kwargs={"net_arch": [16, 16]}, device="cpu",
                buffer_size=1)  # fmt: skip
    law, jac = sb3_torque_law(model.actor, env)
    p = system_params(env.settings)
    F = closed_loop_map(lambda x, M: spacecraft_period(x, M, p, env.substeps), law)
    for x in np.random.default_rng(6).uniform(-0.1, 0.1, size=(3, 6)):
        action, _ = model.predict((x / env.obs_divisor).astype(np.float32), deterministic=True)
        np.testing.assert_allclose(law(x), env.torque_scale * action, rtol=0, atol=1e-7)
        np.testing.assert_allclose(jac(x), central_difference_jacobian(law, x), rtol=0, atol=1e-9)
        DF = closed_loop_jacobian(
            lambda y, M: spacecraft_period_jacobian(y, M, p, env.substeps), law, jac, x
        )
        np.testing.assert_allclose(DF, central_difference_jacobian(F, x), rtol=0, atol=1e-8)
    loop = sb3_spacecraft_loop(model.actor, env)
    assert loop["found"] == (np.isfinite(loop["spectral_radius"]))
    if loop["found"]:
        assert loop["difference"] < 1e-7


def test_a_diverged_episode_is_refused_alone_and_left_empty_among_all(tmp_path, capsys):
    from helpers.runs import run_dataset

    from critic_landscape.files.io import write_netcdf

    ds = run_dataset(model="cartpole", episodes=3, style="training")
    w = ds["actor_weights"].values.copy()
    w[-1, 0] = np.nan
    ds["actor_weights"] = (ds["actor_weights"].dims, w, ds["actor_weights"].attrs)
    run = write_netcdf(ds, tmp_path / "run.nc", kind="run", title="diverged")
    out = tmp_path / "C.nc"
    assert cli(["closed-loop", "--run", str(run), "--out", str(out)]) == 2
    assert "episode 3 are not finite" in capsys.readouterr().err and not out.exists()
    every = closed_loop_data_from_run_file(run, episode="all", horizon=30, starts=4)
    assert json.loads(every.attrs["non_finite_episodes"]) == [3]
    assert np.isnan(every["roa_share"].values[-1]) and np.all(np.isfinite(every["roa_share"][:2]))
