"""Engines of the actor loss under a frozen critic (Liu, Guo, Gill, arXiv 2603.14600).

``L_a(theta) = mean_t 1/2 (J_frozen([s_t, pi_theta(s_t)]) - U_c)^2``: the ADHDP actor's loss
(adhdp/kernels.py ``actor_cycles``: e_a = J(t) - U_c) as a function of the actor weights theta,
the critic frozen at weights ``critic_weights``, over frozen actor inputs s_t (N, state_dim).

* ``numpy`` (MLPSpec actor and critic): on a plane ``theta = c + alpha d1 + beta d2`` the
  actor's hidden pre-activations are linear in the weights (``Qc + alpha Qa + beta Qb``, from
  :func:`~critic_landscape.landscape.mlp_numpy.hidden_preactivations`), and so is the state's
  share of the critic's. A block of samples (<= ACTOR_BLOCK_FLOATS floats of such precomputed
  arrays) and a chunk of grid points at a time, so temporaries stay within a few MB whatever
  the batch length. Activations as :mod:`critic_landscape.adhdp.networks` defines them
  (``bipolar`` = tanh(q/2), the actor's output squashed by its ``output`` function).
* ``torch`` (any ``nn.Module`` actor or critic; MLPSpecs through their torch twin):
  ``torch.func.functional_call`` vmapped over chunks of actor weight vectors; the critic gets
  ``cat([states, actor(states)], -1)``. torch is imported only here, when called.

The exact 2 x 2 plane Hessian at the centre: closed-form forward mode through both networks
(numpy) or torch autograd; tests hold the two to 1e-10.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec, unflatten
from critic_landscape.landscape.mlp_numpy import (
    ACT_SCALE,
    CHUNK_FLOATS,
    hidden_preactivations,
    plane_points,
)
from critic_landscape.landscape.projection import Plane
from critic_landscape.landscape.torch_engine import (
    DEFAULT_TORCH_CHUNK_BYTES,
    TorchCritic,
    chunk_shape,
)
from critic_landscape.settings.checks import finite_real, known_name

ACTOR_ENGINES = ("auto", "numpy", "torch")
# Floats of one sample block's precomputed arrays (the actor's Qc, Qa, Qb and the critic's
# state share): 1 MB, which with the point-chunk buffers (CHUNK_FLOATS each, or one point's,
# which the block bounds) stays in a core's 2 MB L2 cache while every grid point re-reads
# them; the numpy engine's temporaries then stay within a few MB whatever the batch length (a
# test measures the peak). Measured fastest among 2^16-2^20 (51 x 51 grid, cart-pole and
# spacecraft networks, 6000 and 10000 samples).
ACTOR_BLOCK_FLOATS = 1 << 17
ACTOR_LOSS_FORMULA = "L_a = mean_t 1/2 (J_frozen([s_t, pi_theta(s_t)]) - U_c)^2"

Net = Any  # an MLPSpec or a torch.nn.Module


def check_actor_engine(engine: str) -> str:
    """Raise unless ``engine`` is one of ACTOR_ENGINES."""
    known_name(engine, ACTOR_ENGINES, "actor landscape engine")
    return engine


def pick_actor_engine(actor: Net, critic: Net, engine: str = "auto") -> str:
    """``numpy`` for an MLPSpec actor and critic under ``auto``, else ``torch``; checks ``engine``."""
    check_actor_engine(engine)
    specs = isinstance(actor, MLPSpec) and isinstance(critic, MLPSpec)
    if engine == "numpy" and not specs:
        raise CriticLandscapeError("engine 'numpy' needs an MLPSpec actor and an MLPSpec critic")
    if engine == "auto":
        return "numpy" if specs else "torch"
    return engine


def check_states(states: np.ndarray, n_in: int | None = None) -> np.ndarray:
    """Frozen actor inputs as a finite, contiguous float64 (N, state_dim) array, N >= 1."""
    x = np.ascontiguousarray(states, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] < 1 or (n_in is not None and x.shape[1] != n_in):
        want = f"(N, {n_in})" if n_in is not None else "(N, state_dim)"
        raise CriticLandscapeError(f"actor states must have shape {want}, N >= 1, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise CriticLandscapeError("actor states have non-finite values")
    return x


def check_u_c(u_c: Any) -> float:
    """The desired objective U_c: a finite number."""
    return finite_real(u_c, "u_c")


def frozen_critic_parts(
    actor: MLPSpec, critic: MLPSpec, critic_weights: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """The MLPSpec critic split at the actor's output, activation scale k folded in.

    Returns (k W1[:, :state_dim] (hc, sd), k W1[:, state_dim:] (hc, action_dim), k b1 (hc,),
    w2 (hc,), b2): J = w2 . tanh(k W1_s s + k W1_u u + k b1) + b2.
    """
    if critic.n_out != 1:
        raise CriticLandscapeError(f"a critic has one output, this MLPSpec has {critic.n_out}")
    if critic.n_in != actor.n_in + actor.n_out:
        raise CriticLandscapeError(
            f"the critic takes {critic.n_in} inputs; the actor's state ({actor.n_in}) and "
            f"action ({actor.n_out}) make {actor.n_in + actor.n_out}"
        )
    wc = np.asarray(critic_weights, dtype=np.float64)
    if wc.shape != (critic.n_params,) or not np.all(np.isfinite(wc)):
        raise CriticLandscapeError(
            f"frozen critic weights must be {critic.n_params} finite values, got shape {wc.shape}"
        )
    W1, b1, W2, b2 = unflatten(critic, wc)
    k = ACT_SCALE[critic.activation]
    sd = actor.n_in
    return k * W1[:, :sd], k * W1[:, sd:], k * b1, W2[0].copy(), float(b2[0])


def _sample_block(actor: MLPSpec, critic: MLPSpec, n: int) -> int:
    per_sample = 3 * actor.n_hidden + critic.n_hidden + actor.n_in + actor.n_out
    longest = max(1, ACTOR_BLOCK_FLOATS // per_sample)
    return -(-n // -(-n // longest))  # equal blocks: ceil(n / number of blocks)


def _chunk_sse(
    q: np.ndarray,
    W2: np.ndarray,
    b2: np.ndarray,
    squash: bool,
    parts: tuple,
    pc: np.ndarray,
    u_c: float,
    bufs: tuple[np.ndarray, np.ndarray],
) -> np.ndarray:
    """Sum over samples of (J - U_c)^2 (m,) for m actors; q (m, ha, S) their hidden
    pre-activations (overwritten), W2 (m, o, ha), b2 (m, o) output layers (already scaled by
    the output squash's k), pc (hc, S) the critic's state share, bufs (m, o, S), (m, hc, S)."""
    _, Wu, _, w2c, b2c = parts
    np.tanh(q, out=q)
    v, P = bufs
    np.matmul(W2, q, out=v)
    v += b2[:, :, None]
    if squash:
        np.tanh(v, out=v)
    if v.shape[1] == 1:  # an outer product: broadcasting beats a k = 1 matmul
        np.multiply(Wu[None, :, :], v, out=P)
    else:
        np.matmul(Wu, v, out=P)
    P += pc
    np.tanh(P, out=P)
    J = np.matmul(w2c, P)
    J += b2c - u_c
    return np.einsum("gn,gn->g", J, J)


def numpy_actor_plane_loss(
    actor: MLPSpec,
    critic: MLPSpec,
    critic_weights: np.ndarray,
    plane: Plane,
    alpha: np.ndarray,
    beta: np.ndarray,
    states: np.ndarray,
    u_c: float = 0.0,
) -> np.ndarray:
    """Actor loss (G,) at plane points (alpha[g], beta[g]): sample blocks x point chunks."""
    A, B = plane_points(alpha, beta)
    x_all = check_states(states, actor.n_in)
    parts = frozen_critic_parts(actor, critic, critic_weights)
    if plane.n_params != actor.n_params:
        raise CriticLandscapeError(
            f"plane has {plane.n_params} weights, the actor {actor.n_params}"
        )
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise CriticLandscapeError("non-finite plane coordinates")
    u_c = check_u_c(u_c)
    layers = [unflatten(actor, v) for v in (plane.center, *plane.directions)]
    ko = ACT_SCALE[actor.output]
    squash = actor.output != "linear"
    W2s = ko * np.stack([W2.reshape(-1) for _, _, W2, _ in layers])  # (3, o ha)
    b2s = ko * np.stack([b2 for _, _, _, b2 in layers])  # (3, o)
    ha, o, hc = actor.n_hidden, actor.n_out, critic.n_hidden
    n = x_all.shape[0]
    block = _sample_block(actor, critic, n)
    sse = np.zeros(A.size)
    for s0 in range(0, n, block):
        x = x_all[s0 : s0 + block]
        S = x.shape[0]
        # k (W1 x + b1) of the centre, d1 and d2 (it reads the W1, b1 of each layer tuple)
        Q = np.stack(hidden_preactivations(actor, layers, x)).reshape(3, ha * S)
        pc = parts[0] @ x.T + parts[2][:, None]
        m = max(1, CHUNK_FLOATS // (S * max(ha, hc)))
        q = np.empty((m, ha * S))
        bufs = (np.empty((m, o, S)), np.empty((m, hc, S)))
        for g0 in range(0, A.size, m):
            k = min(m, A.size - g0)
            coef = np.stack([np.ones(k), A[g0 : g0 + k], B[g0 : g0 + k]], axis=1)  # (k, 3)
            np.matmul(coef, Q, out=q[:k])
            sse[g0 : g0 + k] += _chunk_sse(
                q[:k].reshape(k, ha, S),
                (coef @ W2s).reshape(k, o, ha),
                coef @ b2s,
                squash,
                parts,
                pc,
                u_c,
                (bufs[0][:k], bufs[1][:k]),
            )
    return sse / (2.0 * n)


def numpy_actor_weight_loss(
    actor: MLPSpec,
    critic: MLPSpec,
    critic_weights: np.ndarray,
    weights: np.ndarray,
    states: np.ndarray,
    u_c: float = 0.0,
) -> np.ndarray:
    """Actor loss (M,) of actor weight vectors (M, P) anywhere in weight space (the path)."""
    W = np.asarray(weights, dtype=np.float64).reshape(-1, actor.n_params)
    x_all = check_states(states, actor.n_in)
    parts = frozen_critic_parts(actor, critic, critic_weights)
    u_c = check_u_c(u_c)
    ka = ACT_SCALE[actor.activation]
    ko = ACT_SCALE[actor.output]
    ha, o, hc = actor.n_hidden, actor.n_out, critic.n_hidden
    n = x_all.shape[0]
    block = _sample_block(actor, critic, n)
    sse = np.zeros(W.shape[0])
    for s0 in range(0, n, block):
        x = x_all[s0 : s0 + block]
        S = x.shape[0]
        pc = parts[0] @ x.T + parts[2][:, None]
        m = max(1, CHUNK_FLOATS // (S * max(ha, hc)))
        for m0 in range(0, W.shape[0], m):
            W1, b1, W2, b2 = unflatten(actor, W[m0 : m0 + m])
            k = W1.shape[0]
            q = ka * (np.matmul(W1, x.T) + b1[:, :, None])
            bufs = (np.empty((k, o, S)), np.empty((k, hc, S)))
            sse[m0 : m0 + k] += _chunk_sse(
                q, ko * W2, ko * b2, actor.output != "linear", parts, pc, u_c, bufs
            )
    return sse / (2.0 * n)


def numpy_actor_plane_hessian(
    actor: MLPSpec,
    critic: MLPSpec,
    critic_weights: np.ndarray,
    plane: Plane,
    states: np.ndarray,
    u_c: float = 0.0,
) -> np.ndarray:
    """Exact (2, 2) Hessian of f(a, b) = L_a(c + a d1 + b d2) at (0, 0); loss per coordinate^2.

    Forward mode by hand along d1, d2 (index i, j): actor q linear in theta, g = tanh(q),
    dg_i = (1 - g^2) dq_i, d2g_ij = -2 g (1 - g^2) dq_i dq_j; v = W2 g + b2, u = psi(v) with
    du = psi' dv, d2u = psi' d2v + psi'' dv_i dv_j; the critic's P = P_s + A u (A its action
    columns), h = tanh(P), J = w2 . h + b2, so dJ_i = w2 . (1 - h^2) A du_i and d2J_ij =
    w2 . [(1 - h^2) A d2u_ij - 2 h (1 - h^2) (A du_i)(A du_j)]; H_ij = mean_t (dJ_i dJ_j + e d2J_ij).
    """
    x_all = check_states(states, actor.n_in)
    parts = frozen_critic_parts(actor, critic, critic_weights)
    u_c = check_u_c(u_c)
    if plane.n_params != actor.n_params:
        raise CriticLandscapeError(
            f"plane has {plane.n_params} weights, the actor {actor.n_params}"
        )
    _, Wu, _, w2c, b2c = parts
    layers = [unflatten(actor, v) for v in (plane.center, *plane.directions)]
    W2, b2 = layers[0][2], layers[0][3]
    W2d = np.stack([layers[1][2], layers[2][2]])  # (2, o, ha)
    b2d = np.stack([layers[1][3], layers[2][3]])  # (2, o)
    ko = ACT_SCALE[actor.output]
    n = x_all.shape[0]
    # Per sample: the second-derivative arrays hold ~4x the forward's, so a quarter block.
    block = max(1, _sample_block(actor, critic, n) // 4)
    H = np.zeros((2, 2))
    for s0 in range(0, n, block):
        x = x_all[s0 : s0 + block]
        q, *dq = hidden_preactivations(actor, layers, x)
        dq = np.stack(dq)  # (2, ha, S)
        g = np.tanh(q)
        s = 1.0 - g * g
        dg = s * dq
        d2g = -2.0 * g * s * dq[:, None] * dq[None, :]  # (2, 2, ha, S)
        v = W2 @ g + b2[:, None]  # (o, S)
        dv = np.einsum("ioh,hs->ios", W2d, g) + np.einsum("oh,ihs->ios", W2, dg) + b2d[:, :, None]
        cross = np.einsum("ioh,jhs->ijos", W2d, dg)
        d2v = cross + cross.transpose(1, 0, 2, 3) + np.einsum("oh,ijhs->ijos", W2, d2g)
        if actor.output == "linear":
            u, du, d2u = v, dv, d2v
        else:
            u = np.tanh(ko * v)
            r1 = ko * (1.0 - u * u)  # psi'(v)
            r2 = -2.0 * ko * u * r1  # psi''(v)
            du = r1 * dv
            d2u = r1 * d2v + r2 * dv[:, None] * dv[None, :]
        P = parts[0] @ x.T + parts[2][:, None] + Wu @ u
        h = np.tanh(P)
        sh = 1.0 - h * h
        dP = np.einsum("co,ios->ics", Wu, du)  # (2, hc, S)
        d2P = np.einsum("co,ijos->ijcs", Wu, d2u)
        dJ = np.einsum("c,ics->is", w2c, sh * dP)
        d2J = np.einsum("c,ijcs->ijs", w2c, sh * d2P - 2.0 * h * sh * dP[:, None] * dP[None, :])
        e = w2c @ h + b2c - u_c
        H += np.einsum("is,js->ij", dJ, dJ) + np.einsum("s,ijs->ij", e, d2J)
    H /= n
    return 0.5 * (H + H.T)


class TorchActorLoss:
    """The actor loss of torch actor and critic modules (or MLPSpec twins), flat actor weights.

    :class:`~critic_landscape.landscape.torch_engine.TorchCritic` makes each float64 copy and
    its flat layout (the order of ``module.parameters()``; it serves any module). The critic is
    frozen at ``critic_weights`` in its own layout.
    """

    def __init__(self, actor: Net, critic: Net, critic_weights: np.ndarray, u_c: float = 0.0):
        import torch

        for name, net in (("actor", actor), ("critic", critic)):
            if not isinstance(net, (MLPSpec, torch.nn.Module)):
                raise CriticLandscapeError(
                    f"the {name} must be an MLPSpec or a torch.nn.Module, got {type(net).__name__}"
                )
        self.actor = TorchCritic(actor)
        self.critic = TorchCritic(critic)
        wc = self.critic.check_weights(critic_weights)
        if wc.ndim != 1 or not np.all(np.isfinite(wc)):
            raise CriticLandscapeError("frozen critic weights must be one finite vector")
        self.critic_weights = torch.tensor(wc)
        self.u_c = check_u_c(u_c)

    @property
    def n_params(self) -> int:
        return self.actor.n_params

    def action(self, w, x):
        """pi_w(x) (N, action_dim) for flat actor weights w (P,) (torch, differentiable)."""
        import torch
        from torch.func import functional_call

        net = self.actor
        params = {
            name: t.view(shape)
            for name, t, shape in zip(net.names, torch.split(w, net.sizes), net.shapes, strict=True)
        }
        return functional_call(net.module, params, (x,)).reshape(x.shape[0], -1)

    def sse(self, w, x):
        """sum_t (J_frozen([x_t, pi_w(x_t)]) - U_c)^2 (torch scalar)."""
        import torch

        xc = torch.cat([x, self.action(w, x)], dim=-1)
        e = self.critic.output(self.critic_weights, xc) - self.u_c
        return (e * e).sum()

    def chunks(self, n_samples: int, n_in: int, budget_bytes: int) -> tuple[int, int]:
        """(weight vectors, samples) per chunk keeping one chunk's activations in budget."""
        import torch

        with torch.no_grad():
            x = torch.zeros(1, n_in, dtype=torch.float64)
            n_out = self.action(torch.zeros(self.n_params, dtype=torch.float64), x).shape[1]
        elements = self.actor.activation_elements(n_in)
        elements += self.critic.activation_elements(n_in + n_out)
        return chunk_shape(8 * elements, n_samples, self.n_params, budget_bytes)

    def losses(
        self,
        n_points: int,
        weights_of: Callable[[int, int], np.ndarray],
        states: np.ndarray,
        budget_bytes: int = DEFAULT_TORCH_CHUNK_BYTES,
    ) -> np.ndarray:
        """Loss (n_points,) of the actor weights ``weights_of(g0, g1)`` returns as (g1 - g0, P)."""
        import torch
        from torch.func import vmap

        x_all = torch.as_tensor(check_states(states))
        n = x_all.shape[0]
        points, samples = self.chunks(n, x_all.shape[1], budget_bytes)
        batched = vmap(self.sse, in_dims=(0, None))
        sse = np.zeros(n_points)
        with torch.no_grad():
            for g0 in range(0, n_points, points):
                g1 = min(n_points, g0 + points)
                w = torch.as_tensor(self.actor.check_weights(weights_of(g0, g1)))
                acc = torch.zeros(g1 - g0, dtype=torch.float64)
                for s0 in range(0, n, samples):
                    acc += batched(w, x_all[s0 : s0 + samples])
                sse[g0:g1] = acc.numpy()
        return sse / (2.0 * n)

    def plane_hessian(
        self, plane: Plane, states: np.ndarray, budget_bytes: int = DEFAULT_TORCH_CHUNK_BYTES
    ) -> np.ndarray:
        """Exact (2, 2) plane Hessian at the centre by autograd, summed over sample chunks."""
        import torch

        x_all = torch.as_tensor(check_states(states))
        n = x_all.shape[0]
        _, samples = self.chunks(n, x_all.shape[1], budget_bytes)
        c = torch.tensor(plane.center)  # copies: the plane's arrays are read-only
        d = torch.tensor(plane.directions)
        H = np.zeros((2, 2))
        for s0 in range(0, n, samples):
            x = x_all[s0 : s0 + samples]
            h = torch.autograd.functional.hessian(
                lambda t, x=x: self.sse(c + t @ d, x),
                torch.zeros(2, dtype=torch.float64),
                vectorize=True,
            )
            H += h.detach().numpy()
        H /= 2.0 * n
        return 0.5 * (H + H.T)


def actor_plane_loss(
    actor: Net,
    critic: Net,
    critic_weights: np.ndarray,
    plane: Plane,
    alpha: np.ndarray,
    beta: np.ndarray,
    states: np.ndarray,
    u_c: float = 0.0,
    engine: str = "auto",
) -> np.ndarray:
    """Actor loss (G,) at plane points (alpha[g], beta[g]) of actor weight space.

    actor, critic: MLPSpecs (numpy engine) or torch modules (torch engine); critic_weights:
    the frozen critic's flat weights; states: (N, state_dim) frozen actor inputs; u_c: U_c.
    """
    A, B = plane_points(alpha, beta)
    chosen = pick_actor_engine(actor, critic, engine)
    if chosen == "numpy":
        return numpy_actor_plane_loss(actor, critic, critic_weights, plane, A, B, states, u_c)
    net = TorchActorLoss(actor, critic, critic_weights, u_c)
    if net.n_params != plane.n_params:
        raise CriticLandscapeError(f"plane has {plane.n_params} weights, the actor {net.n_params}")
    return net.losses(A.size, lambda g0, g1: plane.points(A[g0:g1], B[g0:g1]), states)


def actor_weight_loss(
    actor: Net,
    critic: Net,
    critic_weights: np.ndarray,
    weights: np.ndarray,
    states: np.ndarray,
    u_c: float = 0.0,
    engine: str = "auto",
) -> np.ndarray:
    """Actor loss of actor weight vectors (..., P), not restricted to a plane; shape (...)."""
    w = np.asarray(weights, dtype=np.float64)
    chosen = pick_actor_engine(actor, critic, engine)
    if chosen == "numpy":
        if w.shape[-1] != actor.n_params:
            raise CriticLandscapeError(
                f"actor has {actor.n_params} parameters, weights have {w.shape[-1]}"
            )
        flat = w.reshape(-1, actor.n_params)
        out = numpy_actor_weight_loss(actor, critic, critic_weights, flat, states, u_c)
        return out.reshape(w.shape[:-1])
    net = TorchActorLoss(actor, critic, critic_weights, u_c)
    flat = net.actor.check_weights(w).reshape(-1, net.n_params)
    return net.losses(flat.shape[0], lambda g0, g1: flat[g0:g1], states).reshape(w.shape[:-1])


def actor_plane_hessian(
    actor: Net,
    critic: Net,
    critic_weights: np.ndarray,
    plane: Plane,
    states: np.ndarray,
    u_c: float = 0.0,
    engine: str = "auto",
) -> np.ndarray:
    """Exact (2, 2) Hessian of the actor loss in plane coordinates at the centre."""
    if pick_actor_engine(actor, critic, engine) == "numpy":
        return numpy_actor_plane_hessian(actor, critic, critic_weights, plane, states, u_c)
    return TorchActorLoss(actor, critic, critic_weights, u_c).plane_hessian(plane, states)
