"""The curvature reports of many runs as one tidy table: a row per run x plane.

Each report (``results/curvature/{system}/seed{seed}.json``, written by
:func:`critic_landscape.curvature.curvature_file.write_curvature`) holds the full-space Hessian spectrum at a
centre and, for each plane, how much of the top curvature it captures. The table keeps, per
system x seed x plane, the plane's ``captured_fraction``, ``subspace_overlap``,
``frobenius_fraction``, its two ``restricted_eigenvalue_{1,2}`` (Ritz values), and the run's top
Hessian eigenvalues ``eigenvalue_{1..N_TOP}`` (decreasing |lambda|), ``eigengap_23``, the counts
of positive and negative eigenvalues and the loss at the centre. The definitions are those of
:mod:`critic_landscape.curvature.hessian`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from critic_landscape.analysis.tables import CSV_FLOAT_FORMAT
from critic_landscape.curvature.curvature_file import open_curvature
from critic_landscape.files.io import float_or_nan, write_csv

#: How many of the largest-|lambda| Hessian eigenvalues each row carries.
N_TOP = 3
RUN_COLUMNS = (
    "system",
    "seed",
    "episode",
    "episode_label",
    "td_form",
    "n_params",
    "n_samples",
    "loss_center",
    "n_positive",
    "n_negative",
    "eigengap_23",
)
PLANE_COLUMNS = ("captured_fraction", "subspace_overlap", "frobenius_fraction")


def curvature_rows(report: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The rows of one curvature report: one per plane, in the report's order."""
    eig = [float_or_nan(v) for v in report.get("eigenvalues", [])]
    eig += [np.nan] * max(0, N_TOP - len(eig))
    run = {key: report.get(key) for key in RUN_COLUMNS}
    run["eigengap_23"] = float_or_nan(run["eigengap_23"])
    rows = []
    for name, plane in report["planes"].items():
        row = {**run, "plane": name}
        row.update({key: float_or_nan(plane.get(key)) for key in PLANE_COLUMNS})
        ritz = [float_or_nan(v) for v in plane.get("restricted_eigenvalues", [])] + [np.nan] * 2
        row["restricted_eigenvalue_1"], row["restricted_eigenvalue_2"] = ritz[:2]
        row.update({f"eigenvalue_{i + 1}": eig[i] for i in range(N_TOP)})
        rows.append(row)
    return rows


def curvature_frame(reports: Iterable[Mapping[str, Any]]) -> pd.DataFrame:
    """Tidy table of curvature reports, rows in the order of the reports and their planes."""
    rows = [row for report in reports for row in curvature_rows(report)]
    columns = [
        "system",
        "seed",
        "plane",
        *PLANE_COLUMNS,
        "restricted_eigenvalue_1",
        "restricted_eigenvalue_2",
        *(f"eigenvalue_{i + 1}" for i in range(N_TOP)),
        *RUN_COLUMNS[2:],
    ]
    return pd.DataFrame(rows, columns=columns)


def write_curvature_table(paths: Sequence[str | Path], out: str | Path) -> pd.DataFrame:
    """Read the curvature reports ``paths`` (.json or .nc), write their table to ``out`` (CSV)."""
    df = curvature_frame(open_curvature(p) for p in paths)
    write_csv(df, out, CSV_FLOAT_FORMAT)
    return df
