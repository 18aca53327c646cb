"""The paper's tables written from the records: Table 1 as CSV, Markdown and LaTeX, and the
tidy tables as CSV.

Inputs are the pipeline's JSON files (:mod:`critic_landscape.analysis.job_json`):

- evaluation JSON (``results/evaluation/{system}/seed{seed}.json``): the dict of
  :func:`critic_landscape.adhdp.evaluation.evaluate_run_file` (``normalized_cost``,
  ``mean_cost``, ``failed``, ``steps``, ...) plus ``system``, ``seed`` and the run's
  ``episodes_run``, ``success``, ``diverged``;
- indices JSON (``results/indices/{system}/seed{seed}/{projection}/{episode}.json``): the
  dict of :func:`critic_landscape.indices.index_file.indices_from_file` (``sharpness``,
  ``basin_area``, ``basin_area_connected``, ``log_kappa``, ``hessian_eigenvalues``,
  ``epsilon``, ``rho``, ...) plus ``system``, ``seed``, ``projection``, ``episode`` and the
  landscape's ``reference_episode`` and ``explained_variance_ratio``;
- representative JSON (``results/representative/{system}.json``,
  :mod:`critic_landscape.analysis.representatives`).

Outputs (:func:`aggregate`, the frames of :mod:`critic_landscape.analysis.frames`):
``cross_system.{csv,md,tex}`` (paper Table 1 for the representative run of each outcome of
each system, converged and failed, with the outcome's seed count, beside mean, standard
deviation and count over all seeds, and the PCA explained variance), ``runs.csv`` (one row per
run), ``indices_long.csv`` (tidy: one row per run x projection x episode x index) and
``indices_summary.csv`` (mean, std, median, quartiles per system x projection x episode x
index).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.frames import (
    COST_ROWS,
    EV_ROWS,
    INDEX_ROWS,
    PROBE_ROWS,
    cross_system_frame,
    indices_long_frame,
    indices_summary_frame,
    runs_frame,
)
from critic_landscape.analysis.job_json import iter_json_files, read_json_files
from critic_landscape.analysis.representatives import REPRESENTATIVE_RULE, representative_seeds
from critic_landscape.files.io import write_csv, write_text
from critic_landscape.files.markdown import format_number, markdown_table
from critic_landscape.indices.compute import SHAPE_RULE

TABLE_FILES = (
    "cross_system_csv",
    "cross_system_md",
    "cross_system_tex",
    "runs",
    "indices_long",
    "indices_summary",
)
# Floats in the tables' CSV files (and curvature.csv): ten significant digits; the stats
# files keep pandas' shortest round-trip repr.
CSV_FLOAT_FORMAT = "%.10g"


# --- Table 1's landscape-shape rows ---------------------------------------------------------------

# The paper's words in Table 1's "Landscape shape" row, per model.
PAPER_SHAPE = {"cartpole": "Sloped", "spacecraft": "non-convex"}
SHAPE_ROWS = ("landscape_shape_paper", "landscape_shape", "local_minima", "basin_regions")
# The fields of an indices JSON that landscape_shape_rows reads.
SHAPE_FIELDS = ("system", "seed", "projection", "episode", "landscape_shape", "local_minima")
SHAPE_FIELDS += ("local_minima_interior", "basin_regions")


def _model_of(system: str, runs: pd.DataFrame) -> str | None:
    rows = runs[runs["system"] == system]
    if "model" in rows and len(rows) and isinstance(rows["model"].iloc[0], str):
        return rows["model"].iloc[0]
    return None


def _counts(values: Sequence[Any]) -> str:
    """``single-slope 6, multi-basin 4 (n=10)``: the classes of the seeds, most frequent first."""
    known = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    if not known:
        return "n/a"
    tally = pd.Series(known).value_counts(sort=False)
    tally = tally.sort_values(ascending=False, kind="stable")
    return ", ".join(f"{k} {int(v)}" for k, v in tally.items()) + f" (n={len(known)})"


def _range_cell(values: Sequence[Any]) -> str:
    v = [int(x) for x in values if x is not None and not (isinstance(x, float) and math.isnan(x))]
    if not v:
        return "n/a"
    return f"median {float(np.median(v)):g}, {min(v)}-{max(v)} (n={len(v)})"


def landscape_shape_rows(
    indices: Sequence[Mapping[str, Any]],
    runs: pd.DataFrame,
    representatives: Mapping[str, Mapping[str, int]],
    systems: Sequence[str],
    projection: str = "pca",
    episode: str = "final",
) -> pd.DataFrame:
    """Table 1's "landscape shape" row, measured, beside the paper's words (:data:`SHAPE_ROWS`).

    Rows in :func:`cross_system_frame`'s columns: the paper's word for the system's model, the
    measured class (landscape.indices.SHAPE_RULE) of each representative with the classes'
    counts over all seeds, the grid surface's local minima (interior ones in brackets) and its
    basins (regions at or below rho). Text cells; the counts sit in the ``{system}_mean``
    column.
    """
    sel = {
        (r["system"], int(r["seed"])): r
        for r in indices
        if r["projection"] == projection and str(r["episode"]) == str(episode)
    }
    rows = []
    for key, label in (
        ("landscape_shape_paper", "Landscape shape, the paper's words"),
        (
            "landscape_shape",
            "Landscape shape, measured (single-slope / single-basin / multi-basin)",
        ),
        ("local_minima", "Local minima of the grid surface (interior)"),
        ("basin_regions", "Basins: regions at or below rho"),
    ):
        row: dict[str, Any] = {"quantity": key, "label": label}
        for s in systems:
            recs = [r for (sys_, _), r in sorted(sel.items()) if sys_ == s]
            for o, seed in representatives[s].items():
                rec = sel.get((s, int(seed)), {})
                n_o = int(((runs["system"] == s) & (runs["outcome"] == o)).sum())
                if key == "landscape_shape_paper":
                    value: Any = PAPER_SHAPE.get(_model_of(s, runs) or "", "n/a")
                elif key == "local_minima":
                    m, mi = rec.get("local_minima"), rec.get("local_minima_interior")
                    value = "n/a" if m is None else f"{m} ({mi})"
                else:
                    v = rec.get(key)
                    value = "n/a" if v is None else str(v)
                row[f"{s}_{o}"] = value
                row[f"{s}_{o}_n"] = n_o
            if key == "landscape_shape_paper":
                row[f"{s}_mean"] = "(one run)"
            elif key == "landscape_shape":
                row[f"{s}_mean"] = _counts([r.get(key) for r in recs])
            else:
                row[f"{s}_mean"] = _range_cell([r.get(key) for r in recs])
            row[f"{s}_std"] = math.nan
            row[f"{s}_n"] = len(recs)
        rows.append(row)
    return pd.DataFrame(rows)


def with_shape_rows(table: pd.DataFrame, shape: pd.DataFrame) -> pd.DataFrame:
    """Table 1 with the landscape-shape rows after the control result, as in the paper."""
    at = int(np.flatnonzero(table["quantity"].to_numpy() == "control_result")[0]) + 1
    return pd.concat([table.iloc[:at], shape, table.iloc[at:]], ignore_index=True)


# --- text formats --------------------------------------------------------------------------------


#: Table 1's numbers (and the actor indices'): four significant digits, scientific (``.3e``)
#: outside :data:`~critic_landscape.files.markdown.SCIENTIFIC_RANGE`, ``n/a`` when missing;
#: the keywords of :func:`~critic_landscape.files.markdown.format_number`.
TABLE_DIGITS: dict[str, str] = {"digits": ".4g", "scientific": ".3e"}


def table_number(value: Any) -> str:
    """One cell of the package's tables (Table 1, the truth table): :data:`TABLE_DIGITS`."""
    return format_number(value, **TABLE_DIGITS)


def _summary_cell(row: Mapping[str, Any], s: str) -> str:
    if isinstance(row[f"{s}_mean"], str):  # a described row (landscape_shape_rows)
        return row[f"{s}_mean"]
    n = int(row[f"{s}_n"])
    if row["quantity"] == "control_result":
        frac = row[f"{s}_mean"]
        return f"{round(frac * n)}/{n} stable" if n else "n/a"
    mean, std = row[f"{s}_mean"], row[f"{s}_std"]
    if n == 0:
        return "n/a"
    return (
        f"{table_number(mean)} ± {table_number(std)} (n={n})"
        if n > 1
        else f"{table_number(mean)} (n=1)"
    )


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
        return "relative default" if v is None else table_number(v)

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
        f"Landscape shape, measured on the normalized grid surface: {SHAPE_RULE}. Local minima: "
        "nodes below all their grid neighbours, edge nodes included (interior ones in brackets).",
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
    rows = []
    for _, row in _table_rows(df).iterrows():
        cells = [row["label"]]
        for s in systems:
            cells += [table_number(row[f"{s}_{o}"]) for o in representatives[s]]
            cells.append(_summary_cell(row, s))
        rows.append(cells)
    align = ["---"] + ["---:"] * (len(header) - 1)
    lines = ["# Cross-system comparison (paper Table 1)", ""]
    lines += [*markdown_table(header, rows, align), ""]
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
    labels.update({key: tex for key, _, _, tex in PROBE_ROWS})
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
            cells += [tex_escape(table_number(row[f"{s}_{o}"])) for o in representatives[s]]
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


# --- the files -----------------------------------------------------------------------------------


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
    probe_indices_paths: Sequence[str | Path] = (),
) -> dict[str, Path]:
    """Write every table from the records; return name -> path.

    outputs: paths for ``cross_system_csv``, ``cross_system_md``, ``cross_system_tex``,
    ``runs``, ``indices_long``, ``indices_summary`` (all of :data:`TABLE_FILES`).
    projection, episode: the landscape of Table 1 (the paper's: pca, final). systems: column
    order (default: sorted names). index_settings, horizon: stated in the notes.
    probe_indices_paths: the probe-batch indices JSON files (``results/indices_probe/...``); when
    given, Table 1 gains the probe batch's sharpness, basin fraction and log kappa
    (:data:`~critic_landscape.analysis.frames.PROBE_ROWS`) beside the own batch's.
    """
    missing = [k for k in TABLE_FILES if k not in outputs]
    if missing:
        raise CriticLandscapeError(f"aggregate: no output path for {missing}")
    evaluations = read_json_files(evaluation_paths)
    reps = {r["system"]: r for r in read_json_files(representative_paths)}
    seeds = {s: representative_seeds(r) for s, r in reps.items()}
    systems = list(systems) if systems is not None else sorted({r["system"] for r in evaluations})
    runs = runs_frame(evaluations, seeds)
    # The indices stream: each record is read once, its rows of indices_long kept and, for
    # Table 1's plane and episode, the few fields of its landscape shape; a run's records are
    # not all held at once.
    shape_records: list[dict[str, Any]] = []

    def own_records() -> Iterator[dict[str, Any]]:
        for rec in iter_json_files(indices_paths):
            if rec["projection"] == projection and str(rec["episode"]) == str(episode):
                shape_records.append({k: rec[k] for k in SHAPE_FIELDS if k in rec})
            yield rec

    long = indices_long_frame(own_records())
    available = set(zip(long["projection"], long["episode"], strict=True))
    if (projection, str(episode)) not in available:
        raise CriticLandscapeError(
            f"Table 1 uses projection {projection!r} at episode {episode!r}, but the indices have only "
            f"{sorted(available)}; set tables.projection / tables.episode to one of them"
        )
    probe_long = None
    if probe_indices_paths:
        batches: set[str] = set()

        def probe_records() -> Iterator[dict[str, Any]]:
            for rec in iter_json_files(probe_indices_paths):
                batches.add(str(rec.get("batch")))
                yield rec

        probe_long = indices_long_frame(probe_records())
        other = sorted(batches - {"probe"})
        if other:
            raise CriticLandscapeError(
                f"probe_indices_paths hold records of batch(es) {other}, not the probe batch"
            )
    table = cross_system_frame(
        runs, long, seeds, projection, str(episode), systems, probe_long=probe_long
    )
    shape = landscape_shape_rows(shape_records, runs, seeds, systems, projection, str(episode))
    table = with_shape_rows(table, shape)
    notes = table_notes(reps, projection, str(episode), index_settings, horizon)
    written = {
        "cross_system_csv": write_csv(table, outputs["cross_system_csv"], CSV_FLOAT_FORMAT),
        "cross_system_md": write_text(
            cross_system_markdown(table, seeds, notes, systems), outputs["cross_system_md"]
        ),
        "cross_system_tex": write_text(
            cross_system_latex(table, seeds, notes, systems), outputs["cross_system_tex"]
        ),
        "runs": write_csv(runs, outputs["runs"], CSV_FLOAT_FORMAT),
        "indices_long": write_csv(long, outputs["indices_long"], CSV_FLOAT_FORMAT),
        "indices_summary": write_csv(
            indices_summary_frame(long), outputs["indices_summary"], CSV_FLOAT_FORMAT
        ),
    }
    return {k: Path(v) for k, v in written.items()}
