"""Within-system AUROC figures: how well each landscape index tells converged from failed runs.

Input: the table of :func:`critic_landscape.analysis.separation.separation` (or
``auroc.csv`` read back by :func:`critic_landscape.analysis.separation.read_separation`), one
row per system x projection x episode x index with the AUROC, its interval and the
Holm-adjusted p (docs/statistics.md). The figures compute no statistic themselves.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from critic_landscape import CriticLandscapeError
from critic_landscape.figures.style import fit_texts, new_figure, save_to, wrap_text

_SHORT = {
    "sharpness": "sharpness",
    "basin_area": "basin area",
    "basin_area_connected": "connected\nbasin area",
    "log_kappa": r"$\log\kappa$",
}


def short_p(p: float) -> str:
    """A p-value in at most four characters, so that four fit side by side: 0.33, 0.05, 6e-4."""
    if not np.isfinite(p):
        return "n/a"
    if p >= 0.01:
        return f"{p:.2f}"
    mantissa, exponent = f"{p:.0e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def separation_figure(sep: pd.DataFrame, system: str, dpi: int = 120) -> Figure:
    """AUROC with its interval per index of one system, grouped by projection and episode.

    8 x 5 in at ``dpi``. One group of points per index, one point per (projection, episode):
    colour = projection, filled = final, open = other episodes; a dashed line at 0.5 (no
    separation); a star marks Holm-adjusted p < 0.05. A system without a test gets the reason
    in place of the axes' content.
    """
    from matplotlib import colormaps
    from matplotlib.lines import Line2D

    rows = sep[sep["system"] == system]
    if rows.empty:
        raise CriticLandscapeError(f"no separation rows for system {system!r}")
    fig = new_figure((8, 5), dpi)
    ax = fig.subplots()
    indices = list(dict.fromkeys(rows["index"]))
    combos = list(dict.fromkeys(zip(rows["projection"], rows["episode"], strict=True)))
    projections = list(dict.fromkeys(p for p, _ in combos))
    colours = {p: colormaps["tab10"](i % 10) for i, p in enumerate(projections)}
    width = 0.7
    offsets = (np.arange(len(combos)) - (len(combos) - 1) / 2) * width / max(len(combos), 1)
    tested = rows[np.isfinite(rows["p_value"])]
    m = int(rows["family_size"].iloc[0])
    for i, name in enumerate(indices):
        for off, (proj, ep) in zip(offsets, combos, strict=True):
            r = rows[(rows["index"] == name) & (rows["projection"] == proj)]
            r = r[r["episode"] == ep]
            if r.empty or not np.isfinite(r["auroc"].iloc[0]):
                continue
            r = r.iloc[0]
            x, y = i + off, r["auroc"]
            if np.isfinite(r["ci_low"]):
                ax.plot([x, x], [r["ci_low"], r["ci_high"]], color=colours[proj], lw=1.6)
            ax.plot(
                x,
                y,
                ls="",
                marker="o",
                ms=7,
                mec=colours[proj],
                mfc=colours[proj] if ep == "final" else "white",
                mew=1.6,
            )
            if r["p_holm"] < 0.05:
                top = r["ci_high"] if np.isfinite(r["ci_high"]) else y
                ax.text(x, top + 0.02, "*", ha="center", va="bottom", fontsize=13)
            # the Holm-adjusted p under each point: what a reader needs to judge it
            ax.text(x, -0.09, short_p(r["p_holm"]), ha="center", va="center", fontsize=7)
    ax.axhline(0.5, color="0.3", ls="--", lw=1.0)
    ax.axhline(-0.04, color="0.6", lw=0.6)
    ax.set_xlim(-0.6, len(indices) - 0.4)
    ax.set_ylim(-0.14, 1.08)
    ax.set_yticks(np.linspace(0.0, 1.0, 6))
    ax.set_xticks(range(len(indices)), [_SHORT.get(n, n) for n in indices])
    ax.set_ylabel("AUROC: P(index of a converged run\n> index of a failed run)")
    ax.grid(True, axis="y", alpha=0.3)
    if tested.empty:
        reason = rows["reason"].iloc[0] or "no finite index values"
        ax.text(
            0.5,
            0.62,
            wrap_text(f"{system}: {reason}", 60),
            transform=ax.transAxes,
            ha="center",
            fontsize=11,
        )
        counts = ""
    else:
        counts = (
            f" ({int(tested['n_converged'].max())} converged, "
            f"{int(tested['n_failed'].max())} failed runs)"
        )
    ax.set_title(
        f"{system}: converged vs failed runs by landscape index{counts}\n"
        f"AUROC, {int(100 * rows['confidence'].iloc[0])} % stratified bootstrap interval; "
        f"numbers: Holm-adjusted p over {m} tests (* < 0.05)",
        fontsize=10,
    )
    handles = [
        Line2D(
            [],
            [],
            ls="",
            marker="o",
            ms=7,
            mec=colours[p],
            mfc=colours[p] if e == "final" else "white",
            mew=1.6,
            label=f"{p}, {e}",
        )
        for p, e in combos
    ]
    handles.append(Line2D([], [], ls="--", color="0.3", label="0.5: no separation"))
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncols=min(len(handles), 5),
        fontsize=8,
        frameon=False,
    )
    return fit_texts(fig)


def plot_separation(
    sep: pd.DataFrame,
    system: str,
    path_png: str | Path,
    path_pdf: str | Path | None = None,
    dpi: int = 120,
) -> Path:
    """:func:`separation_figure` of ``system``, written atomically to ``path_png`` (and pdf)."""
    fig = separation_figure(sep, system, dpi)
    save_to(fig, [p for p in (path_png, path_pdf) if p is not None], dpi=dpi)
    return Path(path_png)


def write_separation_figures(
    sep: pd.DataFrame, figures: Mapping[str, Sequence[str | Path]], dpi: int = 120
) -> dict[str, Path]:
    """The AUROC figure (:func:`plot_separation`) of each system of ``figures``.

    sep: the :func:`~critic_landscape.analysis.separation.separation` table, e.g. read back
    from ``auroc.csv``, so that a figure setting reruns only the drawing, not the bootstrap.
    figures: system -> [png path] or [png, pdf]. Returns ``{"auroc_<system>": png path, ...}``.
    """
    return {
        f"auroc_{system}": plot_separation(
            sep, system, paths[0], paths[1] if len(paths) > 1 else None, dpi=dpi
        )
        for system, paths in ((k, list(v)) for k, v in figures.items())
    }
