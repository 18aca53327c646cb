"""Dynamics: conservation laws, limits, the PD baseline of paper Fig. 5, and the system cost."""

import math

import numpy as np
import pytest

import critic_landscape.envs.systems as systems
from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.evaluation import rollout
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.envs.baseline import pd_run
from critic_landscape.envs.systems import normalized_cost
from critic_landscape.settings.adhdp import resolve_settings


def _rk4(deriv, s, dt, n):
    for _ in range(n):
        k1 = deriv(s)
        k2 = deriv(s + 0.5 * dt * k1)
        k3 = deriv(s + 0.5 * dt * k2)
        k4 = deriv(s + dt * k3)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


def test_cartpole_frictionless_unforced_conserves_energy():
    st = resolve_settings("cartpole", overrides={"mu_cart": 0.0, "mu_pole": 0.0})
    p = systems.cartpole_params(st)
    mc, m, l, g = st["cart_mass"], st["pole_mass"], st["half_length"], st["gravity"]

    def energy(s):
        th, thd, _, xd = s
        kin = 0.5 * (mc + m) * xd**2 + m * l * xd * thd * math.cos(th) + (2 / 3) * m * l**2 * thd**2
        return kin + m * g * l * math.cos(th)

    s0 = np.array([0.3, 0.0, 0.0, 0.1])
    s1 = _rk4(lambda s: systems.cartpole_derivs(s, 0.0, p), s0, 1e-3, 2000)
    assert abs(energy(s1) - energy(s0)) < 1e-8 * abs(energy(s0))
    # upright is unstable with g > 0: a small tilt grows (the paper's printed g = -9.8 would not)
    assert abs(s1[0]) > 0.3


def test_cartpole_force_sign_and_failure():
    p = systems.cartpole_params(resolve_settings("cartpole"))
    s = np.zeros(4)
    s_right = systems.cartpole_step(s, 0.5, p)
    s_left = systems.cartpole_step(s, -0.5, p)
    assert s_right[3] > 0 > s_left[3]  # u >= 0 pushes the cart to +x
    assert s_right[1] < 0  # and the pole falls back
    assert systems.cartpole_step(s, 0.0, p)[3] > 0  # u = 0 counts as +force
    assert systems.cartpole_failed(np.array([math.radians(12.1), 0, 0, 0]), p)
    assert not systems.cartpole_failed(np.array([math.radians(11.9), 0, 2.39, 0]), p)
    assert systems.cartpole_failed(np.array([0, 0, -2.41, 0]), p)
    assert systems.cartpole_failed(np.array([np.nan, 0, 0, 0]), p)
    assert (
        systems.cartpole_reward(s, True, p) == -1.0 and systems.cartpole_reward(s, False, p) == 0.0
    )


def test_spacecraft_torque_free_conserves_energy_and_momentum():
    st = resolve_settings("spacecraft")
    p = systems.spacecraft_params(st)
    J = np.asarray(st["inertia"])
    w0 = np.array([0.02, -0.01, 0.015])
    s = np.concatenate([[0.0, 0.0, 0.0], w0])
    zero = np.zeros(3)
    s1 = _rk4(lambda x: systems.spacecraft_derivs(x, zero, p), s, 1e-3, 5000)
    w1 = s1[3:]
    assert abs(w1 @ J @ w1 - w0 @ J @ w0) < 1e-10
    assert abs(np.linalg.norm(J @ w1) - np.linalg.norm(J @ w0)) < 1e-10


def test_spacecraft_small_angle_kinematics():
    p = systems.spacecraft_params(resolve_settings("spacecraft"))
    d = systems.spacecraft_derivs(np.array([0, 0, 0, 0.1, 0.2, 0.3]), np.zeros(3), p)
    np.testing.assert_allclose(d[:3], [0.1, 0.2, 0.3], atol=1e-15)


def test_spacecraft_limits_and_cost():
    st = resolve_settings("spacecraft")
    p = systems.spacecraft_params(st)
    assert systems.spacecraft_failed(np.array([1.01, 0, 0, 0, 0, 0]), p)
    assert systems.spacecraft_failed(np.array([0, 0, 0, 0, -1.01, 0]), p)
    assert not systems.spacecraft_failed(np.array([0.99, 0, 0, 0.99, 0, 0]), p)
    s = np.array([0.1, 0.2, 0.3, 0.0, 0.1, 0.0])
    assert systems.spacecraft_reward(s, np.ones(3), p) == pytest.approx(0.01 * np.sum(s**2))
    edge = np.array([1.0, -1.0, 1.0, 1.0, -1.0, 1.0])
    assert systems.spacecraft_normalized_cost(edge, np.zeros(3), False, p) == pytest.approx(1.0)
    assert systems.spacecraft_normalized_cost(s, np.zeros(3), True, p) == 1.0


def test_non_physical_inertia_is_refused():
    st = resolve_settings("spacecraft", overrides={"inertia": [[1, 0, 0], [0, -1, 0], [0, 0, 1]]})
    with pytest.raises(ValueError, match="positive definite"):
        systems.spacecraft_params(st)


def test_pd_baseline_matches_paper_fig5():
    ds = pd_run(resolve_settings("spacecraft"), duration=100.0)
    assert float(ds.time[-1]) == pytest.approx(100.0)
    att = np.abs(ds.state.sel(state_dim=["theta1", "theta2", "theta3"]))
    assert float(att.sel(time=100.0, method="nearest").max()) < 1e-3
    assert float(np.abs(ds.action).max()) <= 0.1


def test_pd_refuses_cartpole():
    with pytest.raises(CriticLandscapeError, match="spacecraft"):
        pd_run(resolve_settings("cartpole"))


def test_normalized_cost_definition():
    gamma = 0.95
    assert normalized_cost(np.zeros(50), gamma) == 0.0
    assert normalized_cost(np.ones(50), gamma) == pytest.approx(1.0)
    c = np.array([0.2, 0.0, 1.0])
    assert normalized_cost(c, gamma) == pytest.approx((0.2 + gamma**2) / (1 + gamma + gamma**2))


def test_rollout_failure_fills_penalty_to_horizon():
    st = resolve_settings("cartpole")
    spec = MLPSpec(4, 4, 1, bias=False, activation="bipolar", output="bipolar")
    w = np.zeros(spec.n_params)  # u = 0 always: constant +10 N, the pole falls
    out = rollout(st, spec, w, horizon=500)
    assert 0 < out["failed_at"] < 500
    assert np.all(out["cost"][out["failed_at"] :] == 1.0)
    assert np.all(out["cost"][: out["failed_at"]] < 1.0)
    assert normalized_cost(out["cost"], 0.95) > 0.5


def test_pd_normalized_cost_is_small_and_consistent():
    st = resolve_settings("spacecraft")
    ds = pd_run(st, duration=100.0)
    p = systems.spacecraft_params(st)
    x, M = ds.state.values, ds.action.values
    c = [
        systems.spacecraft_normalized_cost(x[t], M[t], False, p) for t in range(st["eval_horizon"])
    ]
    assert ds.attrs["normalized_cost"] == pytest.approx(normalized_cost(np.asarray(c), st["gamma"]))
    assert 0 < ds.attrs["normalized_cost"] < 0.01
