"""Each landscape index against the normalized system cost, over every run (docs/statistics.md).

Inputs are the tidy run table (:func:`critic_landscape.analysis.bootstrap.as_table`: one row per
system x seed x projection x episode) and its rank correlations
(:func:`critic_landscape.analysis.bootstrap.correlations`), whose pooled rows (``system = "all"``)
give each panel's Spearman rho, permutation p and n. The figure computes no statistic itself.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from critic_landscape import CriticLandscapeError
from critic_landscape.figures.style import fit_texts, new_figure, save_to

#: Axis labels (what, and units) of the index and cost columns.
LABELS: dict[str, str] = {
    "sharpness": "sharpness (IQR-normalized)",
    "basin_area": r"basin area ($\alpha$-$\beta$ units$^2$)",
    "basin_area_connected": r"connected basin area ($\alpha$-$\beta$ units$^2$)",
    "log_kappa": r"$\log\kappa$ (-)",
    "normalized_cost": r"normalized cost $\tilde{J}_H$ (-)",
    "mean_cost": "undiscounted mean stage cost (-)",
}
_MARKERS = ("o", "s", "^", "D", "v", "P", "X")


def axis_scale(values: np.ndarray, decades: float = 2.0) -> tuple[str, float | None]:
    """Scale for an axis showing ``values``: ``("linear", None)``, ``("log", None)`` or
    ``("symlog", linthresh)``.

    Logarithmic when every finite value is >= 0 and the positive ones span at least
    ``decades`` decades; symlog (linear below the decade under the smallest positive value,
    which is the returned linthresh, so zeros show at 0) when some values are exactly zero, log otherwise.
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    pos = v[v > 0]
    if v.size == 0 or np.any(v < 0) or pos.size < 2:
        return "linear", None
    if np.log10(pos.max() / pos.min()) < decades:
        return "linear", None
    if np.any(v == 0):
        return "symlog", float(10 ** np.floor(np.log10(pos.min())))
    return "log", None


def _apply_scale(ax: Any, axis: str, values: np.ndarray) -> None:
    kind, thresh = axis_scale(values)
    setter = ax.set_xscale if axis == "x" else ax.set_yscale
    if kind == "symlog":
        setter("symlog", linthresh=thresh, linscale=1.0)
    else:
        setter(kind)


def _pooled(
    correlations: pd.DataFrame, episode: str, cost: str, indices: Sequence[str] | None
) -> tuple[pd.DataFrame, list[str]]:
    # The rows pooled over systems at ``episode``, and the indices to draw (default: theirs).
    corr = correlations.astype({"system": str, "episode": str})
    pooled = corr[(corr["system"] == "all") & (corr["episode"] == episode)]
    pooled = pooled[pooled["cost"] == cost]
    if pooled.empty:
        raise CriticLandscapeError(
            f"correlations have no pooled rows (system 'all') for episode {episode!r} and "
            f"cost {cost!r}"
        )
    return pooled, list(indices) if indices is not None else list(dict.fromkeys(pooled["index"]))


def _stat_line(pooled: pd.DataFrame, projection: str, name: str) -> str:
    # ``pca: rho = +0.52, p = 0.003, n = 16`` of the pooled correlation of one panel.
    rows = pooled[(pooled["projection"].astype(str) == projection) & (pooled["index"] == name)]
    if rows.empty:
        raise CriticLandscapeError(
            f"correlations lack the pooled row of {name} in the {projection} projection"
        )
    r = rows.iloc[0]
    if np.isfinite(r["rho"]):
        stat = f"ρ = {r['rho']:+.2f}, p = {r['p_value']:.2g}"
    else:
        stat = f"ρ n/a ({r['reason']})"
    return f"{projection}: {stat}, n = {r['n']}"


def index_vs_cost_figure(
    table: pd.DataFrame,
    correlations: pd.DataFrame,
    episode: str = "final",
    indices: Sequence[str] | None = None,
    cost: str = "normalized_cost",
    dpi: int = 120,
) -> Figure:
    """Scatter of each index against the normalized cost, one point per (run, projection).

    table: the checked tidy table (``analysis.stats.as_table``); correlations: its
    ``analysis.stats.correlations``. indices: the panels (default: the indices of the
    correlations, in their order). A 2 x 2 grid (for the four default indices) of 11 x 8.5 in
    at ``dpi`` (1320 x 1020 px at the default), rows of ``episode`` only. Colour = system,
    marker = projection, open marker = diverged run. The x axis (cost) and each y axis are
    logarithmic when the values span two decades or more (symlog when zeros occur, see
    :func:`axis_scale`). Each panel's title gives, per projection, the pooled Spearman rho,
    permutation p and n. Non-finite points cannot be drawn; their count is noted in the panel.
    """
    from matplotlib import colormaps
    from matplotlib.lines import Line2D

    episode = str(episode)
    df = table[table["episode"] == episode]
    if df.empty:
        raise CriticLandscapeError(f"table has no rows for episode {episode!r}")
    pooled, indices = _pooled(correlations, episode, cost, indices)
    systems = sorted(df["system"].unique())
    projections = sorted(df["projection"].unique())
    colours = {s: colormaps["tab10"](i % 10) for i, s in enumerate(systems)}
    markers = {p: _MARKERS[i % len(_MARKERS)] for i, p in enumerate(projections)}

    ncols = 2 if len(indices) > 1 else 1
    nrows = math.ceil(len(indices) / ncols)
    fig = new_figure((11, 8.5), dpi)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    for ax in axes.flat[len(indices) :]:
        ax.set_visible(False)
    for ax, name in zip(axes.flat, indices, strict=False):
        x_all, y_all = df[cost].to_numpy(), df[name].to_numpy()
        for (sys_name, proj), grp in df.groupby(["system", "projection"], sort=True):
            x, y = grp[cost].to_numpy(), grp[name].to_numpy()
            div = grp["diverged"].to_numpy().astype(bool)
            for mask, face in ((~div, colours[sys_name]), (div, "none")):
                if mask.any():
                    ax.scatter(
                        x[mask],
                        y[mask],
                        s=42,
                        marker=markers[proj],
                        facecolors=face,
                        edgecolors=colours[sys_name],
                        linewidths=1.3,
                        alpha=0.85,
                    )
        lines = [_stat_line(pooled, proj, name) for proj in projections]
        ax.set_title(LABELS.get(name, name).split(" (")[0] + "\n" + "\n".join(lines), fontsize=9)
        ax.set_xlabel(LABELS.get(cost, cost))
        ax.set_ylabel(LABELS.get(name, name))
        shown = np.isfinite(x_all) & np.isfinite(y_all)
        if shown.any():
            _apply_scale(ax, "x", x_all[shown])
            _apply_scale(ax, "y", y_all[shown])
        else:
            ax.text(0.5, 0.5, "no finite values", transform=ax.transAxes, ha="center")
        ax.grid(True, which="major", alpha=0.3)
        hidden = int((~shown).sum())
        if hidden:
            ax.text(
                0.99,
                0.01,
                f"{hidden} non-finite point(s) not shown",
                transform=ax.transAxes,
                ha="right",
                va="bottom",
                fontsize=8,
                color="0.35",
            )

    handles = [Line2D([], [], ls="", marker="o", ms=7, color=colours[s], label=s) for s in systems]
    handles += [
        Line2D([], [], ls="", marker=markers[p], ms=7, color="0.3", label=f"{p} projection")
        for p in projections
    ]
    handles.append(
        Line2D([], [], ls="", marker="o", ms=7, mfc="none", mec="0.3", label="diverged run")
    )
    fig.legend(
        handles=handles, loc="outside lower center", ncols=len(handles), fontsize=9, frameon=False
    )
    fig.suptitle(
        f"Landscape indices vs normalized cost, {episode} episode "
        "(one point per run and projection; ρ: Spearman rank correlation pooled over systems, "
        "confounded by the system: see the per-system AUROC figures)",
        fontsize=11,
    )
    return fit_texts(fig)


def plot_index_vs_cost(
    table: pd.DataFrame,
    correlations: pd.DataFrame,
    path_png: str | Path,
    path_pdf: str | Path | None = None,
    episode: str = "final",
    indices: Sequence[str] | None = None,
    cost: str = "normalized_cost",
    dpi: int = 120,
) -> Path:
    """:func:`index_vs_cost_figure`, written atomically to ``path_png`` (and ``path_pdf``)."""
    fig = index_vs_cost_figure(table, correlations, episode, indices, cost, dpi)
    save_to(fig, [p for p in (path_png, path_pdf) if p is not None], dpi=dpi)
    return Path(path_png)
