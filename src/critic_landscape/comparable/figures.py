"""The probe's coverage: its states beside the states the trained runs visit (docs/landscape.md,
"Comparable landscapes").

One panel per pair of state components (cart-pole: angle and rate, position and velocity;
spacecraft: each axis's angle and rate): every recorded step of every run given (grey, their
failure states as crosses) under the probe's states (colour, its failure steps as black
crosses), so that a reader sees whether the probe covers the region the controllers visit,
failures included.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.figures.episode import STATE_LABELS
from critic_landscape.figures.style import DPI, fit_texts, new_figure, save_to
from critic_landscape.files.contracts import PROBE_REQUIRED
from critic_landscape.files.ncfile import read_nc, values_in

# (x, y) state components of each panel.
PANELS = {"cartpole": [(0, 1), (2, 3)], "spacecraft": [(0, 3), (1, 4), (2, 5)]}
# A run's steps drawn at most (every k-th beyond): a converged run records 6000-10000 a episode.
MAX_RUN_POINTS = 4000


def run_states(paths: Sequence[str | Path]) -> tuple[np.ndarray, np.ndarray]:
    """(states (M, state_dim), failed (M,)) of every recorded step of the run files, each run
    thinned to at most MAX_RUN_POINTS steps (every k-th) so that no run hides the others."""
    states, failed = [], []
    for path in paths:
        ds = read_nc(
            path,
            kind="run",
            required=("record_state", "record_next_state", "record_failed"),
            what="run file",
        )
        x = values_in(ds, "record_next_state", ("record", ...))  # x(t) reached, as the probe's
        f = values_in(ds, "record_failed").astype(bool)
        keep = np.zeros(f.size, dtype=bool)
        keep[:: max(1, f.size // MAX_RUN_POINTS)] = True
        keep |= f
        keep &= np.all(np.isfinite(x), axis=1)
        states.append(x[keep])
        failed.append(f[keep])
    if not states:
        return np.empty((0, 0)), np.empty(0, dtype=bool)
    return np.concatenate(states), np.concatenate(failed)


def probe_coverage_figure(
    probe: str | Path, runs: Sequence[str | Path], out: Sequence[str | Path], dpi: int = DPI
) -> list[Path]:
    """Draw the probe's states over the runs' recorded states; write ``out`` (png/pdf paths)."""
    p = read_nc(probe, kind="probe", required=PROBE_REQUIRED, what="probe file")
    model = str(p.attrs["model"])
    if model not in PANELS:
        raise CriticLandscapeError(f"no coverage figure for model {model!r}")
    x_probe = values_in(p, "probe_state", ("sample", ...))
    f_probe = values_in(p, "probe_failed").astype(bool)
    x_run, f_run = run_states(runs)
    if x_run.size and x_run.shape[1] != x_probe.shape[1]:
        raise CriticLandscapeError(
            f"the runs have {x_run.shape[1]} state components, the probe {x_probe.shape[1]}"
        )
    panels = PANELS[model]
    fig = new_figure((4.2 * len(panels), 4.4), dpi)
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    labels = STATE_LABELS[model]
    colour = values_in(p, "probe_rollout").astype(float)
    for ax, (i, j) in zip(axes, panels, strict=True):
        # the probe underneath in colour, the runs' steps over it in dark grey
        ax.scatter(
            x_probe[:, i],
            x_probe[:, j],
            s=4,
            c=colour,
            cmap="viridis",
            lw=0,
            label="probe",
            rasterized=True,
        )
        if x_run.size:
            ax.scatter(
                x_run[:, i],
                x_run[:, j],
                s=2,
                c="k",
                alpha=0.3,
                lw=0,
                label="runs' steps",
                rasterized=True,
            )
            ax.scatter(
                x_run[f_run, i],
                x_run[f_run, j],
                s=16,
                c="tab:red",
                marker="x",
                lw=0.9,
                label="runs' failures",
            )
        ax.scatter(
            x_probe[f_probe, i],
            x_probe[f_probe, j],
            s=16,
            c="k",
            marker="+",
            lw=0.9,
            label="probe failures",
        )
        ax.set_xlabel(f"{labels[i][0]} [{labels[i][1]}]")
        ax.set_ylabel(f"{labels[j][0]} [{labels[j][1]}]")
    axes[0].legend(loc="best", fontsize="small", markerscale=2)
    fig.suptitle(
        f"Probe of {p.attrs['system']} ({int(p.attrs['n_samples'])} steps, "
        f"{int(f_probe.sum())} failures; colour: rollout) over {len(runs)} runs' recorded steps"
    )  # fmt: skip
    fit_texts(fig)
    return save_to(fig, out, dpi)
