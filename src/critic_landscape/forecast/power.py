"""The landmark study's power: the smallest AUROC gain over the baseline that its seeds detect.

The model (docs/forecast_protocol.md, "Power"): a run's outcome y (1 = the minority outcome) is
Bernoulli(sigmoid(b0 + bb * b + bc * c)) with b (what the user already sees, summed into one
score) and c (the candidate) independent standard normals. The baseline model is a logistic
regression on b, the full model on b and c, both fitted on the training seeds; the test is
DeLong's paired test of AUROC(full) - AUROC(baseline) on the held-out seeds, one-sided at
``alpha``. The gain is the population difference of the two AUROCs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats


def auroc_placements(score: np.ndarray, y: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """AUROC of ``score`` for ``y`` (1 positive), with DeLong's placement values
    (V10 per positive, V01 per negative; ties count one half). Shapes (n,), (n,)."""
    pos, neg = score[y == 1], score[y == 0]
    # the share of negatives below each positive (and of positives above each negative)
    greater = (pos[:, None] > neg[None, :]) + 0.5 * (pos[:, None] == neg[None, :])
    v10, v01 = greater.mean(axis=1), greater.mean(axis=0)
    return float(v10.mean()), v10, v01


def delong_difference(full: np.ndarray, base: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """AUROC(full) - AUROC(base) on the same samples and its DeLong standard error."""
    a1, p1, n1 = auroc_placements(full, y)
    a0, p0, n0 = auroc_placements(base, y)
    m, n = len(p1), len(n1)
    s10 = np.cov(np.vstack([p1, p0]))
    s01 = np.cov(np.vstack([n1, n0]))
    contrast = np.array([1.0, -1.0])
    var = contrast @ s10 @ contrast / m + contrast @ s01 @ contrast / n
    return a1 - a0, float(np.sqrt(max(var, 0.0)))


def _fit_logit(x: np.ndarray, y: np.ndarray) -> np.ndarray | None:
    """Maximum-likelihood logistic coefficients (intercept first); None where the outcomes
    are separated (no finite maximum) or one outcome is absent."""
    if y.min() == y.max():
        return None
    design = np.column_stack([np.ones(len(y)), x])

    def nll(beta):
        z = design @ beta
        return float(np.sum(np.logaddexp(0.0, z) - y * z))

    def grad(beta):
        p = 1.0 / (1.0 + np.exp(-(design @ beta)))
        return design.T @ (p - y)

    res = optimize.minimize(nll, np.zeros(design.shape[1]), jac=grad, method="BFGS")
    if not res.success or np.max(np.abs(res.x)) > 30:
        return None
    return res.x


def _intercept(bb: float, bc: float, minority: float, rng: np.random.Generator) -> float:
    """The intercept b0 that makes the minority outcome's share ``minority``."""
    z = bb * rng.standard_normal(200_000) + bc * rng.standard_normal(200_000)
    # the share at b0 = -edge must fall below a small minority: at steep slopes z's tails reach
    # past any fixed bracket, so the bracket grows with z's spread
    edge = 20.0 + 10.0 * math.hypot(bb, bc)
    return float(
        optimize.brentq(lambda b0: np.mean(1 / (1 + np.exp(-(b0 + z)))) - minority, -edge, edge)
    )


@dataclass(frozen=True)
class Design:
    """One configuration's seeds: training and held-out counts and the minority share."""

    n_train: int
    n_heldout: int
    minority: float


def population_aurocs(bb: float, bc: float, minority: float, seed: int = 0) -> tuple[float, float]:
    """(AUROC of the baseline score b, AUROC of the full score bb b + bc c) in the population."""
    rng = np.random.default_rng(seed)
    b0 = _intercept(bb, bc, minority, rng)
    n = 20_000
    b, c = rng.standard_normal(n), rng.standard_normal(n)
    y = (rng.random(n) < 1 / (1 + np.exp(-(b0 + bb * b + bc * c)))).astype(int)
    pairs = y.sum() * (n - y.sum())

    def auroc(score: np.ndarray) -> float:
        # Mann-Whitney: O(n log n), where the placements' pairwise form would need n1 x n0
        return float(stats.mannwhitneyu(score[y == 1], score[y == 0]).statistic / pairs)

    return auroc(b), auroc(bb * b + bc * c)


def power(design: Design, bb: float, bc: float, alpha: float, reps: int, seed: int) -> float:
    """Share of ``reps`` simulated studies whose held-out DeLong test finds the gain (one-sided
    at ``alpha``); a study whose training fit separates counts as not finding it."""
    rng = np.random.default_rng(seed)
    b0 = _intercept(bb, bc, design.minority, rng)
    z_crit = stats.norm.ppf(1 - alpha)
    found = 0
    n = design.n_train + design.n_heldout
    for _ in range(reps):
        b, c = rng.standard_normal(n), rng.standard_normal(n)
        y = (rng.random(n) < 1 / (1 + np.exp(-(b0 + bb * b + bc * c)))).astype(float)
        tr, te = slice(0, design.n_train), slice(design.n_train, n)
        beta = _fit_logit(np.column_stack([b[tr], c[tr]]), y[tr])
        if beta is None or y[te].min() == y[te].max():
            continue
        full = beta[1] * b[te] + beta[2] * c[te]
        # the baseline model is monotone in b whatever its fitted slope's size (if positive)
        diff, se = delong_difference(full, b[te], y[te].astype(int))
        if se > 0 and diff / se > z_crit:
            found += 1
    return found / reps


def baseline_slope(auroc: float, bc: float, minority: float) -> float:
    """The slope bb of b whose population AUROC is ``auroc`` beside a candidate of slope bc."""
    return float(
        optimize.brentq(lambda bb: population_aurocs(bb, bc, minority)[0] - auroc, 0.01, 20.0)
    )


def detectable_gain(
    design: Design,
    baseline_auroc: float,
    alpha: float = 0.025,
    target: float = 0.8,
    reps: int = 400,
    seed: int = 0,
) -> dict[str, float]:
    """The smallest population AUROC gain detected with power ``target``: bisection over the
    candidate's slope bc, the baseline's slope set at each bc so that b alone has the AUROC
    ``baseline_auroc``. Returns the gain, the full model's AUROC, the slopes and the power."""
    lo, hi = 0.0, 4.0
    for _ in range(8):
        mid = 0.5 * (lo + hi)
        bb = baseline_slope(baseline_auroc, mid, design.minority)
        if power(design, bb, mid, alpha, reps, seed) >= target:
            hi = mid
        else:
            lo = mid
    bb = baseline_slope(baseline_auroc, hi, design.minority)
    base, full = population_aurocs(bb, hi, design.minority)
    return {
        "baseline_auroc": base,
        "full_auroc": full,
        "gain": full - base,
        "baseline_slope": bb,
        "candidate_slope": hi,
        "power": power(design, bb, hi, alpha, reps, seed),
    }
