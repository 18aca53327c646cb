"""The representative runs of a system: one per outcome, by :data:`REPRESENTATIVE_RULE`.

Input: the evaluation JSON files of one system (:func:`critic_landscape.analysis.job_json.evaluation_json`,
one per seed). Output: ``results/representative/{system}.json``
(:func:`write_representative`), which Table 1, the figures and the interactive page all read, so
that a run is never picked by hand. The outcome of a run (:func:`run_outcome`) and its control
result (:func:`control_result`) are defined here too, for the tables that report them.

Plain Python on the records, without pandas: this job is small.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.job_json import read_json_files
from critic_landscape.files.io import write_json

REPRESENTATIVE_RULE = (
    "Each system has a representative run per outcome: the converged runs are those whose "
    "frozen final policy runs the evaluation horizon without failure, the failed runs the others "
    "(a diverged run is failed, and so is an off-policy spacecraft run whose final attitude error "
    "exceeds 0.01 rad); the representative of an outcome is the seed whose normalized "
    "cost J~_H is the median of that outcome's seeds (the lower median for an even number of "
    "seeds; equal costs are ordered by seed, a missing cost counts as the worst). An outcome "
    "without seeds has no representative."
)
# The outcomes of a run, in the order of tables and figures.
OUTCOMES = ("converged", "failed")


def run_outcome(record: Mapping[str, Any]) -> str:
    """``converged`` if the frozen final policy ran the evaluation horizon without failure and
    the run did not diverge, else ``failed``. An off-policy evaluation also says whether the
    policy settled (``converged``: the spacecraft's attitude within 0.01 rad at the end,
    docs/offpolicy.md); one that did not is failed too."""
    if bool(record.get("failed")) or bool(record.get("diverged")):
        return "failed"
    return "converged" if bool(record.get("converged", True)) else "failed"


def control_result(record: Mapping[str, Any]) -> str:
    """``stable`` if the frozen final policy ran the whole evaluation horizon without failure."""
    return "unstable" if bool(record.get("failed")) else "stable"


def _cost_key(record: Mapping[str, Any]) -> tuple[float, int]:
    cost = record.get("normalized_cost")
    try:
        cost = float(cost)
    except (TypeError, ValueError):
        cost = math.inf
    if not math.isfinite(cost):
        cost = math.inf
    return cost, int(record["seed"])


def _check_one_system(records: Sequence[Mapping[str, Any]]) -> None:
    if not records:
        raise CriticLandscapeError("no evaluation JSON files to choose a representative run from")
    systems = {r.get("system") for r in records}
    if len(systems) > 1:
        raise CriticLandscapeError(
            f"records of several systems {sorted(map(str, systems))}; choose per system"
        )
    seeds = [int(r["seed"]) for r in records]
    if len(set(seeds)) != len(seeds):
        raise CriticLandscapeError(f"duplicate seeds in evaluation JSON files: {sorted(seeds)}")


def choose_representative(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The median-cost run of ``records`` (evaluation JSON files of one system, one per seed).

    The lower median for an even number; equal costs ordered by seed, a missing cost the worst.
    Returns ``seed``, ``normalized_cost``, ``rank`` (0-based position in the cost order),
    ``n`` and ``seeds_by_cost``. :func:`choose_representatives` applies it per outcome.
    """
    _check_one_system(records)
    ordered = sorted(records, key=_cost_key)
    rank = (len(ordered) - 1) // 2
    chosen = ordered[rank]
    cost = _cost_key(chosen)[0]
    return {
        "seed": int(chosen["seed"]),
        "normalized_cost": cost if math.isfinite(cost) else None,
        "rank": rank,
        "n": len(ordered),
        "seeds_by_cost": [int(r["seed"]) for r in ordered],
    }


def choose_representatives(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The representative runs of one system by :data:`REPRESENTATIVE_RULE`.

    records: evaluation JSON files of one system, one per seed. Returns ``system``, ``n`` (seeds),
    ``rule`` and ``outcomes``: for each outcome of :data:`OUTCOMES` that has seeds, in that
    order, the :func:`choose_representative` of its seeds.
    """
    _check_one_system(records)
    outcomes = {}
    for outcome in OUTCOMES:
        group = [r for r in records if run_outcome(r) == outcome]
        if group:
            outcomes[outcome] = choose_representative(group)
    return {
        "system": records[0].get("system"),
        "n": len(records),
        "rule": REPRESENTATIVE_RULE,
        "outcomes": outcomes,
    }


def write_representative(evaluation_paths: Sequence[str | Path], out: str | Path) -> dict[str, Any]:
    """Choose a system's representative runs from its evaluation files and write them as JSON."""
    rep = choose_representatives(read_json_files(evaluation_paths))
    write_json(rep, out)
    return rep


def representative_seeds(representative: Mapping[str, Any]) -> dict[str, int]:
    """outcome -> seed of a :func:`choose_representatives` record, in the order of OUTCOMES."""
    return {o: int(entry["seed"]) for o, entry in representative["outcomes"].items()}


def representative_outcomes(paths: Iterable[str | Path]) -> dict[tuple[str, int], str]:
    """(system, seed) -> outcome of every representative run in the representative JSON files at
    ``paths`` (one per system, :func:`write_representative`)."""
    return {
        (rep["system"], seed): outcome
        for rep in read_json_files(paths)
        for outcome, seed in representative_seeds(rep).items()
    }
