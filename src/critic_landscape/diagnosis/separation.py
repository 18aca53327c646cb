"""Within-system evidence: how well each landscape index tells converged from failed runs.

A rank correlation pooled over systems (:func:`critic_landscape.analysis.bootstrap.correlations`,
``system = "all"``) mostly measures which system a run belongs to: the systems differ in
network size, weight scale, dynamics and outcome at once. This module asks the question
within one system instead: does the index of a converged run differ from that of a failed run
of the same system? See ``docs/statistics.md`` for the definitions, the test family and the
power calculation.

A run is *converged* when its frozen final policy runs the evaluation horizon without failure
(``failed`` false in its evaluation JSON) and its training did not diverge; the tidy table's
``converged`` column (0/1) holds that.

- :func:`auroc`: U / (n1 n0) of two samples, ties counted half.
- :func:`auroc_test`: AUROC with a stratified bootstrap interval and a permutation p-value.
- :func:`separation`: per system x projection x episode x index, Holm-adjusted over the
  family of every test made.
- :func:`write_separation`: ``auroc.csv`` and ``auroc.md``, the
  AUROC table of kind ``separation`` (:mod:`critic_landscape.diagnosis.auroc_table`; the
  figures: :mod:`critic_landscape.diagnosis.figures`).
- :func:`auroc_shift`, :func:`auroc_power`, :func:`power_curve`, :func:`runs_needed`,
  :func:`seeds_needed`: how many runs per outcome an AUROC needs to be detected.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats as sps

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.bootstrap import LANDSCAPE_INDICES, as_table, bca_or_percentile
from critic_landscape.diagnosis.auroc_table import (
    auroc_markdown,
    auroc_schema,
    with_holm,
    write_auroc_table,
)
from critic_landscape.files.io import write_text

#: The tidy table's 0/1 column of the outcome being separated.
OUTCOME = "converged"
# a bootstrap of one or two values per outcome has too few distinct resamples to mean anything
_MIN_CI = 3


# --------------------------------------------------------------------------- the test


#: The batches of a landscape: the run's reference episode (``own``, records without a
#: ``batch`` field), its last k steps (``matched``) and the system's probe (``probe``).
BATCHES: tuple[str, ...] = ("own", "matched", "probe")


def _split(converged: Any, failed: Any) -> tuple[np.ndarray, np.ndarray, int]:
    # NaN marks a value that could not be computed: dropped and counted, never zero. Infinite
    # values are kept, as in the rank correlation: they rank first or last.
    a = np.asarray(converged, dtype=float).ravel()
    b = np.asarray(failed, dtype=float).ravel()
    n_dropped = int(np.isnan(a).sum() + np.isnan(b).sum())
    return a[~np.isnan(a)], b[~np.isnan(b)], n_dropped


def _auroc(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    # P(a > b) + P(a = b) / 2, batched over the other axes (bootstrap resamples), as
    # Mann-Whitney U from the pooled sample's midranks: O(n log n) a resample where the pairwise
    # count is O(n1 n0) in time and memory (1,000 seeds did not finish). Midranks are
    # half-integers and U = R1 - n1 (n1 + 1) / 2 is their exact sum, so the value is the
    # pairwise count's to the last bit.
    a = np.moveaxis(np.asarray(a, dtype=float), axis, -1)
    b = np.moveaxis(np.asarray(b, dtype=float), axis, -1)
    batch = np.broadcast_shapes(a.shape[:-1], b.shape[:-1])
    a = np.broadcast_to(a, (*batch, a.shape[-1]))
    b = np.broadcast_to(b, (*batch, b.shape[-1]))
    ranks = sps.rankdata(np.concatenate([a, b], axis=-1), axis=-1)
    return _rank_auroc(ranks[..., : a.shape[-1]], ranks[..., a.shape[-1] :])


def _rank_auroc(r1: np.ndarray, r0: np.ndarray, axis: int = -1) -> np.ndarray:
    # The same from the pooled sample's midranks, (R1 - n1 (n1 + 1) / 2) / (n1 n0): a
    # permutation only relabels the runs, so ranking once keeps the ties exactly and each
    # permutation costs O(n) instead of O(n1 n0).
    n1, n0 = r1.shape[axis], r0.shape[axis]
    return (r1.sum(axis=axis) - n1 * (n1 + 1) / 2.0) / (n1 * n0)


def auroc(converged: Iterable[float] | np.ndarray, failed: Iterable[float] | np.ndarray) -> float:
    """Area under the ROC curve of an index that scores converged (n1,) against failed (n0,) runs.

    AUROC = U / (n1 n0) with U the Mann-Whitney statistic of ``converged``: the probability
    that a random converged run has the larger index, ties counted half. Unit-free, in [0, 1];
    0.5 = no separation, 1 (0) = every converged run above (below) every failed one. NaN values
    are dropped. Raises when either sample is empty.
    """
    a, b, _ = _split(converged, failed)
    if a.size == 0 or b.size == 0:
        raise CriticLandscapeError(
            f"AUROC needs runs of both outcomes, got {a.size} converged and {b.size} failed"
        )
    return float(_auroc(a, b))


def _bootstrap(
    a: np.ndarray, b: np.ndarray, confidence: float, n_resamples: int, seed: int
) -> tuple[float, float, str, str]:
    if min(a.size, b.size) < _MIN_CI:
        return np.nan, np.nan, "none", f"fewer than {_MIN_CI} runs of an outcome: no interval"
    pooled = np.concatenate([a, b])
    if np.all(pooled == pooled[0]):
        return 0.5, 0.5, "degenerate", "index equal in every run: zero-width interval"
    # Stratified (every resample keeps n1 and n0); BCa divides by zero on a degenerate bootstrap
    # distribution (e.g. every resample separates perfectly), named in the note.
    low, high, method, _ = bca_or_percentile(
        (a, b), _auroc, n_resamples, confidence, seed, vectorized=True, batch=1000
    )
    if method == "BCa":
        return low, high, "BCa", ""
    return low, high, "percentile", "BCa undefined (degenerate bootstrap distribution): percentile"


def auroc_test(
    converged: Iterable[float] | np.ndarray,
    failed: Iterable[float] | np.ndarray,
    confidence: float = 0.95,
    n_resamples: int = 10000,
    n_permutations: int = 10000,
    seed: int = 0,
) -> dict[str, Any]:
    """AUROC of an index between converged (n1,) and failed (n0,) runs, with interval and p.

    - ``auroc``: :func:`auroc`.
    - ``ci_low``, ``ci_high``: bootstrap interval at ``confidence``, resampling the converged
      and the failed runs separately (stratified by outcome, ``n_resamples`` resamples from
      ``numpy.random.default_rng(seed)``); BCa, the percentile interval where BCa is undefined
      (``ci_method``), none with fewer than 3 runs of an outcome.
    - ``p_value``: two-sided permutation test of "the outcome labels are exchangeable"
      (``scipy.stats.permutation_test``, ``permutation_type="independent"``, on the pooled
      midranks, so ties are kept exactly): twice the smaller one-sided p, capped at 1. Every
      relabelling is enumerated when C(n1 + n0, n1) <= ``n_permutations`` (``method =
      "exact"``, smallest p = 2 / C(n1 + n0, n1)); otherwise ``n_permutations`` random ones from
      ``default_rng(seed)`` (``"randomized"``, p >= 2 / (n_permutations + 1)).
    - ``n_converged``, ``n_failed``, ``n_dropped`` (NaN values left out), ``reason`` (empty
      unless no test was possible: an outcome without runs) and ``note`` (interval caveats).
    """
    if not 0.0 < confidence < 1.0:
        raise CriticLandscapeError(f"confidence must lie in (0, 1), got {confidence}")
    if n_resamples < 1 or n_permutations < 1:
        raise CriticLandscapeError("n_resamples and n_permutations must be positive")
    a, b, n_dropped = _split(converged, failed)
    out: dict[str, Any] = {
        "n_converged": int(a.size),
        "n_failed": int(b.size),
        "n_dropped": n_dropped,
        "auroc": np.nan,
        "ci_low": np.nan,
        "ci_high": np.nan,
        "confidence": confidence,
        "ci_method": "none",
        "p_value": np.nan,
        "method": "none",
        "reason": "",
        "note": "",
    }
    if a.size == 0 or b.size == 0:
        out["reason"] = f"only one outcome ({a.size} converged, {b.size} failed): no test possible"
        return out
    ranks = sps.rankdata(np.concatenate([a, b]))
    exact = math.comb(a.size + b.size, a.size) <= n_permutations
    if min(a.size, b.size) == 1:
        # scipy's permutation_test wants two runs per sample; with one, the N relabellings
        # put that run at each pooled rank in turn, and the AUROC is monotone in its rank
        r = ranks[0] if a.size == 1 else ranks[-1]
        p = min(1.0, 2.0 * min(np.mean(ranks >= r), np.mean(ranks <= r)))
        exact = True
    else:
        p = sps.permutation_test(
            (ranks[: a.size], ranks[a.size :]),
            _rank_auroc,
            permutation_type="independent",
            vectorized=True,
            n_resamples=n_permutations,
            alternative="two-sided",
            rng=np.random.default_rng(seed),
        ).pvalue
    low, high, ci_method, note = _bootstrap(a, b, confidence, n_resamples, seed)
    out.update(
        auroc=float(_auroc(a, b)),
        ci_low=low,
        ci_high=high,
        ci_method=ci_method,
        p_value=float(p),
        method="exact" if exact else "randomized",
        note=note,
    )
    return out


def outcome_auroc(
    group: pd.DataFrame,
    name: str,
    confidence: float,
    n_resamples: int,
    n_permutations: int,
    seed: int,
) -> dict[str, Any]:
    """:func:`auroc_test` of column ``name`` of ``group``'s converged runs (:data:`OUTCOME` 1)
    against its failed ones: one row of an AUROC table (the separation, the diagnosis, the
    settings sweep; their columns: :mod:`critic_landscape.diagnosis.auroc_table`)."""
    conv = group[OUTCOME].to_numpy() == 1
    values = group[name].to_numpy(dtype=float)
    return auroc_test(values[conv], values[~conv], confidence, n_resamples, n_permutations, seed)


def episode_order(label: Any) -> tuple[int, float, str]:
    """Sort key of an episode label: ``final``, ``mid``, then the numbers ascending."""
    text = str(label)
    if text == "final":
        return (0, 0.0, text)
    if text == "mid":
        return (1, 0.0, text)
    try:
        return (2, float(text), text)
    except ValueError:
        return (3, 0.0, text)


def order_rows(df: pd.DataFrame, names: Sequence[str]) -> pd.DataFrame:
    """``df`` sorted by system, index (in the order of ``names``), batch (own, matched, probe),
    projection and episode (:func:`episode_order`); the row index is kept."""
    order = {b: i for i, b in enumerate(BATCHES)}
    position = {n: i for i, n in enumerate(names)}
    return df.assign(
        _b=df["batch"].map(order),
        _e=df["episode"].map(episode_order),
        _i=df["index"].map(position),
    ).sort_values(["system", "_i", "_b", "projection", "_e"], kind="stable")[list(df.columns)]


def separation(
    table: Any,
    indices: Sequence[str] = LANDSCAPE_INDICES,
    by: Sequence[str] = ("projection", "episode"),
    confidence: float = 0.95,
    n_resamples: int = 10000,
    n_permutations: int = 10000,
    seed: int = 0,
) -> pd.DataFrame:
    """Per system x ``by`` group x index: how well the index separates converged from failed.

    table: the tidy run table of :mod:`critic_landscape.analysis.bootstrap` with a ``converged`` column
    (0/1). Returns the AUROC table of kind ``separation`` (its columns:
    :data:`~critic_landscape.diagnosis.auroc_table.AUROC_TABLES`; with other ``by`` columns, those
    in place of projection and episode), one row per (system, projection, episode, index),
    sorted, from :func:`auroc_test`. A system with runs of one outcome only keeps its rows, with
    NaN statistics and the ``reason``. ``p_holm`` is Holm's adjustment over the family of every
    row with a finite p-value, i.e. every (system with both outcomes, projection, episode,
    index); ``family_size`` is that number of tests.
    """
    df = as_table(table)
    if OUTCOME not in df.columns:
        raise CriticLandscapeError(f"table lacks column {OUTCOME!r} (0/1 outcome of each run)")
    by = list(by)
    unknown = [c for c in [*by, *indices] if c not in df.columns]
    if unknown:
        raise CriticLandscapeError(f"unknown column(s) {', '.join(unknown)}")
    schema = auroc_schema("separation")
    rows = []
    for key, grp in df.groupby(["system", *by], sort=True):
        for name in indices:
            res = outcome_auroc(grp, name, confidence, n_resamples, n_permutations, seed)
            keys = dict(zip(["system", *by], key, strict=True))
            rows.append({**keys, "index": name, **schema.statistics(res)})
    out = with_holm(pd.DataFrame(rows), schema.p)
    return out[["system", *by, *schema.names[schema.names.index("index") :]]]


def write_separation(table: Any, out_dir: str | Path, **options: Any) -> dict[str, Path]:
    """``auroc.csv`` and ``auroc.md`` (:func:`separation` of ``table`` with ``options``:
    n_resamples, n_permutations, seed) in ``out_dir``, each written atomically.

    Returns ``{"auroc": path, "auroc_md": path}``. The figures are drawn from ``auroc.csv``
    (``read_auroc_table(path, "separation")``) by :mod:`critic_landscape.diagnosis.figures`.
    """
    sep = separation(table, **options)
    out = Path(out_dir)
    return {
        "auroc": write_auroc_table(sep, out / "auroc.csv", "separation"),
        "auroc_md": write_text(auroc_markdown(sep, "separation"), out / "auroc.md"),
    }


# --------------------------------------------------------------------------- power


def auroc_shift(auroc: float) -> float:
    """Mean shift d (in standard deviations) between two unit normals whose AUROC is ``auroc``.

    For converged ~ N(d, 1) and failed ~ N(0, 1), AUROC = Phi(d / sqrt(2)), so
    d = sqrt(2) Phi^-1(AUROC); 0.8 gives d = 1.190.
    """
    if not 0.0 < auroc < 1.0:
        raise CriticLandscapeError(f"auroc must lie in (0, 1), got {auroc}")
    return float(math.sqrt(2.0) * sps.norm.ppf(auroc))


def auroc_power(
    n_converged: int,
    n_failed: int,
    auroc: float = 0.8,
    alpha: float = 0.05,
    m: int = 32,
    n_sim: int = 20000,
    seed: int = 0,
) -> float:
    """Power of the two-sided AUROC test at level ``alpha / m`` (Holm's smallest-p threshold).

    Seeded simulation: ``n_sim`` data sets of n_converged scores from N(d, 1) and n_failed from
    N(0, 1) with d = :func:`auroc_shift` (``auroc``), each tested with the exact Mann-Whitney
    test (``scipy.stats.mannwhitneyu(method="exact")``). Normal scores have no ties, and then
    the exact Mann-Whitney null is the permutation distribution of the AUROC, so its p is the
    one :func:`auroc_test` enumerates (or estimates, for many runs). Returns the fraction of
    data sets with p <= alpha / m. The generator is seeded by (seed, n_converged, n_failed),
    so each size has its own reproducible draws.
    """
    if n_converged < 1 or n_failed < 1 or n_sim < 1 or m < 1:
        raise CriticLandscapeError("n_converged, n_failed, n_sim and m must be positive")
    rng = np.random.default_rng([seed, n_converged, n_failed])
    x = rng.normal(auroc_shift(auroc), 1.0, size=(n_sim, n_converged))
    y = rng.normal(0.0, 1.0, size=(n_sim, n_failed))
    p = sps.mannwhitneyu(x, y, alternative="two-sided", method="exact", axis=-1).pvalue
    return float(np.mean(p <= alpha / m))


def power_curve(
    n_per_outcome: Iterable[int],
    auroc: float = 0.8,
    alpha: float = 0.05,
    m: int = 32,
    n_sim: int = 20000,
    seed: int = 0,
) -> pd.DataFrame:
    """:func:`auroc_power` with n runs of each outcome, for each n of ``n_per_outcome``.

    Columns: n_per_outcome, power, power_se (binomial standard error of the simulation),
    level (alpha / m), auroc, d, m, n_sim.
    """
    rows = []
    for n in n_per_outcome:
        power = auroc_power(int(n), int(n), auroc, alpha, m, n_sim, seed)
        rows.append(
            {
                "n_per_outcome": int(n),
                "power": power,
                "power_se": math.sqrt(power * (1.0 - power) / n_sim),
                "level": alpha / m,
                "auroc": auroc,
                "d": auroc_shift(auroc),
                "m": m,
                "n_sim": n_sim,
            }
        )
    return pd.DataFrame(rows)


def runs_needed(
    auroc: float = 0.8,
    power: float = 0.8,
    alpha: float = 0.05,
    m: int = 32,
    n_sim: int = 20000,
    seed: int = 0,
    n_max: int = 500,
) -> int:
    """The smallest n such that n converged and n failed runs give :func:`auroc_power` >= power.

    With unequal groups, power grows with each group, so min(n1, n0) >= n suffices.
    """
    for n in range(2, n_max + 1):
        if auroc_power(n, n, auroc, alpha, m, n_sim, seed) >= power:
            return n
    raise CriticLandscapeError(f"power {power} not reached with up to {n_max} runs per outcome")


def seeds_needed(
    n_per_outcome: int, rate: float, probability: float = 0.9, n_max: int = 10000
) -> int:
    """Seeds N for which both outcomes reach ``n_per_outcome`` runs with ``probability``.

    The number of converged runs is Binomial(N, rate); returns the smallest N with
    P(n_per_outcome <= K <= N - n_per_outcome) >= probability.
    """
    if not 0.0 < rate < 1.0:
        raise CriticLandscapeError(f"rate must lie in (0, 1), got {rate}")
    for n in range(2 * n_per_outcome, n_max + 1):
        k = sps.binom(n, rate)
        if k.cdf(n - n_per_outcome) - k.cdf(n_per_outcome - 1) >= probability:
            return n
    raise CriticLandscapeError(f"probability {probability} not reached with {n_max} seeds")
