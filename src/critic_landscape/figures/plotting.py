"""Every figure of the paper, from run, PD and landscape files (matplotlib, Agg).

Figures are built with the object-oriented API (:class:`matplotlib.figure.Figure`, rendered by
the Agg canvas), never through ``pyplot``, so that no GUI backend or global figure state is
involved and many figures can be made in one process without leaking memory. Every figure has a
fixed size in pixels (``FIGSIZE`` x ``DPI`` unless given), saved without ``bbox_inches="tight"``
so that the pixel size of a PNG is known in advance; ``constrained_layout`` keeps labels inside,
and :func:`fit_texts` wraps a title or label that would still be wider than the canvas.

Inputs follow ``docs/architecture.md``:

- run file: ``record_*`` (record, ...) of the recorded episodes, ``episode_length(episode)``,
  ``episode_failed(episode)``, ``critic_loss(step)``, ``dJ_du(step, action_dim)``, attrs
  ``system``, ``model``, ``seed``, ``config`` (JSON settings), ``final_episode``;
- PD file: ``state(time, state_dim)``, ``action(time, action_dim)`` (torque, N m), time in s;
- landscape file: ``loss(alpha, beta)``, ``path_alpha/path_beta/path_loss_on_plane(episode)``,
  attrs ``projection``, ``reference_episode``, ``explained_variance_ratio``, ``system``, ``seed``.

Paper figures: Fig. 3 (cart-pole final-trial states, actions, steps per trial), Figs. 4 and 7
(critic loss and dJ/du over training), Fig. 5 (spacecraft PD), Fig. 6 (spacecraft ADHDP),
Figs. 8-13 (3-D surface and 2-D contour with the optimization path).
"""

from __future__ import annotations

import json
import math
import re
import warnings
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from critic_landscape import CriticLandscapeError
from critic_landscape.io import atomic_path

FIGSIZE: tuple[float, float] = (6.4, 4.8)  # inches
TALL_FIGSIZE: tuple[float, float] = (6.4, 7.2)  # inches, stacked state panels
DPI: int = 150  # PNG pixels per inch: 6.4 x 4.8 in -> 960 x 720 px
FORMATS: tuple[str, ...] = ("png", "pdf")
MAX_LINE_POINTS: int = 4000  # longer series are drawn as a min/max envelope (same picture)

STATE_LABELS: dict[str, list[tuple[str, str]]] = {
    "cartpole": [
        ("pole angle θ", "rad"),
        ("pole angular rate θ̇", "rad/s"),
        ("cart position x", "m"),
        ("cart velocity ẋ", "m/s"),
    ],
    "spacecraft": [
        ("θ1", "rad"),
        ("θ2", "rad"),
        ("θ3", "rad"),
        ("ω1", "rad/s"),
        ("ω2", "rad/s"),
        ("ω3", "rad/s"),
    ],
}
PROJECTION_LABELS: dict[str, str] = {
    "pca": "PCA",
    "random": "random",
    "filter": "filter-normalized",
    "hessian": "Hessian eigenvector",
}
SYSTEM_LABELS: dict[str, str] = {"cartpole": "cart-pole", "spacecraft": "spacecraft attitude"}


# --- small helpers ------------------------------------------------------------------------------


def new_figure(figsize: tuple[float, float] = FIGSIZE, dpi: int = DPI) -> Figure:
    """A blank Agg figure of ``figsize`` inches at ``dpi`` with constrained layout."""
    return Figure(figsize=figsize, dpi=dpi, layout="constrained")


# a word is a run of non-blank characters; $...$ math stays whole even when it holds blanks
_WORD = re.compile(r"(?:\$[^$]*\$|[^\s$])+")


def wrap_text(text: str, width: int) -> str:
    """``text`` with its lines broken at blanks into lines of at most ``width`` characters.

    Existing line breaks are kept; mathtext (``$...$``) and words longer than ``width`` are
    never split.
    """
    out = []
    for para in text.split("\n"):
        line = ""
        for word in _WORD.findall(para):
            if line and len(line) + 1 + len(word) > width:
                out.append(line)
                line = word
            else:
                line = f"{line} {word}" if line else word
        out.append(line)
    return "\n".join(out)


def _layout_texts(fig: Figure) -> list[Any]:
    # Titles and axis labels are the texts whose length the data decides (system names,
    # episode outcomes); tick labels and legends are sized by matplotlib itself.
    texts = [getattr(fig, "_suptitle", None), *fig.texts]
    for ax in fig.axes:
        for child in (ax, *ax.child_axes):
            texts += [child.title, child.xaxis.label, child.yaxis.label]
            if hasattr(child, "zaxis"):
                texts.append(child.zaxis.label)
    return [t for t in texts if t is not None and t.get_visible() and t.get_text()]


def _lines(text: str) -> int:
    return text.count("\n") + 1


def balanced_wrap(text: str, lines: int) -> str:
    """``text`` wrapped into at most ``lines`` lines of about equal length (see :func:`wrap_text`).

    Returns the narrowest wrapping with that many lines, or the fewest lines possible when
    its words cannot be spread over ``lines``.
    """
    longest = max(len(line) for line in text.split("\n"))
    for width in range(1, longest + 1):
        wrapped = wrap_text(text, width)
        if _lines(wrapped) <= lines:
            return wrapped
    return text


def fit_texts(fig: Figure, rounds: int = 6, margin: float = 4.0) -> Figure:
    """Wrap the titles and axis labels of ``fig`` that would leave the canvas; return ``fig``.

    A constrained layout makes room for a long title by shrinking the axes, but cannot make
    the title narrower than itself: one wider than the figure is cut at both ends. Each round
    lays the figure out, measures every title and label against the room it has (a centred
    text: twice the distance from its centre to the nearer canvas edge, less ``margin``
    pixels) and spreads each one that overflows over one more line than it has; wrapped texts
    get taller, so the layout is run again, until nothing overflows.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    originals: dict[Any, str] = {}
    for _ in range(rounds):
        fig.draw_without_rendering()
        renderer = canvas.get_renderer()
        changed = False
        for text in _layout_texts(fig):
            ext = text.get_window_extent(renderer)
            vertical = abs(text.get_rotation() % 180 - 90) < 1
            lo, hi, size = (ext.y0, ext.y1, ext.height) if vertical else (ext.x0, ext.x1, ext.width)
            end = fig.bbox.height if vertical else fig.bbox.width
            centre = 0.5 * (lo + hi)
            if size <= 2.0 * min(centre, end - centre) - 2.0 * margin:
                continue
            # always re-wrap the text as it was given, so the lines stay balanced
            original = originals.setdefault(text, text.get_text())
            wrapped = balanced_wrap(original, _lines(text.get_text()) + 1)
            if wrapped != text.get_text():
                text.set_text(wrapped)
                changed = True
        if not changed:
            break
    return fig


def save_figure(
    fig: Figure, stem: str | Path, formats: Iterable[str] = FORMATS, dpi: int | None = None
) -> list[Path]:
    """Save ``fig`` as ``stem.png``, ``stem.pdf`` (any of ``formats``); return the paths.

    A suffix on ``stem`` that is one of ``formats`` is dropped first, so ``save_figure(fig,
    "a.png")`` writes ``a.png`` and ``a.pdf``. The PNG keeps the figure's pixel size.
    """
    stem = Path(stem)
    if stem.suffix.lstrip(".") in set(formats) | set(FORMATS):
        stem = stem.with_suffix("")
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        path = stem.with_name(f"{stem.name}.{fmt}")
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=fmt, dpi=dpi or fig.dpi)
        paths.append(path)
    return paths


def save_to(fig: Figure, paths: Sequence[str | Path], dpi: int | None = None) -> list[Path]:
    """Save ``fig`` to each of ``paths``, the format taken from each suffix (png, pdf, svg)."""
    out = []
    for path in paths:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fmt = path.suffix.lstrip(".").lower()
        if not fmt:
            raise CriticLandscapeError(f"figure path {path} has no suffix naming its format")
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=fmt, dpi=dpi or fig.dpi)
        out.append(path)
    return out


def _attr_json(ds: xr.Dataset, name: str, default: Any = None) -> Any:
    value = ds.attrs.get(name, default)
    if isinstance(value, str):
        if value in ("", "none", "None"):
            return default
        try:
            return json.loads(value)
        except json.JSONDecodeError:
            return value
    return value


def run_settings(run: xr.Dataset) -> dict[str, Any]:
    """The training settings stored in a run's ``config`` attribute ({} when absent)."""
    settings = _attr_json(run, "config", {})
    return settings if isinstance(settings, dict) else {}


def model_of(ds: xr.Dataset) -> str:
    """``cartpole`` or ``spacecraft``: from the ``model`` attribute, else the settings."""
    model = ds.attrs.get("model") or run_settings(ds).get("model")
    if model not in STATE_LABELS:
        raise CriticLandscapeError(
            f"cannot tell the model (cartpole/spacecraft) of this file: {model!r}"
        )
    return str(model)


def system_label(ds: xr.Dataset) -> str:
    """Readable system name: the config's name, with the model's long name when they agree."""
    system = str(ds.attrs.get("system", ds.attrs.get("model", "system")))
    return SYSTEM_LABELS.get(system, system)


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
    xs, ys = [], []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            seg = y[a:b]
            if not np.isfinite(seg).any():
                xs.append(x[a])
                ys.append(np.nan)
                continue
            i, j = int(np.nanargmin(seg)), int(np.nanargmax(seg))
            for k in sorted({i, j}):
                xs.append(x[a + k])
                ys.append(seg[k])
    return np.asarray(xs), np.asarray(ys)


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


# --- trajectories -------------------------------------------------------------------------------


def episode_trajectory(run: xr.Dataset, episode: int | str | None = None) -> xr.Dataset:
    """One recorded episode of a run as ``state(time, state_dim)``, ``action(time, action_dim)``.

    episode: a recorded episode number, ``"final"``/None (the run's last episode) or ``"mid"``.
    state holds x(t) at t = 0 .. n steps (the last one the state after the final step, e.g.
    the failure state); action is the *applied* control, NaN at the last time: cart-pole the
    bang-bang force +-force [N] from the actor output u(t) (>= 0 pushes right), spacecraft the
    torque torque_scale * u(t) [N m]. ``actor_output(time, action_dim)`` keeps u(t). time in s.
    """
    model = model_of(run)
    settings = run_settings(run)
    if episode is None or episode == "final":
        ep = int(run.attrs.get("final_episode", run["episode"].values[-1]))
    elif episode == "mid":
        ep = int(run.attrs["mid_episode"])
    else:
        ep = int(episode)
    if "record_episode" not in run:
        raise CriticLandscapeError("run has no recorded steps (record_* variables)")
    sel = np.flatnonzero(run["record_episode"].values == ep)
    if len(sel) == 0:
        recorded = sorted(set(int(e) for e in run["record_episode"].values))
        raise CriticLandscapeError(
            f"episode {ep} is not recorded in this run (recorded: {recorded})"
        )
    rec = run.isel(record=sel)
    order = np.argsort(rec["record_t"].values, kind="stable")
    rec = rec.isel(record=order)
    dt = float(settings.get("dt", 0.02 if model == "cartpole" else 0.01))
    n = len(order)
    state = np.concatenate(
        [rec["record_state"].values, rec["record_next_state"].values[-1:]], axis=0
    )
    u = np.asarray(rec["record_action"].values, dtype=float).reshape(n, -1)
    if model == "cartpole":
        applied = np.where(u >= 0.0, 1.0, -1.0) * float(settings.get("force", 10.0))
        units = "N"
    else:
        applied = u * float(settings.get("torque_scale", 1.0))
        units = "N m"
    pad = np.full((1, u.shape[1]), np.nan)
    t0 = float(rec["record_t"].values[0])
    time = (t0 + np.arange(n + 1)) * dt
    return xr.Dataset(
        {
            "state": (("time", "state_dim"), state),
            "action": (("time", "action_dim"), np.concatenate([applied, pad]), {"units": units}),
            "actor_output": (("time", "action_dim"), np.concatenate([u, pad])),
        },
        coords={"time": ("time", time, {"units": "s"})},
        attrs={"episode": ep, "model": model, "failed": int(rec["record_failed"].values[-1])},
    )


def plot_states(
    traj: xr.Dataset,
    model: str,
    title: str = "",
    settings: Mapping[str, Any] | None = None,
    figsize: tuple[float, float] = TALL_FIGSIZE,
    dpi: int = DPI,
) -> Figure:
    """States over time: cart-pole 4 stacked panels (theta rad, theta_dot rad/s, x m, x_dot m/s);
    spacecraft 2 panels (attitude theta1..3 rad, rates omega1..3 rad/s). Paper Figs. 3a, 5, 6.

    traj: ``state(time, state_dim)``, time in s. settings (optional) draws the failure limits
    (cart-pole +-theta_limit_deg and +-x_limit; spacecraft +-theta_limit and +-omega_limit).
    """
    state = np.asarray(traj["state"].values, dtype=float)
    t = np.asarray(traj["time"].values, dtype=float)
    settings = dict(settings or {})
    fig = new_figure(figsize, dpi)
    if model == "cartpole":
        axes = fig.subplots(4, 1, sharex=True)
        limits = [
            math.radians(settings["theta_limit_deg"]) if "theta_limit_deg" in settings else None,
            None,
            settings.get("x_limit"),
            None,
        ]
        for i, ax in enumerate(axes):
            name, unit = STATE_LABELS["cartpole"][i]
            ax.plot(t, state[:, i], color=f"C{i}", lw=1.0)
            ax.set_ylabel(f"{name}\n[{unit}]")
            if limits[i] is not None:
                for sign in (-1, 1):
                    ax.axhline(sign * limits[i], color="0.5", ls="--", lw=0.8)
            ax.grid(True, alpha=0.3)
        if any(v is not None for v in limits):
            axes[0].legend(
                [Line2D([], [], color="0.5", ls="--", lw=0.8)],
                ["failure limit"],
                loc="upper right",
                fontsize="small",
            )
    elif model == "spacecraft":
        axes = fig.subplots(2, 1, sharex=True)
        groups = [
            (slice(0, 3), "attitude angle [rad]", "θ", "theta_limit"),
            (slice(3, 6), "angular rate [rad/s]", "ω", "omega_limit"),
        ]
        for ax, (cols, ylabel, sym, limit_key) in zip(axes, groups, strict=True):
            for k, col in enumerate(range(cols.start, cols.stop)):
                ax.plot(t, state[:, col], color=f"C{k}", lw=1.0, label=f"{sym}{k + 1}")
            ax.set_ylabel(ylabel)
            ax.legend(loc="upper right", fontsize="small", ncol=3)
            ax.grid(True, alpha=0.3)
            lim = settings.get(limit_key)
            if lim is not None and np.nanmax(np.abs(state[:, cols])) > 0.5 * lim:
                for sign in (-1, 1):
                    ax.axhline(sign * lim, color="0.5", ls="--", lw=0.8)
    else:
        raise CriticLandscapeError(f"unknown model {model!r}")
    axes[-1].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    return fit_texts(fig)


def plot_actions(
    traj: xr.Dataset,
    model: str,
    title: str = "",
    figsize: tuple[float, float] = FIGSIZE,
    dpi: int = DPI,
) -> Figure:
    """Applied control over time. Paper Figs. 3b, 5c, 6c.

    cart-pole: the bang-bang force [N] (step plot) above the actor output u(t) that chose it
    (if ``actor_output`` is present); spacecraft: the torques M1..3 [N m].
    """
    t = np.asarray(traj["time"].values, dtype=float)
    action = np.asarray(traj["action"].values, dtype=float).reshape(len(t), -1)
    fig = new_figure(figsize, dpi)
    if model == "cartpole":
        has_u = "actor_output" in traj
        axes = fig.subplots(2 if has_u else 1, 1, sharex=True, squeeze=False)[:, 0]
        axes[0].step(t, action[:, 0], where="post", lw=0.8, color="C0")
        axes[0].set_ylabel("force f [N]")
        axes[0].grid(True, alpha=0.3)
        if has_u:
            u = np.asarray(traj["actor_output"].values, dtype=float).reshape(len(t), -1)
            axes[1].plot(t, u[:, 0], lw=0.8, color="C1")
            axes[1].axhline(0.0, color="0.5", lw=0.6)
            axes[1].set_ylabel("actor output u\n(f = +F if u ≥ 0)")
            axes[1].grid(True, alpha=0.3)
    elif model == "spacecraft":
        axes = [fig.subplots(1, 1)]
        for k in range(action.shape[1]):
            axes[0].plot(t, action[:, k], lw=1.0, color=f"C{k}", label=f"M{k + 1}")
        axes[0].set_ylabel("control torque [N m]")
        axes[0].legend(loc="upper right", fontsize="small", ncol=3)
        axes[0].grid(True, alpha=0.3)
    else:
        raise CriticLandscapeError(f"unknown model {model!r}")
    axes[-1].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    return fit_texts(fig)


def seed_label(ds: xr.Dataset) -> str:
    """``seed 3`` or, with an ``outcome`` attribute, ``seed 3 (converged)``."""
    outcome = ds.attrs.get("outcome")
    seed = f"seed {ds.attrs.get('seed', '?')}"
    return f"{seed} ({outcome})" if outcome else seed


def _run_title(run: xr.Dataset, what: str) -> str:
    return f"{system_label(run)} ADHDP, {seed_label(run)}: {what}"


def plot_final_states(run: xr.Dataset, episode: int | str | None = None, **kw: Any) -> Figure:
    """:func:`plot_states` of a run's final (or given) recorded episode."""
    traj = episode_trajectory(run, episode)
    what = f"states, episode {traj.attrs['episode']} ({episode_end(run, traj)})"
    return plot_states(traj, model_of(run), _run_title(run, what), run_settings(run), **kw)


def episode_end(run: xr.Dataset, traj: xr.Dataset) -> str:
    """How a recorded episode ended: failure, the run's divergence, max_steps, or early."""
    n_steps = traj.sizes["time"] - 1
    final = int(run.attrs.get("final_episode", run["episode"].values[-1]))
    if traj.attrs["failed"]:
        return f"failed after {n_steps} steps"
    if traj.attrs["episode"] == final and int(run.attrs.get("diverged", 0)):
        return f"training diverged after {n_steps} steps"
    max_steps = run_settings(run).get("max_steps")
    if max_steps and n_steps >= max_steps:
        return f"all {n_steps} steps, no failure"
    return f"{n_steps} steps, no failure"


def plot_final_actions(run: xr.Dataset, episode: int | str | None = None, **kw: Any) -> Figure:
    """:func:`plot_actions` of a run's final (or given) recorded episode."""
    traj = episode_trajectory(run, episode)
    what = (
        f"{'force' if model_of(run) == 'cartpole' else 'torque'}, episode {traj.attrs['episode']}"
    )
    return plot_actions(traj, model_of(run), _run_title(run, what), **kw)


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
    ax.set_title(_run_title(run, f"steps per trial ({len(ep)} trials)"))
    return fit_texts(fig)


def _step_axis(run: xr.Dataset, n: int) -> np.ndarray:
    return np.arange(1, n + 1, dtype=float)


def _mark_episodes(ax, run: xr.Dataset) -> None:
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
    _no_offset(ax.yaxis)
    ax.set_xlabel("training step")
    label = r"critic loss $E_c = \frac{1}{2} e_c^2$"
    ax.set_ylabel(_with_factor(label, k) + (" (log scale)" if chosen == "log" else ""))
    ax.grid(True, alpha=0.3)
    _mark_episodes(ax, run)
    ax.set_title(_run_title(run, "critic loss"))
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
    _no_offset(ax.yaxis)
    ax.set_xlabel("training step")
    ax.set_ylabel(_with_factor(r"actor gradient $\partial J/\partial u$", p))
    ax.grid(True, alpha=0.3)
    if g.shape[1] > 1:
        ax.legend(loc="upper right", fontsize="small", ncol=g.shape[1])
    _mark_episodes(ax, run)
    ax.set_title(_run_title(run, r"$\partial J(t)/\partial u(t)$"))
    return fit_texts(fig)


def plot_pd_states(pd: xr.Dataset, **kw: Any) -> Figure:
    """Spacecraft PD baseline attitude and rates (paper Fig. 5a, b)."""
    kp, kd = pd.attrs.get("kp", "?"), pd.attrs.get("kd", "?")
    title = (
        f"spacecraft attitude, PD control (Kp = {kp:g} I, Kd = {kd:g} I)"
        if isinstance(kp, float)
        else "spacecraft attitude, PD control"
    )
    return plot_states(pd, "spacecraft", title, **kw)


def plot_pd_actions(pd: xr.Dataset, **kw: Any) -> Figure:
    """Spacecraft PD baseline torque (paper Fig. 5c)."""
    return plot_actions(pd, "spacecraft", "spacecraft attitude, PD control: torque", **kw)


# --- landscapes ---------------------------------------------------------------------------------


def explained_variance(ds: xr.Dataset) -> list[float] | None:
    """PCA explained variance ratios of the plane's two directions (fractions), or None."""
    value = _attr_json(ds, "explained_variance_ratio", None)
    if value is None:
        return None
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size < 2 or not np.isfinite(arr[:2]).all():
        return None
    return [float(arr[0]), float(arr[1])]


def axis_labels(ds: xr.Dataset, short: bool = False) -> tuple[str, str]:
    """Axis labels of a landscape plane: ``α: PC1 (69.9 %)`` for PCA, the direction kind otherwise.

    short: ``α: random dir. 1`` instead of ``α: random orthonormal direction 1`` (3-D axes).
    """
    projection = str(ds.attrs.get("projection", ""))
    ev = explained_variance(ds) if projection == "pca" else None
    if ev is not None:
        return f"α: PC1 ({100 * ev[0]:.1f} %)", f"β: PC2 ({100 * ev[1]:.1f} %)"
    if projection == "pca":
        return "α: PC1", "β: PC2"
    if short:
        kind = projection or "direction"
        return f"α: {kind} dir. 1", f"β: {kind} dir. 2"
    kind = PROJECTION_LABELS.get(projection, projection or "direction")
    return f"α: {kind} direction 1", f"β: {kind} direction 2"


def episode_label(ds: xr.Dataset, episode: str | int | None = None) -> str:
    """``final policy (episode 100)``, ``mid-training (episode 50)`` or ``episode 25``."""
    ref = ds.attrs.get("reference_episode")
    ref_txt = f"episode {int(ref)}" if ref is not None and str(ref).lstrip("-").isdigit() else None
    if episode == "final":
        return f"final policy ({ref_txt})" if ref_txt else "final policy"
    if episode == "mid":
        return f"mid-training ({ref_txt})" if ref_txt else "mid-training"
    if episode is not None:
        return f"episode {episode}"
    return ref_txt or "reference episode"


def landscape_title(ds: xr.Dataset, episode: str | int | None = None) -> str:
    """System, seed, projection and reference episode of a landscape, for a figure title."""
    projection = str(ds.attrs.get("projection", "?"))
    return f"{system_label(ds)}, {seed_label(ds)}: {PROJECTION_LABELS.get(projection, projection)} plane, {episode_label(ds, episode)}"


def power_of_ten(values: np.ndarray, lo: int = -2, hi: int = 3) -> int:
    """Exponent k such that values / 10**k read well: 0 when floor(log10 max |value|) lies in
    [lo, hi], else that exponent."""
    v = np.asarray(values, dtype=float)
    v = np.abs(v[np.isfinite(v)])
    if v.size == 0 or v.max() == 0:
        return 0
    k = math.floor(math.log10(v.max()))
    return 0 if lo <= k <= hi else k


def _with_factor(label: str, k: int) -> str:
    return rf"{label} [$\times 10^{{{k}}}$]" if k else label


def _surface_values(ds: xr.Dataset, scale: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """alpha (na,), beta (nb,), Z (nb, na) for plotting and the colour-bar label.

    Linear scale: Z = L / 10**k with the factor in the label (so no tick offset text is
    needed, which a 3-D axis would draw over its label). Log scale: Z = log10 L.
    """
    alpha = np.asarray(ds["alpha"].values, dtype=float)
    beta = np.asarray(ds["beta"].values, dtype=float)
    z = np.asarray(ds["loss"].transpose("beta", "alpha").values, dtype=float)
    if scale == "log":
        finite = z[np.isfinite(z) & (z > 0)]
        floor = finite.min() if finite.size else 1e-300
        return alpha, beta, np.log10(np.maximum(z, floor)), r"$\log_{10}$ critic match loss $L$"
    if scale != "linear":
        raise CriticLandscapeError(f"landscape scale must be linear or log, got {scale!r}")
    k = power_of_ten(z)
    return alpha, beta, z / 10.0**k, _with_factor(r"critic match loss $L$", k)


def _no_offset(axis) -> None:
    fmt = axis.get_major_formatter()
    if hasattr(fmt, "set_useOffset"):
        fmt.set_useOffset(False)


def plot_landscape_surface(
    ds: xr.Dataset,
    episode: str | int | None = None,
    scale: str = "linear",
    cmap: str = "viridis",
    figsize: tuple[float, float] = FIGSIZE,
    dpi: int = DPI,
) -> Figure:
    """3-D surface of the critic match loss L(alpha, beta) with a colour bar. Paper Figs. 8a-13a.

    The centre (alpha, beta) = (0, 0), the reference episode's weights, is marked in red.
    scale: ``linear`` (the paper's) or ``log`` (log10 L).
    """
    alpha, beta, z, zlabel = _surface_values(ds, scale)
    # 3-D axes draw a tick offset ("1e6") over their label: scale the axes instead.
    ka, kb = power_of_ten(alpha, -3, 3), power_of_ten(beta, -3, 3)
    alpha, beta = alpha / 10.0**ka, beta / 10.0**kb
    A, B = np.meshgrid(alpha, beta)
    fig = new_figure(figsize, dpi)
    ax = fig.add_subplot(projection="3d")
    zmasked = np.ma.masked_invalid(z)
    surf = ax.plot_surface(
        A,
        B,
        zmasked,
        cmap=cmap,
        linewidth=0,
        antialiased=True,
        rcount=min(len(beta), 101),
        ccount=min(len(alpha), 101),
    )
    ia, ib = int(np.argmin(np.abs(alpha))), int(np.argmin(np.abs(beta)))
    ax.scatter(
        [alpha[ia]], [beta[ib]], [z[ib, ia]], color="red", s=25, depthshade=False, label="centre"
    )
    xl, yl = axis_labels(ds, short=True)
    ax.set_xlabel(_with_factor(xl, ka), labelpad=4)
    ax.set_ylabel(_with_factor(yl, kb), labelpad=4)
    ax.set_zlabel(r"$L$", labelpad=2)
    ax.tick_params(labelsize="x-small", pad=1)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        _no_offset(axis)
    ax.view_init(elev=30, azim=-60)
    ax.set_box_aspect(None, zoom=0.9)  # room for the axis labels inside the figure
    cbar = fig.colorbar(surf, ax=ax, shrink=0.6, pad=0.06, label=zlabel)
    _no_offset(cbar.ax.yaxis)
    fig.suptitle(landscape_title(ds, episode), fontsize="medium")
    return fit_texts(fig)


def dot_interval(n: int, target: int = 20) -> int:
    """A round spacing (1, 2, 5, 10, 20, 50, ...) in episodes giving about ``target`` dots on a path of n episodes."""
    raw = max(1.0, n / target)
    mag = 10 ** math.floor(math.log10(raw))
    for step in (1, 2, 5, 10):
        if step * mag >= raw:
            return int(step * mag)
    return int(10 * mag)


def plot_landscape_contour(
    ds: xr.Dataset,
    episode: str | int | None = None,
    scale: str = "linear",
    levels: int = 30,
    dot_every: int | None = None,
    cmap: str = "viridis",
    figsize: tuple[float, float] = FIGSIZE,
    dpi: int = DPI,
) -> Figure:
    """Filled contours of L(alpha, beta) with the critic's optimization path. Paper Figs. 8b-13b.

    The path joins the episode-end weights projected on the plane; dots mark every
    ``dot_every`` episodes (None: a round spacing giving about 20 dots), a triangle the first
    and a star the last recorded episode, a cross the reference episode (the centre) when it is
    not the last. The view is the grid's extent.
    """
    alpha, beta, z, zlabel = _surface_values(ds, scale)
    fig = new_figure(figsize, dpi)
    ax = fig.subplots()
    zm = np.ma.masked_invalid(z)
    cf = ax.contourf(alpha, beta, zm, levels=levels, cmap=cmap)
    ax.contour(alpha, beta, zm, levels=cf.levels, colors="k", linewidths=0.3, alpha=0.35)
    cbar = fig.colorbar(cf, ax=ax, label=zlabel)
    _no_offset(cbar.ax.yaxis)
    handles: list[Any] = []
    if "path_alpha" in ds and "path_beta" in ds:
        pa = np.asarray(ds["path_alpha"].values, dtype=float)
        pb = np.asarray(ds["path_beta"].values, dtype=float)
        eps = (
            np.asarray(ds["path_alpha"]["episode"].values)
            if "episode" in ds["path_alpha"].coords
            else np.arange(1, len(pa) + 1)
        )
        every = dot_every or dot_interval(len(pa))
        (line,) = ax.plot(pa, pb, color="white", lw=1.2, alpha=0.9, zorder=3)
        line.set_label("optimization path")
        handles.append(
            Line2D(
                [],
                [],
                color="white",
                lw=1.2,
                marker="o",
                markersize=3.5,
                markerfacecolor="k",
                markeredgecolor="white",
                label="path (dot every episode)"
                if every == 1
                else f"path (dot every {every} episodes)",
            )
        )
        dots = (np.asarray(eps) - eps[0]) % every == 0
        ax.scatter(
            pa[dots], pb[dots], s=12, color="k", edgecolors="white", linewidths=0.5, zorder=4
        )
        handles.append(
            ax.scatter(
                pa[0],
                pb[0],
                marker="^",
                s=90,
                color="tab:green",
                edgecolors="k",
                zorder=5,
                label=f"start (episode {int(eps[0])})",
            )
        )
        handles.append(
            ax.scatter(
                pa[-1],
                pb[-1],
                marker="*",
                s=160,
                color="tab:red",
                edgecolors="k",
                zorder=5,
                label=f"end (episode {int(eps[-1])})",
            )
        )
        ref = ds.attrs.get("reference_episode")
        if ref is not None and str(ref).lstrip("-").isdigit() and int(ref) != int(eps[-1]):
            handles.append(
                ax.scatter(
                    0.0,
                    0.0,
                    marker="o",
                    s=170,
                    facecolors="none",
                    edgecolors="tab:orange",
                    linewidths=2.0,
                    zorder=6,
                    label=f"centre (episode {int(ref)})",
                )
            )
    ax.set_xlim(alpha.min(), alpha.max())
    ax.set_ylim(beta.min(), beta.max())
    xl, yl = axis_labels(ds)
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    if handles:
        leg = ax.legend(handles=handles, loc="best", fontsize="small", framealpha=0.85)
        leg.get_frame().set_facecolor("0.85")
    ax.set_title(landscape_title(ds, episode), fontsize="medium")
    return fit_texts(fig)


# --- file-level entry points (one call per Snakemake job) ----------------------------------------


def _open(path: str | Path, kind: str, required: Sequence[str]) -> xr.Dataset:
    from critic_landscape.io import open_checked

    return open_checked(path, kind=kind, required=required, what=f"{kind} file")


def _paths(value: str | Path | Sequence[str | Path]) -> list[Path]:
    if isinstance(value, (str, Path)):
        return [Path(value)]
    return [Path(v) for v in value]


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
    run = _open(run_path, "run", ["episode", "episode_length", "critic_loss", "dJ_du"])
    if outcome:
        run.attrs["outcome"] = str(outcome)
    makers = {
        "final_states": lambda: plot_final_states(run, dpi=dpi),
        "final_actions": lambda: plot_final_actions(run, dpi=dpi),
        "episode_lengths": lambda: plot_episode_lengths(run, dpi=dpi),
        "critic_loss": lambda: plot_critic_loss(run, scale=loss_scale, dpi=dpi),
        "dJ_du": lambda: plot_dJ_du(run, dpi=dpi),
    }
    return {name: save_to(makers[name](), _paths(paths)) for name, paths in outputs.items()}


def pd_figures(
    pd_path: str | Path, states: Sequence[str | Path], actions: Sequence[str | Path], dpi: int = DPI
) -> dict[str, list[Path]]:
    """Draw the PD baseline's attitude/rate and torque figures (paper Fig. 5)."""
    pd = _open(pd_path, "pd", ["state", "action", "time"])
    return {
        "states": save_to(plot_pd_states(pd, dpi=dpi), _paths(states)),
        "actions": save_to(plot_pd_actions(pd, dpi=dpi), _paths(actions)),
    }


def landscape_figures(
    landscape_path: str | Path,
    surface: Sequence[str | Path],
    contour: Sequence[str | Path],
    episode: str | int | None = None,
    scale: str = "linear",
    levels: int = 30,
    dot_every: int | None = None,
    dpi: int = DPI,
    outcome: str | None = None,
) -> dict[str, list[Path]]:
    """Draw a landscape's 3-D surface and 2-D contour with path (paper Figs. 8-13).

    outcome: the run's outcome (``converged``, ``failed``), stated in the titles.
    """
    ds = _open(landscape_path, "landscape", ["loss", "alpha", "beta"])
    if outcome:
        ds.attrs["outcome"] = str(outcome)
    return {
        "surface": save_to(
            plot_landscape_surface(ds, episode, scale=scale, dpi=dpi), _paths(surface)
        ),
        "contour": save_to(
            plot_landscape_contour(
                ds, episode, scale=scale, levels=levels, dot_every=dot_every, dpi=dpi
            ),
            _paths(contour),
        ),
    }
