"""The probe batch's settings per model: defaults, the keys a config may set, and their checks
(config.yaml's ``probe`` section; docs/landscape.md, "Comparable landscapes"). Apart from the
probe's rollouts (:mod:`critic_landscape.comparable.probe`), so that checking a config imports no
dynamics and no numba: the workflow checks it whenever Snakemake starts, in every SLURM job too."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from critic_landscape import CriticLandscapeError
from critic_landscape.settings.checks import finite_real, known_name, whole_number

# Per-model defaults of the probe settings (config key probe.{model}; docs/landscape.md says
# why and shows the coverage). cart-pole: 100 rollouts of at most 200 steps from +-1/4 of
# input_scale; a random bang-bang pole falls within 8-60 steps, so the probe holds ~1900 steps
# and 100 failures. spacecraft: 24 rollouts of at most 500 steps (5 s) from attitudes up to
# half the limit, the PD gains scaled from 0 to 1 over the rollouts, torque noise 0.3 and
# offsets up to 1.5 (the low-gain rollouts spin up to the rate or angle limit: failures), every
# 4th transition kept: ~2200 steps, 12 failures.
PROBE_DEFAULTS: dict[str, dict[str, Any]] = {
    "cartpole": {
        "rollouts": 100, "steps": 200, "spread": 0.25, "noise": 0.0, "bias": 0.0, "stride": 1,
    },
    "spacecraft": {
        "rollouts": 24, "steps": 500, "spread": 0.5, "noise": 0.3, "bias": 1.5, "stride": 4,
    },
}  # fmt: skip
PROBE_KEYS = ("rollouts", "steps", "seed", "spread", "noise", "bias", "stride")


def probe_settings(model: str, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The probe settings of ``model``: its defaults, ``overrides`` (None values ignored), checked.

    rollouts, steps, stride: positive integers (steps: the most per rollout; stride: every
    stride-th transition of a rollout is kept, and its failure step); seed: a non-negative
    integer; spread: fraction of the state range in (0, 1]; noise: >= 0 (spacecraft torque
    noise in actor-output units; the cart-pole's actions are random anyway and take none).
    """
    if model not in PROBE_DEFAULTS:
        raise CriticLandscapeError(
            f"no probe for model {model!r} (known: {', '.join(PROBE_DEFAULTS)})"
        )
    out: dict[str, Any] = {**PROBE_DEFAULTS[model], "seed": 0}
    for key, value in (overrides or {}).items():
        known_name(key, PROBE_KEYS, "probe setting")
        if value is not None:
            out[key] = value
    for key in ("rollouts", "steps", "seed", "stride"):
        out[key] = whole_number(out[key], f"probe setting {key!r}", 0 if key == "seed" else 1)
    for key, low_open in (("spread", True), ("noise", False), ("bias", False)):
        if low_open:
            bounds = {"above": 0, "maximum": 1, "what": "a number in (0, 1]"}
        else:
            bounds = {"minimum": 0, "what": "a number >= 0"}
        out[key] = finite_real(out[key], f"probe setting {key!r}", strict=True, **bounds)
    for key in ("noise", "bias"):
        if model == "cartpole" and out[key] != 0.0:
            raise CriticLandscapeError(
                f"probe setting {key!r} is the spacecraft's torque {key}; the cart-pole "
                "probe's actions are random already: leave it 0"
            )
    return out


def probe_overrides(config: Mapping[str, Any] | None, model: str) -> dict[str, Any]:
    """The probe settings a config asks for ``model``: ``probe.seed`` and ``probe.{model}.*``
    (config.yaml's ``probe`` section; absent keys take :data:`PROBE_DEFAULTS`)."""
    section = (config or {}).get("probe") or {}
    if not isinstance(section, Mapping):
        raise CriticLandscapeError(f"config key 'probe' must be a mapping, got {section!r}")
    own = section.get(model) or {}
    if not isinstance(own, Mapping):
        raise CriticLandscapeError(f"config key 'probe.{model}' must be a mapping, got {own!r}")
    out = dict(own)
    if "seed" in section:
        out["seed"] = section["seed"]
    return out
