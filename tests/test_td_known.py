"""The TD spectrum's known answer (docs/td_spectrum.md, section 5): on-policy linear TD(0) on an
ergodic Markov chain is stable, A = Phi^T D (gamma P - I) Phi negative definite when d is the
chain's stationary distribution and Phi has full rank (Tsitsiklis & Van Roy 1997); the same chain
and features sampled off-policy, from a skewed d, are not. Both through the builder's own path
(``td_spectrum.spectrum.spectra`` with a linear critic, ``td0``), exact and sampled."""

from __future__ import annotations

import numpy as np
import pytest

from critic_landscape.td_spectrum.field import (
    LinearCritic,
    field_batch,
    jacobian_terms,
    linear_td_matrix,
)
from critic_landscape.td_spectrum.spectrum import spectra

S, P, GAMMA = 6, 3, 0.9
# the feature of state 0 is A_SCALE times its expected next feature m_0 = sum_s' P(0, s') phi(s'):
# from state 0 alone the TD(0) matrix is phi_0 (gamma m_0 - phi_0)^T, whose one non-zero
# eigenvalue a (gamma - a) |m_0|^2 is positive (a < gamma) and largest at a = gamma / 2
A_SCALE = GAMMA / 2
# the skewed distribution: all but SKEW_REST of its mass on state 0
SKEW_REST = 1e-2


def chain(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P (S, S) with every entry positive: ergodic; its stationary d (S,); features Phi (S, P)
    of full rank, random but for state 0's, A_SCALE times m_0). State 0 goes mostly to state 1,
    so that m_0, about phi(1), is not small."""
    rng = np.random.default_rng(seed)
    T = rng.random((S, S)) + 0.05
    T[0, 1] += 3.0
    T /= T.sum(axis=1, keepdims=True)
    ev, vec = np.linalg.eig(T.T)
    d = np.real(vec[:, np.argmin(np.abs(ev - 1))])
    d /= d.sum()
    Phi = rng.normal(size=(S, P))
    u = T[0, 1:] @ Phi[1:]
    Phi[0] = A_SCALE * u / (1 - A_SCALE * T[0, 0])
    assert np.linalg.matrix_rank(Phi) == P and np.all(d > 0)
    return T, d, Phi


def skewed(d: np.ndarray) -> np.ndarray:
    """A state distribution far from the stationary one: 1 - SKEW_REST of it on state 0."""
    out = SKEW_REST * d
    out[0] += 1 - SKEW_REST
    return out


def exact_batch(Phi: np.ndarray, T: np.ndarray, d: np.ndarray):
    """Every pair (s, s') once, both features scaled by sqrt(N d(s) P(s, s')): the mean over
    this batch of td0's bilinear terms is the expectation over s ~ d, s' ~ P(s, .)."""
    s, s2 = np.meshgrid(np.arange(S), np.arange(S), indexing="ij")
    weight = (d[:, None] * T).reshape(-1)
    scale = np.sqrt(weight * weight.size)[:, None]
    n = weight.size
    return field_batch(
        Phi[s2.reshape(-1)] * scale, Phi[s.reshape(-1)] * scale, np.zeros(n), np.zeros(n), GAMMA
    )


def sampled_batch(Phi, T, states, rng):
    """Transitions (s_t -> s' ~ P(s_t, .)) from the given s_t: x_p = phi(s_t), x_c = phi(s'),
    random rewards (a linear critic's A does not depend on them)."""
    nxt = np.array([rng.choice(S, p=T[s]) for s in states])
    n = states.size
    return field_batch(Phi[nxt], Phi[states], rng.normal(size=n), np.zeros(n), GAMMA)


def trajectory(T, d, n, rng):
    """n states of one run of the chain started from d: on-policy, each s_t ~ d."""
    s = np.empty(n, dtype=np.int64)
    s[0] = rng.choice(S, p=d)
    for t in range(1, n):
        s[t] = rng.choice(S, p=T[s[t - 1]])
    return s


def builder_abscissa(batch) -> float:
    """The spectral abscissa the td_spectrum builder computes for a linear critic (td0, w = 0:
    a linear critic's A does not depend on w)."""
    res = spectra(LinearCritic(P), np.zeros((1, P)), [batch], "td0", np.array([0.1]))
    return float(res["abscissa"][0])


@pytest.mark.parametrize("seed", range(5))
def test_on_policy_linear_td0_is_stable_and_off_policy_is_not(seed):
    T, d, Phi = chain(seed)
    on, off = exact_batch(Phi, T, d), exact_batch(Phi, T, skewed(d))
    A_on = jacobian_terms(LinearCritic(P), np.zeros(P), on, "td0")
    np.testing.assert_allclose(A_on.full, linear_td_matrix(Phi, T, d, GAMMA), atol=1e-13)
    # a linear critic has no curvature: A is its feature part
    np.testing.assert_array_equal(A_on.curvature, 0.0)
    # Tsitsiklis & Van Roy: negative definite (its symmetric part), hence a negative abscissa
    assert np.linalg.eigvalsh(A_on.full + A_on.full.T).max() < 0
    assert builder_abscissa(on) < 0
    # the same chain and features from state 0 alone: state 0's eigenvalue a (gamma - a) |m_0|^2
    m0 = T[0] @ Phi
    lam0 = A_SCALE * (GAMMA - A_SCALE) * (m0 @ m0)
    only0 = np.zeros(S)
    only0[0] = 1.0
    assert builder_abscissa(exact_batch(Phi, T, only0)) == pytest.approx(lam0, rel=1e-12)
    # and from the skewed distribution, all states visited: still positive, near lam0
    assert builder_abscissa(off) > 0.5 * lam0 > 0


@pytest.mark.parametrize("seed", range(3))
def test_sampled_transitions_give_the_same_signs(seed):
    T, d, Phi = chain(seed)
    rng = np.random.default_rng(100 + seed)
    n = 20000
    on = sampled_batch(Phi, T, trajectory(T, d, n, rng), rng)
    off = sampled_batch(Phi, T, rng.choice(S, size=n, p=skewed(d)), rng)
    exact_on = builder_abscissa(exact_batch(Phi, T, d))
    exact_off = builder_abscissa(exact_batch(Phi, T, skewed(d)))
    # sampled: within 20 % of the expectations' abscissae, so of their signs
    assert builder_abscissa(on) == pytest.approx(exact_on, rel=0.2)
    assert builder_abscissa(off) == pytest.approx(exact_off, rel=0.2)
    assert builder_abscissa(on) < 0 < builder_abscissa(off)
