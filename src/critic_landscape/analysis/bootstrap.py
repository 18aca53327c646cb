"""Evidence across seeds: bootstrap intervals and rank correlations of the landscape indices.

The paper compares one cart-pole run with one spacecraft run (its Table 1). This module asks
the same question over many runs: across seeds and both systems, do the landscape indices
(sharpness, basin area, connected basin area, log kappa) move with the normalized system
cost J~_H? See ``docs/statistics.md`` for what each number means and its caveats.

Input is a tidy table, one row per (system, seed, projection, episode), with the columns of
:data:`TABLE_COLUMNS`. It may be a :class:`pandas.DataFrame`, a list of dicts (one per row),
a dict of equal-length columns, or an :class:`xarray.Dataset` with one row dimension.

- :func:`bootstrap_ci`: mean and BCa bootstrap interval of one sample (percentile fallback).
- :func:`spearman_permutation`: Spearman rho with a two-sided permutation p-value.
- :func:`summarize`: per (system, projection, episode, index) mean, interval, std, n.
- :func:`correlations`: rho of each index with the cost, pooled over systems and per system,
  with permutation and Holm-adjusted p-values.
- :func:`write_stats`: ``run_indices.csv``, ``index_summary.csv``, ``correlations.csv``,
  ``correlations.md``, each written atomically.

The index-against-cost figure, drawn from the table and :func:`correlations`, is
:mod:`critic_landscape.figures.stats`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr
from scipy import stats as sps

from critic_landscape import CriticLandscapeError
from critic_landscape.files.io import write_csv, write_text
from critic_landscape.files.markdown import escape, format_number, markdown_table

#: Columns every row of the tidy table must carry.
TABLE_COLUMNS: tuple[str, ...] = (
    "system",
    "seed",
    "projection",
    "episode",
    "sharpness",
    "basin_area",
    "basin_area_connected",
    "log_kappa",
    "normalized_cost",
    "mean_cost",
    "diverged",
    "success",
    "converged",
)
#: The landscape indices: paper Section 2.4, plus the connected basin area (docs/design.md
#: section 6).
LANDSCAPE_INDICES: tuple[str, ...] = (
    "sharpness",
    "basin_area",
    "basin_area_connected",
    "log_kappa",
)
#: What :func:`summarize` reports by default: the indices and both system costs.
SUMMARY_COLUMNS: tuple[str, ...] = LANDSCAPE_INDICES + ("normalized_cost", "mean_cost")
_KEYS: tuple[str, ...] = ("system", "projection", "episode")

# --------------------------------------------------------------------------- bootstrap


class BootstrapCI(tuple):
    """``(mean, low, high)`` of :func:`bootstrap_ci`, with how it was obtained as attributes.

    Unpacks as a 3-tuple. Attributes: ``n`` (finite values used), ``n_dropped`` (NaN or
    infinite values left out), ``method`` (``"BCa"``, ``"percentile"``, ``"degenerate"`` for a
    constant sample, ``"none"`` when no interval exists), ``confidence`` and ``note`` (empty
    when BCa succeeded, otherwise the reason for the fallback or the missing interval).
    """

    n: int
    n_dropped: int
    method: str
    confidence: float
    note: str

    def __new__(
        cls,
        mean: float,
        low: float,
        high: float,
        *,
        n: int,
        n_dropped: int,
        method: str,
        confidence: float,
        note: str,
    ) -> BootstrapCI:
        obj = super().__new__(cls, (float(mean), float(low), float(high)))
        obj.n, obj.n_dropped, obj.method = int(n), int(n_dropped), method
        obj.confidence, obj.note = float(confidence), note
        return obj

    @property
    def mean(self) -> float:
        return self[0]

    @property
    def low(self) -> float:
        return self[1]

    @property
    def high(self) -> float:
        return self[2]

    def __repr__(self) -> str:
        return (
            f"BootstrapCI(mean={self[0]:.6g}, low={self[1]:.6g}, high={self[2]:.6g}, "
            f"n={self.n}, n_dropped={self.n_dropped}, method={self.method!r}, "
            f"note={self.note!r})"
        )


def _dropped_note(n_nan: int, n_inf: int) -> str:
    parts = [f"{n_nan} NaN" if n_nan else "", f"{n_inf} infinite" if n_inf else ""]
    parts = [p for p in parts if p]
    return f"dropped {' and '.join(parts)} value(s)" if parts else ""


def _join(*notes: str) -> str:
    return "; ".join(n for n in notes if n)


def bca_or_percentile(
    samples: tuple[np.ndarray, ...],
    statistic: Any,
    n_resamples: int,
    confidence: float,
    seed: int,
    **options: Any,
) -> tuple[float, float, str, list[str]]:
    """scipy's BCa bootstrap interval of ``statistic`` over ``samples``, or its percentile
    interval where BCa is not finite (a degenerate bootstrap distribution, where the
    acceleration or bias correction divides by zero): (low, high, method, BCa's warnings).
    Each sample is resampled separately (stratified); options go to ``scipy.stats.bootstrap``.
    """

    def run(method: str) -> tuple[float, float, list[str]]:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = sps.bootstrap(
                samples,
                statistic,
                n_resamples=n_resamples,
                confidence_level=confidence,
                method=method,
                rng=np.random.default_rng(seed),
                **options,
            )
        ci = res.confidence_interval
        return float(ci.low), float(ci.high), [str(w.message) for w in caught]

    low, high, msgs = run("BCa")
    if np.isfinite(low) and np.isfinite(high):
        return low, high, "BCa", msgs
    low, high, _ = run("percentile")
    return low, high, "percentile", msgs


def bootstrap_ci(
    values: Iterable[float] | np.ndarray,
    confidence: float = 0.95,
    n_resamples: int = 10000,
    seed: int = 0,
) -> BootstrapCI:
    """Mean of ``values`` and its bootstrap confidence interval.

    values: 1-D sample (any units; the interval has the same units). NaN and infinite values
    are dropped and counted (``n_dropped``). The interval is the bias-corrected and
    accelerated (BCa) bootstrap of the mean (``scipy.stats.bootstrap``, ``n_resamples``
    resamples, generator ``numpy.random.default_rng(seed)``, so a seed reproduces it).
    Degenerate cases never raise and are named in ``note``:

    - n = 0: mean, low, high all NaN, method ``"none"``;
    - n < 3: the mean, NaN bounds, method ``"none"`` (a bootstrap of one or two values has at
      most three distinct resample means and its interval means nothing);
    - all values equal: a zero-width interval at that value, method ``"degenerate"``;
    - BCa undefined (e.g. a bootstrap distribution with too few distinct values, where the
      acceleration or bias correction divides by zero): the percentile interval, method
      ``"percentile"``.

    Returns a :class:`BootstrapCI`, which unpacks as ``(mean, low, high)``.
    """
    if not 0.0 < confidence < 1.0:
        raise CriticLandscapeError(f"confidence must lie in (0, 1), got {confidence}")
    if n_resamples < 1:
        raise CriticLandscapeError(f"n_resamples must be positive, got {n_resamples}")
    x = np.asarray(values, dtype=float).ravel()
    n_nan = int(np.isnan(x).sum())
    n_inf = int(np.isinf(x).sum())
    x = x[np.isfinite(x)]
    n = x.size
    dropped = _dropped_note(n_nan, n_inf)
    common = {"n": n, "n_dropped": n_nan + n_inf, "confidence": confidence}
    if n == 0:
        note = _join("no finite values", dropped)
        return BootstrapCI(np.nan, np.nan, np.nan, method="none", note=note, **common)
    mean = float(np.mean(x))
    if n < 3:
        note = _join(f"n = {n} < 3: no interval", dropped)
        return BootstrapCI(mean, np.nan, np.nan, method="none", note=note, **common)
    if np.all(x == x[0]):
        note = _join(f"all {n} values equal: zero-width interval", dropped)
        return BootstrapCI(mean, mean, mean, method="degenerate", note=note, **common)

    low, high, method, msgs = bca_or_percentile((x,), np.mean, n_resamples, confidence, seed)
    if method == "BCa":
        return BootstrapCI(mean, low, high, method="BCa", note=dropped, **common)
    why = "BCa undefined"
    if any("cannot be calculated" in m for m in msgs):
        why += " (degenerate bootstrap distribution)"
    note = _join(f"{why}: percentile interval", dropped)
    return BootstrapCI(mean, low, high, method="percentile", note=note, **common)


# --------------------------------------------------------------------------- Spearman


# Pairings per vectorized call of the permutation test (memory: batch x n floats per array).
PERMUTATION_BATCH = 1000


def _rank_pearson(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    # Pearson correlation along ``axis``; on average ranks this is exactly Spearman's rho.
    xc = x - x.mean(axis=axis, keepdims=True)
    yc = y - y.mean(axis=axis, keepdims=True)
    num = (xc * yc).sum(axis=axis)
    den = np.sqrt((xc * xc).sum(axis=axis) * (yc * yc).sum(axis=axis))
    return num / den


def spearman_permutation(
    x: Iterable[float] | np.ndarray,
    y: Iterable[float] | np.ndarray,
    n_permutations: int = 10000,
    seed: int = 0,
    labels: tuple[str, str] = ("x", "y"),
) -> dict[str, Any]:
    """Spearman rank correlation of paired samples with a two-sided permutation p-value.

    x, y: 1-D, same length n (any units; ranks are unit-free). Pairs where either value is
    NaN are dropped and counted; infinite values are kept (they rank first or last). Ties get
    average ranks (``scipy.stats.spearmanr``). The null distribution comes from
    ``scipy.stats.permutation_test`` with ``permutation_type="pairings"``: the pairing of x
    and y is shuffled, the ranks themselves are kept, so ties are handled exactly. When
    n! <= n_permutations every pairing is enumerated (an exact test); otherwise
    ``n_permutations`` random pairings are drawn with ``numpy.random.default_rng(seed)``
    (scipy then counts the observed pairing among them on each side, so the two-sided
    p >= 2/(n_permutations+1)).

    Returns a dict: ``rho`` (in [-1, 1]), ``p_value`` (two-sided), ``n`` (pairs used),
    ``n_dropped``, ``method`` (``"exact"``, ``"randomized"`` or ``"none"``) and ``reason``
    (``""`` unless rho or p is NaN: n < 3, or x or y constant, where rho is undefined;
    ``labels`` name x and y in it).
    """
    if n_permutations < 1:
        raise CriticLandscapeError(f"n_permutations must be positive, got {n_permutations}")
    xa = np.asarray(x, dtype=float).ravel()
    ya = np.asarray(y, dtype=float).ravel()
    if xa.shape != ya.shape:
        raise CriticLandscapeError(
            f"x and y must have the same length, got {xa.size} and {ya.size}"
        )
    keep = ~(np.isnan(xa) | np.isnan(ya))
    xa, ya = xa[keep], ya[keep]
    n = int(xa.size)
    out: dict[str, Any] = {
        "rho": np.nan,
        "p_value": np.nan,
        "n": n,
        "n_dropped": int((~keep).sum()),
        "method": "none",
        "reason": "",
    }
    if n < 3:
        out["reason"] = f"n = {n} < 3 pairs"
        return out
    constant = [name for name, v in zip(labels, (xa, ya), strict=True) if np.all(v == v[0])]
    if constant:
        out["reason"] = f"{' and '.join(constant)} constant: rank correlation undefined"
        return out
    rho = float(sps.spearmanr(xa, ya).statistic)
    rx, ry = sps.rankdata(xa), sps.rankdata(ya)
    # One sample with permutation_type="pairings" permutes x against the fixed y: n! pairings
    # (passing both samples would permute each, (n!)^2 arrangements, and never be exact).
    res = sps.permutation_test(
        (rx,),
        lambda r, axis=-1: _rank_pearson(r, ry, axis=axis),
        permutation_type="pairings",
        vectorized=True,
        n_resamples=n_permutations,
        alternative="two-sided",
        rng=np.random.default_rng(seed),
        # PERMUTATION_BATCH pairings at a time: all 10,000 of 4,000 pooled runs at once are
        # several 320 MB arrays; scipy draws the same permutations whatever the batch
        batch=PERMUTATION_BATCH,
    )
    out["rho"] = rho
    out["p_value"] = float(res.pvalue)
    out["method"] = "exact" if math.factorial(n) <= n_permutations else "randomized"
    return out


def holm(p_values: Sequence[float] | np.ndarray) -> np.ndarray:
    """Holm (1979) step-down adjusted p-values; NaN entries stay NaN and are not counted.

    With m finite p-values sorted ascending p_(1) <= ... <= p_(m), the adjusted value of
    p_(i) is max_{j <= i} min(1, (m - j + 1) p_(j)). Controls the family-wise error rate.
    """
    p = np.asarray(p_values, dtype=float)
    out = np.full(p.shape, np.nan)
    idx = np.flatnonzero(np.isfinite(p))
    m = idx.size
    if m == 0:
        return out
    order = idx[np.argsort(p[idx], kind="stable")]
    scaled = np.minimum(1.0, (m - np.arange(m)) * p[order])
    out[order] = np.maximum.accumulate(scaled)
    return out


# --------------------------------------------------------------------------- tables


def as_table(table: Any) -> pd.DataFrame:
    """The tidy table as a DataFrame with the columns of :data:`TABLE_COLUMNS` checked.

    Accepts a DataFrame, a list of dicts, a dict of columns or an xarray Dataset (one row
    dimension). ``episode`` becomes a string (``"final"``, ``"mid"`` or a number), the index
    and cost columns floats, ``diverged``, ``success`` and ``converged`` integers 0/1.
    """
    if isinstance(table, pd.DataFrame):
        df = table.copy()
    elif isinstance(table, xr.Dataset):
        if len(table.dims) != 1:
            raise CriticLandscapeError(
                f"a table Dataset needs exactly one row dimension, got {dict(table.sizes)}"
            )
        df = table.to_dataframe().reset_index(drop=True)
    elif isinstance(table, Mapping) or (
        isinstance(table, Sequence) and all(isinstance(r, Mapping) for r in table)
    ):
        df = pd.DataFrame(table)
    else:
        raise CriticLandscapeError(
            f"cannot read a table from {type(table).__name__}: give a DataFrame, a list of "
            "dicts, a dict of columns or an xarray Dataset"
        )
    if df.empty:
        raise CriticLandscapeError("table has no rows")
    missing = [c for c in TABLE_COLUMNS if c not in df.columns]
    if missing:
        raise CriticLandscapeError(f"table lacks column(s) {', '.join(missing)}")
    for col in ("system", "projection", "episode"):
        df[col] = df[col].astype(str)
    if (df["system"] == "all").any():
        raise CriticLandscapeError("'all' is reserved for the pooled scope: rename that system")
    for col in SUMMARY_COLUMNS:
        df[col] = pd.to_numeric(df[col], errors="coerce").astype(float)
    for col in ("diverged", "success", "converged", "seed"):
        values = pd.to_numeric(df[col], errors="coerce")
        if values.isna().any() or (values != values.round()).any():
            raise CriticLandscapeError(f"column {col} must hold integers (0/1 for outcomes)")
        df[col] = values.astype(int)
    dup = df.duplicated(["system", "seed", "projection", "episode"])
    if dup.any():
        first = df.loc[dup, ["system", "seed", "projection", "episode"]].iloc[0].tolist()
        raise CriticLandscapeError(
            f"table has {int(dup.sum())} duplicate (system, seed, projection, episode) "
            f"row(s), e.g. {first}"
        )
    extra = [c for c in df.columns if c not in TABLE_COLUMNS]
    return df[list(TABLE_COLUMNS) + extra].reset_index(drop=True)


def summarize(
    table: Any,
    indices: Sequence[str] = SUMMARY_COLUMNS,
    confidence: float = 0.95,
    n_resamples: int = 10000,
    seed: int = 0,
) -> pd.DataFrame:
    """Per (system, projection, episode, index): mean over seeds with its bootstrap interval.

    Returns one row per group and index with columns system, projection, episode, index,
    mean, ci_low, ci_high (units of the index), confidence, ci_method, std (sample standard
    deviation, ddof = 1; NaN for n < 2), median, n (finite values), n_dropped, n_success,
    n_diverged, n_converged (runs of the group) and note (see :func:`bootstrap_ci`).
    """
    df = as_table(table)
    unknown = [c for c in indices if c not in df.columns]
    if unknown:
        raise CriticLandscapeError(f"unknown index column(s) {', '.join(unknown)}")
    rows = []
    for key, grp in df.groupby(list(_KEYS), sort=True):
        for name in indices:
            ci = bootstrap_ci(grp[name].to_numpy(), confidence, n_resamples, seed)
            finite = grp[name].to_numpy()[np.isfinite(grp[name].to_numpy())]
            rows.append(
                {
                    **dict(zip(_KEYS, key, strict=True)),
                    "index": name,
                    "mean": ci.mean,
                    "ci_low": ci.low,
                    "ci_high": ci.high,
                    "confidence": confidence,
                    "ci_method": ci.method,
                    "std": float(np.std(finite, ddof=1)) if finite.size > 1 else np.nan,
                    "median": float(np.median(finite)) if finite.size else np.nan,
                    "n": ci.n,
                    "n_dropped": ci.n_dropped,
                    "n_success": int(grp["success"].sum()),
                    "n_diverged": int(grp["diverged"].sum()),
                    "n_converged": int(grp["converged"].sum()),
                    "note": ci.note,
                }
            )
    return pd.DataFrame(rows)


def correlations(
    table: Any,
    indices: Sequence[str] = LANDSCAPE_INDICES,
    by: Sequence[str] = ("projection", "episode"),
    cost: str = "normalized_cost",
    n_permutations: int = 10000,
    seed: int = 0,
) -> pd.DataFrame:
    """Spearman rho of each index with the system cost, pooled over systems and per system.

    For each group of ``by`` (default: projection and episode) and each index, the rank
    correlation with ``cost`` over every run of the group: first pooled over all systems
    (convergent and divergent runs together; ``system = "all"``), then within each system.
    Columns: system, the ``by`` columns, index, cost, rho, p_value (two-sided permutation,
    :func:`spearman_permutation`), p_holm (Holm-adjusted over every row of the returned table
    with a finite p-value: one family), n, n_dropped, method, reason.
    """
    df = as_table(table)
    by = list(by)
    if "system" in by:
        raise CriticLandscapeError(
            "'system' cannot be in by: pooled (system = 'all') and per-system rows are always made"
        )
    unknown = [c for c in [*by, *indices, cost] if c not in df.columns]
    if unknown:
        raise CriticLandscapeError(f"unknown column(s) {', '.join(unknown)}")
    scopes: list[tuple[str, pd.DataFrame]] = [("all", df)]
    scopes += [(str(s), g) for s, g in df.groupby("system", sort=True)]
    rows = []
    for scope, sub in scopes:
        groups = sub.groupby(by, sort=True) if by else [((), sub)]
        for key, grp in groups:
            key = key if isinstance(key, tuple) else (key,)
            for name in indices:
                res = spearman_permutation(
                    grp[name].to_numpy(),
                    grp[cost].to_numpy(),
                    n_permutations,
                    seed,
                    labels=(name, cost),
                )
                rows.append(
                    {
                        "system": scope,
                        **dict(zip(by, key, strict=True)),
                        "index": name,
                        "cost": cost,
                        **res,
                    }
                )
    out = pd.DataFrame(rows)
    cols = ["system", *by, "index", "cost", "rho", "p_value", "n", "n_dropped", "method"]
    out = out[[*cols, "reason"]]
    out.insert(cols.index("p_value") + 1, "p_holm", holm(out["p_value"].to_numpy()))
    return out


def correlations_markdown(corr: pd.DataFrame) -> str:
    """The correlations table as GitHub markdown (rho and p to 3 decimals, reasons kept)."""
    cols = [c for c in corr.columns if c != "cost"]
    cost = ", ".join(sorted(set(corr["cost"]))) if "cost" in corr else "cost"
    intro = (
        f"Spearman rank correlation of each landscape index with `{cost}`; two-sided "
        "permutation p-values (`p_value`) and Holm-adjusted p-values over all rows "
        "(`p_holm`). `system = all` pools every system: those rows are confounded by the "
        "system (the systems differ in outcome, dynamics and weight scale at once, so a pooled "
        "rho mostly tells them apart); the within-system evidence is `auroc.md` "
        "(docs/statistics.md)."
    )
    align = ["---:" if c in ("rho", "p_value", "p_holm", "n") else "---" for c in cols]
    rows = [
        [escape(format_number(row[c], ".3g" if c.startswith("p_") else ".3f")) for c in cols]
        for _, row in corr.iterrows()
    ]
    return "\n".join([intro, "", *markdown_table(cols, rows, align)]) + "\n"


def write_stats(
    table: Any,
    out_dir: str | Path,
    n_resamples: int = 10000,
    n_permutations: int = 10000,
    seed: int = 0,
) -> dict[str, Path]:
    """Write the tidy table and its statistics into ``out_dir``, each file atomically.

    Files: ``run_indices.csv`` (the checked tidy table), ``index_summary.csv`` (:func:`summarize`),
    ``correlations.csv`` (:func:`correlations`) and ``correlations.md`` (the same as a
    markdown table). Returns ``{"runs": path, "index_summary": path, "correlations": path,
    "correlations_md": path}``.
    """
    out = Path(out_dir)
    df = as_table(table)
    summary = summarize(df, n_resamples=n_resamples, seed=seed)
    corr = correlations(df, n_permutations=n_permutations, seed=seed)
    return {
        "runs": write_csv(df, out / "run_indices.csv"),
        "index_summary": write_csv(summary, out / "index_summary.csv"),
        "correlations": write_csv(corr, out / "correlations.csv"),
        "correlations_md": write_text(correlations_markdown(corr), out / "correlations.md"),
    }
