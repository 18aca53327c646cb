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
single-snapshot landscape ``landscape_from_run_file(run, projection, episode=e_k)`` evaluated on
the common grid. The common half-extents are the largest of the per-frame half-extents that
``landscape_from_run_file`` would choose (docs/landscape.md, "Grid"): every frame's grid covers
the whole path, seen from its centre, with the margin. Path coordinates are per frame,
``path_alpha(snapshot, episode)`` = plane coordinates of w_e - c_k.

Only planes fixed by the trajectory qualify (``pca``, ``random``): the ``filter`` and ``hessian``
planes depend on the centre by definition, so they would differ from frame to frame.

The animation (:func:`animate`) draws each frame's filled contours on a colour scale common to
all frames (logarithmic when the losses span more than three decades), the path up to that
episode, and writes an animated GIF with Pillow (a matplotlib dependency; no ffmpeg).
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
from critic_landscape.agents.networks import MLPSpec
from critic_landscape.contracts import KIND_ATTR, cf_attrs, spec_from_attrs
from critic_landscape.io import atomic_path, json_attr, open_checked, write_netcdf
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
    check_resolution,
    grid_half_extents,
)
from critic_landscape.landscape.loss import ENGINES
from critic_landscape.landscape.projection import PROJECTIONS, project
from critic_landscape.landscape.runs import make_plane, read_run, run_reference_batch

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
EVOLUTION_REQUIRED = (
    "loss",
    "alpha",
    "beta",
    "snapshot_episode",
    "center",
    "direction",
    "path_alpha",
    "path_beta",
)
DEFAULT_FPS = 2.0
GIF_SUFFIXES = (".gif",)


# --------------------------------------------------------------------------------------------
# Argument checks
# --------------------------------------------------------------------------------------------


def _check_every(every: Any) -> int:
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)):
        raise CriticLandscapeError(f"episode stride 'every' must be an integer >= 1, got {every!r}")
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
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise CriticLandscapeError(f"seed must be a non-negative integer, got {seed!r}")
    check_td_form_request(td_form)
    try:
        m = float(margin)
    except (TypeError, ValueError):
        raise CriticLandscapeError(
            f"margin must be a non-negative number, got {margin!r}"
        ) from None
    if not (math.isfinite(m) and m >= 0):
        raise CriticLandscapeError(f"margin must be a non-negative number, got {margin!r}")
    if engine not in ENGINES:
        raise CriticLandscapeError(f"unknown engine {engine!r} (known: {', '.join(ENGINES)})")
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
    by ``seed``), built exactly as :func:`~critic_landscape.landscape.landscape_from_run_file`
    builds them. every: stride over the sorted recorded episodes (the last one always kept, see
    :func:`select_snapshot_episodes`). resolution, margin, td_form, engine: as for single
    landscapes (``auto`` resolved once from the run's critic_update). half_extent: (H_alpha,
    H_beta) of the common grid in plane units (default: the largest per-frame half-extent of
    ``landscape_from_run_file``, so every frame covers the whole path from its own centre). indices: also store each frame's landscape indices
    (:func:`~critic_landscape.landscape.indices.compute_indices` with its defaults; on the common grid the
    relative radii are the same absolute radii in every frame). records: record files
    (:func:`critic_landscape.agents.training.record_episodes`) whose episodes are added to the run's.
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

    # Planes and batches exactly as landscape_from_run_file builds them for each episode.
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
            from critic_landscape.landscape.indices import compute_indices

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
        "snapshot": ("snapshot", np.arange(S), cf_attrs("1", "snapshot index (0-based)")),
        "snapshot_episode": (
            "snapshot",
            snap_eps,
            cf_attrs("1", "episode of the snapshot: its end weights are the frame's centre"),
        ),
        "alpha": (
            "alpha",
            first["alpha"].values,
            cf_attrs(
                "1", "offset from the frame's centre along direction alpha (weight-space units)"
            ),
        ),
        "beta": (
            "beta",
            first["beta"].values,
            cf_attrs(
                "1", "offset from the frame's centre along direction beta (weight-space units)"
            ),
        ),
        "axis": ("axis", np.array(["alpha", "beta"]), {"long_name": "plane axis"}),
        "critic_param": first["critic_param"].variable,
        "episode": first["episode"].variable,
        "sample": ("sample", np.arange(n_max), cf_attrs("1", "reference batch sample")),
    }
    if "critic_param_name" in first.coords:
        coords["critic_param_name"] = first["critic_param_name"].variable
    if "critic_input" in run.coords and run.sizes.get("critic_input") == spec.n_in:
        coords["critic_input"] = (
            "critic_input",
            run["critic_input"].values.astype(str),
            {"long_name": "critic input"},
        )

    def stack(name: str) -> np.ndarray:
        return np.stack([o[name].values for o in outs])

    formula = first["loss"].attrs["formula"]
    target = first["reference_target"].attrs
    S_A, S_E = ("snapshot", "alpha", "beta"), ("snapshot", "episode")
    data: dict[str, Any] = {
        "loss": (S_A, stack("loss"), cf_attrs("1", "critic match loss of each snapshot at its centre + alpha d1 + beta d2", formula=formula)),
        "center": (("snapshot", "critic_param"), stack("center"), cf_attrs("1", "critic weights at the end of the snapshot episode (the frame's centre)")),
        "direction": (("axis", "critic_param"), first["direction"].values, cf_attrs("1", "plane directions d1 (alpha), d2 (beta), shared by all snapshots")),
        "path_alpha": (S_E, stack("path_alpha"), cf_attrs("1", "alpha of the episode-end critic weights relative to the frame's centre")),
        "path_beta": (S_E, stack("path_beta"), cf_attrs("1", "beta of the episode-end critic weights relative to the frame's centre")),
        "path_offplane": (S_E, stack("path_offplane"), cf_attrs("1", "distance of the episode-end weights from the frame's plane")),
        "path_loss": (S_E, stack("path_loss"), cf_attrs("1", "critic match loss (frame's batch) of the recorded weights")),
        "path_loss_on_plane": (S_E, stack("path_loss_on_plane"), cf_attrs("1", "critic match loss (frame's batch) at the weights' projections on the frame's plane")),
        "loss_center": (("snapshot",), np.array([o.attrs["loss_center"] for o in outs]), cf_attrs("1", "critic match loss at the frame's centre")),
        "n_samples": (("snapshot",), np.array([b.n_samples for b in batches], dtype=np.int32), cf_attrs("1", "reference batch samples of the frame (the rest of 'sample' is padding)")),
        "samples_dropped": (("snapshot",), np.array([f["dropped"] for f in frames], dtype=np.int32), cf_attrs("1", "recorded steps dropped for non-finite entries")),
        "reference_input": (("snapshot", "sample", "critic_input"), _padded([b.critic_input for b in batches], n_max, np.nan, np.float64), cf_attrs("1", "critic input x(t) whose J(t) the critic cycles update (NaN padding)")),
        "reference_prev_input": (("snapshot", "sample", "critic_input"), _padded([b.prev_critic_input for b in batches], n_max, np.nan, np.float64), cf_attrs("1", "critic input that produced J(t-1) (NaN padding)")),
        "reference_target": (("snapshot", "sample"), _padded([b.target for b in batches], n_max, np.nan, np.float64), cf_attrs("1", f"{target['long_name']} (per frame; NaN padding)", formula=target["formula"])),
        "reference_reward": (("snapshot", "sample"), _padded([b.reward for b in batches], n_max, np.nan, np.float64), cf_attrs("1", "reward / stage cost r(t) (NaN padding)")),
        "reference_failed": (("snapshot", "sample"), _padded([b.failed for b in batches], n_max, -1, np.int8), cf_attrs("1", "1 at a failure step, -1 padding", flag_values=[-1, 0, 1])),
        "reference_t": (("snapshot", "sample"), _padded([np.asarray(f["t"], dtype=np.int32) for f in frames], n_max, -1, np.int32), cf_attrs("1", "step index of the sample within its episode (0-based), -1 padding")),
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
        data["plane_hessian_eigenvalues"] = (
            ("snapshot", "plane_eig"),
            eig,
            cf_attrs(
                "1", "eigenvalues (ascending) of the exact plane Hessian at the frame's centre"
            ),
        )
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


def open_evolution(path: str | Path) -> xr.Dataset:
    """Open an evolution file written by :func:`write_evolution`, checked."""
    return open_checked(path, kind="evolution", required=EVOLUTION_REQUIRED, what="evolution file")


def _snapshot_index(evo: xr.Dataset, episode: Any) -> int:
    eps = [int(e) for e in evo["snapshot_episode"].values]
    try:
        ep = int(episode)
    except (TypeError, ValueError):
        raise CriticLandscapeError(f"episode must be an integer, got {episode!r}") from None
    if ep not in eps:
        raise CriticLandscapeError(f"episode {ep} is not a snapshot (snapshots: {eps})")
    return eps.index(ep)


def frame_landscape(evo: xr.Dataset, episode: int) -> xr.Dataset:
    """The snapshot of ``episode`` as a landscape dataset (the landscape file contract).

    Its ``loss(alpha, beta)``, ``path_*(episode)``, ``center``, ``direction`` and reference batch
    (padding removed) are the frame's, so :func:`~critic_landscape.landscape.indices.compute_indices` and
    the landscape figures of :mod:`critic_landscape.figures.plotting` work on it unchanged.
    """
    k = _snapshot_index(evo, episode)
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


# --------------------------------------------------------------------------------------------
# Animation
# --------------------------------------------------------------------------------------------


def _color_scale(loss: np.ndarray, scale: str, levels: int) -> tuple[str, np.ndarray]:
    """Scale kind and the contour levels common to all frames.

    ``auto``: log when every finite loss is positive and max / min > 1e3 (three decades).
    """
    if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or levels < 2:
        raise CriticLandscapeError(f"levels must be an integer >= 2, got {levels!r}")
    v = loss[np.isfinite(loss)]
    if v.size == 0:
        raise CriticLandscapeError("the evolution has no finite loss values to draw")
    lo, hi = float(v.min()), float(v.max())
    if scale == "auto":
        scale = "log" if lo > 0 and hi > 1e3 * lo else "linear"
    if scale == "log":
        if hi <= 0:
            raise CriticLandscapeError("log colour scale needs positive losses")
        lo = float(v[v > 0].min())
        if hi <= lo:
            hi = lo * 10.0
        lv = np.geomspace(lo, hi, levels + 1)
    elif scale == "linear":
        if hi <= lo:
            hi = lo + (abs(lo) or 1.0)
        lv = np.linspace(lo, hi, levels + 1)
    else:
        raise CriticLandscapeError(f"scale must be auto, linear or log, got {scale!r}")
    lv[0], lv[-1] = lo, hi
    return scale, lv


class _FrameRenderer:
    """Draws evolution frames into one reused Agg figure (contours, path, markers, title)."""

    def __init__(
        self,
        evo: xr.Dataset,
        scale: str = "auto",
        levels: int = 30,
        cmap: str = "viridis",
        figsize: tuple[float, float] = (6.4, 4.8),
        dpi: int = 100,
        show_future: bool = True,
    ) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.colors import LogNorm, Normalize
        from matplotlib.figure import Figure

        from critic_landscape.figures.plotting import axis_labels, dot_interval

        missing = [n for n in EVOLUTION_REQUIRED if n not in evo.variables]
        if missing:
            raise CriticLandscapeError(f"evolution dataset lacks {', '.join(missing)}")
        self.evo = evo
        self.alpha = np.asarray(evo["alpha"].values, dtype=float)
        self.beta = np.asarray(evo["beta"].values, dtype=float)
        self.loss = np.asarray(evo["loss"].transpose("snapshot", "beta", "alpha").values, float)
        self.scale, self.levels = _color_scale(self.loss, scale, levels)
        lo, hi = float(self.levels[0]), float(self.levels[-1])
        self.norm = LogNorm(lo, hi) if self.scale == "log" else Normalize(lo, hi)
        self.cmap = cmap
        self.snap_eps = [int(e) for e in evo["snapshot_episode"].values]
        self.episodes = np.asarray(evo["episode"].values, dtype=int)
        self.path_a = np.asarray(evo["path_alpha"].transpose("snapshot", "episode").values, float)
        self.path_b = np.asarray(evo["path_beta"].transpose("snapshot", "episode").values, float)
        self.dot_every = dot_interval(len(self.episodes))
        self.show_future = show_future
        self.fig = Figure(figsize=figsize, dpi=dpi, layout="constrained")
        self.canvas = FigureCanvasAgg(self.fig)
        self.ax = self.fig.subplots()
        xl, yl = axis_labels(evo)
        self.ax.set_xlabel(f"{xl}, offset from centre")
        self.ax.set_ylabel(f"{yl}, offset from centre")
        self.ax.set_xlim(self.alpha.min(), self.alpha.max())
        self.ax.set_ylim(self.beta.min(), self.beta.max())
        self._artists: list[Any] = []
        self._cbar = None
        self._layout_frozen = False
        self._title_lines = 0

    def _colorbar(self, mappable: Any) -> Any:
        """Colour bar with readable ticks: decades (or 1-2-5) on a log scale, ~7 round values."""
        from matplotlib.ticker import LogFormatterSciNotation, LogLocator, MaxNLocator

        label = "critic match loss $L$" + (" (log scale)" if self.scale == "log" else "")
        cbar = self.fig.colorbar(mappable, ax=self.ax, label=label)
        lo, hi = float(self.levels[0]), float(self.levels[-1])
        if self.scale == "log":
            decades = math.log10(hi / lo)
            subs = (1.0,) if decades > 2.5 else (1.0, 2.0, 5.0) if decades > 0.7 else None
            cbar.locator = LogLocator(base=10.0, subs=subs if subs else "auto", numticks=12)
            cbar.formatter = LogFormatterSciNotation(base=10.0, labelOnlyBase=False)
        else:
            cbar.locator = MaxNLocator(nbins=7)
        cbar.minorticks_off()
        cbar.update_ticks()
        return cbar

    def _title(self, k: int) -> str:
        from critic_landscape.figures.plotting import PROJECTION_LABELS, seed_label, system_label

        a = self.evo.attrs
        proj = str(a.get("projection", "?"))
        head = f"{system_label(self.evo)}, {seed_label(self.evo)}: {PROJECTION_LABELS.get(proj, proj)} plane"
        ep = self.snap_eps[k]
        return (
            f"{head}\nepisode {ep} (snapshot {k + 1}/{len(self.snap_eps)}): "
            f"centre = its end weights, loss on its data"
        )

    def draw(self, k: int) -> None:
        """Draw snapshot k (0-based) into the figure, replacing the previous frame."""
        from matplotlib.lines import Line2D

        from critic_landscape.figures.plotting import balanced_wrap, fit_texts

        ax = self.ax
        for artist in self._artists:
            artist.remove()
        self._artists = []
        z = np.ma.masked_invalid(self.loss[k])
        if self.scale == "log":
            z = np.ma.clip(z, self.levels[0], self.levels[-1])
        cf = ax.contourf(
            self.alpha, self.beta, z, levels=self.levels, norm=self.norm, cmap=self.cmap
        )
        cl = ax.contour(
            self.alpha, self.beta, z, levels=self.levels, colors="k", linewidths=0.3, alpha=0.3
        )
        self._artists += [cf, cl]
        if self._cbar is None:
            self._cbar = self._colorbar(cf)
        ep_now = self.snap_eps[k]
        pa, pb = self.path_a[k], self.path_b[k]
        ok = np.isfinite(pa) & np.isfinite(pb)
        past = ok & (self.episodes <= ep_now)
        future = ok & (self.episodes >= ep_now)
        handles: list[Any] = []
        if self.show_future and future.sum() > 1:
            (fl,) = ax.plot(
                pa[future], pb[future], color="white", lw=0.8, ls=(0, (2, 2)), alpha=0.6, zorder=3
            )
            self._artists.append(fl)
            handles.append(
                Line2D([], [], color="white", lw=0.8, ls=(0, (2, 2)), label="later path")
            )
        (line,) = ax.plot(pa[past], pb[past], color="white", lw=1.3, zorder=4)
        dots = past & ((self.episodes - self.episodes[0]) % self.dot_every == 0)
        sc = ax.scatter(
            pa[dots], pb[dots], s=12, color="k", edgecolors="white", linewidths=0.5, zorder=5
        )
        self._artists += [line, sc]
        handles.append(
            Line2D(
                [], [], color="white", lw=1.3, marker="o", markersize=3.5, markerfacecolor="k",
                markeredgecolor="white",
                label="path so far" + ("" if self.dot_every == 1 else f" (dot every {self.dot_every} ep.)"),
            )
        )  # fmt: skip
        if ok.any():
            i0 = int(np.flatnonzero(ok)[0])
            st = ax.scatter(
                pa[i0], pb[i0], marker="^", s=80, color="tab:green", edgecolors="k", zorder=6,
                label=f"start (episode {int(self.episodes[i0])})",
            )  # fmt: skip
            self._artists.append(st)
            handles.append(st)
        cur = np.flatnonzero(self.episodes == ep_now)
        if cur.size and ok[cur[0]]:
            cm = ax.scatter(
                pa[cur[0]], pb[cur[0]], marker="*", s=170, color="tab:red", edgecolors="k",
                zorder=7, label=f"episode {ep_now} (centre)",
            )  # fmt: skip
            self._artists.append(cm)
            handles.append(cm)
        leg = ax.legend(handles=handles, loc="upper right", fontsize="x-small", framealpha=0.85)
        leg.get_frame().set_facecolor("0.85")
        self._artists.append(leg)
        title = self._title(k)
        if self._title_lines:
            title = balanced_wrap(title, self._title_lines)
        ax.set_title(title, fontsize="medium")  # replaces the previous frame's
        if not self._layout_frozen:
            fit_texts(self.fig)
            self.canvas.draw()
            # Freeze the layout after the first frame: later frames keep the axes in place,
            # and their titles the first one's line count (the room the layout made for it).
            self.fig.set_layout_engine("none")
            self._layout_frozen = True
            self._title_lines = ax.title.get_text().count("\n") + 1

    def rgb(self) -> np.ndarray:
        """The current frame as an (height, width, 3) uint8 array."""
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()


def plot_evolution_frame(
    evo: xr.Dataset,
    episode: int,
    scale: str = "auto",
    levels: int = 30,
    cmap: str = "viridis",
    figsize: tuple[float, float] = (6.4, 4.8),
    dpi: int = 150,
) -> Any:
    """One animation frame (the snapshot of ``episode``) as a matplotlib Figure.

    The colour scale is the animation's (common to all snapshots), so a saved frame matches the
    GIF. Save with ``fig.savefig(path)`` or :func:`critic_landscape.figures.plotting.save_to`.
    """
    k = _snapshot_index(evo, episode)
    r = _FrameRenderer(evo, scale, levels, cmap, figsize, dpi)
    r.draw(k)
    return r.fig


def animate(
    evolution: xr.Dataset | str | Path,
    path: str | Path,
    *,
    fps: float = DEFAULT_FPS,
    hold_last: float = 3.0,
    scale: str = "auto",
    levels: int = 30,
    cmap: str = "viridis",
    figsize: tuple[float, float] = (6.4, 4.8),
    dpi: int = 100,
    show_future: bool = True,
) -> Path:
    """Write an animated GIF of the evolution's frames, one per snapshot, in episode order.

    evolution: a dataset from :func:`evolution_from_run_file` or an evolution file. Each frame:
    filled contours of the snapshot's loss on a colour scale common to all frames (``auto``:
    logarithmic when the losses span more than three decades), colour bar, axes labelled as the
    single landscapes (PCA explained variance), the path up to the snapshot episode (dots, a
    triangle at the start, a star at the current episode = the centre; the later path dashed when
    ``show_future``), and a title with system, seed, projection and episode. fps: frames per
    second; the last frame is shown ``hold_last`` times as long. Pixels: figsize x dpi.
    The file is written atomically (temporary name, then renamed).
    """
    from PIL import Image

    path = Path(path)
    if path.suffix.lower() not in GIF_SUFFIXES:
        raise CriticLandscapeError(f"animation path must end in .gif, got {path}")
    try:
        fps_v = float(fps)
        hold_v = float(hold_last)
    except (TypeError, ValueError):
        raise CriticLandscapeError(f"fps and hold_last must be numbers, got {fps!r}, {hold_last!r}") from None  # fmt: skip
    if not (math.isfinite(fps_v) and fps_v > 0 and math.isfinite(hold_v) and hold_v >= 1):
        raise CriticLandscapeError(f"need fps > 0 and hold_last >= 1, got {fps!r}, {hold_last!r}")
    evo = open_evolution(evolution) if isinstance(evolution, (str, Path)) else evolution
    renderer = _FrameRenderer(evo, scale, levels, cmap, figsize, dpi, show_future)
    frames = []
    for k in range(evo.sizes["snapshot"]):
        renderer.draw(k)
        img = Image.fromarray(renderer.rgb())
        # Max-coverage keeps small markers' colours (median cut merged the red star into the
        # contours: 61/255 off); <= 10/255 per channel on the frames measured.
        frames.append(
            img.quantize(256, method=Image.Quantize.MAXCOVERAGE, dither=Image.Dither.NONE)
        )
    step = max(20, int(round(1000.0 / fps_v)))  # GIF delays are in 10 ms units
    durations = [step] * len(frames)
    durations[-1] = int(round(step * hold_v))
    with atomic_path(path) as tmp:
        frames[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=frames[1:],
            duration=durations,
            loop=0,
            disposal=1,
            optimize=False,
        )
    return path


def evolution_files(
    run_path: str | Path,
    out: str | Path,
    gif: str | Path | None = None,
    **kwargs: Any,
) -> dict[str, Any]:
    """Build an evolution, write it to ``out`` (NetCDF) and optionally animate it to ``gif``.

    kwargs go to :func:`evolution_from_run_file`. Everything is validated (including the GIF
    suffix) before any output is written; a refusal leaves no file. Returns a JSON-ready summary.
    """
    if gif is not None and Path(gif).suffix.lower() not in GIF_SUFFIXES:
        raise CriticLandscapeError(f"animation path must end in .gif, got {gif}")
    evo = evolution_from_run_file(run_path, **kwargs)
    write_evolution(evo, out)
    if gif is not None:
        animate(evo, gif)
    return {
        "out": str(out),
        "gif": None if gif is None else str(gif),
        "snapshots": [int(e) for e in evo["snapshot_episode"].values],
        "projection": evo.attrs["projection"],
        "half_extent_alpha": float(evo.attrs["half_extent_alpha"]),
        "half_extent_beta": float(evo.attrs["half_extent_beta"]),
    }
