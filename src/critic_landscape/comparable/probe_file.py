"""Reading a probe file and turning it into a run's reference batch (docs/landscape.md,
"Comparable landscapes").

The probe (kind ``probe``, written by :mod:`critic_landscape.comparable.probe`, variables
``contracts.PROBE_REQUIRED``) holds fixed transitions of one system; a landscape on it scores a
run's critic on those transitions with targets from the run's own centre critic in the run's TD
form. Reading needs netCDF4 alone, like the landscape job.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.files.ncfile import NcData, file_kind, read_file, values_in
from critic_landscape.files.probe_ref import file_sha256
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
