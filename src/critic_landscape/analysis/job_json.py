"""The per-job JSON files: one JSON file per evaluation job and per indices job.

- evaluation JSON (``results/evaluation/{system}/seed{seed}.json``, :func:`evaluation_json`):
  the dict of :func:`critic_landscape.adhdp.evaluation.evaluate_run_file` plus ``system``,
  ``seed`` and the run's ``episodes_run``, ``success``, ``diverged``;
- indices JSON (``results/indices/{system}/seed{seed}/{projection}/{episode}.json``,
  :func:`indices_json`): the dict of :func:`critic_landscape.indices.index_file.indices_from_file`
  plus the landscape's identity, ``reference_episode`` and ``explained_variance_ratio``.

Files are read with netCDF4 alone (no xarray, no pandas): these jobs' work is small.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError


def attr_value(value: Any) -> Any:
    """A NetCDF attribute as JSON-ready Python: JSON strings parsed, "none" -> None, numpy -> Python."""
    if isinstance(value, str):
        if value in ("", "none", "None"):
            return None
        try:
            return json.loads(value)
        except json.JSONDecodeError:
            return value
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def evaluation_json(
    run_path: str | Path, horizon: int | None, system: str, seed: int
) -> dict[str, Any]:
    """The normalized cost of a run's final policy (evaluation.evaluate_run) with run metadata.

    horizon: rollout steps H, None for the run's ``eval_horizon``. The run's attributes
    ``episodes_run``, ``success`` and ``diverged`` are added, and ``system``/``seed`` are the
    pipeline's names for the run.
    """
    from critic_landscape.adhdp.evaluation import EVALUATION_VARIABLES, evaluate_run
    from critic_landscape.files.runs import read_run

    # read once: the rollout and the metadata
    run = read_run(run_path, variables=EVALUATION_VARIABLES, required=EVALUATION_VARIABLES)
    record = dict(evaluate_run(run, horizon=horizon))
    attrs = run.attrs
    for key in ("episodes_run", "success", "diverged", "model"):
        if key in attrs and key not in record:
            record[key] = attr_value(attrs[key])
    record["system"] = system
    record["seed"] = int(seed)
    return record


def indices_json(
    landscape_path: str | Path,
    epsilon: float | None,
    rho: float | None,
    fit_radius: float | None,
    system: str,
    seed: int,
    projection: str,
    episode: str,
) -> dict[str, Any]:
    """Landscape indices (index_file.indices_from_file) with the landscape's identity.

    epsilon, rho, fit_radius: as for indices_from_file (None: its relative default). Adds
    ``system``, ``seed``, ``projection``, ``episode`` (as in the file name: final, mid or a
    number), ``reference_episode`` (the episode number it resolved to) and
    ``explained_variance_ratio`` (PCA, else None).
    """
    from critic_landscape.files.ncfile import file_kind
    from critic_landscape.indices.index_file import (
        indices_from_file,
        read_surface,
        uncertainty_fields,
    )

    identity = dict(system=system, seed=int(seed), projection=projection, episode=str(episode))
    if file_kind(landscape_path, "landscape file") == UNDEFINED_LANDSCAPE_KIND:
        return undefined_indices_json(landscape_path, identity)
    surface = read_surface(landscape_path)  # read once: the indices and the identity
    record = dict(
        indices_from_file(
            landscape_path, epsilon=epsilon, rho=rho, fit_radius=fit_radius, surface=surface
        )
    )
    attrs = surface.attrs
    ev = attr_value(attrs.get("explained_variance_ratio"))
    record["explained_variance_ratio"] = (
        [float(v) for v in np.atleast_1d(ev)] if ev is not None else None
    )
    ref = attr_value(attrs.get("reference_episode"))
    record["reference_episode"] = int(ref) if ref is not None else None
    record["td_form"] = attr_value(attrs.get("td_form"))
    record.update(covariates(attrs))
    record.update(uncertainty_fields(surface))
    record["defined"] = True
    record["undefined_reason"] = None
    record.update(identity)
    return record


# The kind of a landscape that could not be made (landscape.comparable.UNDEFINED_KIND).
UNDEFINED_LANDSCAPE_KIND = "landscape_undefined"
# The index values of a record, None in an undefined one.
RECORD_INDICES = (
    "sharpness",
    "basin_area",
    "basin_area_connected",
    "basin_area_fraction",
    "basin_area_connected_fraction",
    "log_kappa",
    "plane_log_kappa",
)
# The landscape attributes every index JSON carries for the regression (docs/landscape.md):
# which batch, its size, the full-space gradient norm at the centre, the grid's scale.
COVARIATES = (
    "batch",
    "n_samples",
    "center_gradient_norm",
    "center_norm",
    "scale",
    "shared_extent",
    "probe_sha256",
    "matched_steps",
)


def covariates(attrs: dict[str, Any]) -> dict[str, Any]:
    """The covariates of a landscape's attributes: own-batch files made before them say
    ``batch`` own and ``scale`` path; a value a file lacks is None."""
    out = {name: attr_value(attrs[name]) if name in attrs else None for name in COVARIATES}
    out["batch"] = out["batch"] or "own"
    out["scale"] = out["scale"] or "path"
    if out["shared_extent"] is not None and out["shared_extent"] < 0:
        out["shared_extent"] = None  # -1 marks the path scale in the file
    return out


def undefined_indices_json(path: str | Path, identity: dict[str, Any]) -> dict[str, Any]:
    """The record of an undefined landscape: every index None, ``defined`` false and the reason."""
    from critic_landscape.files.ncfile import read_nc

    attrs = read_nc(path, kind=UNDEFINED_LANDSCAPE_KIND, what="undefined landscape").attrs
    reason = str(attrs.get("undefined_reason", "undefined"))
    record: dict[str, Any] = {name: None for name in RECORD_INDICES}
    record["reasons"] = {name: reason for name in RECORD_INDICES}
    record.update(covariates(attrs))
    ref = attr_value(attrs.get("reference_episode"))
    record["reference_episode"] = int(ref) if ref is not None else None
    record.update(defined=False, undefined_reason=reason, file=str(path), **identity)
    return record


def iter_json_files(paths: Iterable[str | Path]) -> Iterator[dict[str, Any]]:
    """Load JSON files one at a time, naming the file that is missing or not JSON.

    A job that reads each record once holds one file's dict at a time, not every run's.
    """
    for path in paths:
        path = Path(path)
        try:
            yield json.loads(path.read_text())
        except FileNotFoundError:
            raise CriticLandscapeError(f"record not found: {path}") from None
        except json.JSONDecodeError as exc:
            raise CriticLandscapeError(f"{path} is not valid JSON: {exc}") from None


def read_json_files(paths: Iterable[str | Path]) -> list[dict[str, Any]]:
    """Load JSON files (:func:`iter_json_files`) into a list."""
    return list(iter_json_files(paths))
