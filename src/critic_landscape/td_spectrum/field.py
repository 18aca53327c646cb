"""The expected update field of a TD critic and its Jacobian, per critic update form (numpy).

On a batch of N transitions (x_c(t), x_p(t), r(t), failed(t)) the mean field of a form is

    g(w) = -(1/N) sum_t e_t(w) G_t(w)

with the form's error e_t and gradient direction G_t (docs/training.md, "Critic update forms";
both terms of e_t at the same w, no learning rate):

* ``si2001``:   e_t = gamma J_w(x_c) - J_w(x_p) + r,      G_t = gamma grad J_w(x_c);
* ``residual``: e_t = gamma J_w(x_c) - J_w(x_p) + r,      G_t = gamma grad J_w(x_c) - grad J_w(x_p);
* ``td0``:      e_t = J_w(x_p) - r - gamma (1 - f) J_w(x_c), G_t = grad J_w(x_p).

Its Jacobian is A(w) = dg/dw = -(1/N) sum_t [G_t (grad e_t)^T + e_t dG_t/dw]. The second term
needs sum_t c_t Hess J_w(x_t), which for the paper's one-hidden-layer critics has a closed form
(:func:`mlp_weighted_hessian`); a linear critic J_w(x) = w . x has none (:class:`LinearCritic`).
``held=True`` gives the Jacobian with the bootstrapped term held (a target critic's update:
si2001's J(x_p), td0's J(x_c)); residual has nothing to hold. :func:`jacobian_terms` also
gives A's two parts, the feature part -(1/N) sum_t G_t (grad e_t)^T and the curvature part
-(1/N) sum_t e_t dG_t/dw.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec, unflatten
from critic_landscape.settings.checks import known_name

# The trainer's critic update forms whose mean field is defined here (training's critic_update).
FIELD_FORMS = ("si2001", "residual", "td0")
# phi(q) = tanh(k q): the activation's k.
_ACT_K = {"bipolar": 0.5, "tanh": 1.0}


@dataclass(frozen=True)
class LinearCritic:
    """J_w(x) = w . x: the features are the input (n_in = P). No Hessian."""

    n_in: int

    @property
    def n_params(self) -> int:
        return self.n_in


Critic = MLPSpec | LinearCritic


@dataclass(frozen=True, eq=False)
class FieldBatch:
    """Transitions of the field: critic_input x_c (N, n_in), prev_critic_input x_p (N, n_in),
    reward r (N,), failed f (N,) and the discount gamma."""

    critic_input: np.ndarray
    prev_critic_input: np.ndarray
    reward: np.ndarray
    failed: np.ndarray
    gamma: float

    @property
    def n_samples(self) -> int:
        return int(self.reward.size)


def field_batch(
    critic_input: np.ndarray,
    prev_critic_input: np.ndarray,
    reward: np.ndarray,
    failed: np.ndarray,
    gamma: float,
) -> FieldBatch:
    """A checked :class:`FieldBatch` (float64 arrays, matching shapes, gamma in (0, 1], finite)."""
    x = np.ascontiguousarray(critic_input, dtype=np.float64)
    xp = np.ascontiguousarray(prev_critic_input, dtype=np.float64)
    r = np.asarray(reward, dtype=np.float64).reshape(-1)
    f = np.asarray(failed).reshape(-1).astype(np.int8)
    if x.ndim != 2 or xp.shape != x.shape or r.size != x.shape[0] or f.size != x.shape[0]:
        raise CriticLandscapeError(
            f"field batch arrays disagree in shape: input {x.shape}, prev input {xp.shape}, "
            f"reward {r.shape}, failed {f.shape}"
        )
    if x.shape[0] == 0:
        raise CriticLandscapeError("field batch is empty")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(xp)) and np.all(np.isfinite(r))):
        raise CriticLandscapeError("field batch has non-finite inputs or rewards")
    if not (0 < gamma <= 1):
        raise CriticLandscapeError(f"gamma must be in (0, 1], got {gamma}")
    return FieldBatch(x, xp, r, f, float(gamma))


def check_field_form(form: str) -> str:
    """``form`` if it is a critic update form with a mean field (FIELD_FORMS)."""
    known_name(form, FIELD_FORMS, "critic update form")
    return form


def _mlp_parts(spec: MLPSpec, w: np.ndarray):
    if spec.n_out != 1 or spec.output != "linear":
        raise CriticLandscapeError("a critic has one linear output")
    W1, b1, W2, b2 = unflatten(spec, np.asarray(w, dtype=np.float64))
    return W1, b1, W2[0], float(b2[0]), _ACT_K[spec.activation]


def critic_values_and_grads(
    critic: Critic, w: np.ndarray, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """J_w(x) (N,) and grad_w J_w(x) (N, P) in the flat layout of the critic."""
    x = np.asarray(x, dtype=np.float64)
    w = np.asarray(w, dtype=np.float64)
    if w.shape != (critic.n_params,):
        raise CriticLandscapeError(f"expected {critic.n_params} weights, got shape {w.shape}")
    if x.ndim != 2 or x.shape[1] != critic.n_in:
        raise CriticLandscapeError(f"critic takes {critic.n_in} inputs, the batch has {x.shape}")
    if isinstance(critic, LinearCritic):
        return x @ w, x.copy()
    W1, b1, v, b2, k = _mlp_parts(critic, w)
    p = np.tanh(k * (x @ W1.T + b1))  # (N, h)
    dp = k * (1.0 - p * p)
    J = p @ v + b2
    off = critic.offsets()
    G = np.zeros((x.shape[0], critic.n_params))
    a, b = off["W1"]
    G[:, a:b] = ((v * dp)[:, :, None] * x[:, None, :]).reshape(x.shape[0], -1)
    if critic.bias:
        G[:, slice(*off["b1"])] = v * dp
        G[:, slice(*off["b2"])] = 1.0
    G[:, slice(*off["W2"])] = p
    return J, G


def mlp_weighted_hessian(spec: MLPSpec, w: np.ndarray, x: np.ndarray, c: np.ndarray) -> np.ndarray:
    """sum_t c_t Hess_w J_w(x_t) (P, P) of a one-hidden-layer critic, in closed form.

    With q = W1 x + b1, p = tanh(k q), J = v . p + b2: d2J/dW1_hi dW1_hj = v_h p''_h x_i x_j
    (b1 as an input of 1), d2J/dW1_hi dv_h = p'_h x_i; every other pair is 0.
    """
    W1, b1, v, _, k = _mlp_parts(spec, w)
    x = np.asarray(x, dtype=np.float64)
    c = np.asarray(c, dtype=np.float64).reshape(-1)
    p = np.tanh(k * (x @ W1.T + b1))
    dp = k * (1.0 - p * p)
    ddp = -2.0 * k * p * dp
    h, n = spec.n_hidden, spec.n_in
    xt = np.hstack([x, np.ones((x.shape[0], 1))]) if spec.bias else x
    m = xt.shape[1]
    # first-layer blocks (h, m, m) and the first-layer x second-layer cross terms (h, m)
    cd = (c[:, None] * ddp)[:, :, None] * xt[:, None, :]  # (N, h, m)
    block = v[:, None, None] * (cd.transpose(1, 2, 0) @ xt)  # (h, m, m)
    cross = (c[:, None] * dp).T @ xt  # (h, m)
    off = spec.offsets()
    # flat index of first-layer entry (h, i): W1 for i < n, b1 for i == n
    idx = np.empty((h, m), dtype=np.int64)
    idx[:, :n] = off["W1"][0] + np.arange(h)[:, None] * n + np.arange(n)[None, :]
    if spec.bias:
        idx[:, n] = off["b1"][0] + np.arange(h)
    vidx = off["W2"][0] + np.arange(h)
    H = np.zeros((spec.n_params, spec.n_params))
    # the hidden units' blocks do not overlap: one fancy assignment each
    H[idx[:, :, None], idx[:, None, :]] = block
    H[idx, vidx[:, None]] = cross
    H[vidx[:, None], idx] = cross
    return H


def weighted_hessian(critic: Critic, w: np.ndarray, x: np.ndarray, c: np.ndarray) -> np.ndarray:
    """sum_t c_t Hess_w J_w(x_t) (P, P); zero for a linear critic."""
    if isinstance(critic, LinearCritic):
        return np.zeros((critic.n_params, critic.n_params))
    return mlp_weighted_hessian(critic, w, x, c)


def _coefficients(form: str, batch: FieldBatch) -> tuple[np.ndarray, ...]:
    """(cc, cp, dc, dp) (N,) each: e = cc J(x_c) + cp J(x_p) + e0, G = dc gJ(x_c) + dp gJ(x_p)."""
    n, g = batch.n_samples, batch.gamma
    one = np.ones(n)
    if form == "td0":
        return -g * (batch.failed == 0), one, 0.0 * one, one
    if form == "si2001":
        return g * one, -one, g * one, 0.0 * one
    return g * one, -one, g * one, -one  # residual


def form_error(form: str, batch: FieldBatch, Jc: np.ndarray, Jp: np.ndarray) -> np.ndarray:
    """e_t (N,) of ``form`` from J_w(x_c) and J_w(x_p)."""
    cc, cp, _, _ = _coefficients(check_field_form(form), batch)
    e0 = -batch.reward if form == "td0" else batch.reward
    return cc * Jc + cp * Jp + e0


Parts = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def field_parts(critic: Critic, w: np.ndarray, batch: FieldBatch) -> Parts:
    """(J_w(x_c) (N,), grad J_w(x_c) (N, P), J_w(x_p), grad J_w(x_p)): what every form's
    field and Jacobian at w are made of, computed once."""
    Jc, Gc = critic_values_and_grads(critic, w, batch.critic_input)
    Jp, Gp = critic_values_and_grads(critic, w, batch.prev_critic_input)
    return Jc, Gc, Jp, Gp


def update_field(
    critic: Critic, w: np.ndarray, batch: FieldBatch, form: str, parts: Parts | None = None
) -> np.ndarray:
    """g(w) = -(1/N) sum_t e_t G_t (P,): the form's expected update direction (no learning rate).

    parts: :func:`field_parts` at w, if already computed."""
    _, _, dc, dp = _coefficients(check_field_form(form), batch)
    Jc, Gc, Jp, Gp = parts if parts is not None else field_parts(critic, w, batch)
    e = form_error(form, batch, Jc, Jp)
    G = dc[:, None] * Gc + dp[:, None] * Gp
    return -(e @ G) / batch.n_samples


def update_jacobian(
    critic: Critic, w: np.ndarray, batch: FieldBatch, form: str, held: bool = False
) -> np.ndarray:
    """A(w) = dg/dw (P, P) of :func:`update_field`, exact (closed form).

    held: differentiate e_t only through the term the form updates (si2001's J(x_c), td0's
    J(x_p)), the bootstrapped term held as a target critic holds it; residual has none to hold.
    """
    return update_jacobians(critic, w, batch, form)[1 if held else 0]


def update_jacobians(
    critic: Critic, w: np.ndarray, batch: FieldBatch, form: str, parts: Parts | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(A, A_held) (P, P) each, sharing the work (see :func:`update_jacobian`); parts:
    :func:`field_parts` at w, if already computed."""
    terms = jacobian_terms(critic, w, batch, form, parts)
    return terms.full, terms.held


class Jacobians(NamedTuple):
    """The Jacobian of a form's field and its parts, (P, P) each.

    full = A = feature + curvature (to rounding); held: A with the bootstrapped term held (the
    full A itself for residual); feature = -(1/N) sum_t G_t (grad e_t)^T; curvature =
    -(1/N) sum_t e_t dG_t/dw, the TD-error-weighted Hessians of J (zero for a linear critic,
    and the same with the bootstrapped term held: holding changes grad e_t only).
    """

    full: np.ndarray
    held: np.ndarray
    feature: np.ndarray
    curvature: np.ndarray


def jacobian_terms(
    critic: Critic, w: np.ndarray, batch: FieldBatch, form: str, parts: Parts | None = None
) -> Jacobians:
    """A, A_held and A's feature and curvature parts (:class:`Jacobians`) of ``form`` at w;
    parts: :func:`field_parts` at w, if already computed."""
    cc, cp, dc, dp = _coefficients(check_field_form(form), batch)
    Jc, Gc, Jp, Gp = parts if parts is not None else field_parts(critic, w, batch)
    e = form_error(form, batch, Jc, Jp)
    G = dc[:, None] * Gc + dp[:, None] * Gp
    curv = np.zeros((critic.n_params, critic.n_params))
    if not isinstance(critic, LinearCritic):
        if np.any(dc != 0):
            curv += weighted_hessian(critic, w, batch.critic_input, e * dc)
        if np.any(dp != 0):
            curv += weighted_hessian(critic, w, batch.prev_critic_input, e * dp)
    n = batch.n_samples
    # sum_t G_t (grad e_t)^T through J(x_c) and through J(x_p); A adds them in the order it
    # always did, so its values do not depend on the split
    fc, fp = (G.T * cc) @ Gc, (G.T * cp) @ Gp
    A = -(fc + fp + curv) / n
    if form == "si2001":
        held = -(fc + curv) / n
    elif form == "td0":
        held = -(fp + curv) / n
    else:
        held = A
    feature = -(fc + fp) / n
    return Jacobians(A, held, feature, -curv / n)


def curvature_blocks(spec: MLPSpec, curvature: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(first-layer block, cross block) (P, P) each of a one-hidden-layer critic's curvature
    part (:attr:`Jacobians.curvature`), summing to it: the entries among the first layer's
    weights (W1, b1: -(1/N) sum_t c_t v_h p''_h x x^T per hidden unit) and those between the
    first layer and the output weights W2 (-(1/N) sum_t c_t p'_h x per unit, both triangles).
    The cross block is [[0, C], [C^T, 0]] in (first layer, W2) order: its eigenvalues are
    +-(the singular values of C) and zeros."""
    off = spec.offsets()
    first = np.zeros(spec.n_params, dtype=bool)
    first[slice(*off["W1"])] = True
    if spec.bias:
        first[slice(*off["b1"])] = True
    out = np.zeros(spec.n_params, dtype=bool)
    out[slice(*off["W2"])] = True
    block = np.where(first[:, None] & first[None, :], curvature, 0.0)
    cross_mask = (first[:, None] & out[None, :]) | (out[:, None] & first[None, :])
    return block, np.where(cross_mask, curvature, 0.0)


def linear_td_matrix(
    features: np.ndarray, transition: np.ndarray, distribution: np.ndarray, gamma: float
) -> np.ndarray:
    """Phi^T D (gamma P - I) Phi (P, P): the expected TD(0) matrix of a linear critic on a Markov
    chain with features Phi (S, P), transition matrix P (S, S) and state distribution d (S,)."""
    Phi = np.asarray(features, dtype=np.float64)
    D = np.diag(np.asarray(distribution, dtype=np.float64))
    T = np.asarray(transition, dtype=np.float64)
    return Phi.T @ D @ (gamma * T - np.eye(T.shape[0])) @ Phi


@dataclass(frozen=True)
class SpectrumSummary:
    """Eigenvalues (P,) sorted by decreasing real part and the statistics of one A.

    abscissa: max Re(lambda) [1/step of the field]; step_radius: spectral radius of I + lr A;
    positive_share: share of eigenvalues with Re > 0; relative_abscissa: max Re(lambda) /
    max |lambda| (signed); excited_abscissa: max Re of A restricted to the batch's gradient
    subspace, relative to max |lambda| (see :func:`excited_subspace`).
    """

    eigenvalues: np.ndarray
    abscissa: float
    step_radius: float
    positive_share: float
    relative_abscissa: float
    excited_abscissa: float


def sorted_eigenvalues(A: np.ndarray) -> np.ndarray:
    """Eigenvalues of A (P,), sorted by decreasing real part (then imaginary part)."""
    lam = np.linalg.eigvals(A)
    order = np.lexsort((-lam.imag, -lam.real))
    return lam[order]


def excited_subspace(grads: np.ndarray, rtol: float = 1e-6) -> np.ndarray:
    """Orthonormal basis (P, k) of the span of the per-sample gradients (M, P): the directions
    the batch moves, singular values above ``rtol`` times the largest kept (from the P x P Gram
    matrix, whose eigenvalues are the squared singular values: cheap for M >> P)."""
    if not np.all(np.isfinite(grads)):
        return np.zeros((grads.shape[1], 0))
    with np.errstate(over="ignore", invalid="ignore"):
        gram = grads.T @ grads
    if not np.all(np.isfinite(gram)):
        return np.zeros((grads.shape[1], 0))
    ev, vec = np.linalg.eigh(gram)
    keep = ev > (rtol**2) * max(float(ev[-1]), 0.0)
    return vec[:, keep][:, ::-1]


def spectrum_summary(A: np.ndarray, lr: float, basis: np.ndarray | None = None) -> SpectrumSummary:
    """The statistics of A (P, P) at learning rate lr; basis (P, k) of the excited subspace."""
    P = A.shape[0]
    if not np.all(np.isfinite(A)):
        nan = float("nan")
        return SpectrumSummary(np.full(P, np.nan + 0j), nan, nan, nan, nan, nan)
    lam = sorted_eigenvalues(A)
    biggest = float(np.max(np.abs(lam)))
    abscissa = float(lam[0].real)
    radius = float(np.max(np.abs(1.0 + lr * lam)))
    share = float(np.mean(lam.real > 0))
    rel = abscissa / biggest if biggest > 0 else 0.0
    if basis is None or basis.shape[1] == 0:
        excited = float("nan")
    else:
        sub = np.linalg.eigvals(basis.T @ A @ basis)
        excited = float(np.max(sub.real)) / biggest if biggest > 0 else 0.0
    return SpectrumSummary(lam, abscissa, radius, share, rel, excited)


def part_spectrum(
    part: np.ndarray, scale: float, symmetric: bool = False
) -> tuple[np.ndarray, float, float]:
    """Eigenvalues (P,) of one part of A (:class:`Jacobians`), sorted by decreasing real part,
    its spectral abscissa and the abscissa / ``scale`` (the full A's max |lambda|: the parts on
    the scale of A's relative abscissa; 0 if scale is 0). symmetric: the part is symmetric in
    exact arithmetic (the curvature part; residual's feature part), so its eigenvalues are real
    (those of (B + B^T)/2).
    NaN throughout if the part is not finite."""
    P = part.shape[0]
    if not np.all(np.isfinite(part)):
        return np.full(P, np.nan + 0j), float("nan"), float("nan")
    if symmetric:
        lam = np.linalg.eigvalsh(0.5 * (part + part.T))[::-1].astype(complex)
    else:
        lam = sorted_eigenvalues(part)
    abscissa = float(lam[0].real)
    rel = abscissa / scale if scale > 0 else (0.0 if np.isfinite(scale) else float("nan"))
    return lam, abscissa, rel


def field_gradients(
    critic: Critic, w: np.ndarray, batch: FieldBatch, parts: Parts | None = None
) -> np.ndarray:
    """grad_w J_w at every x_c and x_p of the batch, stacked (2N, P)."""
    _, Gc, _, Gp = parts if parts is not None else field_parts(critic, w, batch)
    return np.vstack([Gc, Gp])
