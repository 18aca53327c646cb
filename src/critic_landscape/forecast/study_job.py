"""The study's job across runs (rule forecast): the features of every run, read one run at a
time, then the statistics of :mod:`critic_landscape.forecast.report` (docs/forecast_protocol.md).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from critic_landscape import CriticLandscapeError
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


def run_study(
    inputs: Mapping[str, Sequence[str]],
    configurations: Mapping[str, str],
    seeds: Sequence[int],
    landmarks: Sequence[int],
    training_seeds: Sequence[int],
    outputs: Sequence[str],
    n_resamples: int = 2000,
) -> str:
    """The features of every run, then the study's files. configurations: ADHDP system -> its
    name in the study, in the inputs' system order; ``outputs``: the rule's, which must be the
    features file and the files :func:`critic_landscape.forecast.report.write_study` writes
    beside it. Returns a line for the log."""
    from critic_landscape.forecast.report import output_files, write_study

    features_path = Path(outputs[0])
    out_dir = features_path.parent
    names = list(configurations.values())
    expected = {features_path, *(out_dir / f for f in output_files(names))}
    if {Path(p) for p in outputs} != expected:
        raise CriticLandscapeError(
            f"rule forecast's outputs differ from the files the study writes: "
            f"{sorted(map(str, {Path(p) for p in outputs} ^ expected))}"
        )
    table = features_table(inputs, list(configurations), seeds, landmarks, training_seeds)
    table["configuration"] = table["configuration"].map(dict(configurations))
    # a protocol id is described by the system it names in the config
    described = {
        name: f"system {system}" for system, name in configurations.items() if name != system
    }
    write_study(table, out_dir, configurations=described, n_resamples=n_resamples)
    write_features(table, features_path)
    return (
        f"{len(table)} rows of {len(names)} configurations, {int(table['at_risk'].sum())} at risk"
    )
