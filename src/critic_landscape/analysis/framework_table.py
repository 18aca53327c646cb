"""The actor landscapes' indices of the representative runs as one small table (CSV, Markdown).

Input: one record per representative landscape, the dict of
:func:`critic_landscape.indices.compute.compute_indices` (or ``indices_from_file``) of its actor
landscape with the landscape's identity added: ``system``, ``outcome`` (``converged`` /
``failed``, the representative's), ``projection``, ``episode`` (``final``, ``mid`` or a number)
and optionally ``seed``, as the indices JSON files of :mod:`critic_landscape.analysis.job_json` add
them. The indices are those of the critic landscapes (docs/statistics.md), computed on
L_a(alpha, beta) instead of L.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.tables import CSV_FLOAT_FORMAT, TABLE_DIGITS
from critic_landscape.files.io import float_or_nan, write_csv, write_text
from critic_landscape.files.markdown import format_number, markdown_table

#: Identity columns every record must carry, then the indices drawn from compute_indices.
ACTOR_TABLE_IDENTITY = ("system", "outcome", "projection", "episode")
ACTOR_TABLE_INDICES = ("sharpness", "basin_area", "log_kappa")
ACTOR_TABLE_COLUMNS = ("system", "outcome", "seed", "projection", "episode", *ACTOR_TABLE_INDICES)
ACTOR_TABLE_HEADERS = {
    "system": "System",
    "outcome": "Outcome",
    "seed": "Seed",
    "projection": "Projection",
    "episode": "Episode",
    "sharpness": "Sharpness (IQR-normalized)",
    "basin_area": "Basin area (α-β units²)",
    "log_kappa": "log κ",
}
ACTOR_TABLE_NOTES = (
    "Indices of the actor loss landscape L_a(α, β) under the frozen critic (the reference "
    "episode's end weights), on the plane through the episode-end actor weights, centred at the "
    "reference episode's end actor weights; definitions as for the critic landscapes.",
    "Sharpness: the maximum of the IQR-normalized rise of L_a over its centre value on the "
    "circle of radius ε around the centre (-).",
    "Basin area: the area of the grid where the IQR-normalized rise is at most ρ, in plane units².",
    "log κ: ln(|λ|max / |λ|min) of the Hessian of a quadratic fit around the centre (-); n/a "
    "where it cannot be computed (the indices' reasons say why).",
)


def actor_indices_frame(records: Sequence[Mapping[str, Any]]) -> pd.DataFrame:
    """One row per record with the columns :data:`ACTOR_TABLE_COLUMNS`, in the records' order.

    A record lacking an identity key or an index is refused, naming it; an index that is None
    (a strict-JSON file's non-finite value) becomes NaN, a missing seed an empty cell.
    """
    if not records:
        raise CriticLandscapeError("no actor-landscape index JSON files to tabulate")
    rows = []
    for i, record in enumerate(records):
        missing = [k for k in (*ACTOR_TABLE_IDENTITY, *ACTOR_TABLE_INDICES) if k not in record]
        if missing:
            raise CriticLandscapeError(
                f"actor-landscape index JSON {i} lacks {', '.join(missing)} (records are "
                "compute_indices dicts with system, outcome, projection and episode added)"
            )
        row = {k: str(record[k]) for k in ACTOR_TABLE_IDENTITY}
        seed = record.get("seed")
        row["seed"] = int(seed) if seed is not None else pd.NA
        row.update({k: float_or_nan(record[k]) for k in ACTOR_TABLE_INDICES})
        rows.append(row)
    return pd.DataFrame(rows, columns=list(ACTOR_TABLE_COLUMNS)).astype({"seed": "Int64"})


def actor_indices_markdown(df: pd.DataFrame) -> str:
    """The table as GitHub-flavoured Markdown (four significant digits) followed by its notes."""
    columns = list(ACTOR_TABLE_COLUMNS)
    text_columns = len(columns) - len(ACTOR_TABLE_INDICES)
    rows = [
        [
            *(format_number(row[c], missing="") for c in columns[:text_columns]),
            *(format_number(row[c], **TABLE_DIGITS) for c in ACTOR_TABLE_INDICES),
        ]
        for _, row in df.iterrows()
    ]
    header = [ACTOR_TABLE_HEADERS[c] for c in columns]
    align = ["---"] * text_columns + ["---:"] * len(ACTOR_TABLE_INDICES)
    lines = ["# Actor-landscape indices of the representative runs", ""]
    lines += [*markdown_table(header, rows, align), ""]
    lines += [f"{i + 1}. {note}" for i, note in enumerate(ACTOR_TABLE_NOTES)]
    return "\n".join(lines) + "\n"


def write_actor_indices_table(
    records: Sequence[Mapping[str, Any]], csv_path: str | Path, md_path: str | Path
) -> dict[str, Path]:
    """Write :func:`actor_indices_frame` of ``records`` as CSV (ten significant digits, as the
    other tables) and as Markdown; return ``{"csv": path, "md": path}``."""
    df = actor_indices_frame(records)
    return {
        "csv": Path(write_csv(df, csv_path, CSV_FLOAT_FORMAT)),
        "md": Path(write_text(actor_indices_markdown(df), md_path)),
    }
