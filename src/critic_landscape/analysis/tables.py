"""Aggregation of per-run evaluations and per-landscape indices into the paper's tables.

Inputs are the pipeline's JSON records:

- evaluation record (``results/evaluation/{system}/seed{seed}.json``, :func:`evaluation_record`):
  the dict of :func:`critic_landscape.agents.evaluation.evaluate_run_file` (``normalized_cost``,
  ``mean_cost``, ``failed``, ``steps``, ...) plus ``system``, ``seed`` and the run's
  ``episodes_run``, ``success``, ``diverged``;
- indices record (``results/indices/{system}/seed{seed}/{projection}/{episode}.json``,
  :func:`indices_record`): the dict of :func:`critic_landscape.landscape.indices.indices_from_file`
  (``sharpness``, ``basin_area``, ``basin_area_connected``, ``log_kappa``,
  ``hessian_eigenvalues``, ``epsilon``, ``rho``, ...) plus ``system``, ``seed``, ``projection``,
  ``episode`` and the landscape's ``reference_episode`` and ``explained_variance_ratio``.

Outputs: ``cross_system.{csv,md,tex}`` (paper Table 1 for the representative run of each
outcome of each system, converged and failed, with the outcome's seed count, beside mean,
standard deviation and count over all seeds, and the PCA explained variance),
``runs.csv`` (one row per run), ``indices_long.csv`` (tidy: one row per run x projection x
episode x index) and ``indices_summary.csv`` (mean, std, median, quartiles per system x
projection x episode x index).

The representative runs of a system, one per outcome that has seeds, are chosen by
:data:`REPRESENTATIVE_RULE`, never by hand; figures use the same choice
(:func:`choose_representatives`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.records import (
    read_records,
)
from critic_landscape.io import write_json, write_text

REPRESENTATIVE_RULE = (
    "Each system has a representative run per outcome: the converged runs are those whose "
    "frozen final policy runs the evaluation horizon without failure, the failed runs the others "
    "(a diverged run is failed); the representative of an outcome is the seed whose normalized "
    "cost J~_H is the median of that outcome's seeds (the lower median for an even number of "
    "seeds; equal costs are ordered by seed, a missing cost counts as the worst). An outcome "
    "without seeds has no representative."
)
# The outcomes of a run, in the order of tables and figures.
OUTCOMES = ("converged", "failed")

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
META_KEYS = frozenset(
    {"system", "seed", "projection", "episode", "reference_episode", "td_form", "model"}
)
TABLE_FILES = (
    "cross_system_csv",
    "cross_system_md",
    "cross_system_tex",
    "runs",
    "indices_long",
    "indices_summary",
)


# --- the representative runs --------------------------------------------------------------------


def run_outcome(record: Mapping[str, Any]) -> str:
    """``converged`` if the frozen final policy ran the evaluation horizon without failure and
    the run did not diverge, else ``failed``."""
    return "failed" if bool(record.get("failed")) or bool(record.get("diverged")) else "converged"


def _cost_key(record: Mapping[str, Any]) -> tuple[float, int]:
    cost = record.get("normalized_cost")
    try:
        cost = float(cost)
    except (TypeError, ValueError):
        cost = math.inf
    if not math.isfinite(cost):
        cost = math.inf
    return cost, int(record["seed"])


def _check_one_system(records: Sequence[Mapping[str, Any]]) -> None:
    if not records:
        raise CriticLandscapeError("no evaluation records to choose a representative run from")
    systems = {r.get("system") for r in records}
    if len(systems) > 1:
        raise CriticLandscapeError(
            f"records of several systems {sorted(map(str, systems))}; choose per system"
        )
    seeds = [int(r["seed"]) for r in records]
    if len(set(seeds)) != len(seeds):
        raise CriticLandscapeError(f"duplicate seeds in evaluation records: {sorted(seeds)}")


def choose_representative(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The median-cost run of ``records`` (evaluation records of one system, one per seed).

    The lower median for an even number; equal costs ordered by seed, a missing cost the worst.
    Returns ``seed``, ``normalized_cost``, ``rank`` (0-based position in the cost order),
    ``n`` and ``seeds_by_cost``. :func:`choose_representatives` applies it per outcome.
    """
    _check_one_system(records)
    ordered = sorted(records, key=_cost_key)
    rank = (len(ordered) - 1) // 2
    chosen = ordered[rank]
    cost = _cost_key(chosen)[0]
    return {
        "seed": int(chosen["seed"]),
        "normalized_cost": cost if math.isfinite(cost) else None,
        "rank": rank,
        "n": len(ordered),
        "seeds_by_cost": [int(r["seed"]) for r in ordered],
    }


def choose_representatives(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The representative runs of one system by :data:`REPRESENTATIVE_RULE`.

    records: evaluation records of one system, one per seed. Returns ``system``, ``n`` (seeds),
    ``rule`` and ``outcomes``: for each outcome of :data:`OUTCOMES` that has seeds, in that
    order, the :func:`choose_representative` of its seeds.
    """
    _check_one_system(records)
    outcomes = {}
    for outcome in OUTCOMES:
        group = [r for r in records if run_outcome(r) == outcome]
        if group:
            outcomes[outcome] = choose_representative(group)
    return {
        "system": records[0].get("system"),
        "n": len(records),
        "rule": REPRESENTATIVE_RULE,
        "outcomes": outcomes,
    }


def write_representative(evaluation_paths: Sequence[str | Path], out: str | Path) -> dict[str, Any]:
    """Choose a system's representative runs from its evaluation files and write them as JSON."""
    rep = choose_representatives(read_records(evaluation_paths))
    write_json(rep, out)
    return rep


def representative_seeds(representative: Mapping[str, Any]) -> dict[str, int]:
    """outcome -> seed of a :func:`choose_representatives` record, in the order of OUTCOMES."""
    return {o: int(entry["seed"]) for o, entry in representative["outcomes"].items()}


# --- frames --------------------------------------------------------------------------------------


def control_result(record: Mapping[str, Any]) -> str:
    """``stable`` if the frozen final policy ran the whole evaluation horizon without failure."""
    return "unstable" if bool(record.get("failed")) else "stable"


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


def indices_long_frame(indices: Sequence[Mapping[str, Any]]) -> pd.DataFrame:
    """Tidy table: system, seed, projection, episode, reference_episode, index, value.

    Every numeric field of every indices record is a row; the Hessian eigenvalues become
    ``hessian_eigenvalue_min``/``_max`` and the PCA explained variance ratios
    ``explained_variance_pc1``/``_pc2`` in percent. Non-finite values are kept (as NaN).
    """
    rows = []
    for rec in indices:
        base = {
            "system": rec["system"],
            "seed": int(rec["seed"]),
            "projection": rec["projection"],
            "episode": str(rec["episode"]),
            "reference_episode": rec.get("reference_episode"),
        }
        for index, value in _flatten_numeric(rec).items():
            rows.append({**base, "index": index, "value": value})
    cols = ["system", "seed", "projection", "episode", "reference_episode", "index", "value"]
    df = pd.DataFrame(rows, columns=cols)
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
) -> pd.DataFrame:
    """Table 1: one row per quantity; per system and outcome the representative run's value
    and the outcome's seed count, then the mean, std and n over all seeds.

    representatives: system -> outcome -> seed (the outcomes that have seeds, :data:`OUTCOMES`
    order). Rows: the representative ``seed`` (its columns only), control result (mean =
    fraction of seeds stable), the landscape indices of ``projection`` at ``episode``,
    normalized and mean cost, and the PCA explained variance (PC1, PC2, in percent) of the
    episode-end critic trajectory. Columns: ``quantity``, ``label`` and, per system,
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

    def index_rows(frame: pd.DataFrame, rows: Sequence[tuple[str, str, str]]) -> None:
        for key, label, _ in rows:
            if key in OPTIONAL_ROWS and key not in set(frame["index"]):
                continue

            def values(s: str, key: str = key) -> pd.DataFrame:
                return frame[(frame["system"] == s) & (frame["index"] == key)]

            def rep_value(s: str, seed: int, values: Any = values) -> float:
                v = values(s)
                rep = v[v["seed"] == seed]["value"]
                return float(rep.iloc[0]) if len(rep) else math.nan

            add(key, label, rep_value, lambda s, values=values: _stats(values(s)["value"]))

    index_rows(sel, INDEX_ROWS)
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


# --- text formats --------------------------------------------------------------------------------


def fmt(value: Any) -> str:
    """Four significant digits, scientific outside [1e-3, 1e4); ``n/a`` for missing values."""
    if isinstance(value, str):
        return value
    try:
        x = float(value)
    except (TypeError, ValueError):
        return "n/a"
    if not math.isfinite(x):
        return "n/a"
    if x != 0 and (abs(x) < 1e-3 or abs(x) >= 1e4):
        return f"{x:.3e}"
    return f"{x:.4g}"


def _summary_cell(row: Mapping[str, Any], s: str) -> str:
    n = int(row[f"{s}_n"])
    if row["quantity"] == "control_result":
        frac = row[f"{s}_mean"]
        return f"{round(frac * n)}/{n} stable" if n else "n/a"
    mean, std = row[f"{s}_mean"], row[f"{s}_std"]
    if n == 0:
        return "n/a"
    return f"{fmt(mean)} ± {fmt(std)} (n={n})" if n > 1 else f"{fmt(mean)} (n=1)"


def table_notes(
    representatives: Mapping[str, Mapping[str, Any]] | Mapping[str, int],
    projection: str,
    episode: str,
    index_settings: Mapping[str, Any] | None = None,
    horizon: Any = None,
) -> list[str]:
    """The caption's footnotes: the representative rule, the landscape used, index settings."""
    idx = dict(index_settings or {})

    def setting(name: str) -> str:
        v = idx.get(name)
        return "relative default" if v is None else fmt(v)

    notes = [
        REPRESENTATIVE_RULE,
        f"Landscape indices on the {projection} plane, {episode} episode; mean ± sample standard "
        "deviation over the seeds with a finite value (n).",
        f"Index settings: epsilon = {setting('epsilon')}, rho = {setting('rho')}, fit radius = "
        f"{setting('fit_radius')} (values used per landscape are in indices_long.csv).",
        "Control result: stable if the frozen final policy runs the evaluation horizon"
        + (f" (H = {horizon} steps)" if horizon else " (the system's eval_horizon)")
        + " without failure.",
        "PCA explained variance: of the episode-end critic weight trajectory (PCA plane, final episode).",
    ]
    return notes


def _outcome_header(df: pd.DataFrame, s: str, o: str, seed: int) -> str:
    """``converged, seed 1 (6 of 10 seeds)``: an outcome column's head."""
    seeds = df[df["quantity"] == "seed"].iloc[0]
    n, total = int(seeds[f"{s}_{o}_n"]), int(seeds[f"{s}_n"])
    return f"{o}, seed {seed} ({n} of {total} seeds)"


def _table_rows(df: pd.DataFrame) -> pd.DataFrame:
    # the representative seeds are in the column heads of the text tables
    return df[df["quantity"] != "seed"]


def cross_system_markdown(
    df: pd.DataFrame,
    representatives: Mapping[str, Mapping[str, int]],
    notes: Sequence[str],
    systems: Sequence[str],
) -> str:
    """Table 1 as a GitHub-flavoured Markdown table followed by its notes.

    Per system a column per outcome (its representative run, with the outcome's seed count)
    and one of the mean ± std over all seeds.
    """
    header = ["Quantity"]
    for s in systems:
        header += [
            f"{s}: {_outcome_header(df, s, o, seed)}" for o, seed in representatives[s].items()
        ]
        header.append(f"{s}: mean ± std over all seeds")
    lines = [
        "# Cross-system comparison (paper Table 1)",
        "",
        "| " + " | ".join(header) + " |",
        "| " + " | ".join(["---"] + ["---:"] * (len(header) - 1)) + " |",
    ]
    for _, row in _table_rows(df).iterrows():
        cells = [row["label"]]
        for s in systems:
            cells += [fmt(row[f"{s}_{o}"]) for o in representatives[s]]
            cells.append(_summary_cell(row, s))
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines += [f"{i + 1}. {note}" for i, note in enumerate(notes)]
    return "\n".join(lines) + "\n"


_TEX_ESCAPE = {
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\^{}",
}


def tex_escape(text: str) -> str:
    """Escape LaTeX special characters in plain text."""
    return "".join(_TEX_ESCAPE.get(c, c) for c in str(text))


def _tex_text(note: str) -> str:
    out = (
        tex_escape(note).replace("J\\textasciitilde{}\\_H", r"$\tilde J_H$").replace("±", r"$\pm$")
    )
    return out.replace("epsilon =", r"$\epsilon$ =").replace("rho =", r"$\rho$ =")


def cross_system_latex(
    df: pd.DataFrame,
    representatives: Mapping[str, Mapping[str, int]],
    notes: Sequence[str],
    systems: Sequence[str],
) -> str:
    """Table 1 as a LaTeX ``table`` (tabular with hline rules, as in the paper) with notes."""
    labels = {key: tex for key, _, tex in (*INDEX_ROWS, *COST_ROWS, *EV_ROWS)}
    labels["control_result"] = "Control result"
    widths = {s: len(representatives[s]) + 1 for s in systems}
    cols = "l" + "".join("r" * widths[s] for s in systems)
    heads = []
    for s in systems:
        heads += [
            tex_escape(_outcome_header(df, s, o, seed)) for o, seed in representatives[s].items()
        ]
        heads.append(r"mean $\pm$ std ($n$)")
    lines = [
        r"\begin{table}[htbp]",
        r"\centering",
        r"\caption{Comparison of ADHDP performance on different environments: representative run of each outcome and mean $\pm$ standard deviation over seeds}",
        r"\label{tab:cross-system}",
        rf"\begin{{tabular}}{{{cols}}}",
        r"\hline",
        " & "
        + " & ".join(
            rf"\multicolumn{{{widths[s]}}}{{c}}{{\textbf{{{tex_escape(s)}}}}}" for s in systems
        )
        + r" \\",
        " & " + " & ".join(heads) + r" \\",
        r"\hline",
    ]
    for _, row in _table_rows(df).iterrows():
        cells = [labels.get(row["quantity"], tex_escape(row["label"]))]
        for s in systems:
            cells += [tex_escape(fmt(row[f"{s}_{o}"])) for o in representatives[s]]
            cells.append(_summary_cell(row, s).replace("±", r"$\pm$").replace("n=", "$n$="))
        lines.append(" & ".join(cells) + r" \\")
    lines += [
        r"\hline",
        r"\end{tabular}",
        r"\par\smallskip",
        r"\begin{minipage}{\linewidth}\footnotesize",
    ]
    lines += [rf"{i + 1}. {_tex_text(note)}\\" for i, note in enumerate(notes)]
    lines += [r"\end{minipage}", r"\end{table}"]
    return "\n".join(lines) + "\n"


def _atomic_write_csv(df: pd.DataFrame, path: str | Path) -> Path:
    return write_text(df.to_csv(index=False, float_format="%.10g"), path)


def aggregate(
    evaluation_paths: Sequence[str | Path],
    indices_paths: Sequence[str | Path],
    representative_paths: Sequence[str | Path],
    outputs: Mapping[str, str | Path],
    projection: str = "pca",
    episode: str = "final",
    systems: Sequence[str] | None = None,
    index_settings: Mapping[str, Any] | None = None,
    horizon: int | None = None,
) -> dict[str, Path]:
    """Write every table from the records; return name -> path.

    outputs: paths for ``cross_system_csv``, ``cross_system_md``, ``cross_system_tex``,
    ``runs``, ``indices_long``, ``indices_summary`` (all of :data:`TABLE_FILES`).
    projection, episode: the landscape of Table 1 (the paper's: pca, final). systems: column
    order (default: sorted names). index_settings, horizon: stated in the notes.
    """
    missing = [k for k in TABLE_FILES if k not in outputs]
    if missing:
        raise CriticLandscapeError(f"aggregate: no output path for {missing}")
    evaluations = read_records(evaluation_paths)
    indices = read_records(indices_paths)
    reps = {r["system"]: r for r in read_records(representative_paths)}
    seeds = {s: representative_seeds(r) for s, r in reps.items()}
    systems = list(systems) if systems is not None else sorted({r["system"] for r in evaluations})
    runs = runs_frame(evaluations, seeds)
    long = indices_long_frame(indices)
    available = set(zip(long["projection"], long["episode"], strict=True))
    if (projection, str(episode)) not in available:
        raise CriticLandscapeError(
            f"Table 1 uses projection {projection!r} at episode {episode!r}, but the indices have only "
            f"{sorted(available)}; set tables.projection / tables.episode to one of them"
        )
    table = cross_system_frame(runs, long, seeds, projection, str(episode), systems)
    notes = table_notes(reps, projection, str(episode), index_settings, horizon)
    written = {
        "cross_system_csv": _atomic_write_csv(table, outputs["cross_system_csv"]),
        "cross_system_md": write_text(
            cross_system_markdown(table, seeds, notes, systems), outputs["cross_system_md"]
        ),
        "cross_system_tex": write_text(
            cross_system_latex(table, seeds, notes, systems), outputs["cross_system_tex"]
        ),
        "runs": _atomic_write_csv(runs, outputs["runs"]),
        "indices_long": _atomic_write_csv(long, outputs["indices_long"]),
        "indices_summary": _atomic_write_csv(
            indices_summary_frame(long), outputs["indices_summary"]
        ),
    }
    return {k: Path(v) for k, v in written.items()}


# --- across-seed statistics (critic_landscape.analysis.stats) ---------------------------------------------


def stats_frame(
    evaluations: Sequence[Mapping[str, Any]], indices: Sequence[Mapping[str, Any]]
) -> pd.DataFrame:
    """The tidy run table of :mod:`critic_landscape.analysis.stats`: one row per system x seed x
    projection x episode with the four landscape indices (None -> NaN), the run's normalized and
    mean cost and its ``diverged``/``success``/``converged`` outcomes (0/1; converged: the
    evaluation's ``failed`` is false and the run did not diverge)."""
    from critic_landscape.analysis.stats import LANDSCAPE_INDICES, TABLE_COLUMNS

    runs = {(r["system"], int(r["seed"])): r for r in evaluations}
    rows = []
    for rec in indices:
        key = (rec["system"], int(rec["seed"]))
        if key not in runs:
            raise CriticLandscapeError(
                f"indices of {key[0]} seed {key[1]} have no evaluation record"
            )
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
            raise CriticLandscapeError(
                f"evaluation record of {key[0]} seed {key[1]} lacks 'failed'"
            )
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

    Writes ``runs.csv``, ``index_summary.csv``, ``correlations.csv``, ``correlations.md`` into
    ``out_dir`` (stats.write_stats) and ``auroc.csv`` and ``auroc.md``
    (separation.write_separation, docs/statistics.md). The workflow draws the figures in their
    own job (critic_landscape.figures.stats and .separation), so that a figure setting does not
    rerun the statistics.
    """
    from critic_landscape.analysis.separation import write_separation
    from critic_landscape.analysis.stats import write_stats

    table = stats_frame(read_records(evaluation_paths), read_records(indices_paths))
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
