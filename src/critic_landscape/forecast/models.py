"""The landmark study's logistic models: standardising, the unpenalised statsmodels fit with its
separation verdict, and the L2-penalised scikit-learn fit that replaces it under separation
(docs/forecast_protocol.md section 6).

statsmodels and scikit-learn are the protocol's named tools, so the study uses them rather than
the diagnosis's own IRLS fit (``diagnosis.logit``): the study's claims rest on what they report.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

# statsmodels' summary flags quasi-separation when more than this share of the training runs
# is fitted within 1e-4 of its outcome; the same test here, on the public fitted values
QUASI_SHARE = 0.1
QUASI_TOLERANCE = 1e-4
# a column whose training standard deviation is below this (after centring) carries nothing
CONSTANT_TOL = 1e-12


@dataclass(frozen=True)
class Standardised:
    """Columns standardised on the training runs: ``train`` (n, p), ``held_out`` (m, p)."""

    train: np.ndarray
    held_out: np.ndarray
    constant: np.ndarray  # (p,) bool: columns constant on the training runs (left at 0)


def standardise(train: np.ndarray, held_out: np.ndarray) -> Standardised:
    """Centre and scale each column by the training runs' mean and standard deviation."""
    mean = train.mean(axis=0)
    std = train.std(axis=0)
    constant = std <= CONSTANT_TOL * np.maximum(1.0, np.abs(mean))
    scale = np.where(constant, 1.0, std)
    z_train = np.where(constant, 0.0, (train - mean) / scale)
    z_held = np.where(constant, 0.0, (held_out - mean) / scale)
    return Standardised(z_train, z_held, constant)


def independent_columns(x: np.ndarray) -> list[int]:
    """The columns of ``x`` (n, p) kept in order when each must raise the rank of the design
    with an intercept: drops constant columns and exact linear combinations of earlier ones
    (at landmark 1 the mean episode length is the first episode's)."""
    kept: list[int] = []
    design = np.ones((len(x), 1))
    for j in range(x.shape[1]):
        trial = np.column_stack([design, x[:, j]])
        if np.linalg.matrix_rank(trial) == trial.shape[1]:
            kept.append(j)
            design = trial
    return kept


@dataclass(frozen=True)
class Fit:
    """A fitted logistic model: coefficients (intercept first), its log-likelihood on the
    training runs (NaN when penalised), and the separation note ('' when none)."""

    params: np.ndarray
    llf: float
    separation: str

    def score(self, x: np.ndarray) -> np.ndarray:
        """The linear predictor on ``x`` (m, p): monotone in the fitted probability."""
        return self.params[0] + x @ self.params[1:]


def fit_logit(x: np.ndarray, y: np.ndarray) -> Fit:
    """Unpenalised maximum-likelihood logistic regression of ``y`` on ``x`` (n, p) with an
    intercept (statsmodels ``Logit``, Newton). ``separation`` names what statsmodels reported:
    its ``PerfectSeparationError`` or warning, a fit that failed to converge (its symptom of
    separation here), a singular Hessian, or quasi-separation by its summary's test."""
    import statsmodels.api as sm
    from statsmodels.tools.sm_exceptions import (
        ConvergenceWarning,
        HessianInversionWarning,
        PerfectSeparationError,
        PerfectSeparationWarning,
    )

    design = np.column_stack([np.ones(len(y)), x])
    notes = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result = sm.Logit(y, design).fit(disp=0)
        except PerfectSeparationError as err:
            return Fit(np.full(design.shape[1], np.nan), np.nan, f"perfect separation ({err})")
        except np.linalg.LinAlgError:
            return Fit(np.full(design.shape[1], np.nan), np.nan, "singular Hessian (separation)")
    for w in caught:
        if issubclass(w.category, PerfectSeparationWarning):
            notes.append("perfect separation")
        elif issubclass(w.category, ConvergenceWarning):
            notes.append("the fit did not converge (separation)")
        elif issubclass(w.category, HessianInversionWarning):
            notes.append("singular Hessian (separation)")
    close = np.abs(y - result.predict(design)) < QUASI_TOLERANCE
    if close.mean() > QUASI_SHARE:
        notes.append(f"quasi-separation: {close.mean():.2f} of the runs predicted exactly")
    return Fit(np.asarray(result.params), float(result.llf), "; ".join(dict.fromkeys(notes)))


def fit_penalised(x: np.ndarray, y: np.ndarray) -> Fit:
    """L2-penalised logistic regression (scikit-learn ``LogisticRegression``, C = 1, the
    intercept unpenalised) on standardised ``x`` (n, p); its log-likelihood is not reported.
    Newton-Cholesky: the same optimum as the default L-BFGS, found in a tenth of its time."""
    from sklearn.linear_model import LogisticRegression

    model = LogisticRegression(C=1.0, solver="newton-cholesky", max_iter=1000).fit(x, y)
    params = np.concatenate([model.intercept_, model.coef_[0]])
    return Fit(params, np.nan, "")
