"""The closed-loop file (kind ``closed_loop``) of a run file's episodes: each episode's frozen
actor run from the seeded spread (:mod:`.starts`) and linearised (:mod:`.measure`); the file
I/O edge of the room. Refusals (not an ADHDP run file, an episode that was not recorded, a bad
option) come before any rollout."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.closed_loop.measure import (
    CONFIDENCE,
    LQR_Q_WEIGHT,
    LQR_R_WEIGHT,
    TRANSIENT_SHARE,
    episode_closed_loop,
    lqr_yardstick,
    pd_gain,
    spacecraft_loop,
)
from critic_landscape.closed_loop.starts import (
    CLOSED_LOOP_DEFAULTS,
    TARGET_TOLERANCE,
    initial_states,
)
from critic_landscape.envs.systems import ACTION_DIM, STATE_DIM, STATE_NAMES, STATE_UNITS
from critic_landscape.files.contracts import spec_from_attrs
from critic_landscape.files.ncfile import NcData, file_kind, values_in
from critic_landscape.files.runs import episode_number, read_run
from critic_landscape.files.variables import declared
from critic_landscape.settings.checks import whole_number

# What the closed-loop study reads of a run file besides its attributes.
CLOSED_LOOP_RUN_VARIABLES = ("episode", "actor_weights")
INTERVAL_METHOD = "Wilson score interval (scipy.stats.binomtest(...).proportion_ci)"


def read_actor_run(path: str | Path) -> NcData:
    """The episodes and actor weights of an ADHDP run file; any other file refused by name."""
    if file_kind(path, "run file") == "offpolicy_run":
        raise CriticLandscapeError(
            f"{path} is an off-policy run file: closed-loop takes ADHDP run files only (the "
            "rollouts evaluate the ADHDP actor's flat layout on the project's own simulator)"
        )
    return read_run(path, variables=CLOSED_LOOP_RUN_VARIABLES, required=CLOSED_LOOP_RUN_VARIABLES)


def select_episodes(run: NcData, episode: Any, where: str) -> list[int]:
    """``all`` (every episode of the run), ``final``, ``mid``, a number or a list of these, as
    sorted distinct episode numbers; an episode whose actor the run did not record is refused
    by name."""
    have = [int(e) for e in values_in(run, "episode")]
    if not isinstance(episode, (list, tuple)) and str(episode).strip() == "all":
        return have
    out = set()
    for e in episode if isinstance(episode, (list, tuple)) else [episode]:
        ep = episode_number(run, e, where)
        if ep not in have:
            raise CriticLandscapeError(
                f"{where}: episode {ep} was not recorded (the run holds the actors of episodes "
                f"{have[0]}..{have[-1]})"
            )
        out.add(ep)
    if not out:
        raise CriticLandscapeError(f"{where}: no episode asked for")
    return sorted(out)


def closed_loop_data(
    settings: Mapping[str, Any], spec: MLPSpec, episodes: list[int], weights: np.ndarray,
    x0: np.ndarray, horizon: int,
) -> xr.Dataset:  # fmt: skip
    """The closed-loop dataset of ``episodes`` with actor weights (len(episodes), n_params);
    an episode whose weights are not finite (a diverged run's last) gets NaN and -1 entries."""
    model = settings["model"]
    sd, ad, n = STATE_DIM[model], ACTION_DIM[model], x0.shape[0]
    E = len(episodes)
    kept = np.zeros((E, n), dtype=np.int8)
    failed_at = np.full((E, n), -1, dtype=np.int64)
    per = {k: np.full(E, np.nan) for k in ("share", "low", "high", "residual", "radius",
                                          "difference", "theta", "x")}  # fmt: skip
    n_kept = np.zeros(E, dtype=np.int64)
    found = np.zeros(E, dtype=np.int8)
    x_star = np.full((E, sd), np.nan)
    eig = np.full((E, sd), np.nan + 0j)
    skipped = []
    for i, (ep, w) in enumerate(zip(episodes, weights, strict=True)):
        if not np.all(np.isfinite(w)):
            skipped.append(ep)
            continue
        out = episode_closed_loop(settings, spec, w, x0, horizon)
        roa = out["roa"]
        kept[i], failed_at[i], n_kept[i] = roa["kept"], roa["failed_at"], roa["successes"]
        per["share"][i], per["low"][i], per["high"][i] = roa["share"], roa["low"], roa["high"]
        if out["cycle"] is not None:
            per["theta"][i], per["x"][i] = out["cycle"]["theta"], out["cycle"]["x"]
        if out["loop"] is not None:
            loop = out["loop"]
            found[i], x_star[i], per["residual"][i] = (
                loop["found"],
                loop["fixed_point"],
                loop["residual"],
            )
            per["radius"][i], per["difference"][i], eig[i] = (
                loop["spectral_radius"],
                loop["difference"],
                loop["eigenvalues"],
            )
    units = ", ".join(STATE_UNITS[model])
    v = {
        "initial_state": declared("closed_loop", "initial_state", x0),
        "start_kept": declared("closed_loop", "start_kept", kept),
        "start_failed_at": declared("closed_loop", "start_failed_at", failed_at),
        "roa_share": declared("closed_loop", "roa_share", per["share"]),
        "roa_low": declared("closed_loop", "roa_low", per["low"]),
        "roa_high": declared("closed_loop", "roa_high", per["high"]),
        "roa_starts": declared("closed_loop", "roa_starts", np.full(E, n, dtype=np.int64)),
        "roa_kept": declared("closed_loop", "roa_kept", n_kept),
        "fixed_point_found": declared("closed_loop", "fixed_point_found", found),
        "fixed_point": declared("closed_loop", "fixed_point", x_star),
        "fixed_point_residual": declared("closed_loop", "fixed_point_residual", per["residual"]),
        "spectral_radius": declared("closed_loop", "spectral_radius", per["radius"]),
        "eigenvalue_real": declared("closed_loop", "eigenvalue_real", eig.real),
        "eigenvalue_imag": declared("closed_loop", "eigenvalue_imag", eig.imag),
        "jacobian_difference": declared("closed_loop", "jacobian_difference", per["difference"]),
        "limit_cycle_theta_amplitude": declared(
            "closed_loop", "limit_cycle_theta_amplitude", per["theta"]
        ),  # fmt: skip
        "limit_cycle_x_amplitude": declared("closed_loop", "limit_cycle_x_amplitude", per["x"]),
    }
    attrs: dict[str, Any] = {
        "model": model,
        "starts": n,
        "horizon": int(horizon),
        "dt": float(settings["dt"]),
        "confidence": CONFIDENCE,
        "interval_method": INTERVAL_METHOD,
        "state_units_list": units,
        "non_finite_episodes": json.dumps(skipped),
    }
    if model == "spacecraft":
        attrs.update(_spacecraft_yardsticks(settings, v))
    else:
        attrs["transient_share"] = TRANSIENT_SHARE
        attrs["linearisation"] = (
            "none: the bang-bang force (the sign of the actor output) and the cart's Coulomb "
            "friction make the loop non-smooth, so it has no Jacobian; a converged policy "
            "chatters in a limit cycle about the upright, whose amplitude is reported instead"
        )
    coords = {
        "episode": declared("closed_loop", "episode", np.asarray(episodes, dtype=np.int64)),
        "start": declared("closed_loop", "start", np.arange(n)),
        "state_dim": declared("closed_loop", "state_dim", STATE_NAMES[model]),
        "action_dim": declared("closed_loop", "action_dim", _action_names(model, ad)),
        "eigen": declared("closed_loop", "eigen", np.arange(sd)),
        "state_units": declared("closed_loop", "state_units", STATE_UNITS[model]),
    }
    return xr.Dataset(v, coords=coords, attrs=attrs)


def _action_names(model: str, ad: int) -> list[str]:
    return ["force"] if model == "cartpole" else [f"M{i + 1}" for i in range(ad)]


def _spacecraft_yardsticks(settings: Mapping[str, Any], v: dict) -> dict[str, Any]:
    """The LQR yardstick's variables (added to v) and attributes, and the PD baseline's loop."""
    lqr = lqr_yardstick(settings)
    v["lqr_gain"] = declared("closed_loop", "lqr_gain", lqr["gain"])
    v["lqr_eigenvalue_real"] = declared("closed_loop", "lqr_eigenvalue_real", lqr["eigenvalues"].real)  # fmt: skip
    v["lqr_eigenvalue_imag"] = declared("closed_loop", "lqr_eigenvalue_imag", lqr["eigenvalues"].imag)  # fmt: skip
    K = pd_gain(settings)
    pd = spacecraft_loop(settings, lambda x: -K @ x, lambda x: -K)
    return {
        "target_tolerance": TARGET_TOLERANCE,
        "lqr_spectral_radius": lqr["spectral_radius"],
        "lqr_q": f"{LQR_Q_WEIGHT} I (6 x 6)",
        "lqr_r": f"{LQR_R_WEIGHT} I (3 x 3), torque in N m",
        "pd_spectral_radius": pd["spectral_radius"],
    }


def closed_loop_data_from_run_file(
    run_path: str | Path, episode: Any = "final", horizon: int | None = None,
    starts: int | None = None, spread: float | None = None, seed: int | None = None,
) -> xr.Dataset:  # fmt: skip
    """The closed-loop dataset of a run file's ``episode`` (``all``, ``final``, ``mid``, a
    number or a list of these; one episode whose actor weights are not finite is refused, ``all`` gives such
    episodes NaN rows); horizon (steps; default the run's ``eval_horizon``), starts, spread and seed
    default to :data:`CLOSED_LOOP_DEFAULTS` of the run's model."""
    where = str(run_path)
    run = read_actor_run(run_path)
    try:
        settings = json.loads(run.attrs["config"])
    except KeyError:
        raise CriticLandscapeError(f"{where}: attribute 'config' missing") from None
    spec = spec_from_attrs(run.attrs, "actor_spec", where)
    chosen = select_episodes(run, episode, where)
    defaults = CLOSED_LOOP_DEFAULTS[settings["model"]]
    H = whole_number(settings["eval_horizon"] if horizon is None else horizon, "--horizon", 1)
    x0 = initial_states(
        settings,
        defaults["starts"] if starts is None else starts,
        defaults["spread"] if spread is None else spread,
        defaults["seed"] if seed is None else seed,
    )
    all_eps = values_in(run, "episode")
    w = values_in(run, "actor_weights", ("episode", ...)).astype(np.float64)
    rows = [int(np.flatnonzero(all_eps == ep)[0]) for ep in chosen]
    if len(rows) == 1 and not np.all(np.isfinite(w[rows[0]])):
        raise CriticLandscapeError(
            f"{where}: the actor weights of episode {chosen[0]} are not finite (diverged run)"
        )
    ds = closed_loop_data(settings, spec, chosen, w[rows], x0, H)
    ds.attrs.update({
        "system": str(run.attrs.get("system", settings["model"])),
        "seed": int(run.attrs.get("seed", -1)),
        "diverged": int(run.attrs.get("diverged", 0)),
        "spread": float(defaults["spread"] if spread is None else spread),
        "start_seed": int(defaults["seed"] if seed is None else seed),
        "actor_spec": json.dumps(spec.to_dict()),
        "config": run.attrs["config"],
    })  # fmt: skip
    return ds
