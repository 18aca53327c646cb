"""Logistic regression of a run's outcome on a landscape index, adjusted for how it was measured.

An index can separate converged from failed runs because of the batch it is measured on (its
length), where the centre sits (a centre far from stationary is sharp on a small circle:
Sharp ~ |grad L| eps + 1/2 lambda eps^2) or how large the grid is, rather than because of the
geometry. :func:`regression_table` fits, per system x batch x projection x episode x index,

    logit P(converged) = b0 + b z(index) + c1 z(log n_samples) + c2 z(log |grad L(w_c)|)
                         + c3 z(log h),

z the standardization over the group's runs (mean 0, sample sd 1), h the smaller grid
half-extent, and reports b (log-odds per standard deviation of the index) with its Wald
interval, beside the same model without covariates. docs/statistics.md, "The regression".

The fit is Newton-Raphson on the log-likelihood (IRLS) with step halving
(:func:`logit_fit`), written out in numpy rather than taken from statsmodels: the analysis
jobs import numpy, pandas and scipy.stats only, the models have at most 5 parameters and a
few hundred runs, and what needs care here is the case statsmodels reports by a warning or an
exception, separation. Perfectly (or quasi-perfectly) separated outcomes have no maximum
likelihood estimate: the coefficients grow without bound. That is detected (a fitted
probability within exp(-``eta_limit``) of 0 or 1 whose linear predictor points along a
direction that separates the outcomes) and reported as a named note, the coefficient NaN.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats as sps

from critic_landscape import CriticLandscapeError
from critic_landscape.diagnosis.separation import order_rows
from critic_landscape.files.markdown import escape, format_number, interval, markdown_table

#: The covariates of the adjusted model, as (column, source column(s)).
COVARIATE_TERMS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("log_n_samples", ("n_samples",)),
    ("log_center_gradient_norm", ("center_gradient_norm",)),
    ("log_half_extent", ("half_extent_alpha", "half_extent_beta")),
)
#: Columns of :func:`regression_table`, in order.
REGRESSION_COLUMNS: tuple[str, ...] = (
    "system",
    "batch",
    "projection",
    "episode",
    "index",
    "n",
    "n_converged",
    "n_failed",
    "coef",
    "se",
    "ci_low",
    "ci_high",
    "p_wald",
    "coef_unadjusted",
    "ci_low_unadjusted",
    "ci_high_unadjusted",
    "covariates_used",
    "covariates_missing",
    "covariates_constant",
    "covariates_collinear",
    "confidence",
    "reason",
    "note",
)
# a group needs this many runs of each outcome for a logit to mean anything
_MIN_PER_OUTCOME = 2


def _expit(eta: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * eta))  # overflow-free logistic function


def _loglik(eta: np.ndarray, y: np.ndarray) -> float:
    # sum y eta - log(1 + e^eta), written so that neither term overflows
    return float(np.sum(y * eta - np.logaddexp(0.0, eta)))


def logit_fit(
    X: np.ndarray,
    y: np.ndarray,
    max_iter: int = 100,
    tol: float = 1e-10,
    eta_limit: float = 20.0,
) -> dict[str, Any]:
    """Maximum-likelihood logistic regression of y (n,) in {0, 1} on X (n, p), intercept included.

    Newton-Raphson (IRLS) from 0 with step halving, until the log-likelihood gains less than
    ``tol`` (relative). Returns ``coef`` (p,), ``se`` (p,) from the inverse observed
    information (X^T W X)^-1, ``cov`` (p, p), ``loglik``, ``iterations``, ``converged`` and
    ``separation``: ``""``, or a note naming complete or quasi-complete separation, in which
    case the MLE does not exist and ``coef``/``se`` are NaN. Refuses a rank-deficient X.
    """
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float).ravel()
    if X.ndim != 2 or X.shape[0] != y.size:
        raise CriticLandscapeError(f"X must be (n, p) with n = {y.size}, got {X.shape}")
    if not np.all(np.isin(y, (0.0, 1.0))):
        raise CriticLandscapeError("y must hold 0/1 outcomes")
    if not np.all(np.isfinite(X)):
        raise CriticLandscapeError("X has non-finite values")
    n, p = X.shape
    if np.linalg.matrix_rank(X) < p:
        raise CriticLandscapeError(f"design matrix of rank < {p}: collinear columns")
    beta = np.zeros(p)
    ll = _loglik(X @ beta, y)
    converged, iterations = False, 0
    while iterations < max_iter:
        iterations += 1
        eta = X @ beta
        mu = _expit(eta)
        w = mu * (1.0 - mu)
        info = X.T @ (X * w[:, None])
        try:
            step = np.linalg.solve(info, X.T @ (y - mu))
        except np.linalg.LinAlgError:
            break  # the weights underflowed: separation, decided below
        t, new_ll = 1.0, _loglik(X @ (beta + step), y)
        while new_ll < ll and t > 1e-10:  # step halving: the log-likelihood never decreases
            t *= 0.5
            new_ll = _loglik(X @ (beta + t * step), y)
        beta = beta + t * step
        gain, ll = new_ll - ll, new_ll
        if abs(gain) <= tol * (abs(ll) + tol):
            converged = True
            break
    eta = X @ beta
    out: dict[str, Any] = {
        "coef": beta,
        "loglik": ll,
        "iterations": iterations,
        "converged": converged,
        "separation": "",
    }
    extreme = np.abs(eta) > eta_limit
    if extreme.any():
        # the coefficients grew along a direction d; the outcomes are separated along it when
        # every run is on its outcome's side: (2y - 1) x.d >= 0, up to rounding
        d = beta / np.linalg.norm(beta)
        side = (2.0 * y - 1.0) * (X @ d)
        scale = np.linalg.norm(X, axis=1) * 1e-8
        if np.all(side >= -scale):
            complete = bool(np.all(side > scale))
            kind = "complete" if complete else "quasi-complete"
            out["separation"] = (
                f"{kind} separation: {int(extreme.sum())} of {n} runs fitted with probability "
                f"within exp(-{eta_limit:g}) of their outcome; the maximum likelihood estimate "
                "does not exist (the coefficients grow without bound)"
            )
            out.update(coef=np.full(p, np.nan), se=np.full(p, np.nan), cov=np.full((p, p), np.nan))
            return out
    mu = _expit(eta)
    info = X.T @ (X * (mu * (1.0 - mu))[:, None])
    cov = np.linalg.inv(info)
    out.update(cov=cov, se=np.sqrt(np.clip(np.diag(cov), 0.0, None)))
    return out


def separates(x: np.ndarray, y: np.ndarray) -> bool:
    """Whether x (n,) alone puts every run of one outcome (y = 1) above, or below, every run of
    the other (ties allowed): the one-variable case of separation."""
    a, b = x[y == 1], x[y == 0]
    return bool(a.size and b.size and (a.min() >= b.max() or a.max() <= b.min()))


def _standardize(v: np.ndarray) -> np.ndarray:
    return (v - v.mean()) / v.std(ddof=1)


def _covariate(grp: pd.DataFrame, sources: tuple[str, ...]) -> tuple[np.ndarray, str]:
    """log of the covariate (n,), or NaNs and why it cannot be used (named)."""
    missing = [c for c in sources if c not in grp.columns or grp[c].isna().any()]
    if missing:
        counts = [
            f"{c} ({int(grp[c].isna().sum()) if c in grp.columns else len(grp)} of {len(grp)} "
            "runs lack it)"
            for c in missing
        ]
        return np.full(len(grp), np.nan), ", ".join(counts)
    values = np.min(np.column_stack([grp[c].to_numpy(float) for c in sources]), axis=1)
    if np.any(values <= 0):
        return np.full(len(grp), np.nan), f"{'/'.join(sources)} (not positive: no log)"
    return np.log(values), ""


def _fit_row(z: np.ndarray, y: np.ndarray, covs: list[np.ndarray], conf: float) -> dict[str, Any]:
    X = np.column_stack([np.ones(z.size), z, *covs])
    fit = logit_fit(X, y)
    q = sps.norm.ppf(0.5 + conf / 2.0)
    b, se = float(fit["coef"][1]), float(fit["se"][1])
    note = fit["separation"]
    if not fit["converged"] and not note:
        note = f"Newton-Raphson did not converge in {fit['iterations']} iterations"
    return {
        "coef": b,
        "se": se,
        "ci_low": b - q * se,
        "ci_high": b + q * se,
        "p_wald": float(2.0 * sps.norm.sf(abs(b / se))) if se > 0 else math.nan,
        "note": note,
    }


def regression_row(grp: pd.DataFrame, index: str, confidence: float = 0.95) -> dict[str, Any]:
    """The logit of ``converged`` on z(``index``) and the covariates in one group of runs.

    grp: rows of :func:`critic_landscape.diagnosis.index_table.diagnosis_frame` (one system,
    batch, projection, episode). Runs whose index is NaN are left out. A covariate that some
    run lacks (or that is not positive) is left out of the model and named in
    ``covariates_missing``; one constant over the runs (a matched batch's length, a shared
    grid extent) in ``covariates_constant``; one collinear with those before it in
    ``covariates_collinear``.
    """
    grp = grp[np.isfinite(grp[index].to_numpy(float))]
    y = grp["converged"].to_numpy(float)
    n1, n0 = int(y.sum()), int(y.size - y.sum())
    row: dict[str, Any] = {"n": int(y.size), "n_converged": n1, "n_failed": n0}
    row.update({k: math.nan for k in ("coef", "se", "ci_low", "ci_high", "p_wald")})
    row.update(coef_unadjusted=math.nan, ci_low_unadjusted=math.nan, ci_high_unadjusted=math.nan)
    row.update(covariates_used="", covariates_missing="", covariates_constant="")
    row.update(covariates_collinear="", confidence=confidence, reason="", note="")
    if min(n1, n0) < _MIN_PER_OUTCOME:
        row["reason"] = (
            f"{n1} converged and {n0} failed runs with a finite {index}: a logit needs "
            f"{_MIN_PER_OUTCOME} of each"
        )
        return row
    x = grp[index].to_numpy(float)
    if np.all(x == x[0]):
        row["reason"] = f"{index} is the same in every run: no coefficient"
        return row
    z = _standardize(x)
    used, covs, missing, constant, collinear = [], [], [], [], []
    for name, sources in COVARIATE_TERMS:
        v, why = _covariate(grp, sources)
        if why:
            missing.append(why)
        elif np.ptp(v) <= 1e-12 * max(1.0, float(np.max(np.abs(v)))):
            constant.append(name)
        else:
            trial = np.column_stack([np.ones(z.size), z, *covs, _standardize(v)])
            if np.linalg.matrix_rank(trial) < trial.shape[1]:
                collinear.append(name)
            else:
                used.append(name)
                covs.append(_standardize(v))
    row.update(
        covariates_used=", ".join(used),
        covariates_missing="; ".join(missing),
        covariates_constant=", ".join(constant),
        covariates_collinear=", ".join(collinear),
    )
    if y.size <= len(used) + 3:
        row["reason"] = f"{y.size} runs for {len(used) + 2} parameters: too few for a fit"
        return row
    alone = _fit_row(z, y, [], confidence)
    row.update(
        coef_unadjusted=alone["coef"],
        ci_low_unadjusted=alone["ci_low"],
        ci_high_unadjusted=alone["ci_high"],
    )
    adjusted = _fit_row(z, y, covs, confidence)
    if adjusted["note"] and "separation" in adjusted["note"]:
        # name the terms that separate the outcomes on their own (the own batch's length does)
        alone_sep = [name for name, v in zip(used, covs, strict=True) if separates(v, y)]
        if separates(z, y):
            alone_sep.insert(0, index)
        if alone_sep:
            adjusted["note"] += f"; separated by {', '.join(alone_sep)} alone"
    notes = [f"adjusted: {adjusted['note']}" if adjusted["note"] else ""]
    notes.append(f"unadjusted: {alone['note']}" if alone["note"] else "")
    row.update({k: adjusted[k] for k in ("coef", "se", "ci_low", "ci_high", "p_wald")})
    row["note"] = "; ".join(n for n in notes if n)
    return row


def regression_table(
    frame: pd.DataFrame, names: Sequence[str], confidence: float = 0.95
) -> pd.DataFrame:
    """:func:`regression_row` per system x batch x projection x episode x index of ``frame``.

    frame: :func:`critic_landscape.diagnosis.index_table.diagnosis_frame`. Columns
    :data:`REGRESSION_COLUMNS`; ``coef`` is the index's standardized log-odds coefficient
    with the covariates, ``coef_unadjusted`` without them.
    """
    unknown = [n for n in names if n not in frame.columns]
    if unknown:
        raise CriticLandscapeError(f"regression: frame lacks column(s) {', '.join(unknown)}")
    rows = []
    for (system, batch, projection, episode), grp in frame.groupby(
        ["system", "batch", "projection", "episode"], sort=True
    ):
        for name in names:
            rows.append(
                {
                    "system": system,
                    "batch": batch,
                    "projection": projection,
                    "episode": episode,
                    "index": name,
                    **regression_row(grp, name, confidence),
                }
            )
    out = pd.DataFrame(rows, columns=list(REGRESSION_COLUMNS))
    if out.empty:
        return out
    return order_rows(out, names).reset_index(drop=True)


def regression_markdown(reg: pd.DataFrame) -> str:
    """The :func:`regression_table` as GitHub markdown (coefficients to 3 decimals)."""
    conf = int(100 * float(reg["confidence"].iloc[0])) if len(reg) else 95
    intro = (
        "Logistic regression of the outcome (1 = converged) on the standardized index, per "
        "system, batch, plane and snapshot: `coef` is the change in log-odds of convergence "
        "per standard deviation of the index, adjusted for the covariates used (each "
        "standardized: log batch length, log centre-gradient norm, log grid half-extent), "
        f"with its {conf} % Wald interval; `unadjusted` is the same without covariates. A "
        "covariate missing from the records, constant over the runs or collinear is named, "
        "not used. Separated outcomes have no estimate and say so (docs/statistics.md, "
        '"The regression").'
    )
    header = [
        *("system", "index", "batch", "projection", "episode", "n (conv/fail)"),
        *("coef", "interval", "unadjusted", "interval", "covariates used", "not used", "note"),
    ]
    align = ["---"] * 6 + ["---:", "---", "---:"] + ["---"] * 4
    rows = []
    for _, r in reg.iterrows():
        not_used = "; ".join(
            f"{label}: {r[col]}"
            for label, col in (
                ("missing", "covariates_missing"),
                ("constant", "covariates_constant"),
                ("collinear", "covariates_collinear"),
            )
            if r[col]
        )
        cells = [
            *(r[k] for k in ("system", "index", "batch", "projection", "episode")),
            f"{r['n']} ({r['n_converged']}/{r['n_failed']})",
            format_number(r["coef"]),
            interval(r["ci_low"], r["ci_high"]),
            format_number(r["coef_unadjusted"]),
            interval(r["ci_low_unadjusted"], r["ci_high_unadjusted"]),
            r["covariates_used"] or "none",
            not_used,
            r["reason"] or r["note"],
        ]
        rows.append([escape(c) for c in cells])
    lines = [intro, "", *markdown_table(header, rows, align, empty="(no groups)")]
    return "\n".join(lines) + "\n"
