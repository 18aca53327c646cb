"""The stats job's entry point: the tidy run table from the records, and its statistics.

:func:`stats_frame` joins each indices JSON to its run's evaluation JSON, one row per
system x seed x projection x episode with the columns of
:data:`critic_landscape.analysis.bootstrap.TABLE_COLUMNS`; :func:`write_statistics` writes the
bootstrap intervals and rank correlations of :mod:`critic_landscape.analysis.bootstrap` and the
within-system AUROCs of :mod:`critic_landscape.diagnosis.separation` from it (docs/statistics.md).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.job_json import iter_json_files, read_json_files


def stats_frame(
    evaluations: Sequence[Mapping[str, Any]], indices: Iterable[Mapping[str, Any]]
) -> pd.DataFrame:
    """The tidy run table of :mod:`critic_landscape.analysis.bootstrap`: one row per system x seed x
    projection x episode with the four landscape indices (None -> NaN), the run's normalized and
    mean cost and its ``diverged``/``success``/``converged`` outcomes (0/1; converged: the
    evaluation's ``failed`` is false and the run did not diverge). indices is read once, so it
    may be a generator (:func:`~critic_landscape.analysis.job_json.iter_json_files`)."""
    # imported here: the tables job imports this module and needs neither scipy nor xarray
    from critic_landscape.analysis.bootstrap import LANDSCAPE_INDICES, TABLE_COLUMNS

    runs = {(r["system"], int(r["seed"])): r for r in evaluations}
    rows = []
    for rec in indices:
        key = (rec["system"], int(rec["seed"]))
        if key not in runs:
            raise CriticLandscapeError(f"indices of {key[0]} seed {key[1]} have no evaluation JSON")
        run = runs[key]
        row = {
            "system": key[0],
            "seed": key[1],
            "projection": rec["projection"],
            "episode": str(rec["episode"]),
        }
        for name in LANDSCAPE_INDICES:
            value = rec.get(name)
            row[name] = math.nan if value is None else float(value)
        row["normalized_cost"] = float(run["normalized_cost"])
        row["mean_cost"] = float(run["mean_cost"])
        row["diverged"] = int(bool(run.get("diverged", False)))
        row["success"] = int(bool(run.get("success", False)))
        if "failed" not in run:
            raise CriticLandscapeError(f"evaluation JSON of {key[0]} seed {key[1]} lacks 'failed'")
        # converged: the frozen final policy ran the horizon; a diverged run counts as failed
        row["converged"] = int(not run["failed"] and not row["diverged"])
        rows.append(row)
    return pd.DataFrame(rows, columns=list(TABLE_COLUMNS))


def write_statistics(
    evaluation_paths: Sequence[str | Path],
    indices_paths: Sequence[str | Path],
    out_dir: str | Path,
    n_resamples: int = 10000,
    n_permutations: int = 10000,
    seed: int = 0,
) -> dict[str, Path]:
    """Bootstrap intervals, index-cost rank correlations and within-system AUROCs of every run.

    Writes ``run_indices.csv``, ``index_summary.csv``, ``correlations.csv``, ``correlations.md`` into
    ``out_dir`` (stats.write_stats) and ``auroc.csv`` and ``auroc.md``
    (separation.write_separation, docs/statistics.md). The workflow draws the figures in their
    own job (critic_landscape.figures.stats and .separation), so that a figure setting does not
    rerun the statistics.
    """
    from critic_landscape.analysis.bootstrap import write_stats
    from critic_landscape.diagnosis.separation import write_separation

    # the indices stream: one record in memory at a time, only the table's row of each kept
    table = stats_frame(read_json_files(evaluation_paths), iter_json_files(indices_paths))
    written = dict(
        write_stats(
            table, out_dir, n_resamples=n_resamples, n_permutations=n_permutations, seed=seed
        )
    )
    written.update(
        write_separation(
            table, out_dir, n_resamples=n_resamples, n_permutations=n_permutations, seed=seed
        )
    )
    return {k: Path(v) for k, v in written.items()}
