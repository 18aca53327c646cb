"""The landmark study's features table: its columns, the candidates and the primary endpoints.

The one home of the contract between the per-run feature extraction and the statistics
(docs/forecast_protocol.md sections 3-7). The table has one row per (configuration, seed,
landmark); a run not at risk at a landmark keeps its row, with ``at_risk`` False and the rule
that left it out in ``left_out``. A candidate column that is absent was not measured for that
table; a NaN is a value undefined for that run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from critic_landscape import CriticLandscapeError

#: The key columns and their meaning.
KEYS: dict[str, str] = {
    "configuration": "the configuration's id (C1 ... C6)",
    "seed": "the run's seed",
    "split": "'training' (thresholds, fitted models) or 'held_out' (evaluation only)",
    "failed": "the outcome: 1 = the event (failed or diverged), 0 = converged",
    "landmark": "the landmark episode k",
    "at_risk": "whether the run is still at risk at the end of episode k",
    "left_out": "'' when at risk, else the rule that left it out",
}
SPLITS: tuple[str, ...] = ("training", "held_out")
#: The at-risk rules (protocol section 3): diverged by k; balanced by k (cart-pole); weights not
#: finite or beyond ``weight_limit`` at k (spacecraft).
LEFT_OUT_RULES: tuple[str, ...] = ("diverged", "balanced", "weights")

#: The baseline's five numbers (protocol section 4), in the order the model takes them.
BASELINE: dict[str, str] = {
    "log_mean_length": "log of the mean episode length over episodes 1..k (steps)",
    "log_length": "log of the length of episode k (steps)",
    "return_so_far": "the sum of the reinforcement signal over episodes 1..k",
    "log_critic_norm": "log of the critic's weight norm at the end of episode k",
    "log_actor_norm": "log of the actor's weight norm at the end of episode k",
}

FAMILIES: tuple[str, ...] = ("landscape", "td_spectrum", "truth", "actor")


@dataclass(frozen=True)
class Candidate:
    """One candidate predictor: its column, family and the noun phrase the sentences use."""

    name: str
    family: str
    description: str


def _landscape_candidates() -> list[Candidate]:
    batches = {"probe": "the probe", "onpolicy": "the on-policy probe"}
    planes = {"random": "random plane", "pca": "PCA plane"}
    indices = {"sharpness": "sharpness", "basin": "basin fraction", "log_kappa": "log kappa"}
    return [
        Candidate(f"{b}_{p}_{i}", "landscape", f"the critic's {i_text} on {b_text}'s {p_text}")
        for b, b_text in batches.items()
        for p, p_text in planes.items()
        for i, i_text in indices.items()
    ]


CANDIDATES: tuple[Candidate, ...] = (
    *_landscape_candidates(),
    Candidate("td_feature_abscissa", "td_spectrum", "the TD update's feature-part abscissa"),
    Candidate("td_curvature_abscissa", "td_spectrum", "the TD update's curvature-part abscissa"),
    Candidate("td_relative_abscissa", "td_spectrum", "the TD update's relative abscissa"),
    Candidate("td_step_radius", "td_spectrum", "the TD update's step spectral radius"),
    Candidate(
        "truth_spearman", "truth", "the Spearman correlation of the critic's J and the true Q"
    ),
    Candidate("truth_rel_rmse", "truth", "the critic's relative RMSE against the true Q"),
    Candidate(
        "truth_direction_agreement",
        "truth",
        "the actor update's direction agreement with the truth",
    ),
    Candidate("truth_gradient_cosine", "truth", "the cosine of dJ/du and the true dQ/du"),
    Candidate("roa_share", "actor", "the actor's region-of-attraction share"),
    Candidate("closed_loop_radius", "actor", "the closed loop's spectral radius"),
)
CANDIDATE: dict[str, Candidate] = {c.name: c for c in CANDIDATES}

#: The primary endpoint per configuration (protocol section 7): (candidate, landmark).
PRIMARY: dict[str, tuple[str, int]] = {
    "C1": ("truth_direction_agreement", 3),
    "C2": ("truth_direction_agreement", 3),
    **{c: ("td_feature_abscissa", 1) for c in ("C3", "C4", "C5", "C6")},
}
#: The system of each configuration: Holm's family of its primary endpoint.
SYSTEM: dict[str, str] = {"C1": "cartpole", "C2": "cartpole"} | {
    c: "spacecraft" for c in ("C3", "C4", "C5", "C6")
}


def is_primary(configuration: str, candidate: str, landmark: int) -> bool:
    """Whether (configuration, candidate, landmark) is its configuration's primary endpoint."""
    return PRIMARY.get(configuration) == (candidate, int(landmark))


def measured_candidates(features: pd.DataFrame) -> list[str]:
    """The declared candidates that ``features`` has a column for, in declaration order."""
    return [c.name for c in CANDIDATES if c.name in features.columns]


def check_features(features: pd.DataFrame) -> pd.DataFrame:
    """``features`` checked against the contract (keys, baseline, types, one row per run and
    landmark, at-risk consistent with left_out); returns it with the key columns' types set.
    Raises CriticLandscapeError naming the first problem."""
    missing = [c for c in (*KEYS, *BASELINE) if c not in features.columns]
    if missing:
        raise CriticLandscapeError(f"features table lacks the columns {missing}")
    unknown = [c for c in features.columns if c not in (*KEYS, *BASELINE, *CANDIDATE)]
    if unknown:
        raise CriticLandscapeError(f"features table has undeclared columns {unknown}")
    out = features.copy()
    out["configuration"] = out["configuration"].astype(str)
    out["seed"] = out["seed"].astype(int)
    out["landmark"] = out["landmark"].astype(int)
    out["left_out"] = out["left_out"].fillna("").astype(str)
    bad_split = sorted(set(out["split"]) - set(SPLITS))
    if bad_split:
        raise CriticLandscapeError(f"features table: split values {bad_split} not in {SPLITS}")
    if not set(np.unique(out["failed"])) <= {0, 1}:
        raise CriticLandscapeError("features table: failed must be 0 or 1")
    out["failed"] = out["failed"].astype(int)
    bad_rule = sorted(set(out["left_out"]) - {"", *LEFT_OUT_RULES})
    if bad_rule:
        raise CriticLandscapeError(
            f"features table: left_out values {bad_rule} not in {LEFT_OUT_RULES}"
        )
    out["at_risk"] = out["at_risk"].astype(bool)
    if (out["at_risk"] != (out["left_out"] == "")).any():
        raise CriticLandscapeError("features table: at_risk must hold exactly where left_out is ''")
    if out.duplicated(["configuration", "seed", "landmark"]).any():
        raise CriticLandscapeError(
            "features table: more than one row per configuration, seed, landmark"
        )
    per_run = out.groupby(["configuration", "seed"])[["split", "failed"]].nunique()
    if (per_run > 1).any().any():
        raise CriticLandscapeError(
            "features table: a run's split or outcome differs between landmarks"
        )
    for name in (*BASELINE, *measured_candidates(out)):
        out[name] = pd.to_numeric(out[name], errors="raise").astype(float)
    # a baseline number a configuration's runs do not record at all (the spacecraft's return)
    # is a constant 0 there, which every fit leaves out (amendment 1, item 3)
    for name in BASELINE:
        absent = out.groupby("configuration")[name].transform(lambda v: v.isna().all())
        out.loc[absent, name] = 0.0
    at_risk = out.loc[out["at_risk"], list(BASELINE)]
    if not np.isfinite(at_risk.to_numpy()).all():
        bad = at_risk.columns[~np.isfinite(at_risk.to_numpy()).all(axis=0)].tolist()
        raise CriticLandscapeError(f"features table: baseline {bad} not finite for a run at risk")
    return out
