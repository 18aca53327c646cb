"""Does the TD spectrum warn before divergence? Early-warning AUROCs, lead times and the tables
at episodes 1, 5, mid and final, from the per-seed TD spectrum files (docs/td_spectrum.md).

A run's outcome: ``diverged`` (the trainer stopped it), else ``converged`` (its final episode
ran max_steps) or ``failed``. The warning is tested within a system (converged against failed or
diverged runs) and between the systems of a configured pair (every run of an unstable reading
against every run of a stable one, e.g. the literal against the residual spacecraft).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from critic_landscape.diagnosis.separation import auroc_test
from critic_landscape.files.io import atomic_path
from critic_landscape.files.markdown import format_number, markdown_table
from critic_landscape.files.ncfile import read_file

# The statistics tested, higher = less stable.
STATISTICS = (
    "relative_abscissa",
    "excited_relative_abscissa",
    "spectral_abscissa",
    "step_spectral_radius",
    "positive_share",
    "held_spectral_abscissa",
)
# Warning thresholds for the lead time: the abscissa "turns positive", the relative one
# exceeds one half (the least stable direction is at least half as fast as the fastest), the
# step radius exceeds 1 (one cycle's map expands).
THRESHOLDS = {
    "relative_abscissa": 0.5,
    "excited_relative_abscissa": 0.5,
    "spectral_abscissa": 0.0,
    "step_spectral_radius": 1.0,
    "positive_share": 0.5,
    "held_spectral_abscissa": 0.0,
}
TABLE_EPISODES = ("1", "5", "mid", "final")


def training_outcome(attrs: dict[str, Any]) -> str:
    """``diverged``, ``converged`` or ``failed`` from a spectrum file's attributes."""
    if int(attrs.get("diverged", 0)):
        return "diverged"
    return "converged" if int(attrs.get("success", 0)) else "failed"


def read_spectra(paths: Sequence[str | Path]) -> list[dict[str, Any]]:
    """Each file's system, seed, outcome, episodes and statistics (arrays over episodes)."""
    out = []
    for path in paths:
        ds = read_file(path, "td_spectrum")
        row = {
            "system": str(ds.attrs["system"]),
            "seed": int(ds.attrs["seed"]),
            "outcome": training_outcome(ds.attrs),
            "episode": np.asarray(ds["episode"], int),
            "final_episode": int(ds.attrs["final_episode"]),
            "batch": str(ds.attrs.get("batch", "")),
        }
        for name in STATISTICS:
            row[name] = np.asarray(ds[name], float) if name in ds else np.full(row["episode"].size, np.nan)  # fmt: skip
        out.append(row)
    return out


def value_at(run: dict[str, Any], name: str, episode: str | int) -> float:
    """The statistic at episode ``1``, ``5``, ``mid`` (ceil of half the run) or ``final``; NaN
    where the run did not reach it."""
    eps = run["episode"]
    if episode == "final":
        ep = int(eps.max())
    elif episode == "mid":
        ep = int(np.ceil(eps.max() / 2))
    else:
        ep = int(episode)
    hit = np.flatnonzero(eps == ep)
    return float(run[name][hit[0]]) if hit.size else float("nan")


def lead_time(run: dict[str, Any], name: str, threshold: float) -> float:
    """Episodes from the first episode end whose statistic exceeds ``threshold`` to the run's
    last episode (the divergence for a diverged run); NaN if it never does."""
    above = np.flatnonzero(np.nan_to_num(run[name], nan=-np.inf) > threshold)
    if above.size == 0:
        return float("nan")
    return float(run["episode"].max() - run["episode"][above[0]])


def comparisons(
    runs: list[dict[str, Any]], pairs: Sequence[Sequence[str]]
) -> list[tuple[str, str, list, list]]:
    """(label, kind, warned runs, quiet runs): within every system with two outcomes, and each
    configured (unstable, stable) pair of systems present."""
    out = []
    systems = sorted({r["system"] for r in runs})
    for system in systems:
        mine = [r for r in runs if r["system"] == system]
        bad = [r for r in mine if r["outcome"] != "converged"]
        good = [r for r in mine if r["outcome"] == "converged"]
        if bad and good:
            out.append((system, "within: failed or diverged vs converged", bad, good))
    for unstable, stable in pairs:
        bad = [r for r in runs if r["system"] == unstable]
        good = [r for r in runs if r["system"] == stable]
        if bad and good:
            out.append((f"{unstable} vs {stable}", "between systems", bad, good))
    return out


def warning_table(
    runs: list[dict[str, Any]],
    pairs: Sequence[Sequence[str]],
    episodes: Sequence[int] = (1, 5),
    n_resamples: int = 10000,
    n_permutations: int = 10000,
    seed: int = 0,
) -> pd.DataFrame:
    """One row per comparison x statistic x early episode: the AUROC that the statistic at that
    episode end is higher in the warned runs (diverged / failed, or the unstable system), its
    interval and p, and the lead time of the warned runs that diverged."""
    rows = []
    for label, kind, bad, good in comparisons(runs, pairs):
        for name in STATISTICS:
            thr = THRESHOLDS[name]
            leads = [lead_time(r, name, thr) for r in bad if r["outcome"] == "diverged"]
            quiet_alarm = [not np.isnan(lead_time(r, name, thr)) for r in good]
            for ep in episodes:
                test = auroc_test(
                    [value_at(r, name, ep) for r in bad],
                    [value_at(r, name, ep) for r in good],
                    n_resamples=n_resamples,
                    n_permutations=n_permutations,
                    seed=seed,
                )
                finite = [v for v in leads if np.isfinite(v)]
                rows.append(
                    {
                        "comparison": label,
                        "kind": kind,
                        "statistic": name,
                        "episode": ep,
                        "n_warned_group": test["n_converged"],
                        "n_quiet_group": test["n_failed"],
                        "auroc": test["auroc"],
                        "ci_low": test["ci_low"],
                        "ci_high": test["ci_high"],
                        "p_value": test["p_value"],
                        "threshold": thr,
                        "diverged_runs": len(leads),
                        "diverged_warned": len(finite),
                        "lead_episodes_median": float(np.median(finite)) if finite else np.nan,
                        "lead_episodes_min": float(np.min(finite)) if finite else np.nan,
                        "lead_episodes_max": float(np.max(finite)) if finite else np.nan,
                        "quiet_runs_ever_above": int(np.sum(quiet_alarm)),
                        "reason": test["reason"],
                    }
                )
    return pd.DataFrame(rows)


def episode_table(runs: list[dict[str, Any]]) -> pd.DataFrame:
    """Per system x outcome x episode (1, 5, mid, final) x statistic: median, min, max, runs."""
    rows = []
    for system in sorted({r["system"] for r in runs}):
        for outcome in ("converged", "failed", "diverged"):
            mine = [r for r in runs if r["system"] == system and r["outcome"] == outcome]
            if not mine:
                continue
            for ep in TABLE_EPISODES:
                for name in STATISTICS:
                    v = np.array([value_at(r, name, ep) for r in mine])
                    v = v[np.isfinite(v)]
                    rows.append(
                        {
                            "system": system,
                            "outcome": outcome,
                            "episode": ep,
                            "statistic": name,
                            "runs": len(mine),
                            "finite": int(v.size),
                            "median": float(np.median(v)) if v.size else np.nan,
                            "min": float(v.min()) if v.size else np.nan,
                            "max": float(v.max()) if v.size else np.nan,
                        }
                    )
    return pd.DataFrame(rows)


def batch_caveat(runs: list[dict[str, Any]]) -> str:
    """A sentence on the batches the spectra used, and what a fixed final-episode batch means
    for an early warning."""
    fixed = sum("final episode" in r["batch"] for r in runs)
    if not fixed:
        return "Batches: no spectrum used data from after its episode end.\n\n"
    return (
        f"Batches: {fixed} of {len(runs)} runs' spectra use their run's final episode as the "
        "fixed batch at every episode end. That batch is known only once the run has ended, so "
        "an early episode's spectrum there is not a forecast: the probe batch "
        "(td_spectrum.probe) or each episode's own steps (`--episode recorded`) are.\n\n"
    )


def warning_markdown(df: pd.DataFrame) -> str:
    """A table of this module as a GitHub markdown table (numbers to 3 significant digits,
    a missing one empty)."""
    if df.empty:
        return "(no rows)\n"
    rows = [[format_number(v, ".3g", missing="") for v in row] for row in df.itertuples(index=False)]  # fmt: skip
    return "\n".join(markdown_table(list(df.columns), rows)) + "\n"


def write_td_warning(
    paths: Sequence[str | Path],
    warning_out: str | Path,
    episodes_out: str | Path,
    pairs: Sequence[Sequence[str]] = (),
    episodes: Sequence[int] = (1, 5),
    n_resamples: int = 10000,
    n_permutations: int = 10000,
    seed: int = 0,
) -> tuple[Path, Path]:
    """The early-warning AUROCs (``warning_out``, a csv path, and its .md: ``results/stats/
    td_warning``) and the statistics at episodes 1, 5, mid and final (``episodes_out``:
    ``results/tables/td_spectrum_episodes``), each written atomically."""
    runs = read_spectra(paths)
    warn = warning_table(runs, pairs, episodes, n_resamples, n_permutations, seed)
    table = episode_table(runs)
    intro = (
        "Early warning of the TD spectrum (docs/td_spectrum.md). AUROC: probability that the "
        "statistic at the episode end is higher in a warned-group run (diverged or failed, or "
        "the unstable system of a pair) than in a quiet-group run; interval and p from "
        "analysis.separation.auroc_test. Lead: episodes from the first episode end above the "
        "threshold to the divergence, over the diverged runs warned.\n\n" + batch_caveat(runs)
    )
    outs = []
    for df, csv, text in ((warn, Path(warning_out), intro), (table, Path(episodes_out), "")):
        with atomic_path(csv) as tmp:
            df.to_csv(tmp, index=False)
        with atomic_path(csv.with_suffix(".md")) as tmp:
            Path(tmp).write_text(text + warning_markdown(df))
        outs.append(csv)
    return outs[0], outs[1]
