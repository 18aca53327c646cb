"""The off-policy follow-up's comparison figure (docs/offpolicy.md): chosen runs side by side.

Top row: each run's landscape contour on one plane and episode (the mean of the Q heads for an
off-policy run) with its optimization path; bottom row: the critic match loss of the recorded
weights along training (the path loss, on the reference batch), log scale, and for twin critics
each head's loss at the centre marked at the reference episode.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.figures.style import fit_texts, new_figure, open_input, save_to
from critic_landscape.figures.surfaces import CRITIC_LOSS_LABEL, plot_landscape_contour

REQUIRED = ("loss", "alpha", "beta", "path_loss")


def comparison_figure(
    landscapes: Sequence[str | Path],
    labels: Sequence[str],
    outputs: Sequence[str | Path],
    scale: str = "log",
    dpi: int = 150,
) -> list[Path]:
    """Draw the comparison of ``landscapes`` (one column each, titled by ``labels``)."""
    n = len(landscapes)
    if n == 0:
        raise CriticLandscapeError("comparison: none of the compared runs exists")
    fig = new_figure((4.6 * n, 7.4), dpi)
    axes = fig.subplots(2, n, squeeze=False, height_ratios=[3, 2])
    for k, (path, label) in enumerate(zip(landscapes, labels, strict=True)):
        ds = open_input(path, "landscape", REQUIRED)
        plot_landscape_contour(
            ds, scale=scale, levels=25, ax=axes[0, k], legend=(k == 0), title=label
        )
        ax = axes[1, k]
        ep = ds["episode"].values
        loss = np.asarray(ds["path_loss"].values, dtype=float)
        ok = np.isfinite(loss) & (loss > 0)
        ax.semilogy(ep[ok], loss[ok], color="k", lw=1.2, label="recorded weights")
        ref = int(ds.attrs["reference_episode"])
        if "head_loss" in ds:
            mid_a, mid_b = ds.sizes["alpha"] // 2, ds.sizes["beta"] // 2
            for j, head in enumerate(ds["critic"].values):
                value = float(ds["head_loss"].isel(critic=j, alpha=mid_a, beta=mid_b))
                ax.scatter(
                    ref, value, marker="o^sv"[j % 4], s=40, zorder=5, label=f"{head} at centre"
                )
        if not ok.all():
            ax.text(
                0.02, 0.95, f"{int((~ok).sum())} episodes non-finite (diverged)",
                transform=ax.transAxes, va="top", fontsize="small", color="tab:red",
            )  # fmt: skip
        ax.set_xlabel("episode")
        ax.set_ylabel(f"{CRITIC_LOSS_LABEL} (reference batch)")
        ax.legend(loc="best", fontsize="small")
        ax.set_title(f"{label}: loss along training", fontsize="medium")
    fig.suptitle(
        "Critic match loss landscapes: convergent and divergent runs side by side",
        fontsize="large",
    )
    return save_to(fit_texts(fig), list(outputs), dpi)
