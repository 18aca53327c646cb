"""The critic match loss at plane points, on a grid, at any weights, and its Hessians.

Three engines give the same numbers (tests hold them to 1e-12 relative): ``numpy`` and ``mlp``
(numba) for the paper's one-hidden-layer MLPSpec critics, ``torch`` for any ``nn.Module``.
``auto`` picks torch for a module, and for an MLPSpec the numpy engine unless the grid's work
(points x samples x hidden units x J terms) exceeds NUMBA_WORK, where the fused kernel repays
the ~0.8 s that importing numba and loading its compiled code cost a process.
"""

from __future__ import annotations

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec, forward
from critic_landscape.landscape.batch import REPLAY_FORM, Critic, ReferenceBatch, check_td_form
from critic_landscape.landscape.mlp_numpy import (
    mlp_plane_hessian,
    mlp_weight_loss,
    numpy_plane_loss,
    numpy_plane_squared_errors,
)
from critic_landscape.landscape.projection import Plane
from critic_landscape.landscape.torch_engine import DEFAULT_TORCH_CHUNK_BYTES
from critic_landscape.settings.checks import known_name

ENGINES = ("auto", "numpy", "mlp", "torch")
# Above this many point x sample x hidden x term products, auto sends an MLPSpec to numba
# (benchmarks/landscape_throughput.py measures the crossover).
NUMBA_WORK = 2e8
# Grid points per grid_loss block (its coordinate arrays and per-call precomputation).
GRID_BLOCK_POINTS = 1 << 16


def check_engine(engine: str) -> str:
    """Raise unless ``engine`` is one of ENGINES."""
    known_name(engine, ENGINES, "engine")
    return engine


def pick_engine(critic: Critic, engine: str, work: float = 0.0) -> str:
    """The engine that evaluates ``critic``: ``engine``, or for ``auto`` the one that suits ``work``."""
    check_engine(engine)
    mlp = isinstance(critic, MLPSpec) and critic.n_out == 1
    if engine == "auto":
        if not mlp:
            return "torch"
        return "mlp" if work > NUMBA_WORK else "numpy"
    if engine in ("mlp", "numpy") and not isinstance(critic, MLPSpec):
        raise CriticLandscapeError(f"engine {engine!r} needs an MLPSpec critic")
    return engine


def grid_work(critic: Critic, n_points: int, batch: ReferenceBatch) -> float:
    """Point x sample x hidden x term products of ``n_points`` losses (0 for a module)."""
    if not isinstance(critic, MLPSpec):
        return 0.0
    return float(n_points) * batch.n_samples * critic.n_hidden * len(batch.terms)


def plane_loss(
    critic: Critic,
    plane: Plane,
    alpha: np.ndarray,
    beta: np.ndarray,
    batch: ReferenceBatch,
    engine: str = "auto",
    torch_chunk_bytes: int = DEFAULT_TORCH_CHUNK_BYTES,
) -> np.ndarray:
    """Critic match loss at plane points (alpha[g], beta[g]); returns the shape of alpha."""
    alpha = np.asarray(alpha, dtype=np.float64)
    beta = np.asarray(beta, dtype=np.float64)
    if alpha.shape != beta.shape:
        raise CriticLandscapeError(f"alpha {alpha.shape} and beta {beta.shape} differ in shape")
    A, B = alpha.reshape(-1), beta.reshape(-1)
    chosen = pick_engine(critic, engine, grid_work(critic, A.size, batch))
    if chosen == "numpy":
        out = numpy_plane_loss(critic, plane, A, B, batch)
    elif chosen == "mlp":
        from critic_landscape.landscape.mlp_engine import mlp_plane_loss

        out = mlp_plane_loss(critic, plane, A, B, batch)
    else:
        from critic_landscape.landscape.torch_engine import TorchCritic

        net = TorchCritic(critic)
        if net.n_params != plane.n_params:
            raise CriticLandscapeError(
                f"plane has {plane.n_params} weights, the critic {net.n_params}"
            )
        out = net.losses(
            A.size, lambda g0, g1: plane.points(A[g0:g1], B[g0:g1]), batch, torch_chunk_bytes
        )
    return out.reshape(alpha.shape)


def plane_squared_errors(
    critic: MLPSpec,
    plane: Plane,
    alpha: np.ndarray,
    beta: np.ndarray,
    batch: ReferenceBatch,
    engine: str = "auto",
) -> np.ndarray:
    """Per-sample 1/2 e^2 (G, N) at plane points (alpha[g], beta[g]) of an MLPSpec critic (the
    mlp engine, or numpy's for any other): the loss is their mean over samples
    (:func:`plane_loss`), a bootstrap's loss their weighted mean."""
    A = np.asarray(alpha, dtype=np.float64).reshape(-1)
    B = np.asarray(beta, dtype=np.float64).reshape(-1)
    if A.shape != B.shape:
        raise CriticLandscapeError(f"alpha {A.shape} and beta {B.shape} differ in size")
    if not isinstance(critic, MLPSpec):
        raise CriticLandscapeError("per-sample errors need an MLPSpec critic (numpy or mlp)")
    chosen = pick_engine(critic, engine, grid_work(critic, A.size, batch))
    if chosen == "mlp":
        from critic_landscape.landscape.mlp_engine import mlp_plane_squared_errors

        return mlp_plane_squared_errors(critic, plane, A, B, batch)
    return numpy_plane_squared_errors(critic, plane, A, B, batch)


def grid_loss(
    critic: Critic,
    plane: Plane,
    alpha: np.ndarray,
    beta: np.ndarray,
    batch: ReferenceBatch,
    engine: str = "auto",
    torch_chunk_bytes: int = DEFAULT_TORCH_CHUNK_BYTES,
) -> np.ndarray:
    """Loss over the grid alpha (Na,) x beta (Nb,): array (Na, Nb), [i, j] at (alpha_i, beta_j).

    Rows of alpha go in blocks of ~GRID_BLOCK_POINTS points, so that the coordinate arrays stay
    small whatever the grid (the output is the only grid-sized array).
    """
    alpha = np.asarray(alpha, dtype=np.float64).reshape(-1)
    beta = np.asarray(beta, dtype=np.float64).reshape(-1)
    # One engine for the whole grid, chosen by its whole work, whatever the block size.
    engine = pick_engine(critic, engine, grid_work(critic, alpha.size * beta.size, batch))
    out = np.empty((alpha.size, beta.size))
    rows = max(1, GRID_BLOCK_POINTS // max(1, beta.size))
    for i0 in range(0, alpha.size, rows):
        aa, bb = np.meshgrid(alpha[i0 : i0 + rows], beta, indexing="ij")
        out[i0 : i0 + rows] = plane_loss(critic, plane, aa, bb, batch, engine, torch_chunk_bytes)
    return out


def reference_batch(
    critic: Critic,
    center: np.ndarray,
    critic_input: np.ndarray,
    prev_critic_input: np.ndarray,
    reward: np.ndarray,
    failed: np.ndarray,
    gamma: float,
    td_form: str = "si2001",
) -> ReferenceBatch:
    """A reference batch with its targets: frozen with the centre weights (P,), or ``-r`` (residual).

    td_form: a concrete form of TD_FORMS (``auto`` needs a run, see :func:`resolve_td_form`).
    """
    check_td_form(td_form)
    if td_form == REPLAY_FORM:
        raise CriticLandscapeError(
            "td_form 'replay' is the off-policy loss of a replay batch with precomputed targets "
            "(an off-policy run file); an ADHDP episode's forms are si2001, semi_gradient, residual"
        )
    x = np.ascontiguousarray(critic_input, dtype=np.float64)
    xp = np.ascontiguousarray(prev_critic_input, dtype=np.float64)
    r = np.asarray(reward, dtype=np.float64).reshape(-1)
    f = np.asarray(failed).reshape(-1).astype(np.int8)
    if x.ndim != 2 or xp.shape != x.shape or r.size != x.shape[0] or f.size != x.shape[0]:
        raise CriticLandscapeError(
            "reference batch arrays disagree in shape: "
            f"input {x.shape}, prev input {xp.shape}, reward {r.shape}, failed {f.shape}"
        )
    if x.shape[0] == 0:
        raise CriticLandscapeError("reference batch is empty")
    if not (0 < gamma <= 1):
        raise CriticLandscapeError(f"gamma must be in (0, 1], got {gamma}")
    if td_form == "residual":
        # Nothing frozen: both J terms come from the evaluated weights.
        target = -r
    else:
        values = _values_function(critic)
        if td_form == "si2001":
            target = values(center, xp) - r
        else:
            target = np.where(f != 0, r, r + gamma * values(center, x))
    return ReferenceBatch(x, xp, r, f, target, float(gamma), td_form)


def _values_function(critic: Critic):
    """J (N,) of weights (P,) on inputs (N, n_in): numpy for an MLPSpec, torch for a module."""
    if isinstance(critic, MLPSpec):
        return lambda w, x: forward(critic, w, x).reshape(-1)
    from critic_landscape.landscape.torch_engine import TorchCritic

    return TorchCritic(critic).values


def critic_match_loss(
    critic: Critic,
    weights: np.ndarray,
    batch: ReferenceBatch,
    torch_chunk_bytes: int = DEFAULT_TORCH_CHUNK_BYTES,
) -> np.ndarray:
    """Loss of arbitrary weight vectors (..., P) (not restricted to a plane); shape (...)."""
    if isinstance(critic, MLPSpec) and critic.n_out == 1:
        w = np.asarray(weights, dtype=np.float64)
        if w.shape[-1] != critic.n_params:
            raise CriticLandscapeError(
                f"critic has {critic.n_params} parameters, weights have {w.shape[-1]}"
            )
        return mlp_weight_loss(critic, w.reshape(-1, critic.n_params), batch).reshape(w.shape[:-1])
    from critic_landscape.landscape.torch_engine import TorchCritic

    net = TorchCritic(critic)
    w = net.check_weights(weights)
    flat = w.reshape(-1, net.n_params)
    out = net.losses(flat.shape[0], lambda g0, g1: flat[g0:g1], batch, torch_chunk_bytes)
    return out.reshape(w.shape[:-1])


def plane_hessian(critic: Critic, plane: Plane, batch: ReferenceBatch) -> np.ndarray:
    """Exact (2, 2) Hessian of f(a, b) = L(c + a d1 + b d2) at (0, 0); loss per coordinate^2.

    Closed-form forward mode for an MLPSpec critic, torch autograd for a module.
    """
    if isinstance(critic, MLPSpec) and critic.n_out == 1:
        return mlp_plane_hessian(critic, plane, batch)
    from critic_landscape.landscape.torch_engine import torch_plane_hessian

    return torch_plane_hessian(critic, plane, batch)


def full_hessian(critic: Critic, center: np.ndarray, batch: ReferenceBatch) -> np.ndarray:
    """Exact (P, P) Hessian of the critic match loss at ``center`` (torch autograd)."""
    from critic_landscape.landscape.torch_engine import torch_full_hessian

    return torch_full_hessian(critic, center, batch)
