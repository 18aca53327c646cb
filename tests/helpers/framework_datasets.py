"""Synthetic datasets of the follow-up framework's three file kinds (actor landscape, trajectory,
state-TD map), with the variable names and dimensions of the build contract.

Smooth and plausible values (a bowl with a path spiralling into its centre, a TD error that
shrinks as training goes on, state visits concentrated near the origin) so that a figure drawn
from them can be looked at, but nothing here is physics or training.
"""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from critic_landscape.files.contracts import KIND_ATTR
from helpers.runs import SPECS

DT = {"cartpole": 0.02, "spacecraft": 0.01}
PAIRS = {
    "cartpole": [("theta", "theta_dot", "rad", "rad/s"), ("x", "x_dot", "m", "m/s")],
    "spacecraft": [(f"theta{i}", f"omega{i}", "rad", "rad/s") for i in (1, 2, 3)],
}


def _n_params(spec: dict) -> int:
    n = spec["n_hidden"] * spec["n_in"] + spec["n_out"] * spec["n_hidden"]
    return n + (spec["n_hidden"] + spec["n_out"] if spec["bias"] else 0)


def _path(episodes: int, reference: int, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    # episode-end coordinates spiralling into the reference episode's weights (the centre)
    ep = np.arange(1, episodes + 1)
    r = scale * 1.5 * np.exp(-(ep - 1) / (episodes / 3))
    ang = ep * 0.35
    pa, pb = r * np.cos(ang), 0.4 * r * np.sin(ang)
    return pa - pa[reference - 1], pb - pb[reference - 1]


def make_actor_landscape(
    system: str = "cartpole",
    projection: str = "pca",
    resolution: int = 31,
    episodes: int = 60,
    reference_episode: int | None = None,
    seed: int = 0,
    margin: float = 0.25,
) -> xr.Dataset:
    """An actor landscape: a bowl L_a(alpha, beta) > 0 and the episode-end actor weights' path."""
    rng = np.random.default_rng(seed + 11)
    spec = SPECS[system]
    ref = int(reference_episode or episodes)
    pa, pb = _path(episodes, ref)
    ha = (1 + margin) * np.abs(pa).max()
    hb = (1 + margin) * np.abs(pb).max()
    alpha = np.linspace(-ha, ha, resolution)
    beta = np.linspace(-hb, hb, resolution)

    def loss(a, b):
        return 0.05 + 0.4 * (a / ha) ** 2 + 1.5 * (b / hb) ** 2 + 0.2 * a / ha * b / hb

    A, B = np.meshgrid(alpha, beta, indexing="ij")
    na, nc = _n_params(spec["actor"]), _n_params(spec["critic"])
    n_samples = 50
    ev = [0.62, 0.21] if projection == "pca" else None
    return xr.Dataset(
        {
            "loss": (("alpha", "beta"), loss(A, B)),
            "direction": (("axis", "actor_param"), np.linalg.qr(rng.normal(size=(na, 2)))[0].T),
            "center": (("actor_param",), rng.normal(size=na)),
            "path_alpha": (("episode",), pa),
            "path_beta": (("episode",), pb),
            "path_loss": (("episode",), loss(pa, pb) + 0.002),
            "path_loss_on_plane": (("episode",), loss(pa, pb)),
            "path_distance": (("episode",), 0.01 * np.abs(pa)),
            "frozen_critic": (("critic_param",), rng.normal(size=nc)),
            "actor_input": (
                ("sample", "state_dim"),
                0.1 * rng.normal(size=(n_samples, spec["state_dim"])),
            ),
        },
        coords={"alpha": alpha, "beta": beta, "episode": np.arange(1, episodes + 1)},
        attrs={
            KIND_ATTR: "actor_landscape",
            "projection": projection,
            "reference_episode": ref,
            "reference_episode_label": "final" if ref == episodes else "mid",
            "explained_variance_ratio": json.dumps(ev),
            "u_c": 0.0,
            "actor_spec": json.dumps(spec["actor"]),
            "critic_spec": json.dumps(spec["critic"]),
            "system": system,
            "model": system,
            "seed": seed,
            "final_episode": episodes,
            "engine": "numpy",
            "loss_formula": "mean_t 1/2 (J_frozen([s_t, pi(s_t)]) - U_c)^2",
        },
    )


def make_trajectory(
    system: str = "cartpole",
    episodes: int = 60,
    recorded: tuple[int, ...] | None = None,
    seed: int = 0,
    reference_episode: int | None = None,
    nan_step: bool = True,
) -> xr.Dataset:
    """A trajectory: per recorded step and per episode, TD errors shrinking over training and
    actor weights converging to the centre (the reference episode's end weights)."""
    rng = np.random.default_rng(seed + 5)
    dt = DT[system]
    ep = np.arange(1, episodes + 1)
    ref = int(reference_episode or episodes)
    recorded = tuple(sorted(set(recorded or (1, episodes // 2, episodes))))
    length = (30 + 1500 * (ep / episodes) ** 3).astype(int)
    end_step = np.cumsum(length)
    episode_time = end_step * dt
    pa, pb = _path(episodes, ref)
    amp = 0.6 * np.exp(-(ep - 1) / (episodes / 4)) + 0.004
    cols: dict[str, list[np.ndarray]] = {k: [] for k in ("ep", "t", "time", "td", "upd", "a", "b")}
    for e in recorded:
        n = int(length[e - 1])
        t = np.arange(n)
        before = end_step[e - 1] - n
        a0, b0 = (pa[e - 2], pb[e - 2]) if e > 1 else (pa[0] * 1.1, pb[0] * 1.1)
        w = (t + 1) / n
        td = amp[e - 1] * rng.standard_t(3, size=n) * (1 + 0.5 * np.sin(t / 15.0))
        cols["ep"].append(np.full(n, e))
        cols["t"].append(t)
        cols["time"].append((before + t + 1) * dt)
        cols["td"].append(td)
        cols["upd"].append((0.1 * td) ** 2)
        cols["a"].append(a0 + w * (pa[e - 1] - a0) + 0.01 * rng.normal(size=n))
        cols["b"].append(b0 + w * (pb[e - 1] - b0) + 0.01 * rng.normal(size=n))
    c = {k: np.concatenate(v) for k, v in cols.items()}
    if nan_step:  # a step whose new state was non-finite: TD and update NaN
        c["td"][len(c["td"]) // 3] = np.nan
        c["upd"][len(c["upd"]) // 3] = np.nan
    rms = amp * 1.2
    for e in recorded:
        sel = c["ep"] == e
        rms[e - 1] = np.sqrt(np.nanmean(c["td"][sel] ** 2))
    n_steps = len(c["td"])
    return xr.Dataset(
        {
            "step_episode": (("step",), c["ep"].astype(np.int64)),
            "step_t": (("step",), c["t"].astype(np.int64)),
            "step_time": (("step",), c["time"], {"units": "s"}),
            "td_error": (("step",), c["td"], {"units": "1"}),
            "critic_update_sq": (("step",), c["upd"], {"units": "1"}),
            "alpha": (("step",), c["a"], {"units": "1"}),
            "beta": (("step",), c["b"], {"units": "1"}),
            "distance": (("step",), 0.01 * np.abs(c["a"])),
            "episode_alpha": (("episode",), pa),
            "episode_beta": (("episode",), pb),
            "episode_distance": (("episode",), 0.01 * np.abs(pa)),
            "episode_time": (("episode",), episode_time, {"units": "s"}),
            "episode_td_rms": (("episode",), rms),
            "episode_td_max": (("episode",), 3 * rms),
            "episode_length": (("episode",), length.astype(np.int64)),
        },
        coords={"episode": ep, "step": np.arange(n_steps)},
        attrs={
            KIND_ATTR: "trajectory",
            "projection": "pca",
            "reference_episode": ref,
            "system": system,
            "model": system,
            "seed": seed,
            "dt": dt,
        },
    )


def make_state_td(
    system: str = "cartpole", bins: int = 15, seed: int = 0, reference_episode: int = 60
) -> xr.Dataset:
    """A state-TD map: visits concentrated near the origin (corner bins empty), mean |TD|
    growing away from it, update shares summing to 1 over each pair's bins."""
    rng = np.random.default_rng(seed + 3)
    pairs = PAIRS[system]
    n = len(pairs)
    x_edge = np.zeros((n, bins + 1))
    y_edge = np.zeros((n, bins + 1))
    shape = (n, bins, bins)
    visits = np.zeros(shape)
    td_live, td_frozen = np.full(shape, np.nan), np.full(shape, np.nan)
    share_live, share_frozen = np.zeros(shape), np.zeros(shape)
    for k in range(n):
        sx, sy = 0.05 * (k + 1), 0.3 * (k + 1)
        # a correlated cloud: the off-diagonal corners of the grid stay empty
        x = sx * rng.normal(size=4000)
        y = sy * (0.8 * x / sx + 0.6 * rng.normal(size=4000))
        x_edge[k] = np.linspace(x.min(), x.max(), bins + 1)
        y_edge[k] = np.linspace(y.min(), y.max(), bins + 1)
        visits[k] = np.histogram2d(x, y, bins=(x_edge[k], y_edge[k]))[0]
        xc = 0.5 * (x_edge[k][1:] + x_edge[k][:-1])
        yc = 0.5 * (y_edge[k][1:] + y_edge[k][:-1])
        X, Y = np.meshgrid(xc / sx, yc / sy, indexing="ij")
        seen = visits[k] > 0
        td_live[k][seen] = (0.02 + 0.05 * (X**2 + Y**2))[seen]
        td_frozen[k][seen] = (0.01 + 0.08 * np.abs(X * Y))[seen]
        for share, td in ((share_live, td_live), (share_frozen, td_frozen)):
            mass = np.where(seen, visits[k] * np.nan_to_num(td[k]) ** 2, 0.0)
            share[k] = mass / mass.sum()
    names = lambda i: np.array([p[i] for p in pairs], dtype=object)  # noqa: E731
    dims3 = ("pair", "x_bin", "y_bin")
    return xr.Dataset(
        {
            "x_edge": (("pair", "x_bin_edge"), x_edge),
            "y_edge": (("pair", "y_bin_edge"), y_edge),
            "x_name": (("pair",), names(0)),
            "y_name": (("pair",), names(1)),
            "x_units": (("pair",), names(2)),
            "y_units": (("pair",), names(3)),
            "visits": (dims3, visits, {"units": "1"}),
            "mean_abs_td_live": (dims3, td_live, {"units": "1"}),
            "update_share_live": (dims3, share_live, {"units": "1"}),
            "mean_abs_td_frozen": (dims3, td_frozen, {"units": "1"}),
            "update_share_frozen": (dims3, share_frozen, {"units": "1"}),
        },
        attrs={
            KIND_ATTR: "state_td",
            "system": system,
            "model": system,
            "seed": seed,
            "reference_episode": reference_episode,
            "td_form": "si2001",
        },
    )
