"""What went wrong first in each held-out run (docs/forecast_protocol.md section 8).

The thresholds come from the converged training runs at risk at the same landmark. A held-out
run is classified by the first landmark (the table's landmarks in order) at which one rule
holds, the rules checked in order:

1. unstable update: the feature part's abscissa above the thresholds' 95th percentile, or the
   run has diverged (``left_out == "diverged"``);
2. critic failure: the direction agreement below 0.5 and below the 5th percentile;
3. actor failure: the agreement at least 0.5, and the region-of-attraction share not above its
   value at the run's previous landmark and below the median (so never at the first landmark,
   which has no previous one).

A rule whose measurement is missing (NaN, or a run not at risk) does not hold. The same rules
run on the converged held-out runs, so that a class every run falls into shows as such.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from critic_landscape.forecast.schema import check_features

UNSTABLE, CRITIC, ACTOR, NONE = "unstable update", "critic failure", "actor failure", "none"
CLASSES: tuple[str, ...] = (UNSTABLE, CRITIC, ACTOR, NONE)
#: The measurements the rules read.
RULE_COLUMNS = ("td_feature_abscissa", "truth_direction_agreement", "roa_share")
AGREEMENT_FLOOR = 0.5

ATTRIBUTION_COLUMNS = [
    "configuration",
    "class",
    *(
        f"{o}_{s}"
        for o in ("failed", "converged")
        for s in ("n", "first_median", "first_min", "first_max")
    ),
    "not_measured",
]


def _with_rule_columns(features: pd.DataFrame) -> pd.DataFrame:
    out = check_features(features)
    for name in RULE_COLUMNS:
        if name not in out:
            out[name] = np.nan
    return out


def thresholds(features: pd.DataFrame) -> pd.DataFrame:
    """Per (configuration, landmark): the converged training runs' 95th percentile of the
    feature abscissa, 5th percentile of the agreement and median of the ROA share (runs at
    risk with the value; NaN where none has it)."""
    runs = _with_rule_columns(features)
    ref = runs[(runs["split"] == "training") & (runs["failed"] == 0) & runs["at_risk"]]
    grouped = ref.groupby(["configuration", "landmark"])
    return pd.DataFrame(
        {
            "abscissa_q95": grouped["td_feature_abscissa"].quantile(0.95),
            "agreement_q05": grouped["truth_direction_agreement"].quantile(0.05),
            "roa_median": grouped["roa_share"].median(),
        }
    )


def rule_table(features: pd.DataFrame) -> pd.DataFrame:
    """Every held-out row with the three rules' verdicts (``unstable``, ``critic``, ``actor``)
    at its landmark."""
    runs = _with_rule_columns(features).sort_values(["configuration", "seed", "landmark"])
    runs = runs.join(thresholds(features), on=["configuration", "landmark"])
    risk = runs["at_risk"]
    roa = runs["roa_share"].where(risk)
    previous = roa.groupby([runs["configuration"], runs["seed"]]).shift(1)
    agreement = runs["truth_direction_agreement"].where(risk)
    runs["unstable"] = (runs["left_out"] == "diverged") | (
        risk & (runs["td_feature_abscissa"] > runs["abscissa_q95"])
    )
    runs["critic"] = (agreement < AGREEMENT_FLOOR) & (agreement < runs["agreement_q05"])
    runs["actor"] = (agreement >= AGREEMENT_FLOOR) & (roa <= previous) & (roa < runs["roa_median"])
    return runs[runs["split"] == "held_out"]


def classify_runs(features: pd.DataFrame) -> pd.DataFrame:
    """One row per held-out run: configuration, seed, failed, ``class`` (:data:`CLASSES`) and
    ``episode``, the first landmark at which its class's rule held (NaN for "none")."""
    rules = rule_table(features)  # sorted by landmark within each run
    keys = ["configuration", "seed"]
    rules["class"] = np.select(
        [rules["unstable"], rules["critic"], rules["actor"]], list(CLASSES[:3]), default=""
    )
    hits = rules[rules["class"] != ""].groupby(keys)[["class", "landmark"]].first()
    runs = rules.groupby(keys)[["failed"]].first().join(hits)
    runs["class"] = runs["class"].fillna(NONE)
    runs["episode"] = runs["landmark"].astype(float)
    return runs.reset_index()[["configuration", "seed", "failed", "class", "episode"]]


def attribution_table(features: pd.DataFrame) -> pd.DataFrame:
    """The counts of each class per configuration, failed and converged held-out runs side by
    side, with each class's first episode (median, min, max); ``not_measured`` names the rule
    measurements that no run of the configuration has."""
    runs = check_features(features)
    classified = classify_runs(runs)
    rows = []
    for config, part in classified.groupby("configuration", sort=True):
        mine = runs[runs["configuration"] == config]
        missing = [
            c
            for c in RULE_COLUMNS
            if c not in mine or not np.isfinite(mine[c].to_numpy(float)).any()
        ]
        for cls in CLASSES:
            row: dict = {"configuration": config, "class": cls, "not_measured": ", ".join(missing)}
            for outcome, flag in (("failed", 1), ("converged", 0)):
                episodes = part.loc[(part["failed"] == flag) & (part["class"] == cls), "episode"]
                row[f"{outcome}_n"] = len(episodes)
                finite = episodes.dropna()
                stats = (
                    (finite.median(), finite.min(), finite.max()) if len(finite) else (np.nan,) * 3
                )
                for name, value in zip(
                    ("first_median", "first_min", "first_max"), stats, strict=True
                ):
                    row[f"{outcome}_{name}"] = value
            rows.append(row)
    return pd.DataFrame(rows, columns=ATTRIBUTION_COLUMNS)
