"""Settings sweep over runs: each index's spread and AUROC as one setting varies.

Input: the per-run records of :func:`critic_landscape.comparable.settings_sweep.system_settings_sweep`
(one per run x setting x value) and the runs' evaluation JSON files. :func:`sweep_table`
gives, per system x setting x value x index, the median and quartiles over runs (all, converged,
failed) and the AUROC between converged and failed runs with its bootstrap interval and
permutation p (:func:`~critic_landscape.diagnosis.separation.auroc_test`). The table is
descriptive: it shows how far a reading moves with a setting, and carries no Holm adjustment
(the diagnosis table, :mod:`critic_landscape.diagnosis.index_table`, is the test). The table is
the AUROC table of kind ``settings_sweep`` (:mod:`critic_landscape.diagnosis.auroc_table`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.representatives import run_outcome
from critic_landscape.diagnosis.auroc_table import auroc_schema, write_auroc_table
from critic_landscape.diagnosis.separation import outcome_auroc
from critic_landscape.files.io import write_csv

_RUN_KEYS = ("system", "seed", "batch", "projection", "setting", "value")


def sweep_runs_frame(
    records: Sequence[Mapping[str, Any]],
    evaluations: Sequence[Mapping[str, Any]],
    names: Sequence[str],
) -> pd.DataFrame:
    """One row per run x setting x value: the keys, ``is_base``, ``converged`` (0/1,
    :func:`~critic_landscape.analysis.representatives.run_outcome`), each index (None -> NaN)
    and ``error`` (why the landscape could not be made, else empty)."""
    runs = {(str(r["system"]), int(r["seed"])): r for r in evaluations}
    rows = []
    for rec in records:
        key = (str(rec["system"]), int(rec["seed"]))
        if key not in runs:
            raise CriticLandscapeError(
                f"settings sweep of {key[0]} seed {key[1]} has no evaluation JSON"
            )
        row = {k: rec[k] for k in _RUN_KEYS}
        row["is_base"] = bool(rec.get("is_base", False))
        row["converged"] = int(run_outcome(runs[key]) == "converged")
        for name in names:
            v = rec.get(name)
            row[name] = math.nan if v is None else float(v)
        row["error"] = str(rec.get("error") or "")
        rows.append(row)
    return pd.DataFrame(rows, columns=[*_RUN_KEYS, "is_base", "converged", *names, "error"])


def _quartiles(v: np.ndarray) -> tuple[float, float, float]:
    if v.size == 0:
        return math.nan, math.nan, math.nan
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return float(med), float(q1), float(q3)


def sweep_table(
    runs: pd.DataFrame,
    names: Sequence[str],
    confidence: float = 0.95,
    n_resamples: int = 2000,
    n_permutations: int = 2000,
    seed: int = 0,
) -> pd.DataFrame:
    """Per system x batch x projection x setting x value x index: spread and AUROC over runs.

    runs: :func:`sweep_runs_frame`. ``median``, ``q1``, ``q3`` over the runs with a finite
    value (``n``; ``n_undefined`` the others), ``median_converged``, ``median_failed``; the AUROC
    of :func:`auroc_test` (NaN with its ``reason`` when an outcome has no runs). Settings in the
    order of the records, values ascending.
    """
    if runs.empty:
        raise CriticLandscapeError("no settings-sweep records")
    schema = auroc_schema("settings_sweep")
    rows = []
    settings = list(dict.fromkeys(runs["setting"]))
    for (system, batch, projection), grp in runs.groupby(
        ["system", "batch", "projection"], sort=True
    ):
        for setting in settings:
            sub = grp[grp["setting"] == setting]
            for value in sorted(set(sub["value"])):
                cell = sub[sub["value"] == value]
                conv = cell["converged"].to_numpy() == 1
                for name in names:
                    v = cell[name].to_numpy(float)
                    finite = np.isfinite(v)
                    med, q1, q3 = _quartiles(v[finite])
                    res = outcome_auroc(cell, name, confidence, n_resamples, n_permutations, seed)
                    errors = sorted({e for e in cell["error"] if e})
                    rows.append(
                        {
                            "system": system,
                            "batch": batch,
                            "projection": projection,
                            "setting": setting,
                            "value": value,
                            "is_base": bool(cell["is_base"].any()),
                            "index": name,
                            "n": int(finite.sum()),
                            "n_undefined": int((~finite).sum()),
                            "median": med,
                            "q1": q1,
                            "q3": q3,
                            "median_converged": _quartiles(v[conv & finite])[0],
                            "median_failed": _quartiles(v[~conv & finite])[0],
                            **schema.statistics(res),
                            "reason": "; ".join([res["reason"], *errors]).strip("; "),
                        }
                    )
    return pd.DataFrame(rows, columns=list(schema.names))


def write_settings_sweep(
    records: Sequence[Mapping[str, Any]],
    evaluations: Sequence[Mapping[str, Any]],
    names: Sequence[str],
    table_path: str | Path,
    runs_path: str | Path,
    n_resamples: int = 2000,
    n_permutations: int = 2000,
    seed: int = 0,
) -> dict[str, Path]:
    """``settings_sweep_{system}.csv`` (:func:`sweep_table`) and the per-run values
    (``..._runs.csv``, :func:`sweep_runs_frame`), each written atomically."""
    runs = sweep_runs_frame(records, evaluations, names)
    table = sweep_table(
        runs, names, n_resamples=n_resamples, n_permutations=n_permutations, seed=seed
    )
    return {
        "table": write_auroc_table(table, table_path, "settings_sweep"),
        "runs": write_csv(runs, runs_path),
    }
