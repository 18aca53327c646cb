"""The diagnosis: does a landscape index tell a run's outcome, on every batch and snapshot?

A run's own-batch landscape is measured on its reference episode, whose length is the outcome (a
converged cart-pole run's episode balances 6000 steps, a failed run's lasts a few), so an AUROC
on the own batch may be batch size, not geometry. The matched batch (the last k steps of the
episode, k the same for every run) and the probe batch (fixed transitions no run produced, the
same for every run of a system) take that away; the early snapshots ask whether a landscape
taken before the outcomes split predicts them. docs/statistics.md, "The diagnosis".

- :func:`diagnosis_frame`: one row per system x seed x batch x projection x episode, each run's
  outcome joined from its evaluation JSON (:func:`~critic_landscape.analysis.representatives.run_outcome`),
  the indices and the covariates (:data:`COVARIATES`); a covariate a record lacks is NaN and
  named in ``covariates_missing``.
- :func:`diagnosis_table`: per system x index x batch x projection x episode, the AUROC of
  :func:`~critic_landscape.diagnosis.separation.auroc_test`, Holm over the whole table
  (:func:`~critic_landscape.analysis.bootstrap.holm`).
- :func:`write_diagnosis`: the files ``diagnosis.{csv,md}`` (the AUROC table of kind
  ``diagnosis``, :mod:`critic_landscape.diagnosis.auroc_table`) and
  ``diagnosis_regression.{csv,md}`` (the regression: :mod:`critic_landscape.diagnosis.logit`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.job_json import iter_json_files, read_json_files
from critic_landscape.analysis.representatives import run_outcome
from critic_landscape.diagnosis.auroc_table import (
    auroc_markdown,
    auroc_schema,
    with_holm,
    write_auroc_table,
)
from critic_landscape.diagnosis.logit import regression_markdown, regression_table
from critic_landscape.diagnosis.separation import BATCHES, order_rows, outcome_auroc
from critic_landscape.files.io import write_csv, write_text

#: The indices the diagnosis tests: the grid fractions, not the plane-unit areas, so that
#: basins compare across runs whose paths (and so grid extents) differ.
DIAGNOSIS_INDICES: tuple[str, ...] = (
    "sharpness",
    "basin_area_fraction",
    "basin_area_connected_fraction",
    "log_kappa",
    "plane_log_kappa",
)
#: The covariates each indices JSON carries (the comparable-landscapes contract):
#: ``n_samples`` (batch length), ``center_gradient_norm`` (|grad L(w_centre)| in the full
#: weight space, loss units per weight unit) and the grid half-extents (plane units).
COVARIATES: tuple[str, ...] = (
    "n_samples",
    "center_gradient_norm",
    "half_extent_alpha",
    "half_extent_beta",
)
_KEYS = ("system", "seed", "batch", "projection", "episode")


def _number(value: Any) -> float:
    if value is None or isinstance(value, bool):
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _undefined_reason(record: Mapping[str, Any], name: str) -> str:
    # the index's own reason, else the record's (a batch longer than the episode, an early
    # episode beyond the run: every index undefined for one reason), else that it is absent
    reasons = record.get("reasons") or {}
    if isinstance(reasons, Mapping):
        if reasons.get(name):
            return str(reasons[name])
        other = [str(v) for k, v in reasons.items() if v and k not in DIAGNOSIS_INDICES]
        if other:
            return "; ".join(sorted(set(other)))
    elif isinstance(reasons, str) and reasons:
        return reasons
    return "" if name in record else f"the record has no {name!r}"


def diagnosis_frame(
    evaluations: Sequence[Mapping[str, Any]],
    indices: Iterable[Mapping[str, Any]],
    names: Sequence[str] = DIAGNOSIS_INDICES,
) -> pd.DataFrame:
    """One row per system x seed x batch x projection x episode of the indices JSON files.

    evaluations: evaluation JSON files (one per run); indices: indices JSON files of any batch,
    read once (a generator streams them: a 1,000-seed diagnosis need not hold them all)
    (``batch`` absent = ``own``). Columns: the keys, ``converged`` (0/1, the outcome rule of
    :func:`~critic_landscape.analysis.representatives.run_outcome`), each index of ``names``
    (None or absent -> NaN, its reason in ``reason_<index>``), the :data:`COVARIATES`
    (absent -> NaN), ``covariates_missing`` (the names of the covariates the record lacks,
    comma-separated, empty when it has all). A record without an evaluation JSON, an
    unknown batch or a duplicate key is refused by name.
    """
    runs = {(str(r["system"]), int(r["seed"])): r for r in evaluations}
    rows = []
    for rec in indices:
        for key in ("system", "seed", "projection", "episode"):
            if key not in rec:
                raise CriticLandscapeError(f"an indices JSON lacks {key!r}: {sorted(rec)[:8]}")
        system, seed = str(rec["system"]), int(rec["seed"])
        if (system, seed) not in runs:
            raise CriticLandscapeError(f"indices of {system} seed {seed} have no evaluation JSON")
        batch = str(rec.get("batch") or "own")
        if batch not in BATCHES:
            raise CriticLandscapeError(
                f"indices of {system} seed {seed}: unknown batch {batch!r} (known: {', '.join(BATCHES)})"
            )
        row: dict[str, Any] = {
            "system": system,
            "seed": seed,
            "batch": batch,
            "projection": str(rec["projection"]),
            "episode": str(rec["episode"]),
            "converged": int(run_outcome(runs[(system, seed)]) == "converged"),
        }
        for name in names:
            row[name] = _number(rec.get(name))
            row[f"reason_{name}"] = _undefined_reason(rec, name) if math.isnan(row[name]) else ""
        for name in COVARIATES:
            row[name] = _number(rec.get(name))
        row["covariates_missing"] = ", ".join(c for c in COVARIATES if rec.get(c) is None)
        rows.append(row)
    cols = [*_KEYS, "converged", *names, *(f"reason_{n}" for n in names), *COVARIATES]
    df = pd.DataFrame(rows, columns=[*cols, "covariates_missing"])
    dup = df.duplicated(list(_KEYS))
    if dup.any():
        first = df.loc[dup, list(_KEYS)].iloc[0].tolist()
        raise CriticLandscapeError(f"{int(dup.sum())} duplicate indices JSON(s), e.g. {first}")
    return df


def diagnosis_table(
    frame: pd.DataFrame,
    names: Sequence[str] = DIAGNOSIS_INDICES,
    confidence: float = 0.95,
    n_resamples: int = 10000,
    n_permutations: int = 10000,
    seed: int = 0,
) -> pd.DataFrame:
    """AUROC (converged vs failed) per system x index x batch x projection x episode.

    frame: :func:`diagnosis_frame`. Each row is :func:`auroc_test` of the group's converged
    against its failed runs (NaN index values dropped and counted in ``n_dropped``, their
    reasons in ``undefined_reasons``); ``p`` is its permutation p, ``p_holm`` Holm's
    adjustment over every row of the table with a finite p (one family, ``family_size``).
    Ordered by system, index, batch (own, matched, probe), projection, episode (final, mid,
    numbers).
    """
    unknown = [n for n in names if n not in frame.columns]
    if unknown:
        raise CriticLandscapeError(f"diagnosis frame lacks index column(s) {', '.join(unknown)}")
    if frame.empty:
        raise CriticLandscapeError("no indices JSON files to diagnose")
    schema = auroc_schema("diagnosis")
    rows = []
    for (system, batch, projection, episode), grp in frame.groupby(
        ["system", "batch", "projection", "episode"], sort=True
    ):
        for name in names:
            res = outcome_auroc(grp, name, confidence, n_resamples, n_permutations, seed)
            why = sorted({r for r in grp[f"reason_{name}"] if r}) if f"reason_{name}" in grp else []
            rows.append(
                {
                    "system": system,
                    "index": name,
                    "batch": batch,
                    "projection": projection,
                    "episode": episode,
                    **schema.statistics(res),
                    "undefined_reasons": "; ".join(why),
                }
            )
    out = order_rows(pd.DataFrame(rows), names).reset_index(drop=True)
    return with_holm(out, schema.p)[list(schema.names)]


def write_diagnosis(
    evaluation_paths: Sequence[str | Path],
    indices_paths: Sequence[str | Path],
    outputs: Mapping[str, str | Path],
    names: Sequence[str] = DIAGNOSIS_INDICES,
    n_resamples: int = 10000,
    n_permutations: int = 10000,
    seed: int = 0,
) -> dict[str, Path]:
    """The diagnosis files from the records, each written atomically.

    outputs: paths for ``diagnosis`` (csv), ``diagnosis_md``, ``regression`` (csv) and
    ``regression_md``. Returns the same keys -> paths.
    """
    need = ("diagnosis", "diagnosis_md", "regression", "regression_md")
    missing = [k for k in need if k not in outputs]
    if missing:
        raise CriticLandscapeError(f"write_diagnosis: no output path for {missing}")
    frame = diagnosis_frame(
        read_json_files(evaluation_paths), iter_json_files(indices_paths), names
    )
    table = diagnosis_table(
        frame, names, n_resamples=n_resamples, n_permutations=n_permutations, seed=seed
    )
    reg = regression_table(frame, names)
    return {
        "diagnosis": write_auroc_table(table, outputs["diagnosis"], "diagnosis"),
        "diagnosis_md": write_text(auroc_markdown(table, "diagnosis"), outputs["diagnosis_md"]),
        "regression": write_csv(reg, outputs["regression"]),
        "regression_md": write_text(regression_markdown(reg), outputs["regression_md"]),
    }
