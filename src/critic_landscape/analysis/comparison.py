"""The off-policy follow-up's comparison (docs/offpolicy.md): chosen representative runs side by
side (e.g. convergent SAC, divergent SAC, divergent ADHDP), one row each: their control result,
normalized cost, landscape indices on one plane and episode and, for twin critics, the heads'
losses at the centre.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from critic_landscape import CriticLandscapeError
from critic_landscape.files.io import write_csv, write_text

# (column, index JSON key) of the indices shown
INDEX_COLUMNS = (
    ("loss at centre", "loss_center"),
    ("sharpness", "sharpness"),
    ("basin area / grid area", "basin_area_fraction"),
    ("log kappa (plane Hessian)", "plane_log_kappa"),
)


def comparison_frame(
    runs: Sequence[Mapping[str, Any]],
    indices: Sequence[str | Path],
    evaluations: Sequence[str | Path],
    head_losses: Sequence[Sequence[float] | None],
) -> pd.DataFrame:
    """One row per chosen run: runs[i] has ``label``, ``system``, ``outcome``; indices[i] and
    evaluations[i] are its JSON files; head_losses[i] its Q heads' losses at the centre (None
    for an ADHDP critic)."""
    if not (len(runs) == len(indices) == len(evaluations) == len(head_losses)):
        raise CriticLandscapeError("comparison: one indices and evaluation JSON per run")
    rows = []
    for run, ipath, epath, heads in zip(runs, indices, evaluations, head_losses, strict=True):
        idx = json.loads(Path(ipath).read_text())
        ev = json.loads(Path(epath).read_text())
        row: dict[str, Any] = {
            "run": run["label"],
            "system": run["system"],
            "algorithm": str(ev.get("algorithm", "adhdp")).upper(),
            "seed": int(idx["seed"]),
            "outcome": run["outcome"],
            "evaluation": "state limit" if ev.get("failed") else "within limits",
            "final attitude error [rad]": ev.get("final_attitude_error", np.nan),
            "normalized cost J~_H": ev.get("normalized_cost", np.nan),
            # J~_H's gamma = 0.95 per dt step weighs the first second; the mean sees all of it
            "mean stage cost": ev.get("mean_cost", np.nan),
        }
        for column, key in INDEX_COLUMNS:
            value = idx.get(key)
            row[column] = np.nan if value is None else float(value)
        ev_ratio = idx.get("explained_variance_ratio")
        row["PC1 + PC2 variance [%]"] = 100.0 * float(np.sum(ev_ratio[:2])) if ev_ratio else np.nan
        if heads is not None:
            h = np.asarray(heads, dtype=float)
            row["Q head losses at centre"] = " / ".join(f"{v:.3g}" for v in h)
            row["head loss spread"] = float((h.max() - h.min()) / max(np.mean(h), 1e-300))
        else:
            row["Q head losses at centre"] = "one critic"
            row["head loss spread"] = np.nan
        rows.append(row)
    return pd.DataFrame(rows)


def write_comparison_table(frame: pd.DataFrame, csv: str | Path, md: str | Path, note: str) -> None:
    """The comparison as CSV and as a Markdown table with its reading note."""
    write_csv(frame, csv, float_format="%.6g")
    shown = frame.copy()
    for col in shown.columns:
        if shown[col].dtype.kind == "f":
            shown[col] = shown[col].map(lambda v: "-" if not np.isfinite(v) else f"{v:.4g}")
    header = "| " + " | ".join(shown.columns) + " |"
    rule = "| " + " | ".join("---" for _ in shown.columns) + " |"
    lines = ["# Off-policy comparison", "", header, rule]
    lines += [
        "| " + " | ".join(str(v) for v in row) + " |" for row in shown.itertuples(index=False)
    ]
    write_text("\n".join([*lines, "", note, ""]), md)


def head_losses_at_centre(landscape_path: str | Path) -> list[float] | None:
    """Each Q head's loss at the centre of a mean-of-heads landscape; None for one critic."""
    from critic_landscape.files.ncfile import read_nc

    ds = read_nc(landscape_path, kind="landscape", what="landscape file", variables=("head_loss",))
    if "head_loss" not in ds:
        return None
    h = ds["head_loss"]
    return [float(v) for v in h[:, h.shape[1] // 2, h.shape[2] // 2]]
