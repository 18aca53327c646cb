"""The numpy engine for one-hidden-layer MLPSpec critics: plane losses, weight losses, plane Hessian.

On a plane ``w = c + alpha d1 + beta d2`` the hidden pre-activations are linear in the weights,
``q = Qc + alpha Qa + beta Qb``, with three (hidden, samples) arrays computed once
(:func:`hidden_preactivations`; the fused numba engine uses the same ones). Here numpy
evaluates the rest a chunk of grid points at a time. It costs a few times the numba kernel's
time per point but nothing to start, which wins below ~1e8 point x sample x hidden products:
every grid of the default configuration (:mod:`critic_landscape.landscape.loss` picks).

The exact plane Hessian is forward-mode differentiation by hand along d1 and d2 (the network
has one hidden layer, so the second directional derivatives have a closed form); tests hold it
to torch autograd's.
"""

from __future__ import annotations

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec, unflatten
from critic_landscape.landscape.batch import ReferenceBatch
from critic_landscape.landscape.projection import Plane

# phi(q) = tanh(k q) per activation; linear is phi(q) = q.
ACT_SCALE = {"linear": 1.0, "bipolar": 0.5, "tanh": 1.0}
# Floats of each of a chunk's two (points, hidden, samples) buffers: 512 kB, so both stay in
# a 2 MB L2 cache (benchmarks/landscape_throughput.py).
CHUNK_FLOATS = 1 << 16


def plane_points(alpha: np.ndarray, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Plane coordinates as two contiguous float64 vectors (G,) of the same length."""
    A = np.ascontiguousarray(alpha, dtype=np.float64).reshape(-1)
    B = np.ascontiguousarray(beta, dtype=np.float64).reshape(-1)
    if A.shape != B.shape:
        raise CriticLandscapeError("alpha and beta must have the same number of points")
    return A, B


def mlp_parts(
    spec: MLPSpec, plane: Plane
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float]]:
    """(W1 (h, n_in), b1 (h,), w2 (h,), b2) of the centre, d1 and d2, in that order."""
    if spec.n_out != 1:
        raise CriticLandscapeError(f"a critic has one output, this MLPSpec has {spec.n_out}")
    if plane.n_params != spec.n_params:
        raise CriticLandscapeError(
            f"plane has {plane.n_params} weights, the critic {spec.n_params}"
        )
    out = []
    for v in (plane.center, plane.directions[0], plane.directions[1]):
        W1, b1, W2, b2 = unflatten(spec, v)
        out.append((W1, b1, W2[0], float(b2[0])))
    return out


def hidden_preactivations(
    spec: MLPSpec, parts: list[tuple[np.ndarray, np.ndarray, np.ndarray, float]], x: np.ndarray
) -> list[np.ndarray]:
    """k (W1 x + b1) (h, N) of the centre, d1 and d2 for inputs x (N, n_in), k the activation's."""
    if x.shape[1] != spec.n_in:
        raise CriticLandscapeError(f"critic takes {spec.n_in} inputs, the batch has {x.shape[1]}")
    k = ACT_SCALE[spec.activation]
    return [np.ascontiguousarray(k * (W1 @ x.T + b1[:, None])) for W1, b1, _, _ in parts]


def _out(spec: MLPSpec, o: np.ndarray) -> np.ndarray:
    return o if spec.output == "linear" else np.tanh(ACT_SCALE[spec.output] * o)


def plane_error_chunks(
    spec: MLPSpec, plane: Plane, alpha: np.ndarray, beta: np.ndarray, batch: ReferenceBatch
):
    """Per-sample errors e = sum_c c J_w(x_c) - y at plane points, a chunk of points at a time:
    yields (first point g0, errors (m, N)), the buffer reused between chunks (copy to keep)."""
    A, B = plane_points(alpha, beta)
    parts = mlp_parts(spec, plane)
    terms = [(c, hidden_preactivations(spec, parts, x)) for c, x in batch.terms]
    y = batch.target
    if not all(np.all(np.isfinite(q)) for _, qs in terms for q in qs) or not (
        np.all(np.isfinite(y)) and np.all(np.isfinite(A)) and np.all(np.isfinite(B))
    ):
        raise CriticLandscapeError("non-finite values in the plane, the batch or the grid")
    w2 = np.stack([p[2] for p in parts])  # (3, h): centre, d1, d2
    b2 = np.array([p[3] for p in parts])
    n, h = batch.n_samples, spec.n_hidden
    step = max(1, CHUNK_FLOATS // (n * h))
    q = np.empty((step, h, n))  # pre-activations, then activations, of a chunk of points
    tmp = np.empty((step, h, n))
    for g0 in range(0, A.size, step):
        m = min(step, A.size - g0)
        a, b = A[g0 : g0 + m], B[g0 : g0 + m]
        coef = np.stack([np.ones(m), a, b], axis=1)  # (m, 3)
        w = (coef @ w2)[:, None, :]  # (m, 1, h) output weights per point
        bias = (coef @ b2)[:, None]
        e = np.broadcast_to(-y, (m, n)).copy()
        for c, (qc, qa, qb) in terms:
            act, t2 = q[:m], tmp[:m]
            np.multiply(a[:, None, None], qa, out=act)
            act += qc
            np.multiply(b[:, None, None], qb, out=t2)
            act += t2
            np.tanh(act, out=act)
            J = np.matmul(w, act)[:, 0, :] + bias
            e += c * _out(spec, J)
        yield g0, e


def numpy_plane_loss(
    spec: MLPSpec, plane: Plane, alpha: np.ndarray, beta: np.ndarray, batch: ReferenceBatch
) -> np.ndarray:
    """Loss (G,) at plane points (alpha[g], beta[g]), a chunk of points at a time."""
    A, _ = plane_points(alpha, beta)
    sse = np.empty(A.size)
    for g0, e in plane_error_chunks(spec, plane, alpha, beta, batch):
        sse[g0 : g0 + e.shape[0]] = np.einsum("gn,gn->g", e, e)
    return sse / (2.0 * batch.n_samples)


def numpy_plane_squared_errors(
    spec: MLPSpec, plane: Plane, alpha: np.ndarray, beta: np.ndarray, batch: ReferenceBatch
) -> np.ndarray:
    """Per-sample 1/2 e^2 (G, N) at plane points: the loss is its mean over samples, and a
    bootstrap's loss its weighted mean. Computed a block of samples at a time for all points
    (a whole grid per block: few, large numpy calls, whatever the batch size)."""
    A, B = plane_points(alpha, beta)
    parts = mlp_parts(spec, plane)
    terms = [(c, hidden_preactivations(spec, parts, x)) for c, x in batch.terms]
    w2 = np.stack([p[2] for p in parts])  # (3, h)
    b2 = np.array([p[3] for p in parts])
    coef = np.stack([np.ones(A.size), A, B], axis=1)  # (G, 3)
    w = coef @ w2  # (G, h) output weights per point
    bias = coef @ b2  # (G,)
    n, h = batch.n_samples, spec.n_hidden
    out = np.empty((A.size, n))
    block = max(1, (1 << 21) // max(1, A.size * h))  # ~16 MB of activations per block
    for s0 in range(0, n, block):
        s1 = min(n, s0 + block)
        e = np.broadcast_to(-batch.target[s0:s1], (A.size, s1 - s0)).copy()
        for c, (qc, qa, qb) in terms:
            act = np.multiply(A[:, None, None], qa[None, :, s0:s1])  # (G, h, b)
            act += qc[None, :, s0:s1]
            act += B[:, None, None] * qb[None, :, s0:s1]
            np.tanh(act, out=act)
            J = np.matmul(w[:, None, :], act)[:, 0, :] + bias[:, None]
            e += c * _out(spec, J)
        out[:, s0:s1] = 0.5 * e * e
    return out


def mlp_weight_loss(spec: MLPSpec, weights: np.ndarray, batch: ReferenceBatch) -> np.ndarray:
    """Loss (M,) of weight vectors (M, P), anywhere in weight space (the recorded path)."""
    W = np.asarray(weights, dtype=np.float64).reshape(-1, spec.n_params)
    k = ACT_SCALE[spec.activation]
    step = max(1, CHUNK_FLOATS // (batch.n_samples * spec.n_hidden))
    out = np.empty(W.shape[0])
    for m0 in range(0, W.shape[0], step):
        W1, b1, W2, b2 = unflatten(spec, W[m0 : m0 + step])
        e = np.broadcast_to(-batch.target, (W1.shape[0], batch.n_samples)).copy()
        for c, x in batch.terms:
            act = np.tanh(k * (np.einsum("mhi,ni->mhn", W1, x) + b1[:, :, None]))
            J = _out(spec, np.matmul(W2[:, :1, :], act)[:, 0, :] + b2[:, :1])
            e += c * J
        out[m0 : m0 + step] = np.einsum("mn,mn->m", e, e)
    return out / (2.0 * batch.n_samples)


def mlp_plane_hessian(
    spec: MLPSpec, plane: Plane, batch: ReferenceBatch, per_sample: bool = False
) -> np.ndarray:
    """Exact (2, 2) Hessian of f(a, b) = L(c + a d1 + b d2) at (0, 0); loss per coordinate^2.

    per_sample: return the per-sample terms (2, 2, N) instead, whose mean is the Hessian (before
    symmetrizing; a bootstrap weights them).

    With q = k(W1 x + b1) linear in the weights, h = tanh(q), o = w2 . h + b2 and J = psi(o):
    dh_u = (1 - h^2) dq_u, d2h_uv = -2 h (1 - h^2) dq_u dq_v, do_u = u2 . h + w2 . dh_u + ub2,
    d2o_uv = u2 . dh_v + v2 . dh_u + w2 . d2h_uv; J's derivatives follow by the chain rule, and
    H_uv = mean_t (dP_u dP_v + e d2P_uv) for the prediction P = sum of the batch's J terms.
    """
    parts = mlp_parts(spec, plane)
    (_, _, w2, b2), (_, _, u2, ub2), (_, _, v2, vb2) = parts
    e = -batch.target.copy()
    dP = np.zeros((2, batch.n_samples))
    d2P = np.zeros((2, 2, batch.n_samples))
    for c, x in batch.terms:
        q, dq_u, dq_v = hidden_preactivations(spec, parts, x)
        h = np.tanh(q)
        s = 1.0 - h * h
        dh = (s * dq_u, s * dq_v)
        ddh = -2.0 * h * s
        dirs = ((u2, ub2), (v2, vb2))
        o = w2 @ h + b2
        do = [d[0] @ h + w2 @ dh[i] + d[1] for i, d in enumerate(dirs)]
        dqs = (dq_u, dq_v)
        d2o = [
            [
                dirs[i][0] @ dh[j] + dirs[j][0] @ dh[i] + w2 @ (ddh * dqs[i] * dqs[j])
                for j in range(2)
            ]
            for i in range(2)
        ]
        if spec.output == "linear":
            J, d1, d2 = o, 1.0, 0.0
        else:
            ko = ACT_SCALE[spec.output]
            J = np.tanh(ko * o)
            d1 = ko * (1.0 - J * J)
            d2 = -2.0 * ko * J * d1
        e = e + c * J
        for i in range(2):
            dP[i] += c * d1 * do[i]
            for j in range(2):
                d2P[i, j] += c * (d2 * do[i] * do[j] + d1 * d2o[i][j])
    terms = dP[:, None, :] * dP[None, :, :] + e * d2P
    if per_sample:
        return terms
    H = terms.mean(axis=-1)
    return 0.5 * (H + H.T)


def mlp_center_gradient(spec: MLPSpec, center: np.ndarray, batch: ReferenceBatch) -> np.ndarray:
    """Exact gradient (P,) of L(w) = mean_t 1/2 (sum_c c J_w(x_c,t) - y_t)^2 at w = ``center``,
    targets y as the batch holds them (frozen), in the flat layout of ``spec``.

    With q = k(W1 x + b1), h = tanh(q), o = w2 . h + b2, J = psi(o): dJ/dw2 = psi' h,
    dJ/db2 = psi', dJ/db1 = psi' w2 (1 - h^2) k, dJ/dW1 = dJ/db1 x^T.
    """
    if spec.n_out != 1:
        raise CriticLandscapeError(f"a critic has one output, this MLPSpec has {spec.n_out}")
    W1, b1, W2, b2 = unflatten(spec, np.asarray(center, dtype=np.float64))
    k = ACT_SCALE[spec.activation]
    w2 = W2[0]
    parts = []
    e = -batch.target.copy()
    for c, x in batch.terms:
        h = np.tanh(k * (x @ W1.T + b1))  # (N, h)
        o = h @ w2 + b2[0]
        if spec.output == "linear":
            J, d1 = o, np.ones_like(o)
        else:
            ko = ACT_SCALE[spec.output]
            J = np.tanh(ko * o)
            d1 = ko * (1.0 - J * J)
        e = e + c * J
        parts.append((c, x, h, d1))
    n = batch.n_samples
    gW1 = np.zeros_like(W1)
    gb1 = np.zeros_like(b1)
    gW2 = np.zeros_like(W2)
    gb2 = np.zeros_like(b2)
    for c, x, h, d1 in parts:
        g = c * e * d1 / n  # dL/dJ per sample, (N,)
        gW2[0] += g @ h
        gb2[0] += g.sum()
        gq = (g[:, None] * w2[None, :]) * (1.0 - h * h) * k  # (N, h)
        gb1 += gq.sum(axis=0)
        gW1 += gq.T @ x
    blocks = [gW1.ravel()]
    if spec.bias:
        blocks.append(gb1)
    blocks.append(gW2.ravel())
    if spec.bias:
        blocks.append(gb2)
    return np.concatenate(blocks)
