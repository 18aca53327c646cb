"""A training run over time: steps per trial, critic loss and dJ/du, and every figure of a run.

Inputs follow ``docs/architecture.md``: a run file with ``episode_length(episode)``,
``episode_failed(episode)``, ``critic_loss(step)``, ``dJ_du(step, action_dim)``,
``step_episode(step)``, the ``record_*`` steps of the recorded episodes (drawn by
:mod:`critic_landscape.figures.episode`) and attrs ``system``, ``model``, ``seed``,
``config`` (JSON settings), ``final_episode``.

Paper figures: Fig. 3c (cart-pole steps per trial), Figs. 4 and 7 (critic loss and dJ/du over
training); :func:`run_figures` also draws the final episode's states and control (Figs. 3a-b, 6).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from critic_landscape import CriticLandscapeError
from critic_landscape.figures.episode import (
    plot_final_actions,
    plot_final_states,
    run_settings,
)
from critic_landscape.figures.labels import power_of_ten, run_title, with_factor
from critic_landscape.figures.style import (
    DPI,
    FIGSIZE,
    as_paths,
    fit_texts,
    new_figure,
    no_offset,
    open_input,
    save_to,
)

MAX_LINE_POINTS: int = 4000  # longer series are drawn as a min/max envelope (same picture)


def envelope(
    x: np.ndarray, y: np.ndarray, max_points: int = MAX_LINE_POINTS
) -> tuple[np.ndarray, np.ndarray]:
    """Downsample a long series (n,) to a min/max envelope of at most ``max_points`` points.

    Each of ``max_points // 2`` consecutive bins contributes its minimum and its maximum, in
    the order they occur, so spikes survive and a line plot looks the same as the full series.
    NaN values are ignored (a bin of only NaN gives NaN).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n = len(y)
    if n <= max_points:
        return x, y
    bins = max(1, max_points // 2)
    edges = np.linspace(0, n, bins + 1).astype(int)
    starts = edges[:-1][np.diff(edges) > 0]
    counts = np.diff(np.append(starts, n))
    # per bin, the first index of its minimum and of its maximum, NaN ignored (a Python loop
    # over the bins was most of a trajectory figure's time)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lo = np.fmin.reduceat(y, starts)
        hi = np.fmax.reduceat(y, starts)
    idx = np.arange(n)
    i = np.minimum.reduceat(np.where(y == np.repeat(lo, counts), idx, n), starts)
    j = np.minimum.reduceat(np.where(y == np.repeat(hi, counts), idx, n), starts)
    empty = np.add.reduceat(np.isfinite(y), starts) == 0  # no finite value: one NaN point
    first, second = np.minimum(i, j), np.maximum(i, j)
    keep_second = (second != first) & ~empty
    first_x = np.where(empty, x[starts], x[np.minimum(first, n - 1)])
    first_y = np.where(empty, np.nan, y[np.minimum(first, n - 1)])
    order = np.concatenate([np.arange(len(starts)), np.flatnonzero(keep_second)])
    xs = np.concatenate([first_x, x[second[keep_second]]])
    ys = np.concatenate([first_y, y[second[keep_second]]])
    # each bin's points in time order: the first point, then its second if it has one
    rank = np.concatenate([np.zeros(len(starts)), np.ones(int(keep_second.sum()))])
    sort = np.lexsort((rank, order))
    return xs[sort], ys[sort]


def _choose_scale(values: np.ndarray, scale: str) -> str:
    if scale in ("linear", "log", "symlog"):
        return scale
    if scale != "auto":
        raise CriticLandscapeError(f"scale must be linear, log, symlog or auto, got {scale!r}")
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    pos = v[v > 0]
    if len(pos) < len(v) or len(pos) == 0:
        return "linear"
    lo, hi = np.percentile(pos, [5, 100])
    return "log" if hi > 1e3 * lo else "linear"


def plot_episode_lengths(
    run: xr.Dataset, figsize: tuple[float, float] = FIGSIZE, dpi: int = DPI
) -> Figure:
    """Steps survived per trial (episode) against the trial number. Paper Fig. 3c.

    Failed episodes are drawn as red crosses, episodes that ran to max_steps as green dots;
    the right axis gives the same in seconds (steps x dt).
    """
    settings = run_settings(run)
    ep = np.asarray(run["episode"].values)
    length = np.asarray(run["episode_length"].values, dtype=float)
    failed = (
        np.asarray(run["episode_failed"].values, dtype=bool)
        if "episode_failed" in run
        else np.zeros(len(ep), bool)
    )
    fig = new_figure(figsize, dpi)
    ax = fig.subplots()
    ax.plot(ep, length, color="0.6", lw=0.8, zorder=1)
    if failed.any():
        ax.scatter(
            ep[failed], length[failed], marker="x", color="C3", s=18, label="ended by failure"
        )
    if (~failed).any():
        ax.scatter(ep[~failed], length[~failed], marker="o", color="C2", s=14, label="no failure")
    max_steps = settings.get("max_steps")
    if max_steps and length.max(initial=0) >= 0.25 * max_steps:
        ax.axhline(max_steps, color="0.4", ls="--", lw=0.8, label=f"max_steps = {max_steps}")
    elif max_steps:
        # a limit far above every trial would squash them onto the axis: name it instead
        ax.plot([], [], color="0.4", ls="--", lw=0.8, label=f"max_steps = {max_steps} (off scale)")
    ax.set_xlabel("trial (episode)")
    ax.set_ylabel("steps in trial")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    dt = settings.get("dt")
    if dt:
        sec = ax.secondary_yaxis(
            "right", functions=(lambda s, dt=dt: s * dt, lambda s, dt=dt: s / dt)
        )
        sec.set_ylabel("duration [s]")
    ax.set_title(run_title(run, f"steps per trial ({len(ep)} trials)"))
    return fit_texts(fig)


def _step_axis(run: xr.Dataset, n: int) -> np.ndarray:
    return np.arange(1, n + 1, dtype=float)


def _mark_episodes(ax: Any, run: xr.Dataset) -> None:
    # A top axis naming the episode in progress at evenly spaced training steps.
    if "step_episode" not in run:
        return
    step_ep = np.asarray(run["step_episode"].values)
    if len(step_ep) == 0:
        return
    ticks = np.unique(np.linspace(1, len(step_ep), 6).round().astype(int))
    sec = ax.secondary_xaxis("top")
    sec.set_xticks(ticks, [str(int(step_ep[t - 1])) for t in ticks])
    sec.set_xlabel("episode", fontsize="small")
    sec.tick_params(labelsize="small")


def plot_critic_loss(
    run: xr.Dataset, scale: str = "linear", figsize: tuple[float, float] = FIGSIZE, dpi: int = DPI
) -> Figure:
    """Critic loss E_c over training steps. Paper Figs. 4a, 7a.

    scale: linear (the paper's), log, symlog or auto (log when the series spans more than three
    decades). Series longer than ``MAX_LINE_POINTS`` are drawn as their min/max envelope.
    """
    y = np.asarray(run["critic_loss"].values, dtype=float)
    x = _step_axis(run, len(y))
    fig = new_figure(figsize, dpi)
    ax = fig.subplots()
    chosen = _choose_scale(y, scale)
    k = power_of_ten(y) if chosen == "linear" else 0
    xs, ys = envelope(x, y / 10.0**k)
    ax.plot(xs, ys, lw=0.6, color="C0")
    ax.set_yscale(chosen)
    no_offset(ax.yaxis)
    ax.set_xlabel("training step")
    label = r"critic loss $E_c = \frac{1}{2} e_c^2$"
    ax.set_ylabel(with_factor(label, k) + (" (log scale)" if chosen == "log" else ""))
    ax.grid(True, alpha=0.3)
    _mark_episodes(ax, run)
    ax.set_title(run_title(run, "critic loss"))
    return fit_texts(fig)


def plot_dJ_du(run: xr.Dataset, figsize: tuple[float, float] = FIGSIZE, dpi: int = DPI) -> Figure:
    """dJ/du, the actor's training signal, over training steps per action dimension. Paper Figs. 4b, 7b."""
    g = np.asarray(run["dJ_du"].values, dtype=float)
    g = g.reshape(len(g), -1)
    x = _step_axis(run, len(g))
    fig = new_figure(figsize, dpi)
    ax = fig.subplots()
    p = power_of_ten(g)
    for k in range(g.shape[1]):
        xs, ys = envelope(x, g[:, k] / 10.0**p)
        label = (
            r"$\partial J/\partial u$" if g.shape[1] == 1 else rf"$\partial J/\partial u_{k + 1}$"
        )
        ax.plot(xs, ys, lw=0.6, color=f"C{k}", label=label, alpha=0.9 if g.shape[1] == 1 else 0.7)
    no_offset(ax.yaxis)
    ax.set_xlabel("training step")
    ax.set_ylabel(with_factor(r"actor gradient $\partial J/\partial u$", p))
    ax.grid(True, alpha=0.3)
    if g.shape[1] > 1:
        ax.legend(loc="upper right", fontsize="small", ncol=g.shape[1])
    _mark_episodes(ax, run)
    ax.set_title(run_title(run, r"$\partial J(t)/\partial u(t)$"))
    return fit_texts(fig)


RUN_FIGURES: tuple[str, ...] = (
    "final_states",
    "final_actions",
    "episode_lengths",
    "critic_loss",
    "dJ_du",
)


def run_figures(
    run_path: str | Path,
    outputs: Mapping[str, str | Path | Sequence[str | Path]],
    loss_scale: str = "linear",
    dpi: int = DPI,
    outcome: str | None = None,
) -> dict[str, list[Path]]:
    """Draw a run's figures; ``outputs`` maps a name of ``RUN_FIGURES`` to its file path(s).

    final_states, final_actions: the last executed episode (paper Figs. 3a-b, 6);
    episode_lengths: steps per trial (Fig. 3c); critic_loss, dJ_du: over training (Figs. 4, 7).
    outcome: the run's outcome (``converged``, ``failed``), stated in the titles.
    """
    unknown = sorted(set(outputs) - set(RUN_FIGURES))
    if unknown:
        raise CriticLandscapeError(
            f"unknown run figure(s) {unknown} (known: {', '.join(RUN_FIGURES)})"
        )
    run = open_input(run_path, "run", ["episode", "episode_length", "critic_loss", "dJ_du"])
    if outcome:
        run.attrs["outcome"] = str(outcome)
    makers = {
        "final_states": lambda: plot_final_states(run, dpi=dpi),
        "final_actions": lambda: plot_final_actions(run, dpi=dpi),
        "episode_lengths": lambda: plot_episode_lengths(run, dpi=dpi),
        "critic_loss": lambda: plot_critic_loss(run, scale=loss_scale, dpi=dpi),
        "dJ_du": lambda: plot_dJ_du(run, dpi=dpi),
    }
    return {name: save_to(makers[name](), as_paths(paths)) for name, paths in outputs.items()}
