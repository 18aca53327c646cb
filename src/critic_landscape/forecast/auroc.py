"""AUROC by ranks and its paired bootstrap, stratified by outcome (docs/forecast_protocol.md
section 6).

A bootstrap resample of the held-out runs draws as many failed runs, with replacement, from
the failed runs as there are, and the same of the converged runs. It is stored as counts:
how often each run was drawn. The AUROC of a resample is then the count-weighted share of
(failed, converged) pairs in which the failed run scores higher, ties counting one half,
which is the Mann-Whitney statistic of the resample; one pair matrix per score serves every
resample, so 2,000 resamples cost one matrix product.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy import stats

from critic_landscape import CriticLandscapeError

N_RESAMPLES = 2000
BOOTSTRAP_SEED = 0


def check_outcomes(y: np.ndarray) -> tuple[int, int]:
    """(failed, converged) counts of the 0/1 outcomes ``y``; both must be at least one."""
    n1 = int(np.sum(y == 1))
    n0 = len(y) - n1
    if n1 == 0 or n0 == 0:
        raise CriticLandscapeError(f"AUROC needs both outcomes; got {n1} failed, {n0} converged")
    return n1, n0


def rank_auroc(score: np.ndarray, y: np.ndarray) -> float:
    """AUROC of ``score`` for ``y`` (1 = the event) from the ranks, ties averaged. Shapes (n,)."""
    n1, n0 = check_outcomes(y)
    ranks = stats.rankdata(score)
    return float((ranks[y == 1].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))


def _draw_counts(rng: np.random.Generator, n: int, n_resamples: int) -> np.ndarray:
    # n draws with replacement from n runs per resample, as counts per run (n_resamples, n)
    draws = rng.integers(0, n, size=(n_resamples, n))
    flat = (np.arange(n_resamples)[:, None] * n + draws).ravel()
    return np.bincount(flat, minlength=n_resamples * n).reshape(n_resamples, n)


def stratified_counts(
    y: np.ndarray, n_resamples: int = N_RESAMPLES, seed: int = BOOTSTRAP_SEED
) -> tuple[np.ndarray, np.ndarray]:
    """How often each failed and each converged run is drawn in each resample: arrays of shape
    (n_resamples, n failed) and (n_resamples, n converged), from ``default_rng(seed)``, the
    failed runs' draws first."""
    n1, n0 = check_outcomes(y)
    return _counts_of(n1, n0, n_resamples, seed)


@lru_cache(maxsize=64)
def _counts_of(n1: int, n0: int, n_resamples: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    # the draws depend on the outcome counts alone: the tests of one landmark share them
    rng = np.random.default_rng(seed)
    failed = _draw_counts(rng, n1, n_resamples)
    converged = _draw_counts(rng, n0, n_resamples)
    failed.flags.writeable = converged.flags.writeable = False
    return failed, converged


def bootstrap_aurocs(
    scores: np.ndarray, y: np.ndarray, counts: tuple[np.ndarray, np.ndarray]
) -> np.ndarray:
    """AUROC of each score row in each resample: ``scores`` (m, n) -> (m, n_resamples).

    The same ``counts`` (:func:`stratified_counts`) for every row make the resamples paired.
    """
    n1, n0 = check_outcomes(y)
    # float32 is exact while every partial sum, a multiple of 1/2 at most n1 n0, stays below
    # 2**23 (about 2,000 runs of each outcome), and twice as fast as float64
    dtype = np.float32 if n1 * n0 < 2**22 else np.float64
    failed, converged = (c.astype(dtype) for c in counts)
    out = np.empty((len(scores), len(failed)))
    for i, score in enumerate(np.atleast_2d(scores)):
        pos, neg = score[y == 1], score[y == 0]
        pairs = (pos[:, None] > neg[None, :]) + 0.5 * (pos[:, None] == neg[None, :])
        wins = np.einsum("bj,bj->b", failed @ pairs.astype(dtype), converged)
        out[i] = wins.astype(np.float64) / (n1 * n0)
    return out


def percentile_interval(values: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """The two-sided percentile interval of the bootstrap ``values`` at ``level``."""
    tail = 100 * (1 - level) / 2
    low, high = np.percentile(values, [tail, 100 - tail])
    return float(low), float(high)


def inversion_p(values: np.ndarray) -> float:
    """The smallest level at which the two-sided percentile interval of ``values`` excludes 0:
    twice the share of resamples on the far side of 0 (a resample at 0 counts on both), at
    least 1 / n_resamples, which is the finest level the resamples resolve."""
    far = min(np.mean(values <= 0), np.mean(values >= 0))
    return float(min(1.0, max(2 * far, 1.0 / len(values))))
