"""The verdict table's numbers: each measurement at each landmark episode, read from the
analyses' files (critic and actor landscape indices, the TD spectrum, the truth, the closed
loop) and the run's outcome from its evaluation record.

A measurement is a dict ``{"id", "label", "section", "values": {episode: number or None}}``;
its ``id`` is the candidate name the study's findings table uses.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.explain.plan import ExplainPlan

LANDSCAPE_INDICES = {
    "sharpness": "sharpness",
    "basin_area_fraction": "basin fraction",
    "log_kappa": "log κ",
}
TD_STATISTICS = {
    "spectral_abscissa": "spectral abscissa max Re λ",
    "feature_spectral_abscissa": "feature part's abscissa",
    "relative_abscissa": "relative abscissa",
    "step_spectral_radius": "step spectral radius ρ(I + lr A)",
}
TRUTH_STATISTICS = {
    "spearman": "Spearman of J and Q",
    "rmse_relative": "relative RMSE of J",
    "actor_agreement": "actor update agrees with the truth",
    "signal_cosine": "cosine of dJ/du and dQ/du",
}
CLOSED_LOOP_STATISTICS = {
    "roa_share": "region-of-attraction share",
    "spectral_radius": "closed-loop spectral radius",
    "limit_cycle_theta_amplitude": "limit cycle amplitude in θ [rad]",
}
BATCH_NAMES = {"own": "own batch", "probe": "probe", "onpolicy": "on-policy pool"}


def number(value: Any) -> float | None:
    """A finite float, else None (JSON null: undefined)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _row(id_: str, label: str, section: str, values: Mapping[int, Any]) -> dict[str, Any]:
    return {"id": id_, "label": label, "section": section,
            "values": {str(ep): number(v) for ep, v in values.items()}}  # fmt: skip


def _indices(path: Path) -> dict[str, Any] | None:
    from critic_landscape.indices.index_file import indices_from_file

    try:
        return indices_from_file(path)
    except CriticLandscapeError:
        return None  # an undefined landscape (a comparable one without a batch)


def landscape_rows(plan: ExplainPlan, files: Mapping[str, Path], prefix: str,
                   section: str, batches: tuple[str, ...]) -> list[dict[str, Any]]:  # fmt: skip
    """Indices of the landscape files ``{prefix}_{batch}_{episode}`` (critic) or
    ``{prefix}_{episode}`` (actor, ``batches`` ("",))."""
    rows = []
    for batch in batches:
        found = {}
        for ep in plan.landmarks.values():
            name = f"{prefix}_{batch}_{ep}" if batch else f"{prefix}_{ep}"
            if name in files:
                found[ep] = _indices(files[name])
        if not found:
            continue
        for key, label in LANDSCAPE_INDICES.items():
            id_ = f"{prefix}_{batch}_{key}" if batch else f"{prefix}_{key}"
            where = f", {BATCH_NAMES[batch]}" if batch else ""
            values = {ep: (None if ind is None else ind.get(key)) for ep, ind in found.items()}
            rows.append(_row(id_, f"{label}{where}", section, values))
    return rows


def _at(ds, name: str, episodes: list[int]) -> dict[int, Any]:
    """``ds[name]`` at each of ``episodes`` it holds (averaged over any other dimension)."""
    have = [int(e) for e in ds["episode"].values]
    values = ds[name].values
    out = {}
    for ep in episodes:
        if ep in have:
            v = np.asarray(values[have.index(ep)], float)
            out[ep] = float(np.nanmean(v)) if np.isfinite(v).any() else None
    return out


def _series_rows(path: Path, kind: str, stats: Mapping[str, str], id_prefix: str,
                 label_suffix: str, section: str, episodes: list[int]) -> list[dict[str, Any]]:  # fmt: skip
    from critic_landscape.files.io import open_file

    with open_file(path, kind) as ds:
        rows = []
        for key, label in stats.items():
            if key not in ds:
                continue
            values = _at(ds, key, episodes)
            if not any(v is not None for v in values.values()):
                continue  # e.g. a cosine of a bang-bang actuator: not defined for this system
            rows.append(_row(f"{id_prefix}{key}", f"{label}{label_suffix}", section, values))
    return rows


def measurements(plan: ExplainPlan, files: Mapping[str, Path]) -> list[dict[str, Any]]:
    """Every measurement of the verdict table, in the page's order."""
    eps = list(plan.landmarks.values())
    rows = landscape_rows(plan, files, "landscape", "critic landscape", ("own", "probe"))
    if "td_spectrum" in files:
        rows += _series_rows(files["td_spectrum"], "td_spectrum", TD_STATISTICS, "td_", "",
                             "TD spectrum", eps)  # fmt: skip
    for batch in BATCH_NAMES:
        if f"truth_{batch}" in files:
            rows += _series_rows(files[f"truth_{batch}"], "truth", TRUTH_STATISTICS,
                                 f"truth_{batch}_", f", {BATCH_NAMES[batch]}",
                                 "critic against the truth", eps)  # fmt: skip
    if "closed_loop" in files:
        rows += _series_rows(files["closed_loop"], "closed_loop", CLOSED_LOOP_STATISTICS,
                             "closed_loop_", "", "closed loop", eps)  # fmt: skip
    rows += landscape_rows(plan, files, "actor", "actor landscape", ("",))
    return rows


def outcome(plan: ExplainPlan, files: Mapping[str, Path]) -> dict[str, Any] | None:
    """The run's outcome: ``converged``/``failed`` by the pipeline's rule with the normalized
    cost, or (a run outside the pipeline) the final actor's mean return on its environment."""
    if "outcome" not in files:
        return None
    record = json.loads(Path(files["outcome"]).read_text())
    if "mean_return" in record:
        return {"verdict": None, "mean_return": number(record["mean_return"]),
                "std_return": number(record["std_return"]), "episodes": int(record["episodes"]),
                "env_id": record["env_id"], "mean_length": number(record["mean_length"])}  # fmt: skip
    from critic_landscape.analysis.representatives import run_outcome

    out = {"verdict": run_outcome(record), "normalized_cost": number(record.get("normalized_cost")),
           "diverged": bool(record.get("diverged", False)), "failed": bool(record.get("failed", False))}  # fmt: skip
    for key in ("steps", "horizon"):
        if key in record:
            out[key] = int(record[key])
    return out
