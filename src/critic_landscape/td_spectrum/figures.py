"""Figures of the TD stability spectrum (docs/td_spectrum.md): one run's statistics over its
episodes beside its critic loss and weight norm, and a summary across systems.

Input: TD spectrum files (kind ``td_spectrum``, rule td_spectrum) of ``episode="all"``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import xarray as xr

from critic_landscape.figures.style import TALL_FIGSIZE, fit_texts, new_figure, open_input, save_to

SPECTRUM_REQUIRED = (
    "spectral_abscissa",
    "step_spectral_radius",
    "relative_abscissa",
    "critic_weight_norm",
)
OUTCOME_COLORS = {"converged": "tab:green", "failed": "tab:orange", "diverged": "tab:red"}


def spectrum_outcome(ds: xr.Dataset) -> str:
    """diverged, converged or failed, from the file's attributes."""
    if int(ds.attrs.get("diverged", 0)):
        return "diverged"
    return "converged" if int(ds.attrs.get("success", 0)) else "failed"


def _positive_part(values: np.ndarray) -> np.ndarray:
    v = np.asarray(values, float)
    return np.where(v > 0, v, np.nan)


def run_spectrum_figure(ds: xr.Dataset, dpi: int = 150):
    """Four panels over episodes: spectral abscissa (symlog), step radius - 1, relative
    abscissa (and its excited-subspace version), critic loss and weight norm."""
    ep = ds["episode"].values
    fig = new_figure(TALL_FIGSIZE, dpi)
    axes = fig.subplots(4, 1, sharex=True)
    ax = axes[0]
    ax.plot(ep, ds["spectral_abscissa"].values, "-o", ms=2, lw=1.0, label="A")
    if "held_spectral_abscissa" in ds and int(ds.attrs.get("target_critic", 0)):
        ax.plot(ep, ds["held_spectral_abscissa"].values, "-", lw=1.0, label="A, target held")
        ax.legend(fontsize="small")
    ax.set_yscale("symlog", linthresh=1e-6)
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_ylabel("max Re λ [1]")
    ax = axes[1]
    ax.plot(ep, _positive_part(ds["step_spectral_radius"].values - 1.0), "-o", ms=2, lw=1.0)
    ax.set_yscale("log")
    ax.set_ylabel("ρ(I + lr A) − 1 [1]")
    ax = axes[2]
    ax.plot(ep, ds["relative_abscissa"].values, "-o", ms=2, lw=1.0, label="all of A")
    if "excited_relative_abscissa" in ds:
        ax.plot(ep, ds["excited_relative_abscissa"].values, "-", lw=1.0, label="batch's gradient span")  # fmt: skip
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_ylim(-1.05, 1.05)
    ax.set_ylabel("max Re λ / max |λ| [1]")
    ax.legend(fontsize="small", loc="lower right")
    ax = axes[3]
    if "critic_loss_mean" in ds:
        ax.plot(ep, _positive_part(ds["critic_loss_mean"].values), "-", color="tab:purple", lw=1.0)
        ax.set_yscale("log")
        ax.set_ylabel("mean E_c [1]", color="tab:purple")
    twin = ax.twinx()
    twin.plot(ep, ds["critic_weight_norm"].values, "-", color="tab:gray", lw=1.0)
    twin.set_yscale("log")
    twin.set_ylabel("|w| [1]", color="tab:gray")
    ax.set_xlabel("episode")
    fig.suptitle(
        f"TD spectrum: {ds.attrs.get('system', '?')} seed {ds.attrs.get('seed', '?')} "
        f"({spectrum_outcome(ds)}, form {ds.attrs.get('form', '?')}); batch: {ds.attrs.get('batch', '?')}"
    )
    return fit_texts(fig)


def summary_figure(datasets: Sequence[xr.Dataset], dpi: int = 150):
    """One panel per system: every seed's relative abscissa over episodes, coloured by outcome."""
    systems = sorted({str(ds.attrs.get("system", "?")) for ds in datasets})
    n = max(len(systems), 1)
    cols = 2 if n > 1 else 1
    rows = int(np.ceil(n / cols))
    fig = new_figure((6.4 * cols / 1.4, 2.4 * rows + 0.8), dpi)
    axes = np.atleast_1d(fig.subplots(rows, cols, sharey=True, squeeze=False)).reshape(-1)
    for ax, system in zip(axes, systems, strict=False):
        seen = set()
        for ds in (d for d in datasets if str(d.attrs.get("system")) == system):
            outcome = spectrum_outcome(ds)
            ax.plot(
                ds["episode"].values,
                ds["relative_abscissa"].values,
                lw=0.9,
                color=OUTCOME_COLORS[outcome],
                label=None if outcome in seen else outcome,
            )
            seen.add(outcome)
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.set_xscale("log")
        ax.set_ylim(-1.05, 1.05)
        ax.set_title(system, fontsize="medium")
        ax.set_xlabel("episode")
        ax.set_ylabel("max Re λ / max |λ| [1]")
        ax.legend(fontsize="small", loc="lower left")
    for ax in axes[len(systems) :]:
        ax.set_visible(False)
    fig.suptitle("Relative spectral abscissa of the critic's update field at every episode end")
    return fit_texts(fig)


def write_td_spectrum_figures(
    run_file: str | Path | None, summary_files: Sequence[str | Path], run_out: Sequence, summary_out: Sequence
) -> list[Path]:  # fmt: skip
    """The run figure (if run_file) and the summary figure (if summary_files), saved to each path."""
    out: list[Path] = []
    if run_file is not None:
        ds = open_input(run_file, "td_spectrum", SPECTRUM_REQUIRED)
        out += save_to(run_spectrum_figure(ds), run_out)
    if summary_files:
        dss = [open_input(p, "td_spectrum", SPECTRUM_REQUIRED) for p in summary_files]
        out += save_to(summary_figure(dss), summary_out)
    return out
