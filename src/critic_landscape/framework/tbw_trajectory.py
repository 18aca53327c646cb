"""The time-Bellman-weights trajectory: actor weights, TD error and critic updates over training time.

Liu, Guo, Gill (arXiv 2603.14600) follow a run along three axes at once: training time, the
Bellman (TD) error and the actor weights on the actor landscape's plane. Per recorded step
(dimension ``step``, ordered by episode then step) the file holds the step's time, its signed TD
error ``record_td_error``, the squared norm of its critic update ``record_critic_update_sq``
and the plane coordinates of ``record_actor_weights``; per episode (dimension ``episode``) the
episode-end actor weights' coordinates and the RMS and maximum |e| = sqrt(2 critic_loss) of
its steps. Both, because per-step weights exist only in recorded episodes while the episode
ends cover the whole run.

Numpy and netCDF4 only: the run and record files are read with :mod:`critic_landscape.files.ncfile`.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.files.io import json_attr
from critic_landscape.files.ncfile import NcData, values_in
from critic_landscape.files.runs import (
    RUN_LANDSCAPE_VARIABLES,
    episode_weights,
    read_run,
    resolve_episode,
)
from critic_landscape.files.variables import TRAJECTORY_VARIABLES, declared
from critic_landscape.landscape.batch import critic_update_of
from critic_landscape.landscape.projection import PROJECTIONS, Plane, project
from critic_landscape.settings.checks import finite_real, whole_number

if TYPE_CHECKING:
    import xarray as xr

# The per-step record variables of the framework (written by the trainer in every recorded
# episode, merged from record files like the other record_* variables).
STEP_RECORDS = ("record_actor_weights", "record_td_error", "record_critic_update_sq")
# What a trajectory reads of a run beyond the recorded steps.
TRAJECTORY_RUN_VARIABLES = ("actor_weights", "episode_length", "critic_loss", "step_episode")
# The file kind trajectory_data assembles (its declared variables: files.contracts).
KIND = "trajectory"


def check_step_records(ds: NcData | xr.Dataset, where: str = "run") -> None:
    """Raise, naming them, unless the run holds the per-step record variables STEP_RECORDS."""
    missing = [name for name in STEP_RECORDS if name not in ds.variables]
    if missing:
        raise CriticLandscapeError(
            f"{where} lacks the per-step record variable(s) {', '.join(missing)} (a run file "
            "written before they existed: train the run again, or record its episodes again)"
        )


def read_run_steps(
    run_path: str | Path, records: Sequence[str | Path] = (), variables: Sequence[str] = ()
) -> NcData:
    """:func:`~critic_landscape.landscape.run_landscape.read_run` with ``variables`` (e.g.
    TRAJECTORY_RUN_VARIABLES) too, in one pass; the per-step records are checked (named if
    missing)."""
    ds = read_run(run_path, records, (*RUN_LANDSCAPE_VARIABLES, *variables))
    check_step_records(ds, f"run file {run_path}")
    return ds


def dt_of(ds: NcData | xr.Dataset, where: str = "run") -> float:
    """The run's time step dt (s), from its ``config`` attribute."""
    config = json_attr(ds, "config") if "config" in ds.attrs else None
    if not isinstance(config, dict) or "dt" not in config:
        raise CriticLandscapeError(f"{where}: no dt in the 'config' attribute")
    dt = finite_real(config["dt"], f"{where}: dt", above=0)
    return dt


def record_order(ds: NcData | xr.Dataset) -> np.ndarray:
    """Indices of the recorded steps ordered by episode, then step (stable)."""
    return np.lexsort((values_in(ds, "record_t"), values_in(ds, "record_episode")))


def episode_offsets(ds: NcData | xr.Dataset, where: str = "run") -> tuple[np.ndarray, np.ndarray]:
    """(episodes (E,), training steps before each episode (E,)), from ``episode_length``."""
    episodes = values_in(ds, "episode").astype(np.int64)
    lengths = values_in(ds, "episode_length").astype(np.int64)
    if lengths.shape != episodes.shape or np.any(np.diff(episodes) <= 0) or np.any(lengths < 0):
        raise CriticLandscapeError(
            f"{where}: episode and episode_length must be increasing episodes and step counts"
        )
    return episodes, np.cumsum(lengths) - lengths


def episode_td_stats(
    ds: NcData | xr.Dataset, episodes: np.ndarray, where: str = "run"
) -> tuple[np.ndarray, np.ndarray]:
    """(RMS, max) over each episode's training steps of |e| = sqrt(2 critic_loss); NaN if none.

    NaN losses (a step whose new state was not finite) are left out; an infinite one (a
    diverging step's loss past float32's range, as the run file stores it) makes both inf.
    """
    loss = values_in(ds, "critic_loss").astype(np.float64)
    step_episode = values_in(ds, "step_episode").astype(np.int64)
    lengths = values_in(ds, "episode_length").astype(np.int64)
    if loss.shape != step_episode.shape or loss.size != int(lengths.sum()):
        raise CriticLandscapeError(
            f"{where}: critic_loss ({loss.size} steps), step_episode ({step_episode.size}) and "
            f"episode_length (sum {int(lengths.sum())}) disagree"
        )
    index = np.searchsorted(episodes, step_episode)
    index = np.clip(index, 0, episodes.size - 1)
    if not np.array_equal(episodes[index], step_episode):
        raise CriticLandscapeError(f"{where}: step_episode names episodes the run does not have")
    ok = ~np.isnan(loss)
    count = np.bincount(index[ok], minlength=episodes.size)
    sq = np.bincount(index[ok], weights=2.0 * loss[ok], minlength=episodes.size)
    with np.errstate(invalid="ignore", divide="ignore"):
        rms = np.where(count > 0, np.sqrt(sq / np.maximum(count, 1)), np.nan)
    worst = np.full(episodes.size, -np.inf)
    np.maximum.at(worst, index[ok], loss[ok])
    td_max = np.where(count > 0, np.sqrt(2.0 * np.maximum(worst, 0.0)), np.nan)
    return rms, td_max


def trajectory_data(
    run: NcData | xr.Dataset, plane: Plane, reference_episode: int, where: str = "run"
) -> NcData:
    """The trajectory of a run (read with its records) on the actor plane ``plane``.

    run: what :func:`read_run_steps` returns (with TRAJECTORY_RUN_VARIABLES), or an xarray
    run with its records. plane: through actor weight space (actor_param), e.g. the actor
    landscape's. reference_episode: the episode the plane is centred on (an attribute).
    """
    check_step_records(run, where)
    missing = [
        n
        for n in (*TRAJECTORY_RUN_VARIABLES, "episode", "record_episode", "record_t")
        if n not in run.variables
    ]
    if missing:
        raise CriticLandscapeError(f"{where} lacks {', '.join(missing)}")
    whole_number(reference_episode, "reference_episode", None, what="an episode number")
    dt = dt_of(run, where)
    episodes, before = episode_offsets(run, where)
    if int(reference_episode) not in set(episodes.tolist()):
        raise CriticLandscapeError(f"{where}: episode {reference_episode} is not in the run")
    actor_end = values_in(run, "actor_weights", ("episode", ...)).astype(np.float64)
    order = record_order(run)
    weights = values_in(run, "record_actor_weights", ("record", ...))[order].astype(np.float64)
    for name, w in (("actor_weights", actor_end), ("record_actor_weights", weights)):
        if w.ndim != 2 or w.shape[1] != plane.n_params:
            raise CriticLandscapeError(
                f"{where}: {name} has {w.shape[1:]} weights per row, the plane {plane.n_params}"
            )
    rec_ep = values_in(run, "record_episode")[order].astype(np.int64)
    rec_t = values_in(run, "record_t")[order].astype(np.int64)
    index = np.clip(np.searchsorted(episodes, rec_ep), 0, episodes.size - 1)
    lengths = values_in(run, "episode_length").astype(np.int64)
    if (
        not np.array_equal(episodes[index], rec_ep)
        or np.any(rec_t < 0)
        or np.any(rec_t >= lengths[index])
    ):
        raise CriticLandscapeError(
            f"{where}: recorded steps (record_episode, record_t) outside the run's episodes"
        )
    step_index = before[index] + rec_t
    alpha, beta, distance = project(plane, weights)
    ep_alpha, ep_beta, ep_distance = project(plane, actor_end)
    td_rms, td_max = episode_td_stats(run, episodes, where)
    arrays = {
        "episode": episodes,
        "actor_param": np.arange(plane.n_params),
        "step_episode": rec_ep,
        "step_t": rec_t,
        "step_index": step_index,
        "step_time": (step_index + 1) * dt,
        "td_error": values_in(run, "record_td_error")[order].astype(np.float64),
        "critic_update_sq": values_in(run, "record_critic_update_sq")[order].astype(np.float64),
        "alpha": alpha,
        "beta": beta,
        "distance": distance,
        "episode_alpha": ep_alpha,
        "episode_beta": ep_beta,
        "episode_distance": ep_distance,
        "episode_time": (before + lengths) * dt,
        "episode_td_rms": td_rms,
        "episode_td_max": td_max,
        "episode_length": lengths,
        "episode_recorded": np.isin(episodes, rec_ep).astype(np.int8),
        "direction": plane.directions,
        "center": plane.center,
    }
    return assemble_trajectory(run, plane, int(reference_episode), arrays, dt, where)


# Extra attributes of the trajectory file's declared variables.
_TRAJECTORY_EXTRAS = {
    "step_time": {"formula": "(steps of earlier episodes + step_t + 1) * dt"},
    "episode_td_rms": {"formula": "sqrt(mean_t 2 critic_loss_t), NaN steps left out"},
    "episode_recorded": {"flag_values": [0, 1]},
}


def assemble_trajectory(
    run: NcData | xr.Dataset,
    plane: Plane,
    reference_episode: int,
    arrays: dict[str, np.ndarray],
    dt: float,
    where: str,
) -> NcData:
    """The trajectory file's dataset from its computed arrays (every declared variable of
    files.contracts.TRAJECTORY_VARIABLES, in its order) and the run's identity attributes."""
    out = NcData()
    for name in TRAJECTORY_VARIABLES:
        dims, values, attrs = declared(KIND, name, arrays[name], **_TRAJECTORY_EXTRAS.get(name, {}))
        out.add(name, dims, values, attrs, coord=name in ("episode", "actor_param"))
        if name == "episode":
            out.add(
                "axis", ("axis",), np.array(["alpha", "beta"]), {"long_name": "plane axis"},
                coord=True,
            )  # fmt: skip
    rec_ep, episodes = arrays["step_episode"], arrays["episode"]
    evr = plane.explained_variance_ratio
    out.attrs.update(
        {
            "projection": plane.kind,
            "reference_episode": int(reference_episode),
            "system": run.attrs.get("system", "unknown"),
            "model": run.attrs.get("model", "unknown"),
            "seed": int(run.attrs.get("seed", -1)),
            "dt": dt,
            "explained_variance_ratio": None if evr is None else [float(v) for v in evr],
            "direction_seed": -1 if plane.seed is None else int(plane.seed),
            "directions_orthonormal": int(plane.orthonormal),
            "critic_update": critic_update_of(run, where),
            "recorded_episodes": json.dumps(np.unique(rec_ep).tolist()),
            "final_episode": int(run.attrs.get("final_episode", episodes.max())),
            "n_steps": int(rec_ep.size),
            **{k: v for k, v in plane.info.items()},
        }
    )
    if "actor_spec" in run.attrs:
        out.attrs["actor_spec"] = run.attrs["actor_spec"]
    return out


def trajectory_data_from_run_file(
    run_path: str | Path,
    episode: Any = "final",
    projection: str = "pca",
    seed: int = 0,
    records: Sequence[str | Path] = (),
) -> NcData:
    """The trajectory of a run file on the actor plane of ``episode`` (final, mid or a number).

    The plane is the actor landscape's (``landscape.actor.make_actor_plane``): pca of the
    episode-end actor weights, random or filter directions (seeded), centred at the episode's
    end actor weights. records: record files whose episodes are added to the run's.
    """
    if not isinstance(projection, str) or projection not in PROJECTIONS:
        raise CriticLandscapeError(
            f"unknown projection {projection!r} (known: {', '.join(PROJECTIONS)})"
        )
    whole_number(seed, "seed")
    # The actor plane is the actor landscape's; imported here, on the path that needs it.
    from critic_landscape.framework.actor_landscape import make_actor_plane

    ds = read_run_steps(run_path, records, TRAJECTORY_RUN_VARIABLES)
    where = f"run file {run_path}"
    ep = resolve_episode(ds, episode, where)
    spec, weights, center = episode_weights(ds, "actor", ep, where)
    plane = make_actor_plane(projection, spec, center, weights, seed)
    out = trajectory_data(ds, plane, ep, where)
    out.attrs.update({"reference_episode_label": str(episode), "run_file": str(run_path)})
    return out
