"""The compiled ADHDP training loop (numba, float64), one episode per call, both systems.

Read top to bottom like a cleanrl script: the network shape and scratch vectors, activations,
network forward passes and gradients, the critic cycles of each update form, the actor cycles,
one ADHDP time step (:func:`adhdp_step`), the episode loop, then the entry point
:func:`run_episode`, compiled once per network shape. The update rule
follows the paper's appendix and Si & Wang's reference code (docs/design.md section 4):

1. apply the current action u(t-1) to x(t-1) -> x(t), failure flag, r(t);
2. u(t) = actor(x(t)), critic input x_c(t) = [x(t)/scale, u(t)]; x_p = the input of J(t-1);
3. critic cycles, in the form ``critic_update`` names (docs/training.md, "Critic update forms"):

   * ``si2001`` (the appendix): e_c = gamma J(x_c) - (J(t-1) - r(t)), J(t-1) a number fixed
     for the step (the target critic's J(x_p) if one is kept), gradient gamma e_c dJ(x_c)/dw;
   * ``residual``: the same e_c with J(t-1) = J_w(x_p) recomputed every cycle and
     differentiated too: gradient e_c (gamma dJ(x_c)/dw - dJ(x_p)/dw);
   * ``td0``: e_c = J_w(x_p) - y, y = r(t) + gamma J(x_c) fixed for the step (the target
     critic's, if kept; y = r(t) at a failure step), gradient e_c dJ(x_p)/dw;

   each cycle's gradient optionally clipped to a norm (critic_grad_clip, as
   torch.nn.utils.clip_grad_norm_) and with L2 decay (critic_weight_decay, as SGD's);
4. optional rescaling of the critic layers (Si & Wang);
5. actor cycles, u(t) and J(t) recomputed every cycle: e_a = J(t) - U_c, U_c = 0,
   dE_a/dw_a = e_a dJ/du du/dw_a (backpropagated through the critic), optionally clipped and
   decayed like the critic's;
6. J(t), u(t) with the updated weights: u(t) is the action applied next, J(t) the next J(t-1);
   the target critic, if kept, moves towards the critic (target_critic_tau) or is copied
   (every target_critic_every steps). A failure step is learned from (steps 3-6) and then
   ends the episode.

Besides the step's inputs, each step keeps (StepTrace) the signed critic error of step 3's first
evaluation (its E_c = e_c^2 / 2 is the step's critic loss), the squared norm of the critic's
whole change in steps 3-4, and the actor weights after step 5.

Speed (docs/training.md, Performance): the cycles take each plain gradient step, but with the
first layers' steps in rank-one (residual: rank-two) form (see "critic cycles"); the sigmoid is
evaluated without libm so that a layer's units are squashed in SIMD; the layer widths are
compile-time constants. Everything the caller needs to keep lives in arrays it passes in; the
inner cycles allocate nothing. Network sizes and settings arrive in one packed float64 vector
``cfg`` (C_* indices), the per-step outputs in one StepTrace of arrays. Named settings cost the
same: ``cfg.gamma`` from a namedtuple of the same fields, made from this source by substituting
every ``cfg[C_NAME]`` read, trains bit-identically at 1.01x (cart-pole) and 0.98x (spacecraft)
the steps per second of the vector, within the +-5% spread of the repetitions
(benchmarks/kernel_settings_forms.py, default settings, 5 x 150000 steps each).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from critic_landscape import CriticLandscapeError
from critic_landscape.envs.systems import (
    SC_TSCALE,
    cartpole_failed,
    cartpole_reward,
    cartpole_step,
    spacecraft_failed,
    spacecraft_step,
    spacecraft_training_reward,
)
from critic_landscape.numerics import tanh_of_scaled

# Compilation flags of every kernel here. error_model="numpy": no ZeroDivisionError checks,
# which would keep the squash loops from vectorizing. fastmath "contract" only: fused
# multiply-adds (deterministic for a given build, and shorter dependency chains in the
# cycles); never nnan/ninf, which would let LLVM delete the divergence checks.
_JIT = {"cache": True, "error_model": "numpy", "fastmath": {"contract"}}
_INLINE = {**_JIT, "inline": "always"}
# The environment, the schedule and the divergence check keep numba's defaults, set explicitly:
# numba compiles a callee with its caller's fastmath and error_model unless the callee sets
# them, and caches it so; the dynamics (systems.py) and the schedule must stay the plain IEEE
# arithmetic that their Python-side callers and twins get.
_JIT_PLAIN = {"cache": True, "error_model": "python", "fastmath": False}

# Packed settings vector (float64) shared by every kernel; built by training.kernel_settings.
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
    C_CRITIC_UPDATE,  # CRITIC_UPDATE_IDS
    C_TARGET_TAU,  # 0: off
    C_TARGET_EVERY,  # 0: off
    C_CRITIC_CLIP,  # 0: off
    C_CRITIC_DECAY,
    C_ACTOR_CLIP,  # 0: off
    C_ACTOR_DECAY,
    N_CONFIG,
) = range(31)

MODEL_IDS = {"cartpole": 0, "spacecraft": 1}
ACTIVATION_IDS = {"bipolar": 0, "tanh": 1}
SI2001, RESIDUAL, TD0 = 0, 1, 2
CRITIC_UPDATE_IDS = {"si2001": SI2001, "residual": RESIDUAL, "td0": TD0}
# torch.nn.utils.clip_grad_norm_'s guard against a zero norm, kept so that both clip alike.
CLIP_EPS = 1e-6

# Status codes returned by run_episode.
OK, NONFINITE_WEIGHTS, WEIGHT_LIMIT, NONFINITE_STATE = 0, 1, 2, 3
STATUS_REASONS = {
    OK: "",
    NONFINITE_WEIGHTS: "non-finite weights",
    WEIGHT_LIMIT: "weight magnitude beyond weight_limit",
    NONFINITE_STATE: "non-finite state",
}


# --- network shape and scratch -----------------------------------------------------------------
@njit(**_INLINE)
def network_shape(cfg) -> tuple:
    """(state_dim, action_dim, critic_hidden, actor_hidden, bias, zs) from the packed cfg.

    zs is the squash's z-scale (numerics.tanh_of_scaled): 1 for the bipolar sigmoid, 2 for
    tanh. The episode kernels get this tuple as compile-time constants (see "Specialization"
    below; kernel_shape is the same tuple, from Python).
    """
    return (
        int(cfg[C_STATE_DIM]),
        int(cfg[C_ACTION_DIM]),
        int(cfg[C_CRITIC_HIDDEN]),
        int(cfg[C_ACTOR_HIDDEN]),
        cfg[C_BIAS] > 0,
        1.0 if int(cfg[C_ACT]) == 0 else 2.0,
    )


# Every vector the inner cycles need, allocated once per episode (make_scratch).
Scratch = namedtuple(
    "Scratch",
    [
        "cq",  # (critic_hidden,) critic hidden pre-activations q
        "cp",  # (critic_hidden,) critic hidden outputs p
        "cacc",  # (critic_hidden,) pending critic first-layer step, sum over cycles of lr dE_c/dq
        "cq2",  # (critic_hidden,) residual: pre-activations of the second input x_p
        "cp2",  # (critic_hidden,) residual: hidden outputs at x_p
        "cacc2",  # (critic_hidden,) residual: pending first-layer step on x_p
        "cq0",  # (critic_hidden,) the state's share of q (actor cycles)
        "cd",  # (critic_hidden,) dJ/dq (actor cycles)
        "ah",  # (actor_hidden,) actor hidden pre-activations h
        "ag",  # (actor_hidden,) actor hidden outputs g
        "aacc",  # (actor_hidden,) pending actor first-layer step, sum of lr dE_a/dh
        "adh",  # (actor_hidden,) dE_a/dh of the current cycle
        "av",  # (action_dim,) actor output pre-activations v
        "au",  # (action_dim,) actor outputs u
        "adv",  # (action_dim,) lr dE_a/dv
        "dJdu",  # (action_dim,) dJ/du
        "cw0",  # (critic_param,) critic weights at the start of the step (its traced change)
    ],
)


# The per-step buffers run_episode fills, step t in row t (step_trace makes them). They live only
# for the training loop: the run and record files keep copies of some episodes' rows.
StepTrace = namedtuple(
    "StepTrace",
    [
        "state",  # (rows, state_dim) x(t-1)
        "action",  # (rows, action_dim) u(t-1), the action applied
        "next_state",  # (rows, state_dim) x(t)
        "reward",  # (rows,) r(t)
        "failed",  # (rows,) bool, x(t) is a failure
        "input",  # (rows, state_dim + action_dim) x_c(t), the critic cycles' input
        "prev_input",  # (rows, state_dim + action_dim) x_p, the input that produced J(t-1)
        "loss",  # (rows,) E_c = e_c^2 / 2 at the first critic evaluation
        "dJdu",  # (rows, action_dim) dJ/du at the first actor cycle
        "actor_weights",  # (rows, actor_param) the actor weights after the step's actor cycles
        "td_error",  # (rows,) the signed critic error e_c of loss
        "update_sq",  # (rows,) |dw_c|^2 of the step's whole critic change (cycles, rescaling)
    ],
)
# At a non-finite state x(t) the run stops: that row's input, loss, dJdu, td_error and
# update_sq are NaN and its actor_weights the unchanged weights.


@njit(**_JIT)
def make_scratch(cfg) -> Scratch:
    """Scratch vectors for the shape in cfg, their lengths read from cfg at run time.

    On purpose: LLVM does not vectorize a loop whose trip count it knows to be below 16, so
    the loops over a layer's units that should run in SIMD (:func:`squash_layer`, and the
    updates of the pre-activations it reads, whose vector stores then feed its vector loads
    directly) run to these lengths; the other loops run to the shape's constants.
    """
    nc, na, ad = int(cfg[C_CRITIC_HIDDEN]), int(cfg[C_ACTOR_HIDDEN]), int(cfg[C_ACTION_DIM])
    bias = cfg[C_BIAS] > 0
    _, o_w2 = mlp_offsets(int(cfg[C_STATE_DIM]) + ad, nc, bias)
    n_critic = o_w2 + nc + (1 if bias else 0)
    return Scratch(
        np.zeros(nc), np.zeros(nc), np.zeros(nc), np.zeros(nc), np.zeros(nc), np.zeros(nc),
        np.zeros(nc), np.zeros(nc),
        np.zeros(na), np.zeros(na), np.zeros(na), np.zeros(na),
        np.zeros(ad), np.zeros(ad), np.zeros(ad), np.zeros(ad),
        np.zeros(n_critic),
    )  # fmt: skip


# --- activations -----------------------------------------------------------------------------
# The squash tanh(zs q / 2) is the package's arithmetic tanh (numerics.tanh_of_scaled, in the
# form for these latency-bound cycles): no libm call, so that squash_layer vectorizes.


@njit(**_JIT)
def squash_slope(y: float, zs: float) -> float:
    """Derivative of the squash tanh(zs q / 2) written in its output y: zs (1 - y^2) / 2."""
    return 0.5 * zs * (1.0 - y * y)


@njit(**_INLINE)
def squash_layer(q, out, zs: float) -> None:
    """out = tanh(zs q / 2) over the whole of out, in SIMD (a layer's squashes are independent;
    make_scratch says why out's length must not be a compile-time constant)."""
    for i in range(out.shape[0]):
        out[i] = tanh_of_scaled(q[i], zs)


# --- one-hidden-layer MLP on the flat layout W1, [b1], W2, [b2] -------------------------------
@njit(**_JIT)
def mlp_offsets(n_in: int, n_hidden: int, bias: bool) -> tuple[int, int]:
    """Start of b1 and of W2 in the flat vector (b2 starts n_out * n_hidden after W2)."""
    o_b1 = n_hidden * n_in
    return o_b1, o_b1 + (n_hidden if bias else 0)


@njit(**_JIT)
def hidden_preactivation(w, x, n_in: int, nh: int, bias: bool, q) -> None:
    """q_i = sum_j w1_ij x_j + b1_i: the first layer of the flat vector w on the input x."""
    o_b1 = nh * n_in
    for i in range(nh):
        s = w[o_b1 + i] if bias else 0.0
        for j in range(n_in):
            s += w[i * n_in + j] * x[j]
        q[i] = s


@njit(**_JIT)
def input_dot(x, y, n_in: int, bias: bool) -> float:
    """x.y (+ 1 for the bias input): q_i at input y moves by -(this) per unit step on dE/dq_i
    taken at input x (x = y: the input's own squared norm)."""
    s = 1.0 if bias else 0.0
    for j in range(n_in):
        s += x[j] * y[j]
    return s


@njit(**_JIT)
def apply_first_layer_update(w, acc, x, n_in: int, nh: int, bias: bool, shrink: float) -> None:
    """W1 = shrink W1 - acc outer x, b1 = shrink b1 - acc: the cycles' summed rank-one steps.

    shrink: the product over the cycles of the weight-decay factors (1 - lr lambda), 1 without
    decay; acc then holds each cycle's step decayed by the cycles after it.
    """
    o_b1 = nh * n_in
    for i in range(nh):
        for j in range(n_in):
            w[i * n_in + j] = shrink * w[i * n_in + j] - acc[i] * x[j]
        if bias:
            w[o_b1 + i] = shrink * w[o_b1 + i] - acc[i]


@njit(**_JIT)
def clip_factor(norm2: float, max_norm: float) -> float:
    """min(1, max_norm / (|g| + CLIP_EPS)) for |g|^2 = norm2, as clip_grad_norm_; 1 if off."""
    if max_norm <= 0.0:
        return 1.0
    c = max_norm / (math.sqrt(norm2) + CLIP_EPS)
    return c if c < 1.0 else 1.0


# --- critic and actor ------------------------------------------------------------------------
@njit(**_INLINE)
def critic_output(wc, p, shape) -> float:
    """J = sum_i w2_i p_i + b2 from the hidden outputs p."""
    sd, ad, nh, _, bias, _ = shape
    _, o_w2 = mlp_offsets(sd + ad, nh, bias)
    J = wc[o_w2 + nh] if bias else 0.0
    for i in range(nh):
        J += wc[o_w2 + i] * p[i]
    return J


@njit(**_INLINE)
def critic_value(wc, x, shape, q, p) -> float:
    """J(x) = sum_i w2_i p_i + b2, p_i = squash(q_i), q_i = sum_j w1_ij x_j + b1_i (appendix);
    q and p receive the hidden pre-activations and outputs (they may be the same array)."""
    sd, ad, nh, _, bias, zs = shape
    hidden_preactivation(wc, x, sd + ad, nh, bias, q)
    squash_layer(q, p, zs)
    return critic_output(wc, p, shape)


@njit(**_INLINE)
def critic_value_of_action(wc, q0, u, shape, q, p) -> float:
    """J([xs, u]) from the state's share q0 of the hidden pre-activations (critic_value)."""
    sd, ad, nh, _, _, zs = shape
    n_in = sd + ad
    for i in range(q.shape[0]):
        s = q0[i]
        for k in range(ad):
            s += wc[i * n_in + sd + k] * u[k]
        q[i] = s
    squash_layer(q, p, zs)
    return critic_output(wc, p, shape)


@njit(**_JIT)
def critic_state_preactivation(wc, xs, shape, q0) -> None:
    """q0_i = b1_i + sum_{j < state_dim} w1_ij xs_j: the state's share of the critic's hidden
    pre-activations, fixed during the actor cycles (the critic does not change there)."""
    sd, ad, nh, _, bias, _ = shape
    n_in = sd + ad
    o_b1, _ = mlp_offsets(n_in, nh, bias)
    for i in range(nh):
        s = wc[o_b1 + i] if bias else 0.0
        for j in range(sd):
            s += wc[i * n_in + j] * xs[j]
        q0[i] = s


@njit(**_INLINE)
def critic_action_grad(wc, p, shape, d, dJdu) -> None:
    """dJ/du_k = sum_i w2_i p_i'(q_i) w1_{i, n+k}; d (critic_hidden,) receives dJ/dq_i."""
    sd, ad, nh, _, bias, zs = shape
    n_in = sd + ad
    _, o_w2 = mlp_offsets(n_in, nh, bias)
    for i in range(nh):
        d[i] = wc[o_w2 + i] * squash_slope(p[i], zs)
    for k in range(ad):
        s = 0.0  # one sum per action in a local: an accumulator in memory is a slow chain
        for i in range(nh):
            s += d[i] * wc[i * n_in + sd + k]
        dJdu[k] = s


@njit(**_INLINE)
def actor_value(wa, xs, shape, h, g, v, u) -> None:
    """u_k = squash(v_k), v_k = sum_i w2_ki g_i + b2_k, g_i = squash(h_i), h = W1 xs + b1;
    h, g, v, u receive the layers (h and g, v and u may be the same arrays)."""
    sd, ad, _, nh, bias, zs = shape
    hidden_preactivation(wa, xs, sd, nh, bias, h)
    squash_layer(h, g, zs)
    _, o_w2 = mlp_offsets(sd, nh, bias)
    o_b2 = o_w2 + ad * nh
    for k in range(ad):
        s = wa[o_b2 + k] if bias else 0.0
        for i in range(nh):
            s += wa[o_w2 + k * nh + i] * g[i]
        v[k] = s
    squash_layer(v, u, zs)


# --- the networks at the settings-vector level (the truth's rollouts and critic beside them) ---


@njit(**_JIT)
def critic_forward(wc, x, cfg, h) -> float:
    """J(x) (critic_value); h (critic_hidden,) receives the hidden outputs p_i."""
    return critic_value(wc, x, network_shape(cfg), h, h)


@njit(**_JIT)
def critic_action_gradient(wc, h, cfg, dJdu) -> None:
    """dJ/du (action_dim,) at the hidden outputs h (critic_action_grad)."""
    critic_action_grad(wc, h, network_shape(cfg), np.empty(h.shape[0]), dJdu)


@njit(**_JIT)
def actor_forward(wa, xs, cfg, g, u) -> None:
    """u(xs) (actor_value); g receives the hidden outputs, u (action_dim,) the action."""
    actor_value(wa, xs, network_shape(cfg), g, g, u, u)


@njit(**_JIT)
def rescale_critic(wc, bound, shape) -> None:
    """Si & Wang: divide each critic layer (weights and bias) by its max|w| if above bound > 0."""
    if bound <= 0.0:
        return
    sd, ad, nh, _, bias, _ = shape
    _, o_w2 = mlp_offsets(sd + ad, nh, bias)
    for a, b in ((0, o_w2), (o_w2, wc.shape[0])):  # layer 1: W1 [b1]; layer 2: W2 [b2]
        m = 0.0
        for i in range(a, b):
            m = max(m, abs(wc[i]))
        if m > bound:
            for i in range(a, b):
                wc[i] /= m


# --- critic cycles ---------------------------------------------------------------------------
# Within one step every critic cycle sees the same input(s) and every actor cycle the same
# state xs, so a cycle's first-layer gradient is the rank one (dE/dq) outer (input) (two such
# terms for the residual form). Its only effect on the next cycle is through the hidden
# pre-activations, which move by -lr dE/dq_i (input.input' + 1) (the 1 for the bias): the
# cycles keep q up to date in O(hidden) instead of recomputing W1 input in O(hidden * inputs),
# sum the steps lr dE/dq over the cycles and apply them to W1 (and b1) once at the end
# (apply_first_layer_update). Weight decay scales every weight by (1 - lr lambda) per cycle:
# q and the pending sums are scaled alike, and W1 by the product of the factors at the end.
# The gradient norm that the clip needs is O(hidden) too: |dE/dq_i|^2 (input.input + 1) per
# row of W1. The same update as the plain gradient step of every cycle, up to rounding (the
# tests hold it to the torch reference at 1e-10). The output layers are updated every cycle:
# their input, the hidden outputs, changes from cycle to cycle.
@njit(**_INLINE)
def critic_cycles(wc, x, scale, y, lr, cfg, shape, s) -> float:
    """Critic cycles on E = 1/2 (scale J_w(x) - y)^2, input x and target y fixed.

    si2001: x = x_c, scale = gamma, y = J(t-1) - r(t); td0: x = x_p, scale = 1,
    y = r(t) + gamma J(x_c). Returns the signed error e = scale J_w(x) - y at the first
    evaluation (E = e^2 / 2 there); wc is fully updated on return (its first layer included),
    before any rescaling.
    """
    sd, ad, nh, _, bias, zs = shape
    n_in = sd + ad
    _, o_w2 = mlp_offsets(n_in, nh, bias)
    tol, clip = cfg[C_CRITIC_TOL], cfg[C_CRITIC_CLIP]
    decay = 1.0 - lr * cfg[C_CRITIC_DECAY]
    q, p, acc = s.cq, s.cp, s.cacc
    hidden_preactivation(wc, x, n_in, nh, bias, q)
    xx = input_dot(x, x, n_in, bias)
    for i in range(nh):
        acc[i] = 0.0
    shrink = 1.0
    e_first = 0.0
    for k in range(int(cfg[C_CRITIC_EPOCHS])):
        squash_layer(q, p, zs)
        e_c = scale * critic_output(wc, p, shape) - y
        E_c = 0.5 * e_c * e_c
        if k == 0:
            e_first = e_c
        if E_c <= tol:
            break
        g = scale * e_c  # dE/dJ
        step = lr * g
        if clip > 0.0:  # |grad|^2 = g^2 (|p|^2 + 1 + sum_i (w2_i p_i')^2 (x.x + 1))
            n2 = 1.0 if bias else 0.0
            for i in range(nh):
                d = wc[o_w2 + i] * squash_slope(p[i], zs)
                n2 += p[i] * p[i] + d * d * xx
            step *= clip_factor(g * g * n2, clip)
        for i in range(p.shape[0]):
            dq = step * wc[o_w2 + i] * squash_slope(p[i], zs)  # lr dE_c/dq_i, old w2_i
            wc[o_w2 + i] = decay * wc[o_w2 + i] - step * p[i]
            acc[i] = decay * acc[i] + dq
            q[i] = decay * q[i] - dq * xx
        if bias:
            wc[o_w2 + nh] = decay * wc[o_w2 + nh] - step
        shrink *= decay
    apply_first_layer_update(wc, acc, x, n_in, nh, bias, shrink)
    return e_first


@njit(**_INLINE)
def residual_critic_cycles(wc, xc, xp, r, lr, cfg, shape, s) -> float:
    """Critic cycles on E = 1/2 e^2, e = gamma J_w(xc) - J_w(xp) + r, both terms recomputed
    and differentiated every cycle (the full Bellman-residual gradient).

    Returns the signed e at the first evaluation (E = e^2 / 2 there); wc fully updated on
    return, before any rescaling.
    """
    sd, ad, nh, _, bias, zs = shape
    n_in = sd + ad
    _, o_w2 = mlp_offsets(n_in, nh, bias)
    gamma, tol, clip = cfg[C_GAMMA], cfg[C_CRITIC_TOL], cfg[C_CRITIC_CLIP]
    decay = 1.0 - lr * cfg[C_CRITIC_DECAY]
    qc, pc, accc = s.cq, s.cp, s.cacc
    qp, pp, accp = s.cq2, s.cp2, s.cacc2
    hidden_preactivation(wc, xc, n_in, nh, bias, qc)
    hidden_preactivation(wc, xp, n_in, nh, bias, qp)
    x_cc = input_dot(xc, xc, n_in, bias)
    x_cp = input_dot(xc, xp, n_in, bias)
    x_pp = input_dot(xp, xp, n_in, bias)
    for i in range(nh):
        accc[i] = 0.0
        accp[i] = 0.0
    shrink = 1.0
    e_first = 0.0
    for k in range(int(cfg[C_CRITIC_EPOCHS])):
        squash_layer(qc, pc, zs)
        squash_layer(qp, pp, zs)
        e_c = gamma * critic_output(wc, pc, shape) - critic_output(wc, pp, shape) + r
        E_c = 0.5 * e_c * e_c
        if k == 0:
            e_first = e_c
        if E_c <= tol:
            break
        step = lr * e_c
        if clip > 0.0:  # row i of W1 (and b1_i): a_i xc + b_i xp, a_i, b_i per unit of e
            n2 = (gamma - 1.0) * (gamma - 1.0) if bias else 0.0
            for i in range(nh):
                v = gamma * pc[i] - pp[i]
                a = gamma * wc[o_w2 + i] * squash_slope(pc[i], zs)
                b = -wc[o_w2 + i] * squash_slope(pp[i], zs)
                n2 += v * v + a * a * x_cc + 2.0 * a * b * x_cp + b * b * x_pp
            step *= clip_factor(e_c * e_c * n2, clip)
        for i in range(pc.shape[0]):
            w2 = wc[o_w2 + i]
            dqc = step * gamma * w2 * squash_slope(pc[i], zs)  # lr dE/dq_i at xc
            dqp = -step * w2 * squash_slope(pp[i], zs)  # lr dE/dq_i at xp
            wc[o_w2 + i] = decay * w2 - step * (gamma * pc[i] - pp[i])
            accc[i] = decay * accc[i] + dqc
            accp[i] = decay * accp[i] + dqp
            qc[i] = decay * qc[i] - dqc * x_cc - dqp * x_cp
            qp[i] = decay * qp[i] - dqc * x_cp - dqp * x_pp
        if bias:
            wc[o_w2 + nh] = decay * wc[o_w2 + nh] - step * (gamma - 1.0)
        shrink *= decay
    apply_first_layer_update(wc, accc, xc, n_in, nh, bias, shrink)
    apply_first_layer_update(wc, accp, xp, n_in, nh, bias, 1.0)
    return e_first


@njit(**_JIT)
def update_target(wt, wc, cfg, t_global: int) -> None:
    """Target critic after step t_global (0-based, counted over the run): w_targ <- tau w +
    (1 - tau) w_targ (target_critic_tau), or a copy every target_critic_every steps."""
    tau, every = cfg[C_TARGET_TAU], int(cfg[C_TARGET_EVERY])
    if tau > 0.0:
        for i in range(wt.shape[0]):
            wt[i] = tau * wc[i] + (1.0 - tau) * wt[i]
    elif every > 0 and (t_global + 1) % every == 0:
        for i in range(wt.shape[0]):
            wt[i] = wc[i]


# --- actor cycles ----------------------------------------------------------------------------
@njit(**_INLINE)
def actor_cycles(wa, wc, xs, lr, cfg, shape, s, dJdu_first) -> None:
    """Actor inner cycles on the scaled state xs; u(t) and J(t) recomputed every cycle.

    The critic is fixed here, so the state's share of its hidden pre-activations is computed
    once. dJdu_first receives dJ/du at the first cycle (before any actor update). wa is fully
    updated on return.
    """
    sd, ad, _, nh, bias, zs = shape
    _, o_w2 = mlp_offsets(sd, nh, bias)
    o_b2 = o_w2 + ad * nh
    tol, clip = cfg[C_ACTOR_TOL], cfg[C_ACTOR_CLIP]
    decay = 1.0 - lr * cfg[C_ACTOR_DECAY]
    h, g, acc, dh, v, u, dv, dJdu = s.ah, s.ag, s.aacc, s.adh, s.av, s.au, s.adv, s.dJdu
    critic_state_preactivation(wc, xs, shape, s.cq0)
    hidden_preactivation(wa, xs, sd, nh, bias, h)
    xx = input_dot(xs, xs, sd, bias)
    for i in range(nh):
        acc[i] = 0.0
    shrink = 1.0
    for k in range(int(cfg[C_ACTOR_EPOCHS])):
        # forward: g, v, u from the kept-up-to-date h, then J([xs, u]) and dJ/du
        squash_layer(h, g, zs)
        for j in range(ad):
            t = wa[o_b2 + j] if bias else 0.0
            for i in range(nh):
                t += wa[o_w2 + j * nh + i] * g[i]
            v[j] = t
        squash_layer(v, u, zs)
        e_a = critic_value_of_action(wc, s.cq0, u, shape, s.cq, s.cp)  # J(t) - U_c, U_c = 0
        critic_action_grad(wc, s.cp, shape, s.cd, dJdu)
        if k == 0:
            for j in range(ad):
                dJdu_first[j] = dJdu[j]
        if 0.5 * e_a * e_a <= tol:
            break
        # backward: dE_a/dv, then dE_a/dh through the old W2
        for j in range(ad):
            dv[j] = e_a * dJdu[j] * squash_slope(u[j], zs)
        for i in range(h.shape[0]):
            t = 0.0
            for j in range(ad):
                t += wa[o_w2 + j * nh + i] * dv[j]
            dh[i] = t * squash_slope(g[i], zs)
        f = lr
        if clip > 0.0:  # |grad|^2 = |dv|^2 (|g|^2 + 1) + |dh|^2 (xs.xs + 1)
            gg = 1.0 if bias else 0.0
            for i in range(nh):
                gg += g[i] * g[i]
            n2 = 0.0
            for j in range(ad):
                n2 += dv[j] * dv[j] * gg
            for i in range(nh):
                n2 += dh[i] * dh[i] * xx
            f *= clip_factor(n2, clip)
        for i in range(h.shape[0]):
            step = f * dh[i]
            acc[i] = decay * acc[i] + step
            h[i] = decay * h[i] - step * xx
        for j in range(ad):
            step = f * dv[j]
            for i in range(nh):
                wa[o_w2 + j * nh + i] = decay * wa[o_w2 + j * nh + i] - step * g[i]
            if bias:
                wa[o_b2 + j] = decay * wa[o_b2 + j] - step
        shrink *= decay
    apply_first_layer_update(wa, acc, xs, sd, nh, bias, shrink)


# --- one ADHDP time step ---------------------------------------------------------------------
@njit(**_JIT)
def squared_change(w, w0) -> float:
    """|w - w0|^2 over the flat vectors: how far a step moved the weights.

    A plain sum: its chain of adds overlaps the actor cycles that follow (nothing waits on it),
    so summing in SIMD lanes (reassoc) measured no faster.
    """
    total = 0.0
    for i in range(w.shape[0]):
        d = w[i] - w0[i]
        total += d * d
    return total


@njit(**_INLINE)
def adhdp_step(
    wc, wa, wt, xs_new, x_p, J_prev, r, failed, lr_c, lr_a, t_global, cfg, shape, s,
    x_c, x_next, dJdu_first,
):  # fmt: skip
    """One ADHDP learning step on the scaled new state xs_new (state_dim,), scratch vectors s.

    x_p: the input that produced J(t-1); J_prev: J(t-1) as stored (si2001 without a target
    critic); failed: whether x(t) is a failure; t_global: the step's index in the run (for
    target_critic_every); wt: the target critic, updated in place. Fills x_c (the critic
    input of the critic cycles), x_next (the input of J(t) after the actor cycles, i.e. the
    next step's J(t-1) input) and dJdu_first. Returns (E_c, e_c, |dw_c|^2, J(t)): E_c = e_c^2
    / 2 and the signed error e_c of the update form at the first critic evaluation, the
    squared norm of the step's whole critic weight change (cycles and rescaling), and J(t)
    after the actor cycles.
    """
    sd, ad = shape[0], shape[1]
    gamma = cfg[C_GAMMA]
    # new action u(t) from the actor before learning; critic input [x(t), u(t)]
    actor_value(wa, xs_new, shape, s.ah, s.ag, s.av, s.au)
    for i in range(sd):
        x_c[i] = xs_new[i]
        x_next[i] = xs_new[i]
    for i in range(ad):
        x_c[sd + i] = s.au[i]
    # kept so that the step's whole critic change (cycles and rescaling) can be traced: the
    # rank-one cycles never form the change itself
    for i in range(wc.shape[0]):
        s.cw0[i] = wc[i]
    form = int(cfg[C_CRITIC_UPDATE])
    targeted = cfg[C_TARGET_TAU] > 0.0 or cfg[C_TARGET_EVERY] > 0.0
    if form == RESIDUAL:
        e_c = residual_critic_cycles(wc, x_c, x_p, r, lr_c, cfg, shape, s)
    elif form == TD0:
        y = r  # nothing is bootstrapped past a failure
        if not failed:
            if targeted:
                y += gamma * critic_value(wt, x_c, shape, s.cq, s.cp)
            else:
                y += gamma * critic_value(wc, x_c, shape, s.cq, s.cp)
        e_c = critic_cycles(wc, x_p, 1.0, y, lr_c, cfg, shape, s)
    else:  # si2001: J(t-1) is the stored J of the step before, or the target critic's
        if targeted:
            J_prev = critic_value(wt, x_p, shape, s.cq, s.cp)
        e_c = critic_cycles(wc, x_c, gamma, J_prev - r, lr_c, cfg, shape, s)
    rescale_critic(wc, cfg[C_RESCALE_MAX], shape)
    dw2 = squared_change(wc, s.cw0)
    actor_cycles(wa, wc, xs_new, lr_a, cfg, shape, s, dJdu_first)
    # J(t) and u(t) with the updated networks
    actor_value(wa, xs_new, shape, s.ah, s.ag, s.av, s.au)
    for i in range(ad):
        x_next[sd + i] = s.au[i]
    J_next = critic_value(wc, x_next, shape, s.cq, s.cp)
    update_target(wt, wc, cfg, t_global)
    return 0.5 * e_c * e_c, e_c, dw2, J_next


# --- environment and schedule ----------------------------------------------------------------
@njit(**_JIT_PLAIN)
def env_step(s, a, p, model):
    """(x(t), failed, r(t)) after applying actor output a (action_dim,) to x(t-1) = s.

    Cart-pole: bang-bang force from the sign of a[0], r = -1 at failure. Spacecraft: torque
    torque_scale * a, r = x(t)'P x(t) + M'QM (a cost of the state reached), or failure_reward
    at a state-limit step when that is set.
    """
    if model == 0:
        s_new = cartpole_step(s, a[0], p)
        failed = cartpole_failed(s_new, p)
        return s_new, failed, cartpole_reward(s_new, failed, p)
    M = p[SC_TSCALE] * a
    s_new = spacecraft_step(s, M, p)
    failed = spacecraft_failed(s_new, p)
    return s_new, failed, spacecraft_training_reward(s_new, M, failed, p)


@njit(**_JIT_PLAIN)
def learning_rates(t, cfg, critic_factor) -> tuple[float, float]:
    """(critic, actor) rates at step t (0-based) of the episode; see reference.learning_rates."""
    if cfg[C_SCHEDULE] == 1:
        lr = cfg[C_LR_START] - cfg[C_LR_DECAY] * (t // int(cfg[C_LR_EVERY]))
        if lr < cfg[C_LR_FLOOR_BELOW]:
            lr = cfg[C_LR_FLOOR]
        return lr * critic_factor, lr
    return cfg[C_LR_CRITIC] * critic_factor, cfg[C_LR_ACTOR]


@njit(**_JIT_PLAIN)
def weights_status(wc, wa, limit) -> int:
    """OK, NONFINITE_WEIGHTS or WEIGHT_LIMIT for the two flat weight vectors."""
    # or-reductions without an early exit: LLVM vectorizes them (4x faster, once per step)
    nonfinite = False
    beyond = False
    for w in (wc, wa):
        for i in range(w.shape[0]):
            nonfinite |= not math.isfinite(w[i])
            beyond |= abs(w[i]) > limit
    if nonfinite:
        return NONFINITE_WEIGHTS
    return WEIGHT_LIMIT if beyond else OK


# --- the episode -----------------------------------------------------------------------------
@njit(**_INLINE)
def episode_loop(
    wc, wa, wt, cfg, shape, p, scale, s0, critic_factor, t_global, trace
) -> tuple[int, bool, int]:
    """The body of :func:`run_episode` for the network shape ``shape``."""
    sd, ad = shape[0], shape[1]
    model = int(cfg[C_MODEL])
    n_in = sd + ad
    s = make_scratch(cfg)
    a = np.empty(ad)
    xs = np.empty(sd)
    prev_input = np.empty(n_in)
    x_c = np.empty(n_in)
    x_next = np.empty(n_in)
    dJdu = np.empty(ad)

    # J(t-1) of the first step: the critic of [x(0), u(0)] with the episode's initial weights
    st = s0.copy()
    for i in range(sd):
        xs[i] = st[i] / scale[i]
        prev_input[i] = xs[i]
    actor_value(wa, xs, shape, s.ah, s.ag, s.av, s.au)
    for i in range(ad):
        a[i] = s.au[i]
        prev_input[sd + i] = a[i]
    J_prev = critic_value(wc, prev_input, shape, s.cq, s.cp)

    failed = False
    status = OK
    n = 0
    for t in range(int(cfg[C_MAX_STEPS])):
        lr_c, lr_a = learning_rates(t, cfg, critic_factor)
        s_new, failed, r = env_step(st, a, p, model)
        n = t + 1
        trace.state[t] = st
        trace.action[t] = a
        trace.next_state[t] = s_new
        trace.reward[t] = r
        trace.failed[t] = failed
        trace.prev_input[t] = prev_input
        finite = True
        for i in range(sd):
            if not math.isfinite(s_new[i]):
                finite = False
            xs[i] = s_new[i] / scale[i]
        if not finite:  # nothing to learn from: stop the run with the weights still finite
            trace.input[t] = np.nan
            trace.loss[t] = np.nan
            trace.dJdu[t] = np.nan
            trace.actor_weights[t] = wa
            trace.td_error[t] = np.nan
            trace.update_sq[t] = np.nan
            status = NONFINITE_STATE
            break
        E_c, e_c, dw2, J_next = adhdp_step(
            wc, wa, wt, xs, prev_input, J_prev, r, failed, lr_c, lr_a, t_global + t, cfg,
            shape, s, x_c, x_next, dJdu,
        )  # fmt: skip
        trace.input[t] = x_c
        trace.loss[t] = E_c
        trace.dJdu[t] = dJdu
        for i in range(wa.shape[0]):
            trace.actor_weights[t, i] = wa[i]
        trace.td_error[t] = e_c
        trace.update_sq[t] = dw2
        status = weights_status(wc, wa, cfg[C_WEIGHT_LIMIT])
        if status != OK or failed:
            break
        # J(t) after the actor cycles becomes J(t-1); u(t) is applied next
        J_prev = J_next
        for i in range(n_in):
            prev_input[i] = x_next[i]
        for i in range(ad):
            a[i] = x_next[sd + i]
        st = s_new
    return n, failed, status


# --- specialization on the network shape -----------------------------------------------------
# The layers are 1-10 units wide. With their widths known only at run time, LLVM compiled
# every tiny loop of the cycles into a vectorized body, a scalar remainder and run-time alias
# checks, and kept nothing in registers: the inner cycles ran 2-3x slower than with the widths
# as constants. So the two entry points below are compiled once per network shape, the
# network_shape tuple bound as a closure constant (numba freezes it; its disk cache is keyed
# on the closure's values, so each shape is compiled once per machine; the time: docs/benchmarks.md B2). The functions
# whose loops must see the constants are inlined by numba (inline="always"); the small leaves
# are plain kernels that LLVM inlines by itself (inlining those in numba too made the compile
# take twice as long for nothing).
_SPECIALIZED: dict[tuple, object] = {}


def _specialize(shape: tuple):
    """episode_loop with ``shape`` as constants."""

    @njit(**_JIT)
    def episode(wc, wa, wt, cfg, p, scale, s0, critic_factor, t_global, trace):
        return episode_loop(
            wc, wa, wt, cfg, shape, p, scale, s0, critic_factor, t_global, trace
        )  # fmt: skip

    return episode


def kernel_shape(cfg: np.ndarray) -> tuple:
    """The network_shape tuple of cfg, from Python (the key the kernels are compiled for)."""
    return (
        int(cfg[C_STATE_DIM]),
        int(cfg[C_ACTION_DIM]),
        int(cfg[C_CRITIC_HIDDEN]),
        int(cfg[C_ACTOR_HIDDEN]),
        bool(cfg[C_BIAS] > 0),
        1.0 if int(cfg[C_ACT]) == 0 else 2.0,
    )


def step_trace(rows: int, state_dim: int, action_dim: int, n_actor: int) -> StepTrace:
    """Zeroed StepTrace buffers of ``rows`` steps, for an actor of n_actor weights."""
    n_in = state_dim + action_dim
    return StepTrace(
        state=np.zeros((rows, state_dim)),
        action=np.zeros((rows, action_dim)),
        next_state=np.zeros((rows, state_dim)),
        reward=np.zeros(rows),
        failed=np.zeros(rows, dtype=np.bool_),
        input=np.zeros((rows, n_in)),
        prev_input=np.zeros((rows, n_in)),
        loss=np.zeros(rows),
        dJdu=np.zeros((rows, action_dim)),
        actor_weights=np.zeros((rows, n_actor)),
        td_error=np.zeros(rows),
        update_sq=np.zeros(rows),
    )


def run_episode(
    wc, wa, wt, cfg, p, scale, s0, critic_factor, t_global, trace: StepTrace
) -> tuple[int, bool, int]:
    """Train online for one episode from state s0; wc, wa and wt are updated in place.

    wt: the target critic (carried over between episodes like the weights; unused unless
    target_critic_tau or target_critic_every is set). t_global: steps run before this episode.
    trace: the step buffers (StepTrace, from :func:`step_trace`), each of at least max_steps
    rows, filled for the steps run. Returns (steps executed, failed, status): status != OK
    stops at that step (divergence).
    """
    shape = kernel_shape(cfg)
    rows = int(cfg[C_MAX_STEPS])
    want = step_trace(0, shape[0], shape[1], wa.shape[0])
    # numba does not check bounds: a short or narrow buffer would be written past its end
    for name, buf, empty in zip(StepTrace._fields, trace, want, strict=True):
        if buf.shape[0] < rows or buf.shape[1:] != empty.shape[1:] or buf.dtype != empty.dtype:
            raise CriticLandscapeError(
                f"step trace {name!r} of shape {buf.shape} and dtype {buf.dtype}: need "
                f"{rows} rows (max_steps) of width {empty.shape[1:]}, dtype {empty.dtype}"
            )
    if shape not in _SPECIALIZED:
        _SPECIALIZED[shape] = _specialize(shape)
    return _SPECIALIZED[shape](
        wc, wa, wt, cfg, p, scale, s0, critic_factor, int(t_global), trace
    )  # fmt: skip
