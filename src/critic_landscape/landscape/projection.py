"""Planes through critic weight space and the coordinates of weights on them.

A :class:`Plane` is a centre ``c`` (P,) and two directions ``d1, d2`` (rows of a (2, P) array):
the point ``(alpha, beta)`` is the weight vector ``c + alpha d1 + beta d2`` (paper eq. 1).
Weights are dimensionless, so ``alpha`` and ``beta`` carry the directions' length unit; for the
orthonormal PCA, random and Hessian planes that is the Euclidean distance in weight space.

Direction choices (docs/design.md section 5, docs/landscape.md):

* :func:`pca_plane` -- the first two principal axes of the episode-end critic weights
  (``sklearn.decomposition.PCA``); sign fixed so that each axis's largest-magnitude entry is
  positive (the first such entry on ties), which depends on the trajectory only, not on the centre,
  so that a snapshot re-centred elsewhere on the same run keeps the same axes.
* :func:`random_plane` -- two seeded Gaussian vectors, Gram-Schmidt orthonormalized.
* :func:`filter_plane` -- Li et al. (2018) filter normalization: Gaussian directions whose rows
  (one per output unit of each weight matrix) are rescaled to the norm of the centre's row.
  Bias directions are zeroed by default, as in Li et al.'s reference code (``ignore='biasbn'``);
  ``bias="element"`` instead treats each bias entry as a one-weight filter (|d_i| = |c_i|),
  which is what ``loss-landscapes`` 3.0.6 ends up doing (its per-vector bias scaling is then
  overwritten by its per-entry filter loop). Filter directions are neither unit nor orthogonal.
* :func:`directions_plane` -- any two linearly independent directions (e.g. Hessian eigenvectors).

:func:`project` returns least-squares plane coordinates, exact for non-orthogonal directions too,
and each point's Euclidean distance from the plane.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec, StackSpec
from critic_landscape.settings.checks import known_name

PROJECTIONS = ("pca", "random", "filter", "hessian")
FILTER_BIAS_RULES = ("zero", "element")


@dataclass(frozen=True, eq=False)
class Plane:
    """A 2-D affine plane in critic weight space.

    center: (P,) weights at alpha = beta = 0. directions: (2, P), row 0 = alpha axis, row 1 =
    beta axis; linearly independent, not necessarily orthonormal. kind: how the directions were
    made (pca, random, filter, hessian, custom). explained_variance_ratio: (2,) PCA variance
    fractions, else None. seed: the random seed of random/filter directions, else None.
    info: extra scalars worth recording (e.g. Hessian eigenvalues), stored as attributes.
    """

    center: np.ndarray
    directions: np.ndarray
    kind: str = "custom"
    explained_variance_ratio: np.ndarray | None = None
    seed: int | None = None
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        center = np.array(self.center, dtype=np.float64).reshape(-1)
        directions = np.array(self.directions, dtype=np.float64)
        if directions.ndim != 2 or directions.shape != (2, center.size):
            raise CriticLandscapeError(
                f"plane directions must have shape (2, {center.size}), got {directions.shape}"
            )
        if not (np.all(np.isfinite(center)) and np.all(np.isfinite(directions))):
            raise CriticLandscapeError("plane centre and directions must be finite")
        gram = directions @ directions.T
        norms = np.sqrt(np.diag(gram))
        # Linear independence, judged scale-free: |cos(angle)| between the two directions < 1.
        if np.any(norms == 0) or abs(gram[0, 1]) / (norms[0] * norms[1]) > 1 - 1e-12:
            raise CriticLandscapeError("plane directions are zero or linearly dependent")
        evr = self.explained_variance_ratio
        center.setflags(write=False)
        directions.setflags(write=False)
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "directions", directions)
        if evr is not None:
            object.__setattr__(self, "explained_variance_ratio", np.asarray(evr, dtype=np.float64))

    @property
    def n_params(self) -> int:
        return self.center.size

    @property
    def gram(self) -> np.ndarray:
        """(2, 2) inner products of the directions (the identity for orthonormal planes)."""
        return self.directions @ self.directions.T

    @property
    def orthonormal(self) -> bool:
        return bool(np.allclose(self.gram, np.eye(2), rtol=0, atol=1e-12))

    def points(self, alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """Weights (..., P) at plane coordinates alpha, beta (same broadcast shape)."""
        alpha, beta = np.broadcast_arrays(
            np.asarray(alpha, np.float64), np.asarray(beta, np.float64)
        )
        return (
            self.center
            + alpha[..., None] * self.directions[0]
            + beta[..., None] * self.directions[1]
        )

    def recentered(self, center: np.ndarray) -> Plane:
        """The same directions through another centre (paper Section 4.5 snapshots)."""
        return replace(self, center=np.asarray(center, dtype=np.float64))


def _deterministic_sign(v: np.ndarray) -> np.ndarray:
    # Flip so the largest-|entry| (first one on ties) is positive: a sign fixed by the vector alone.
    return v if v[np.argmax(np.abs(v))] >= 0 else -v


def _check_center(center: np.ndarray) -> np.ndarray:
    center = np.asarray(center, dtype=np.float64)
    if center.ndim != 1 or center.size < 2:
        raise CriticLandscapeError(
            f"plane centre must be a vector of >= 2 weights, got shape {center.shape}"
        )
    return center


def pca_plane(weights: np.ndarray, center: np.ndarray) -> Plane:
    """PCA(2) plane of the episode-end critic weights (E, P), through ``center`` (P,).

    PCA sees the recorded trajectory only (paper Section 2.3). Non-finite rows (a diverged run's
    last episodes) are left out. Raises if fewer than two finite episodes remain or they coincide.
    """
    center = _check_center(center)
    weights = np.asarray(weights, dtype=np.float64)
    if weights.ndim != 2 or weights.shape[1] != center.size:
        raise CriticLandscapeError(
            f"PCA weights must have shape (episodes, {center.size}), got {weights.shape}"
        )
    weights = weights[np.all(np.isfinite(weights), axis=1)]
    if weights.shape[0] < 2:
        raise CriticLandscapeError(
            f"PCA needs at least 2 finite episode-end weight vectors, got {weights.shape[0]}"
        )
    if not np.any(np.ptp(weights, axis=0) > 0):
        raise CriticLandscapeError(
            "PCA: the critic weights never changed over the recorded episodes"
        )
    # scikit-learn's PCA(svd_solver="full") step by step (a test holds the two equal), without
    # the 1.2 s its import costs: centre, thin SVD, variance per component.
    centred = weights - weights.mean(axis=0)
    _, s, vt = np.linalg.svd(centred, full_matrices=False)
    variance = s**2 / (weights.shape[0] - 1)
    directions = np.array([_deterministic_sign(v) for v in vt[:2]])
    return Plane(
        center=center,
        directions=directions,
        kind="pca",
        explained_variance_ratio=variance[:2] / variance.sum(),
    )


def _gram_schmidt(d: np.ndarray) -> np.ndarray:
    """Orthonormalize the two rows of d; the second pass makes d1 . d2 ~ 1e-17."""
    d1 = d[0] / np.linalg.norm(d[0])
    d2 = d[1]
    for _ in range(2):
        d2 = d2 - (d2 @ d1) * d1
    return np.array([d1, d2 / np.linalg.norm(d2)])


def random_plane(center: np.ndarray, seed: int = 0) -> Plane:
    """Two seeded N(0, 1) directions, Gram-Schmidt orthonormalized (unit norm, orthogonal)."""
    center = _check_center(center)
    rng = np.random.default_rng(seed)
    directions = _gram_schmidt(rng.standard_normal((2, center.size)))
    return Plane(center=center, directions=directions, kind="random", seed=int(seed))


def param_shapes(critic: MLPSpec | Sequence[tuple[int, ...]] | object) -> list[tuple[int, ...]]:
    """Shapes of the flat vector's blocks, in order: from an MLPSpec, a StackSpec, a torch module
    or a list."""
    if isinstance(critic, MLPSpec):
        shapes = [(critic.n_hidden, critic.n_in)]
        if critic.bias:
            shapes.append((critic.n_hidden,))
        shapes.append((critic.n_out, critic.n_hidden))
        if critic.bias:
            shapes.append((critic.n_out,))
        return shapes
    if isinstance(critic, StackSpec):
        return critic.param_shapes()
    if hasattr(critic, "parameters"):
        return [tuple(p.shape) for p in critic.parameters()]
    return [tuple(int(n) for n in s) for s in critic]


def filter_plane(
    center: np.ndarray,
    critic: MLPSpec | Sequence[tuple[int, ...]] | object,
    seed: int = 0,
    bias: str = "zero",
) -> Plane:
    """Filter-normalized random directions (Li et al. 2018) through ``center``.

    critic: an MLPSpec, a torch module or a list of parameter shapes, giving the flat layout.
    Each row of every weight matrix (the incoming weights of one unit; for higher-rank tensors
    the slice along dim 0, one filter) of each direction is scaled to the norm of the same row of
    the centre; a zero row of the centre gives a zero direction row. 1-D parameters (biases):
    ``bias="zero"`` (Li et al.'s default) or ``"element"`` (each entry scaled to the centre's
    entry magnitude, as loss-landscapes does). The directions are not orthogonal: use
    :func:`project`.
    """
    center = _check_center(center)
    known_name(bias, FILTER_BIAS_RULES, "filter bias rule")
    shapes = param_shapes(critic)
    sizes = [int(np.prod(s)) for s in shapes]
    if sum(sizes) != center.size:
        raise CriticLandscapeError(
            f"parameter shapes {shapes} hold {sum(sizes)} weights, the centre has {center.size}"
        )
    rng = np.random.default_rng(seed)
    raw = rng.standard_normal((2, center.size))
    directions = np.zeros_like(raw)
    start = 0
    for shape, size in zip(shapes, sizes, strict=True):
        block = slice(start, start + size)
        start += size
        ref = center[block]
        for k in range(2):
            d = raw[k, block]
            if len(shape) >= 2:
                rows_d = d.reshape(shape[0], -1)
                rows_c = ref.reshape(shape[0], -1)
                scale = np.linalg.norm(rows_c, axis=1) / np.linalg.norm(rows_d, axis=1)
                directions[k, block] = (rows_d * scale[:, None]).reshape(-1)
            elif bias == "element":
                directions[k, block] = np.abs(ref) * np.sign(d)
            # bias == "zero": leave the block at 0 (biases not perturbed).
    return Plane(
        center=center,
        directions=directions,
        kind="filter",
        seed=int(seed),
        info={"filter_bias": bias},
    )


def directions_plane(
    center: np.ndarray,
    directions: np.ndarray,
    kind: str = "custom",
    orthonormalize: bool = False,
    info: dict | None = None,
) -> Plane:
    """A plane from two arbitrary independent directions (2, P), optionally orthonormalized."""
    center = _check_center(center)
    directions = np.asarray(directions, dtype=np.float64)
    if directions.shape != (2, center.size):
        raise CriticLandscapeError(
            f"directions must have shape (2, {center.size}), got {directions.shape}"
        )
    if orthonormalize:
        if np.linalg.matrix_rank(directions) < 2:
            raise CriticLandscapeError("plane directions are zero or linearly dependent")
        directions = _gram_schmidt(directions)
    return Plane(center=center, directions=directions, kind=kind, info=dict(info or {}))


def hessian_plane(center: np.ndarray, hessian: np.ndarray) -> Plane:
    """Plane of the eigenvectors of a full (P, P) loss Hessian with the two largest |eigenvalues|.

    Signs as for PCA (largest-|entry| positive). The two eigenvalues go to ``info``.
    """
    center = _check_center(center)
    hessian = np.asarray(hessian, dtype=np.float64)
    if hessian.shape != (center.size, center.size) or not np.all(np.isfinite(hessian)):
        raise CriticLandscapeError(
            f"Hessian must be a finite ({center.size}, {center.size}) matrix"
        )
    eigval, eigvec = np.linalg.eigh(0.5 * (hessian + hessian.T))
    order = np.argsort(-np.abs(eigval), kind="stable")[:2]
    directions = np.array([_deterministic_sign(eigvec[:, k]) for k in order])
    return Plane(
        center=center,
        directions=directions,
        kind="hessian",
        info={"hessian_top_eigenvalues": [float(eigval[k]) for k in order]},
    )


def project(plane: Plane, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Plane coordinates of weights (..., P) and their distance from the plane.

    Returns alpha, beta, offplane with shape (...): the least-squares solution of
    ``w - c ~ alpha d1 + beta d2`` (the orthogonal projection onto the plane, for any independent
    directions) and ``|w - c - alpha d1 - beta d2|``. Non-finite weights give NaN.
    """
    weights = np.asarray(weights, dtype=np.float64)
    if weights.shape[-1] != plane.n_params:
        raise CriticLandscapeError(
            f"weights have {weights.shape[-1]} entries, the plane {plane.n_params}"
        )
    delta = weights - plane.center
    rhs = delta @ plane.directions.T  # (..., 2)
    coef = np.linalg.solve(plane.gram, rhs.reshape(-1, 2).T).T.reshape(rhs.shape)
    residual = delta - coef @ plane.directions
    return coef[..., 0], coef[..., 1], np.linalg.norm(residual, axis=-1)
