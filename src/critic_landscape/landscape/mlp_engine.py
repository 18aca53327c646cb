"""The fused MLP engine (numba): the loss of a one-hidden-layer MLPSpec critic over plane points.

The hidden pre-activations are linear in the weights, so ``q = Qc + alpha Qa + beta Qb`` with
three (hidden, samples) arrays precomputed once; a numba kernel then fuses the plane step, a
vectorizable tanh (:func:`critic_landscape.numerics.tanh_throughput`), the output layer and the
squared-error reduction, looping over sample blocks that stay in L2 cache. Its cost is ~one tanh per grid point x hidden unit x
sample (benchmarks/landscape_throughput.py), but importing numba and loading the compiled
kernel costs ~0.8 s per process: :mod:`critic_landscape.landscape.loss` sends small grids to
the numpy engine (:mod:`critic_landscape.landscape.mlp_numpy`) instead.
"""

from __future__ import annotations

import numba
import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.landscape.batch import ReferenceBatch
from critic_landscape.landscape.mlp_numpy import (
    ACT_SCALE,
    hidden_preactivations,
    mlp_parts,
    plane_points,
)
from critic_landscape.landscape.projection import Plane
from critic_landscape.numerics import tanh_throughput

# Bytes of the three (hidden, block) arrays the MLP kernel sweeps per sample block: well inside
# the 2 MB per-core L2 of the reference machine, so every grid point re-reads them from cache.
MLP_BLOCK_BYTES = 384 * 1024

# No nnan/ninf: those flags would let LLVM assume away the non-finite checks we rely on. The
# rest lets it vectorize the loops and reassociate the sums. numerics.tanh_throughput, inlined
# into these kernels, declares the same flags.
_FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}
_ACT_CODE = {"linear": 0, "bipolar": 1, "tanh": 2}


@numba.njit(fastmath=_FASTMATH, error_model="numpy", cache=True)
def _mlp_plane_sse(
    qc, qa, qb, w2c, w2a, w2b, b2c, b2a, b2b, out_act, out_scale, y, pred_scale, A, B, block, sse
):
    """Add sum_t (s J(t) - y_t)^2 at plane points (A[g], B[g]) to sse[g].

    qc, qa, qb: (h, N) hidden pre-activations of the centre and of the two directions (hidden
    activation scale folded in). w2*: (h,) output weights, b2*: output bias, each as centre,
    alpha-direction and beta-direction parts. Sample blocks are the outer loop so the block's
    three (h, block) slices stay in cache while every grid point sweeps them.
    """
    h, n = qc.shape
    G = A.shape[0]
    J = np.empty(block)
    for n0 in range(0, n, block):
        nb = min(block, n - n0)
        for g in range(G):
            a = A[g]
            b = B[g]
            bias = b2c + a * b2a + b * b2b
            for k in range(nb):
                J[k] = bias
            for i in range(h):
                w = w2c[i] + a * w2a[i] + b * w2b[i]
                # 1-D row views: with 2-D indexing the loop vectorizes worse (2.3 vs 1.5 ns).
                rc = qc[i, n0 : n0 + nb]
                ra = qa[i, n0 : n0 + nb]
                rb = qb[i, n0 : n0 + nb]
                for k in range(nb):
                    J[k] += w * tanh_throughput(rc[k] + a * ra[k] + b * rb[k])
            acc = 0.0
            if out_act == 0:
                for k in range(nb):
                    e = pred_scale * J[k] - y[n0 + k]
                    acc += e * e
            else:
                for k in range(nb):
                    e = pred_scale * tanh_throughput(out_scale * J[k]) - y[n0 + k]
                    acc += e * e
            sse[g] += acc


@numba.njit(fastmath=_FASTMATH, error_model="numpy", cache=True)
def _mlp_plane_sse_pair(
    qc, qa, qb, pc, pa, pb, w2c, w2a, w2b, b2c, b2a, b2b, out_act, out_scale, y, s1, s2, A, B,
    block, sse,
):  # fmt: skip
    """Add sum_t (s1 J(x_t) + s2 J(xprev_t) - y_t)^2 at plane points (A[g], B[g]) to sse[g].

    As :func:`_mlp_plane_sse` for a prediction on two inputs (the residual form): qc, qa, qb
    (h, N) are the hidden pre-activations of x, pc, pa, pb those of xprev, sharing the output
    layer. A separate kernel, so that the one-term kernel keeps its code and speed.
    """
    h, n = qc.shape
    G = A.shape[0]
    J1 = np.empty(block)
    J2 = np.empty(block)
    for n0 in range(0, n, block):
        nb = min(block, n - n0)
        for g in range(G):
            a = A[g]
            b = B[g]
            bias = b2c + a * b2a + b * b2b
            for k in range(nb):
                J1[k] = bias
                J2[k] = bias
            for i in range(h):
                w = w2c[i] + a * w2a[i] + b * w2b[i]
                # Two loops of three streams each vectorize like the one-term kernel's loop.
                rc = qc[i, n0 : n0 + nb]
                ra = qa[i, n0 : n0 + nb]
                rb = qb[i, n0 : n0 + nb]
                for k in range(nb):
                    J1[k] += w * tanh_throughput(rc[k] + a * ra[k] + b * rb[k])
                rc = pc[i, n0 : n0 + nb]
                ra = pa[i, n0 : n0 + nb]
                rb = pb[i, n0 : n0 + nb]
                for k in range(nb):
                    J2[k] += w * tanh_throughput(rc[k] + a * ra[k] + b * rb[k])
            acc = 0.0
            if out_act == 0:
                for k in range(nb):
                    e = s1 * J1[k] + s2 * J2[k] - y[n0 + k]
                    acc += e * e
            else:
                for k in range(nb):
                    e = (
                        s1 * tanh_throughput(out_scale * J1[k])
                        + s2 * tanh_throughput(out_scale * J2[k])
                        - y[n0 + k]
                    )
                    acc += e * e
            sse[g] += acc


@numba.njit(fastmath=_FASTMATH, error_model="numpy", cache=True)
def _mlp_plane_half_sq_errors(
    Q, s, w2c, w2a, w2b, b2c, b2a, b2b, out_act, out_scale, y, A, B, block, out
):  # fmt: skip
    """out[g, t] = 1/2 (sum_j s_j psi(J_j(t)) - y_t)^2 at plane points (A[g], B[g]).

    Q: (T, 3, h, N) hidden pre-activations of each of the T inputs of the prediction (centre,
    alpha and beta parts), s: (T,) their coefficients; the rest as :func:`_mlp_plane_sse`. The
    per-sample terms a bootstrap reweights, so that the grid is evaluated once for the loss and
    every resample (the loss is their mean).
    """
    T, _, h, n = Q.shape
    G = A.shape[0]
    J = np.empty(block)
    e = np.empty(block)
    for n0 in range(0, n, block):
        nb = min(block, n - n0)
        for g in range(G):
            a = A[g]
            b = B[g]
            bias = b2c + a * b2a + b * b2b
            for k in range(nb):
                e[k] = -y[n0 + k]
            for j in range(T):
                for k in range(nb):
                    J[k] = bias
                for i in range(h):
                    w = w2c[i] + a * w2a[i] + b * w2b[i]
                    rc = Q[j, 0, i, n0 : n0 + nb]
                    ra = Q[j, 1, i, n0 : n0 + nb]
                    rb = Q[j, 2, i, n0 : n0 + nb]
                    for k in range(nb):
                        J[k] += w * tanh_throughput(rc[k] + a * ra[k] + b * rb[k])
                sj = s[j]
                if out_act == 0:
                    for k in range(nb):
                        e[k] += sj * J[k]
                else:
                    for k in range(nb):
                        e[k] += sj * tanh_throughput(out_scale * J[k])
            row = out[g, n0 : n0 + nb]
            for k in range(nb):
                row[k] = 0.5 * e[k] * e[k]


def mlp_plane_loss(
    spec: MLPSpec,
    plane: Plane,
    alpha: np.ndarray,
    beta: np.ndarray,
    batch: ReferenceBatch,
    block_bytes: int = MLP_BLOCK_BYTES,
) -> np.ndarray:
    """Fast-path loss at plane points (alpha[g], beta[g]) (G,) for a one-output MLPSpec."""
    A, B = plane_points(alpha, beta)
    parts = mlp_parts(spec, plane)
    terms = batch.terms
    q = [q for _, x in terms for q in hidden_preactivations(spec, parts, x)]
    y = np.ascontiguousarray(batch.target)
    if not all(np.all(np.isfinite(a)) for a in (*q, y, A, B)):
        raise CriticLandscapeError("non-finite values in the plane, the batch or the grid")
    # Each sample block holds three (hidden, block) arrays per term.
    block = int(max(8, min(batch.n_samples, block_bytes // (24 * len(terms) * spec.n_hidden))))
    sse = np.zeros(A.size)
    w2 = [np.ascontiguousarray(part[2]) for part in parts]
    b2 = [part[3] for part in parts]
    out_act, out_scale = _ACT_CODE[spec.output], ACT_SCALE[spec.output]
    if len(terms) == 1:
        _mlp_plane_sse(
            q[0], q[1], q[2], w2[0], w2[1], w2[2], b2[0], b2[1], b2[2], out_act, out_scale,
            y, terms[0][0], A, B, block, sse,
        )  # fmt: skip
    elif len(terms) == 2:
        _mlp_plane_sse_pair(
            q[0], q[1], q[2], q[3], q[4], q[5], w2[0], w2[1], w2[2], b2[0], b2[1], b2[2],
            out_act, out_scale, y, terms[0][0], terms[1][0], A, B, block, sse,
        )  # fmt: skip
    else:
        raise CriticLandscapeError(f"the mlp engine takes one or two J terms, got {len(terms)}")
    return sse / (2.0 * batch.n_samples)


def mlp_plane_squared_errors(
    spec: MLPSpec,
    plane: Plane,
    alpha: np.ndarray,
    beta: np.ndarray,
    batch: ReferenceBatch,
    block_bytes: int = MLP_BLOCK_BYTES,
) -> np.ndarray:
    """Per-sample 1/2 e^2 (G, N) at plane points (alpha[g], beta[g]) for a one-output MLPSpec:
    the fused kernel's :func:`~critic_landscape.landscape.mlp_numpy.numpy_plane_squared_errors`
    (the loss is its mean over samples, a bootstrap's loss its weighted mean)."""
    A, B = plane_points(alpha, beta)
    parts = mlp_parts(spec, plane)
    terms = batch.terms
    Q = np.ascontiguousarray(
        np.stack([np.stack(hidden_preactivations(spec, parts, x)) for _, x in terms])
    )  # (T, 3, h, N)
    y = np.ascontiguousarray(batch.target)
    if not all(np.all(np.isfinite(a)) for a in (Q, y, A, B)):
        raise CriticLandscapeError("non-finite values in the plane, the batch or the grid")
    block = int(max(8, min(batch.n_samples, block_bytes // (24 * len(terms) * spec.n_hidden))))
    out = np.empty((A.size, batch.n_samples))
    w2 = [np.ascontiguousarray(part[2]) for part in parts]
    b2 = [part[3] for part in parts]
    _mlp_plane_half_sq_errors(
        Q, np.array([c for c, _ in terms], dtype=np.float64), w2[0], w2[1], w2[2],
        b2[0], b2[1], b2[2], _ACT_CODE[spec.output], ACT_SCALE[spec.output], y, A, B, block, out,
    )  # fmt: skip
    return out
