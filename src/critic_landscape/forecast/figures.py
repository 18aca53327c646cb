"""The landmark study's figure per configuration: the AUROC gain over the baseline against the
landmark episode, a panel per candidate family (a colour map per family, a shade per
candidate), with the 95 % intervals, the zero line and the equivalence margin shaded; the
primary endpoint drawn thick in black; the baseline's own held-out AUROC in the bottom panel."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from critic_landscape.figures.style import fit_texts, new_figure, save_figure
from critic_landscape.forecast.multiplicity import MARGIN
from critic_landscape.forecast.schema import CANDIDATES, FAMILIES

FAMILY_COLORMAPS = {
    "landscape": "Blues",
    "td_spectrum": "Oranges",
    "truth": "Greens",
    "actor": "Purples",
}
FAMILY_TITLES = {
    "landscape": "landscape indices",
    "td_spectrum": "TD spectrum (probe)",
    "truth": "critic against the truth (on-policy probe)",
    "actor": "actor (evaluation spread)",
}
FIGSIZE = (10.0, 9.0)  # inches: four family panels and the baseline's


def _family_panel(ax, tests: pd.DataFrame, family: str, landmarks: np.ndarray) -> None:
    from matplotlib import colormaps

    names = [c.name for c in CANDIDATES if c.family == family]
    drawn = tests[(tests["family"] == family) & (tests["status"] == "tested")]
    shown = [n for n in names if n in set(drawn["candidate"])]
    cmap = colormaps[FAMILY_COLORMAPS[family]]
    ax.axhspan(-MARGIN, MARGIN, color="0.85", zorder=0, label=f"equivalence margin ±{MARGIN}")
    ax.axhline(0.0, color="0.3", linewidth=0.8, zorder=1)
    width = 0.5 / max(len(shown), 1)
    for i, name in enumerate(shown):
        rows = drawn[drawn["candidate"] == name].sort_values("landmark")
        primary = bool(rows["primary"].any())
        x = rows["landmark"].to_numpy(float) + (i - (len(shown) - 1) / 2) * width
        y = rows["gain"].to_numpy(float)
        err = np.vstack(
            [y - rows["gain_low"].to_numpy(float), rows["gain_high"].to_numpy(float) - y]
        )
        # shades from mid to dark: the palest ones vanish on white
        color = cmap(0.8 if len(shown) == 1 else 0.45 + 0.5 * i / (len(shown) - 1))
        ax.errorbar(
            x,
            y,
            yerr=err,
            marker="o",
            markersize=4,
            linewidth=1.0,
            capsize=2,
            color=color,
            label=name,
        )
        if primary:
            prim = rows[rows["primary"]]
            px = x[rows["primary"].to_numpy(bool)]
            ax.errorbar(
                px,
                prim["gain"],
                yerr=err[:, rows["primary"].to_numpy(bool)],
                marker="s",
                markersize=8,
                color="black",
                linewidth=2.5,
                capsize=4,
                label=f"{name} (primary endpoint)",
                zorder=5,
            )
    if not shown:
        ax.text(
            0.5,
            0.5,
            "no candidate of this family tested",
            transform=ax.transAxes,
            ha="center",
            va="center",
        )
    ax.set_title(FAMILY_TITLES[family], fontsize=10)
    _landmark_axis(ax, landmarks)
    ax.set_ylabel("AUROC gain over the baseline")
    ax.legend(fontsize=6, loc="upper center", ncol=_legend_columns(len(shown)))


def _landmark_axis(ax, landmarks: np.ndarray) -> None:
    # the same span for any number of landmarks, one alone included (matplotlib would put it
    # at the axis's edge)
    ax.set_xticks(landmarks)
    ax.set_xlim(landmarks.min() - 0.6, landmarks.max() + 0.6)
    ax.set_xlabel("landmark episode k")


def _legend_columns(n_shown: int) -> int:
    return 2 if n_shown > 6 else 1


def _legend_rows(tests: pd.DataFrame, family: str) -> int:
    drawn = tests[(tests["family"] == family) & (tests["status"] == "tested")]
    shown = drawn["candidate"].nunique()
    entries = shown + 1 + int(drawn["primary"].any())  # + the margin, + the primary
    return -(-entries // _legend_columns(shown))


def _baseline_panel(ax, baseline: pd.DataFrame, landmarks: np.ndarray) -> None:
    rows = baseline[baseline["status"] == "tested"].sort_values("landmark")
    y = rows["baseline_auroc"].to_numpy(float)
    err = np.vstack(
        [y - rows["baseline_low"].to_numpy(float), rows["baseline_high"].to_numpy(float) - y]
    )
    ax.axhline(0.5, color="0.5", linestyle=":", linewidth=1.0, label="chance (0.5)")
    ax.errorbar(
        rows["landmark"], y, yerr=err, marker="o", color="black", capsize=3, label="baseline alone"
    )
    for r in rows.itertuples():
        ax.annotate(
            f"{r.n_held_out} at risk",
            (r.landmark, r.baseline_high),
            textcoords="offset points",
            xytext=(0, 4),
            ha="center",
            fontsize=7,
        )
    if rows.empty:
        ax.text(0.5, 0.7, "not computed: one outcome at risk", transform=ax.transAxes, ha="center")
    _landmark_axis(ax, landmarks)
    ax.set_ylim(0.3, 1.08)
    ax.set_ylabel("held-out AUROC")
    ax.set_title(
        "the baseline's own held-out AUROC (episode lengths, return, weight norms)", fontsize=10
    )
    ax.legend(fontsize=7, loc="lower right")


def forecast_figure(tests: pd.DataFrame, baseline: pd.DataFrame, title: str):
    """The figure of one configuration's labelled tests and baseline rows
    (``forecast.multiplicity.label_tests``, ``forecast.landmark.baseline_table``)."""
    fig = new_figure(figsize=FIGSIZE)
    grid = fig.add_gridspec(3, 2, height_ratios=[1.0, 1.0, 0.8])
    landmarks = np.unique(np.concatenate([tests["landmark"], baseline["landmark"]]))
    tested = tests[tests["status"] == "tested"]
    span = np.concatenate([tested["gain_low"], tested["gain_high"], [-MARGIN, MARGIN]])
    pad = 0.05 * (span.max() - span.min())
    # headroom above the data for the tallest legend (about 5 % of the panel a row), so that
    # the legends sit above the points instead of on them
    share = min(0.6, 0.052 * max(_legend_rows(tests, f) for f in FAMILIES))
    top = span.max() + pad + share * (span.max() - span.min() + 2 * pad) / (1 - share)
    for i, family in enumerate(FAMILIES):
        ax = fig.add_subplot(grid[i // 2, i % 2])
        _family_panel(ax, tests, family, landmarks)
        ax.set_ylim(span.min() - pad, top)  # one scale for every family
    _baseline_panel(fig.add_subplot(grid[2, :]), baseline, landmarks)
    fig.suptitle(title)
    return fit_texts(fig)


def write_forecast_figure(
    tests: pd.DataFrame, baseline: pd.DataFrame, title: str, stem: Path
) -> list[Path]:
    """Draw :func:`forecast_figure` and save it as ``stem.png`` and ``stem.pdf``."""
    return save_figure(forecast_figure(tests, baseline, title), stem)
