"""The workflow's config.yaml checked across its keys, before any job is planned.

The JSON schema (workflow/schemas/config.schema.yaml) checks each key on its own; the checks
here are those a schema cannot state: numbers that must be finite anywhere, keys that name
other keys (a projection, a snapshot, a system), and the sections whose settings the package
validates (each system's training settings, the probes, the settings-sweep grid). Each refusal is
a :class:`ConfigKeyError` naming the key at fault; workflow/rules/common.smk turns it into
Snakemake's ``config.yaml: KEY: message``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from critic_landscape import CriticLandscapeError
from critic_landscape.settings.adhdp import is_offpolicy, resolve_settings
from critic_landscape.settings.checks import non_finite_numbers


class ConfigKeyError(CriticLandscapeError):
    """A refusal of the workflow's config naming the key at fault (``key``) and why (``reason``)."""

    def __init__(self, key: str, reason: Any):
        self.key = key
        self.reason = str(reason)
        super().__init__(f"{key}: {self.reason}")


def canonical(value: Any) -> Any:
    """A copy of a JSON-like value with sorted keys, so that Snakemake's params record is stable."""
    return json.loads(json.dumps(value, sort_keys=True))


#: Config keys renamed, old dotted key -> new: a config still naming the old one is refused by
#: name before the schema check (whose "additional property" error would not say the new key).
RENAMED_KEYS: dict[str, str] = {"diagnosis.sensitivity": "diagnosis.settings_sweep"}


def check_renamed_keys(config: Mapping[str, Any]) -> None:
    """Refuse a key of :data:`RENAMED_KEYS`' old names, naming its new one."""
    for old, new in RENAMED_KEYS.items():
        here: Any = config
        for part in old.split("."):
            here = here.get(part) if isinstance(here, Mapping) else None
        if here is not None:
            raise ConfigKeyError(old, f"renamed {new}")


def check_finite(config: Mapping[str, Any]) -> None:
    """Refuse NaN and infinities anywhere in the config.

    YAML reads .nan and .inf as floats, and JSON schema bounds such as minimum: 0 let NaN
    through (every comparison with NaN is false) and inf too; a NaN margin or duration would
    only fail deep inside a job, or not at all.
    """
    found = non_finite_numbers(dict(config))
    if found:
        key, value = found[0]
        also = ", ".join(k for k, _ in found[1:])
        others = f" (also {also})" if also else ""
        raise ConfigKeyError(key, f"{value} is not a finite number{others}")


def checked_settings(config: Mapping[str, Any]) -> tuple[dict, dict]:
    """Training settings of every system, validated by resolve_settings, and its recordings.

    Returns (settings, recordings). The settings are the train rule's; recording settings
    (snapshot_episodes, record_every) change what is recorded, never the training, so they are
    emptied there and the rule record replays the training for them (docs/pipeline.md). They
    are validated with the numbered snapshots added to snapshot_episodes, so that a snapshot
    beyond a system's episodes is refused naming the system. recordings[name] holds the
    system's own snapshot_episodes and its evolution stride: its own record_every, else
    evolution.every.
    """
    extra = sorted(e for e in config["snapshots"] if isinstance(e, int))
    evolution = config["evolution"]
    settings, recordings = {}, {}
    for name, entry in config["systems"].items():
        entry = dict(entry)
        own = {
            "snapshot_episodes": entry.get("snapshot_episodes", []),
            "record_every": entry.get("record_every", 0) or evolution["every"],
        }
        if extra:
            entry["snapshot_episodes"] = sorted(
                set(entry.get("snapshot_episodes", [])) | set(extra)
            )
        try:
            resolved = resolve_settings(name, {"systems": {name: entry}})
        except CriticLandscapeError as exc:
            raise ConfigKeyError(f"systems.{name}", exc) from None
        if is_offpolicy(resolved):
            # an off-policy run samples its snapshots' replay batches while it trains: no
            # replay afterwards, so its snapshot episodes are the train rule's settings
            settings[name] = canonical(resolved)
            recordings[name] = canonical({"snapshot_episodes": [], "record_every": 0})
            continue
        settings[name] = canonical({**resolved, "snapshot_episodes": [], "record_every": 0})
        recordings[name] = canonical(own)
    return settings, recordings


def checked_probes(config: Mapping[str, Any], settings: Mapping[str, dict]) -> dict[str, dict]:
    """The probe settings of every ADHDP system (settings.probe.probe_settings), refused by key."""
    from critic_landscape.settings.probe import probe_overrides, probe_settings

    out = {}
    for name, resolved in settings.items():
        if is_offpolicy(resolved):
            continue
        model = resolved["model"]
        try:
            out[name] = canonical(probe_settings(model, probe_overrides(config, model)))
        except CriticLandscapeError as exc:
            raise ConfigKeyError(f"probe.{model}", exc) from None
    return out


def among(key: str, value: Any, known: list, what: str) -> None:
    """Refuse ``value`` of ``key`` unless it is one of ``known`` (the config's ``what``)."""
    if value not in known:
        raise ConfigKeyError(key, f"{value!r} is not among {what} ({', '.join(map(str, known))})")


def check_cross_references(config: Mapping[str, Any], settings: Mapping[str, dict]) -> None:
    """Keys that refer to other keys: tables.*, pd.system."""
    tables = config["tables"]
    among("tables.projection", tables["projection"], list(config["projections"]), "projections")
    among("tables.episode", tables["episode"], list(config["snapshots"]), "snapshots")
    pd_system = config["pd"]["system"]
    if pd_system is not None:
        if pd_system not in settings:
            raise ConfigKeyError(
                "pd.system",
                f"{pd_system!r} is not among systems ({', '.join(settings)}); "
                "name a spacecraft system or set it to null",
            )
        if settings[pd_system]["model"] != "spacecraft":
            raise ConfigKeyError(
                "pd.system",
                f"{pd_system!r} has model {settings[pd_system]['model']!r}; "
                "the PD baseline needs a spacecraft system",
            )


def check_comparison(config: Mapping[str, Any]) -> None:
    """comparison.*: its systems, plane and episode exist."""
    comparison = config["comparison"]
    if not comparison["enabled"]:
        return
    if not comparison["runs"]:
        raise ConfigKeyError("comparison.runs", "is empty; name the runs to compare")
    for i, run in enumerate(comparison["runs"]):
        among(f"comparison.runs[{i}].system", run["system"], list(config["systems"]), "systems")
    among("comparison.projection", comparison["projection"], list(config["projections"]), "projections")  # fmt: skip
    among("comparison.episode", comparison["episode"], list(config["snapshots"]), "snapshots")


def check_diagnosis(config: Mapping[str, Any]) -> None:
    """diagnosis.*: the batches, the indices and the settings-sweep grid, checked by name."""
    from critic_landscape.comparable.settings_sweep import check_sweep_grid

    diagnosis, comparable = config["diagnosis"], config["comparable"]
    if "own" not in diagnosis["batches"]:
        raise ConfigKeyError("diagnosis.batches", "must hold own (today's landscapes)")
    batches = list(comparable["batches"])
    made = batches if comparable["enabled"] else []
    missing = [b for b in diagnosis["batches"] if b != "own" and b not in made]
    # a disabled diagnosis reads no batch, so turning the comparable landscapes off alone is fine
    if missing and diagnosis["enabled"]:
        raise ConfigKeyError(
            "diagnosis.batches",
            f"{', '.join(missing)} not made: comparable.enabled is {comparable['enabled']} and "
            f"comparable.batches is [{', '.join(batches)}]",
        )
    sens = diagnosis["settings_sweep"]
    among("diagnosis.settings_sweep.batch", sens["batch"], list(diagnosis["batches"]), "diagnosis.batches")  # fmt: skip
    try:
        check_sweep_grid(sens["grid"])
    except CriticLandscapeError as exc:
        raise ConfigKeyError("diagnosis.settings_sweep.grid", exc) from None


def check_td_spectrum(config: Mapping[str, Any]) -> None:
    """td_spectrum.pairs: two different systems each. A pair naming a system the config does
    not train is left out (a --configfile that replaces systems, e.g. config/power.yaml)."""
    for i, pair in enumerate(config["td_spectrum"]["pairs"]):
        if pair[0] == pair[1]:
            raise ConfigKeyError(
                f"td_spectrum.pairs[{i}]", f"names {pair[0]!r} twice; a pair is two systems"
            )


def check_forecast(config: Mapping[str, Any]) -> None:
    """forecast: training seeds among the seeds, and held-out seeds left; each protocol id
    given to one trained system."""
    forecast = config.get("forecast", {})
    if not forecast.get("enabled", False):
        return
    seeds = set(config["seeds"])
    training = forecast.get("training_seeds", [])
    missing = sorted(set(training) - seeds)
    if missing:
        raise ConfigKeyError(
            "forecast.training_seeds", f"seeds {missing} are not among the config's seeds"
        )
    if training and not seeds - set(training):
        raise ConfigKeyError(
            "forecast.training_seeds", "holds every seed: no seed is left to evaluate on"
        )
    # an id of a system the config does not train is left out (a --configfile that replaces
    # systems, e.g. config/power.yaml), as td_spectrum.pairs are
    ids = {s: i for s, i in forecast.get("protocol_ids", {}).items() if s in config["systems"]}
    if len(set(ids.values())) != len(ids):
        raise ConfigKeyError("forecast.protocol_ids", "gives one configuration id twice")


def check_paper_match(config: Mapping[str, Any], settings: Mapping[str, dict]) -> None:
    """paper_match.enabled: an ADHDP spacecraft system to compare, on the PCA final landscape."""
    if not config["paper_match"]["enabled"]:
        return
    if not any(not is_offpolicy(s) and s["model"] == "spacecraft" for s in settings.values()):
        raise ConfigKeyError("paper_match.enabled", "no ADHDP spacecraft system to compare")
    if "pca" not in config["projections"] or "final" not in config["snapshots"]:
        raise ConfigKeyError(
            "paper_match.enabled",
            "needs the pca projection and the final snapshot (the paper's PCA split)",
        )


def checked_config(config: Mapping[str, Any]) -> tuple[dict, dict, dict]:
    """Every check of the config, in the order the workflow has always made them; returns
    (settings, recordings, probe settings) of :func:`checked_settings` and :func:`checked_probes`."""
    check_finite(config)
    settings, recordings = checked_settings(config)
    probes = checked_probes(config, settings)
    check_cross_references(config, settings)
    check_comparison(config)
    check_diagnosis(config)
    check_td_spectrum(config)
    check_forecast(config)
    check_paper_match(config, settings)
    return settings, recordings, probes
