"""The actor loss landscape of an off-policy run (SAC, TD3, DDPG): the algorithm's own actor
loss under the critic frozen at an episode, over a plane in actor weight space.

* SAC: ``L_a(theta) = mean_i (alpha log pi_theta(a_i|s_i) - min_j Q_j(s_i, a_i))``, a_i =
  tanh(mu_theta(s_i) + sigma_theta(s_i) eps_i) with one fixed noise draw eps_i (seeded, stored
  in the file), so the surface is deterministic; alpha is the episode's entropy coefficient.
* TD3, DDPG: ``L_a(theta) = -mean_i Q_1(s_i, mu_theta(s_i))``.

s_i are the observations of the episode's replay batch, the Q heads are the episode's critics
(not the targets). The actor is rebuilt in torch from the run file's ``actor_layout`` (SB3's
``latent_pi``/``mu``/``log_std`` of SAC, the ``mu`` stack of TD3/DDPG), without
stable-baselines3. The file has the actor landscape's layout (kind ``actor_landscape``), so the
indices and ``critic-landscape plot`` read it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import load_vector, torch_module
from critic_landscape.files.ncfile import NcData, read_file, values_in
from critic_landscape.files.variables import cf_attrs, declared_attrs
from critic_landscape.framework.actor_landscape import (
    KIND,
    actor_grid,
    make_actor_plane,
    path_losses,
    plane_attrs,
)
from critic_landscape.landscape.grid import (
    DEFAULT_MARGIN,
    DEFAULT_MIN_ASPECT,
    check_margin,
    check_resolution,
)
from critic_landscape.landscape.offpolicy import head_names, head_trajectory, offpolicy_episode
from critic_landscape.landscape.projection import Plane

SB3_ACTOR_LOSS = {
    "sac": "L_a = mean_i (alpha log pi(a_i|s_i) - min_j Q_j(s_i, a_i)), a_i = tanh(mu(s_i) + sigma(s_i) eps_i), eps_i fixed",
    "td3": "L_a = -mean_i Q_1(s_i, mu(s_i))",
    "ddpg": "L_a = -mean_i Q_1(s_i, mu(s_i))",
}
# SB3's SAC clamps the actor's log std to [LOG_STD_MIN, LOG_STD_MAX] and adds this inside the
# tanh correction's log (stable_baselines3.sac.policies, common.distributions).
LOG_STD_MIN, LOG_STD_MAX, TANH_EPS = -20.0, 2.0, 1e-6


class SB3ActorLoss:
    """The actor loss of an off-policy run's algorithm at flat actor weights (torch, float64).

    layout: [[name, shape], ..] of the actor's parameters; activation: the hidden activation;
    critics: torch modules of the frozen Q heads; obs (N, n_obs); noise (N, n_act) (SAC);
    ent_coef: SAC's alpha.
    """

    def __init__(self, algorithm: str, layout: list, activation: str, critics: list, obs: np.ndarray, noise: np.ndarray | None, ent_coef: float) -> None:  # fmt: skip
        import torch

        if algorithm not in SB3_ACTOR_LOSS:
            raise CriticLandscapeError(f"unknown off-policy algorithm {algorithm!r} (known: sac, td3, ddpg)")  # fmt: skip
        self.algorithm, self.critics, self.alpha = algorithm, critics, float(ent_coef)
        self.names = [str(n) for n, _ in layout]
        self.shapes = [tuple(int(k) for k in s) for _, s in layout]
        self.sizes = [int(np.prod(s)) for s in self.shapes]
        need = ("latent_pi", "mu", "log_std") if algorithm == "sac" else ("mu",)
        prefixes = {n.split(".")[0] for n in self.names}
        if not set(need) <= prefixes or (algorithm == "sac" and "log_std" not in {n.split(".")[0] for n in self.names}):  # fmt: skip
            raise CriticLandscapeError(
                f"actor_layout {sorted(prefixes)} is not an SB3 {algorithm.upper()} MlpPolicy "
                f"actor (needs {', '.join(need)}; gSDE actors are not supported)"
            )
        self.act = {"relu": torch.relu, "tanh": torch.tanh, "elu": torch.nn.functional.elu,
                    "leaky_relu": torch.nn.functional.leaky_relu, "silu": torch.nn.functional.silu,
                    "gelu": torch.nn.functional.gelu}[activation]  # fmt: skip
        self.obs = torch.as_tensor(np.asarray(obs, np.float64))
        self.noise = None if noise is None else torch.as_tensor(np.asarray(noise, np.float64))

    def _params(self, w):
        out, i = {}, 0
        for name, shape, n in zip(self.names, self.shapes, self.sizes, strict=True):
            out[name] = w[i : i + n].reshape(shape)
            i += n
        return out

    def _stack(self, p: dict, prefix: str, x, last_act: bool):
        layers = sorted({int(n.split(".")[1]) for n in p if n.startswith(prefix + ".")})
        for k, idx in enumerate(layers):
            x = x @ p[f"{prefix}.{idx}.weight"].T + p[f"{prefix}.{idx}.bias"]
            if k < len(layers) - 1 or last_act:
                x = self.act(x)
        return x

    def action(self, w):
        """(actions (N, n_act), log pi (N,) or None) of the actor at flat weights w (tensor)."""
        import torch

        p = self._params(w)
        if self.algorithm != "sac":
            return torch.tanh(self._stack(p, "mu", self.obs, last_act=False)), None
        latent = self._stack(p, "latent_pi", self.obs, last_act=True)
        mean = latent @ p["mu.weight"].T + p["mu.bias"]
        log_std = torch.clamp(latent @ p["log_std.weight"].T + p["log_std.bias"], LOG_STD_MIN, LOG_STD_MAX)  # fmt: skip
        gauss = mean + torch.exp(log_std) * self.noise
        a = torch.tanh(gauss)
        normal = -0.5 * self.noise**2 - log_std - 0.5 * np.log(2 * np.pi)
        log_prob = normal.sum(1) - torch.log(1 - a**2 + TANH_EPS).sum(1)
        return a, log_prob

    def loss(self, w):
        """The actor loss (a 0-d tensor) at flat actor weights w (P,) tensor."""
        import torch

        a, log_prob = self.action(w)
        x = torch.cat([self.obs, a], dim=1)
        if self.algorithm != "sac":
            return -self.critics[0](x).mean()
        q = torch.cat([c(x) for c in self.critics], dim=1).min(dim=1).values
        return (self.alpha * log_prob - q).mean()

    def plane_values(self, plane: Plane, alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """Loss at the plane points (alpha[g], beta[g]) (G,)."""
        import torch

        c = torch.tensor(np.array(plane.center))
        d = torch.tensor(np.array(plane.directions))
        out = np.empty(np.size(alpha))
        with torch.no_grad():
            for g, (a, b) in enumerate(zip(np.ravel(alpha), np.ravel(beta), strict=True)):
                out[g] = float(self.loss(c + a * d[0] + b * d[1]))
        return out

    def weight_values(self, weights: np.ndarray) -> np.ndarray:
        import torch

        with torch.no_grad():
            return np.array([float(self.loss(torch.tensor(np.array(w)))) for w in weights])

    def plane_hessian(self, plane: Plane) -> np.ndarray:
        """Exact (2, 2) Hessian in plane coordinates at the centre (autograd)."""
        import torch

        c, d = torch.tensor(np.array(plane.center)), torch.tensor(np.array(plane.directions))
        h = torch.autograd.functional.hessian(lambda ab: self.loss(c + ab[0] * d[0] + ab[1] * d[1]), torch.zeros(2, dtype=torch.float64))  # fmt: skip
        return h.detach().numpy()


def offpolicy_actor_landscape_data(
    run_path: str | Path,
    projection: str,
    episode: Any = "final",
    resolution: int = 51,
    seed: int = 0,
    margin: float = DEFAULT_MARGIN,
) -> NcData:
    """The actor landscape of an off-policy run at ``episode`` (one with a replay batch)."""
    import torch

    resolution, margin = check_resolution(resolution), check_margin(margin)
    where = f"off-policy run file {run_path}"
    ds = read_file(run_path, "offpolicy_run")
    ep = offpolicy_episode(ds, episode, where)
    algorithm = str(ds.attrs.get("algorithm", "unknown"))
    if "actor_layout" not in ds.attrs:
        raise CriticLandscapeError(f"{where}: attribute 'actor_layout' missing")
    layout = json.loads(ds.attrs["actor_layout"])
    episodes = values_in(ds, "episode")
    row = int(np.flatnonzero(episodes == ep)[0])
    actor_w = values_in(ds, "actor_weights", ("episode", ...)).astype(np.float64)
    center = actor_w[row]
    spec, critic_w = head_trajectory(ds, head_names(ds)[0], where)
    heads = values_in(ds, "critic_weights", ("episode", "critic", ...)).astype(np.float64)[row]
    if not (np.all(np.isfinite(center)) and np.all(np.isfinite(heads))):
        raise CriticLandscapeError(f"{where}: the weights of episode {ep} are not finite")
    critics = [load_vector(torch_module(spec.head(), torch.float64), h) for h in heads]
    rows = values_in(ds, "replay_episode") == ep
    obs = values_in(ds, "replay_obs", ("sample", ...))[rows].astype(np.float64)
    n_act = int(values_in(ds, "replay_action", ("sample", ...)).shape[1])
    noise = np.random.default_rng(seed + ep).standard_normal((obs.shape[0], n_act)) if algorithm == "sac" else None  # fmt: skip
    alpha = float(values_in(ds, "entropy_coefficient")[row]) if algorithm == "sac" else 0.0
    net = SB3ActorLoss(algorithm, layout, spec.activation, critics, obs, noise, alpha)
    plane = make_actor_plane(projection, [tuple(s) for _, s in layout], center, actor_w, seed)
    pa, pb, dist, ha, hb, a_axis, b_axis = actor_grid(plane, actor_w, margin, resolution, DEFAULT_MIN_ASPECT)  # fmt: skip
    aa, bb = np.meshgrid(a_axis, b_axis, indexing="ij")
    loss = net.plane_values(plane, aa, bb).reshape(aa.shape)
    path_loss, on_plane = path_losses(
        actor_w, pa, pb, net.weight_values, lambda a, b: net.plane_values(plane, a, b)
    )
    out = NcData()
    axes = np.array(["alpha", "beta"])
    formula = SB3_ACTOR_LOSS[algorithm]
    for name, dims, values, attrs, coord in (
        ("alpha", ("alpha",), a_axis, declared_attrs(KIND, "alpha"), True),
        ("beta", ("beta",), b_axis, declared_attrs(KIND, "beta"), True),
        ("episode", ("episode",), episodes, declared_attrs(KIND, "episode"), True),
        ("axis", ("axis",), axes, {"long_name": "plane axis"}, True),
        ("axis_j", ("axis_j",), axes, {"long_name": "plane axis"}, True),
        ("loss", ("alpha", "beta"), loss, declared_attrs(KIND, "loss", formula=formula), False),
        ("direction", ("axis", "actor_param"), plane.directions, declared_attrs(KIND, "direction"), False),
        ("center", ("actor_param",), plane.center, declared_attrs(KIND, "center"), False),
        ("frozen_critic", ("critic", "critic_param"), heads, cf_attrs("1", "frozen Q head weights"), False),
        ("actor_input", ("sample", "obs_dim"), obs, cf_attrs("1", "frozen actor input s_i (the replay batch's observations)"), False),
        ("path_alpha", ("episode",), pa, declared_attrs(KIND, "path_alpha"), False),
        ("path_beta", ("episode",), pb, declared_attrs(KIND, "path_beta"), False),
        ("path_loss", ("episode",), path_loss, declared_attrs(KIND, "path_loss"), False),
        ("path_loss_on_plane", ("episode",), on_plane, declared_attrs(KIND, "path_loss_on_plane"), False),
        ("path_distance", ("episode",), dist, declared_attrs(KIND, "path_distance"), False),
        ("plane_hessian", ("axis", "axis_j"), net.plane_hessian(plane), declared_attrs(KIND, "plane_hessian"), False),
    ):  # fmt: skip
        out.add(name, dims, values, attrs, coord=coord)
    if noise is not None:
        out.add("actor_noise", ("sample", "action_dim"), noise, cf_attrs("1", "the fixed standard normal draw eps_i of SAC's reparameterized actions"))  # fmt: skip
    out.attrs.update(
        {
            **plane_attrs(plane, resolution, margin),
            "half_extent_alpha": ha,
            "half_extent_beta": hb,
            "loss_center": float(loss[resolution // 2, resolution // 2]),
            "n_samples": int(obs.shape[0]),
            "engine": "torch",
            "loss_formula": formula,
            "algorithm": algorithm,
            "entropy_coefficient": alpha,
            "noise_seed": seed + ep if noise is not None else -1,
            "reference_episode": ep,
            "reference_episode_label": str(episode),
            "system": ds.attrs.get("system", ds.attrs.get("env_id", "unknown")),
            "seed": int(ds.attrs.get("seed", -1)),
            "run_file": str(run_path),
            "final_episode": int(ds.attrs.get("final_episode", episodes.max())),
            "directions_orthonormal": int(plane.orthonormal),
            **dict(plane.info),
        }
    )
    return out
