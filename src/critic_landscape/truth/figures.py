"""Figures of what the critic gets wrong (docs/truth.md, docs/closed_loop.md).

* :func:`truth_run_figure`: one run's critic value J against the true action value Q at an
  early, the mid and the final episode end (three panels), each batch (own, probe, onpolicy)
  in its colour, the identity line, the file's Pearson and Spearman correlations and n samples
  in each panel's corner; a batch whose Q has no spread says so in the panel.
* :func:`truth_summary_figure`: one system's runs over episodes, converged and failed apart:
  (a) the actor's direction against the truth's improvement direction, (b) the region-of-
  attraction share with its Wilson interval, (c) the spacecraft's closed-loop spectral radius
  beside the LQR yardstick, or the cart-pole's limit-cycle amplitude in theta.

Inputs: truth files (kind ``truth``) and closed-loop files (kind ``closed_loop``); outcomes
per seed from the evaluation JSON files (:func:`critic_landscape.truth.table.seed_outcomes`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.ticker import NullLocator

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.representatives import OUTCOMES
from critic_landscape.figures.labels import SYSTEM_LABELS
from critic_landscape.figures.style import (
    FIGSIZE,
    TALL_FIGSIZE,
    fit_texts,
    new_figure,
    open_input,
    save_to,
)
from critic_landscape.td_spectrum.figures import OUTCOME_COLORS

TRUTH_REQUIRED = ("Q", "J", "n_samples", "pearson", "spearman", "q_std", "actor_agreement")
CLOSED_LOOP_REQUIRED = ("roa_share", "roa_low", "roa_high", "spectral_radius",
                        "limit_cycle_theta_amplitude")  # fmt: skip
BATCH_COLORS = {"own": "tab:blue", "probe": "tab:purple", "onpolicy": "tab:olive"}
BATCH_LABELS = {"own": "own steps", "probe": "probe", "onpolicy": "on-policy pool"}
# What J and Q are, per model (docs/truth.md section 1): pure numbers both.
VALUE_WHAT = {
    "cartpole": "discounted reinforcement (-1 at failure) [1]",
    "spacecraft": "discounted stage cost [1]",
}


def _model_of_file(ds: xr.Dataset) -> str:
    return str(ds.attrs.get("model", ds.attrs.get("system", "")))


def _system_of_file(ds: xr.Dataset) -> str:
    return SYSTEM_LABELS.get(_model_of_file(ds), str(ds.attrs.get("system", "system")))


def panel_episodes(episodes: Sequence[int], mid: int | None = None,
                   final: int | None = None) -> list[int]:  # fmt: skip
    """The first of ``episodes`` (early), ``mid`` and ``final`` (the run's, where the files
    hold them; else the middle and the last of ``episodes``), sorted and distinct."""
    eps = sorted({int(e) for e in episodes})
    if not eps:
        raise CriticLandscapeError("the truth files hold no episode")
    mid = mid if mid in eps else eps[(len(eps) - 1) // 2]
    final = final if final in eps else eps[-1]
    return sorted({eps[0], int(mid), int(final)})


def _check_one_run_truth(files: Sequence[xr.Dataset], paths: Sequence[Path]) -> None:
    keys = {(str(ds.attrs.get("system")), int(ds.attrs.get("seed", -1))) for ds in files}
    if len(keys) != 1:
        raise CriticLandscapeError(
            f"truth files {', '.join(map(str, paths))} are of several runs {sorted(keys)}; "
            "the figure shows one run"
        )
    batches = [str(ds.attrs.get("batch")) for ds in files]
    if len(set(batches)) != len(batches):
        raise CriticLandscapeError(f"truth files {', '.join(map(str, paths))}: a batch twice")


def _value_panel(ax, rows: list[tuple[str, xr.Dataset]], model: str) -> None:
    """J against Q of each batch's row of one episode, with the identity and the statistics."""
    notes, lo, hi = [], np.inf, -np.inf
    for batch, row in rows:
        n = int(row["n_samples"])
        q, j = row["Q"].values[:n], row["J"].values[:n]
        keep = np.isfinite(q) & np.isfinite(j)
        name = BATCH_LABELS.get(batch, batch)
        if not (float(row["q_std"]) > 0.0):  # NaN too: fewer than two finite samples
            value = q[keep][0] if keep.any() else float("nan")
            notes.append(f"{name}: no variance in Q (all {n} samples Q = {value:.3g})")
        else:
            notes.append(f"{name}: Pearson {float(row['pearson']):.2f}, Spearman "
                         f"{float(row['spearman']):.2f}, n = {n}")  # fmt: skip
        if keep.any():
            # the small batches (own steps) on top and larger, so the pools do not hide them
            size, depth = (6, 1) if keep.sum() > 300 else (16, 3)
            ax.scatter(q[keep], j[keep], s=size, alpha=0.6, color=BATCH_COLORS.get(batch),
                       label=name, linewidths=0, rasterized=True, zorder=depth)  # fmt: skip
            lo = min(lo, q[keep].min(), j[keep].min())
            hi = max(hi, q[keep].max(), j[keep].max())
    if np.isfinite(lo):
        pad = 0.05 * (hi - lo) if hi > lo else 0.05 * max(1.0, abs(hi))
        ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], color="0.4", lw=0.8, ls="--",
                label="J = Q", zorder=4)  # fmt: skip
    ax.text(0.02, 0.98, "\n".join(notes), transform=ax.transAxes, va="top", ha="left",
            fontsize="x-small", bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})  # fmt: skip
    ax.set_xlabel(f"Q: true {VALUE_WHAT.get(model, '[1]')}")


def truth_run_figure(
    paths: Sequence[str | Path], episodes: Sequence[int] | None = None, dpi: int = 150
):
    """J against Q at ``episodes`` (default: :func:`panel_episodes` of the files' episodes) of
    one run, from its truth files (one per batch); a panel per episode."""
    paths = [Path(p) for p in paths]
    if not paths:
        raise CriticLandscapeError("no truth file to draw")
    files = [open_input(p, "truth", TRUTH_REQUIRED) for p in paths]
    _check_one_run_truth(files, paths)
    have = sorted({int(e) for ds in files for e in ds["episode"].values})
    attrs = files[0].attrs
    chosen = (panel_episodes(have, attrs.get("mid_episode"), attrs.get("final_episode"))
              if episodes is None else [int(e) for e in episodes])  # fmt: skip
    missing = [e for e in chosen if e not in have]
    if missing:
        raise CriticLandscapeError(f"episodes {missing} are in none of the truth files {have}")
    order = {b: i for i, b in enumerate(BATCH_COLORS)}
    files.sort(key=lambda ds: order.get(str(ds.attrs.get("batch")), len(order)))
    model = _model_of_file(files[0])
    fig = new_figure((FIGSIZE[0] * 1.9, FIGSIZE[1]), dpi)
    axes = np.atleast_1d(fig.subplots(1, len(chosen)))
    for ax, ep in zip(axes, chosen, strict=True):
        rows = [(str(ds.attrs["batch"]), ds.sel(episode=ep)) for ds in files
                if ep in ds["episode"].values]  # fmt: skip
        _value_panel(ax, rows, model)
        ax.set_title(f"episode {ep}", fontsize="medium")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(f"J: critic's estimate of the {VALUE_WHAT.get(model, '[1]')}")
    handles = {h.get_label(): h for ax in axes for h in ax.get_legend_handles_labels()[0]}
    fig.legend(list(handles.values()), list(handles), loc="outside lower center",
               ncol=len(handles), fontsize="small", markerscale=2)  # fmt: skip
    ds0 = files[0]
    fig.suptitle(
        f"{_system_of_file(ds0)} ADHDP, seed {ds0.attrs.get('seed', '?')}: the critic's J against "
        "the frozen actor's true Q at episode ends"
    )
    return fit_texts(fig)


# --- the summary over a system's runs ------------------------------------------------------------


def _files_by_seed(
    paths: Sequence[str | Path], kind: str, required: Sequence[str]
) -> dict[int, xr.Dataset]:
    out: dict[int, xr.Dataset] = {}
    for p in paths:
        ds = open_input(p, kind, required)
        seed = int(ds.attrs.get("seed", -1))
        if seed in out:
            raise CriticLandscapeError(f"{kind} file {p}: a second file of seed {seed}")
        out[seed] = ds
    return out


def summary_inputs(
    truth_paths: Sequence[str | Path], closed_loop_paths: Sequence[str | Path],
    outcomes: Mapping[int, str], batch: str,
) -> tuple[dict[int, xr.Dataset], dict[int, xr.Dataset]]:  # fmt: skip
    """(seed -> truth file of ``batch``, seed -> closed-loop file), every seed's outcome
    checked to be given and to be one of OUTCOMES, all files of one system."""
    truths = [open_input(p, "truth", TRUTH_REQUIRED) for p in truth_paths]
    picked = [(p, ds) for p, ds in zip(truth_paths, truths, strict=True)
              if str(ds.attrs.get("batch")) == batch]  # fmt: skip
    if not picked:
        raise CriticLandscapeError(f"no truth file of batch {batch!r} among {list(truth_paths)}")
    truth: dict[int, xr.Dataset] = {}
    for p, ds in picked:
        seed = int(ds.attrs.get("seed", -1))
        if seed in truth:
            raise CriticLandscapeError(f"truth file {p}: a second {batch} file of seed {seed}")
        truth[seed] = ds
    loops = _files_by_seed(closed_loop_paths, "closed_loop", CLOSED_LOOP_REQUIRED)
    systems = {str(ds.attrs.get("system")) for ds in (*truth.values(), *loops.values())}
    if len(systems) != 1:
        raise CriticLandscapeError(f"the summary's files are of several systems {sorted(systems)}")
    for seed in sorted({*truth, *loops}):
        if outcomes.get(seed) not in OUTCOMES:
            raise CriticLandscapeError(
                f"seed {seed}: outcome {outcomes.get(seed)!r} is not one of {OUTCOMES}"
            )
    return truth, loops


def _outcome_lines(ax, series: Mapping[int, tuple[np.ndarray, np.ndarray]], outcomes: Mapping[int, str],
           band: Mapping[int, tuple[np.ndarray, np.ndarray]] | None = None) -> None:  # fmt: skip
    """One thin line per seed and a bold median per outcome at the episodes that at least half
    of its seeds hold (runs that stop early have their mid and final episodes elsewhere: a
    median of one or two runs there would read as the outcome's)."""
    for outcome in OUTCOMES:
        seeds = [s for s in sorted(series) if outcomes[s] == outcome]
        if not seeds:
            continue
        color = OUTCOME_COLORS[outcome]
        for s in seeds:
            ep, y = series[s]
            ax.plot(ep, y, color=color, lw=0.6, alpha=0.5)
            if band is not None:
                ax.fill_between(ep, *band[s], color=color, alpha=0.08, lw=0)
        held = [int(e) for s in seeds for e in series[s][0]]
        eps = sorted(e for e in set(held) if 2 * held.count(e) >= len(seeds))
        med = []
        for e in eps:
            vals = [series[s][1][list(series[s][0]).index(e)] for s in seeds if e in series[s][0]]
            vals = np.asarray(vals, float)
            med.append(np.nanmedian(vals) if np.isfinite(vals).any() else np.nan)
        ax.plot(eps, med, color=color, lw=2.2, marker="o", ms=3,
                label=f"{outcome}: median of {len(seeds)} runs")  # fmt: skip


def truth_summary_figure(
    truth_paths: Sequence[str | Path], closed_loop_paths: Sequence[str | Path],
    outcomes: Mapping[int, str], batch: str = "probe", dpi: int = 150,
):  # fmt: skip
    """Three panels over episodes for one system's seeds (thin: each run; bold: each outcome's
    median): the actor-direction agreement on ``batch``, the region-of-attraction share with
    its 95 % Wilson band, and the spectral radius (spacecraft, with the LQR loop's) or the
    limit-cycle amplitude in theta (cart-pole)."""
    truth, loops = summary_inputs(truth_paths, closed_loop_paths, outcomes, batch)
    any_ds = next(iter(truth.values()))
    model = _model_of_file(any_ds)
    fig = new_figure(TALL_FIGSIZE, dpi)
    ax_a, ax_b, ax_c = fig.subplots(3, 1, sharex=True)

    agree = {s: (ds["episode"].values, ds["actor_agreement"].mean("action_dim").values)
             for s, ds in truth.items()}  # fmt: skip
    _outcome_lines(ax_a, agree, outcomes)
    strict = []
    for outcome in OUTCOMES:
        vals = [
            ds["actor_strict_share"].values for s, ds in truth.items() if outcomes[s] == outcome
        ]
        if vals:
            share = np.nanmedian(np.concatenate([v.ravel() for v in vals]))
            strict.append(f"{outcome}: {share:.2f}")
    ax_a.text(0.99, 0.03, "median strict share (no tie): " + ", ".join(strict),
              transform=ax_a.transAxes, ha="right", va="bottom", fontsize="x-small",
              bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})  # fmt: skip
    ax_a.axhline(0.5, color="0.5", lw=0.6, ls=":")
    ax_a.set_ylim(-0.03, 1.03)
    ax_a.set_ylabel("agreement [share]")
    ax_a.set_title(f"(a) actor's direction agrees with the truth's ({BATCH_LABELS.get(batch, batch)} "
                   "batch, mean over controls)", fontsize="small")  # fmt: skip
    ax_a.legend(fontsize="x-small", loc="upper left")

    if loops:
        roa = {s: (ds["episode"].values, ds["roa_share"].values) for s, ds in loops.items()}
        band = {s: (ds["roa_low"].values, ds["roa_high"].values) for s, ds in loops.items()}
        _outcome_lines(ax_b, roa, outcomes, band)
        starts = sorted({int(ds.attrs.get("starts", 0)) for ds in loops.values()})
        ax_b.set_title(f"(b) region-of-attraction share of {'/'.join(map(str, starts))} starts, "
                       "95 % Wilson band", fontsize="small")  # fmt: skip
    else:
        ax_b.set_title(
            "(b) region-of-attraction share (no closed-loop file given)", fontsize="small"
        )
    ax_b.set_ylim(-0.03, 1.03)
    ax_b.set_ylabel("starts held [share]")

    if model == "spacecraft":
        rad = {s: (ds["episode"].values, ds["spectral_radius"].values) for s, ds in loops.items()}
        _outcome_lines(ax_c, rad, outcomes)
        lqr = [float(ds.attrs["lqr_spectral_radius"]) for ds in loops.values()
               if "lqr_spectral_radius" in ds.attrs]  # fmt: skip
        if lqr:
            ax_c.axhline(lqr[0], color="k", lw=1.0, ls="--", label=f"LQR loop ({lqr[0]:.4f})")
            ax_c.legend(fontsize="x-small", loc="best")
        ax_c.axhline(1.0, color="0.5", lw=0.6, ls=":")
        ax_c.set_ylabel("spectral radius of DF [1]")
        ax_c.set_title("(c) closed-loop spectral radius per step at the fixed point "
                       "(missing: no fixed point)", fontsize="small")  # fmt: skip
    else:
        amp = {s: (ds["episode"].values, np.degrees(ds["limit_cycle_theta_amplitude"].values))
               for s, ds in loops.items()}  # fmt: skip
        _outcome_lines(ax_c, amp, outcomes)
        ax_c.set_ylabel("θ amplitude [deg]")
        ax_c.set_title("(c) limit-cycle amplitude in θ (relay loop: no spectral radius; "
                       "missing: the pole fell)", fontsize="small")  # fmt: skip
    eps = sorted(
        {int(e) for ds in (*truth.values(), *loops.values()) for e in ds["episode"].values}
    )
    if max(eps) > 20 * min(eps):  # early episodes (1, 4, 11) beside late ones (150, 300)
        ax_c.set_xscale("log")
        ax_c.set_xlabel("training episode (its end weights frozen; log scale)")
    else:
        ax_c.set_xlabel("training episode (its end weights frozen)")
    if len(eps) <= 12:  # the episodes measured, as plain numbers
        ax_c.set_xticks(eps, [str(e) for e in eps])
        ax_c.xaxis.set_minor_locator(NullLocator())
    for ax in (ax_a, ax_b, ax_c):
        ax.grid(alpha=0.3)
        if not any(np.isfinite(line.get_ydata()).any() for line in ax.get_lines()
                   if line.get_label().startswith(OUTCOMES)):  # fmt: skip
            ax.text(0.5, 0.25, "no run has a finite value here", transform=ax.transAxes,
                    ha="center", va="center", fontsize="small", color="0.3",
                    bbox={"facecolor": "white", "alpha": 0.9, "lw": 0})  # fmt: skip
    fig.suptitle(f"{_system_of_file(any_ds)} ADHDP, {len({*truth, *loops})} runs: "
                 "what the frozen actor does")  # fmt: skip
    return fit_texts(fig)


def write_truth_run_figure(paths: Sequence[str | Path], out: Sequence[str | Path],
                           episodes: Sequence[int] | None = None, dpi: int = 150) -> list[Path]:  # fmt: skip
    """Save :func:`truth_run_figure` to each of ``out`` (format from the suffix)."""
    return save_to(truth_run_figure(paths, episodes, dpi=dpi), out)


def write_truth_summary_figure(
    truth_paths: Sequence[str | Path], closed_loop_paths: Sequence[str | Path],
    outcomes: Mapping[int, str], out: Sequence[str | Path], batch: str = "probe",
    dpi: int = 150,
) -> list[Path]:  # fmt: skip
    """Save :func:`truth_summary_figure` to each of ``out``."""
    figure = truth_summary_figure(truth_paths, closed_loop_paths, outcomes, batch, dpi=dpi)
    return save_to(figure, out)
