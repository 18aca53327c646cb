"""The prospective test's snapshots: episodes taken before the outcomes split.

A landscape "predicts" the final outcome only if it is taken before the run shows that outcome.
On the cart-pole the outcome shows as the first trial that balances the whole episode
(``max_steps`` steps without failure): from then on a converged run's reference episode is
6000 steps long. :func:`first_success` finds that trial in a run file's ``episode_length``;
:func:`choose_early_episodes` turns the measured distribution of first successes into the
early snapshots (``comparable.early_episodes``), all before the earliest first success of any
run; :func:`undefined_early` counts the runs that end before an early episode (their early
landscape is undefined). docs/statistics.md, "The prospective test".

Run files are read with netCDF4 alone (:mod:`critic_landscape.ncfile`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.ncfile import read_nc, values_in

#: Fractions of the last clean episode (the one before the earliest first success) the
#: default choice takes: a quarter, a half and all of the way.
DEFAULT_FRACTIONS: tuple[float, ...] = (0.25, 0.5, 1.0)
#: Quantiles of the first-success distribution reported beside the choice.
REPORT_QUANTILES: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 1.0)


def first_success(episode_length: Sequence[int] | np.ndarray, max_steps: int) -> int | None:
    """The first 1-based episode that ran ``max_steps`` steps (balanced throughout), or None."""
    lengths = np.asarray(episode_length).ravel()
    if max_steps < 1:
        raise CriticLandscapeError(f"max_steps must be positive, got {max_steps}")
    hits = np.flatnonzero(lengths >= max_steps)
    return int(hits[0]) + 1 if hits.size else None


def run_first_success(run_path: str | Path) -> dict[str, Any]:
    """A run file's first success and how it ended: ``system``, ``seed``, ``episodes_run``,
    ``diverged``, ``success`` (0/1, final episode ran max_steps), ``max_steps``,
    ``stop_at_success`` (the run's setting: training stops at the first success),
    ``first_success`` (episode, None when it never balanced) and ``successes`` (episodes
    that balanced)."""
    ds = read_nc(
        run_path,
        kind="run",
        required=("episode", "episode_length"),
        what="run file",
        variables=("episode", "episode_length"),
    )
    try:
        config = json.loads(ds.attrs["config"])
        max_steps = int(config["max_steps"])
    except (KeyError, TypeError, ValueError, json.JSONDecodeError):
        raise CriticLandscapeError(f"run file {run_path}: no max_steps in its config") from None
    lengths = values_in(ds, "episode_length")
    return {
        "system": str(ds.attrs.get("system", "unknown")),
        "seed": int(ds.attrs.get("seed", -1)),
        "episodes_run": int(ds.attrs.get("episodes_run", lengths.size)),
        "diverged": int(ds.attrs.get("diverged", 0)),
        "success": int(ds.attrs.get("success", 0)),
        "max_steps": max_steps,
        "stop_at_success": bool(config.get("stop_at_success", False)),
        "first_success": first_success(lengths, max_steps),
        "successes": int(np.sum(lengths >= max_steps)),
    }


def choose_early_episodes(
    first_successes: Iterable[int | None], fractions: Sequence[float] = DEFAULT_FRACTIONS
) -> dict[str, Any]:
    """Early snapshots before any run's first success, from the measured first successes.

    first_successes: per run, its first balancing episode (None: never). With E the earliest
    first success, the episodes are max(1, floor(f (E - 1))) for each fraction f in (0, 1]
    (default a quarter, half and all of the E - 1 episodes before it), duplicates merged: every
    one is before any run's first success, so no landscape of them has seen a balancing
    episode. Returns ``episodes`` (ascending), ``earliest``, ``quantiles`` (of the first
    successes, :data:`REPORT_QUANTILES` -> episode, ``numpy.quantile`` linear), ``n_runs``,
    ``n_success`` (runs that ever balanced) and ``rule`` (the rule in words). Refuses when
    no run balanced, or when the earliest success is episode 1 (nothing before it).
    """
    values = list(first_successes)
    done = np.array([int(v) for v in values if v is not None], dtype=float)
    for f in fractions:
        if not (0 < float(f) <= 1):
            raise CriticLandscapeError(f"fractions must lie in (0, 1], got {f}")
    if done.size == 0:
        raise CriticLandscapeError(
            f"none of the {len(values)} runs ever balanced: no first success to choose early episodes from"
        )
    earliest = int(done.min())
    if earliest < 2:
        raise CriticLandscapeError(
            "a run balanced in episode 1: there is no episode before the outcomes split"
        )
    episodes = sorted({max(1, math.floor(float(f) * (earliest - 1))) for f in fractions})
    quantiles = {float(q): float(np.quantile(done, q)) for q in REPORT_QUANTILES}
    return {
        "episodes": episodes,
        "earliest": earliest,
        "quantiles": quantiles,
        "n_runs": len(values),
        "n_success": int(done.size),
        "rule": (
            "episodes max(1, floor(f (E - 1))) for f in "
            f"{', '.join(f'{float(f):g}' for f in fractions)}, E = {earliest} the earliest first "
            "success (first episode to balance max_steps steps) of any run"
        ),
    }


def undefined_early(
    runs: Sequence[Mapping[str, Any]], episodes: Sequence[int]
) -> dict[int, list[tuple[str, int]]]:
    """Per early episode, the (system, seed) of runs that ended before it (``episodes_run`` <
    episode: stopped at success, or diverged), whose landscape there is undefined."""
    return {
        int(k): [(str(r["system"]), int(r["seed"])) for r in runs if int(r["episodes_run"]) < k]
        for k in episodes
    }
