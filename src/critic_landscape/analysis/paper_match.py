"""The spacecraft runs against the paper's run: which unstated choices give the paper's spacecraft?

docs/training.md ("Which unstated choices make the paper's spacecraft?") reads the paper's
spacecraft run (Sec. 4, Fig. 7, Table 1) as five observable facts, :data:`PAPER_SPACECRAFT`:
bounded for all 300 episodes, a frozen final policy that fails, a critic loss that spikes mid-run
and falls, a PCA split of about 81.7 % + 8.4 % and J~_H about 0.149. For every run this module
measures each of them (:func:`run_row`), and for every system (one setting of the unstated
choices) counts and summarizes them over the seeds and says which facts the setting meets
(:func:`setting_rows`, rule :data:`MATCH_RULE`).

Inputs are the pipeline's files: the run (``results/runs/...nc``: ``critic_loss`` per step,
``step_episode``, the ``config`` settings), its evaluation JSON and its PCA final-policy
indices JSON. Files are read with netCDF4 alone (no xarray).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.job_json import read_json_files
from critic_landscape.files.io import write_csv, write_text
from critic_landscape.files.markdown import format_number, markdown_table
from critic_landscape.files.ncfile import read_nc, values_in

# The paper's spacecraft run (Liu, Guo, Gill 2026: Sec. 4.2, Fig. 7 and Table 1).
PAPER_SPACECRAFT: dict[str, float] = {
    "episodes": 300,
    "normalized_cost": 0.149,
    "pc1": 81.7,
    "pc2": 8.4,
}
# How near a setting's median must be to count as the paper's value.
PCA_TOLERANCE = 10.0  # percentage points, on PC1 and on PC2
COST_FACTOR = 2.0  # J~_H within [0.149 / 2, 0.149 x 2]
MATCH_RULE = (
    "A setting meets: bounded, if at least half its runs stay bounded for all their episodes; "
    "failing, if at least half its frozen final policies fail; spiking, if at least one run's "
    "critic loss spikes and falls; PCA, if the median PC1 and PC2 are within "
    f"{PCA_TOLERANCE:g} points of the paper's 81.7 % and 8.4 %; J~_H, if the median J~_H is "
    f"within a factor {COST_FACTOR:g} of the paper's 0.149. It reproduces the paper's run if it "
    "meets all five."
)
CRITERIA = ("bounded", "failing", "spiking", "pca", "cost")
PAPER_MATCH_FILES = ("table_csv", "table_md", "runs_csv")


def loss_profile(
    critic_loss: np.ndarray,
    step_episode: np.ndarray,
    spike_factor: float = 10.0,
    spike_after: int = 10,
) -> dict[str, Any]:
    """Per-episode mean critic loss and whether it spikes mid-run and falls.

    critic_loss (steps,), step_episode (steps,) the 1-based episode of each step. A spike: the
    largest per-episode mean after the first ``spike_after`` episodes exceeds ``spike_factor``
    x the median per-episode mean, and the last episode's mean is below ``spike_factor`` x that
    median again. A non-finite loss (a diverged critic) counts as infinite, so a run that
    explodes has a peak but never falls: no spike.
    """
    loss = np.asarray(critic_loss, dtype=np.float64)
    episode = np.asarray(step_episode, dtype=np.int64)
    if loss.shape != episode.shape:
        raise CriticLandscapeError(
            f"critic_loss {loss.shape} and step_episode {episode.shape} differ in shape"
        )
    if loss.size == 0:
        raise CriticLandscapeError("the run has no critic loss steps")
    loss = np.where(np.isfinite(loss), loss, np.inf)
    episodes = np.unique(episode)
    means = np.array([loss[episode == e].mean() for e in episodes])
    median = float(np.median(means))
    later = means[spike_after:] if means.size > spike_after else means[:0]
    peak = float(later.max()) if later.size else math.nan
    peak_episode = int(episodes[spike_after + int(np.argmax(later))]) if later.size else None
    final = float(means[-1])
    spiked = bool(
        later.size
        and math.isfinite(median)
        and peak > spike_factor * median
        and final < spike_factor * median
    )
    return {
        "loss_median": median,
        "loss_peak": peak,
        "loss_peak_episode": peak_episode,
        "loss_final": final,
        "peak_over_median": peak / median if median > 0 else math.nan,
        "spiked": spiked,
    }


def run_row(
    run_path: str | Path,
    evaluation: Mapping[str, Any],
    indices: Mapping[str, Any],
    spike_factor: float = 10.0,
    spike_after: int = 10,
) -> dict[str, Any]:
    """One run's facts: its setting, divergence, episodes, loss profile, failure, J~_H, PCA."""
    run = read_nc(
        run_path, kind="run", required=("critic_loss", "step_episode"), what="run file",
        variables=("critic_loss", "step_episode"),
    )  # fmt: skip
    settings = json.loads(run.attrs.get("config", "{}"))
    if settings.get("model", run.attrs.get("model")) != "spacecraft":
        raise CriticLandscapeError(f"{run_path}: the paper match is for spacecraft runs")
    profile = loss_profile(
        values_in(run, "critic_loss"), values_in(run, "step_episode"), spike_factor, spike_after
    )
    ev = indices.get("explained_variance_ratio") or [math.nan, math.nan]
    diverged = bool(evaluation["diverged"])
    episodes_run = int(evaluation["episodes_run"])
    return {
        "system": evaluation["system"],
        "seed": int(evaluation["seed"]),
        # a run made before a setting existed has its default (MODEL_DEFAULTS)
        "critic_update": settings.get("critic_update", "si2001"),
        "torque_scale": float(settings.get("torque_scale", 1.0)),
        "input_scale": "scaled"
        if any(v != 1.0 for v in settings.get("input_scale", [1.0]))
        else "raw",
        "failure_reward": settings.get("failure_reward"),
        "episodes": int(settings.get("episodes", episodes_run)),
        "diverged": diverged,
        "episodes_run": episodes_run,
        "bounded": (not diverged) and episodes_run == int(settings.get("episodes", episodes_run)),
        **profile,
        "frozen_failed": bool(evaluation["failed"]),
        "normalized_cost": float(evaluation["normalized_cost"]),
        "pc1": 100.0 * float(ev[0]) if ev[0] is not None else math.nan,
        "pc2": 100.0 * float(ev[1]) if len(ev) > 1 and ev[1] is not None else math.nan,
    }


def _median(values: pd.Series) -> float:
    finite = values[np.isfinite(values.astype(float))]
    return float(finite.median()) if len(finite) else math.nan


def setting_rows(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per system: counts and medians over its seeds, the criteria it meets (MATCH_RULE)."""
    out = []
    for system, g in runs.groupby("system", sort=False):
        n = len(g)
        first = g.iloc[0]
        row: dict[str, Any] = {
            "system": system,
            "critic_update": first["critic_update"],
            "torque_scale": first["torque_scale"],
            "input_scale": first["input_scale"],
            "failure_reward": first["failure_reward"],
            "seeds": n,
            "diverged": int(g["diverged"].sum()),
            "bounded": int(g["bounded"].sum()),
            "episodes_run_median": float(g["episodes_run"].median()),
            "episodes_run_min": int(g["episodes_run"].min()),
            "episodes_run_max": int(g["episodes_run"].max()),
            "spiked": int(g["spiked"].sum()),
            "frozen_failed": int(g["frozen_failed"].sum()),
            "normalized_cost_median": _median(g["normalized_cost"]),
            "normalized_cost_min": float(g["normalized_cost"].min()),
            "normalized_cost_max": float(g["normalized_cost"].max()),
            "pc1_median": _median(g["pc1"]),
            "pc2_median": _median(g["pc2"]),
        }
        cost = row["normalized_cost_median"]
        target = PAPER_SPACECRAFT["normalized_cost"]
        row["meets_bounded"] = 2 * row["bounded"] >= n
        row["meets_failing"] = 2 * row["frozen_failed"] >= n
        row["meets_spiking"] = row["spiked"] >= 1
        row["meets_pca"] = bool(
            abs(row["pc1_median"] - PAPER_SPACECRAFT["pc1"]) <= PCA_TOLERANCE
            and abs(row["pc2_median"] - PAPER_SPACECRAFT["pc2"]) <= PCA_TOLERANCE
        )
        row["meets_cost"] = bool(target / COST_FACTOR <= cost <= target * COST_FACTOR)
        row["criteria_met"] = sum(bool(row[f"meets_{c}"]) for c in CRITERIA)
        row["reproduces"] = row["criteria_met"] == len(CRITERIA)
        out.append(row)
    return pd.DataFrame(out)


def _yes(flag: Any) -> str:
    return "**yes**" if flag else "no"


def _pca_cell(pc1: float, pc2: float) -> str:
    """``81.7 % + 8.4 %``, or why there is none (every run's PCA undefined: one episode)."""
    if not (math.isfinite(pc1) and math.isfinite(pc2)):
        return "n/a (PCA undefined: one episode)"
    return f"{pc1:.1f} % + {pc2:.1f} %"


#: The paper-match table's first row: the paper's own run, as its appendix states it.
PAPER_ROW = (
    "| paper (one run) | appendix | not stated | not stated | not stated | no | yes | 300 | "
    "yes (Fig. 7) | yes | 0.149 | 81.7 % + 8.4 % | | |"
)


def paper_match_markdown(table: pd.DataFrame, spike_factor: float, spike_after: int) -> str:
    """The setting table as Markdown, with the paper's run as its first row and the rule below."""
    header = [
        *("system", "update", "torque [N m]", "inputs", "failure r", "diverged"),
        *("bounded all episodes", "episodes run, median (min-max)", "loss spikes"),
        *("frozen policy fails", "J~_H, median (min-max)", "PCA PC1 + PC2, median"),
        *("criteria met", "reproduces"),
    ]
    rows = []
    for _, r in table.iterrows():
        n = int(r["seeds"])
        fail = (
            "none"
            if r["failure_reward"] is None or pd.isna(r["failure_reward"])
            else format_number(r["failure_reward"], "g")
        )
        cost = [format_number(r[f"normalized_cost_{k}"], ".3g") for k in ("median", "min", "max")]
        rows.append(
            [
                *(r["system"], r["critic_update"], format_number(r["torque_scale"], "g")),
                *(r["input_scale"], fail, f"{r['diverged']}/{n}", f"{r['bounded']}/{n}"),
                f"{format_number(r['episodes_run_median'], 'g')} "
                f"({r['episodes_run_min']}-{r['episodes_run_max']})",
                *(f"{r['spiked']}/{n}", f"{r['frozen_failed']}/{n}"),
                f"{cost[0]} ({cost[1]}-{cost[2]})",
                _pca_cell(r["pc1_median"], r["pc2_median"]),
                f"{int(r['criteria_met'])}/{len(CRITERIA)}",
                _yes(r["reproduces"]),
            ]
        )
    head, rule, *body = markdown_table(header, rows)
    # the paper's one run first; its last two cells (criteria, verdict) are the runs' own
    lines = [head, rule, PAPER_ROW, *body]
    notes = [
        "",
        f"Loss spike: the largest per-episode mean critic loss after episode {spike_after} "
        f"exceeds {spike_factor:g} x the run's median per-episode mean, and the last episode's "
        "mean is below that bound again. PCA: explained variance of the episode-end critic "
        "weights (PCA plane, final episode). J~_H: the frozen final policy's normalized cost.",
        "",
        MATCH_RULE,
    ]
    return "\n".join(lines + notes) + "\n"


def paper_match(
    run_paths: Sequence[str | Path],
    evaluation_paths: Sequence[str | Path],
    indices_paths: Sequence[str | Path],
    outputs: Mapping[str, str | Path],
    spike_factor: float = 10.0,
    spike_after: int = 10,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Write the paper-match table (csv, md) and its per-run rows; return (settings, runs).

    The three path lists are aligned: run, evaluation JSON and PCA final indices JSON of
    the same system and seed, in the order the table lists the systems.
    """
    if not (len(run_paths) == len(evaluation_paths) == len(indices_paths)) or not run_paths:
        raise CriticLandscapeError(
            "paper match needs one evaluation and one indices JSON per run "
            f"(got {len(run_paths)} runs, {len(evaluation_paths)} evaluations, "
            f"{len(indices_paths)} indices)"
        )
    evaluations = read_json_files(evaluation_paths)
    indices = read_json_files(indices_paths)
    rows = []
    for run, ev, idx in zip(run_paths, evaluations, indices, strict=True):
        if (ev["system"], ev["seed"]) != (idx["system"], idx["seed"]):
            raise CriticLandscapeError(
                f"{run}: evaluation is of {ev['system']} seed {ev['seed']}, indices of "
                f"{idx['system']} seed {idx['seed']}"
            )
        rows.append(run_row(run, ev, idx, spike_factor, spike_after))
    runs = pd.DataFrame(rows)
    table = setting_rows(runs)
    write_csv(table, outputs["table_csv"], "%.10g")
    write_text(paper_match_markdown(table, spike_factor, spike_after), outputs["table_md"])
    write_csv(runs, outputs["runs_csv"], "%.10g")
    return table, runs
