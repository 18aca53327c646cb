"""The compiled ADHDP kernel against torch autograd: gradients, one time step, whole episodes."""

import math

import helpers.kernel_networks as kn
import numpy as np
import pytest
import torch

import critic_landscape.adhdp.kernels as kernels
from critic_landscape.adhdp.networks import load_vector, torch_module
from critic_landscape.adhdp.reference import TorchADHDP, learning_rates
from critic_landscape.adhdp.setup import actor_spec, critic_spec, init_weights
from critic_landscape.adhdp.training import kernel_settings
from critic_landscape.envs.systems import (
    ACTION_DIM,
    STATE_DIM,
    initial_state,
    network_input_scale,
    system_params,
)
from critic_landscape.settings.adhdp import resolve_settings

TOL = 1e-10
SYSTEMS = ["cartpole", "spacecraft"]


def _setup(system, seed=0, **over):
    st = resolve_settings(system, overrides=over)
    rng = np.random.default_rng(seed)
    cs, acs = critic_spec(st), actor_spec(st)
    # wider than the defaults so that every unit is away from the linear regime
    wc = rng.uniform(-1.5, 1.5, cs.n_params)
    wa = rng.uniform(-1.5, 1.5, acs.n_params)
    return st, cs, acs, wc, wa, rng


def _params_grad(module, loss):
    grads = torch.autograd.grad(loss, list(module.parameters()))
    return torch.cat([g.reshape(-1) for g in grads]).numpy()


@pytest.mark.parametrize("system", SYSTEMS)
@pytest.mark.parametrize("activation", ["bipolar", "tanh"])
def test_critic_gradient_equals_autograd(system, activation):
    st, cs, _, wc, _, rng = _setup(system, activation=activation)
    cfg = kernel_settings(st)
    critic = load_vector(torch_module(cs), wc.copy())
    for _ in range(5):
        x = rng.normal(size=cs.n_in)
        J_prev, r = rng.normal(), rng.choice([0.0, -1.0, 0.3])
        h = np.empty(cs.n_hidden)
        J = kernels.critic_forward(wc, x, cfg, h)
        e_c = st["gamma"] * J - (J_prev - r)
        grad = np.empty(cs.n_params)
        kn.critic_backward(wc, x, h, st["gamma"] * e_c, cfg, grad)

        xt = torch.tensor(x, requires_grad=True)
        Jt = critic(xt)[0]
        E_c = 0.5 * (st["gamma"] * Jt - (J_prev - r)) ** 2
        assert abs(J - float(Jt.detach())) < TOL
        np.testing.assert_allclose(grad, _params_grad(critic, E_c), rtol=0, atol=TOL)
        # dJ/du: the critic's derivative in its action inputs
        dJdu = np.empty(cs.n_in - STATE_DIM[st["model"]])
        kernels.critic_action_gradient(wc, h, cfg, dJdu)
        (dJdx,) = torch.autograd.grad(critic(xt)[0], xt)
        np.testing.assert_allclose(dJdu, dJdx.numpy()[STATE_DIM[st["model"]] :], atol=TOL)


@pytest.mark.parametrize("system", SYSTEMS)
def test_actor_gradient_equals_autograd(system):
    st, cs, acs, wc, wa, rng = _setup(system, seed=1)
    cfg = kernel_settings(st)
    critic = load_vector(torch_module(cs), wc.copy())
    actor = load_vector(torch_module(acs), wa.copy())
    sd = STATE_DIM[st["model"]]
    for _ in range(5):
        xs = rng.normal(size=sd)
        g, u = np.empty(acs.n_hidden), np.empty(acs.n_out)
        kernels.actor_forward(wa, xs, cfg, g, u)
        x = np.concatenate([xs, u])
        h = np.empty(cs.n_hidden)
        J = kernels.critic_forward(wc, x, cfg, h)
        dJdu = np.empty(acs.n_out)
        kernels.critic_action_gradient(wc, h, cfg, dJdu)
        grad = np.empty(acs.n_params)
        kn.actor_backward(
            wa, xs, g, u, J * dJdu, cfg, np.empty(acs.n_hidden), grad
        )  # dE_a/du = e_a dJ/du

        xst = torch.tensor(xs)
        ut = actor(xst)
        Jt = critic(torch.cat([xst, ut]))[0]
        np.testing.assert_allclose(u, ut.detach().numpy(), atol=TOL)
        np.testing.assert_allclose(grad, _params_grad(actor, 0.5 * Jt**2), atol=TOL)


# Every update form, target update and stabilizer, alone and combined (docs/training.md).
SI = {"critic_update": "si2001"}
FORMS = [
    SI,
    {"critic_update": "residual"},
    {"critic_update": "td0"},
    {**SI, "target_critic_tau": 0.1},
    {"critic_update": "td0", "target_critic_tau": 0.05},
    {"critic_update": "td0", "target_critic_every": 3},  # t_global = 5: the copy happens
    {**SI, "target_critic_every": 4},  # no copy at this step
    {**SI, "critic_grad_clip": 0.05, "actor_grad_clip": 1e-3},
    {"critic_update": "residual", "critic_grad_clip": 0.05, "critic_weight_decay": 0.5},
    {"critic_update": "td0", "critic_weight_decay": 0.5, "actor_weight_decay": 0.3},
]
STEP_CASES = (
    [("cartpole", f) for f in FORMS]
    + [("spacecraft", f) for f in FORMS]
    + [
        ("cartpole", {**SI, "critic_epochs": 7, "actor_epochs": 11, "critic_rescale_max": 1.5}),
        ("cartpole", {"preset": "si_wang"}),  # tolerances, 50 + 100 cycles, rescaling
        ("cartpole", {"preset": "si_wang", "critic_update": "residual"}),
        ("cartpole", {"preset": "si_wang", "critic_update": "td0"}),
        ("spacecraft", {**SI, "activation": "tanh", "bias": False}),
        ("spacecraft", {"activation": "tanh", "bias": False, "critic_update": "residual"}),
    ]
)


def _one_step(system, over, r, seed=2):
    """One kernel step and one torch-reference step from the same weights and inputs."""
    st, cs, _, wc, wa, rng = _setup(system, seed=seed, **over)
    wt = wc + rng.normal(scale=0.3, size=wc.size)  # a lagged target differs from the critic
    t_global = 5
    cfg = kernel_settings(st)
    ref = TorchADHDP(st, wc, wa)
    ref.target = load_vector(torch_module(cs), wt.copy())
    sd, ad = STATE_DIM[st["model"]], ACTION_DIM[st["model"]]
    xs = rng.normal(scale=0.5, size=sd)
    J_prev = float(rng.normal())
    lr_c, lr_a = learning_rates(st, 3, 1.1)
    lr_c, lr_a = lr_c * 3.0, lr_a * 30.0  # larger steps: weights move visibly in a few cycles
    x_p = np.concatenate([rng.normal(scale=0.5, size=sd), rng.uniform(-1, 1, size=ad)])
    failed = r == -1.0  # the cart-pole's failure reinforcement: td0 bootstraps nothing there
    x_c, x_next, dJdu = np.empty(sd + ad), np.empty(sd + ad), np.empty(ad)
    wc_k, wa_k, wt_k = wc.copy(), wa.copy(), wt.copy()
    E_c, td, dw2, J_next = kn.adhdp_update(
        wc_k, wa_k, wt_k, xs, x_p, J_prev, r, failed, lr_c, lr_a, t_global, cfg,
        x_c, x_next, dJdu,
    )  # fmt: skip
    out = ref.update(xs, x_p, J_prev, r, failed, lr_c, lr_a, t_global)
    got = (wc_k, wa_k, wt_k, E_c, J_next, x_c, x_next, dJdu, td, dw2)
    return st, (wc, wa, wt), got, ref, out


@pytest.mark.parametrize("system,over", STEP_CASES)
@pytest.mark.parametrize("r", [0.0, -1.0, 0.02])
def test_one_kernel_step_equals_torch_reference(system, over, r):
    st, (wc, wa, wt), got, ref, out = _one_step(system, over, r)
    wc_k, wa_k, wt_k, E_c, J_next, x_c, x_next, dJdu, td, dw2 = got
    if E_c > st["critic_tolerance"]:  # it learned (with a tolerance it may have had no need)
        assert np.abs(wc_k - wc).max() > 1e-3
    if st["actor_tolerance"] == 0:
        assert np.abs(wa_k - wa).max() > 1e-6
    np.testing.assert_allclose(wc_k, ref.critic_weights(), rtol=0, atol=TOL)
    np.testing.assert_allclose(wa_k, ref.actor_weights(), rtol=0, atol=TOL)
    np.testing.assert_allclose(wt_k, ref.target_weights(), rtol=0, atol=TOL)
    assert abs(E_c - out["critic_loss"]) < TOL
    # the step's signed error and whole critic change, against autograd's
    assert E_c == 0.5 * td * td
    assert abs(td - out["td_error"]) < TOL
    assert abs(dw2 - out["critic_update_sq"]) < TOL
    assert np.isclose(dw2, out["critic_update_sq"], rtol=1e-8, atol=1e-18)  # small norms too
    assert np.isclose(dw2, np.sum((wc_k - wc) ** 2), rtol=1e-12, atol=1e-18)
    np.testing.assert_array_equal(out["actor_weights"], ref.actor_weights())
    assert abs(J_next - out["J_next"]) < TOL
    np.testing.assert_allclose(dJdu, out["dJ_du"], atol=TOL)
    np.testing.assert_allclose(x_c, out["critic_input"], atol=TOL)
    np.testing.assert_allclose(x_next, out["next_input"], atol=TOL)
    tau, every = st["target_critic_tau"], st["target_critic_every"]
    if tau > 0:
        np.testing.assert_allclose(wt_k, tau * wc_k + (1 - tau) * wt, rtol=0, atol=1e-14)
    elif every and (5 + 1) % every == 0:
        np.testing.assert_array_equal(wt_k, wc_k)
    else:
        np.testing.assert_array_equal(wt_k, wt)


@pytest.mark.parametrize("system", SYSTEMS)
@pytest.mark.parametrize(
    "option",
    [
        {"critic_update": "residual"},
        {"critic_update": "td0"},
        {"target_critic_tau": 0.1},
        {"target_critic_every": 3},
        {"critic_grad_clip": 0.05},
        {"critic_weight_decay": 0.5},
        {"actor_grad_clip": 1e-3},
        {"actor_weight_decay": 0.3},
    ],
)
def test_every_option_changes_the_step(system, option):
    """No option is a no-op: each one moves the weights away from the plain si2001 step."""
    base = _one_step(system, SI, 0.02)[2]
    got = _one_step(system, {**SI, **option}, 0.02)[2]
    which = 1 if next(iter(option)).startswith("actor") else 0
    assert np.abs(got[which] - base[which]).max() > 1e-9


def _kernel_episode(st, wc, wa, s0, factor=1.0, wt=None, t_global=0):
    sd, ad = STATE_DIM[st["model"]], ACTION_DIM[st["model"]]
    buf = kernels.step_trace(st["max_steps"], sd, ad, wa.size)
    wt = wc.copy() if wt is None else wt
    n, failed, status = kernels.run_episode(
        wc, wa, wt, kernel_settings(st), system_params(st), network_input_scale(st), s0, factor,
        t_global, buf,
    )  # fmt: skip
    return int(n), bool(failed), int(status), buf


def _compare_episode(st, wc, wa, s0, factor=1.0, t_global=0):
    ref = TorchADHDP(st, wc, wa)
    log = ref.run_episode(factor, s0=s0, t_global=t_global)
    wc_k, wa_k, wt_k = wc.copy(), wa.copy(), wc.copy()
    n, failed, status, buf = _kernel_episode(st, wc_k, wa_k, s0, factor, wt_k, t_global)
    assert status == kernels.OK
    assert (n, failed) == (log["length"], log["failed"])
    np.testing.assert_allclose(wc_k, ref.critic_weights(), rtol=0, atol=TOL)
    np.testing.assert_allclose(wa_k, ref.actor_weights(), rtol=0, atol=TOL)
    np.testing.assert_allclose(wt_k, ref.target_weights(), rtol=0, atol=TOL)
    np.testing.assert_allclose(buf.loss[:n], log["critic_loss"], rtol=0, atol=TOL)
    np.testing.assert_allclose(buf.dJdu[:n], np.array(log["dJ_du"]), rtol=0, atol=TOL)
    np.testing.assert_allclose(buf.state[:n], np.array(log["state"]), rtol=0, atol=TOL)
    np.testing.assert_allclose(buf.action[:n], np.array(log["action"]), rtol=0, atol=TOL)
    np.testing.assert_allclose(buf.reward[:n], log["reward"], rtol=0, atol=TOL)
    np.testing.assert_allclose(buf.input[:n], np.array(log["critic_input"]), atol=TOL)
    np.testing.assert_allclose(buf.prev_input[:n], np.array(log["prev_input"]), atol=TOL)
    np.testing.assert_allclose(buf.td_error[:n], log["td_error"], rtol=0, atol=TOL)
    np.testing.assert_allclose(buf.update_sq[:n], log["critic_update_sq"], rtol=1e-8, atol=1e-18)
    np.testing.assert_allclose(buf.actor_weights[:n], np.array(log["actor_weights"]), atol=TOL)
    return n, failed, buf, wc_k, wa_k


EPISODE_FORMS = [
    SI,
    {"critic_update": "residual"},
    {"critic_update": "td0"},
    {"critic_update": "td0", "target_critic_tau": 0.05},
    {**SI, "target_critic_every": 7},
    {"critic_update": "residual", "critic_grad_clip": 0.05, "actor_weight_decay": 0.1},
    {"critic_update": "td0", "critic_weight_decay": 0.05, "actor_grad_clip": 0.01},
]
# A state one step from failure: cart-pole at 11.9 deg and falling fast; the spacecraft turning
# at 0.5 rad/s 1 mrad short of its 1 rad attitude limit.
FAILING_START = {
    "cartpole": np.array([math.radians(11.9), 1.0, 0.0, 0.0]),
    "spacecraft": np.array([0.0, 0.999, 0.0, 0.0, 0.5, 0.0]),
}


# The spacecraft's failure signal and input scaling (docs/training.md, "Which unstated choices"):
# failure_reward replaces the failure step's stage cost, input_scale divides the state.
SPACECRAFT_SIGNALS = [
    {"failure_reward": 1.0},
    {"failure_reward": -1.0, "input_scale": [0.1] * 6},
    {"input_scale": [0.1, 0.2, 0.1, 0.05, 0.1, 0.1], "torque_scale": 0.1},
]
FAILURE_CASES = [(system, f) for system in SYSTEMS for f in EPISODE_FORMS] + [
    ("spacecraft", {**f, **sig}) for f in EPISODE_FORMS[:3] for sig in SPACECRAFT_SIGNALS
]


@pytest.mark.parametrize("system,over", FAILURE_CASES)
def test_failure_step_is_learned_from(system, over):
    st = resolve_settings(system, overrides=over)
    rng = np.random.default_rng(4)
    wc = init_weights(critic_spec(st), st, rng)
    wa = init_weights(actor_spec(st), st, rng)
    n, failed, buf, wc_k, wa_k = _compare_episode(st, wc, wa, FAILING_START[system], 1.0, 3)
    assert n == 1 and failed and buf.failed[0]
    if system == "cartpole":
        assert buf.reward[0] == -1.0
    elif st["failure_reward"] is not None:  # the signal, not the stage cost of the limit state
        assert buf.reward[0] == st["failure_reward"]
    else:
        assert 0.0 < buf.reward[0] < 0.06
    assert np.abs(wc_k - wc).max() > 1e-6 and np.abs(wa_k - wa).max() > 0  # learned from
    # the failure step's own error shrank, in the form's terms
    h = np.empty(st["critic_hidden"])
    cfg = kernel_settings(st)
    g, r, x, xp = st["gamma"], buf.reward[0], buf.input[0], buf.prev_input[0]

    def J(w, inp):
        return kernels.critic_forward(w, inp, cfg, h)

    if st["critic_update"] == "td0":  # J(t-1) towards r alone: nothing past the failure
        before, after = J(wc, xp) - r, J(wc_k, xp) - r
    elif st["critic_update"] == "residual":
        before, after = g * J(wc, x) - J(wc, xp) + r, g * J(wc_k, x) - J(wc_k, xp) + r
    else:  # J(t) of the failure input towards (J(t-1) - r) / gamma
        target = (J(wc, xp) - r) / g
        before, after = J(wc, x) - target, J(wc_k, x) - target
    assert abs(after) < abs(before)


@pytest.mark.parametrize(
    "system,over,factor",
    [
        ("cartpole", {"preset": "si_wang"}, 1.0),
    ]
    + [("cartpole", f, 1.0) for f in EPISODE_FORMS]
    + [("spacecraft", {"max_steps": 60, **f}, 1.2) for f in EPISODE_FORMS]
    + [
        ("spacecraft", {"max_steps": 60, **f, **sig}, 1.2)
        for f in EPISODE_FORMS[:3]
        for sig in SPACECRAFT_SIGNALS
    ],
)
def test_whole_episode_equals_torch_reference(system, over, factor):
    st = resolve_settings(system, overrides=over)
    rng = np.random.default_rng(5)
    wc = init_weights(critic_spec(st), st, rng)
    wa = init_weights(actor_spec(st), st, rng)
    n, failed, buf, _, _ = _compare_episode(st, wc, wa, initial_state(st), factor, 11)
    assert n > 5
    if system == "cartpole":  # a random controller drops the pole: the episode ends in failure
        assert failed and buf.reward[n - 1] == -1.0 and np.all(buf.reward[: n - 1] == 0.0)
    # the step chaining: the input of J(t-1) at t+1 has the state of the critic input at t
    sd = STATE_DIM[st["model"]]
    np.testing.assert_allclose(buf.prev_input[1:n, :sd], buf.input[: n - 1, :sd], atol=1e-15)
    np.testing.assert_allclose(buf.prev_input[1:n, sd:], buf.action[1:n], atol=0)


def test_spacecraft_input_scale_divides_the_network_inputs():
    """The kernel's critic input is the state over input_scale (the reference agrees above)."""
    scale = [0.1, 0.2, 0.1, 0.05, 0.1, 0.1]
    st = resolve_settings("spacecraft", overrides={"max_steps": 5, "input_scale": scale})
    rng = np.random.default_rng(5)
    wc = init_weights(critic_spec(st), st, rng)
    wa = init_weights(actor_spec(st), st, rng)
    n, _, _, buf = _kernel_episode(st, wc, wa, initial_state(st))
    np.testing.assert_array_equal(buf.input[:n, :6], buf.next_state[:n] / np.array(scale))


def test_learning_rate_schedules_agree():
    cfg_st = resolve_settings("cartpole", overrides={"preset": "si_wang"})
    cfg = kernel_settings(cfg_st)
    rates = [kernels.learning_rates(t, cfg, 1.0) for t in range(40)]
    assert rates[0] == (0.3, 0.3) and rates[4] == (0.3, 0.3)
    assert rates[5][0] == pytest.approx(0.25) and rates[29][0] == pytest.approx(0.05)
    assert rates[30] == (0.005, 0.005) and rates[39] == (0.005, 0.005)
    for t, r in enumerate(rates):
        assert r == learning_rates(cfg_st, t, 1.0)
    sc = resolve_settings("spacecraft")
    assert kernels.learning_rates(7, kernel_settings(sc), 1.2) == (0.01 * 1.2, 1e-3)
