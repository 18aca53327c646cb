"""The landmark study's power calculation (critic_landscape.forecast.power) on cases whose answer
is known."""

import numpy as np
import pytest

from critic_landscape.forecast.power import (
    Design,
    auroc_placements,
    baseline_slope,
    delong_difference,
    population_aurocs,
    power,
)


def test_auroc_placements_equal_the_mann_whitney_auroc():
    rng = np.random.default_rng(0)
    y = (rng.random(200) < 0.4).astype(int)
    score = rng.standard_normal(200) + y
    auroc, v10, v01 = auroc_placements(score, y)
    pos, neg = score[y == 1], score[y == 0]
    expected = np.mean(pos[:, None] > neg[None, :])
    assert auroc == pytest.approx(expected, abs=1e-12)
    assert v10.shape == (y.sum(),) and v01.shape == ((1 - y).sum(),)


def test_delong_error_matches_the_bootstrap():
    rng = np.random.default_rng(1)
    n = 300
    y = (rng.random(n) < 0.4).astype(int)
    base = rng.standard_normal(n) + 0.8 * y
    full = base + rng.standard_normal(n) + 0.8 * y
    diff, se = delong_difference(full, base, y)
    boots = []
    for _ in range(1000):
        i = rng.integers(0, n, n)
        if y[i].min() == y[i].max():
            continue
        boots.append(delong_difference(full[i], base[i], y[i])[0])
    assert diff > 0
    assert se == pytest.approx(np.std(boots), rel=0.15)


def test_a_candidate_with_no_information_is_found_at_about_alpha():
    # bc = 0: the candidate is noise beside the baseline; the test's size is its alpha
    found = power(Design(100, 200, 0.4), bb=1.0, bc=0.0, alpha=0.05, reps=200, seed=0)
    assert found <= 0.12


def test_a_strong_candidate_is_always_found():
    found = power(Design(100, 200, 0.4), bb=1.0, bc=3.0, alpha=0.025, reps=50, seed=0)
    assert found >= 0.95


def test_a_rare_outcome_beside_a_steep_slope_has_its_intercept():
    # the study's at-risk counts: 24 converged of 175 (share 0.137); the bisection tries slopes
    # up to 20, whose scores reach past a fixed intercept bracket of +-20
    minority = 24 / 175
    bb = baseline_slope(0.56, 2.0, minority)
    base, full = population_aurocs(bb, 2.0, minority)
    assert base == pytest.approx(0.56, abs=0.01)
    assert full > base
    base, _ = population_aurocs(20.0, 4.0, minority)
    assert 0.5 < base < 1
