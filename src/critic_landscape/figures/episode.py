"""One episode over time: states and applied control of a run's recorded episode or the PD baseline.

Inputs follow ``docs/architecture.md``:

- run file: ``record_*`` (record, ...) of the recorded episodes, attrs ``system``, ``model``,
  ``seed``, ``config`` (JSON settings), ``final_episode``, ``mid_episode``;
- PD file: ``state(time, state_dim)``, ``action(time, action_dim)`` (torque, N m), time in s.

Paper figures: Fig. 3a-b (cart-pole final-trial states and force), Fig. 5 (spacecraft PD),
Fig. 6 (spacecraft ADHDP states and torque).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from critic_landscape import CriticLandscapeError
from critic_landscape.figures.labels import run_title
from critic_landscape.figures.style import (
    DPI,
    FIGSIZE,
    TALL_FIGSIZE,
    as_paths,
    fit_texts,
    new_figure,
    open_input,
    save_to,
)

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


def episode_states(run: xr.Dataset, episode: int | str | None = None) -> xr.Dataset:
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


def plot_final_states(run: xr.Dataset, episode: int | str | None = None, **kw: Any) -> Figure:
    """:func:`plot_states` of a run's final (or given) recorded episode."""
    traj = episode_states(run, episode)
    what = f"states, episode {traj.attrs['episode']} ({episode_end(run, traj)})"
    return plot_states(traj, model_of(run), run_title(run, what), run_settings(run), **kw)


def plot_final_actions(run: xr.Dataset, episode: int | str | None = None, **kw: Any) -> Figure:
    """:func:`plot_actions` of a run's final (or given) recorded episode."""
    traj = episode_states(run, episode)
    what = (
        f"{'force' if model_of(run) == 'cartpole' else 'torque'}, episode {traj.attrs['episode']}"
    )
    return plot_actions(traj, model_of(run), run_title(run, what), **kw)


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


def pd_figures(
    pd_path: str | Path, states: Sequence[str | Path], actions: Sequence[str | Path], dpi: int = DPI
) -> dict[str, list[Path]]:
    """Draw the PD baseline's attitude/rate and torque figures (paper Fig. 5)."""
    pd = open_input(pd_path, "pd", ["state", "action", "time"])
    return {
        "states": save_to(plot_pd_states(pd, dpi=dpi), as_paths(states)),
        "actions": save_to(plot_pd_actions(pd, dpi=dpi), as_paths(actions)),
    }
