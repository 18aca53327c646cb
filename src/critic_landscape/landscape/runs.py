"""Landscapes of recorded runs: the plane from the run's trajectory, centred on an episode.

The run file (rule train) and its record files (rule record) are read with netCDF4 alone
(:mod:`critic_landscape.ncfile`): the landscape job imports neither xarray, torch nor numba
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
from critic_landscape.agents.networks import MLPSpec
from critic_landscape.agents.records import merge_records
from critic_landscape.contracts import RECORD_VARIABLES, RUN_REQUIRED, cf_attrs, spec_from_attrs
from critic_landscape.io import json_attr
from critic_landscape.landscape.batch import (
    ReferenceBatch,
    check_td_form_request,
    critic_update_of,
    reference_batch,
    resolve_td_form,
)
from critic_landscape.landscape.dataset import landscape_data
from critic_landscape.landscape.grid import (
    DEFAULT_MARGIN,
    DEFAULT_RESOLUTION,
    check_margin,
    check_resolution,
)
from critic_landscape.landscape.loss import check_engine, full_hessian
from critic_landscape.landscape.mlp_numpy import mlp_center_gradient
from critic_landscape.landscape.projection import (
    PROJECTIONS,
    Plane,
    filter_plane,
    hessian_plane,
    pca_plane,
    random_plane,
)
from critic_landscape.ncfile import NcData, file_kind, read_nc, values_in

if TYPE_CHECKING:
    import xarray as xr

# What a landscape reads of a run file: the weights per episode and the recorded steps.
_READ = ("episode", "critic_weights", *RECORD_VARIABLES)


def episode_number(ds: NcData | xr.Dataset, episode: Any, where: str = "run file") -> int:
    """``final`` or ``mid`` (the run's attributes), an int or a numeric string, as a number."""
    if isinstance(episode, str) and episode in ("final", "mid"):
        key = f"{episode}_episode"
        if key not in ds.attrs:
            raise CriticLandscapeError(f"{where}: attribute {key!r} missing")
        ep = int(ds.attrs[key])
    else:
        try:
            ep = (
                int(str(episode).strip())
                if not isinstance(episode, (int, np.integer))
                else int(episode)
            )
        except ValueError:
            raise CriticLandscapeError(
                f"episode must be 'final', 'mid' or an integer, got {episode!r}"
            ) from None
        if isinstance(episode, bool):
            raise CriticLandscapeError(
                f"episode must be 'final', 'mid' or an integer, got {episode!r}"
            )
    return ep


def resolve_episode(ds: NcData | xr.Dataset, episode: Any, where: str = "run file") -> int:
    """Turn ``final``, ``mid``, an int or a numeric string into a recorded episode number."""
    ep = episode_number(ds, episode, where)
    recorded = json_attr(ds, "recorded_episodes") if "recorded_episodes" in ds.attrs else None
    rec_eps = np.unique(values_in(ds, "record_episode"))
    if ep not in set(values_in(ds, "episode").tolist()):
        raise CriticLandscapeError(
            f"{where}: episode {ep} is not in the run (episodes 1..{int(values_in(ds, 'episode').max())})"
        )
    if ep not in set(rec_eps.tolist()) or (recorded is not None and ep not in recorded):
        shown = recorded if recorded is not None else rec_eps.tolist()
        raise CriticLandscapeError(
            f"{where}: episode {ep} was not recorded (recorded episodes: {shown})"
        )
    return ep


def episode_weights(
    ds: NcData | xr.Dataset, name: str, ep: int, where: str = "run file"
) -> tuple[MLPSpec, np.ndarray, np.ndarray]:
    """(spec, every episode's flat weights (E, P), episode ``ep``'s row) of the run's ``name``
    network ("critic" or "actor"), checked: the shape against its spec and the row finite (a
    diverged run's weights are refused by name)."""
    spec = spec_from_attrs(ds.attrs, f"{name}_spec", where)
    episodes = values_in(ds, "episode")
    w = values_in(ds, f"{name}_weights", ("episode", ...))
    w = w.astype(np.float64)
    if w.ndim != 2 or w.shape != (episodes.size, spec.n_params):
        raise CriticLandscapeError(
            f"{where}: {name}_weights has shape {w.shape}, {name}_spec needs (episodes, {spec.n_params})"
        )
    row = w[int(np.flatnonzero(episodes == ep)[0])]
    if not np.all(np.isfinite(row)):
        raise CriticLandscapeError(
            f"{where}: the {name} weights of episode {ep} are not finite (diverged run)"
        )
    return spec, w, row


def gamma_of(ds: NcData | xr.Dataset, where: str = "run file") -> float:
    """The run's discount gamma (its config, else a ``gamma`` attribute)."""
    config = json_attr(ds, "config") if "config" in ds.attrs else None
    if isinstance(config, dict) and "gamma" in config:
        return float(config["gamma"])
    if "gamma" in ds.attrs:
        return float(ds.attrs["gamma"])
    raise CriticLandscapeError(f"{where}: no gamma in the 'config' attribute")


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
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise CriticLandscapeError(f"seed must be a non-negative integer, got {seed!r}")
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
    (:func:`critic_landscape.agents.training.record_episodes`) whose episodes are added to the run's.
    """
    resolution, margin = check_landscape_request(projection, resolution, margin, seed, engine)
    kind = file_kind(run_path, "run file")
    if kind == "offpolicy_run":
        from critic_landscape.landscape.offpolicy import offpolicy_landscape_data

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


def landscape_from_run_file(*args: Any, **kwargs: Any) -> xr.Dataset:
    """:func:`landscape_data_from_run_file` (same arguments) as an :class:`xarray.Dataset`."""
    return landscape_data_from_run_file(*args, **kwargs).to_xarray()


def read_run(
    run_path: str | Path, records: Sequence[str | Path] = (), variables: Sequence[str] = ()
) -> NcData:
    """The run file's variables a landscape needs, and ``variables`` (e.g. ``actor_weights``),
    read in one pass, with the record files' episodes merged in."""
    wanted = (*_READ, *(n for n in variables if n not in _READ))
    ds = read_nc(run_path, kind="run", required=RUN_REQUIRED, what="run file", variables=wanted)
    if records:
        parts = []
        for path in records:
            rec = read_nc(path, kind="record", required=RECORD_VARIABLES, what="record file")
            parts.append(({n: rec[n] for n in RECORD_VARIABLES}, rec.attrs))
        merged, have = merge_records({n: ds[n] for n in RECORD_VARIABLES}, ds.attrs, parts)
        if merged is not None:
            for name in RECORD_VARIABLES:
                var = ds.variables[name]
                ds.add(name, var.dims, merged[name], var.attrs)
            ds.attrs["recorded_episodes"] = json.dumps(have)
    return ds
