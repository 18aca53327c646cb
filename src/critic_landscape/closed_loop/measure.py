"""One episode's frozen actor in closed loop with its plant: the region-of-attraction share
over the starts, the spacecraft's linearisation at its fixed point, the cart-pole's limit
cycle. Arrays in, dicts of arrays out; the run file is read in :mod:`.closed_loop_file`."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from critic_landscape.adhdp.kernels import MODEL_IDS
from critic_landscape.adhdp.networks import MLPSpec, forward
from critic_landscape.closed_loop.derivatives import (
    actor_jacobian,
    spacecraft_period,
    spacecraft_period_jacobian,
    spacecraft_step_jacobian,
)
from critic_landscape.closed_loop.linearise import (
    central_difference_jacobian,
    closed_loop_jacobian,
    closed_loop_map,
    fixed_point,
    lqr_gain,
    spectrum,
)
from critic_landscape.closed_loop.rollouts import (
    ACTOR,
    LINEAR,
    actor_layout,
    batch_rollouts,
    trajectory,
)
from critic_landscape.closed_loop.starts import TARGET_TOLERANCE
from critic_landscape.envs.systems import (
    ACTION_DIM,
    SC_KD,
    SC_KP,
    SC_TSCALE,
    STATE_DIM,
    initial_state,
    network_input_scale,
    spacecraft_failed,
    system_params,
)

CONFIDENCE = 0.95  # of the Wilson interval of the share
# The limit cycle is read off the nominal start's last (1 - TRANSIENT_SHARE) of the horizon.
TRANSIENT_SHARE = 0.5
# The LQR yardstick's stage cost x'Qx + M'RM, M in N m: Q = I (6), R = I (3).
LQR_Q_WEIGHT, LQR_R_WEIGHT = 1.0, 1.0


class Policy(NamedTuple):
    """What the rollout kernels need of a policy (:mod:`.rollouts`): its mode (ACTOR or LINEAR),
    the actor's flat weights and layout, the linear law's gain (action_dim, state_dim)."""

    mode: int
    w: np.ndarray
    layout: np.ndarray
    gain: np.ndarray


def actor_law(settings: Mapping[str, Any], spec: MLPSpec, w: np.ndarray) -> Policy:
    """The frozen actor with flat weights w (n_params,)."""
    model = settings["model"]
    dummy = np.zeros((ACTION_DIM[model], STATE_DIM[model]))
    return Policy(ACTOR, np.ascontiguousarray(w, dtype=np.float64), actor_layout(spec), dummy)


def linear_law(gain: np.ndarray) -> Policy:
    """The law a = -gain @ x (gain (action_dim, state_dim), physical units)."""
    gain = np.ascontiguousarray(gain, dtype=np.float64)
    return Policy(LINEAR, np.zeros(1), np.zeros(6, dtype=np.int64), gain)


def pd_gain(settings: Mapping[str, Any]) -> np.ndarray:
    """The spacecraft PD baseline's M = -Kp theta - Kd omega as a gain [Kp I, Kd I] (3, 6)."""
    p = system_params(settings)
    return np.hstack([p[SC_KP] * np.eye(3), p[SC_KD] * np.eye(3)])


def wilson_interval(successes: int, n: int) -> tuple[float, float]:
    """The Wilson score interval (CONFIDENCE) of a binomial share (scipy.stats.binomtest)."""
    from scipy.stats import binomtest

    ci = binomtest(int(successes), int(n)).proportion_ci(CONFIDENCE, method="wilson")
    return float(ci.low), float(ci.high)


def region_of_attraction(
    settings: Mapping[str, Any], policy: Policy, x0: np.ndarray, horizon: int
) -> dict[str, Any]:
    """Each start of x0 (n, state_dim) run for ``horizon`` steps: ``kept`` (n,) 1 if it stayed
    within the limits (cart-pole) or also ended with every |theta_i| <= TARGET_TOLERANCE
    (spacecraft); the share, its Wilson interval, ``failed_at`` (n,)."""
    model = settings["model"]
    mode, w, layout, gain = policy
    failed_at, final = batch_rollouts(
        np.ascontiguousarray(x0, dtype=np.float64), int(horizon), mode, w, layout,
        network_input_scale(settings), gain, MODEL_IDS[model], system_params(settings),
    )  # fmt: skip
    kept = failed_at < 0
    if model == "spacecraft":
        kept &= np.max(np.abs(final[:, :3]), axis=1) <= TARGET_TOLERANCE
    n, k = kept.size, int(kept.sum())
    low, high = wilson_interval(k, n)
    return {"kept": kept.astype(np.int8), "share": k / n, "low": low, "high": high,
            "successes": k, "failed_at": failed_at}  # fmt: skip


def limit_cycle(settings: Mapping[str, Any], policy: Policy, horizon: int) -> dict[str, float]:
    """The cart-pole relay loop's chatter from the nominal start: half the peak-to-peak range of
    theta [rad] and x [m] over the last (1 - TRANSIENT_SHARE) of ``horizon`` steps (NaN if the
    pole fell)."""
    mode, w, layout, gain = policy
    states, failed_at = trajectory(
        initial_state(settings), int(horizon), mode, w, layout, network_input_scale(settings),
        gain, MODEL_IDS["cartpole"], system_params(settings),
    )  # fmt: skip
    if failed_at >= 0:
        return {"theta": float("nan"), "x": float("nan")}
    tail = states[int(TRANSIENT_SHARE * horizon) :]
    half = 0.5 * (tail.max(axis=0) - tail.min(axis=0))
    return {"theta": float(half[0]), "x": float(half[2])}


def spacecraft_loop(
    settings: Mapping[str, Any], policy_fn, policy_jac, substeps: int = 1
) -> dict[str, Any]:
    """The spacecraft loop with the torque law ``policy_fn(x)`` [N m] and its Jacobian
    ``policy_jac(x)`` (3, 6), the torque held over ``substeps`` RK4 steps (1: the ADHDP
    simulator; a gymnasium environment's control period): fixed point from the target (x = 0),
    DF there in closed form and by central differences, its eigenvalues and spectral radius
    (NaN where none is found within tolerance and the state limits)."""
    p = system_params(settings)
    plant = lambda x, M: spacecraft_period(x, M, p, substeps)  # noqa: E731
    plant_jac = lambda x, M: spacecraft_period_jacobian(x, M, p, substeps)  # noqa: E731
    F = closed_loop_map(plant, policy_fn)
    DF = lambda x: closed_loop_jacobian(plant_jac, policy_fn, policy_jac, x)  # noqa: E731
    x_star, found, residual = fixed_point(F, DF, np.zeros(6))
    # a root beyond the state limits is no fixed point the loop can sit at
    found = found and not bool(spacecraft_failed(x_star, p))
    nan6 = np.full(6, np.nan)
    out = {"fixed_point": x_star, "found": found, "residual": residual,
           "eigenvalues": nan6 + 0j, "spectral_radius": np.nan, "difference": np.nan}  # fmt: skip
    if found:
        closed = DF(x_star)
        out["difference"] = float(np.max(np.abs(closed - central_difference_jacobian(F, x_star))))
        out["eigenvalues"], out["spectral_radius"] = spectrum(closed)
        out["jacobian"] = closed
    return out


def actor_torque(settings: Mapping[str, Any], spec: MLPSpec, w: np.ndarray):
    """(torque law x -> M [N m], its Jacobian x -> dM/dx (3, 6)) of the frozen actor."""
    scale = network_input_scale(settings)
    ts = system_params(settings)[SC_TSCALE]
    law = lambda x: ts * forward(spec, w, (x / scale)[None, :])[0]  # noqa: E731
    jac = lambda x: ts * actor_jacobian(spec, w, x, scale)  # noqa: E731
    return law, jac


def lqr_yardstick(settings: Mapping[str, Any]) -> dict[str, Any]:
    """The plant's one-step linearisation (A, B) at the target, its LQR gain (Q = LQR_Q_WEIGHT I,
    R = LQR_R_WEIGHT I, torque in N m) and that loop's eigenvalues and spectral radius."""
    p = system_params(settings)
    A, B = spacecraft_step_jacobian(np.zeros(6), np.zeros(3), p)
    K, _ = lqr_gain(A, B, LQR_Q_WEIGHT * np.eye(6), LQR_R_WEIGHT * np.eye(3))
    eig, radius = spectrum(A - B @ K)
    return {"A": A, "B": B, "gain": K, "eigenvalues": eig, "spectral_radius": radius}


def episode_closed_loop(
    settings: Mapping[str, Any], spec: MLPSpec, w: np.ndarray, x0: np.ndarray, horizon: int
) -> dict[str, Any]:
    """Everything of one episode's actor (flat weights w): ``roa`` (region_of_attraction),
    ``loop`` (spacecraft_loop; None for the cart-pole), ``cycle`` (limit_cycle; None for the
    spacecraft)."""
    policy = actor_law(settings, spec, w)
    out: dict[str, Any] = {"roa": region_of_attraction(settings, policy, x0, horizon)}
    if settings["model"] == "cartpole":
        out["loop"], out["cycle"] = None, limit_cycle(settings, policy, horizon)
    else:
        out["loop"], out["cycle"] = (
            spacecraft_loop(settings, *actor_torque(settings, spec, w)),
            None,
        )
    return out
