"""The landmark study's tests: at each configuration, landmark and candidate, the held-out AUROC
gain of baseline + candidate over the baseline, its bootstrap interval, and the training runs'
likelihood-ratio test (docs/forecast_protocol.md sections 3-6).

``landmark_table(features)`` gives one row per configuration x landmark x declared candidate
(columns :data:`TEST_COLUMNS`); a row whose candidate was not tested says why in ``status``:
"not measured" (no column, or no value for any run of the configuration), "undefined" (more
than a fifth of the runs at risk lack it), "one outcome" (a split at risk holds one outcome
only), "too few runs" (fewer than :data:`MIN_PER_OUTCOME` of an outcome in a split), "redundant" (constant, or a linear function of the baseline, on the training runs).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from critic_landscape.forecast.auroc import (
    N_RESAMPLES,
    bootstrap_aurocs,
    inversion_p,
    percentile_interval,
    rank_auroc,
    stratified_counts,
)
from critic_landscape.forecast.models import (
    fit_logit,
    fit_penalised,
    independent_columns,
    standardise,
)
from critic_landscape.forecast.schema import (
    BASELINE,
    CANDIDATE,
    CANDIDATES,
    LEFT_OUT_RULES,
    check_features,
    is_primary,
)

#: The share of runs at risk above which a candidate is undefined at that landmark (section 5).
UNDEFINED_SHARE = 0.2
# the fewest runs of each outcome, in each split, that a test takes (amendment 1, item 8): below
# it a fit has more coefficients than runs of an outcome, and a bootstrap of one or two held-out
# runs gives intervals of no meaning
MIN_PER_OUTCOME = 5

COUNT_COLUMNS = [
    "n_train",
    "n_train_failed",
    "n_held_out",
    "n_held_out_failed",
    *(f"left_out_{rule}" for rule in LEFT_OUT_RULES),
]
TEST_COLUMNS = [
    "configuration",
    "landmark",
    "candidate",
    "family",
    "primary",
    "status",
    *COUNT_COLUMNS,
    "n_undefined",
    "n_held_out_tested",
    "gain",
    "gain_low",
    "gain_high",
    "gain_upper95",
    "p_bootstrap",
    "lr_statistic",
    "lr_p",
    "auroc_full",
    "baseline_auroc",
    "baseline_low",
    "baseline_high",
    "penalised",
    "note",
]


def _risk_counts(at_k: pd.DataFrame) -> dict[str, int]:
    risk = at_k[at_k["at_risk"]]
    train, held = risk[risk["split"] == "training"], risk[risk["split"] == "held_out"]
    out = {
        "n_train": len(train),
        "n_train_failed": int(train["failed"].sum()),
        "n_held_out": len(held),
        "n_held_out_failed": int(held["failed"].sum()),
    }
    for rule in LEFT_OUT_RULES:
        out[f"left_out_{rule}"] = int((at_k["left_out"] == rule).sum())
    return out


def _fits(z_train: np.ndarray, y: np.ndarray, columns: list[list[int]]):
    """The unpenalised fits of each column set, or the penalised ones when any separates."""
    fits = [fit_logit(z_train[:, c], y) for c in columns]
    notes = "; ".join(f.separation for f in fits if f.separation)
    if notes:
        return [fit_penalised(z_train[:, c], y) for c in columns], notes
    return fits, ""


def compare_models(
    base_train: np.ndarray,
    cand_train: np.ndarray | None,
    y_train: np.ndarray,
    base_held: np.ndarray,
    cand_held: np.ndarray | None,
    y_held: np.ndarray,
    n_resamples: int = N_RESAMPLES,
) -> dict:
    """One test: M0 on the baseline (n, 5), M1 on baseline + candidate (n,), both standardised
    and fitted on the training runs, compared on the held-out runs. Without a candidate, the
    baseline's own AUROC only. Returns the :data:`TEST_COLUMNS` values it decides."""
    x_train = base_train if cand_train is None else np.column_stack([base_train, cand_train])
    x_held = base_held if cand_held is None else np.column_stack([base_held, cand_held])
    z = standardise(x_train, x_held)
    n_base = base_train.shape[1]
    kept = independent_columns(z.train[:, :n_base])
    dropped = [list(BASELINE)[j] for j in range(n_base) if j not in kept]
    note = (
        f"baseline without {', '.join(dropped)} (not recorded, constant or fixed by the others "
        "on the training runs)"
    )
    out: dict = {"note": note if dropped else ""}
    sets = [kept]
    if cand_train is not None:
        if independent_columns(z.train[:, [*kept, n_base]])[-1:] != [len(kept)]:
            return out | {"status": "redundant"}
        sets.append([*kept, n_base])
    fits, separation = _fits(z.train, y_train.astype(float), sets)
    out["penalised"] = bool(separation)
    if separation:
        out["note"] = "; ".join(filter(None, [out["note"], f"separation: {separation}"]))
    scores = np.vstack([f.score(z.held_out[:, c]) for f, c in zip(fits, sets, strict=True)])
    boot = bootstrap_aurocs(scores, y_held, stratified_counts(y_held, n_resamples))
    base_auroc = rank_auroc(scores[0], y_held)
    out |= {"status": "tested", "n_held_out_tested": len(y_held), "baseline_auroc": base_auroc}
    out["baseline_low"], out["baseline_high"] = percentile_interval(boot[0])
    if cand_train is None:
        return out
    gain_boot = boot[1] - boot[0]
    out["auroc_full"] = rank_auroc(scores[1], y_held)
    out["gain"] = out["auroc_full"] - base_auroc
    out["gain_low"], out["gain_high"] = percentile_interval(gain_boot)
    out["gain_upper95"] = float(np.percentile(gain_boot, 95))
    out["p_bootstrap"] = inversion_p(gain_boot)
    if not separation:
        out["lr_statistic"] = max(0.0, 2 * (fits[1].llf - fits[0].llf))
        out["lr_p"] = float(stats.chi2.sf(out["lr_statistic"], df=1))
    return out


def _by_split(rows: pd.DataFrame, column: str | None):
    train, held = rows[rows["split"] == "training"], rows[rows["split"] == "held_out"]

    def cand(part):
        return None if column is None else part[column].to_numpy(float)

    return (
        train[list(BASELINE)].to_numpy(float),
        cand(train),
        train["failed"].to_numpy(int),
        held[list(BASELINE)].to_numpy(float),
        cand(held),
        held["failed"].to_numpy(int),
    )


def _one_outcome(y_train: np.ndarray, y_held: np.ndarray) -> bool:
    return any(len(np.unique(y)) < 2 for y in (y_train, y_held))


def _too_few(y_train: np.ndarray, y_held: np.ndarray) -> bool:
    return any(min(int(y.sum()), int((1 - y).sum())) < MIN_PER_OUTCOME for y in (y_train, y_held))


def candidate_row(risk: pd.DataFrame, candidate: str, measured: bool, n_resamples: int) -> dict:
    """The test of ``candidate`` on the runs at risk ``risk`` of one configuration and
    landmark (status, n_undefined and the :func:`compare_models` values)."""
    if not measured:
        return {"status": "not measured"}
    undefined = ~np.isfinite(risk[candidate].to_numpy(float))
    out: dict = {"n_undefined": int(undefined.sum())}
    if undefined.mean() > UNDEFINED_SHARE:
        return out | {"status": "undefined"}
    parts = _by_split(risk[~undefined], candidate)
    if _one_outcome(parts[2], parts[5]):
        return out | {"status": "one outcome"}
    if _too_few(parts[2], parts[5]):
        return out | {"status": "too few runs"}
    return out | compare_models(*parts, n_resamples=n_resamples)


def baseline_table(features: pd.DataFrame, n_resamples: int = N_RESAMPLES) -> pd.DataFrame:
    """The baseline's own held-out AUROC with its interval per configuration and landmark, on
    every run at risk, and the counts (n at risk per split and outcome, n left out per rule)."""
    features = check_features(features)
    rows = []
    for (config, k), at_k in features.groupby(["configuration", "landmark"], sort=True):
        row = {"configuration": config, "landmark": int(k), **_risk_counts(at_k)}
        parts = _by_split(at_k[at_k["at_risk"]], None)
        if _one_outcome(parts[2], parts[5]):
            row["status"] = "one outcome"
        elif _too_few(parts[2], parts[5]):
            row["status"] = "too few runs"
        else:
            row |= compare_models(*parts, n_resamples=n_resamples)
        rows.append(row)
    columns = ["configuration", "landmark", *COUNT_COLUMNS, "status", "baseline_auroc"]
    columns += ["baseline_low", "baseline_high", "penalised", "note"]
    return pd.DataFrame(rows).reindex(columns=columns)


def landmark_table(features: pd.DataFrame, n_resamples: int = N_RESAMPLES) -> pd.DataFrame:
    """Every configuration x landmark x declared candidate's test (columns
    :data:`TEST_COLUMNS`), before multiplicity (``forecast.multiplicity.label_tests``)."""
    features = check_features(features)
    rows = []
    for config, runs in features.groupby("configuration", sort=True):
        # a candidate no run of the configuration has is not measured there, at any landmark
        measured = {
            c.name: c.name in runs and bool(np.isfinite(runs[c.name].to_numpy(float)).any())
            for c in CANDIDATES
        }
        for k, at_k in runs.groupby("landmark", sort=True):
            counts = _risk_counts(at_k)
            risk = at_k[at_k["at_risk"]]
            for c in CANDIDATES:
                row = {
                    "configuration": config,
                    "landmark": int(k),
                    "candidate": c.name,
                    "family": CANDIDATE[c.name].family,
                    "primary": is_primary(config, c.name, k),
                    **counts,
                }
                rows.append(row | candidate_row(risk, c.name, measured[c.name], n_resamples))
    table = pd.DataFrame(rows).reindex(columns=TEST_COLUMNS)
    table["penalised"] = table["penalised"].astype(object).fillna(False).astype(bool)
    table["note"] = table["note"].astype(object).fillna("")
    return table
