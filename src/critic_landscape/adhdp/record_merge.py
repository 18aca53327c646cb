"""Merging the recorded episodes of record files (rule record) into a run's (rule train).

Array-level, so that both the xarray reader (:func:`critic_landscape.adhdp.training.with_records`)
and the landscape job's numpy-only reader (:mod:`critic_landscape.landscape.run_landscape`) use the
same rule: records must be of the run's system and seed, an episode already present is kept
from where it first appears, and the steps are ordered by episode, then step.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.files.contracts import RECORD_VARIABLES

Arrays = Mapping[str, np.ndarray]


def recorded_list(attrs: Mapping[str, Any]) -> list[int]:
    """The ``recorded_episodes`` attribute (JSON list) as ints."""
    return [int(e) for e in json.loads(attrs["recorded_episodes"])]


def merge_records(
    run: Arrays, run_attrs: Mapping[str, Any], records: Sequence[tuple[Arrays, Mapping[str, Any]]]
) -> tuple[dict[str, np.ndarray] | None, list[int]]:
    """The run's RECORD_VARIABLES (record axis first) with the new episodes of ``records`` added.

    records: (arrays, attrs) of each record file. Returns (merged arrays ordered by episode and
    step, or None when no record adds an episode; the recorded episodes, sorted).
    """
    have = recorded_list(run_attrs)
    parts = [{name: np.asarray(run[name]) for name in RECORD_VARIABLES}]
    for arrays, attrs in records:
        for key in ("system", "seed"):
            if str(attrs.get(key)) != str(run_attrs.get(key)):
                raise CriticLandscapeError(
                    f"records of {key} {attrs.get(key)!r} do not belong to the run of "
                    f"{key} {run_attrs.get(key)!r}"
                )
        new = [e for e in recorded_list(attrs) if e not in have]
        if new:
            rows = np.isin(np.asarray(arrays["record_episode"]), new)
            parts.append({name: np.asarray(arrays[name])[rows] for name in RECORD_VARIABLES})
            have += new
    if len(parts) == 1:
        return None, sorted(have)
    merged = {name: np.concatenate([p[name] for p in parts]) for name in RECORD_VARIABLES}
    order = np.lexsort((merged["record_t"], merged["record_episode"]))
    return {name: values[order] for name, values in merged.items()}, sorted(have)
