"""Synthetic PD and landscape datasets in exactly the file contracts of docs/architecture.md
(run files: helpers.runs).

They let the figures (critic_landscape.figures) be tested without training anything.
Values are smooth and plausible (a pole that wobbles, a loss bowl with a path spiralling into
it) so that a figure made from them can be looked at, but nothing here is physics.
"""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from critic_landscape.files.io import write_netcdf
from helpers.runs import SPECS


def make_pd(duration: float = 20.0, dt: float = 0.01) -> xr.Dataset:
    """A PD-like trajectory: damped attitude, rates and torque (baseline.pd_run's layout)."""
    t = np.arange(int(round(duration / dt)) + 1) * dt
    x0 = np.array([0.08, -0.06, 0.05])
    theta = x0 * np.exp(-t[:, None] / 10.0)
    omega = -theta / 10.0
    torque = -theta - 10.0 * omega
    return xr.Dataset(
        {
            "state": (("time", "state_dim"), np.concatenate([theta, omega], axis=1)),
            "action": (("time", "action_dim"), torque, {"units": "N m"}),
        },
        coords={
            "time": ("time", t, {"units": "s"}),
            "state_dim": ["theta1", "theta2", "theta3", "omega1", "omega2", "omega3"],
            "action_dim": ["M1", "M2", "M3"],
        },
        attrs={"kp": 1.0, "kd": 10.0, "config": json.dumps({"model": "spacecraft", "dt": dt})},
    )


def make_landscape(
    projection: str = "pca",
    resolution: int = 21,
    episodes: int = 12,
    reference_episode: int | None = None,
    system: str = "cartpole",
    seed: int = 0,
    n_params: int = 36,
) -> xr.Dataset:
    """A landscape: a tilted bowl L(alpha, beta) >= 0 and a path spiralling into its centre."""
    rng = np.random.default_rng(seed + 1)
    ep = np.arange(1, episodes + 1)
    r = 1.5 * np.exp(-(ep - 1) / (episodes / 3))
    ang = ep * 0.9
    pa, pb = r * np.cos(ang), 0.4 * r * np.sin(ang)
    ref = int(reference_episode or episodes)
    pa, pb = pa - pa[ref - 1], pb - pb[ref - 1]
    ha = 1.25 * max(np.abs(pa).max(), 1e-3)
    hb = 1.25 * max(np.abs(pb).max(), 1e-3)
    alpha = np.linspace(-ha, ha, resolution)
    beta = np.linspace(-hb, hb, resolution)
    A, B = np.meshgrid(alpha, beta, indexing="ij")
    loss = (
        0.02 + 0.5 * (A / ha) ** 2 + 2.0 * (B / hb) ** 2 + 0.3 * A / ha + 0.1 * np.sin(3 * A / ha)
    )
    loss = loss - loss.min() + 0.01

    def f(a, b):
        return (
            0.02
            + 0.5 * (a / ha) ** 2
            + 2.0 * (b / hb) ** 2
            + 0.3 * a / ha
            + 0.1 * np.sin(3 * a / ha)
        )

    offset = loss.min() - np.min(f(A, B))
    ev = [0.699, 0.257] if projection == "pca" else None
    n_samples = 40
    ds = xr.Dataset(
        {
            "loss": (("alpha", "beta"), loss),
            "path_alpha": (("episode",), pa),
            "path_beta": (("episode",), pb),
            "path_loss": (("episode",), f(pa, pb) + offset + 0.01),
            "path_loss_on_plane": (("episode",), f(pa, pb) + offset),
            "path_offplane": (("episode",), 0.01 * r),
            "direction": (
                ("axis", "critic_param"),
                np.linalg.qr(rng.normal(size=(n_params, 2)))[0].T,
            ),
            "center": (("critic_param",), rng.normal(size=n_params)),
            "reference_input": (("sample", "critic_input"), rng.normal(size=(n_samples, 5))),
            "reference_target": (("sample",), rng.normal(size=n_samples)),
            "reference_prev_input": (("sample", "critic_input"), rng.normal(size=(n_samples, 5))),
            "reference_reward": (("sample",), np.zeros(n_samples)),
            "reference_failed": (("sample",), np.zeros(n_samples, dtype=np.int8)),
        },
        coords={"alpha": alpha, "beta": beta, "episode": ep, "axis": [0, 1]},
        attrs={
            "gamma": 0.95,
            "td_form": "si2001",
            "projection": projection,
            "reference_episode": ref,
            "explained_variance_ratio": ev,
            "system": system,
            "seed": seed,
            "critic_spec": json.dumps(SPECS["cartpole"]["critic"]),
        },
    )
    return ds


def write(ds: xr.Dataset, path, kind: str) -> None:
    """Write a synthetic dataset as the project would (atomic, CF attrs, kind); a run:
    helpers.runs.write_run_dataset."""
    write_netcdf(ds, path, kind=kind, title=f"synthetic {kind}")
