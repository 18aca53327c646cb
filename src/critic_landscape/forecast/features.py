"""The landmark study's features of one run (docs/forecast_protocol.md, sections 3-5): one row
per landmark episode k, from what exists at the end of episode k only.

The rows are built from the pipeline's own per-run outputs, so the study adds no per-run job:
the run file (episode lengths, failures, weights: the baseline), its evaluation (the outcome),
its truth file (the critic against the truth), its closed-loop file (the actor), its TD
spectrum on the probe, and its comparable probe landscapes on the random plane. A file that is
absent (its step switched off) leaves its candidates NaN. :func:`run_rows` takes arrays and
mappings; :func:`run_rows_from_files` reads the files, at the edge.

Candidates the pipeline cannot give without looking past episode k are left out of the rows
(an absent column is a candidate not measured), named in :data:`NOT_MEASURED` with the reason:
the PCA plane of the comparable landscapes is fitted to the whole run's path, and no landscape
is made on the on-policy pool (docs/forecast_protocol.md, amendment 1).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

NOT_MEASURED = {
    **{
        f"probe_pca_{name}": "the comparable PCA plane is fitted to the whole run's path, "
        "later episodes included"
        for name in ("sharpness", "basin", "log_kappa")
    },
    **{
        f"onpolicy_{plane}_{name}": "no landscape is made on the on-policy pool"
        for plane in ("random", "pca")
        for name in ("sharpness", "basin", "log_kappa")
    },
}
INDEX_NAMES = {"sharpness": "sharpness", "basin": "basin_area_fraction", "log_kappa": "log_kappa"}


def _log(v: float) -> float:
    return math.log(v) if v > 0 and math.isfinite(v) else float("nan")


def at_risk(
    model: str,
    k: int,
    lengths: np.ndarray,
    failed: np.ndarray,
    max_steps: int,
    weights_ok: np.ndarray,
) -> str:
    """'' when the run is at risk at the end of episode k, else the rule that leaves it out:
    ``diverged`` (it did not run episode k to its end), ``weights`` (its weights at the end of
    episode k are not finite or beyond the limit), ``balanced`` (cart-pole: an episode 1..k ran
    max_steps without failure). lengths, failed, weights_ok: (episodes run,)."""
    if lengths.size < k:
        return "diverged"
    if not bool(weights_ok[k - 1]):
        return "weights"
    if model == "cartpole":
        done = (lengths[:k] >= max_steps) & ~failed[:k].astype(bool)
        if done.any():
            return "balanced"
    return ""


def run_rows(
    run: Mapping[str, Any],
    outcome_failed: bool,
    landmarks: Sequence[int],
    truth: Mapping[str, np.ndarray] | None = None,
    closed_loop: Mapping[str, np.ndarray] | None = None,
    td: Mapping[str, np.ndarray] | None = None,
    indices: Mapping[int, Mapping[str, Any]] | None = None,
) -> list[dict[str, Any]]:
    """The rows of one run at ``landmarks``.

    run: ``model``, ``seed``, ``max_steps``, ``weight_limit``, ``episode_length`` (E,),
    ``episode_failed`` (E,), ``critic_weights`` (E, Pc), ``actor_weights`` (E, Pa), and
    ``reinforcement_per_failure`` (the cart-pole's r at a failure step, -1; None where the run
    file does not hold the episode's return). truth, closed_loop, td: per-episode arrays keyed
    by variable, with ``episode`` (n,); indices: episode -> the random-plane probe index record.
    """
    lengths = np.asarray(run["episode_length"], np.int64)
    failed = np.asarray(run["episode_failed"], bool)
    wc = np.asarray(run["critic_weights"], np.float64)
    wa = np.asarray(run["actor_weights"], np.float64)
    limit = float(run.get("weight_limit") or np.inf)
    norms_c, norms_a = np.linalg.norm(wc, axis=1), np.linalg.norm(wa, axis=1)
    weights_ok = (
        np.isfinite(norms_c)
        & np.isfinite(norms_a)
        & (np.abs(wc).max(axis=1, initial=0) <= limit)
        & (np.abs(wa).max(axis=1, initial=0) <= limit)
    )
    r_fail = run.get("reinforcement_per_failure")
    rows = []
    for k in landmarks:
        left = at_risk(run["model"], int(k), lengths, failed, int(run["max_steps"]), weights_ok)
        row: dict[str, Any] = {
            "seed": int(run["seed"]),
            "failed": int(bool(outcome_failed)),
            "landmark": int(k),
            "at_risk": left == "",
            "left_out": left,
        }
        reached = lengths.size >= k
        row["log_mean_length"] = _log(float(lengths[:k].mean())) if reached else math.nan
        row["log_length"] = _log(float(lengths[k - 1])) if reached else math.nan
        row["return_so_far"] = (
            float(r_fail) * float(failed[:k].sum()) if reached and r_fail is not None else math.nan
        )
        row["log_critic_norm"] = _log(float(norms_c[k - 1])) if reached else math.nan
        row["log_actor_norm"] = _log(float(norms_a[k - 1])) if reached else math.nan
        row.update(_at_episode(truth, k, _TRUTH))
        row.update(_at_episode(closed_loop, k, _CLOSED_LOOP))
        row.update(_at_episode(td, k, _TD))
        record = (indices or {}).get(int(k))
        for name, key in INDEX_NAMES.items():
            value = record.get(key) if record and record.get("defined", True) else None
            row[f"probe_random_{name}"] = float(value) if value is not None else math.nan
        rows.append(row)
    return rows


# candidate column -> the per-episode variable it is read from (a per-dimension variable is
# averaged over the control dimensions)
_TRUTH = {
    "truth_spearman": "spearman",
    "truth_rel_rmse": "rmse_relative",
    "truth_direction_agreement": "actor_agreement",
    "truth_gradient_cosine": "signal_cosine",
}
_CLOSED_LOOP = {"roa_share": "roa_share", "closed_loop_radius": "spectral_radius"}
_TD = {
    "td_feature_abscissa": "feature_spectral_abscissa",
    "td_curvature_abscissa": "curvature_spectral_abscissa",
    "td_relative_abscissa": "relative_abscissa",
    "td_step_radius": "step_spectral_radius",
}


def _at_episode(
    data: Mapping[str, np.ndarray] | None, k: int, names: Mapping[str, str]
) -> dict[str, float]:
    out = {column: math.nan for column in names}
    if data is None:
        return out
    rows = np.flatnonzero(np.asarray(data["episode"]) == k)
    if rows.size == 0:
        return out
    for column, variable in names.items():
        if variable in data:
            value = np.asarray(data[variable], np.float64)[rows[0]]
            out[column] = float(np.nanmean(value)) if np.any(np.isfinite(value)) else math.nan
    return out


def _read_variables(path: str | Path | None, names: Sequence[str]) -> dict[str, np.ndarray] | None:
    if path is None or not Path(path).exists():
        return None
    from critic_landscape.files.ncfile import read_nc, values_in

    ds = read_nc(path, variables=tuple(names))
    return {name: values_in(ds, name) for name in names if name in ds.variables}


def run_rows_from_files(
    run_path: str | Path,
    evaluation_path: str | Path,
    landmarks: Sequence[int],
    truth_path: str | Path | None = None,
    closed_loop_path: str | Path | None = None,
    td_path: str | Path | None = None,
    index_paths: Mapping[int, str | Path] | None = None,
) -> list[dict[str, Any]]:
    """:func:`run_rows` of a run's files (the edge); an absent optional file leaves its
    candidates NaN."""
    from critic_landscape.analysis.representatives import run_outcome
    from critic_landscape.files.ncfile import read_nc, values_in

    ds = read_nc(
        run_path,
        variables=("episode", "episode_length", "episode_failed", "critic_weights",
                   "actor_weights"),
    )  # fmt: skip
    settings = json.loads(ds.attrs["config"])
    model = settings["model"]
    run = {
        "model": model,
        "seed": int(ds.attrs["seed"]),
        "max_steps": int(settings["max_steps"]),
        "weight_limit": settings.get("weight_limit"),
        "episode_length": values_in(ds, "episode_length"),
        "episode_failed": values_in(ds, "episode_failed"),
        "critic_weights": values_in(ds, "critic_weights"),
        "actor_weights": values_in(ds, "actor_weights"),
        # the cart-pole's reinforcement: -1 at the failure step, 0 at every other step
        "reinforcement_per_failure": -1.0 if model == "cartpole" else None,
    }
    record = json.loads(Path(evaluation_path).read_text())
    truth = _read_variables(truth_path, ("episode", *_TRUTH.values()))
    closed_loop = _read_variables(closed_loop_path, ("episode", *_CLOSED_LOOP.values()))
    td = _read_variables(td_path, ("episode", *_TD.values()))
    indices = {
        int(k): json.loads(Path(p).read_text())
        for k, p in (index_paths or {}).items()
        if Path(p).exists()
    }
    return run_rows(
        run, outcome_event(model, bool(ds.attrs["diverged"]), run_outcome(record)),
        landmarks, truth, closed_loop, td, indices,
    )  # fmt: skip


def outcome_event(model: str, diverged: bool, outcome: str) -> bool:
    """The study's outcome event (docs/forecast_protocol.md section 1): on the cart-pole (C1,
    C2), failed (``outcome`` of ``analysis.representatives.run_outcome``: the frozen final
    policy does not run the evaluation horizon, or the run diverged); on the spacecraft (C3,
    C4), diverged (the run file's ``diverged``), however its frozen policy then fares."""
    return diverged if model == "spacecraft" else outcome == "failed"


def with_split(
    rows: Sequence[Mapping[str, Any]], configuration: str, training_seeds: Sequence[int]
) -> list[dict[str, Any]]:
    """``rows`` of one configuration's runs with ``configuration`` and ``split`` (training for
    a seed of ``training_seeds``, else held_out) set."""
    training = {int(s) for s in training_seeds}
    return [
        {
            "configuration": configuration,
            "split": "training" if int(row["seed"]) in training else "held_out",
            **row,
        }
        for row in rows
    ]
