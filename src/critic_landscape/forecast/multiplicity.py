"""The landmark study's multiplicity and labels (docs/forecast_protocol.md section 7).

The primary endpoints get Holm's correction within their system (C1, C2 one family; C3 to C6
the other); every other tested row is one secondary family under Benjamini-Hochberg at a false
discovery rate of 0.10 (statsmodels ``multipletests``). Both run on the bootstrap-inversion p.

A row "adds" only with a positive gain: a held-out AUROC significantly *below* the baseline's
is a candidate that hurts, whose upper bound then lies below the margin and whose label says
so ("adds less than 0.05 ...").
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from critic_landscape.forecast.schema import SYSTEM

ALPHA = 0.05
FDR = 0.10
MARGIN = 0.05  # AUROC: the equivalence margin

PREDICTIVE = "predictive"
PRIMARY_BOUNDED = "adds less than 0.05 AUROC (95 %)"
ADDS = "adds (FDR 0.10)"
SECONDARY_BOUNDED = "adds less than 0.05 (95 %)"
INCONCLUSIVE = "inconclusive"
# the baseline alone separates the held-out runs: no candidate can add, so a bound on its gain
# says nothing of the candidate (amendment 1, item 9)
CEILING = "baseline at ceiling (held-out AUROC 1)"
LABELS: tuple[str, ...] = (
    PREDICTIVE, PRIMARY_BOUNDED, ADDS, SECONDARY_BOUNDED, INCONCLUSIVE, CEILING,
)  # fmt: skip


def _adjust(p: np.ndarray, method: str, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    from statsmodels.stats.multitest import multipletests

    if len(p) == 0:
        return np.zeros(0, bool), np.zeros(0)
    reject, adjusted, _, _ = multipletests(p, alpha=alpha, method=method)
    return reject, adjusted


def label_tests(tests: pd.DataFrame) -> pd.DataFrame:
    """``tests`` (``forecast.landmark.landmark_table``) with ``correction``, the row's family
    ("primary cartpole", "primary spacecraft", "secondary"; '' untested), ``p_adjusted``
    (Holm or BH) and ``label``: one of :data:`LABELS`, or "not tested: <status>"."""
    out = tests.copy()
    tested = out["status"] == "tested"
    out["correction"] = ""
    out.loc[tested & out["primary"], "correction"] = "primary " + out["configuration"].map(
        lambda c: SYSTEM.get(c, c)
    )
    out.loc[tested & ~out["primary"], "correction"] = "secondary"
    out["p_adjusted"] = np.nan
    out["reject"] = False
    for family, rows in out[out["correction"] != ""].groupby("correction"):
        method, alpha = ("fdr_bh", FDR) if family == "secondary" else ("holm", ALPHA)
        reject, adjusted = _adjust(rows["p_bootstrap"].to_numpy(float), method, alpha)
        out.loc[rows.index, "p_adjusted"] = adjusted
        out.loc[rows.index, "reject"] = reject
    out["label"] = [_row_label(row) for row in out.itertuples()]
    return out.drop(columns="reject")


def _row_label(row) -> str:
    if row.status != "tested":
        return f"not tested: {row.status}"
    if row.baseline_auroc >= 1.0:
        return CEILING
    positive = row.gain > 0
    bounded = row.gain_upper95 < MARGIN
    if row.primary:
        # predictive: Holm-adjusted bootstrap p and the training runs' LR p both below alpha
        # (an undefined LR test, under separation, is not below it)
        if positive and row.p_adjusted < ALPHA and row.lr_p < ALPHA:
            return PREDICTIVE
        return PRIMARY_BOUNDED if bounded else INCONCLUSIVE
    if positive and row.reject:
        return ADDS
    return SECONDARY_BOUNDED if bounded else INCONCLUSIVE
