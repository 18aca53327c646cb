"""The critic's errors against the truth on one batch: functions of arrays (docs/truth.md).

Values: Pearson and Spearman correlation of J with Q, the bias mean(J - Q), the RMSE and the
RMSE relative to the spread std(Q). Signals, per control dimension: the share of samples whose
estimate has the sign of the truth, among the samples where the truth is not a tie (a truth of
exactly 0: cart-pole pushes whose returns are equal), and the share of such strict samples;
and the cosine between estimate and truth over the whole batch (all samples and dimensions as
one vector). Non-finite samples are left out of every statistic.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class ValueStats(NamedTuple):
    """J against Q on a batch (NaN where undefined: fewer than two samples, a constant)."""

    pearson: float
    spearman: float
    bias: float
    rmse: float
    rmse_relative: float
    q_std: float
    n: int


def _ranks(v: np.ndarray) -> np.ndarray:
    """Ranks with ties given their mean rank (scipy.stats.rankdata's 'average')."""
    from scipy.stats import rankdata

    return rankdata(v, method="average")


def _pearson(a: np.ndarray, b: np.ndarray) -> float:
    if a.size < 2:
        return float("nan")
    da, db = a - a.mean(), b - b.mean()
    den = np.sqrt((da @ da) * (db @ db))
    return float(da @ db / den) if den > 0 else float("nan")


def value_stats(J: np.ndarray, Q: np.ndarray) -> ValueStats:
    """:class:`ValueStats` of critic values J (N,) against true values Q (N,)."""
    J, Q = np.asarray(J, dtype=np.float64), np.asarray(Q, dtype=np.float64)
    keep = np.isfinite(J) & np.isfinite(Q)
    J, Q = J[keep], Q[keep]
    n = int(J.size)
    if n == 0:
        nan = float("nan")
        return ValueStats(nan, nan, nan, nan, nan, nan, 0)
    err = J - Q
    rmse = float(np.sqrt(np.mean(err * err)))
    q_std = float(np.std(Q))
    return ValueStats(
        pearson=_pearson(J, Q),
        spearman=_pearson(_ranks(J), _ranks(Q)),
        bias=float(np.mean(err)),
        rmse=rmse,
        rmse_relative=rmse / q_std if q_std > 0 else float("nan"),
        q_std=q_std,
        n=n,
    )


def sign_agreement(estimate: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(agreement, strict share), each (action_dim,): per control dimension the share of the
    samples with truth != 0 whose estimate has the truth's sign (an estimate of 0 disagrees),
    and the share of finite samples with truth != 0. NaN where no sample qualifies."""
    est, tru = np.asarray(estimate, dtype=np.float64), np.asarray(truth, dtype=np.float64)
    finite = np.isfinite(est) & np.isfinite(tru)
    strict = finite & (tru != 0.0)
    agree = strict & (np.sign(est) == np.sign(tru))
    n_finite, n_strict = finite.sum(axis=0), strict.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        agreement = np.where(n_strict > 0, agree.sum(axis=0) / n_strict, np.nan)
        share = np.where(n_finite > 0, n_strict / n_finite, np.nan)
    return agreement.astype(np.float64), share.astype(np.float64)


def batch_cosine(estimate: np.ndarray, truth: np.ndarray) -> float:
    """cos between estimate and truth (N, action_dim) taken as one vector over the finite rows."""
    est, tru = np.asarray(estimate, dtype=np.float64), np.asarray(truth, dtype=np.float64)
    keep = np.all(np.isfinite(est), axis=1) & np.all(np.isfinite(tru), axis=1)
    a, b = est[keep].ravel(), tru[keep].ravel()
    den = np.linalg.norm(a) * np.linalg.norm(b)
    return float(a @ b / den) if den > 0 else float("nan")


def halving_change(signal: np.ndarray, signal_half: np.ndarray) -> float:
    """max |dQ/du(h) - dQ/du(h/2)| / max |dQ/du(h)| over the finite samples (NaN if none)."""
    s, s2 = np.asarray(signal), np.asarray(signal_half)
    keep = np.isfinite(s) & np.isfinite(s2)
    if not keep.any():
        return float("nan")
    top = np.max(np.abs(s[keep]))
    return float(np.max(np.abs(s[keep] - s2[keep])) / top) if top > 0 else 0.0
