"""The index-sensitivity figure of a system: each index and its AUROC as one setting varies.

Input: ``index_sensitivity_{system}.csv``
(:func:`critic_landscape.analysis.sensitivity.sensitivity_table`, read back by
:func:`~critic_landscape.analysis.sensitivity.read_sensitivity`); the figure computes nothing.
One column per setting (epsilon, rho, fit radius, margin, resolution, plane seed), one row per
index (median over runs with the interquartile range, and the converged and failed runs'
medians) and a last row with every index's AUROC and its bootstrap interval; the base value of
each setting is shaded (docs/statistics.md, "Index sensitivity").
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from critic_landscape import CriticLandscapeError
from critic_landscape.figures.style import fit_texts, new_figure, save_to, wrap_text

_SETTING_LABELS = {
    "epsilon": "epsilon / h",
    "rho": "rho (IQR units)",
    "fit_radius": "fit radius / h",
    "margin": "grid margin (fraction of path)",
    "resolution": "resolution (nodes per axis)",
    "plane_seed": "random-plane seed",
}
_INDEX_LABELS = {
    "sharpness": "sharpness (IQR units)",
    "basin_area_fraction": "basin fraction",
    "basin_area_connected_fraction": "connected\nbasin fraction",
    "log_kappa": r"$\log\kappa$ (fit)",
    "plane_log_kappa": r"$\log\kappa$ (plane)",
}


def _value_label(value: float) -> str:
    return f"{int(value)}" if float(value).is_integer() and abs(value) >= 1 else f"{value:g}"


def sensitivity_figure(table: pd.DataFrame, system: str, dpi: int = 100) -> Figure:
    """Index values and AUROC of ``system`` against each setting (3 in per column, 2 in per row)."""
    from matplotlib import colormaps
    from matplotlib.lines import Line2D

    rows = table[table["system"] == system]
    if rows.empty:
        raise CriticLandscapeError(f"no sensitivity rows for system {system!r}")
    settings = list(dict.fromkeys(rows["setting"]))
    indices = list(dict.fromkeys(rows["index"]))
    colours = {n: colormaps["tab10"](i % 10) for i, n in enumerate(indices)}
    fig = new_figure((2.6 * len(settings) + 1.2, 1.7 * (len(indices) + 1) + 1.2), dpi)
    axes = fig.subplots(len(indices) + 1, len(settings), squeeze=False, sharex="col")
    for j, setting in enumerate(settings):
        sub = rows[rows["setting"] == setting]
        values = sorted(set(sub["value"]))
        xs = np.arange(len(values))
        base = [k for k, v in enumerate(values) if sub[sub["value"] == v]["is_base"].any()]
        for i, name in enumerate(indices):
            ax = axes[i, j]
            r = sub[sub["index"] == name].set_index("value").reindex(values)
            med, q1, q3 = (r[c].to_numpy(float) for c in ("median", "q1", "q3"))
            ax.fill_between(xs, q1, q3, color="0.85", lw=0)
            ax.plot(xs, med, color="0.2", marker="o", ms=4, lw=1.2)
            ax.plot(
                xs,
                r["median_converged"].to_numpy(float),
                ls=":",
                marker="^",
                ms=4,
                color="tab:blue",
            )
            ax.plot(
                xs, r["median_failed"].to_numpy(float), ls=":", marker="v", ms=4, color="tab:red"
            )
            for k in base:
                ax.axvspan(k - 0.3, k + 0.3, color="gold", alpha=0.25, lw=0)
            if j == 0:
                ax.set_ylabel(_INDEX_LABELS.get(name, name), fontsize=8)
            if i == 0:
                ax.set_title(_SETTING_LABELS.get(setting, setting), fontsize=9)
            ax.tick_params(labelsize=7)
            ax.grid(True, alpha=0.3)
        ax = axes[-1, j]
        for n, name in enumerate(indices):
            r = sub[sub["index"] == name].set_index("value").reindex(values)
            off = (n - (len(indices) - 1) / 2) * 0.06
            au = r["auroc"].to_numpy(float)
            lo, hi = r["ci_low"].to_numpy(float), r["ci_high"].to_numpy(float)
            ax.plot(xs + off, au, marker="o", ms=3.5, lw=1.0, color=colours[name])
            ok = np.isfinite(lo)
            ax.vlines((xs + off)[ok], lo[ok], hi[ok], color=colours[name], lw=0.9)
        for k in base:
            ax.axvspan(k - 0.3, k + 0.3, color="gold", alpha=0.25, lw=0)
        ax.axhline(0.5, color="0.3", ls="--", lw=0.9)
        ax.set_ylim(-0.02, 1.02)
        if not np.isfinite(sub["auroc"].to_numpy(float)).any():
            why = next((w for w in sub["reason"] if w), "no test")
            ax.text(
                0.5,
                0.5,
                wrap_text(why, 28),
                transform=ax.transAxes,
                ha="center",
                va="center",
                fontsize=7,
            )
        ax.set_xticks(xs, [_value_label(v) for v in values])
        ax.set_xlabel(_SETTING_LABELS.get(setting, setting), fontsize=8)
        ax.tick_params(labelsize=7)
        if j == 0:
            ax.set_ylabel("AUROC\n(converged vs failed)", fontsize=8)
        ax.grid(True, alpha=0.3)
    batch = ", ".join(sorted(set(rows["batch"])))
    plane = ", ".join(sorted(set(rows["projection"])))
    counts = rows.iloc[0]
    fig.suptitle(
        f"{system}: landscape indices against their settings ({plane} plane, {batch} batch, "
        f"final episode; {int(counts['n_converged'])} converged, {int(counts['n_failed'])} "
        "failed runs); one setting varied at a time, the others at the base (shaded)",
        fontsize=10,
    )
    handles = [
        Line2D([], [], color="0.2", marker="o", ms=4, label="median, all runs (band: quartiles)"),
        Line2D([], [], color="tab:blue", ls=":", marker="^", ms=4, label="median, converged"),
        Line2D([], [], color="tab:red", ls=":", marker="v", ms=4, label="median, failed"),
        *(
            Line2D(
                [],
                [],
                color=colours[n],
                marker="o",
                ms=4,
                label=f"AUROC: {_INDEX_LABELS.get(n, n)}",
            )
            for n in indices
        ),
        Line2D([], [], color="0.3", ls="--", label="AUROC 0.5"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=5, fontsize=7, frameon=False)
    return fit_texts(fig)


def plot_sensitivity(
    table: pd.DataFrame, system: str, paths: list[str | Path], dpi: int = 100
) -> Path:
    """:func:`sensitivity_figure` of ``system`` saved to ``paths`` (png, pdf) atomically."""
    return save_to(sensitivity_figure(table, system, dpi), paths, dpi=dpi)[0]
