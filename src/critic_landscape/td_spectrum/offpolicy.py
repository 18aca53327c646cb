"""The TD spectrum of an off-policy run's twin Q heads (SAC, TD3, DDPG; docs/td_spectrum.md).

The field is every head's semi-gradient towards targets recomputed from the live heads: on the
replay batch of an episode (s, a, r, s', done, y),

    g_j(w) = -(1/N) sum_i (Q_wj(s_i, a_i) - y_i(w)) grad_wj Q_wj(s_i, a_i),
    y_i(w) = y_i + gamma (1 - done_i) (min_k Q_wk(s'_i, a'_i) - min_k Q_targ,k(s'_i, a'_i)),

with a'_i the policy's deterministic action at s'_i (SAC: the squashed mean; TD3 / DDPG: the
target actor), so that y_i(w) is the recorded target y_i at the target weights, and the target
networks tied to the live weights elsewhere (the field's two sides at the same w, as for ADHDP;
the entropy term is a constant of w). Its Jacobian A over the joint weights of the heads is
applied by forward-over-reverse Jacobian-vector products (torch.func) and its extreme
eigenvalues found by Arnoldi (``scipy.sparse.linalg.eigs``): the rightmost and the largest in
magnitude, ``k`` of each.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigs

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import StackSpec, torch_module
from critic_landscape.files.ncfile import NcData, read_file, values_in
from critic_landscape.files.variables import declared
from critic_landscape.landscape.offpolicy import head_names, head_trajectory, offpolicy_episode

# eigenvalues computed per end of the spectrum (rightmost, largest magnitude)
ARNOLDI_K = 6
# The rightmost eigenvalues are found to this tolerance relative to the spectral radius rho (as
# the rightmost of A + rho I): an over-parameterised critic has a cluster of near-zero
# eigenvalues, which ARPACK's tolerance relative to |lambda| does not resolve in any affordable
# number of restarts at SB3 size (docs/benchmarks.md, B16). The relative abscissa is known
# to within it.
RIGHTMOST_TOL = 1e-3
# Restarts at most per Arnoldi call; a call that does not converge keeps what did.
ARNOLDI_MAXITER = 300
_ACTS = {
    "relu": torch.relu,
    "tanh": torch.tanh,
    "elu": torch.nn.functional.elu,
    "leaky_relu": torch.nn.functional.leaky_relu,
    "silu": torch.nn.functional.silu,
    "gelu": torch.nn.functional.gelu,
}


def deterministic_actions(
    layout: list, flat: np.ndarray, obs: np.ndarray, activation: str
) -> np.ndarray:
    """The actor's deterministic action (N, act) at obs (N, obs) from its flat weights.

    layout: [[name, shape], ...] of ``actor.named_parameters()``; the mean path is SAC's
    ``latent_pi`` and ``mu`` layers or TD3/DDPG's ``mu`` stack, the activation after every
    layer but the last, tanh at the end (SB3's squashing).
    """
    params, i = {}, 0
    for name, shape in layout:
        n = int(np.prod(shape))
        params[name] = torch.as_tensor(np.asarray(flat[i : i + n], np.float64).reshape(shape))
        i += n
    layers = [
        name[: -len(".weight")]
        for name, _ in layout
        if name.endswith(".weight") and name.split(".")[0] in ("latent_pi", "mu")
    ]
    if not layers:
        raise CriticLandscapeError("actor_layout has no latent_pi / mu layers (SB3 SAC, TD3, DDPG)")
    h = torch.as_tensor(np.asarray(obs, np.float64))
    act = _ACTS[activation]
    for k, name in enumerate(layers):
        bias = params.get(f"{name}.bias")
        h = h @ params[f"{name}.weight"].T + (0.0 if bias is None else bias)
        if k < len(layers) - 1:
            h = act(h)
    return torch.tanh(h).numpy()


class HeadsField:
    """The off-policy field g(w) (P,) of H heads with joint weights w (H * P_head,), torch float64."""

    def __init__(
        self,
        spec: StackSpec,
        x: np.ndarray,
        next_x: np.ndarray,
        target: np.ndarray,
        done: np.ndarray,
        gamma: float,
        target_weights: np.ndarray,
    ) -> None:
        self.spec, self.heads = spec.head(), spec.heads
        self.module = torch_module(self.spec, torch.float64)
        self.shapes = [p.shape for p in self.module.parameters()]
        self.names = [n for n, _ in self.module.named_parameters()]
        self.x = torch.as_tensor(x, dtype=torch.float64)
        self.next_x = torch.as_tensor(next_x, dtype=torch.float64)
        self.not_done = torch.as_tensor(1.0 - np.asarray(done, np.float64))
        self.gamma = float(gamma)
        wt = torch.as_tensor(np.asarray(target_weights, np.float64))
        with torch.no_grad():
            base = self._min_next(wt)
        self.y0 = (
            torch.as_tensor(np.asarray(target, np.float64)) - self.gamma * self.not_done * base
        )

    def _q(self, w_head: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        params, i = {}, 0
        for name, shape in zip(self.names, self.shapes, strict=True):
            n = int(np.prod(shape))
            params[name] = w_head[i : i + n].reshape(shape)
            i += n
        return torch.func.functional_call(self.module, params, (x,)).reshape(-1)

    def _split(self, w: torch.Tensor) -> list[torch.Tensor]:
        return list(w.reshape(self.heads, -1))

    def _min_next(self, w: torch.Tensor) -> torch.Tensor:
        q = torch.stack([self._q(wj, self.next_x) for wj in self._split(w)])
        return q.min(dim=0).values

    def __call__(self, w: torch.Tensor) -> torch.Tensor:
        y = self.y0 + self.gamma * self.not_done * self._min_next(w)
        n = self.x.shape[0]
        parts = []
        for wj in self._split(w):
            e = self._q(wj, self.x) - y
            # g_j = -(1/N) sum_i e_i grad Q_j(x_i): a vector-Jacobian product, e differentiable
            _, vjp = torch.func.vjp(lambda v: self._q(v, self.x), wj)
            parts.append(-vjp(e)[0] / n)
        return torch.cat(parts)

    def jvp(self, w: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
        """A(w) v: forward-over-reverse."""
        return torch.func.jvp(self, (w,), (v,))[1]


def arnoldi_extremes(
    matvec: Callable[[np.ndarray], np.ndarray],
    n: int,
    k: int,
    which: str,
    tol: float,
    v0: np.ndarray,
) -> np.ndarray:
    """The k eigenvalues at ``which`` (ARPACK's LM, LR, ...) of the n x n operator ``matvec``,
    to ``tol``, in at most ARNOLDI_MAXITER restarts; a call that does not converge keeps the
    ones that did (possibly none)."""
    op = LinearOperator((n, n), matvec=matvec, dtype=np.float64)
    try:
        got = eigs(
            op, k=k, which=which, v0=v0, tol=tol, maxiter=ARNOLDI_MAXITER,
            return_eigenvectors=False,
        )  # fmt: skip
    except ArpackNoConvergence as exc:
        got = exc.eigenvalues
    return np.asarray(got, np.complex128)


def arnoldi_eigenvalues(
    field: HeadsField, w: np.ndarray, k: int = ARNOLDI_K, seed: int = 0
) -> np.ndarray:
    """The k largest-magnitude eigenvalues of A(w) (to machine precision) and its k rightmost
    (to RIGHTMOST_TOL times the spectral radius), merged, sorted by decreasing real part (dense
    eigvals when the joint space is small)."""
    wt = torch.as_tensor(np.asarray(w, np.float64))
    P = wt.numel()

    def matvec(v: np.ndarray) -> np.ndarray:
        vt = torch.as_tensor(np.asarray(v, np.float64).reshape(-1))
        return field.jvp(wt, vt).detach().numpy()

    if P <= 2 * k + 2:
        A = np.stack([matvec(e) for e in np.eye(P)], axis=1)
        lam = np.linalg.eigvals(A)
    else:
        v0 = np.random.default_rng(seed).standard_normal(P)
        largest = arnoldi_extremes(matvec, P, k, "LM", 0.0, v0)
        rho = float(np.max(np.abs(largest))) if largest.size else 0.0

        def shifted(v: np.ndarray) -> np.ndarray:
            return matvec(v) + rho * np.asarray(v).reshape(-1)

        right = arnoldi_extremes(shifted, P, k, "LR", RIGHTMOST_TOL, v0)
        lam = np.unique(np.round(np.concatenate([largest, right - rho]), 14))
    return lam[np.lexsort((-lam.imag, -lam.real))]


def episode_field(ds: NcData, ep: int, where: str = "run file") -> tuple[HeadsField, np.ndarray]:
    """(the expected-update field on episode ``ep``'s replay batch, the mean heads' weights at
    its end) of an off-policy run; ``ep`` must have a replay batch (offpolicy_episode)."""
    spec, weights = head_trajectory(ds, "mean", where)
    row = int(np.flatnonzero(values_in(ds, "episode") == ep)[0])
    target_w = values_in(ds, "target_critic_weights", ("episode", "critic", "critic_param"))
    actor_w = values_in(ds, "actor_weights", ("episode", ...)).astype(np.float64)
    if str(ds.attrs.get("algorithm", "sac")) != "sac" and "target_actor_weights" in ds:
        actor_w = values_in(ds, "target_actor_weights", ("episode", ...)).astype(np.float64)
    layout = json.loads(ds.attrs["actor_layout"])
    sel = values_in(ds, "replay_episode") == ep
    x = values_in(ds, "replay_critic_input", ("sample", ...))[sel].astype(np.float64)
    next_obs = values_in(ds, "replay_next_obs", ("sample", ...))[sel].astype(np.float64)
    a_next = deterministic_actions(layout, actor_w[row], next_obs, spec.activation)
    field = HeadsField(
        spec,
        x,
        np.hstack([next_obs.reshape(len(x), ds.sizes["obs_dim"]), a_next]),
        values_in(ds, "replay_target")[sel],
        values_in(ds, "replay_done")[sel],
        float(ds.attrs["gamma"]),
        target_w[row].reshape(-1).astype(np.float64),
    )
    return field, weights[row]


def offpolicy_td_spectrum_data(run_path: str | Path, episode: Any, form: str | None) -> NcData:
    """The TD spectrum of an off-policy run at each episode with a replay batch (``all``) or at
    one (final, mid, N)."""
    where = f"off-policy run file {run_path}"
    if form not in (None, "replay"):
        raise CriticLandscapeError(
            f"{where}: form {form!r} is not the run's critic update (an off-policy run's is 'replay')"
        )
    ds = read_file(run_path, "offpolicy_run")
    with_batch = sorted({int(e) for e in values_in(ds, "replay_episode")})
    episodes = with_batch if episode == "all" else [offpolicy_episode(ds, episode, where)]
    all_eps = values_in(ds, "episode")
    algo = str(ds.attrs.get("algorithm", "sac"))
    settings = json.loads(ds.attrs["config"]) if "config" in ds.attrs else {}
    lr = float(settings.get("learning_rate", np.nan))
    gamma = float(ds.attrs["gamma"])
    rows_out: list[np.ndarray] = []
    for ep in episodes:
        field, w = episode_field(ds, ep, where)
        if np.all(np.isfinite(w)):
            rows_out.append(arnoldi_eigenvalues(field, w))
        else:
            rows_out.append(np.array([np.nan + 0j]))
    K = max(r.size for r in rows_out)
    lam = np.full((len(episodes), K), np.nan + 0j)
    for i, r in enumerate(rows_out):
        lam[i, : r.size] = r
    with np.errstate(invalid="ignore"):
        abscissa = np.nanmax(lam.real, axis=1)
        biggest = np.nanmax(np.abs(lam), axis=1)
        radius = np.nanmax(np.abs(1.0 + lr * lam), axis=1)
    out = NcData()
    out.add("episode", *declared("td_spectrum", "episode", np.asarray(episodes, np.int64)), coord=True)  # fmt: skip
    out.add("eigen", *declared("td_spectrum", "eigen", np.arange(K), long_name="computed eigenvalue, by decreasing real part"), coord=True)  # fmt: skip
    out.add("eigenvalue_real", *declared("td_spectrum", "eigenvalue_real", lam.real, long_name="real part of the computed eigenvalues of A (Arnoldi: rightmost and largest |lambda|)"))  # fmt: skip
    out.add("eigenvalue_imag", *declared("td_spectrum", "eigenvalue_imag", lam.imag, long_name="imaginary part of the computed eigenvalues of A"))  # fmt: skip
    out.add(
        "spectral_abscissa",
        *declared("td_spectrum", "spectral_abscissa", abscissa, long_name="max Re(lambda) of A"),
    )
    out.add("step_spectral_radius", *declared("td_spectrum", "step_spectral_radius", radius, long_name="max |1 + lr lambda| over the computed eigenvalues, lr the run's learning rate"))  # fmt: skip
    out.add("spectral_radius", *declared("td_spectrum", "spectral_radius", biggest))
    with np.errstate(invalid="ignore", divide="ignore"):
        out.add("relative_abscissa", *declared("td_spectrum", "relative_abscissa", abscissa / biggest))  # fmt: skip
    out.attrs.update(
        {
            "form": "replay",
            "algorithm": algo,
            "heads": json.dumps(head_names(ds)),
            "batch": "the episode's replay batch (CriticRecorder), targets recomputed from the live heads",
            "n_samples": int(field.x.shape[0]),
            "gamma": gamma,
            "arnoldi_k": ARNOLDI_K,
            "rightmost_tolerance": RIGHTMOST_TOL,
            "system": ds.attrs.get("system", ds.attrs.get("env_id", "unknown")),
            "seed": int(ds.attrs.get("seed", -1)),
            "diverged": int(ds.attrs.get("diverged", 0)),
            "final_episode": int(ds.attrs.get("final_episode", all_eps.max())),
            "episode_request": str(episode),
            "run_file": str(run_path),
            "field": (
                "g_j(w) = -(1/N) sum_i (Q_wj(s_i, a_i) - y_i(w)) grad Q_wj, y_i(w) = y_i + gamma"
                " (1 - done_i) (min_k Q_wk(s'_i, a'_i) - min_k Q_targ,k(s'_i, a'_i)), a' the"
                " policy's deterministic action at s'"
            ),
        }
    )
    # The outcome of a pipeline run is its frozen policy's evaluation (sb3.training); a file
    # recorded without one has no outcome to state.
    if "eval_converged" in ds.attrs:
        out.attrs["success"] = int(ds.attrs["eval_converged"])
    return out
