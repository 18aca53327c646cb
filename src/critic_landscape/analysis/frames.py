"""The tables' DataFrames: runs, tidy indices, their summary, and Table 1 (cross-system).

Inputs are the pipeline's JSON files (:mod:`critic_landscape.analysis.job_json`): one
evaluation JSON per run, one indices JSON per landscape, and the representative seeds of
:mod:`critic_landscape.analysis.representatives`. :mod:`critic_landscape.analysis.tables` writes
these frames as CSV and Table 1 as Markdown and LaTeX.

- :func:`runs_frame`: one row per run, with its outcome and control result.
- :func:`indices_long_frame`: tidy, one row per run x projection x episode x index.
- :func:`indices_summary_frame`: mean, std, median, quartiles per system x projection x
  episode x index.
- :func:`cross_system_frame`: paper Table 1, the representative run of each outcome of each
  system beside mean, std and count over all seeds; its rows are :data:`INDEX_ROWS`,
  :data:`COST_ROWS` and :data:`EV_ROWS`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.representatives import OUTCOMES, control_result, run_outcome

# Table 1 rows: (key in the records, label in md, label in LaTeX).
INDEX_ROWS: tuple[tuple[str, str, str], ...] = (
    ("sharpness", "Sharpness Sharp_ε", r"Sharpness $\mathrm{Sharp}_{\epsilon}$"),
    ("basin_area", "Basin area A_ρ", r"Basin area $A_{\rho}$"),
    (
        "basin_area_connected",
        "Basin area A_ρ, region of the centre",
        r"Basin area $A_{\rho}$, region of the centre",
    ),
    (
        "basin_area_fraction",
        "Basin area A_ρ / grid area",
        r"Basin area $A_{\rho}$ / grid area",
    ),
    ("log_kappa", "Local anisotropy log κ", r"Local anisotropy $\log\kappa$"),
    (
        "plane_log_kappa",
        "log κ of the exact plane Hessian",
        r"$\log\kappa$ of the exact plane Hessian",
    ),
)
# Table 1's rows of the probe batch: (quantity, index in the probe records, md, LaTeX),
# shown beside the own batch's when the probe-batch indices are given.
PROBE_ROWS: tuple[tuple[str, str, str, str], ...] = (
    (
        "probe_sharpness",
        "sharpness",
        "Sharpness Sharp_ε, probe batch",
        r"Sharpness $\mathrm{Sharp}_{\epsilon}$, probe batch",
    ),
    (
        "probe_basin_area_fraction",
        "basin_area_fraction",
        "Basin area A_ρ / grid area, probe batch",
        r"Basin area $A_{\rho}$ / grid area, probe batch",
    ),
    (
        "probe_log_kappa",
        "log_kappa",
        "Local anisotropy log κ, probe batch",
        r"Local anisotropy $\log\kappa$, probe batch",
    ),
)
# Rows shown only when some record has them (the others are the paper's and always shown).
OPTIONAL_ROWS = frozenset({"plane_log_kappa", "basin_area_fraction"})
COST_ROWS: tuple[tuple[str, str, str], ...] = (
    ("normalized_cost", "Normalized cost J~_H", r"Normalized cost $\tilde J_H$"),
    ("mean_cost", "Mean stage cost (undiscounted)", r"Mean stage cost (undiscounted)"),
)
EV_ROWS: tuple[tuple[str, str, str], ...] = (
    (
        "explained_variance_pc1",
        "PCA explained variance PC1 [%]",
        r"PCA explained variance PC1 [\%]",
    ),
    (
        "explained_variance_pc2",
        "PCA explained variance PC2 [%]",
        r"PCA explained variance PC2 [\%]",
    ),
)
# Fields of an indices JSON that name the landscape: not rows of indices_long.
META_KEYS = frozenset(
    {"system", "seed", "projection", "episode", "reference_episode", "td_form", "model"}
    # the comparable landscapes' identity (docs/landscape.md section 7): not values to tabulate
    | {"batch", "scale", "shared_extent", "probe_sha256", "matched_steps", "defined"}
    | {"undefined_reason"}
)


def runs_frame(
    evaluations: Sequence[Mapping[str, Any]],
    representatives: Mapping[str, Mapping[str, int]] | None = None,
) -> pd.DataFrame:
    """One row per run: system, seed, control_result, outcome, normalized_cost, mean_cost, ...

    representatives: system -> outcome -> representative seed; column ``representative`` flags
    the run that represents its outcome.
    """
    rows = []
    for rec in evaluations:
        row = {k: v for k, v in rec.items() if not isinstance(v, (list, dict))}
        row["control_result"] = control_result(rec)
        row["outcome"] = run_outcome(rec)
        chosen = (representatives or {}).get(rec["system"], {})
        row["representative"] = chosen.get(row["outcome"]) == int(rec["seed"])
        rows.append(row)
    df = pd.DataFrame(rows)
    if df.empty:
        return df
    first = [
        "system",
        "seed",
        "control_result",
        "outcome",
        "normalized_cost",
        "mean_cost",
        "failed",
        "steps",
        "representative",
    ]
    cols = [c for c in first if c in df] + sorted(c for c in df if c not in first)
    return df[cols].sort_values(["system", "seed"], kind="stable").reset_index(drop=True)


def _flatten_numeric(record: Mapping[str, Any]) -> dict[str, float]:
    out: dict[str, float] = {}
    for key, value in record.items():
        if key in META_KEYS:
            continue
        if key == "explained_variance_ratio":
            if value is not None:
                arr = np.atleast_1d(np.asarray(value, dtype=float))
                for i, v in enumerate(arr[:2]):
                    out[f"explained_variance_pc{i + 1}"] = 100.0 * float(v)
            continue
        if key == "hessian_eigenvalues" and value is not None:
            arr = np.atleast_1d(np.asarray(value, dtype=float))
            if arr.size == 2:
                out["hessian_eigenvalue_min"] = float(np.min(arr))
                out["hessian_eigenvalue_max"] = float(np.max(arr))
                continue
        if isinstance(value, bool):
            out[key] = float(value)
        elif isinstance(value, (int, float)) or value is None:
            out[key] = float("nan") if value is None else float(value)
        elif isinstance(value, (list, tuple)) and all(isinstance(v, (int, float)) for v in value):
            for i, v in enumerate(value):
                out[f"{key}_{i + 1}"] = float(v)
    return out


def indices_long_frame(indices: Iterable[Mapping[str, Any]]) -> pd.DataFrame:
    """Tidy table: system, seed, projection, episode, reference_episode, index, value.

    Every numeric field of every indices JSON is a row; the Hessian eigenvalues become
    ``hessian_eigenvalue_min``/``_max`` and the PCA explained variance ratios
    ``explained_variance_pc1``/``_pc2`` in percent. Non-finite values are kept (as NaN).
    indices is read once (it may be a generator); the rows are gathered column by column, one
    list per column rather than a dict per row.
    """
    cols = ["system", "seed", "projection", "episode", "reference_episode", "index", "value"]
    columns: dict[str, list[Any]] = {c: [] for c in cols}
    for rec in indices:
        base = (
            rec["system"],
            int(rec["seed"]),
            rec["projection"],
            str(rec["episode"]),
            rec.get("reference_episode"),
        )
        flat = _flatten_numeric(rec)
        for name, value in zip(cols[:5], base, strict=True):
            columns[name].extend([value] * len(flat))
        columns["index"].extend(flat)
        columns["value"].extend(flat.values())
    df = pd.DataFrame(columns, columns=cols) if columns["index"] else pd.DataFrame(columns=cols)
    return df.sort_values(
        ["system", "projection", "episode", "index", "seed"], kind="stable"
    ).reset_index(drop=True)


def _stats(values: Iterable[float]) -> dict[str, float]:
    v = np.asarray([x for x in values if x is not None], dtype=float)
    v = v[np.isfinite(v)]
    n = int(v.size)
    if n == 0:
        return {
            "mean": math.nan,
            "std": math.nan,
            "median": math.nan,
            "q1": math.nan,
            "q3": math.nan,
            "n": 0,
        }
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return {
        "mean": float(v.mean()),
        "std": float(v.std(ddof=1)) if n > 1 else math.nan,
        "median": float(med),
        "q1": float(q1),
        "q3": float(q3),
        "n": n,
    }


def indices_summary_frame(long: pd.DataFrame) -> pd.DataFrame:
    """Mean, sample std (ddof 1), median, quartiles and count of finite values per system x
    projection x episode x index."""
    rows = []
    for (system, projection, episode, index), grp in long.groupby(
        ["system", "projection", "episode", "index"], sort=True
    ):
        rows.append(
            {
                "system": system,
                "projection": projection,
                "episode": episode,
                "index": index,
                **_stats(grp["value"]),
            }
        )
    return pd.DataFrame(
        rows,
        columns=[
            "system",
            "projection",
            "episode",
            "index",
            "mean",
            "std",
            "median",
            "q1",
            "q3",
            "n",
        ],
    )


def cross_system_frame(
    runs: pd.DataFrame,
    long: pd.DataFrame,
    representatives: Mapping[str, Mapping[str, int]],
    projection: str = "pca",
    episode: str = "final",
    systems: Sequence[str] | None = None,
    probe_long: pd.DataFrame | None = None,
) -> pd.DataFrame:
    """Table 1: one row per quantity; per system and outcome the representative run's value
    and the outcome's seed count, then the mean, std and n over all seeds.

    representatives: system -> outcome -> seed (the outcomes that have seeds, :data:`OUTCOMES`
    order). Rows: the representative ``seed`` (its columns only), control result (mean =
    fraction of seeds stable), the landscape indices of ``projection`` at ``episode``,
    normalized and mean cost, and the PCA explained variance (PC1, PC2, in percent) of the
    episode-end critic trajectory. probe_long: the :func:`indices_long_frame` of the
    probe-batch indices JSON files; when given, the :data:`PROBE_ROWS` (sharpness, basin fraction
    and log kappa on the system's probe batch, the same plane and episode) follow the own
    batch's indices, for the same representative runs and over all seeds. Columns: ``quantity``, ``label`` and, per system,
    ``{system}_{outcome}`` and ``{system}_{outcome}_n`` for each of its outcomes, then
    ``{system}_mean``, ``{system}_std``, ``{system}_n``.
    """
    systems = list(systems) if systems is not None else sorted(runs["system"].unique())
    missing = [s for s in systems if not representatives.get(s)]
    if missing:
        raise CriticLandscapeError(f"no representative run for system(s) {missing}")
    counts = {
        s: {o: int(((runs["system"] == s) & (runs["outcome"] == o)).sum()) for o in OUTCOMES}
        for s in systems
    }
    rows: list[dict[str, Any]] = []

    def add(key: str, label: str, value_of: Any, stats_of: Any) -> None:
        """value_of(system, seed) -> the representative's value; stats_of(system) -> _stats."""
        row: dict[str, Any] = {"quantity": key, "label": label}
        for s in systems:
            for o, seed in representatives[s].items():
                row[f"{s}_{o}"] = value_of(s, seed)
                row[f"{s}_{o}_n"] = counts[s][o]
            st = stats_of(s)
            row[f"{s}_mean"] = st["mean"]
            row[f"{s}_std"] = st["std"]
            row[f"{s}_n"] = st["n"]
        rows.append(row)

    def run_of(s: str) -> pd.DataFrame:
        return runs[runs["system"] == s]

    def run_value(column: str, as_float: bool = True) -> Any:
        def value(s: str, seed: int) -> Any:
            r = run_of(s)
            rep = r[r["seed"] == seed][column] if column in r else []
            if not len(rep):
                return math.nan if as_float else "n/a"
            return float(rep.iloc[0]) if as_float else rep.iloc[0]

        return value

    def stable_fraction(s: str) -> dict[str, float]:
        st = _stats((run_of(s)["control_result"] == "stable").astype(float))
        st["std"] = math.nan
        return st

    # the seed row's n is the number of seeds of the system
    add(
        "seed",
        "Representative seed",
        lambda s, seed: seed,
        lambda s: {**_stats([]), "n": len(run_of(s))},
    )
    add("control_result", "Control result", run_value("control_result", False), stable_fraction)

    sel = long[(long["projection"] == projection) & (long["episode"] == str(episode))]

    def index_rows(
        frame: pd.DataFrame,
        rows: Sequence[tuple[str, str, str, str]] | Sequence[tuple[str, str, str]],
    ) -> None:
        for row in rows:
            key, index, label = (row[0], row[0], row[1]) if len(row) == 3 else row[:3]
            if key in OPTIONAL_ROWS and key not in set(frame["index"]):
                continue

            def values(s: str, index: str = index) -> pd.DataFrame:
                return frame[(frame["system"] == s) & (frame["index"] == index)]

            def rep_value(s: str, seed: int, values: Any = values) -> float:
                v = values(s)
                rep = v[v["seed"] == seed]["value"]
                return float(rep.iloc[0]) if len(rep) else math.nan

            add(key, label, rep_value, lambda s, values=values: _stats(values(s)["value"]))

    index_rows(sel, INDEX_ROWS)
    if probe_long is not None:
        probe = probe_long[
            (probe_long["projection"] == projection) & (probe_long["episode"] == str(episode))
        ]
        index_rows(probe, PROBE_ROWS)
    for key, label, _ in COST_ROWS:
        add(
            key,
            label,
            run_value(key),
            lambda s, key=key: _stats(run_of(s)[key].astype(float)) if key in runs else _stats([]),
        )
    pca = long[(long["projection"] == "pca") & (long["episode"] == "final")]
    if len(pca):
        index_rows(pca, EV_ROWS)
    return pd.DataFrame(rows)
