"""The follow-up framework's figures of one run (Liu, Guo, Gill, arXiv 2603.14600).

Three files, each read as an xarray Dataset (docs/architecture.md, the framework's file kinds):

- actor landscape (kind ``actor_landscape``): the actor loss L_a(alpha, beta) under the frozen
  critic, in the critic landscape's layout, drawn by :mod:`critic_landscape.figures.surfaces`
  with the actor's loss label and title (:func:`plot_actor_surface`, :func:`plot_actor_contour`);
- trajectory (kind ``trajectory``): training time, |TD error| and the actor weights' plane
  coordinates, per recorded step and per episode end (:func:`plot_trajectory`);
- state-TD map (kind ``state_td``): its figures are
  :mod:`critic_landscape.framework.state_td_figures`'s.

The ``*_figure(s)`` functions take a Dataset or a file path and write the figure to the paths
given (PNG, PDF). The drawing helpers (``draw_*``) are shared with the across-run figures of
:mod:`critic_landscape.framework.summary_figures`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from critic_landscape.figures.labels import (
    PROJECTION_LABELS,
    axis_labels,
    power_of_ten,
    run_title,
    seed_label,
    system_label,
    with_factor,
)
from critic_landscape.figures.style import (
    DPI,
    as_paths,
    fit_texts,
    new_figure,
    no_offset,
    open_input,
    save_to,
)
from critic_landscape.figures.surfaces import (
    episode_label,
    plot_landscape_contour,
    plot_landscape_surface,
)
from critic_landscape.figures.training_run import envelope
from critic_landscape.files.contracts import (
    ACTOR_LANDSCAPE_REQUIRED,
    KIND_ATTR,
    TRAJECTORY_REQUIRED,
)
from critic_landscape.files.io import check_contents

ACTOR_LOSS_LABEL = r"actor loss $L_a$"
TD_LABEL = "TD error |e| (-)"
TIME_LABEL = "training time [s]"
EPISODE_CMAP = "viridis"
MAX_3D_POINTS = 2000  # per recorded episode: a denser 3-D line draws the same picture
TRAJECTORY_FIGSIZE: tuple[float, float] = (13.0, 6.8)  # inches: 3-D curve left, 3 panels right


# --- inputs ---------------------------------------------------------------------------------------


def framework_dataset(
    value: xr.Dataset | str | Path, kind: str, required: Sequence[str]
) -> xr.Dataset:
    """``value`` as a Dataset of file kind ``kind`` holding ``required``; else an error naming them.

    A path is opened and checked (:func:`critic_landscape.figures.style.open_input`); a Dataset
    is checked for the variables, and for the kind when it carries a kind attribute (one built
    in memory by a ``*_from_run_file`` function may not).
    """
    if isinstance(value, (str, Path)):
        return open_input(value, kind, required)
    where = value.encoding.get("source") or f"{kind.replace('_', ' ')} dataset"
    found = value.attrs.get(KIND_ATTR)
    check_contents(
        where,
        value.attrs,
        {n: v.dims for n, v in value.variables.items()},
        kind if found else None,
        required,
        f"{kind.replace('_', ' ')} figure",
    )
    return value


def with_outcome(ds: xr.Dataset, outcome: str | None) -> xr.Dataset:
    """``ds`` with attribute ``outcome`` set (a shallow copy: the caller's dataset is unchanged)."""
    if not outcome:
        return ds
    ds = ds.copy()
    ds.attrs["outcome"] = str(outcome)
    return ds


# --- actor landscape ------------------------------------------------------------------------------


def actor_episode(ds: xr.Dataset, episode: str | int | None = None) -> str | int | None:
    """The episode to name in titles: ``episode``, else the file's ``reference_episode_label``."""
    if episode is not None:
        return episode
    label = ds.attrs.get("reference_episode_label")
    return str(label) if label in ("final", "mid") else None


def actor_landscape_title(ds: xr.Dataset, episode: str | int | None = None) -> str:
    """``cart-pole, seed 3: actor loss under the frozen critic, PCA plane, final policy (...)``."""
    projection = str(ds.attrs.get("projection", "?"))
    return (
        f"{system_label(ds)}, {seed_label(ds)}: actor loss under the frozen critic, "
        f"{PROJECTION_LABELS.get(projection, projection)} plane, "
        f"{episode_label(ds, actor_episode(ds, episode))}"
    )


def plot_actor_surface(
    ds: xr.Dataset, episode: str | int | None = None, scale: str = "linear", **kw: Any
) -> Figure:
    """3-D surface of the actor loss L_a(alpha, beta) with its colour bar; the centre (the
    reference episode's end actor weights) in red. kw: :func:`plot_landscape_surface`'s."""
    ds = framework_dataset(ds, "actor_landscape", ACTOR_LANDSCAPE_REQUIRED)
    return plot_landscape_surface(
        ds,
        episode,
        scale=scale,
        zlabel=ACTOR_LOSS_LABEL,
        zsymbol=r"$L_a$",
        title=actor_landscape_title(ds, episode),
        path=True,
        **kw,
    )


def plot_actor_contour(
    ds: xr.Dataset,
    episode: str | int | None = None,
    scale: str = "linear",
    levels: int = 30,
    dot_every: int | None = None,
    **kw: Any,
) -> Figure:
    """Filled contours of L_a(alpha, beta) with the path of the episode-end actor weights, its
    start, end and the centre marked. kw: :func:`plot_landscape_contour`'s."""
    ds = framework_dataset(ds, "actor_landscape", ACTOR_LANDSCAPE_REQUIRED)
    return plot_landscape_contour(
        ds,
        episode,
        scale=scale,
        levels=levels,
        dot_every=dot_every,
        zlabel=ACTOR_LOSS_LABEL,
        title=actor_landscape_title(ds, episode),
        mark_centre=True,
        **kw,
    )


def actor_landscape_figures(
    landscape: xr.Dataset | str | Path,
    surface: str | Path | Sequence[str | Path],
    contour: str | Path | Sequence[str | Path],
    episode: str | int | None = None,
    scale: str = "linear",
    levels: int = 30,
    dpi: int = DPI,
    outcome: str | None = None,
) -> dict[str, list[Path]]:
    """Write the actor landscape's surface and contour figures to ``surface`` and ``contour``
    (each one path or several: ``.png``, ``.pdf``). outcome: stated in the titles."""
    ds = with_outcome(
        framework_dataset(landscape, "actor_landscape", ACTOR_LANDSCAPE_REQUIRED), outcome
    )
    return {
        "surface": save_to(plot_actor_surface(ds, episode, scale, dpi=dpi), as_paths(surface)),
        "contour": save_to(
            plot_actor_contour(ds, episode, scale, levels, dpi=dpi), as_paths(contour)
        ),
    }


# --- trajectory ------------------------------------------------------------------------------------


def trajectory_arrays(traj: xr.Dataset) -> dict[str, np.ndarray]:
    """The trajectory's series as float arrays: per step ``time`` (s), ``td`` (|e|), ``alpha``,
    ``beta``, ``episode``; per episode end ``ep``, ``ep_time`` (s), ``ep_td`` (RMS |e|),
    ``ep_alpha``, ``ep_beta``. Steps are put in time order."""
    order = np.argsort(np.asarray(traj["step_time"].values, float), kind="stable")
    ep_time = np.asarray(traj["episode_time"].values, float)
    episodes = (
        np.asarray(traj["episode"].values, float)
        if "episode" in traj.coords
        else np.arange(1, len(ep_time) + 1, dtype=float)
    )
    return {
        "time": np.asarray(traj["step_time"].values, float)[order],
        "td": np.abs(np.asarray(traj["td_error"].values, float))[order],
        "alpha": np.asarray(traj["alpha"].values, float)[order],
        "beta": np.asarray(traj["beta"].values, float)[order],
        "episode": np.asarray(traj["step_episode"].values, float)[order],
        "ep": episodes,
        "ep_time": ep_time,
        "ep_td": np.asarray(traj["episode_td_rms"].values, float),
        "ep_alpha": np.asarray(traj["episode_alpha"].values, float),
        "ep_beta": np.asarray(traj["episode_beta"].values, float),
    }


def episode_norm(arrays: dict[str, np.ndarray]) -> Any:
    """Colour scale of the episodes, first to last (a matplotlib Normalize)."""
    from matplotlib.colors import Normalize

    ep = arrays["ep"]
    lo, hi = (float(ep.min()), float(ep.max())) if ep.size else (0.0, 1.0)
    return Normalize(lo, hi if hi > lo else lo + 1.0)


def recorded_segments(arrays: dict[str, np.ndarray]) -> list[tuple[float, np.ndarray]]:
    """(episode, step indices) of each recorded episode: the dense per-step segments."""
    ep = arrays["episode"]
    return [(float(e), np.flatnonzero(ep == e)) for e in np.unique(ep[np.isfinite(ep)])]


def positive(values: np.ndarray) -> np.ndarray:
    """``values`` with the entries a log axis cannot show (<= 0, NaN) set to NaN."""
    v = np.asarray(values, dtype=float).copy()
    v[~(v > 0)] = np.nan
    return v


#: Marker styles (scatter keywords) of a path's start, end and centre, in every figure here.
START_STYLE: dict[str, Any] = {"marker": "^", "color": "tab:green", "edgecolors": "k"}
END_STYLE: dict[str, Any] = {"marker": "*", "color": "tab:red", "edgecolors": "k"}
CENTRE_STYLE: dict[str, Any] = {
    "marker": "o", "facecolors": "none", "edgecolors": "tab:orange", "linewidths": 1.8,
}  # fmt: skip


def marker_handle(style: dict[str, Any], label: str, ms: float = 8.0, ls: str = "") -> Line2D:
    """A legend entry drawn like a scatter of ``style`` (one of the ``*_STYLE`` dicts)."""
    face = style.get("facecolors", style.get("color"))
    return Line2D([], [], ls=ls, color=style["edgecolors"] if ls else None, marker=style["marker"],
                  ms=ms, mfc=face, mec=style["edgecolors"], mew=style.get("linewidths", 1.0),
                  label=label)  # fmt: skip


def draw_series_vs_time(
    ax: Any,
    arrays: dict[str, np.ndarray],
    what: str,
    norm: Any,
    cmap: str = EPISODE_CMAP,
    marks: bool = True,
) -> list[Any]:
    """Draw one series against training time: the episode ends (grey line, dots coloured by
    episode) and the recorded episodes' steps (lines in their episode's colour).

    what: ``td`` (|e|: RMS over the episode at its end, per step |e_t|; log axis), ``alpha`` or
    ``beta``. marks: the start (triangle) and end (star) of the run. Returns legend handles.
    """
    from matplotlib import colormaps

    cm = colormaps[cmap]
    ep_y = positive(arrays["ep_td"]) if what == "td" else arrays[f"ep_{what}"]
    step_y = positive(arrays["td"]) if what == "td" else arrays[what]
    for e, idx in recorded_segments(arrays):
        xs, ys = envelope(arrays["time"][idx], step_y[idx])
        ax.plot(xs, ys, color=cm(norm(e)), lw=0.6, alpha=0.75, zorder=2)
    ax.plot(arrays["ep_time"], ep_y, color="0.55", lw=0.8, zorder=3)
    ax.scatter(arrays["ep_time"], ep_y, c=arrays["ep"], cmap=cm, norm=norm, s=9, zorder=4,
               edgecolors="none")  # fmt: skip
    if what == "td":
        ax.set_yscale("log")
    ok = np.flatnonzero(np.isfinite(ep_y) & np.isfinite(arrays["ep_time"]))
    if marks and ok.size:
        for i, style, size in ((ok[0], START_STYLE, 60), (ok[-1], END_STYLE, 110)):
            ax.scatter(arrays["ep_time"][i], ep_y[i], s=size, zorder=6, **style)
    ax.grid(True, alpha=0.3)
    return [
        Line2D([], [], color="0.55", lw=0.8, marker="o", ms=3, mfc="0.3", mec="none",
               label="episode ends (|e|: RMS over the episode)"),
        Line2D([], [], color=cm(0.5), lw=0.8, label="steps of recorded episodes (|e_t|)"),
    ]  # fmt: skip


def start_end_handles(arrays: dict[str, np.ndarray], reference: int | None = None) -> list[Any]:
    """Legend entries of the run's start and end markers (and the centre, when known)."""
    ep = arrays["ep"]
    first, last = (int(ep[0]), int(ep[-1])) if ep.size else (0, 0)
    handles = [
        marker_handle(START_STYLE, f"start (episode {first})"),
        marker_handle(END_STYLE, f"end (episode {last})", ms=11),
    ]
    if reference is not None:
        label = f"centre (episode {reference} end weights)"
        handles.append(marker_handle(CENTRE_STYLE, label, ls=":"))
    return handles


def reference_of(ds: xr.Dataset) -> int | None:
    """The ``reference_episode`` attribute as an int, or None."""
    ref = ds.attrs.get("reference_episode")
    return int(ref) if ref is not None and str(ref).lstrip("-").isdigit() else None


def power_of_ten_label(v: float) -> str:
    """The number 10**v as mathtext: ``10^k`` at integer v, ``m x 10^k`` between them."""
    k = int(np.floor(v + 1e-9))
    mantissa = 10.0 ** (v - k)
    if abs(mantissa - 1.0) < 1e-6:
        return f"$10^{{{k}}}$"
    return f"${mantissa:.2g}\\times10^{{{k}}}$"


def log10_ticks(axis: Any) -> None:
    """Ticks on an axis of log10 values, labelled with the numbers themselves: integer ones
    where the range holds two, otherwise between them (so no two ticks read the same)."""
    from matplotlib.ticker import FuncFormatter, MaxNLocator

    axis.set_major_locator(MaxNLocator(integer=True, nbins=5))
    axis.set_major_formatter(FuncFormatter(lambda v, _: power_of_ten_label(v)))


def draw_trajectory_3d(ax: Any, arrays: dict[str, np.ndarray], norm: Any, cmap: str,
                       reference: int | None, alpha_label: str) -> None:  # fmt: skip
    """The 3-D curve: x time (s), y log10 |e|, z alpha; episode ends (dots, coloured by episode,
    joined by a grey line) and each recorded episode's steps (a line in its colour)."""
    from matplotlib import colormaps

    cm = colormaps[cmap]
    k = power_of_ten(np.concatenate([arrays["time"], arrays["ep_time"]]), -2, 4)
    with np.errstate(divide="ignore", invalid="ignore"):
        step_y, ep_y = np.log10(positive(arrays["td"])), np.log10(positive(arrays["ep_td"]))
    for e, idx in recorded_segments(arrays):
        idx = idx[:: max(1, len(idx) // MAX_3D_POINTS)]
        ax.plot(arrays["time"][idx] / 10.0**k, step_y[idx], arrays["alpha"][idx],
                color=cm(norm(e)), lw=0.6, alpha=0.8)  # fmt: skip
    t, z = arrays["ep_time"] / 10.0**k, arrays["ep_alpha"]
    ax.plot(t, ep_y, z, color="0.55", lw=0.8)
    ax.scatter(t, ep_y, z, c=arrays["ep"], cmap=cm, norm=norm, s=10, depthshade=False)
    ok = np.flatnonzero(np.isfinite(t) & np.isfinite(ep_y) & np.isfinite(z))
    marks = [(ok[0], START_STYLE, 70), (ok[-1], END_STYLE, 140)] if ok.size else []
    hit = np.flatnonzero((arrays["ep"] == reference) & np.isfinite(ep_y))
    if reference is not None and hit.size:
        marks.append((hit[0], CENTRE_STYLE, 110))
    for i, style, size in marks:
        ax.scatter([t[i]], [ep_y[i]], [z[i]], s=size, depthshade=False, **style)
    ax.set_xlabel(with_factor(TIME_LABEL, k), labelpad=6)
    ax.set_ylabel("|e| (log scale)", labelpad=6)
    ax.set_zlabel(alpha_label, labelpad=6)
    log10_ticks(ax.yaxis)
    for axis in (ax.xaxis, ax.zaxis):
        no_offset(axis)
    ax.tick_params(labelsize="x-small", pad=1)
    ax.view_init(elev=22, azim=-58)
    ax.set_box_aspect(None, zoom=0.88)


def plot_trajectory(
    traj: xr.Dataset,
    landscape: xr.Dataset | None = None,
    cmap: str = EPISODE_CMAP,
    figsize: tuple[float, float] = TRAJECTORY_FIGSIZE,
    dpi: int = DPI,
) -> Figure:
    """The time-Bellman-weights trajectory: a 3-D curve (training time [s], |TD error| on a log
    axis, the actor weights' alpha) beside three panels sharing the time axis (|e|, alpha, beta
    against time). Colour = episode. Episode ends cover the whole run, the recorded episodes
    add their steps. landscape: the actor landscape of the plane (its explained variance names
    the axes; default: the trajectory's own attributes).
    """
    from matplotlib.cm import ScalarMappable

    traj = framework_dataset(traj, "trajectory", TRAJECTORY_REQUIRED)
    arrays = trajectory_arrays(traj)
    norm = episode_norm(arrays)
    reference = reference_of(traj)
    alpha_label, beta_label = axis_labels(landscape if landscape is not None else traj)
    fig = new_figure(figsize, dpi)
    grid = fig.add_gridspec(3, 2, width_ratios=[1.25, 1.0])
    ax3 = fig.add_subplot(grid[:, 0], projection="3d")
    short = axis_labels(landscape if landscape is not None else traj, short=True)
    draw_trajectory_3d(ax3, arrays, norm, cmap, reference, short[0])
    fig.colorbar(ScalarMappable(norm, cmap), ax=ax3, shrink=0.6, pad=0.02, label="episode")
    panels = [fig.add_subplot(grid[0, 1])]
    panels += [fig.add_subplot(grid[i, 1], sharex=panels[0]) for i in (1, 2)]
    handles = draw_series_vs_time(panels[0], arrays, "td", norm, cmap)
    panels[0].set_ylabel(TD_LABEL)
    for ax, what, label in ((panels[1], "alpha", alpha_label), (panels[2], "beta", beta_label)):
        draw_series_vs_time(ax, arrays, what, norm, cmap)
        ax.set_ylabel(label)
        no_offset(ax.yaxis)
        if reference is not None:
            ax.axhline(0.0, color="tab:orange", ls=":", lw=1.2, zorder=1)
    for ax in panels[:-1]:
        ax.tick_params(labelbottom=False)
    panels[-1].set_xlabel(TIME_LABEL)
    no_offset(panels[-1].xaxis)
    fig.legend(
        handles=handles + start_end_handles(arrays, reference),
        loc="outside lower center",
        ncols=5,
        fontsize="small",
        frameon=False,
    )
    projection = str(traj.attrs.get("projection", ""))
    plane = PROJECTION_LABELS.get(projection, projection or "actor")
    centre = f" of episode {reference}" if reference is not None else ""
    fig.suptitle(
        run_title(traj, f"TD error and actor weights over training ({plane} plane{centre})"),
        fontsize="medium",
    )
    return fit_texts(fig)


def trajectory_figure(
    trajectory: xr.Dataset | str | Path,
    paths: str | Path | Sequence[str | Path],
    landscape: xr.Dataset | str | Path | None = None,
    dpi: int = DPI,
    outcome: str | None = None,
) -> list[Path]:
    """Write :func:`plot_trajectory` to ``paths`` (``.png``, ``.pdf``); outcome: in the title."""
    traj = with_outcome(framework_dataset(trajectory, "trajectory", TRAJECTORY_REQUIRED), outcome)
    land = (
        framework_dataset(landscape, "actor_landscape", ACTOR_LANDSCAPE_REQUIRED)
        if landscape is not None
        else None
    )
    return save_to(plot_trajectory(traj, land, dpi=dpi), as_paths(paths))
