"""The study's job across runs (rule forecast): the features of every run, read one run at a
time, then the statistics of :mod:`critic_landscape.forecast.report` (docs/forecast_protocol.md).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from critic_landscape.forecast.features import run_rows_from_files, with_split


def features_table(
    inputs: Mapping[str, Sequence[str]],
    systems: Sequence[str],
    seeds: Sequence[int],
    landmarks: Sequence[int],
    training_seeds: Sequence[int],
) -> pd.DataFrame:
    """One row per (system, seed, landmark). inputs: the lists of
    :meth:`~critic_landscape.settings.targets.Targets.forecast_inputs`, in system-then-seed
    order (``indices``: the landmarks of each run in turn); an empty list is a step that is off."""
    rows: list[dict[str, Any]] = []
    n = len(landmarks)
    for i, (system, _seed) in enumerate((s, k) for s in systems for k in seeds):

        def one(name: str, i: int = i) -> str | None:
            paths = inputs.get(name) or []
            return paths[i] if paths else None

        index_paths = inputs.get("indices") or []
        per_run = index_paths[i * n : (i + 1) * n] if index_paths else []
        found = run_rows_from_files(
            inputs["run"][i],
            inputs["evaluation"][i],
            landmarks,
            truth_path=one("truth"),
            closed_loop_path=one("closed_loop"),
            td_path=one("td_spectrum"),
            index_paths=dict(zip(landmarks, per_run, strict=True)) if per_run else None,
        )
        rows += with_split(found, system, training_seeds)
    return pd.DataFrame(rows)


def write_features(table: pd.DataFrame, path: str | Path) -> Path:
    """The features as CSV, written atomically, every float to its last digit."""
    from critic_landscape.files.io import write_csv

    return write_csv(table, path, float_format="%.17g")
