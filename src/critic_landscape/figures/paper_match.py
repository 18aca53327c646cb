"""The paper-match figure: each spacecraft setting's J~_H and PCA split beside the paper's run.

Reads the per-run rows of :func:`critic_landscape.analysis.paper_match.paper_match`
(``paper_match_runs.csv``): one dot per seed, a bar at each setting's median, the paper's single
run as a dashed line. Not to be confused with the settings-sweep figures (how the indices
move with epsilon, rho and the fit radius): this one asks which training settings give the
paper's spacecraft.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.paper_match import PAPER_SPACECRAFT
from critic_landscape.figures.style import DPI, fit_texts, new_figure, save_to

COST_FLOOR = 1e-4  # the J~_H axis' lower end (log scale)
RUN_COLUMNS = ("system", "seed", "diverged", "bounded", "normalized_cost", "pc1", "pc2")


def paper_match_figure(runs: pd.DataFrame, dpi: int = DPI):
    """Two panels over the settings (systems, in table order): J~_H, and PC1 and PC2 [%]."""
    missing = [c for c in RUN_COLUMNS if c not in runs.columns]
    if missing:
        raise CriticLandscapeError(f"paper-match rows lack {', '.join(missing)}")
    systems = list(dict.fromkeys(runs["system"]))
    x = np.arange(len(systems))
    fig = new_figure((max(6.4, 0.45 * len(systems) + 2.5), 7.2), dpi)
    ax_cost, ax_pca = fig.subplots(2, 1, sharex=True)
    jitter = np.linspace(-0.2, 0.2, max(int(runs.groupby("system").size().max()), 1))
    labelled: set[str] = set()
    for i, system in enumerate(systems):
        g = runs[runs["system"] == system].reset_index(drop=True)
        dx = i + jitter[: len(g)]
        diverged = g["diverged"].to_numpy(bool)
        for mask, colour, label in (
            (~diverged & g["bounded"].to_numpy(bool), "tab:blue", "bounded all episodes"),
            (~diverged & ~g["bounded"].to_numpy(bool), "tab:green", "stopped early"),
            (diverged, "tab:red", "diverged"),
        ):
            if mask.any():
                ax_cost.scatter(
                    dx[mask], np.maximum(g["normalized_cost"][mask], COST_FLOOR), s=14, color=colour,
                    label=None if label in labelled else label,
                )  # fmt: skip
                labelled.add(label)
        median = max(float(np.nanmedian(g["normalized_cost"])), COST_FLOOR)
        ax_cost.hlines(median, i - 0.3, i + 0.3, color="k", lw=1.5)
        for col, colour in (("pc1", "tab:purple"), ("pc2", "tab:orange")):
            vals = g[col].to_numpy(float)
            ax_pca.scatter(dx, vals, s=12, color=colour, alpha=0.8)
            if np.isfinite(vals).any():
                ax_pca.hlines(np.nanmedian(vals), i - 0.3, i + 0.3, color=colour, lw=2)
    ax_cost.axhline(PAPER_SPACECRAFT["normalized_cost"], color="k", ls="--", lw=1)
    ax_cost.text(
        len(systems) - 0.5, PAPER_SPACECRAFT["normalized_cost"], "paper 0.149",
        ha="right", va="bottom", fontsize=8,
    )  # fmt: skip
    # J~_H spans decades (a policy that fails after seconds weighs little at gamma 0.95 per step)
    ax_cost.set_yscale("log")
    ax_cost.set_ylim(COST_FLOOR, 1.5)
    ax_cost.set_ylabel(
        r"$\tilde J_H$ of the frozen final policy [-]"
        + f"\n(log; below {COST_FLOOR:g} at the axis)"
    )
    ax_cost.legend(fontsize=7, loc="upper left")
    ax_cost.set_title("Spacecraft settings against the paper's run (dots: seeds; bars: medians)")
    for key, colour, name in (("pc1", "tab:purple", "PC1"), ("pc2", "tab:orange", "PC2")):
        ax_pca.axhline(PAPER_SPACECRAFT[key], color=colour, ls="--", lw=1)
        ax_pca.text(
            len(systems) - 0.5, PAPER_SPACECRAFT[key], f"paper {name} {PAPER_SPACECRAFT[key]:g} %",
            ha="right", va="bottom", fontsize=8, color=colour,
        )  # fmt: skip
    ax_pca.set_ylabel("PCA explained variance [%]\n(PC1 purple, PC2 orange)")
    ax_pca.set_ylim(-3, 103)
    ax_pca.set_xticks(x)
    ax_pca.set_xticklabels(systems, rotation=60, ha="right", fontsize=7)
    ax_pca.set_xlabel("setting (update form, torque scale, input scaling, failure signal)")
    return fit_texts(fig)


def plot_paper_match(
    runs_csv: str | Path, paths: Sequence[str | Path], dpi: int = DPI
) -> list[Path]:
    """Draw the paper-match figure from its per-run CSV into ``paths`` (png, pdf)."""
    runs = pd.read_csv(runs_csv)
    return save_to(paper_match_figure(runs, dpi), paths)
