"""Landscapes of recorded runs: the plane from the run's trajectory, centred on an episode.

ADHDP runs and off-policy runs (per Q head or the heads' mean, :func:`offpolicy_landscape_data`).
The run file (rule train) and its record files (rule record) are read with netCDF4 alone
(:func:`critic_landscape.files.runs.read_run`): the landscape job imports neither xarray, torch nor numba
for the default grids.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.files.ncfile import NcData, file_kind, read_file, values_in
from critic_landscape.files.runs import episode_weights, gamma_of, read_run, resolve_episode
from critic_landscape.files.variables import cf_attrs
from critic_landscape.landscape.batch import (
    ReferenceBatch,
    check_td_form_request,
    critic_update_of,
    resolve_td_form,
)
from critic_landscape.landscape.dataset import landscape_data
from critic_landscape.landscape.grid import (
    DEFAULT_MARGIN,
    DEFAULT_RESOLUTION,
    check_margin,
    check_resolution,
)
from critic_landscape.landscape.loss import check_engine, full_hessian, grid_loss, reference_batch
from critic_landscape.landscape.mlp_numpy import mlp_center_gradient
from critic_landscape.landscape.offpolicy import (
    MEAN_HEAD,
    check_head,
    head_names,
    head_planes,
    head_trajectory,
    offpolicy_episode,
    replay_reference_batch,
)
from critic_landscape.landscape.projection import (
    PROJECTIONS,
    Plane,
    filter_plane,
    hessian_plane,
    pca_plane,
    random_plane,
)
from critic_landscape.settings.checks import whole_number

if TYPE_CHECKING:
    import xarray as xr


def run_reference_batch(
    ds: NcData | xr.Dataset, episode: int, spec: MLPSpec, center: np.ndarray, td_form: str
) -> tuple[ReferenceBatch, np.ndarray, int]:
    """The reference batch of a recorded episode of a run; also its step indices and drop count.

    Rows are ordered by ``record_t``; rows with non-finite entries are dropped (counted).
    """
    rec = values_in(ds, "record_episode") == episode
    order = np.flatnonzero(rec)
    has_t = "record_t" in ds.variables
    if has_t:
        order = order[np.argsort(values_in(ds, "record_t")[order], kind="stable")]
    x = values_in(ds, "record_critic_input", ("record", ...))[order]
    xp = values_in(ds, "record_prev_critic_input", ("record", ...))[order]
    r = values_in(ds, "record_reward")[order]
    f = values_in(ds, "record_failed")[order]
    t = values_in(ds, "record_t")[order] if has_t else np.arange(order.size)
    if x.ndim != 2 or x.shape[1] != spec.n_in or xp.shape != x.shape:
        raise CriticLandscapeError(
            f"run file: record_critic_input has shape {x.shape[1:]} per step, the critic takes {spec.n_in} inputs"
        )
    keep = np.all(np.isfinite(x), axis=1) & np.all(np.isfinite(xp), axis=1) & np.isfinite(r)
    if not keep.any():
        raise CriticLandscapeError(f"run file: episode {episode} has no finite recorded steps")
    gamma = gamma_of(ds, "run file")
    batch = reference_batch(spec, center, x[keep], xp[keep], r[keep], f[keep], gamma, td_form)
    return batch, t[keep], int((~keep).sum())


def make_plane(
    projection: str,
    spec: MLPSpec | Any,
    center: np.ndarray,
    trajectory: np.ndarray,
    batch: ReferenceBatch | None = None,
    seed: int = 0,
) -> Plane:
    """The plane named ``projection`` (pca, random, filter, hessian) through ``center``.

    A pca request on fewer than two finite episode-end weight vectors (a run that diverged in
    its first episode) gets random directions (seed ``seed``) that say so in the plane's info
    (``projection_requested``, ``projection_note``): a diverging run is data, and its PCA split
    is then undefined (no ``explained_variance_ratio``).
    """
    if projection == "pca":
        w = np.asarray(trajectory, dtype=np.float64)
        finite = int(np.all(np.isfinite(w), axis=1).sum()) if w.ndim == 2 else 0
        if finite < 2:
            plane = random_plane(center, seed)
            note = (
                f"the run has {finite} finite episode-end critic weight vector(s), so PCA is "
                f"undefined: random directions (seed {seed}) instead"
            )
            return replace(
                plane, info={**plane.info, "projection_requested": "pca", "projection_note": note}
            )
        return pca_plane(trajectory, center)
    if projection == "random":
        return random_plane(center, seed)
    if projection == "filter":
        return filter_plane(center, spec, seed)
    if projection == "hessian":
        if batch is None:
            raise CriticLandscapeError("the hessian projection needs the reference batch")
        return hessian_plane(center, full_hessian(spec, center, batch))
    raise CriticLandscapeError(
        f"unknown projection {projection!r} (known: {', '.join(PROJECTIONS)})"
    )


def check_landscape_request(
    projection: str, resolution: int, margin: float, seed: Any, engine: str
) -> tuple[int, float]:
    """Refuse a bad landscape request by name before any file is read; (resolution, margin)."""
    if projection not in PROJECTIONS:
        raise CriticLandscapeError(
            f"unknown projection {projection!r} (known: {', '.join(PROJECTIONS)})"
        )
    resolution = check_resolution(resolution)
    margin = check_margin(margin)
    whole_number(seed, "seed")
    check_engine(engine)
    return resolution, margin


def landscape_data_from_run_file(
    run_path: str | Path,
    projection: str,
    episode: Any = "final",
    resolution: int = DEFAULT_RESOLUTION,
    seed: int = 0,
    td_form: str = "auto",
    margin: float = DEFAULT_MARGIN,
    engine: str = "auto",
    records: Sequence[str | Path] = (),
    head: str | None = None,
) -> NcData:
    """Landscape of a run's critic: the plane from the whole trajectory, centred on ``episode``.

    An off-policy run file (kind ``offpolicy_run``) goes to
    :func:`~critic_landscape.landscape.offpolicy.offpolicy_landscape_data` (head: ``q1``,
    ``q2``, .. or ``mean``, the default); an ADHDP run has one critic and takes no head.

    episode: ``final``, ``mid`` or a recorded episode number (int or numeric string). The
    reference batch is that episode's recorded steps, its targets frozen with that episode's
    end weights; a non-final episode is a snapshot (paper Section 4.5) on the same PCA axes.
    td_form: ``auto`` (the frozen-target form of the run's critic_update, see
    :func:`resolve_td_form`) or a form of TD_FORMS. records: record files
    (:func:`critic_landscape.adhdp.training.record_episodes`) whose episodes are added to the run's.
    """
    resolution, margin = check_landscape_request(projection, resolution, margin, seed, engine)
    kind = file_kind(run_path, "run file")
    if kind == "offpolicy_run":
        if records:
            raise CriticLandscapeError(
                f"run file {run_path} is an off-policy run: its replay batches are in it, record files are ADHDP's"
            )
        if td_form not in ("auto", "replay"):
            raise CriticLandscapeError(
                f"run file {run_path} is an off-policy run: its loss is td_form 'replay', not {td_form!r}"
            )
        return offpolicy_landscape_data(
            run_path, projection, episode, head, resolution, seed, margin, engine
        )
    if head is not None:
        raise CriticLandscapeError(
            f"run file {run_path} is an ADHDP run with one critic: head {head!r} needs an "
            "off-policy run file with Q heads (SAC, TD3, DDPG; CriticRecorder)"
        )
    check_td_form_request(td_form)
    ds = read_run(run_path, records)
    where = f"run file {run_path}"
    critic_update = critic_update_of(ds, where)
    resolved = resolve_td_form(td_form, critic_update)
    ep = resolve_episode(ds, episode, where)
    spec, weights, center = episode_weights(ds, "critic", ep, where)
    episodes = values_in(ds, "episode")
    batch, t, dropped = run_reference_batch(ds, ep, spec, center, resolved)
    plane = make_plane(projection, spec, center, weights, batch, seed)
    out = landscape_data(spec, plane, batch, weights, episodes, resolution, margin, engine=engine)
    out.add(
        "reference_t",
        ("sample",),
        t,
        cf_attrs("1", "step index of the sample within its episode (0-based)"),
        coord=True,
    )
    if "critic_input" in ds.coords and ds.sizes.get("critic_input") == out.sizes["critic_input"]:
        labels = values_in(ds, "critic_input").astype(str)
        out.add(
            "critic_input",
            ("critic_input",),
            labels,
            ds.variables["critic_input"].attrs,
            coord=True,
        )
    out.attrs.update(
        {
            "td_form_requested": td_form,
            "critic_update": critic_update,
            "reference_episode": ep,
            "reference_episode_label": str(episode),
            "system": ds.attrs.get("system", "unknown"),
            "model": ds.attrs.get("model", "unknown"),
            "seed": int(ds.attrs.get("seed", -1)),
            "samples_dropped": dropped,
            "run_file": str(run_path),
            "final_episode": int(ds.attrs.get("final_episode", episodes.max())),
            # the regression's covariates (docs/landscape.md, "Comparable landscapes")
            "batch": "own",
            "scale": "path",
            "center_norm": float(np.linalg.norm(center)),
            "center_gradient_norm": float(np.linalg.norm(mlp_center_gradient(spec, center, batch))),
        }
    )
    return out


def offpolicy_landscape_data(
    run_path: str | Path,
    projection: str,
    episode: Any = "final",
    head: str | None = None,
    resolution: int = 51,
    seed: int = 0,
    margin: float = 0.25,
    engine: str = "auto",
) -> NcData:
    """The landscape of an off-policy run's head (``q1``, ``q2``, ..) or of the heads' ``mean``
    (default) at ``episode`` (final, mid or a number with a replay batch)."""
    resolution, margin = check_landscape_request(projection, resolution, margin, seed, engine)
    if engine in ("numpy", "mlp"):
        raise CriticLandscapeError(
            f"engine {engine!r} evaluates the paper's one-hidden-layer critics; an off-policy "
            "run's Q heads take the torch engine (auto)"
        )
    where = f"off-policy run file {run_path}"
    ds = read_file(run_path, "offpolicy_run")
    head = check_head(ds, head, where)
    ep = offpolicy_episode(ds, episode, where)
    spec, weights = head_trajectory(ds, head, where)
    episodes = values_in(ds, "episode")
    row = int(np.flatnonzero(episodes == ep)[0])
    center = weights[row]
    if not np.all(np.isfinite(center)):
        raise CriticLandscapeError(f"{where}: the critic weights of episode {ep} are not finite")
    if head == MEAN_HEAD:
        single = replay_reference_batch(ds, ep, 1)
        batch = replay_reference_batch(ds, ep, spec.heads)
    else:
        batch = replay_reference_batch(ds, ep, 1)
    if projection == "hessian":
        from critic_landscape.curvature.lanczos import lanczos_hessian_plane

        plane = lanczos_hessian_plane(spec, center, batch, seed=seed)
    else:
        plane = make_plane(projection, spec, center, weights, None, seed)
    per_head: list[np.ndarray] = []

    def mean_grid(alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
        for sub in head_planes(plane, spec):
            per_head.append(grid_loss(spec.head(), sub, alpha, beta, single, "torch"))
        return np.mean(per_head, axis=0)

    out = landscape_data(
        spec,
        plane,
        batch,
        weights,
        episodes,
        resolution,
        margin,
        engine="torch",
        grid=mean_grid if head == MEAN_HEAD else None,
    )
    if head == MEAN_HEAD:
        out.add(
            "critic", ("critic",), np.array(head_names(ds)), {"long_name": "Q head"}, coord=True
        )
        out.add(
            "head_loss",
            ("critic", "alpha", "beta"),
            np.stack(per_head),
            cf_attrs(
                "1", "each Q head's critic match loss on the plane (its slice of the joint weights)"
            ),
        )
    out.attrs.update(
        {
            "algorithm": ds.attrs.get("algorithm", "unknown"),
            "head": head,
            "heads": json.dumps(head_names(ds)),
            "reference_episode": ep,
            "reference_episode_label": str(episode),
            "system": ds.attrs.get("system", ds.attrs.get("env_id", "unknown")),
            "model": ds.attrs.get("model", "unknown"),
            "seed": int(ds.attrs.get("seed", -1)),
            "samples_dropped": 0,
            "run_file": str(run_path),
            "final_episode": int(ds.attrs.get("final_episode", episodes.max())),
            "target_rule": ds.attrs.get("target_rule", ""),
        }
    )
    return out
