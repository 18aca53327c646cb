"""Figures of an off-policy run (docs/offpolicy.md): its evaluation rollout and its training.

Input: an off-policy run file (kind ``offpolicy_run``) written by the trainer of ``algorithm:
sac`` systems: ``eval_state(eval_step, state_dim)``, ``eval_action(eval_step_action,
action_dim)``, ``episode_return``, ``episode_length``, ``episode_failed``,
``entropy_coefficient`` per episode, attrs ``config`` (settings), ``control_period``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import xarray as xr

from critic_landscape.figures.labels import run_title
from critic_landscape.figures.style import TALL_FIGSIZE, fit_texts, new_figure, open_input, save_to
from critic_landscape.files.contracts import ATTITUDE_TOLERANCE

OFFPOLICY_RUN_FIGURES = ("evaluation", "training")
EVAL_REQUIRED = ("eval_state", "eval_action", "episode_return", "episode_length")
# State names per model (envs.systems' STATE_NAMES, which imports numba with the dynamics).
STATE_NAMES = {
    "spacecraft": ["θ1", "θ2", "θ3", "ω1", "ω2", "ω3"],
    "cartpole": ["θ", "θ̇", "x", "ẋ"],
}


def evaluation_figure(run: xr.Dataset, dpi: int = 150):
    """States (angles and rates) and actions of the deterministic final policy over time."""
    settings = json.loads(run.attrs["config"])
    model = settings["model"]
    period = float(run.attrs["control_period"])
    state = run["eval_state"].values
    action = run["eval_action"].values
    t = np.arange(state.shape[0]) * period
    fig = new_figure(TALL_FIGSIZE, dpi)
    axes = fig.subplots(3, 1, sharex=True)
    names = STATE_NAMES[model]
    if model == "spacecraft":
        groups = [(range(0, 3), "attitude θ_i [rad]"), (range(3, 6), "rate ω_i [rad/s]")]
    else:
        groups = [((0, 2), "θ [rad], x [m]"), ((1, 3), "θ̇ [rad/s], ẋ [m/s]")]
    for ax, (idx, label) in zip(axes[:2], groups, strict=True):
        for i in idx:
            ax.plot(t, state[:, i], lw=1.2, label=names[i])
        ax.set_ylabel(label)
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.legend(loc="upper right", fontsize="small", ncol=3)
    if model == "spacecraft":
        for sign in (1, -1):
            axes[0].axhline(sign * ATTITUDE_TOLERANCE, color="0.4", lw=0.8, ls="--")
        axes[0].text(
            t[-1],
            ATTITUDE_TOLERANCE,
            " ±0.01 rad",
            va="bottom",
            ha="right",
            fontsize="small",
            color="0.3",
        )
    ta = np.arange(action.shape[0]) * period
    for j in range(action.shape[1]):
        axes[2].step(ta, action[:, j], where="post", lw=1.0, label=f"a{j + 1}")
    scale = settings.get("torque_scale" if model == "spacecraft" else "force", 1.0)
    unit = "N m" if model == "spacecraft" else "N"
    axes[2].set_ylabel(f"action (×{scale:g} {unit})")
    axes[2].set_xlabel("time [s]")
    axes[2].legend(loc="upper right", fontsize="small", ncol=3)
    verdict = (
        "converged"
        if int(run.attrs.get("eval_converged", 0))
        else ("failed" if int(run.attrs.get("eval_failed", 0)) else "not converged")
    )
    error = run.attrs.get("eval_final_attitude_error")
    extra = f", final max|θ_i| = {float(error):.2g} rad" if error is not None else ""
    fig.suptitle(run_title(run, f"final policy, {verdict}{extra}"))
    return fit_texts(fig)


def training_figure(run: xr.Dataset, dpi: int = 150):
    """Episode return, episode duration and (SAC) the entropy coefficient over training."""
    period = float(run.attrs["control_period"])
    ep = run["episode"].values
    fig = new_figure(TALL_FIGSIZE, dpi)
    has_alpha = (
        "entropy_coefficient" in run and np.isfinite(run["entropy_coefficient"].values).any()
    )
    axes = fig.subplots(3 if has_alpha else 2, 1, sharex=True)
    ret = run["episode_return"].values
    failed = run["episode_failed"].values.astype(bool)
    axes[0].plot(ep, ret, lw=1.0, color="C0")
    axes[0].plot(ep[failed], ret[failed], "x", color="C3", ms=4, label="terminated (state limit)")
    if failed.any():
        axes[0].legend(loc="lower right", fontsize="small")
    axes[0].set_ylabel("episode return")
    if np.all(ret < 0):
        axes[0].set_yscale("symlog", linthresh=max(1e-3, float(np.min(np.abs(ret)))))
    axes[1].plot(ep, run["episode_length"].values * period, lw=1.0, color="C1")
    axes[1].set_ylabel("episode duration [s]")
    if has_alpha:
        axes[2].semilogy(ep, run["entropy_coefficient"].values, lw=1.0, color="C2")
        axes[2].set_ylabel("entropy coefficient α")
    axes[-1].set_xlabel("episode")
    fig.suptitle(run_title(run, "training"))
    return fit_texts(fig)


def offpolicy_run_figures(
    run_path: str | Path,
    outputs: dict[str, Sequence[str | Path]],
    dpi: int = 150,
    outcome: str | None = None,
) -> list[Path]:
    """Draw each of OFFPOLICY_RUN_FIGURES to its paths (e.g. a PNG and a PDF)."""
    run = open_input(run_path, "offpolicy_run", EVAL_REQUIRED)
    if outcome:
        run.attrs["outcome"] = outcome
    makers = {"evaluation": evaluation_figure, "training": training_figure}
    written = []
    for name, paths in outputs.items():
        written += save_to(makers[name](run, dpi), list(paths))
    return written
