"""The landmark study's files from its features table (docs/forecast_protocol.md section 10):
the one entry point the workflow calls.

``write_study(features, out_dir)`` writes, under ``out_dir``:

- ``{configuration}.csv`` and ``.md``: one row per landmark x candidate (gain, interval, LR
  test, baseline AUROC, n at risk, label, penalised flag);
- ``baseline.csv``: the baseline's own AUROC per configuration and landmark, with the counts;
- ``attribution.csv`` and ``.md``: the classes of the held-out runs;
- ``findings.csv`` and ``findings.md``: the sentences;
- ``figures/forecast_{configuration}.png`` and ``.pdf``.

``run_study`` is rule forecast's job: the features table of every run's files
(:mod:`critic_landscape.forecast.features`, one run at a time), written beside the study.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from critic_landscape import CriticLandscapeError
from critic_landscape.files.io import write_csv, write_text
from critic_landscape.forecast.attribution import attribution_table
from critic_landscape.forecast.auroc import N_RESAMPLES
from critic_landscape.forecast.features import run_rows_from_files, with_split
from critic_landscape.forecast.figures import write_forecast_figure
from critic_landscape.forecast.findings import (
    findings_markdown,
    findings_table,
    seeds_by_configuration,
)
from critic_landscape.forecast.landmark import baseline_table, landmark_table
from critic_landscape.forecast.multiplicity import label_tests
from critic_landscape.forecast.schema import check_features
from critic_landscape.forecast.tables import attribution_markdown, tests_markdown


def study_tables(features: pd.DataFrame, n_resamples: int = N_RESAMPLES) -> dict[str, pd.DataFrame]:
    """The study's frames: ``tests`` (labelled), ``baseline`` and ``attribution``."""
    features = check_features(features)
    return {
        "tests": label_tests(landmark_table(features, n_resamples)),
        "baseline": baseline_table(features, n_resamples),
        "attribution": attribution_table(features),
    }


def output_files(configurations: list[str]) -> list[str]:
    """The paths :func:`write_study` writes, relative to its ``out_dir``, for ``configurations``."""
    files = ["baseline.csv", "attribution.csv", "attribution.md", "findings.csv", "findings.md"]
    for c in configurations:
        files += [f"{c}.csv", f"{c}.md", f"figures/forecast_{c}.png", f"figures/forecast_{c}.pdf"]
    return files


def write_study(
    features: pd.DataFrame,
    out_dir: Path,
    configurations: dict[str, str] | None = None,
    n_resamples: int = N_RESAMPLES,
    not_studied: dict[str, str] | None = None,
    systems: Mapping[str, str] | None = None,
) -> None:
    """Run the landmark study on ``features`` (the table of ``forecast.schema``) and write its
    files under ``out_dir`` (:func:`output_files`). ``configurations`` maps a configuration's
    id to the words the sentences and titles describe it by; ``not_studied`` maps each
    configuration left out of the table to the reason, which findings.md states ("outcomes do
    not mix (2 of 20)"); ``systems`` maps a configuration to the workflow system it names,
    findings.csv's ``system`` column (default: the configuration's own name), by which
    ``critic-landscape explain`` finds a run's rows."""
    configurations = dict(configurations or {})
    not_studied = dict(not_studied or {})
    features = check_features(features)
    both = sorted(set(not_studied) & set(features["configuration"]))
    if both:
        raise CriticLandscapeError(
            f"configurations {both} are not studied but in the features table"
        )
    unknown = sorted(set(configurations) - set(features["configuration"]) - set(not_studied))
    if unknown:
        raise CriticLandscapeError(
            f"configurations {unknown} described but not in the features table (not studied?"
            " give the reason in not_studied)"
        )
    out_dir = Path(out_dir)
    frames = study_tables(features, n_resamples)
    tests, baseline, attribution = frames["tests"], frames["baseline"], frames["attribution"]
    seeds = seeds_by_configuration(features)
    for config, rows in tests.groupby("configuration", sort=True):
        description = configurations.get(config)
        title = f"{config}: {description}" if description else str(config)
        write_csv(rows, out_dir / f"{config}.csv")
        write_text(
            tests_markdown(rows, f"The landmark study: {title}", seeds.get(config, "none")),
            out_dir / f"{config}.md",
        )
        write_forecast_figure(
            rows,
            baseline[baseline["configuration"] == config],
            f"{title}: AUROC gain over the baseline (held-out seeds {seeds.get(config, 'none')})",
            out_dir / "figures" / f"forecast_{config}",
        )
    write_csv(baseline, out_dir / "baseline.csv")
    write_csv(attribution, out_dir / "attribution.csv")
    write_text(attribution_markdown(attribution), out_dir / "attribution.md")
    findings = findings_table(tests, seeds, configurations)
    names = dict(systems or {})
    findings.insert(1, "system", [names.get(c, c) for c in findings["configuration"]])
    write_csv(findings, out_dir / "findings.csv")
    write_text(
        findings_markdown(findings, baseline, attribution, seeds, configurations, not_studied),
        out_dir / "findings.md",
    )


# --- the workflow's job (rule forecast) ---------------------------------------------------------


def features_table(
    inputs: Mapping[str, Sequence[str]],
    systems: Sequence[str],
    seeds: Sequence[int],
    landmarks: Sequence[int],
    training_seeds: Sequence[int],
) -> pd.DataFrame:
    """One row per (system, seed, landmark). inputs: the lists of
    :meth:`~critic_landscape.settings.targets.Plan.forecast_inputs`, in system-then-seed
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
    by_name = {name: system for system, name in configurations.items()}
    write_study(table, out_dir, configurations=described, n_resamples=n_resamples, systems=by_name)
    write_features(table, features_path)
    return (
        f"{len(table)} rows of {len(names)} configurations, {int(table['at_risk'].sum())} at risk"
    )
