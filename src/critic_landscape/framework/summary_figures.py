"""The follow-up framework's figures across runs: one panel per representative run, i.e. per
(system, outcome) pair (the runs of ``analysis.representatives``), each titled with both.

- :func:`actor_landscape_summary`: the actor-landscape contours with the paths of the
  episode-end actor weights (rows: systems, columns: outcomes);
- :func:`trajectory_summary`: per run, the actor weights' alpha (top row) and the |TD error|
  (bottom row) against training time;
- :func:`state_td_summary`: per run, the share of the squared critic update per bin of one state
  pair (default the first: cart-pole (theta, theta_dot), spacecraft (theta1, omega1)) for the
  live (top row) and the frozen centre critic (bottom row).

Inputs map ``(system, outcome)`` to a Dataset or a file path of the kind drawn; the panels follow
the mapping's order. :func:`framework_summary_figures` writes the figures whose inputs are given.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from critic_landscape import CriticLandscapeError
from critic_landscape.figures.labels import SYSTEM_LABELS, axis_labels
from critic_landscape.figures.style import DPI, as_paths, fit_texts, new_figure, no_offset, save_to
from critic_landscape.figures.surfaces import episode_label, plot_landscape_contour
from critic_landscape.files.contracts import (
    ACTOR_LANDSCAPE_REQUIRED,
    STATE_TD_REQUIRED,
    TRAJECTORY_REQUIRED,
)
from critic_landscape.framework.figures import (
    ACTOR_LOSS_LABEL,
    CENTRE_STYLE,
    END_STYLE,
    EPISODE_CMAP,
    START_STYLE,
    TD_LABEL,
    TIME_LABEL,
    actor_episode,
    draw_series_vs_time,
    episode_norm,
    framework_dataset,
    marker_handle,
    trajectory_arrays,
)
from critic_landscape.framework.state_td_figures import draw_state_td_panel

Representatives = Mapping[tuple[str, str], "xr.Dataset | str | Path"]
SUMMARY_FIGURES: tuple[str, ...] = ("actor_landscapes", "trajectories", "state_td")


def representative_title(system: str, outcome: str, ds: xr.Dataset) -> str:
    """``cart-pole, converged (seed 3)``: a panel's system, outcome and seed."""
    seed = ds.attrs.get("seed")
    head = f"{SYSTEM_LABELS.get(system, system)}, {outcome}"
    return f"{head} (seed {seed})" if seed is not None else head


def representative_datasets(
    items: Representatives, kind: str, required: Sequence[str]
) -> list[tuple[str, str, xr.Dataset]]:
    """``(system, outcome, dataset)`` of each representative, each checked for ``required``."""
    if not items:
        raise CriticLandscapeError(f"no {kind.replace('_', ' ')} of any representative run to draw")
    out = []
    for key, value in items.items():
        if not (isinstance(key, tuple) and len(key) == 2):
            raise CriticLandscapeError(f"representatives are keyed (system, outcome), got {key!r}")
        out.append((str(key[0]), str(key[1]), framework_dataset(value, kind, required)))
    return out


def summary_grid(runs: Sequence[tuple[str, str, Any]]) -> tuple[int, int]:
    """(rows, columns) of the summary's panels: systems x outcomes, or, when every run has the
    same outcome (e.g. variants that all fail), the runs on up to three columns."""
    systems = list(dict.fromkeys(s for s, _, _ in runs))
    outcomes = list(dict.fromkeys(o for _, o, _ in runs))
    if len(outcomes) == 1 and len(runs) > 1:
        cols = min(3, len(runs))
        return -(-len(runs) // cols), cols
    return len(systems), len(outcomes)


def system_outcome_axes(fig: Figure, runs: Sequence[tuple[str, str, Any]]) -> list[Any]:
    """One axes per run on a grid of systems (rows) x outcomes (columns), in the runs' order of
    first appearance; a grid cell without a run says so. Runs of one outcome only fill the
    :func:`summary_grid` row by row."""
    systems = list(dict.fromkeys(s for s, _, _ in runs))
    outcomes = list(dict.fromkeys(o for _, o, _ in runs))
    rows, cols = summary_grid(runs)
    if len(outcomes) == 1 and len(runs) > 1:
        grid = fig.subplots(rows, cols, squeeze=False)
        for ax in grid.flat[len(runs) :]:
            ax.set_axis_off()
        return list(grid.flat[: len(runs)])
    grid = fig.subplots(len(systems), len(outcomes), squeeze=False)
    used = set()
    axes = []
    for system, outcome, _ in runs:
        i, j = systems.index(system), outcomes.index(outcome)
        used.add((i, j))
        axes.append(grid[i, j])
    for (i, j), ax in np.ndenumerate(grid):
        if (i, j) not in used:
            ax.set_axis_off()
            label = SYSTEM_LABELS.get(systems[i], systems[i])
            ax.text(0.5, 0.5, f"{label}: no {outcomes[j]} run", ha="center", va="center",
                    transform=ax.transAxes, color="0.4")  # fmt: skip
    return axes


def path_handles() -> list[Any]:
    """Legend entries of a landscape panel's path, start, end and centre (any run)."""
    path = Line2D([], [], color="white", lw=1.2, marker="o", ms=3.5, mfc="k", mec="white",
                  label="path of the episode-end actor weights (dots at round episode spacing)")  # fmt: skip
    return [
        path,
        marker_handle(START_STYLE, "start (first episode)"),
        marker_handle(END_STYLE, "end (last episode)", ms=11),
        marker_handle(CENTRE_STYLE, "centre (reference episode's end weights)"),
    ]


def actor_landscape_summary(
    landscapes: Representatives, scale: str = "linear", levels: int = 25, dpi: int = DPI
) -> Figure:
    """The representatives' actor-landscape contours with their paths, a colour bar each.

    Rows: systems; columns: outcomes. Each panel's title names the system, outcome, seed and the
    reference episode; axes name the plane (PCA: with the explained variance).
    """
    runs = representative_datasets(landscapes, "actor_landscape", ACTOR_LANDSCAPE_REQUIRED)
    rows, cols = summary_grid(runs)
    # at least two panels wide: the legend below holds two columns of entries
    fig = new_figure((5.4 * max(cols, 2), 4.4 * rows + 1.0), dpi)
    for ax, (system, outcome, ds) in zip(system_outcome_axes(fig, runs), runs, strict=True):
        title = (
            f"{representative_title(system, outcome, ds)}: {episode_label(ds, actor_episode(ds))}"
        )
        plot_landscape_contour(ds, scale=scale, levels=levels, zlabel=ACTOR_LOSS_LABEL,
                               title=title, mark_centre=True, ax=ax, legend=False)  # fmt: skip
    leg = fig.legend(handles=path_handles(), loc="outside lower center", ncols=2, fontsize="small")
    leg.get_frame().set_facecolor("0.85")
    fig.suptitle("Actor loss landscapes under the frozen critic, representative runs",
                 fontsize="medium")  # fmt: skip
    return fit_texts(fig)


def progress_colorbar(fig: Figure, axes: Any, cmap: str = EPISODE_CMAP) -> Any:
    """One colour bar for panels whose runs have different episode counts: first to last."""
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    cbar = fig.colorbar(ScalarMappable(Normalize(0.0, 1.0), cmap), ax=axes, shrink=0.8,
                        pad=0.01, label="episode of each run")  # fmt: skip
    cbar.set_ticks([0.0, 1.0], labels=["first", "last"])
    return cbar


def trajectory_summary(
    trajectories: Representatives,
    landscapes: Representatives | None = None,
    cmap: str = EPISODE_CMAP,
    dpi: int = DPI,
) -> Figure:
    """Per representative (a column): the actor weights' alpha (top) and |TD error| (bottom,
    log axis) against training time [s], episode ends over the run and the recorded episodes'
    steps, coloured from the first to the last episode. landscapes: the runs' actor landscapes
    (same keys), whose explained variance names the alpha axes."""
    runs = representative_datasets(trajectories, "trajectory", TRAJECTORY_REQUIRED)
    land = dict(landscapes or {})
    fig = new_figure((4.2 * len(runs) + 1.0, 7.4), dpi)
    axes = fig.subplots(2, len(runs), squeeze=False, sharex="col")
    handles: list[Any] = []
    for j, (system, outcome, traj) in enumerate(runs):
        arrays = trajectory_arrays(traj)
        norm = episode_norm(arrays)
        names = land.get((system, outcome))
        names = (
            framework_dataset(names, "actor_landscape", ACTOR_LANDSCAPE_REQUIRED)
            if names is not None
            else traj
        )
        top, bottom = axes[0, j], axes[1, j]
        draw_series_vs_time(top, arrays, "alpha", norm, cmap)
        top.axhline(0.0, color="tab:orange", ls=":", lw=1.2, zorder=1)
        top.set_ylabel(axis_labels(names)[0])
        no_offset(top.yaxis)
        top.set_title(representative_title(system, outcome, traj), fontsize="medium")
        handles = draw_series_vs_time(bottom, arrays, "td", norm, cmap)
        bottom.set_ylabel(TD_LABEL)
        bottom.set_xlabel(TIME_LABEL)
        no_offset(bottom.xaxis)
    progress_colorbar(fig, axes, cmap)
    handles += [
        marker_handle(START_STYLE, "start (first episode)"),
        marker_handle(END_STYLE, "end (last episode)", ms=11),
        Line2D([], [], color="tab:orange", ls=":", lw=1.2, label="α = 0: the centre"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=5, fontsize="small",
               frameon=False)  # fmt: skip
    fig.suptitle("Actor weights and TD error over training, representative runs",
                 fontsize="medium")  # fmt: skip
    return fit_texts(fig)


def state_td_summary(
    maps: Representatives, pair: int = 0, log: bool | None = None, dpi: int = DPI
) -> Figure:
    """Per representative (a column): the share of the squared critic update per bin of state
    pair ``pair`` for the live critic (top) and the frozen centre critic (bottom), empty bins
    blank, a colour bar each. log: colour scale (None: log when the shares span > 2 decades)."""
    runs = representative_datasets(maps, "state_td", STATE_TD_REQUIRED)
    for system, outcome, ds in runs:
        if not 0 <= pair < int(ds.sizes["pair"]):
            raise CriticLandscapeError(
                f"state pair {pair} is not in the state-TD map of {system}, {outcome} "
                f"({ds.sizes['pair']} pairs)"
            )
    fig = new_figure((4.0 * len(runs) + 0.4, 7.6), dpi)
    axes = fig.subplots(2, len(runs), squeeze=False)
    fig.get_layout_engine().set(wspace=0.06)  # a colour bar's label clear of the next y label
    rows = (("update_share_live", "live critic"), ("update_share_frozen", "frozen centre critic"))
    for j, (system, outcome, ds) in enumerate(runs):
        for i, (name, who) in enumerate(rows):
            ax = axes[i, j]
            draw_state_td_panel(ax, ds, pair, name, log)
            head = f"{representative_title(system, outcome, ds)}\n" if i == 0 else ""
            ax.set_title(f"{head}update share, {who}", fontsize="small")
    fig.suptitle(
        "Where the critic's squared updates fall in state space (first state pair), "
        "representative runs",
        fontsize="medium",
    )
    return fit_texts(fig)


def framework_summary_figures(
    outputs: Mapping[str, str | Path | Sequence[str | Path]],
    landscapes: Representatives | None = None,
    trajectories: Representatives | None = None,
    state_td: Representatives | None = None,
    pair: int = 0,
    dpi: int = DPI,
) -> dict[str, list[Path]]:
    """Write the summary figures named in ``outputs`` (keys of :data:`SUMMARY_FIGURES`, values one
    path or several: ``.png``, ``.pdf``); each needs its input mapping."""
    unknown = sorted(set(outputs) - set(SUMMARY_FIGURES))
    if unknown:
        raise CriticLandscapeError(
            f"unknown summary figure(s) {unknown} (known: {', '.join(SUMMARY_FIGURES)})"
        )
    makers = {
        "actor_landscapes": (landscapes, lambda: actor_landscape_summary(landscapes, dpi=dpi)),
        "trajectories": (trajectories, lambda: trajectory_summary(trajectories, landscapes, dpi=dpi)),
        "state_td": (state_td, lambda: state_td_summary(state_td, pair, dpi=dpi)),
    }  # fmt: skip
    written = {}
    for name, paths in outputs.items():
        given, make = makers[name]
        if not given:
            raise CriticLandscapeError(f"summary figure {name!r} needs its input files")
        written[name] = save_to(make(), as_paths(paths))
    return written
