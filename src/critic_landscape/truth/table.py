"""The table of what the critic gets wrong, per system (CSV + Markdown).

One row per seed x episode x batch from the truth files (kind ``truth``), with the same
seed's and episode's closed-loop numbers (kind ``closed_loop``) beside them, then summary rows
per episode x batch x outcome: the median and the quartiles over the seeds. Per-control
statistics (agreements, strict shares) are averaged over the controls. Outcomes per seed come
from the evaluation JSON files (:func:`seed_outcomes`, by
:func:`critic_landscape.analysis.representatives.run_outcome`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.job_json import read_json_files
from critic_landscape.analysis.representatives import OUTCOMES, run_outcome
from critic_landscape.analysis.tables import CSV_FLOAT_FORMAT, table_number
from critic_landscape.files.io import open_checked, write_csv, write_text
from critic_landscape.files.markdown import markdown_table

# Statistics of the truth file, per episode (per-control ones averaged over the controls).
TRUTH_COLUMNS = ("n_samples", "pearson", "spearman", "rmse_relative", "signal_agreement",
                 "signal_strict_share", "actor_agreement", "actor_strict_share")  # fmt: skip
CLOSED_LOOP_COLUMNS = ("roa_share", "roa_low", "roa_high", "spectral_radius",
                       "limit_cycle_theta_amplitude")  # fmt: skip
VALUE_COLUMNS = (*TRUTH_COLUMNS, *CLOSED_LOOP_COLUMNS)
TRUTH_REQUIRED = ("episode", *TRUTH_COLUMNS)
CLOSED_LOOP_REQUIRED = ("episode", *CLOSED_LOOP_COLUMNS)
TABLE_COLUMNS = ("system", "row", "seed", "outcome", "episode", "batch", *VALUE_COLUMNS)
# The summary rows: the quantiles over the seeds of one episode, batch and outcome.
SUMMARY_ROWS = {"median": 0.5, "q25": 0.25, "q75": 0.75}
TABLE_NOTES = (
    "J: the critic's value; Q: the frozen actor's true action value by rollouts (docs/truth.md).",
    "signal agreement: share of non-tie samples where sign(dJ/du) is the true signal's; actor "
    "agreement: the same for the actor's update direction against the truth's improvement "
    "direction; strict share: share of samples whose truth is no tie; each averaged over the "
    "controls.",
    "RoA share: share of the seeded starts the frozen actor holds, with its 95 % Wilson "
    "interval [low, high] (docs/closed_loop.md).",
    "spectral radius: of the spacecraft's one-step closed-loop Jacobian at its fixed point (n/a: "
    "none found, or the cart-pole); θ amplitude: the cart-pole relay loop's limit cycle [rad].",
    "Summary rows: median [25th, 75th percentile] over the seeds of an outcome at an episode "
    "number and batch.",
)


def seed_outcomes(evaluation_paths: Iterable[str | Path]) -> dict[int, str]:
    """seed -> ``converged`` or ``failed`` of the evaluation JSON files (run_outcome's rule)."""
    return {int(r["seed"]): run_outcome(r) for r in read_json_files(evaluation_paths)}


def _episode_values(ds, names: Sequence[str]) -> dict[str, np.ndarray]:
    out = {}
    for name in names:
        v = ds[name]
        out[name] = (v.mean("action_dim") if "action_dim" in v.dims else v).values.astype(float)
    return out


def truth_rows(
    truth_paths: Sequence[str | Path], closed_loop_paths: Sequence[str | Path],
    outcomes: Mapping[int, str],
) -> pd.DataFrame:  # fmt: skip
    """One row per seed x episode x batch (columns :data:`TABLE_COLUMNS`, ``row`` = ``run``),
    the closed-loop columns NaN where the seed's closed-loop file lacks the episode."""
    if not truth_paths:
        raise CriticLandscapeError("no truth file to tabulate")
    loops: dict[int, dict[int, dict[str, float]]] = {}
    for p in closed_loop_paths:
        ds = open_checked(
            p, kind="closed_loop", required=CLOSED_LOOP_REQUIRED, what="closed-loop file"
        )
        seed = int(ds.attrs.get("seed", -1))
        if seed in loops:
            raise CriticLandscapeError(f"closed-loop file {p}: a second file of seed {seed}")
        vals = _episode_values(ds, CLOSED_LOOP_COLUMNS)
        loops[seed] = {int(e): {k: float(v[i]) for k, v in vals.items()}
                       for i, e in enumerate(ds["episode"].values)}  # fmt: skip
    rows, seen = [], set()
    for p in truth_paths:
        ds = open_checked(p, kind="truth", required=TRUTH_REQUIRED, what="truth file")
        seed, batch = int(ds.attrs.get("seed", -1)), str(ds.attrs.get("batch"))
        if (seed, batch) in seen:
            raise CriticLandscapeError(f"truth file {p}: a second {batch} file of seed {seed}")
        seen.add((seed, batch))
        if outcomes.get(seed) not in OUTCOMES:
            raise CriticLandscapeError(
                f"truth file {p}: seed {seed}'s outcome {outcomes.get(seed)!r} is not one of "
                f"{OUTCOMES}"
            )
        vals = _episode_values(ds, TRUTH_COLUMNS)
        for i, ep in enumerate(ds["episode"].values):
            row = {"system": str(ds.attrs.get("system")), "row": "run", "seed": seed,
                   "outcome": outcomes[seed], "episode": int(ep), "batch": batch}  # fmt: skip
            row.update({k: float(v[i]) for k, v in vals.items()})
            loop = loops.get(seed, {}).get(int(ep), {})
            row.update({k: loop.get(k, np.nan) for k in CLOSED_LOOP_COLUMNS})
            rows.append(row)
    if len({r["system"] for r in rows}) != 1:
        raise CriticLandscapeError("the truth files are of several systems; a table is one's")
    df = pd.DataFrame(rows, columns=list(TABLE_COLUMNS))
    return df.sort_values(["batch", "seed", "episode"], kind="stable").reset_index(drop=True)


def summary_rows(runs: pd.DataFrame) -> pd.DataFrame:
    """Per episode x batch x outcome: the median, 25th and 75th percentile (``row``) of every
    value column over the seeds (NaN left out; NaN where no seed has a value)."""
    out = []
    for (ep, batch, outcome), group in runs.groupby(["episode", "batch", "outcome"], sort=True):
        for name, q in SUMMARY_ROWS.items():
            row = {"system": group["system"].iloc[0], "row": name, "seed": pd.NA,
                   "outcome": outcome, "episode": ep, "batch": batch}  # fmt: skip
            for col in VALUE_COLUMNS:
                v = group[col].to_numpy(float)
                v = v[np.isfinite(v)]
                row[col] = float(np.quantile(v, q)) if v.size else np.nan
            out.append(row)
    return pd.DataFrame(out, columns=list(TABLE_COLUMNS))


def truth_table(
    truth_paths: Sequence[str | Path], closed_loop_paths: Sequence[str | Path],
    outcomes: Mapping[int, str],
) -> pd.DataFrame:  # fmt: skip
    """:func:`truth_rows` followed by their :func:`summary_rows`."""
    runs = truth_rows(truth_paths, closed_loop_paths, outcomes)
    table = pd.concat([runs, summary_rows(runs)], ignore_index=True)
    return table.astype({"seed": "Int64"})


HEADERS = {"n_samples": "n", "pearson": "Pearson", "spearman": "Spearman",
           "rmse_relative": "RMSE / std Q", "signal_agreement": "signal agr.",
           "signal_strict_share": "signal strict", "actor_agreement": "actor agr.",
           "actor_strict_share": "actor strict", "roa_share": "RoA share [low, high]",
           "spectral_radius": "spectral radius", "limit_cycle_theta_amplitude": "θ amplitude [rad]"}  # fmt: skip
_SHOWN = [c for c in VALUE_COLUMNS if c not in ("roa_low", "roa_high")]


def _markdown_cells(
    row: Mapping, low: Mapping | None = None, high: Mapping | None = None
) -> list[str]:
    cells = []
    for c in _SHOWN:
        if low is not None and high is not None:
            cell = f"{table_number(row[c])} [{table_number(low[c])}, {table_number(high[c])}]"
        elif c == "roa_share":
            cell = f"{table_number(row[c])} [{table_number(row['roa_low'])}, {table_number(row['roa_high'])}]"
        else:
            cell = table_number(row[c])
        cells.append(cell)
    return cells


def truth_markdown(table: pd.DataFrame) -> str:
    """The table as Markdown: the runs' rows, then the summary (median [q25, q75]), then notes."""
    system = table["system"].iloc[0]
    header = ["seed", "outcome", "episode", "batch", *(HEADERS[c] for c in _SHOWN)]
    align = ["---:", "---", "---:", "---"] + ["---:"] * len(_SHOWN)
    runs = table[table["row"] == "run"]
    run_rows = [
        [str(r["seed"]), r["outcome"], str(r["episode"]), r["batch"], *_markdown_cells(r)]
        for _, r in runs.iterrows()
    ]
    summary_rows = []
    for (ep, batch, outcome), g in table[table["row"] != "run"].groupby(
        ["episode", "batch", "outcome"], sort=True
    ):
        by = {r["row"]: r for _, r in g.iterrows()}
        at = (runs["episode"] == ep) & (runs["batch"] == batch) & (runs["outcome"] == outcome)
        summary_rows.append(
            [str(int(at.sum())), outcome, str(ep), batch,
             *_markdown_cells(by["median"], by["q25"], by["q75"])]
        )  # fmt: skip
    lines = [f"# What the critic gets wrong: {system}", "", "## Runs", ""]
    lines += markdown_table(header, run_rows, align)
    lines += ["", "## Summary over seeds: median [25th, 75th percentile]", ""]
    lines += markdown_table(["seeds", *header[1:]], summary_rows, align)
    lines.append("")
    lines += [f"{i + 1}. {note}" for i, note in enumerate(TABLE_NOTES)]
    return "\n".join(lines) + "\n"


def write_truth_table(
    truth_paths: Sequence[str | Path], closed_loop_paths: Sequence[str | Path],
    outcomes: Mapping[int, str], csv_path: str | Path, md_path: str | Path,
) -> dict[str, Path]:  # fmt: skip
    """Write :func:`truth_table` as CSV (ten significant digits) and Markdown."""
    table = truth_table(truth_paths, closed_loop_paths, outcomes)
    return {
        "csv": Path(write_csv(table, csv_path, CSV_FLOAT_FORMAT)),
        "md": Path(write_text(truth_markdown(table), md_path)),
    }
