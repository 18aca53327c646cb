"""Reading a probe file and turning it into a run's reference batch (docs/landscape.md,
"Comparable landscapes").

The probe (kind ``probe``, written by :mod:`critic_landscape.comparable.probe`, variables
``contracts.PROBE_REQUIRED``) holds fixed transitions of one system; a landscape on it scores a
run's critic on those transitions with targets from the run's own centre critic in the run's TD
form. Reading needs netCDF4 alone, like the landscape job. A landscape on a probe file holds
it by reference (:func:`probe_by_reference`, :mod:`critic_landscape.files.probe_ref`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.files.ncfile import NcData, file_kind, read_file, values_in
from critic_landscape.files.probe_ref import (
    PROBE_BATCH,
    PROBE_BATCH_COORDS,
    PROBE_FILE_ATTR,
    PROBE_HASH_ATTR,
    batch_entries,
    file_sha256,
    relative_probe_path,
)
from critic_landscape.landscape.batch import Critic, ReferenceBatch
from critic_landscape.landscape.loss import reference_batch


def read_probe(path: str | Path) -> NcData:
    """A probe file, checked: its kind, its variables and their shapes; attributes ``sha256``
    (of the file's bytes) and ``path`` (as given: a landscape on it stores it by reference)
    added. A file of another kind, or a corrupt one, is named as such."""
    path = Path(path)
    kind = file_kind(path, "probe file")
    if kind != "probe":
        raise CriticLandscapeError(
            f"{path} is not a probe file (its critic_landscape_kind is {kind!r}, not 'probe'); "
            "make one with `critic-landscape probe`"
        )
    ds = read_file(path, "probe")
    for name in ("system", "model", "seed", "probe_settings"):
        if name not in ds.attrs:
            raise CriticLandscapeError(f"probe file {path}: attribute {name!r} missing")
    x = values_in(ds, "probe_critic_input", ("sample", "critic_input"))
    xp = values_in(ds, "probe_prev_critic_input", ("sample", "critic_input"))
    n = x.shape[0]
    flat = ("probe_reward", "probe_failed", "probe_rollout", "probe_t")
    if xp.shape != x.shape or any(values_in(ds, k).shape != (n,) for k in flat) or n == 0:
        raise CriticLandscapeError(
            f"probe file {path} is corrupt: its variables disagree in shape "
            f"(critic input {x.shape}, prev input {xp.shape})"
        )
    finite = all(
        np.all(np.isfinite(values_in(ds, k)))
        for k in (*flat[:1], "probe_critic_input", "probe_prev_critic_input")
    )
    if not finite:
        raise CriticLandscapeError(f"probe file {path} is corrupt: non-finite inputs or rewards")
    ds.attrs["sha256"] = file_sha256(path)
    ds.attrs["path"] = str(path)
    return ds


def check_probe_for_run(probe: NcData, run_attrs: dict[str, Any], spec: Any, where: str) -> None:
    """Refuse a probe that does not belong to the run, by name: another system or model, an
    input width other than the critic's, or another input scale."""
    system = str(run_attrs.get("system", "unknown"))
    model = str(run_attrs.get("model", "unknown"))
    if str(probe.attrs["system"]) != system:
        raise CriticLandscapeError(
            f"{where}: the probe is of system {probe.attrs['system']!r}, the run of {system!r}; "
            "a probe serves the runs of its own system"
        )
    if str(probe.attrs["model"]) != model:
        raise CriticLandscapeError(
            f"{where}: the probe is of model {probe.attrs['model']!r}, the run of {model!r}"
        )
    width = probe.sizes["critic_input"]
    n_in = getattr(spec, "n_in", None)
    if n_in is not None and width != n_in:
        raise CriticLandscapeError(
            f"{where}: the probe's critic input has width {width}, the critic takes {n_in} inputs"
        )
    stored = run_attrs.get("config")  # the run's settings, as JSON
    if "input_scale" in probe.variables and isinstance(stored, str):
        settings = json.loads(stored)
        if settings.get("model") == "cartpole" and "input_scale" in settings:
            if not np.array_equal(
                np.asarray(settings["input_scale"], dtype=np.float64), probe["input_scale"]
            ):
                raise CriticLandscapeError(
                    f"{where}: the probe's input_scale {probe['input_scale'].tolist()} is not "
                    f"the run's {settings['input_scale']}: its critic inputs are on another scale"
                )


def probe_reference_batch(
    probe: NcData, critic: Critic, center: np.ndarray, td_form: str, gamma: float
) -> ReferenceBatch:
    """The probe's transitions as a reference batch, targets frozen with the run's ``center``
    critic (P,) in its resolved ``td_form`` (si2001, semi_gradient or residual)."""
    x = values_in(probe, "probe_critic_input", ("sample", "critic_input"))
    if isinstance(critic, MLPSpec) and x.shape[1] != critic.n_in:
        raise CriticLandscapeError(
            f"the probe's critic input has width {x.shape[1]}, the critic takes {critic.n_in} inputs"
        )
    return reference_batch(
        critic,
        center,
        x,
        values_in(probe, "probe_prev_critic_input", ("sample", "critic_input")),
        values_in(probe, "probe_reward"),
        values_in(probe, "probe_failed"),
        gamma,
        td_form,
    )


def probe_by_reference(ds: NcData, landscape: str | Path) -> NcData:
    """A probe landscape to write at ``landscape`` with its probe by reference: the variables
    of :data:`PROBE_BATCH` left out and ``probe_file`` stored relative to the results root.

    ds: the landscape as computed, whose attribute ``probe_file`` is the probe's path as given
    to the job. Before anything is left out, each variable is checked to be exactly what a
    reader will put back (dims, dtype, values, attributes) from the probe, whose sha256 must be
    the landscape's ``probe_sha256``."""
    probe = Path(str(ds.attrs[PROBE_FILE_ATTR]))
    if not probe.is_file():
        raise CriticLandscapeError(f"{landscape}: its probe file {probe} does not exist")
    actual = file_sha256(probe)
    if actual != ds.attrs.get(PROBE_HASH_ATTR):
        raise CriticLandscapeError(
            f"{landscape}: probe file {probe} has sha256 {actual}, the landscape was made on "
            f"{ds.attrs.get(PROBE_HASH_ATTR)}"
        )
    stored = read_file(probe, "probe", PROBE_BATCH.values())
    found = {n: (v.dims, v.values) for n, v in stored.variables.items()}
    for name, (dims, values, attrs) in batch_entries(found).items():
        var = ds.variables.get(name)
        same = (
            var is not None
            and var.dims == dims
            and var.values.dtype == values.dtype
            and np.array_equal(var.values, values)
            and var.attrs == attrs
            and (name in ds.coords) == (name in PROBE_BATCH_COORDS)
        )
        if not same:
            raise CriticLandscapeError(
                f"{landscape}: variable {name!r} is not the probe's {PROBE_BATCH[name]!r} of "
                f"{probe}: the landscape cannot hold its batch by reference"
            )
    return NcData(
        variables={n: v for n, v in ds.variables.items() if n not in PROBE_BATCH},
        coords=[n for n in ds.coords if n not in PROBE_BATCH],
        attrs={**ds.attrs, PROBE_FILE_ATTR: relative_probe_path(probe, landscape)},
    )
