"""The diagnosis figures: how well each landscape index tells converged from failed runs.

They compute no statistic themselves; each draws an AUROC table read back from its csv
(:func:`critic_landscape.diagnosis.auroc_table.read_auroc_table`):

* the within-system AUROC figure (:func:`separation_figure`): the table of
  :func:`critic_landscape.diagnosis.separation.separation` (``auroc.csv``, kind
  ``separation``), one row per system x
  projection x episode x index with the AUROC, its interval and the Holm-adjusted p
  (docs/statistics.md);
* the diagnosis figure of a system (:func:`diagnosis_figure`): the table of
  :func:`critic_landscape.diagnosis.index_table.diagnosis_table` (``diagnosis.csv``, kind
  ``diagnosis``): one panel per batch (own,
  matched, probe), the snapshot episode on the x axis, one point per index and plane with its
  bootstrap interval, a dashed line at 0.5 and a star over each Holm-significant point
  (docs/statistics.md, "The diagnosis");
* the settings-sweep figure of a system (:func:`settings_sweep_figure`):
  ``settings_sweep_{system}.csv``
  (:func:`critic_landscape.diagnosis.settings_sweep.sweep_table`, kind
  ``settings_sweep``): one column per
  setting (epsilon, rho, fit radius, margin, resolution, plane seed), one row per index (median
  over runs with the interquartile range, and the converged and failed runs' medians) and a
  last row with every index's AUROC and its bootstrap interval; the base value of each setting
  is shaded (docs/statistics.md, "Settings sweep").

An AUROC point with its interval and Holm star is drawn by one helper
(:func:`draw_auroc_point`), and so are the chance line and the legend below the axes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from critic_landscape import CriticLandscapeError
from critic_landscape.diagnosis.separation import BATCHES, episode_order
from critic_landscape.figures.style import fit_texts, new_figure, save_to, wrap_text

_SHORT = {
    "sharpness": "sharpness",
    "basin_area": "basin area",
    "basin_area_connected": "connected\nbasin area",
    "log_kappa": r"$\log\kappa$",
}
_DIAGNOSIS_LABELS = {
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
_SETTING_LABELS = {
    "epsilon": "epsilon / h",
    "rho": "rho (IQR units)",
    "fit_radius": "fit radius / h",
    "margin": "grid margin (fraction of path)",
    "resolution": "resolution (nodes per axis)",
    "plane_seed": "random-plane seed",
}
_SWEPT_INDEX_LABELS = {
    "sharpness": "sharpness (IQR units)",
    "basin_area_fraction": "basin fraction",
    "basin_area_connected_fraction": "connected\nbasin fraction",
    "log_kappa": r"$\log\kappa$ (fit)",
    "plane_log_kappa": r"$\log\kappa$ (plane)",
}


# --- shared drawing ---------------------------------------------------------------------------


def draw_auroc_point(
    ax: Any,
    x: float,
    row: Mapping[str, Any],
    colour: Any,
    whisker: float,
    star_offset: float,
    star_size: float,
    **marker: Any,
) -> None:
    """One table row's AUROC at ``x``: its interval as a whisker (``whisker`` wide, in
    ``colour``), the point (``marker``: the line properties of the marker) and a star above it
    when the Holm-adjusted p is under 0.05."""
    if np.isfinite(row["ci_low"]):
        ax.plot([x, x], [row["ci_low"], row["ci_high"]], color=colour, lw=whisker)
    ax.plot(x, row["auroc"], ls="", **marker)
    if row["p_holm"] < 0.05:
        top = row["ci_high"] if np.isfinite(row["ci_high"]) else row["auroc"]
        ax.text(x, top + star_offset, "*", ha="center", va="bottom", fontsize=star_size)


def chance_line(ax: Any, lw: float = 1.0) -> None:
    """The dashed line at AUROC 0.5 (no separation)."""
    ax.axhline(0.5, color="0.3", ls="--", lw=lw)


def legend_below(
    fig: Figure, handles: list[Any], ncols: int | None = None, fontsize: float = 8
) -> None:
    """The figure's legend under its axes, ``ncols`` columns (default: up to 5)."""
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncols=min(len(handles), 5) if ncols is None else ncols,
        fontsize=fontsize,
        frameon=False,
    )


# --- the within-system AUROC figure -----------------------------------------------------------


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
            x = i + off
            draw_auroc_point(
                ax, x, r, colours[proj], 1.6, 0.02, 13,
                marker="o", ms=7, mec=colours[proj],
                mfc=colours[proj] if ep == "final" else "white", mew=1.6,
            )  # fmt: skip
            # the Holm-adjusted p under each point: what a reader needs to judge it
            ax.text(x, -0.09, short_p(r["p_holm"]), ha="center", va="center", fontsize=7)
    chance_line(ax)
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
    legend_below(fig, handles)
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

    sep: the :func:`~critic_landscape.diagnosis.separation.separation` table, e.g. read back
    from ``auroc.csv``, so that a figure setting reruns only the drawing, not the bootstrap.
    figures: system -> [png path] or [png, pdf]. Returns ``{"auroc_<system>": png path, ...}``.
    """
    return {
        f"auroc_{system}": plot_separation(
            sep, system, paths[0], paths[1] if len(paths) > 1 else None, dpi=dpi
        )
        for system, paths in ((k, list(v)) for k, v in figures.items())
    }


# --- the diagnosis figure ---------------------------------------------------------------------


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
                draw_auroc_point(
                    ax, x0 + off, r.iloc[0], colours[name], 1.3, 0.015, 12,
                    marker=markers[proj], ms=6, color=colours[name],
                )  # fmt: skip
        for x0 in range(1, len(episodes)):  # the snapshots' groups apart
            ax.axvline(x0 - 0.5, color="0.85", lw=0.8)
        chance_line(ax)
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
        Line2D([], [], ls="", marker="o", ms=6, color=colours[n], label=_DIAGNOSIS_LABELS.get(n, n))
        for n in indices
    ]
    handles += [
        Line2D([], [], ls="", marker=markers[p], ms=6, color="0.35", label=f"{p} plane")
        for p in projections
    ]
    handles.append(Line2D([], [], ls="--", color="0.3", label="0.5: no separation"))
    legend_below(fig, handles)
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


# --- the settings-sweep figure ------------------------------------------------------------


def _value_label(value: float) -> str:
    return f"{int(value)}" if float(value).is_integer() and abs(value) >= 1 else f"{value:g}"


def settings_sweep_figure(table: pd.DataFrame, system: str, dpi: int = 100) -> Figure:
    """Index values and AUROC of ``system`` against each setting (3 in per column, 2 in per row)."""
    from matplotlib import colormaps
    from matplotlib.lines import Line2D

    rows = table[table["system"] == system]
    if rows.empty:
        raise CriticLandscapeError(f"no settings-sweep rows for system {system!r}")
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
                ax.set_ylabel(_SWEPT_INDEX_LABELS.get(name, name), fontsize=8)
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
        chance_line(ax, lw=0.9)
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
                label=f"AUROC: {_SWEPT_INDEX_LABELS.get(n, n)}",
            )
            for n in indices
        ),
        Line2D([], [], color="0.3", ls="--", label="AUROC 0.5"),
    ]
    legend_below(fig, handles, ncols=5, fontsize=7)
    return fit_texts(fig)


def plot_settings_sweep(
    table: pd.DataFrame, system: str, paths: list[str | Path], dpi: int = 100
) -> Path:
    """:func:`settings_sweep_figure` of ``system`` saved to ``paths`` (png, pdf) atomically."""
    return save_to(settings_sweep_figure(table, system, dpi), paths, dpi=dpi)[0]
