"""Landscape evolution: a snapshot landscape at every recorded episode on one fixed plane.

Paper Section 4.5 takes mid-training snapshots: the PCA plane is built from the *whole*
trajectory of episode-end critic weights, the grid is re-centred at the snapshot episode's end
weights, and the critic match loss is evaluated with that episode's states and frozen TD targets.
This module does that for every recorded episode (or every ``every``-th of them) and stacks the
frames along a ``snapshot`` dimension, on one common grid, so that they can be compared and
animated.

Frame k (episode e_k, end weights c_k, reference batch B_k of episode e_k with targets frozen at
c_k) holds

    loss[k, i, j] = L_{B_k}(c_k + alpha_i d1 + beta_j d2)

on ONE grid (alpha_i, beta_j) shared by all frames. The coordinates are offsets from each
frame's own centre (the paper's re-centring: "the coordinate of each grid is calculated based on
the distance between that grid and the selected episode-end weight"), so frame k is exactly the
single-snapshot landscape ``landscape_data_from_run_file(run, projection, episode=e_k)`` evaluated on
the common grid. The common half-extents are the largest of the per-frame half-extents that
``landscape_data_from_run_file`` would choose (docs/landscape.md section 1): every frame's grid covers
the whole path, seen from its centre, with the margin. Path coordinates are per frame,
``path_alpha(snapshot, episode)`` = plane coordinates of w_e - c_k.

Only planes fixed by the trajectory qualify (``pca``, ``random``): the ``filter`` and ``hessian``
planes depend on the centre by definition, so they would differ from frame to frame.

The file is read back with ``files.io.open_file(path, "evolution")`` (a snapshot found by
:func:`snapshot_index`) and drawn, frame by frame or as an animated GIF, by
:mod:`critic_landscape.figures.evolution`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.files.contracts import KIND_ATTR, spec_from_attrs
from critic_landscape.files.io import json_attr, write_netcdf
from critic_landscape.files.runs import read_run
from critic_landscape.files.variables import cf_attrs, declared
from critic_landscape.landscape.batch import (
    check_td_form_request,
    critic_update_of,
    resolve_td_form,
)
from critic_landscape.landscape.dataset import compute_landscape
from critic_landscape.landscape.grid import (
    DEFAULT_MARGIN,
    DEFAULT_MIN_ASPECT,
    DEFAULT_RESOLUTION,
    check_margin,
    check_resolution,
    grid_half_extents,
)
from critic_landscape.landscape.loss import check_engine
from critic_landscape.landscape.projection import PROJECTIONS, project
from critic_landscape.landscape.run_landscape import make_plane, run_reference_batch
from critic_landscape.settings.checks import whole_number

EVOLUTION_PROJECTIONS = ("pca", "random")
# Per-frame landscape indices stored in the evolution file (scalars of compute_indices).
INDEX_NAMES = ("sharpness", "basin_area", "basin_area_connected", "log_kappa", "plane_log_kappa")
_INDEX_UNITS = {
    "sharpness": ("1", "sharpness: max of (L - L*)/IQR on the circle of radius index_epsilon"),
    "basin_area": ("1", "area of the grid cells with (L - L*)/IQR <= index_rho (plane units^2)"),
    "basin_area_connected": ("1", "basin_area restricted to the region holding the centre"),
    "log_kappa": ("1", "ln(|lambda|max/|lambda|min) of a quadratic fit near the centre"),
    "plane_log_kappa": ("1", "ln(|lambda|max/|lambda|min) of the exact plane Hessian"),
}


# --------------------------------------------------------------------------------------------
# Argument checks
# --------------------------------------------------------------------------------------------


def _check_every(every: Any) -> int:
    whole_number(every, "episode stride 'every'", None, what="an integer >= 1")
    if every < 1:
        raise CriticLandscapeError(f"episode stride 'every' must be >= 1, got {every}")
    return int(every)


def _check_projection(projection: Any) -> str:
    if projection in EVOLUTION_PROJECTIONS:
        return str(projection)
    if projection in PROJECTIONS:
        raise CriticLandscapeError(
            f"projection {projection!r} cannot make an evolution: its directions depend on the "
            "centre, so every snapshot would lie on a different plane; use "
            f"{' or '.join(EVOLUTION_PROJECTIONS)} (fixed by the trajectory), or single "
            "landscapes per episode"
        )
    raise CriticLandscapeError(
        f"unknown projection {projection!r} (evolution: {', '.join(EVOLUTION_PROJECTIONS)})"
    )


def _check_common(
    resolution: Any, seed: Any, td_form: Any, margin: Any, engine: Any
) -> tuple[int, int, float]:
    resolution = check_resolution(resolution)
    whole_number(seed, "seed")
    check_td_form_request(td_form)
    m = check_margin(margin)
    check_engine(engine)
    return resolution, int(seed), m


def recorded_episodes(ds: xr.Dataset) -> list[int]:
    """Sorted episodes whose every step the run recorded (``recorded_episodes`` and records)."""
    have = set(int(e) for e in np.unique(ds["record_episode"].values))
    if "recorded_episodes" in ds.attrs:
        listed = json_attr(ds, "recorded_episodes")
        have &= set(int(e) for e in listed)
    have &= set(int(e) for e in ds["episode"].values)
    return sorted(have)


def select_snapshot_episodes(recorded: Sequence[int], every: int = 1) -> list[int]:
    """Every ``every``-th of the sorted recorded episodes, starting with the first.

    The last recorded episode (the final policy) is always included, so the evolution ends at
    the final landscape: recorded [2, 4, 6, 8] with every = 2 gives [2, 6, 8].
    """
    every = _check_every(every)
    eps = sorted(int(e) for e in recorded)
    chosen = eps[::every]
    if eps and chosen[-1] != eps[-1]:
        chosen.append(eps[-1])
    return chosen


# --------------------------------------------------------------------------------------------
# Building the evolution
# --------------------------------------------------------------------------------------------


def evolution_from_run_file(
    run_path: str | Path,
    projection: str = "pca",
    every: int = 1,
    resolution: int = DEFAULT_RESOLUTION,
    seed: int = 0,
    td_form: str = "auto",
    margin: float = DEFAULT_MARGIN,
    *,
    half_extent: tuple[float, float] | None = None,
    engine: str = "auto",
    indices: bool = True,
    records: Sequence[str | Path] = (),
    outcome: str | None = None,
) -> xr.Dataset:
    """Snapshot landscapes of a run at every ``every``-th recorded episode on one fixed plane.

    run_path: a run file (docs/architecture.md) with at least two recorded episodes.
    projection: ``pca`` (PCA of all episode-end critic weights) or ``random`` (directions seeded
    by ``seed``), built exactly as :func:`~critic_landscape.landscape.run_landscape.landscape_data_from_run_file`
    builds them. every: stride over the sorted recorded episodes (the last one always kept, see
    :func:`select_snapshot_episodes`). resolution, margin, td_form, engine: as for single
    landscapes (``auto`` resolved once from the run's critic_update). half_extent: (H_alpha,
    H_beta) of the common grid in plane units (default: the largest per-frame half-extent of
    ``landscape_data_from_run_file``, so every frame covers the whole path from its own centre). indices: also store each frame's landscape indices
    (:func:`~critic_landscape.indices.compute.compute_indices` with its defaults; on the common grid the
    relative radii are the same absolute radii in every frame). records: record files
    (:func:`critic_landscape.adhdp.training.record_episodes`) whose episodes are added to the run's.
    outcome: the run's outcome (``converged``, ``failed``), stated in the frame titles.

    Returns the evolution dataset (see the module docstring and docs/evolution_curvature.md):
    ``loss(snapshot, alpha, beta)``, ``snapshot_episode(snapshot)``, ``center(snapshot,
    critic_param)``, ``direction(axis, critic_param)``, ``path_alpha/path_beta/path_offplane/
    path_loss/path_loss_on_plane(snapshot, episode)``, the frames' reference batches
    (NaN-padded along ``sample``) and per-frame indices. Raises CriticLandscapeError before
    any work on bad arguments or a run with fewer than two usable recorded episodes.
    """
    projection = _check_projection(projection)
    every = _check_every(every)
    resolution, seed, margin = _check_common(resolution, seed, td_form, margin, engine)
    if half_extent is not None:
        try:
            ha, hb = (float(v) for v in half_extent)
        except (TypeError, ValueError):
            raise CriticLandscapeError(
                f"half_extent must be two positive numbers, got {half_extent!r}"
            ) from None
        if not (ha > 0 and hb > 0 and math.isfinite(ha) and math.isfinite(hb)):
            raise CriticLandscapeError(
                f"half_extent must be two positive numbers, got {half_extent!r}"
            )
    ds = read_run(run_path, records).to_xarray()
    where = f"run file {run_path}"
    spec = spec_from_attrs(ds.attrs, "critic_spec", where)
    weights = ds["critic_weights"].transpose("episode", ...).values.astype(np.float64)
    if weights.ndim != 2 or weights.shape[1] != spec.n_params:
        raise CriticLandscapeError(
            f"{where}: critic_weights has {weights.shape[1:]} weights per episode, critic_spec needs {spec.n_params}"
        )
    critic_update = critic_update_of(ds, where)
    resolved = resolve_td_form(td_form, critic_update)
    episodes = np.asarray(ds["episode"].values)
    recorded = recorded_episodes(ds)
    if len(recorded) < 2:
        raise CriticLandscapeError(
            f"{where}: an evolution needs at least 2 recorded episodes, the run has "
            f"{len(recorded)} ({recorded}); record more with the 'snapshot_episodes' setting"
        )
    chosen = select_snapshot_episodes(recorded, every)
    row = {int(e): i for i, e in enumerate(episodes)}
    usable = [e for e in chosen if np.all(np.isfinite(weights[row[e]]))]
    skipped = [e for e in chosen if e not in usable]
    if len(usable) < 2:
        raise CriticLandscapeError(
            f"{where}: an evolution needs at least 2 snapshot episodes with finite critic "
            f"weights; selected {chosen} (every = {every}), non-finite: {skipped}"
        )

    # Planes and batches exactly as landscape_data_from_run_file builds them for each episode.
    frames = []
    for ep in usable:
        center = weights[row[ep]]
        batch, t, dropped = run_reference_batch(ds, ep, spec, center, resolved)
        plane = make_plane(projection, spec, center, weights, batch, seed)
        frames.append({"episode": ep, "center": center, "batch": batch, "t": t, "dropped": dropped, "plane": plane})  # fmt: skip
    d0 = frames[0]["plane"].directions
    if not all(np.array_equal(f["plane"].directions, d0) for f in frames):
        raise RuntimeError(
            "the plane's directions changed between snapshots (not trajectory-fixed)"
        )

    if half_extent is None:
        coords = [project(f["plane"], weights)[:2] for f in frames]
        norm = max(float(np.linalg.norm(f["center"])) for f in frames)
        ha, hb = grid_half_extents(
            np.concatenate([c[0] for c in coords]),
            np.concatenate([c[1] for c in coords]),
            margin,
            0.1 * norm if norm > 0 else 1.0,
            DEFAULT_MIN_ASPECT,
        )

    outs = []
    frame_indices = []
    for f in frames:
        out = compute_landscape(
            spec, f["plane"], f["batch"], weights, episodes, resolution, margin,
            half_extent=(ha, hb), engine=engine,
        )  # fmt: skip
        outs.append(out)
        if indices:
            from critic_landscape.indices.compute import compute_indices

            frame_indices.append(compute_indices(out))
    evo = _assemble(
        ds, run_path, spec, frames, outs, frame_indices, recorded, every, skipped, margin
    )
    evo.attrs.update({"td_form_requested": td_form, "critic_update": critic_update})
    if outcome:
        evo.attrs["outcome"] = str(outcome)
    return evo


def _padded(arrays: list[np.ndarray], n: int, fill: Any, dtype: Any) -> np.ndarray:
    first = arrays[0]
    out = np.full((len(arrays), n, *first.shape[1:]), fill, dtype=dtype)
    for k, a in enumerate(arrays):
        out[k, : a.shape[0]] = a
    return out


def _assemble(
    run: xr.Dataset,
    run_path: str | Path,
    spec: MLPSpec,
    frames: list[dict[str, Any]],
    outs: list[xr.Dataset],
    frame_indices: list[dict[str, Any]],
    recorded: list[int],
    every: int,
    skipped: list[int],
    margin: float,
) -> xr.Dataset:
    first = outs[0]
    S = len(frames)
    n_max = max(f["batch"].n_samples for f in frames)
    snap_eps = np.array([f["episode"] for f in frames], dtype=np.int64)
    batches = [f["batch"] for f in frames]
    coords: dict[str, Any] = {
        "snapshot": declared("evolution", "snapshot", np.arange(S)),
        "snapshot_episode": declared("evolution", "snapshot_episode", snap_eps),
        "alpha": declared("evolution", "alpha", first["alpha"].values),
        "beta": declared("evolution", "beta", first["beta"].values),
        "axis": declared("evolution", "axis", np.array(["alpha", "beta"])),
        "critic_param": first["critic_param"].variable,
        "episode": first["episode"].variable,
        "sample": declared("evolution", "sample", np.arange(n_max)),
    }
    if "critic_param_name" in first.coords:
        coords["critic_param_name"] = first["critic_param_name"].variable
    if "critic_input" in run.coords and run.sizes.get("critic_input") == spec.n_in:
        coords["critic_input"] = declared(
            "evolution", "critic_input", run["critic_input"].values.astype(str)
        )

    def stack(name: str) -> np.ndarray:
        return np.stack([o[name].values for o in outs])

    formula = first["loss"].attrs["formula"]
    target = first["reference_target"].attrs
    data: dict[str, Any] = {
        "loss": declared("evolution", "loss", stack("loss"), formula=formula),
        "center": declared("evolution", "center", stack("center")),
        "direction": declared("evolution", "direction", first["direction"].values),
        "path_alpha": declared("evolution", "path_alpha", stack("path_alpha")),
        "path_beta": declared("evolution", "path_beta", stack("path_beta")),
        "path_offplane": declared("evolution", "path_offplane", stack("path_offplane")),
        "path_loss": declared("evolution", "path_loss", stack("path_loss")),
        "path_loss_on_plane": declared("evolution", "path_loss_on_plane", stack("path_loss_on_plane")),
        "loss_center": declared("evolution", "loss_center", np.array([o.attrs["loss_center"] for o in outs])),
        "n_samples": declared("evolution", "n_samples", np.array([b.n_samples for b in batches], dtype=np.int32)),
        "samples_dropped": declared("evolution", "samples_dropped", np.array([f["dropped"] for f in frames], dtype=np.int32)),
        "reference_input": declared("evolution", "reference_input", _padded([b.critic_input for b in batches], n_max, np.nan, np.float64)),
        "reference_prev_input": declared("evolution", "reference_prev_input", _padded([b.prev_critic_input for b in batches], n_max, np.nan, np.float64)),
        "reference_target": declared("evolution", "reference_target", _padded([b.target for b in batches], n_max, np.nan, np.float64), long_name=f"{target['long_name']} (per frame; NaN padding)", formula=target["formula"]),
        "reference_reward": declared("evolution", "reference_reward", _padded([b.reward for b in batches], n_max, np.nan, np.float64)),
        "reference_failed": declared("evolution", "reference_failed", _padded([b.failed for b in batches], n_max, -1, np.int8), flag_values=[-1, 0, 1]),
        "reference_t": declared("evolution", "reference_t", _padded([np.asarray(f["t"], dtype=np.int32) for f in frames], n_max, -1, np.int32)),
    }  # fmt: skip
    if frame_indices:
        for name in INDEX_NAMES:
            units, long_name = _INDEX_UNITS[name]
            vals = np.array([float(fi.get(name, math.nan)) for fi in frame_indices])
            data[name] = (("snapshot",), vals, cf_attrs(units, long_name))
        eig = np.array(
            [fi.get("plane_hessian_eigenvalues", [math.nan, math.nan]) for fi in frame_indices],
            dtype=np.float64,
        )
        data["plane_hessian_eigenvalues"] = declared("evolution", "plane_hessian_eigenvalues", eig)
    out = xr.Dataset(data, coords=coords)
    a = first.attrs
    attrs: dict[str, Any] = {
        "system": run.attrs.get("system", "unknown"),
        "model": run.attrs.get("model", "unknown"),
        "seed": int(run.attrs.get("seed", -1)),
        "run_file": str(run_path),
        "projection": a["projection"],
        "explained_variance_ratio": a["explained_variance_ratio"],
        "direction_seed": a["direction_seed"],
        "directions_orthonormal": a["directions_orthonormal"],
        "gamma": a["gamma"],
        "td_form": a["td_form"],
        "loss_formula": a["loss_formula"],
        "engine": a["engine"],
        "resolution": int(first.sizes["alpha"]),
        "margin": float(margin),
        "min_aspect": float(DEFAULT_MIN_ASPECT),
        "half_extent_alpha": a["half_extent_alpha"],
        "half_extent_beta": a["half_extent_beta"],
        "grid": (
            "common to all snapshots; coordinates are offsets from each snapshot's centre; half-"
            "extents = max over snapshots of the single-landscape rule (1 + margin) x max |path "
            "coordinate| (shorter axis >= min_aspect x longer)"
        ),
        "final_episode": int(run.attrs.get("final_episode", int(run["episode"].values.max()))),
        "mid_episode": int(run.attrs.get("mid_episode", -1)),
        "recorded_episodes": json.dumps(recorded),
        "snapshot_every": int(every),
        "skipped_episodes": json.dumps(skipped),
        "critic_spec": json.dumps(spec.to_dict()),
    }
    if frame_indices:
        fi0 = frame_indices[0]
        attrs.update(
            {
                "index_epsilon": float(fi0["epsilon"]),
                "index_rho": float(fi0["rho"]),
                "index_fit_radius": float(fi0["fit_radius"]),
                "index_reasons": json.dumps(
                    {str(int(e)): fi["reasons"] for e, fi in zip(snap_eps, frame_indices, strict=True) if fi["reasons"]}
                ),
            }
        )  # fmt: skip
    out.attrs.update(attrs)
    return out


def write_evolution(ds: xr.Dataset, path: str | Path) -> Path:
    """Write an evolution dataset atomically (``critic_landscape_kind = "evolution"``)."""
    ds = ds.copy()
    for name in ("loss", "path_loss", "path_loss_on_plane") + tuple(
        n for n in ds.data_vars if str(n).startswith("reference_")
    ):
        if name in ds.data_vars:
            ds[name].encoding.update(zlib=True, complevel=4, shuffle=True)
    title = (
        f"critic match loss landscape evolution ({ds.attrs.get('system', 'critic')}, "
        f"{ds.attrs.get('projection', '?')} plane, {ds.sizes.get('snapshot', 0)} snapshots)"
    )
    return write_netcdf(ds, path, kind="evolution", title=title)


def frame_landscape(evo: xr.Dataset, episode: int) -> xr.Dataset:
    """The snapshot of ``episode`` as a landscape dataset (the landscape file contract).

    Its ``loss(alpha, beta)``, ``path_*(episode)``, ``center``, ``direction`` and reference batch
    (padding removed) are the frame's, so :func:`~critic_landscape.indices.compute.compute_indices` and
    the landscape figures of :mod:`critic_landscape.figures.surfaces` work on it unchanged.
    """
    k = snapshot_index(evo, episode)
    n = int(evo["n_samples"].values[k]) if "n_samples" in evo else evo.sizes.get("sample", 0)
    fr = evo.isel(snapshot=k, drop=True)
    per_snapshot = [
        v
        for v in fr.data_vars
        if v in INDEX_NAMES or v in ("plane_hessian_eigenvalues", "n_samples", "samples_dropped")
    ]
    fr = fr.drop_vars(per_snapshot + ["loss_center"], errors="ignore")
    if "sample" in fr.dims:
        fr = fr.isel(sample=slice(0, n))
        if "reference_failed" in fr:
            fr["reference_failed"] = fr["reference_failed"].astype(np.int8)
    for name in ("loss_center", "n_samples", "samples_dropped"):
        if name in evo:
            fr.attrs[name] = evo[name].values[k].item()
    drop_attrs = (
        "snapshot_every",
        "skipped_episodes",
        "index_reasons",
        "grid",
        "recorded_episodes",
        "index_epsilon",
        "index_rho",
        "index_fit_radius",
        KIND_ATTR,
        "title",
        "history",
    )
    for key in drop_attrs:
        fr.attrs.pop(key, None)
    fr.attrs["reference_episode"] = int(evo["snapshot_episode"].values[k])
    fr.attrs["reference_episode_label"] = str(int(evo["snapshot_episode"].values[k]))
    return fr


# --- reading the file ------------------------------------------------------------------------


def snapshot_index(evo: xr.Dataset, episode: Any) -> int:
    """Position (0-based) along ``snapshot`` of the snapshot of ``episode``; raises if none."""
    eps = [int(e) for e in evo["snapshot_episode"].values]
    try:
        ep = int(episode)
    except (TypeError, ValueError):
        raise CriticLandscapeError(f"episode must be an integer, got {episode!r}") from None
    if ep not in eps:
        raise CriticLandscapeError(f"episode {ep} is not a snapshot (snapshots: {eps})")
    return eps.index(ep)
