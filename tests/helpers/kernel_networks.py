"""The compiled ADHDP kernel's pieces at the settings-vector level, for the tests that hold them
against torch autograd (tests/test_adhdp_gradients.py, tests/test_step_records.py), and the
package's arithmetic tanh over arrays (tests/test_numerics.py).

The kernel itself calls these pieces on its compile-time network shape; here (as in the
kernel's critic_forward, critic_action_gradient and actor_forward) the shape comes from cfg at
run time, the full gradients are formed (the kernel's cycles take them in rank-one
form), and :func:`adhdp_update` runs one time step alone.
"""

from __future__ import annotations

from numba import njit

import critic_landscape.adhdp.kernels as kernels
from critic_landscape.numerics import tanh_of_scaled, tanh_throughput

_JIT = {"cache": True, "error_model": "numpy", "fastmath": {"contract"}}  # as the kernel's


@njit(**_JIT)
def critic_backward(wc, x, h, dJ, cfg, grad) -> None:
    """grad = dJ * dJ/dw_c: dJ p_i for w2_i, dJ w2_i p_i'(q_i) x_j for w1_ij (appendix)."""
    sd, ad, nh, _, bias, zs = kernels.network_shape(cfg)
    n_in = sd + ad
    o_b1, o_w2 = kernels.mlp_offsets(n_in, nh, bias)
    for i in range(nh):
        grad[o_w2 + i] = dJ * h[i]
        dq = dJ * wc[o_w2 + i] * kernels.squash_slope(h[i], zs)
        for j in range(n_in):
            grad[i * n_in + j] = dq * x[j]
        if bias:
            grad[o_b1 + i] = dq
    if bias:
        grad[o_w2 + nh] = dJ


@njit(**_JIT)
def actor_backward(wa, xs, g, u, du, cfg, dg, grad) -> None:
    """grad = sum_k du_k du_k/dw_a, du the upstream dE_a/du (appendix actor equations); dg
    (actor_hidden,) is scratch for dE_a/dg."""
    n_in, n_out, _, nh, bias, zs = kernels.network_shape(cfg)
    o_b1, o_w2 = kernels.mlp_offsets(n_in, nh, bias)
    o_b2 = o_w2 + n_out * nh
    for i in range(nh):
        dg[i] = 0.0
    for k in range(n_out):
        dv = du[k] * kernels.squash_slope(u[k], zs)
        row = o_w2 + k * nh
        for i in range(nh):
            grad[row + i] = dv * g[i]
            dg[i] += wa[row + i] * dv
        if bias:
            grad[o_b2 + k] = dv
    for i in range(nh):
        dh = dg[i] * kernels.squash_slope(g[i], zs)
        if bias:
            grad[o_b1 + i] = dh
        for j in range(n_in):
            grad[i * n_in + j] = dh * xs[j]


_UPDATES: dict[tuple, object] = {}


def _update_kernel(shape: tuple):
    """kernels.adhdp_step with ``shape`` as constants, as the episode kernel sees it."""

    @njit(**_JIT)
    def update(
        wc, wa, wt, xs_new, x_p, J_prev, r, failed, lr_c, lr_a, t_global, cfg,
        x_c, x_next, dJdu_first,
    ):  # fmt: skip
        s = kernels.make_scratch(cfg)
        return kernels.adhdp_step(
            wc, wa, wt, xs_new, x_p, J_prev, r, failed, lr_c, lr_a, t_global, cfg, shape, s,
            x_c, x_next, dJdu_first,
        )  # fmt: skip

    return update


def adhdp_update(
    wc, wa, wt, xs_new, x_p, J_prev, r, failed, lr_c, lr_a, t_global, cfg, x_c, x_next, dJdu
) -> tuple:
    """One ADHDP learning step, kernels.adhdp_step (its docstring has the arguments and the
    returned (E_c, e_c, |dw_c|^2, J(t)))."""
    shape = kernels.kernel_shape(cfg)
    if shape not in _UPDATES:
        _UPDATES[shape] = _update_kernel(shape)
    return _UPDATES[shape](
        wc, wa, wt, xs_new, x_p, J_prev, r, bool(failed), lr_c, lr_a, int(t_global), cfg,
        x_c, x_next, dJdu,
    )  # fmt: skip


@njit(**_JIT)
def tanh_of_scaled_array(q, zs, out) -> None:
    """out[:] = tanh(zs q[:] / 2) by numerics.tanh_of_scaled, as the kernel's layers call it."""
    for i in range(q.shape[0]):
        out[i] = tanh_of_scaled(q[i], zs)


# the landscape engine's flags, which its inlined tanh compiles with
@njit(cache=True, error_model="numpy", fastmath={"nsz", "arcp", "contract", "afn", "reassoc"})
def tanh_throughput_array(x, out) -> None:
    """out[:] = tanh(x[:]) by numerics.tanh_throughput, as the landscape engine calls it."""
    for i in range(x.shape[0]):
        out[i] = tanh_throughput(x[i])
