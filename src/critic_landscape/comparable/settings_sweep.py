"""How much each landscape index depends on the settings it is measured with.

A reviewer's first question of any index: does it change with the sharpness radius epsilon,
the basin threshold rho, the fit radius, the grid margin, the resolution or the random plane?
:func:`run_settings_sweep` measures one run's final-episode landscape once at the base settings
and again with one setting changed at a time:

- ``epsilon``, ``fit_radius`` (relative to the grid's smaller half-extent h, as the defaults
  0.1 h and 0.2 h are) and ``rho`` (IQR units): the indices of the base landscape recomputed
  (:func:`~critic_landscape.indices.compute.compute_indices` with explicit values); no new
  grid;
- ``margin``, ``resolution``, ``plane_seed`` (random and filter planes only): a new landscape
  per value (:func:`sweep_landscape`), its indices at the default index settings.

A value equal to the base reuses the base landscape, so a grid of 3 values per setting costs
at most 2 new landscapes per grid setting. The records are JSON-ready dicts, one per run x
setting x value; :mod:`critic_landscape.diagnosis.settings_sweep` summarizes them over runs with
the AUROC (docs/statistics.md, "Settings sweep").

The batch the landscapes are measured on is :func:`sweep_landscape`'s ``batch``: the
run's own reference episode (``own``), or, with ``batch_options`` passed through to
:func:`~critic_landscape.landscape.run_landscape.landscape_data_from_run_file`, a comparable batch.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from critic_landscape import CriticLandscapeError
from critic_landscape.files.io import json_safe
from critic_landscape.files.ncfile import NcData
from critic_landscape.indices.compute import (
    DEFAULT_EPSILON_REL,
    DEFAULT_FIT_RADIUS_REL,
    DEFAULT_RHO,
    compute_indices,
)
from critic_landscape.landscape.grid import check_margin, check_resolution
from critic_landscape.settings.checks import finite_real, whole_number

#: The settings varied, in the order of the tables and figures.
SWEPT_SETTINGS: tuple[str, ...] = (
    "epsilon",
    "rho",
    "fit_radius",
    "margin",
    "resolution",
    "plane_seed",
)
#: The indices recorded per landscape.
SWEPT_INDICES: tuple[str, ...] = (
    "sharpness",
    "basin_area_fraction",
    "basin_area_connected_fraction",
    "log_kappa",
    "plane_log_kappa",
)
# planes that have a seed (pca and hessian planes are determined by the run)
SEEDED_PLANES = ("random", "filter")


def check_sweep_grid(grid: Mapping[str, Sequence[Any]]) -> dict[str, list[Any]]:
    """The grid of values per setting of :data:`SWEPT_SETTINGS`, checked by name.

    epsilon, fit_radius: positive fractions of the grid's smaller half-extent; rho: a finite
    number (IQR units); margin: non-negative; resolution: odd integers >= 3; plane_seed:
    non-negative integers. Each list non-empty, without duplicates; a missing setting is not
    varied.
    """
    unknown = [k for k in grid if k not in SWEPT_SETTINGS]
    if unknown:
        raise CriticLandscapeError(
            f"unknown index setting(s) {unknown} (known: {', '.join(SWEPT_SETTINGS)})"
        )
    out: dict[str, list[Any]] = {}
    for name in SWEPT_SETTINGS:
        if name not in grid:
            continue
        values = list(grid[name])
        if not values:
            raise CriticLandscapeError(f"settings-sweep grid {name}: no values")
        if len(set(values)) != len(values):
            raise CriticLandscapeError(f"settings-sweep grid {name}: duplicate values {values}")
        checked = []
        for v in values:
            if name in ("epsilon", "fit_radius"):
                what = "a positive fraction of the half-extent"
                checked.append(finite_real(v, f"settings-sweep grid {name}", above=0, strict=True, what=what))  # fmt: skip
            elif name == "rho":
                checked.append(finite_real(v, "settings-sweep grid rho", strict=True))
            elif name == "margin":
                checked.append(check_margin(v))
            elif name == "resolution":
                checked.append(check_resolution(v))
            else:
                checked.append(whole_number(v, "settings-sweep grid plane_seed"))
        out[name] = checked
    return out


def sweep_landscape(
    run_path: str | Path,
    projection: str,
    resolution: int,
    margin: float,
    seed: int,
    td_form: str = "auto",
    episode: Any = "final",
    batch: str = "own",
    batch_options: Mapping[str, Any] | None = None,
) -> NcData:
    """The landscape of one setting: the run file's landscape on ``batch``.

    batch: ``own`` (the episode's own steps; ``batch_options`` must be empty) or a comparable
    batch (``matched``, ``probe``), made as the comparable landscapes are
    (:func:`~critic_landscape.comparable.landscapes.comparable_landscape_data`) with
    ``batch_options`` its keyword arguments (``probe``, ``matched_steps``, ``scale``,
    ``shared_extent``); an option that function does not take is refused by name before any work.
    """
    options = dict(batch_options or {})
    if batch == "own":
        if options:
            raise CriticLandscapeError(
                f"the own batch takes no batch options, got {sorted(options)}"
            )
        from critic_landscape.landscape.run_landscape import landscape_data_from_run_file

        return landscape_data_from_run_file(
            run_path,
            projection=projection,
            episode=episode,
            resolution=resolution,
            seed=seed,
            td_form=td_form,
            margin=margin,
        )
    if batch not in ("matched", "probe"):
        raise CriticLandscapeError(f"unknown batch {batch!r} (own, matched, probe)")
    from critic_landscape.comparable.landscapes import BATCH_OPTIONS, comparable_landscape_data

    unknown = sorted(set(options) - set(BATCH_OPTIONS))
    if unknown:
        raise CriticLandscapeError(
            f"batch {batch!r} takes no option {', '.join(unknown)} "
            f"(it takes {', '.join(sorted(BATCH_OPTIONS))})"
        )
    ds = comparable_landscape_data(
        run_path,
        projection=projection,
        episode=episode,
        batch=batch,
        resolution=resolution,
        seed=seed,
        td_form=td_form,
        margin=margin,
        **options,
    )
    if "undefined_reason" in ds.attrs:
        raise CriticLandscapeError(str(ds.attrs["undefined_reason"]))
    return ds


def _index_values(result: Mapping[str, Any]) -> dict[str, Any]:
    values = {name: result.get(name, math.nan) for name in SWEPT_INDICES}
    reasons = result.get("reasons", {})
    values["reasons"] = {k: v for k, v in reasons.items() if k in SWEPT_INDICES}
    # the radii really used: a default-relative fit radius is enlarged on an anisotropic grid
    # to reach the centre's diagonal neighbours, so small values can give the same fit
    values["epsilon_used_relative"] = result.get("epsilon_relative")
    values["fit_radius_used_relative"] = result.get("fit_radius_relative")
    values["hessian_fit_points"] = result.get("hessian_fit_points")
    return values


def run_settings_sweep(
    run_path: str | Path,
    projection: str,
    grid: Mapping[str, Sequence[Any]],
    base: Mapping[str, Any],
    td_form: str = "auto",
    batch: str = "own",
    batch_options: Mapping[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """Indices of one run's final-episode landscape as each setting of ``grid`` varies.

    base: ``resolution``, ``margin``, ``plane_seed`` of the base landscape (the pipeline's).
    grid: :func:`check_sweep_grid`'s. Returns one record per setting x value:
    ``setting``, ``value``, ``is_base`` (the value is the base's: epsilon 0.1, fit radius 0.2,
    rho 0.1 or the base grid), the :data:`SWEPT_INDICES` (None when undefined, the reason
    in ``reasons``), ``reference_half_extent``, ``batch`` and ``projection``. A landscape that
    cannot be made (e.g. a diverged run without finite weights) gives records whose
    ``error`` says why, every index None. plane_seed is skipped on a plane without a seed.
    """
    grid = check_sweep_grid(grid)
    resolution = check_resolution(base["resolution"])
    margin = check_margin(base["margin"])
    plane_seed = int(base.get("plane_seed", 0))

    def make(**change: Any) -> NcData:
        args = {"resolution": resolution, "margin": margin, "seed": plane_seed, **change}
        return sweep_landscape(
            run_path, projection, td_form=td_form, batch=batch, batch_options=batch_options, **args
        )

    records: list[dict[str, Any]] = []

    def add(
        setting: str, value: Any, is_base: bool, result: Mapping[str, Any] | None, err: str
    ) -> None:
        rec: dict[str, Any] = {
            "setting": setting,
            "value": value,
            "is_base": is_base,
            "batch": batch,
            "projection": projection,
        }
        if result is None:
            rec.update({n: None for n in SWEPT_INDICES}, reasons={}, error=err)
        else:
            rec.update(_index_values(result), error="")
            rec["reference_half_extent"] = result.get("reference_half_extent")
        records.append(rec)

    try:
        base_ds: NcData | None = make()
        base_error = ""
    except CriticLandscapeError as exc:
        base_ds, base_error = None, str(exc)
    defaults = {
        "epsilon": DEFAULT_EPSILON_REL,
        "fit_radius": DEFAULT_FIT_RADIUS_REL,
        "rho": DEFAULT_RHO,
    }
    for setting in ("epsilon", "rho", "fit_radius"):
        for v in grid.get(setting, []):
            if base_ds is None:
                add(setting, v, v == defaults[setting], None, base_error)
                continue
            kwargs = {
                "epsilon": {"epsilon_rel": v},
                "rho": {"rho": v},
                "fit_radius": {"fit_radius_rel": v},
            }[setting]
            add(setting, v, v == defaults[setting], compute_indices(base_ds, **kwargs), "")
    base_value = {"margin": margin, "resolution": resolution, "plane_seed": plane_seed}
    change_key = {"margin": "margin", "resolution": "resolution", "plane_seed": "seed"}
    for setting in ("margin", "resolution", "plane_seed"):
        if setting == "plane_seed" and projection not in SEEDED_PLANES:
            continue
        for v in grid.get(setting, []):
            is_base = v == base_value[setting]
            if is_base:
                ds, err = base_ds, base_error
            else:
                try:
                    ds, err = make(**{change_key[setting]: v}), ""
                except CriticLandscapeError as exc:
                    ds, err = None, str(exc)
            add(setting, v, is_base, compute_indices(ds) if ds is not None else None, err)
    return json_safe(records)


def system_settings_sweep(
    run_paths: Sequence[str | Path],
    systems_seeds: Sequence[tuple[str, int]],
    projection: str,
    grid: Mapping[str, Sequence[Any]],
    base: Mapping[str, Any],
    td_form: str = "auto",
    batch: str = "own",
    batch_options: Mapping[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """:func:`run_settings_sweep` of every run, each record with its ``system`` and ``seed``
    (``systems_seeds``, in the order of ``run_paths``)."""
    if len(run_paths) != len(systems_seeds):
        raise CriticLandscapeError(
            f"{len(run_paths)} run files for {len(systems_seeds)} (system, seed) pairs"
        )
    grid = check_sweep_grid(grid)  # refused by name before any landscape is made
    out = []
    for path, (system, seed) in zip(run_paths, systems_seeds, strict=True):
        for rec in run_settings_sweep(path, projection, grid, base, td_form, batch, batch_options):
            out.append({"system": system, "seed": int(seed), **rec})
    return out
