"""The truth by simulation (docs/truth.md): the rollouts held to the closed form of a linear plant
under a linear policy (Q to 1e-8 beyond the truncation bound, dQ/du, stable to halving h); a
critic fitted to the truth agrees with it, its negation disagrees; on the cart-pole, the push
that fails later is preferred, recomputed step by step; the spacecraft's differences stable to
halving; the on-policy pool cross-fitted and hashed; the truth file and the CLI; bad input
refused by name before any rollout."""

from __future__ import annotations

import json

import numpy as np
import pytest

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.kernels import (
    C_ACT,
    C_ACTION_DIM,
    C_BIAS,
    C_CRITIC_HIDDEN,
    C_STATE_DIM,
    N_CONFIG,
)
from critic_landscape.adhdp.networks import MLPSpec, forward
from critic_landscape.cli.main import main as cli
from critic_landscape.envs.systems import cartpole_failed, cartpole_step, network_input_scale
from critic_landscape.files.io import open_file
from critic_landscape.files.ncfile import read_nc
from critic_landscape.truth.compare import sign_agreement, value_stats
from critic_landscape.truth.critic import actor_direction, critic_values
from critic_landscape.truth.linear import (
    linear_dq_du,
    linear_plant_params,
    linear_policy_params,
    linear_q,
)
from critic_landscape.truth.rollout import (
    actor_params,
    discount_horizon,
    plant_params,
    run_rollouts,
    truncation_bound,
)
from critic_landscape.truth.samples import States, coverage, onpolicy_pool
from critic_landscape.truth.truth_file import truth_data_from_run_file
from critic_landscape.truth.values import DEFAULT_H, true_values

GAMMA = 0.95
# a damped double integrator under a stabilizing but not optimal gain
A = np.array([[1.0, 0.1], [0.0, 0.95]])
B = np.array([[0.0], [0.1]])
K = np.array([[1.0, 1.5]])
P = np.eye(2)
R = np.array([[0.1]])
PLANT = linear_plant_params(A, B, P, R)
POLICY = linear_policy_params(K)
# halving h may change a smooth dQ/du by at most this share of the batch's largest |dQ/du|
HALVING_TOL = 1e-4


def linear_truth(n=200, seed=0, tol=1e-10):
    x = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(n, 2))
    T = discount_horizon(GAMMA, tol, 100_000)
    u, tr = true_values("linear", PLANT, "linear", POLICY, x, GAMMA, T, "continuous")
    return x, u, tr, T


def kernel_cfg(state_dim: int, action_dim: int, hidden: int) -> np.ndarray:
    """The kernel's settings vector for a critic of that shape (bias on, bipolar sigmoid)."""
    cfg = np.zeros(N_CONFIG)
    cfg[C_STATE_DIM], cfg[C_ACTION_DIM], cfg[C_CRITIC_HIDDEN] = state_dim, action_dim, hidden
    cfg[C_BIAS], cfg[C_ACT] = 1.0, 0.0
    return cfg


def test_linear_q_matches_the_lyapunov_closed_form():
    x, u, tr, T = linear_truth()
    np.testing.assert_allclose(u, -x @ K.T, rtol=0, atol=1e-15)
    bound = truncation_bound(GAMMA, T, tr.max_abs_r)
    exact = linear_q(A, B, P, R, K, GAMMA, x, u)
    assert np.max(np.abs(tr.q - exact)) <= bound + 1e-8
    assert bound < 1e-8  # the tolerance 1e-10 makes the tail negligible here
    # central differences of a quadratic are exact up to rounding
    np.testing.assert_allclose(tr.signal, linear_dq_du(A, B, P, R, K, GAMMA, x, u), atol=1e-8)
    change = np.max(np.abs(tr.signal - tr.signal_half)) / np.max(np.abs(tr.signal))
    assert change < HALVING_TOL
    assert not tr.jump.any() and not tr.failed.any()


def test_linear_q_at_other_first_actions():
    rng = np.random.default_rng(1)
    x, u0 = rng.uniform(-1, 1, size=(50, 2)), rng.uniform(-2, 2, size=(50, 1))
    T = discount_horizon(GAMMA, 1e-10, 100_000)
    out = run_rollouts("linear", PLANT, "linear", POLICY, x, u0, GAMMA, T)
    exact = linear_q(A, B, P, R, K, GAMMA, x, u0)
    assert np.max(np.abs(out.ret - exact)) <= truncation_bound(GAMMA, T, out.max_abs_r) + 1e-8
    assert np.all(out.steps == T)


def fitted_critic(z, q, dq_du, hidden=100, seed=0):
    """A bipolar critic J(z), z = [x, u] (N, 3), with random first-layer weights in +-0.5 and
    its output layer fitted by least squares to the truth on the batch: its values q (N,) and
    its signal dq_du (N,) (dJ/du is linear in the output weights too)."""
    rng = np.random.default_rng(seed)
    W1 = rng.uniform(-0.5, 0.5, size=(hidden, 3))
    b1 = rng.uniform(-0.5, 0.5, size=hidden)
    p = np.tanh(0.5 * (z @ W1.T + b1))
    dp_du = 0.5 * (1.0 - p * p) * W1[:, 2]
    ones, zeros = np.ones((z.shape[0], 1)), np.zeros((z.shape[0], 1))
    design = np.concatenate(
        [np.concatenate([p, ones], axis=1), np.concatenate([dp_du, zeros], axis=1)]
    )
    coef = np.linalg.lstsq(design, np.concatenate([q, dq_du]), rcond=None)[0]
    return np.concatenate([W1.ravel(), b1, coef])


def test_a_critic_fitted_to_the_truth_agrees_and_its_negation_disagrees():
    x, u, tr, _ = linear_truth(n=300, seed=2)
    cfg = kernel_cfg(2, 1, 100)
    inputs = np.ascontiguousarray(np.concatenate([x, u], axis=1))
    w = fitted_critic(inputs, tr.q, tr.signal[:, 0])
    J, dJdu = critic_values(w, cfg, inputs)
    # the kernel's J is the network's forward pass
    spec = MLPSpec(3, 100, bias=True)
    np.testing.assert_allclose(J, forward(spec, w, inputs)[:, 0], atol=1e-12)
    stats = value_stats(J, tr.q)
    assert stats.pearson > 0.999 and stats.spearman > 0.99
    agreement, strict = sign_agreement(dJdu, tr.signal)
    assert agreement[0] == 1.0 and strict[0] == 1.0
    # the actor's direction -(J - U_c) dJ/du against the cost's descent, -dQ/du
    assert sign_agreement(actor_direction(J, dJdu), -tr.signal)[0][0] == 1.0
    negated = w.copy()
    negated[-101:] *= -1.0  # W2 and b2
    Jn, dJn = critic_values(negated, cfg, inputs)
    assert value_stats(Jn, tr.q).pearson < -0.999
    assert sign_agreement(dJn, tr.signal)[0][0] == 0.0


def step_by_step_q(settings, actor_w, x0, u0, gamma):
    """Q(x0, u0) of the cart-pole by plain Python steps (numpy actor): -gamma^(K-1) if step K
    fails, and K."""
    spec = MLPSpec(4, settings["actor_hidden"], bias=bool(settings["bias"]), output="bipolar")
    p = plant_params(settings)[1:]
    scale = network_input_scale(settings)
    x, u = x0.copy(), u0
    for k in range(1, 2000):
        x = cartpole_step(x, u, p)
        if cartpole_failed(x, p):
            return -(gamma ** (k - 1)), k
        u = float(forward(spec, actor_w, (x / scale)[None, :])[0, 0])
    return 0.0, 0


def test_cartpole_prefers_the_push_that_fails_later(trained_cartpole_run):
    ds = read_nc(trained_cartpole_run, kind="run")
    settings = json.loads(ds.attrs["config"])
    wa = np.asarray(ds["actor_weights"])[-1]
    # falling to theta > 0 a few steps from the 12 degree limit: +F (the cart pushed under the
    # pole) holds it off, -F hastens the fall
    x0 = np.array([0.18, 0.6, 0.0, 0.0])
    q_plus, k_plus = step_by_step_q(settings, wa, x0, 1.0, GAMMA)
    q_minus, k_minus = step_by_step_q(settings, wa, x0, -1.0, GAMMA)
    assert 0 < k_minus < k_plus < 30
    T = discount_horizon(GAMMA, 1e-8, 100_000)
    theta = actor_params(settings, wa)
    _, tr = true_values("adhdp", plant_params(settings), "actor", theta, x0[None, :],
                        GAMMA, T, "bang_bang")  # fmt: skip
    assert tr.q_plus[0, 0] == pytest.approx(q_plus, abs=1e-15)
    assert tr.q_minus[0, 0] == pytest.approx(q_minus, abs=1e-15)
    assert tr.signal[0, 0] == 1.0


@pytest.fixture(scope="module")
def spacecraft_run(tmp_path_factory):
    from critic_landscape.adhdp.training import train, write_run
    from critic_landscape.settings.adhdp import resolve_settings

    settings = resolve_settings("spacecraft", overrides={"episodes": 3, "max_steps": 150})
    return write_run(train(settings, seed=0), tmp_path_factory.mktemp("truth") / "sc.nc")


def test_spacecraft_differences_are_stable_to_halving(spacecraft_run):
    ds = truth_data_from_run_file(spacecraft_run, "final")
    assert ds.attrs["difference_step"] == DEFAULT_H and ds.attrs["actuator"] == "continuous"
    change = float(np.asarray(ds["halving_change"])[0])
    jump = float(np.asarray(ds["jump_share"])[0])
    assert jump < 0.5  # most samples' difference rollouts end where the base one does
    assert change < HALVING_TOL
    n = int(np.asarray(ds["n_samples"])[0])
    sig = np.asarray(ds["true_signal"])[0, :n]
    assert np.isfinite(sig[np.asarray(ds["signal_jump"])[0, :n] == 0]).all()


def test_truth_file_is_deterministic_and_consistent(trained_cartpole_run, tmp_path):
    out = tmp_path / "t.nc"
    assert cli(["truth", "--run", str(trained_cartpole_run), "--episode", "all",
                "--out", str(out)]) == 0  # fmt: skip
    ds = open_file(out, "truth")
    again = truth_data_from_run_file(trained_cartpole_run, "all")
    np.testing.assert_array_equal(ds["Q"].values, np.asarray(again["Q"]))
    assert list(ds["episode"].values) == [2, 4, 6, 8]
    assert ds["Q"].attrs["units"] == "1" and ds.attrs["critic_landscape_kind"] == "truth"
    q = ds["Q"].values[np.isfinite(ds["Q"].values)]
    assert np.all((q <= 0.0) & (q >= -1.0))  # cart-pole: -gamma^(K-1) at a failure
    # bang-bang: Q(x, pi(x)) is the return of the actor's own push
    u = ds["sample_action"].values[..., 0]
    pick = np.where(u >= 0, ds["Q_plus"].values[..., 0], ds["Q_minus"].values[..., 0])
    np.testing.assert_array_equal(pick[np.isfinite(q := ds["Q"].values)], q[np.isfinite(q)])


def test_onpolicy_pool_is_cross_fitted_and_hashed():
    rng = np.random.default_rng(0)
    sources = {s: States(rng.normal(size=(50, 4)), rng.normal(size=(50, 5))) for s in range(4)}
    pool = onpolicy_pool(sources, held_out_seed=2, size=80, seed=0)
    assert 2 not in set(pool.source_seed.tolist()) and pool.states.shape == (80, 4)
    assert onpolicy_pool(sources, 2, 80, 0).sha256 == pool.sha256
    assert onpolicy_pool(sources, 2, 80, 1).sha256 != pool.sha256
    d, spacing = coverage(pool.inputs[:10], pool.inputs)
    assert np.all(d == 0.0) and np.all(spacing > 0.0)
    with pytest.raises(CriticLandscapeError, match="no other seed"):
        onpolicy_pool({3: sources[3]}, held_out_seed=3)


def test_onpolicy_batch_from_other_seeds(trained_cartpole_run, tmp_path):
    from critic_landscape.adhdp.training import train, write_run
    from critic_landscape.settings.adhdp import resolve_settings

    settings = resolve_settings("cartpole", overrides={"episodes": 4, "max_steps": 100})
    other = write_run(train(settings, seed=1), tmp_path / "s1.nc")
    ds = truth_data_from_run_file(trained_cartpole_run, "final", "onpolicy", pool_runs=[other])
    assert json.loads(ds.attrs["pool_seeds"]) == [1]
    assert np.all(np.asarray(ds["coverage_distance"]) >= 0.0)
    with pytest.raises(CriticLandscapeError, match="the measured run itself"):
        truth_data_from_run_file(trained_cartpole_run, "final", "onpolicy",
                                 pool_runs=[trained_cartpole_run])  # fmt: skip


def test_refusals(trained_cartpole_run, spacecraft_run, tmp_path):
    run = trained_cartpole_run
    with pytest.raises(CriticLandscapeError, match="episode 3 was not recorded"):
        truth_data_from_run_file(run, 3)
    with pytest.raises(CriticLandscapeError, match="beyond the step limit 100"):
        truth_data_from_run_file(run, "final", tol=1e-30, step_limit=100)
    with pytest.raises(CriticLandscapeError, match="unknown batch"):
        truth_data_from_run_file(run, "final", "replay")
    with pytest.raises(CriticLandscapeError, match="needs a probe file"):
        truth_data_from_run_file(run, "final", "probe")
    with pytest.raises(CriticLandscapeError, match="is of system 'spacecraft'"):
        truth_data_from_run_file(run, "final", "onpolicy", pool_runs=[spacecraft_run])
    with pytest.raises(CriticLandscapeError, match="not in"):
        discount_horizon(1.0, 1e-8, 1000)
    with pytest.raises(CriticLandscapeError, match="unknown plant 'pendulum'"):
        run_rollouts(
            "pendulum", PLANT, "linear", POLICY, np.zeros((1, 2)), np.zeros((1, 1)), GAMMA, 5
        )
    # a probe whose critic input is wider than the critic
    from critic_landscape.comparable.probe import probe_data
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.settings.adhdp import resolve_settings

    pr = probe_data(resolve_settings("cartpole"), {"rollouts": 2, "steps": 20}, "cartpole")
    for name in ("probe_critic_input", "probe_prev_critic_input"):
        var = pr.variables[name]
        wide = np.concatenate([pr[name], np.zeros((pr[name].shape[0], 1))], axis=1)
        pr.add(name, var.dims, wide, var.attrs)
    coord = pr.variables["critic_input"]
    pr.add(
        "critic_input", coord.dims, np.append(pr["critic_input"], "extra"), coord.attrs, coord=True
    )
    write_file(pr, tmp_path / "wide.nc", "probe")
    out = tmp_path / "never.nc"
    rc = cli(["truth", "--run", str(run), "--batch", "probe", "--probe",
              str(tmp_path / "wide.nc"), "--out", str(out)])  # fmt: skip
    assert rc == 2 and not out.exists()
    with pytest.raises(CriticLandscapeError, match="critic input has width 6"):
        truth_data_from_run_file(run, "final", "probe", probe=tmp_path / "wide.nc")
