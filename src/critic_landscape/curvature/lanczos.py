"""Top Hessian eigenpairs of the critic match loss from Hessian-vector products (Lanczos).

:func:`~critic_landscape.landscape.loss.full_hessian` builds the (P, P) Hessian, which is fine
for the paper's critics (P = 36, 111) but not for a 256 x 256 head (P = 68 609: 38 GB). Here
the Hessian is only applied: v -> H v by torch autograd (double backward: reverse over
reverse), chunked over samples so that memory stays bounded whatever the batch, and
``scipy.sparse.linalg.eigsh`` (ARPACK's implicitly restarted Lanczos) finds the k eigenpairs
of largest |eigenvalue|. The result is the dense path's (tests hold eigenvalues to 1e-8
relative and the Hessian plane's directions to 1e-8), with eigenvectors signed as the PCA and
Hessian planes are (largest-|entry| component positive).

torch and scipy are imported only when one of these is called.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.landscape.batch import Critic, ReferenceBatch
from critic_landscape.landscape.projection import Plane
from critic_landscape.landscape.torch_engine import TorchCritic, batch_tensors
from critic_landscape.settings.checks import whole_number

if TYPE_CHECKING:
    from scipy.sparse.linalg import LinearOperator

# Bytes one HVP chunk may hold. A double backward keeps ~6x a forward pass's activations
# alive (measured: 214 MB above baseline for 4096 samples of a 256 x 256 head, whose forward
# activations are 34 MB), so a chunk's samples are sized from HVP_ACTIVATION_FACTOR x the
# forward footprint. Chunking costs nothing measurable there (512, 1024 or 4096 samples per
# chunk: 106, 112, 110 ms per HVP on one thread).
DEFAULT_HVP_CHUNK_BYTES = 64 * 1024**2
HVP_ACTIVATION_FACTOR = 8


def fix_sign(v: np.ndarray) -> np.ndarray:
    """v or -v, whichever has its largest-|entry| component (the first one on ties) positive.

    The sign convention of the PCA and Hessian planes (landscape.projection): fixed by the
    vector alone.
    """
    v = np.asarray(v, dtype=np.float64)
    return v if v[np.argmax(np.abs(v))] >= 0 else -v


def _finite_center(net: TorchCritic, center: np.ndarray) -> np.ndarray:
    center = net.check_weights(center)
    if center.ndim != 1:
        raise CriticLandscapeError(f"centre must be a weight vector (P,), got {center.shape}")
    if not np.all(np.isfinite(center)):
        raise CriticLandscapeError("centre weights must be finite")
    return center


class HessianVectorProduct:
    """v (P,) -> H v (P,) of the critic match loss at ``center``, by torch autograd (float64).

    L(w) = mean_t 1/2 (sum_k a_k J_w(x_kt) - y_t)^2 (TorchCritic.loss_tensor on the batch's
    terms, one or two). Samples go in chunks of ``samples`` (sized from ``chunk_bytes``); each
    chunk contributes the HVP of its share sum_chunk 1/2 e_t^2 / N, so the chunks add up to H v
    exactly, and no (P, P) array is ever built. ``calls`` counts the products made.
    """

    def __init__(
        self,
        critic: Critic,
        center: np.ndarray,
        batch: ReferenceBatch,
        chunk_bytes: int = DEFAULT_HVP_CHUNK_BYTES,
    ) -> None:
        import torch

        self.net = TorchCritic(critic)
        self.n_params = self.net.n_params
        self.center = _finite_center(self.net, center)
        self.x, self.y, self.coef = batch_tensors(batch)
        self.n_samples = batch.n_samples
        if self.x.shape[1] != self.n_samples:
            raise CriticLandscapeError("reference batch inputs and target disagree in length")
        budget = max(1, int(chunk_bytes) // HVP_ACTIVATION_FACTOR)
        most = self.net.chunks(self.n_samples, self.x.shape[2], budget, self.x.shape[0])[1]
        # Even chunks (4096 = 5 x ~820, not 4 x 1013 + 44): no call spent on a sliver.
        self.samples = -(-self.n_samples // -(-self.n_samples // most))
        # A copy: torch warns about (and must not write into) read-only numpy memory.
        self.w = torch.tensor(self.center).requires_grad_(True)
        self.calls = 0

    def __call__(self, v: np.ndarray) -> np.ndarray:
        import torch

        v = np.asarray(v, dtype=np.float64).reshape(-1)
        if v.size != self.n_params:
            raise CriticLandscapeError(f"HVP needs a vector of {self.n_params}, got {v.size}")
        vt = torch.as_tensor(v)
        out = torch.zeros(self.n_params, dtype=torch.float64)
        n = self.n_samples
        for s0 in range(0, n, self.samples):
            s1 = min(n, s0 + self.samples)
            e = self.net.prediction(self.w, self.x[:, s0:s1], self.coef) - self.y[s0:s1]
            share = 0.5 * (e * e).sum() / n
            (g,) = torch.autograd.grad(share, self.w, create_graph=True)
            (hv,) = torch.autograd.grad(g, self.w, vt)
            out += hv
        self.calls += 1
        return out.numpy()

    def operator(self) -> LinearOperator:
        """This product as a symmetric (P, P) float64 scipy LinearOperator."""
        from scipy.sparse.linalg import LinearOperator

        shape = (self.n_params, self.n_params)
        return LinearOperator(shape, matvec=self, rmatvec=self, dtype=np.float64)


def hvp_operator(
    critic: Critic,
    center: np.ndarray,
    batch: ReferenceBatch,
    chunk_bytes: int = DEFAULT_HVP_CHUNK_BYTES,
) -> LinearOperator:
    """The loss Hessian at ``center`` (P,) as a (P, P) float64 LinearOperator v -> H v.

    critic: an MLPSpec or any torch ``nn.Module``; batch: any ReferenceBatch. Units: loss per
    weight^2. Memory: one chunk of samples' double-backward graph (``chunk_bytes``), never P x P.
    """
    return HessianVectorProduct(critic, center, batch, chunk_bytes).operator()


def top_hessian_eigenpairs(
    critic: Critic,
    center: np.ndarray,
    batch: ReferenceBatch,
    k: int = 2,
    tol: float = 0.0,
    seed: int = 0,
    maxiter: int | None = None,
    chunk_bytes: int = DEFAULT_HVP_CHUNK_BYTES,
) -> tuple[np.ndarray, np.ndarray, int]:
    """The k eigenpairs of the loss Hessian at ``center`` with the largest |eigenvalue|.

    ``scipy.sparse.linalg.eigsh(which="LM")`` over :func:`hvp_operator`, started from
    ``numpy.random.default_rng(seed).standard_normal(P)`` (deterministic); tol: ARPACK's
    relative accuracy (0: machine precision); maxiter: its restarts (None: its default).

    Returns (eigenvalues (k,), eigenvectors (k, P), hvps): eigenvalues sorted by decreasing
    |lambda| (stable, so equal magnitudes keep eigsh's ascending order, as numpy's eigh does in
    landscape.projection.hessian_plane), unit eigenvectors as rows signed by :func:`fix_sign`,
    and the number of Hessian-vector products ARPACK used. Units: loss per weight^2.
    """
    from scipy.sparse.linalg import ArpackNoConvergence, eigsh

    hvp = HessianVectorProduct(critic, center, batch, chunk_bytes)
    P = hvp.n_params
    whole_number(k, "k", 1, maximum=P - 1, what=f"an integer in [1, {P - 1}] (P = {P})")
    v0 = np.random.default_rng(seed).standard_normal(P)
    try:
        values, vectors = eigsh(
            hvp.operator(), k=int(k), which="LM", tol=tol, v0=v0, maxiter=maxiter
        )
    except ArpackNoConvergence as exc:
        raise CriticLandscapeError(
            f"Lanczos did not converge to {k} eigenpairs in {hvp.calls} HVPs (maxiter={maxiter}, "
            f"tol={tol}): {exc}"
        ) from exc
    order = np.argsort(-np.abs(values), kind="stable")
    vectors = np.array([fix_sign(vectors[:, i]) for i in order])
    return values[order], vectors, hvp.calls


def lanczos_hessian_plane(
    critic: Critic, center: np.ndarray, batch: ReferenceBatch, seed: int = 0
) -> Plane:
    """The ``hessian`` plane (top-2 |eigenvalue| eigenvectors) without building the Hessian.

    The plane landscape.projection.hessian_plane makes from the dense Hessian, eigenvectors
    signed alike; info: ``hessian_top_eigenvalues`` (2), ``hessian_method`` ("lanczos") and
    ``hessian_hvps`` (the Hessian-vector products used).
    """
    values, vectors, hvps = top_hessian_eigenpairs(critic, center, batch, k=2, seed=seed)
    return Plane(
        center=np.asarray(center, dtype=np.float64),
        directions=vectors,
        kind="hessian",
        info={
            "hessian_top_eigenvalues": [float(v) for v in values],
            "hessian_method": "lanczos",
            "hessian_hvps": int(hvps),
        },
    )


# The largest P whose dense Hessian ``curvature`` builds: H and its eigenvectors are two
# (P, P) float64 arrays, 2 x 8 P^2 bytes (P = 4096: 268 MB); above it, the top-k Lanczos mode.
DENSE_HESSIAN_MAX_PARAMS = 4096


def dense_hessian_bytes(n_params: int) -> int:
    """Bytes of the dense curvature report's two (P, P) float64 arrays (H, eigenvectors)."""
    return 2 * 8 * int(n_params) ** 2


def check_dense_hessian(n_params: int, where: str = "critic") -> None:
    """Refuse a dense Hessian above DENSE_HESSIAN_MAX_PARAMS weights, naming the memory it
    would take and the Lanczos option."""
    if n_params > DENSE_HESSIAN_MAX_PARAMS:
        raise CriticLandscapeError(
            f"{where} has P = {n_params:,} weights: its dense Hessian and eigenvectors would need "
            f"{dense_hessian_bytes(n_params) / 1e9:.1f} GB (2 x P^2 float64; the dense mode stops "
            f"at P = {DENSE_HESSIAN_MAX_PARAMS:,}). Use the top-k Lanczos mode instead: "
            "critic-landscape curvature --method lanczos --top-k 4"
        )


def lanczos_curvature(
    critic: Critic,
    center: np.ndarray,
    batch: ReferenceBatch,
    plane: Plane | None = None,
    k: int = 4,
    seed: int = 0,
    progress: bool = False,
) -> dict:
    """Top-k Hessian spectrum at ``center`` from Hessian-vector products, and what ``plane``
    sees of the top-2 curvature: the Ritz values of H on span(plane) (from 2 more H v) and
    captured_fraction = ||Q H Q^T||_F / sqrt(lambda_1^2 + lambda_2^2), as the dense report
    defines them (landscape.curvature). Units: loss per weight^2. JSON-ready."""
    from tqdm import tqdm

    k = int(k)
    bar = tqdm(
        total=None, desc="Lanczos H v products", unit="HVP", disable=None if progress else True
    )
    hvp = HessianVectorProduct(critic, center, batch)

    def counted(v: np.ndarray) -> np.ndarray:
        bar.update(1)
        return hvp(v)

    from scipy.sparse.linalg import LinearOperator, eigsh

    P = hvp.n_params
    if not 1 <= k < P:
        raise CriticLandscapeError(f"top-k must be an integer in [1, {P - 1}] (P = {P}), got {k}")
    op = LinearOperator((P, P), matvec=counted, rmatvec=counted, dtype=np.float64)
    values, vectors = eigsh(op, k=max(k, 2), which="LM", v0=np.random.default_rng(seed).standard_normal(P))  # fmt: skip
    order = np.argsort(-np.abs(values), kind="stable")
    values = values[order]
    out = {
        "method": "lanczos",
        "n_params": int(P),
        "n_samples": int(batch.n_samples),
        "top_k": k,
        "eigenvalues": [float(v) for v in values[:k]],
        "top2_norm": float(np.hypot(values[0], values[1])),
        "eigengap_12": float((abs(values[0]) - abs(values[1])) / abs(values[0])) if values[0] else None,
        "units": "loss per (weight unit)^2",
    }  # fmt: skip
    if plane is not None:
        q, _ = np.linalg.qr(np.asarray(plane.directions, np.float64).T)  # (P, 2) orthonormal
        hq = np.stack([counted(q[:, i]) for i in range(2)], axis=1)
        restricted = q.T @ hq
        restricted = 0.5 * (restricted + restricted.T)
        ritz = np.linalg.eigvalsh(restricted)
        ritz = ritz[np.argsort(-np.abs(ritz), kind="stable")]
        top = float(np.hypot(values[0], values[1]))
        out["plane"] = {
            "projection": plane.kind,
            "restricted_eigenvalues": [float(v) for v in ritz],
            "captured_fraction": float(np.linalg.norm(restricted) / top) if top > 0 else None,
            "subspace_overlap": float(np.sum((vectors[:, order[:2]].T @ q) ** 2) / 2),
        }
    out["hvps"] = int(hvp.calls)
    bar.close()
    return out
