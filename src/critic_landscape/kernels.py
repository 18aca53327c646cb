"""The compiled ADHDP training loop (numba, float64), one episode per call, both systems.

Read top to bottom like a cleanrl script: activations, network forward/backward, the critic
cycles, the actor cycles, one ADHDP time step (:func:`adhdp_update`), then the episode loop
(:func:`run_episode`). The update rule follows the paper's appendix and Si & Wang's reference
code (DESIGN.md section 4):

1. apply the current action u(t-1) to x(t-1) -> x(t), failure flag, r(t);
2. u(t) = actor(x(t)), critic input x_c(t) = [x(t)/scale, u(t)];
3. critic cycles on that fixed input, J(t) recomputed every cycle:
   e_c = gamma J(t) - (J(t-1) - r(t)), E_c = 1/2 e_c^2, dE_c/dw_c = gamma e_c dJ(t)/dw_c
   (J(t-1) is a stored number: the gradient flows through J(t) only);
4. optional rescaling of the critic layers (Si & Wang);
5. actor cycles, u(t) and J(t) recomputed every cycle: e_a = J(t) - U_c, U_c = 0,
   dE_a/dw_a = e_a dJ/du du/dw_a (backpropagated through the critic);
6. J(t), u(t) with the updated weights: u(t) is the action applied next, J(t) the next J(t-1).
   A failure step is learned from (steps 3-5) and then ends the episode.

Everything the caller needs to keep lives in arrays it passes in; the inner cycles allocate
nothing. Network sizes and settings arrive in one packed float64 vector ``cfg`` (C_* indices).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .systems import (
    SC_TSCALE,
    cartpole_failed,
    cartpole_reward,
    cartpole_step,
    spacecraft_failed,
    spacecraft_reward,
    spacecraft_step,
)

# Packed configuration vector (float64) shared by every kernel; built by training.kernel_config.
(
    C_MODEL,  # 0 cart-pole, 1 spacecraft
    C_STATE_DIM,
    C_ACTION_DIM,
    C_CRITIC_HIDDEN,
    C_ACTOR_HIDDEN,
    C_BIAS,  # 0/1
    C_ACT,  # 0 bipolar tanh(q/2), 1 tanh
    C_GAMMA,
    C_LR_CRITIC,
    C_LR_ACTOR,
    C_SCHEDULE,  # 0 constant, 1 si_wang
    C_LR_START,
    C_LR_DECAY,
    C_LR_EVERY,
    C_LR_FLOOR,
    C_LR_FLOOR_BELOW,
    C_CRITIC_EPOCHS,
    C_ACTOR_EPOCHS,
    C_CRITIC_TOL,
    C_ACTOR_TOL,
    C_RESCALE_MAX,  # 0: off
    C_WEIGHT_LIMIT,
    C_MAX_STEPS,
    N_CONFIG,
) = range(24)

MODEL_IDS = {"cartpole": 0, "spacecraft": 1}
ACTIVATION_IDS = {"bipolar": 0, "tanh": 1}

# Status codes returned by run_episode.
OK, NONFINITE_WEIGHTS, WEIGHT_LIMIT, NONFINITE_STATE = 0, 1, 2, 3
STATUS_REASONS = {
    OK: "",
    NONFINITE_WEIGHTS: "non-finite weights",
    WEIGHT_LIMIT: "weight magnitude beyond weight_limit",
    NONFINITE_STATE: "non-finite state",
}


# --- activations -----------------------------------------------------------------------------
@njit(cache=True, inline="always")
def squash(q: float, kind: int) -> float:
    """bipolar sigmoid (1 - e^-q)/(1 + e^-q) = tanh(q/2) (kind 0) or tanh(q) (kind 1)."""
    z = q if kind == 0 else 2.0 * q
    # (e^z - 1)/(e^z + 1) = tanh(z/2): one exp is about twice as fast as libm tanh; beyond
    # |z| = 40 the result is +-1 to double precision (and e^z would overflow past 709)
    if z > 40.0:
        return 1.0
    if z < -40.0:
        return -1.0
    e = math.exp(z)
    return (e - 1.0) / (e + 1.0)


@njit(cache=True, inline="always")
def squash_slope(y: float, kind: int) -> float:
    """Derivative of :func:`squash` written in its output y: (1 - y^2)/2 or 1 - y^2."""
    if kind == 0:
        return 0.5 * (1.0 - y * y)
    return 1.0 - y * y


# --- one-hidden-layer MLP on the flat layout W1, [b1], W2, [b2] -------------------------------
@njit(cache=True, inline="always")
def mlp_offsets(n_in: int, n_hidden: int, bias: bool) -> tuple[int, int]:
    """Start of b1 and of W2 in the flat vector (b2 starts n_out * n_hidden after W2)."""
    o_b1 = n_hidden * n_in
    return o_b1, o_b1 + (n_hidden if bias else 0)


@njit(cache=True, inline="always")
def sgd_step(w, grad, lr) -> None:
    """w <- w - lr grad."""
    for i in range(w.shape[0]):
        w[i] -= lr * grad[i]


# --- critic and actor ------------------------------------------------------------------------
@njit(cache=True, inline="always")
def critic_forward(wc, x, cfg, h) -> float:
    """J(x) = sum_i w2_i p_i + b2, p_i = squash(q_i), q_i = sum_j w1_ij x_j + b1_i (appendix).

    h receives the hidden outputs p_i.
    """
    n_in = int(cfg[C_STATE_DIM]) + int(cfg[C_ACTION_DIM])
    nh = int(cfg[C_CRITIC_HIDDEN])
    bias = cfg[C_BIAS] > 0
    act = int(cfg[C_ACT])
    o_b1, o_w2 = mlp_offsets(n_in, nh, bias)
    J = wc[o_w2 + nh] if bias else 0.0
    for i in range(nh):
        q = wc[o_b1 + i] if bias else 0.0
        row = i * n_in
        for j in range(n_in):
            q += wc[row + j] * x[j]
        p = squash(q, act)
        h[i] = p
        J += wc[o_w2 + i] * p
    return J


@njit(cache=True, inline="always")
def critic_backward(wc, x, h, dJ, cfg, grad) -> None:
    """grad = dJ * dJ/dw_c: dJ p_i for w2_i, dJ w2_i p_i'(q_i) x_j for w1_ij (appendix)."""
    n_in = int(cfg[C_STATE_DIM]) + int(cfg[C_ACTION_DIM])
    nh = int(cfg[C_CRITIC_HIDDEN])
    bias = cfg[C_BIAS] > 0
    act = int(cfg[C_ACT])
    o_b1, o_w2 = mlp_offsets(n_in, nh, bias)
    for i in range(nh):
        grad[o_w2 + i] = dJ * h[i]
        dq = dJ * wc[o_w2 + i] * squash_slope(h[i], act)
        row = i * n_in
        for j in range(n_in):
            grad[row + j] = dq * x[j]
        if bias:
            grad[o_b1 + i] = dq
    if bias:
        grad[o_w2 + nh] = dJ


@njit(cache=True, inline="always")
def critic_state_preactivation(wc, xs, cfg, q0) -> None:
    """q0_i = b1_i + sum_{j < state_dim} w1_ij xs_j: the state's share of the critic's hidden
    inputs, fixed during the actor cycles (the critic does not change there)."""
    sd = int(cfg[C_STATE_DIM])
    n_in = sd + int(cfg[C_ACTION_DIM])
    nh = int(cfg[C_CRITIC_HIDDEN])
    bias = cfg[C_BIAS] > 0
    o_b1, _ = mlp_offsets(n_in, nh, bias)
    for i in range(nh):
        q = wc[o_b1 + i] if bias else 0.0
        row = i * n_in
        for j in range(sd):
            q += wc[row + j] * xs[j]
        q0[i] = q


@njit(cache=True, inline="always")
def critic_forward_action(wc, q0, u, cfg, h) -> float:
    """J([xs, u]) from the state's share q0 of the hidden inputs (see critic_forward)."""
    sd, ad = int(cfg[C_STATE_DIM]), int(cfg[C_ACTION_DIM])
    n_in = sd + ad
    nh = int(cfg[C_CRITIC_HIDDEN])
    bias = cfg[C_BIAS] > 0
    act = int(cfg[C_ACT])
    _, o_w2 = mlp_offsets(n_in, nh, bias)
    J = wc[o_w2 + nh] if bias else 0.0
    for i in range(nh):
        q = q0[i]
        row = i * n_in + sd
        for k in range(ad):
            q += wc[row + k] * u[k]
        p = squash(q, act)
        h[i] = p
        J += wc[o_w2 + i] * p
    return J


@njit(cache=True, inline="always")
def critic_action_gradient(wc, h, cfg, dJdu) -> None:
    """dJ/du (action_dim,) = sum_i w2_i p_i'(q_i) w1_{i, n+k}: the critic's action inputs."""
    sd, ad = int(cfg[C_STATE_DIM]), int(cfg[C_ACTION_DIM])
    n_in, nh = sd + ad, int(cfg[C_CRITIC_HIDDEN])
    _, o_w2 = mlp_offsets(n_in, nh, cfg[C_BIAS] > 0)
    act = int(cfg[C_ACT])
    for k in range(ad):
        dJdu[k] = 0.0
    for i in range(nh):
        dq = wc[o_w2 + i] * squash_slope(h[i], act)
        for k in range(ad):
            dJdu[k] += dq * wc[i * n_in + sd + k]


@njit(cache=True, inline="always")
def actor_forward(wa, xs, cfg, g, u) -> None:
    """u_k = squash(v_k), v_k = sum_i w2_ki g_i + b2_k, g_i = squash(h_i), h_i = W1 xs + b1.

    g receives the hidden outputs, u (action_dim,) the action in [-1, 1].
    """
    n_in, nh, n_out = int(cfg[C_STATE_DIM]), int(cfg[C_ACTOR_HIDDEN]), int(cfg[C_ACTION_DIM])
    bias = cfg[C_BIAS] > 0
    act = int(cfg[C_ACT])
    o_b1, o_w2 = mlp_offsets(n_in, nh, bias)
    o_b2 = o_w2 + n_out * nh
    for i in range(nh):
        q = wa[o_b1 + i] if bias else 0.0
        row = i * n_in
        for j in range(n_in):
            q += wa[row + j] * xs[j]
        g[i] = squash(q, act)
    for k in range(n_out):
        v = wa[o_b2 + k] if bias else 0.0
        row = o_w2 + k * nh
        for i in range(nh):
            v += wa[row + i] * g[i]
        u[k] = squash(v, act)


@njit(cache=True, inline="always")
def actor_backward(wa, xs, g, u, du, cfg, dg, grad) -> None:
    """grad = sum_k du_k du_k/dw_a, du the upstream dE_a/du (appendix actor equations).

    dg (actor_hidden,) is scratch for dE_a/dg.
    """
    n_in, nh, n_out = int(cfg[C_STATE_DIM]), int(cfg[C_ACTOR_HIDDEN]), int(cfg[C_ACTION_DIM])
    bias = cfg[C_BIAS] > 0
    act = int(cfg[C_ACT])
    o_b1, o_w2 = mlp_offsets(n_in, nh, bias)
    o_b2 = o_w2 + n_out * nh
    for i in range(nh):
        dg[i] = 0.0
    for k in range(n_out):
        dv = du[k] * squash_slope(u[k], act)
        row = o_w2 + k * nh
        for i in range(nh):
            grad[row + i] = dv * g[i]
            dg[i] += wa[row + i] * dv
        if bias:
            grad[o_b2 + k] = dv
    for i in range(nh):
        dh = dg[i] * squash_slope(g[i], act)
        if bias:
            grad[o_b1 + i] = dh
        row = i * n_in
        for j in range(n_in):
            grad[row + j] = dh * xs[j]


@njit(cache=True)
def rescale_critic(wc, cfg) -> None:
    """Si & Wang: divide each critic layer (weights and bias) by its max|w| if above the bound."""
    bound = cfg[C_RESCALE_MAX]
    if bound <= 0.0:
        return
    n_in = int(cfg[C_STATE_DIM]) + int(cfg[C_ACTION_DIM])
    nh = int(cfg[C_CRITIC_HIDDEN])
    _, o_w2 = mlp_offsets(n_in, nh, cfg[C_BIAS] > 0)
    for a, b in ((0, o_w2), (o_w2, wc.shape[0])):  # layer 1: W1 [b1]; layer 2: W2 [b2]
        m = 0.0
        for i in range(a, b):
            m = max(m, abs(wc[i]))
        if m > bound:
            for i in range(a, b):
                wc[i] /= m


# --- one ADHDP time step ---------------------------------------------------------------------
@njit(cache=True)
def critic_cycles(wc, x, J_prev, r, lr, cfg, h, grad) -> float:
    """Critic inner cycles on the fixed input x; returns E_c at the first evaluation."""
    gamma = cfg[C_GAMMA]
    E_first = 0.0
    for k in range(int(cfg[C_CRITIC_EPOCHS])):
        Jt = critic_forward(wc, x, cfg, h)
        e_c = gamma * Jt - (J_prev - r)
        E_c = 0.5 * e_c * e_c
        if k == 0:
            E_first = E_c
        if E_c <= cfg[C_CRITIC_TOL]:
            break
        critic_backward(wc, x, h, gamma * e_c, cfg, grad)  # dE_c/dJ(t) = gamma e_c
        sgd_step(wc, grad, lr)
    return E_first


@njit(cache=True)
def actor_cycles(wa, wc, xs, lr, cfg, g, u, q0, h, dJdu, du, dg, grad, dJdu_first) -> None:
    """Actor inner cycles on the scaled state xs; u(t) and J(t) recomputed every cycle.

    dJdu_first receives dJ/du at the first cycle (before any actor update).
    """
    ad = int(cfg[C_ACTION_DIM])
    critic_state_preactivation(wc, xs, cfg, q0)
    for k in range(int(cfg[C_ACTOR_EPOCHS])):
        actor_forward(wa, xs, cfg, g, u)
        Jt = critic_forward_action(wc, q0, u, cfg, h)
        critic_action_gradient(wc, h, cfg, dJdu)
        if k == 0:
            for i in range(ad):
                dJdu_first[i] = dJdu[i]
        e_a = Jt  # J(t) - U_c, U_c = 0
        if 0.5 * e_a * e_a <= cfg[C_ACTOR_TOL]:
            break
        for i in range(ad):
            du[i] = e_a * dJdu[i]  # dE_a/du
        actor_backward(wa, xs, g, u, du, cfg, dg, grad)
        sgd_step(wa, grad, lr)


@njit(cache=True)
def adhdp_update(wc, wa, xs_new, J_prev, r, lr_c, lr_a, cfg, x_c, x_next, dJdu_first) -> tuple:
    """One ADHDP learning step on the scaled new state xs_new (state_dim,).

    Fills x_c (the critic input of the critic cycles), x_next (the input of J(t) after the
    actor cycles, i.e. the next step's J(t-1) input) and dJdu_first. Returns
    (E_c at the first critic evaluation, J(t) after the actor cycles).
    """
    sd, ad = int(cfg[C_STATE_DIM]), int(cfg[C_ACTION_DIM])
    hc = np.empty(int(cfg[C_CRITIC_HIDDEN]))
    g = np.empty(int(cfg[C_ACTOR_HIDDEN]))
    dg = np.empty(int(cfg[C_ACTOR_HIDDEN]))
    q0 = np.empty(int(cfg[C_CRITIC_HIDDEN]))
    u = np.empty(ad)
    dJdu = np.empty(ad)
    du = np.empty(ad)
    grad_c = np.empty(wc.shape[0])
    grad_a = np.empty(wa.shape[0])
    # new action u(t) from the actor before learning; critic input [x(t), u(t)]
    actor_forward(wa, xs_new, cfg, g, u)
    for i in range(sd):
        x_c[i] = xs_new[i]
        x_next[i] = xs_new[i]
    for i in range(ad):
        x_c[sd + i] = u[i]
    E_c = critic_cycles(wc, x_c, J_prev, r, lr_c, cfg, hc, grad_c)
    rescale_critic(wc, cfg)
    actor_cycles(wa, wc, xs_new, lr_a, cfg, g, u, q0, hc, dJdu, du, dg, grad_a, dJdu_first)
    # J(t) and u(t) with the updated networks
    actor_forward(wa, xs_new, cfg, g, u)
    for i in range(ad):
        x_next[sd + i] = u[i]
    J_next = critic_forward(wc, x_next, cfg, hc)
    return E_c, J_next


# --- environment and schedule ----------------------------------------------------------------
@njit(cache=True)
def env_step(s, a, p, model):
    """(x(t), failed, r(t)) after applying actor output a (action_dim,) to x(t-1) = s.

    Cart-pole: bang-bang force from the sign of a[0], r = -1 at failure. Spacecraft: torque
    torque_scale * a, r = x(t)'P x(t) + M'QM (a cost of the state reached).
    """
    if model == 0:
        s_new = cartpole_step(s, a[0], p)
        failed = cartpole_failed(s_new, p)
        return s_new, failed, cartpole_reward(s_new, failed, p)
    M = p[SC_TSCALE] * a
    s_new = spacecraft_step(s, M, p)
    failed = spacecraft_failed(s_new, p)
    return s_new, failed, spacecraft_reward(s_new, M, p)


@njit(cache=True)
def learning_rates(t, cfg, critic_factor) -> tuple[float, float]:
    """(critic, actor) rates at step t (0-based) of the episode; see agents.learning_rates."""
    if cfg[C_SCHEDULE] == 1:
        lr = cfg[C_LR_START] - cfg[C_LR_DECAY] * (t // int(cfg[C_LR_EVERY]))
        if lr < cfg[C_LR_FLOOR_BELOW]:
            lr = cfg[C_LR_FLOOR]
        return lr * critic_factor, lr
    return cfg[C_LR_CRITIC] * critic_factor, cfg[C_LR_ACTOR]


@njit(cache=True)
def weights_status(wc, wa, limit) -> int:
    """OK, NONFINITE_WEIGHTS or WEIGHT_LIMIT for the two flat weight vectors."""
    status = OK
    for w in (wc, wa):
        for i in range(w.shape[0]):
            v = w[i]
            if not math.isfinite(v):
                return NONFINITE_WEIGHTS
            if abs(v) > limit:
                status = WEIGHT_LIMIT
    return status


# --- the episode -----------------------------------------------------------------------------
@njit(cache=True)
def run_episode(
    wc, wa, cfg, p, scale, s0, critic_factor,
    rec_state, rec_action, rec_next_state, rec_reward, rec_failed, rec_input, rec_prev_input,
    step_loss, step_dJdu,
) -> tuple[int, bool, int]:  # fmt: skip
    """Train online for one episode from state s0; wc and wa are updated in place.

    Per step t the rec_* rows receive x(t-1), u(t-1), x(t), r(t), the failure flag, the critic
    cycles' input and the input that produced J(t-1); step_loss[t] E_c at the first critic
    evaluation, step_dJdu[t] dJ/du at the first actor cycle. All buffers have max_steps rows.
    Returns (steps executed, failed, status): status != OK stops at that step (divergence).
    """
    sd, ad = int(cfg[C_STATE_DIM]), int(cfg[C_ACTION_DIM])
    model = int(cfg[C_MODEL])
    n_in = sd + ad
    g = np.empty(int(cfg[C_ACTOR_HIDDEN]))
    hc = np.empty(int(cfg[C_CRITIC_HIDDEN]))
    a = np.empty(ad)
    xs = np.empty(sd)
    prev_input = np.empty(n_in)
    x_c = np.empty(n_in)
    x_next = np.empty(n_in)
    dJdu = np.empty(ad)

    # J(t-1) of the first step: the critic of [x(0), u(0)] with the episode's initial weights
    s = s0.copy()
    for i in range(sd):
        xs[i] = s[i] / scale[i]
        prev_input[i] = xs[i]
    actor_forward(wa, xs, cfg, g, a)
    for i in range(ad):
        prev_input[sd + i] = a[i]
    J_prev = critic_forward(wc, prev_input, cfg, hc)

    failed = False
    status = OK
    n = 0
    for t in range(int(cfg[C_MAX_STEPS])):
        lr_c, lr_a = learning_rates(t, cfg, critic_factor)
        s_new, failed, r = env_step(s, a, p, model)
        n = t + 1
        rec_state[t] = s
        rec_action[t] = a
        rec_next_state[t] = s_new
        rec_reward[t] = r
        rec_failed[t] = failed
        rec_prev_input[t] = prev_input
        finite = True
        for i in range(sd):
            if not math.isfinite(s_new[i]):
                finite = False
            xs[i] = s_new[i] / scale[i]
        if not finite:  # nothing to learn from: stop the run with the weights still finite
            rec_input[t] = np.nan
            step_loss[t] = np.nan
            step_dJdu[t] = np.nan
            status = NONFINITE_STATE
            break
        E_c, J_next = adhdp_update(wc, wa, xs, J_prev, r, lr_c, lr_a, cfg, x_c, x_next, dJdu)
        rec_input[t] = x_c
        step_loss[t] = E_c
        step_dJdu[t] = dJdu
        status = weights_status(wc, wa, cfg[C_WEIGHT_LIMIT])
        if status != OK or failed:
            break
        # J(t) after the actor cycles becomes J(t-1); u(t) is applied next
        J_prev = J_next
        for i in range(n_in):
            prev_input[i] = x_next[i]
        for i in range(ad):
            a[i] = x_next[sd + i]
        s = s_new
    return n, failed, status
