"""Comparable landscapes (docs/landscape.md, "Comparable landscapes"): a run's critic on a batch
and a scale shared by every run of a system.

* batch ``probe``: the system's probe transitions (:mod:`critic_landscape.comparable.probe_file`),
  targets from the run's own centre critic in its TD form; any episode whose end weights the
  run holds (no record needed);
* batch ``matched``: the last ``matched_steps`` finite steps of the reference episode, the same
  k for every run; a shorter episode gives an *undefined* landscape, never a padded or shorter
  batch;
* scale ``shared``: both grid half-extents ``shared_extent`` x |w_centre| (plane units divided by
  the centre's norm), instead of the path-based extent (scale ``path``).

An undefined landscape (a short episode, an episode the run never reached) is written as a file
of its own kind, ``landscape_undefined``, holding only its identity and ``undefined_reason``:
nothing that reads landscapes can take it for a complete one, and the indices step turns it
into a record of undefined indices with that reason.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.comparable.probe_file import (
    check_probe_for_run,
    probe_by_reference,
    probe_reference_batch,
    read_probe,
)
from critic_landscape.comparable.uncertainty import (
    UNCERTAINTY_SETTINGS,
    check_uncertainty,
    landscape_uncertainty,
)
from critic_landscape.files.ncfile import NcData, file_kind, values_in, write_nc
from critic_landscape.files.probe_ref import (
    PROBE_FILE_ATTR,
    REFERENCE_T_ATTRS,
    relative_probe_path,
)
from critic_landscape.files.runs import (
    episode_number,
    episode_weights,
    gamma_of,
    read_run,
    resolve_episode,
)
from critic_landscape.landscape.batch import (
    ReferenceBatch,
    check_td_form_request,
    critic_update_of,
    resolve_td_form,
)
from critic_landscape.landscape.dataset import landscape_data
from critic_landscape.landscape.loss import plane_squared_errors, reference_batch
from critic_landscape.landscape.mlp_numpy import mlp_center_gradient
from critic_landscape.landscape.run_landscape import check_landscape_request, make_plane
from critic_landscape.settings.checks import finite_real, known_name, whole_number
from critic_landscape.settings.grid_defaults import DEFAULT_SHARED_EXTENT

BATCHES = ("own", "matched", "probe")
SCALES = ("path", "shared")
#: The keywords of :func:`comparable_landscape_data` that choose a comparable batch and its scale
#: (the options a caller passes through, e.g. the settings sweep on a comparable batch).
BATCH_OPTIONS = ("probe", "matched_steps", "scale", "shared_extent")
UNDEFINED_KIND = "landscape_undefined"


def check_matched_steps(k: Any) -> int:
    """k of the matched batch: an integer >= 2 (one step has no loss surface to speak of)."""
    why = ": the matched batch is the reference episode's last k steps"
    return whole_number(k, "matched_steps (k)", 2, why=why)


def check_scale(scale: Any, shared_extent: Any) -> tuple[str, float]:
    """(scale, shared_extent) checked: scale ``path`` or ``shared``, extent a positive number."""
    known_name(scale, SCALES, "scale")
    return scale, finite_real(shared_extent, "shared_extent", above=0)


def matched_batch(
    ds: NcData, episode: int, spec: MLPSpec, center: np.ndarray, td_form: str, k: int
) -> tuple[ReferenceBatch | None, np.ndarray, int, str]:
    """The last k finite recorded steps of ``episode``: (batch or None, their t, dropped, reason).

    Non-finite steps (a diverged run's last state) are dropped first, as the own batch drops
    them (counted); an episode with fewer than k finite steps gives (None, .., reason).
    """
    order = np.flatnonzero(values_in(ds, "record_episode") == episode)
    order = order[np.argsort(values_in(ds, "record_t")[order], kind="stable")]
    x = values_in(ds, "record_critic_input", ("record", ...))[order]
    xp = values_in(ds, "record_prev_critic_input", ("record", ...))[order]
    r = values_in(ds, "record_reward")[order]
    f = values_in(ds, "record_failed")[order]
    t = values_in(ds, "record_t")[order]
    if x.ndim != 2 or x.shape[1] != spec.n_in:
        raise CriticLandscapeError(
            f"run file: record_critic_input has shape {x.shape[1:]} per step, the critic takes {spec.n_in} inputs"
        )
    keep = np.all(np.isfinite(x), axis=1) & np.all(np.isfinite(xp), axis=1) & np.isfinite(r)
    dropped = int((~keep).sum())
    n = int(keep.sum())
    if n < k:
        return (
            None,
            t[keep],
            dropped,
            (
                f"episode {episode} has {n} finite recorded steps, fewer than matched_steps = {k}: "
                "the matched batch is undefined (never padded nor shortened)"
            ),
        )
    idx = np.flatnonzero(keep)[-k:]
    gamma = gamma_of(ds, "run file")
    batch = reference_batch(spec, center, x[idx], xp[idx], r[idx], f[idx], gamma, td_form)
    return batch, t[idx], dropped, ""


def undefined_landscape(reason: str, attrs: dict[str, Any]) -> NcData:
    """A landscape that cannot be made: its identity and ``undefined_reason``, no surface."""
    out = NcData()
    out.attrs.update({**attrs, "undefined_reason": reason})
    return out


def check_batch_request(
    batch: str, matched_steps: Any, probe: str | Path | NcData | None
) -> tuple[int | None, NcData | None]:
    """(k, probe file) of a comparable batch request: k >= 2 for ``matched`` (which takes no
    probe), the probe read for ``probe`` (which needs one); any other batch is refused."""
    if batch == "matched":
        if probe is not None:
            raise CriticLandscapeError("the matched batch takes no probe")
        return check_matched_steps(matched_steps), None
    if batch == "probe":
        if probe is None:
            raise CriticLandscapeError(
                "the probe batch needs a probe file (critic-landscape probe)"
            )
        return None, read_probe(probe) if not isinstance(probe, NcData) else probe
    raise CriticLandscapeError(
        f"unknown comparable batch {batch!r} (known: matched, probe; 'own' is the plain landscape)"
    )


def comparable_landscape_data(
    run_path: str | Path,
    projection: str,
    episode: Any = "final",
    batch: str = "probe",
    probe: str | Path | NcData | None = None,
    matched_steps: int | None = None,
    scale: str = "path",
    shared_extent: float = DEFAULT_SHARED_EXTENT,
    resolution: int = 51,
    seed: int = 0,
    td_form: str = "auto",
    margin: float = 0.25,
    engine: str = "auto",
    records: tuple = (),
    uncertainty: dict | None = None,
    indices: dict | None = None,
    run: NcData | None = None,
) -> NcData:
    """A landscape of a run's critic on a comparable batch (``probe`` or ``matched``).

    Everything is checked before any grid work: the batch kind, k >= 2 (matched), the probe's
    system, model and input width against the run (probe), the scale. Returns the landscape, or
    an :func:`undefined_landscape` (attribute ``undefined_reason``) when the episode is beyond
    the run or shorter than k. uncertainty: settings of
    :func:`~critic_landscape.comparable.uncertainty.landscape_uncertainty` (None: none computed;
    ``{}``: its defaults); indices: the epsilon, rho, fit_radius it computes the indices with.
    run: the run file already read (:func:`read_run`), to read it once for many landscapes.
    """
    resolution, margin = check_landscape_request(projection, resolution, margin, seed, engine)
    scale, shared_extent = check_scale(scale, shared_extent)
    if uncertainty is not None:
        uncertainty = check_uncertainty(uncertainty)
    check_td_form_request(td_form)
    k, probe = check_batch_request(batch, matched_steps, probe)
    kind = file_kind(run_path, "run file")
    if kind != "run":
        raise CriticLandscapeError(
            f"{run_path}: comparable landscapes are made of ADHDP run files, not {kind!r}"
        )
    ds = read_run(run_path, records) if run is None else run
    where = f"run file {run_path}"
    spec = _spec(ds, where)
    identity = {
        "system": str(ds.attrs.get("system", "unknown")),
        "model": str(ds.attrs.get("model", "unknown")),
        "seed": int(ds.attrs.get("seed", -1)),
        "projection": projection,
        "reference_episode_label": str(episode),
        "batch": batch,
        "scale": scale,
        "run_file": str(run_path),
    }
    if batch == "probe":
        check_probe_for_run(probe, ds.attrs, spec, where)
        identity["probe_sha256"] = str(probe.attrs["sha256"])
        if "path" in probe.attrs:  # written by reference to it (write_comparable)
            identity[PROBE_FILE_ATTR] = str(probe.attrs["path"])
    else:
        identity["matched_steps"] = k
    critic_update = critic_update_of(ds, where)
    resolved = resolve_td_form(td_form, critic_update)
    episodes = values_in(ds, "episode")
    ep = episode_number(ds, episode, where)
    if ep not in set(episodes.tolist()):
        return undefined_landscape(
            f"episode {ep} is beyond the run (episodes 1..{int(episodes.max())})",
            {**identity, "reference_episode": ep},
        )
    if batch == "matched":
        ep = resolve_episode(ds, episode, where)
    row = values_in(ds, "critic_weights", ("episode", ...))[int(np.flatnonzero(episodes == ep)[0])]
    if not np.all(np.isfinite(row)):
        # a diverged run is data: its landscape is undefined, the job does not fail
        return undefined_landscape(
            f"the critic weights of episode {ep} are not finite (diverged run)",
            {**identity, "reference_episode": ep},
        )
    _, weights, center = episode_weights(ds, "critic", ep, where)
    identity["reference_episode"] = ep
    if batch == "probe":
        ref = probe_reference_batch(probe, spec, center, resolved, gamma_of(ds, where))
        t = values_in(probe, "probe_t")
        dropped = 0
    else:
        ref, t, dropped, reason = matched_batch(ds, ep, spec, center, resolved, k)
        if ref is None:
            return undefined_landscape(reason, {**identity, "samples_dropped": dropped})
    plane = make_plane(projection, spec, center, weights, ref, seed)
    half = None
    norm = float(np.linalg.norm(center))
    if scale == "shared":
        if not norm > 0:
            return undefined_landscape("the centre's norm is 0: no shared scale", identity)
        half = (shared_extent * norm, shared_extent * norm)
    errors: list[np.ndarray] = []
    grid = None
    if uncertainty is not None and uncertainty["resamples"]:
        # The bootstrap reweights the grid's per-sample errors: evaluate the grid once for both.
        def grid(alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
            aa, bb = np.meshgrid(alpha, beta, indexing="ij")
            errors.append(plane_squared_errors(spec, plane, aa.ravel(), bb.ravel(), ref, engine))
            return errors[-1].mean(axis=1).reshape(aa.shape)

    out = landscape_data(
        spec, plane, ref, weights, episodes, resolution, margin, half_extent=half, engine=engine,
        grid=grid,
    )  # fmt: skip
    out.add(
        "reference_t",
        ("sample",),
        t,
        REFERENCE_T_ATTRS,
        coord=True,
    )
    out.attrs.update(
        {
            **identity,
            "td_form_requested": td_form,
            "critic_update": critic_update,
            "samples_dropped": dropped,
            "center_norm": norm,
            "shared_extent": shared_extent if scale == "shared" else -1.0,
            "center_gradient_norm": float(np.linalg.norm(mlp_center_gradient(spec, center, ref))),
            "final_episode": int(ds.attrs.get("final_episode", episodes.max())),
        }
    )  # fmt: skip
    if uncertainty is not None:
        extent = (float(out.attrs["half_extent_alpha"]), float(out.attrs["half_extent_beta"]))
        values = landscape_uncertainty(
            spec, plane, ref, extent, uncertainty, indices, engine, (out["alpha"], out["beta"]),
            squared_errors=errors[0] if errors else None,
        )  # fmt: skip
        add_uncertainty(out, values, uncertainty)
    return out


def add_uncertainty(out: NcData, values: dict[str, np.ndarray], settings: dict[str, int]) -> None:
    """Add :func:`landscape_uncertainty`'s values to a landscape as ``uncertainty_{name}``
    variables (dims uncertainty_plane, resample or coarse) and its settings as attributes."""
    for name, v in values.items():
        kind, index = name.split("_", 1)
        dim = {"plane": "uncertainty_plane", "bootstrap": "resample"}.get(kind, "coarse")
        what = {
            "plane": f"{index} on seeded random plane i (seed uncertainty_seed + i), coarse grid",
            "bootstrap": f"{index} on a bootstrap resample of the batch's samples",
            "coarse": f"{index} on the landscape's own plane, the random planes' coarse grid",
        }[kind]
        out.add(f"uncertainty_{name}", (dim,), v, {"units": "1", "long_name": what})
    out.attrs.update({f"uncertainty_{k}": settings[k] for k in UNCERTAINTY_SETTINGS})


def comparable_landscapes(
    run_path: str | Path,
    requests: list[tuple[str, str, Any]],
    probe: str | Path | None = None,
    records: tuple = (),
    projection_seeds: dict[str, int] | None = None,
    **settings: Any,
):
    """Yield (batch, projection, episode, landscape) for every (batch, projection, episode) of
    ``requests``, the run, its records and the probe read once (the per-run job of the
    workflow). settings: the other arguments of :func:`comparable_landscape_data`;
    projection_seeds: the seed of each projection's directions (default 0)."""
    run = read_run(run_path, records)
    probe_ds = read_probe(probe) if probe is not None else None
    for batch, projection, episode in requests:
        yield batch, projection, episode, comparable_landscape_data(
            run_path, projection, episode, batch=batch,
            probe=probe_ds if batch == "probe" else None,
            seed=(projection_seeds or {}).get(projection, 0), run=run, **settings,
        )  # fmt: skip


def _spec(ds: NcData, where: str) -> MLPSpec:
    from critic_landscape.files.contracts import spec_from_attrs

    return spec_from_attrs(ds.attrs, "critic_spec", where)


def write_comparable(ds: NcData, path: str | Path) -> Path:
    """Write a comparable landscape (kind ``landscape``) or an undefined one (its own kind).

    A landscape on a probe read from a file (attribute ``probe_file``) holds the probe by
    reference (:func:`~critic_landscape.comparable.probe_file.probe_by_reference`): its file stores
    the probe's path relative to the results root and its sha256, not the probe's transitions,
    which the readers put back."""
    if "undefined_reason" in ds.attrs:
        if PROBE_FILE_ATTR in ds.attrs:
            rel = relative_probe_path(ds.attrs[PROBE_FILE_ATTR], path)
            ds = NcData(ds.variables, ds.coords, {**ds.attrs, PROBE_FILE_ATTR: rel})
        title = (
            f"undefined landscape ({ds.attrs.get('system', '?')}): {ds.attrs['undefined_reason']}"
        )
        return write_nc(ds, path, kind=UNDEFINED_KIND, title=title)
    from critic_landscape.files.ncfile import write_file

    if PROBE_FILE_ATTR in ds.attrs:
        ds = probe_by_reference(ds, path)
    return write_file(ds, path, "landscape")
