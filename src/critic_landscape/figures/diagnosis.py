"""The diagnosis figure of a system: AUROC per index x batch x snapshot.

Input: the table of :func:`critic_landscape.analysis.diagnosis.diagnosis_table` (or
``diagnosis.csv`` read back by :func:`critic_landscape.analysis.diagnosis.read_diagnosis`).
The figure computes no statistic: one panel per batch (own, matched, probe), the snapshot
episode on the x axis, one point per index and plane with its bootstrap interval, a dashed
line at 0.5 and a star over each Holm-significant point (docs/statistics.md, "The diagnosis").
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.diagnosis import BATCHES, episode_order
from critic_landscape.figures.style import fit_texts, new_figure, save_to, wrap_text

_INDEX_LABELS = {
    "sharpness": "sharpness",
    "basin_area_fraction": "basin fraction",
    "basin_area_connected_fraction": "connected basin fraction",
    "log_kappa": r"$\log\kappa$ (fit)",
    "plane_log_kappa": r"$\log\kappa$ (plane Hessian)",
}
_BATCH_TITLES = {
    "own": "own batch (reference episode)",
    "matched": "matched batch (last k steps)",
    "probe": "probe batch (fixed transitions)",
}
_MARKERS = ("o", "s", "^", "D", "v")


def diagnosis_figure(table: pd.DataFrame, system: str, dpi: int = 120) -> Figure:
    """AUROC with interval of every index of ``system``, one panel per batch (12 x 5 in).

    x: the snapshot episodes (final, mid, numbered ones ascending) present in the panel; colour
    = index, marker = projection; the whisker is the bootstrap interval, a star marks a
    Holm-adjusted p < 0.05. A batch without any test says why in its panel.
    """
    from matplotlib import colormaps
    from matplotlib.lines import Line2D

    rows = table[table["system"] == system]
    if rows.empty:
        raise CriticLandscapeError(f"no diagnosis rows for system {system!r}")
    batches = [b for b in BATCHES if b in set(rows["batch"])]
    indices = list(dict.fromkeys(rows["index"]))
    projections = sorted(set(rows["projection"]))
    colours = {n: colormaps["tab10"](i % 10) for i, n in enumerate(indices)}
    markers = {p: _MARKERS[i % len(_MARKERS)] for i, p in enumerate(projections)}
    combos = [(n, p) for n in indices for p in projections]
    width = 0.8
    offsets = (np.arange(len(combos)) - (len(combos) - 1) / 2) * width / max(len(combos), 1)
    fig = new_figure((12, 5), dpi)
    axes = np.atleast_1d(fig.subplots(1, len(batches), sharey=True, squeeze=False)[0])
    m = int(rows["family_size"].iloc[0])
    for ax, batch in zip(axes, batches, strict=True):
        sub = rows[rows["batch"] == batch]
        episodes = sorted(set(sub["episode"]), key=episode_order)
        for x0, episode in enumerate(episodes):
            for off, (name, proj) in zip(offsets, combos, strict=True):
                r = sub[(sub["episode"] == episode) & (sub["index"] == name)]
                r = r[r["projection"] == proj]
                if r.empty or not np.isfinite(r["auroc"].iloc[0]):
                    continue
                r = r.iloc[0]
                x = x0 + off
                if np.isfinite(r["ci_low"]):
                    ax.plot([x, x], [r["ci_low"], r["ci_high"]], color=colours[name], lw=1.3)
                ax.plot(x, r["auroc"], ls="", marker=markers[proj], ms=6, color=colours[name])
                if r["p_holm"] < 0.05:
                    top = r["ci_high"] if np.isfinite(r["ci_high"]) else r["auroc"]
                    ax.text(x, top + 0.015, "*", ha="center", va="bottom", fontsize=12)
        for x0 in range(1, len(episodes)):  # the snapshots' groups apart
            ax.axvline(x0 - 0.5, color="0.85", lw=0.8)
        ax.axhline(0.5, color="0.3", ls="--", lw=1.0)
        ax.set_xticks(range(len(episodes)), [f"ep. {e}" if e[0].isdigit() else e for e in episodes])
        ax.set_xlim(-0.6, len(episodes) - 0.4)
        ax.set_ylim(-0.02, 1.1)
        ax.set_xlabel("snapshot (reference episode)")
        ax.grid(True, axis="y", alpha=0.3)
        tested = sub[np.isfinite(sub["p"])]
        if tested.empty:
            why = next((w for w in sub["reason"] if w), "") or next(
                (w for w in sub["undefined_reasons"] if w), "no finite index values"
            )
            ax.text(0.5, 0.55, wrap_text(why, 40), transform=ax.transAxes, ha="center", fontsize=9)
            counts = "no test"
        else:
            counts = (
                f"{int(tested['n_converged'].max())} conv. / {int(tested['n_failed'].max())} failed"
            )
        ax.set_title(f"{_BATCH_TITLES.get(batch, batch)}\n{counts}", fontsize=10)
    axes[0].set_ylabel("AUROC: P(index of a converged run\n> index of a failed run)")
    fig.suptitle(
        f"{system}: does a landscape index tell converged from failed runs? AUROC with "
        f"{int(100 * float(rows['confidence'].iloc[0]))} % stratified bootstrap interval; "
        f"* Holm-adjusted p < 0.05 over {m} tests",
        fontsize=11,
    )
    handles = [
        Line2D([], [], ls="", marker="o", ms=6, color=colours[n], label=_INDEX_LABELS.get(n, n))
        for n in indices
    ]
    handles += [
        Line2D([], [], ls="", marker=markers[p], ms=6, color="0.35", label=f"{p} plane")
        for p in projections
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


def write_diagnosis_figures(
    table: pd.DataFrame, figures: Mapping[str, Sequence[str | Path]], dpi: int = 120
) -> dict[str, Path]:
    """:func:`diagnosis_figure` of each system of ``figures`` (system -> [png, pdf] paths),
    each written atomically. Returns ``{"diagnosis_<system>": png path}``."""
    out = {}
    for system, paths in figures.items():
        fig = diagnosis_figure(table, system, dpi)
        out[f"diagnosis_{system}"] = save_to(fig, list(paths), dpi=dpi)[0]
    return out
