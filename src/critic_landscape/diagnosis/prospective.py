"""The prospective test's snapshots: episodes taken before the outcomes split.

A landscape "predicts" the final outcome only if it is taken before the run shows that outcome.
On the cart-pole the outcome shows as the first trial that balances the whole episode
(``max_steps`` steps without failure): from then on a converged run's reference episode is
6000 steps long. :func:`first_success` finds that trial in a run file's ``episode_length``;
:func:`choose_early_episodes` turns the measured distribution of first successes into the
early snapshots (``comparable.early_episodes``): the episodes before a tenth, a quarter and
half of the runs that ever balance have balanced; :func:`undefined_early` counts the runs that end before an early episode (their early
landscape is undefined). docs/statistics.md, "The prospective test".

Run files are read with netCDF4 alone (:mod:`critic_landscape.files.ncfile`).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.files.ncfile import read_nc, values_in

#: Quantiles of the first-success distribution the default choice stops before: the early
#: episodes are the last episodes before a tenth, a quarter and half of the runs that ever
#: balance have done so.
DEFAULT_QUANTILES: tuple[float, ...] = (0.1, 0.25, 0.5)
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
        settings = json.loads(ds.attrs["config"])
        max_steps = int(settings["max_steps"])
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
        "stop_at_success": bool(settings.get("stop_at_success", False)),
        "first_success": first_success(lengths, max_steps),
        "successes": int(np.sum(lengths >= max_steps)),
    }


def choose_early_episodes(
    first_successes: Iterable[int | None], quantiles: Sequence[float] = DEFAULT_QUANTILES
) -> dict[str, Any]:
    """Early snapshots from the measured first successes: the episode before each quantile.

    first_successes: per run, its first balancing episode (None: never). For each q of
    ``quantiles`` in (0, 1), Q_q is the q-quantile of the first successes of the runs that
    balance (``numpy.quantile``, ``method="inverted_cdf"``: an episode some run really first
    balanced in) and the early episode is max(1, Q_q - 1), the last episode before it;
    duplicates are merged. So at the q-episode fewer than a fraction q of the runs that will
    balance have balanced, and the smallest quantile's episode is usually before any has.
    Returns ``episodes`` (ascending), ``earliest`` (the earliest first success),
    ``first_success_quantiles`` (q -> Q_q), ``report_quantiles`` (:data:`REPORT_QUANTILES`
    -> first success), ``balanced_by`` (episode -> runs that had balanced by its end: their
    landscape there has seen a balancing episode), ``n_runs``, ``n_success`` and ``rule``.
    Refuses when no run ever balanced.
    """
    values = list(first_successes)
    done = np.sort(np.array([int(v) for v in values if v is not None], dtype=float))
    for q in quantiles:
        if not (0 < float(q) < 1):
            raise CriticLandscapeError(f"quantiles must lie in (0, 1), got {q}")
    if not quantiles:
        raise CriticLandscapeError("no quantiles to choose early episodes at")
    if done.size == 0:
        raise CriticLandscapeError(
            f"none of the {len(values)} runs ever balanced: no first success to choose early episodes from"
        )
    at = {float(q): int(np.quantile(done, q, method="inverted_cdf")) for q in quantiles}
    episodes = sorted({max(1, e - 1) for e in at.values()})
    return {
        "episodes": episodes,
        "earliest": int(done[0]),
        "first_success_quantiles": at,
        "report_quantiles": {
            float(q): int(np.quantile(done, q, method="inverted_cdf")) for q in REPORT_QUANTILES
        },
        "balanced_by": {k: int(np.sum(done <= k)) for k in episodes},
        "n_runs": len(values),
        "n_success": int(done.size),
        "rule": (
            "the last episode before the q-quantile (inverted CDF) of the first successes "
            f"(first episode to balance max_steps steps) of the {int(done.size)} runs that "
            f"balance, q = {', '.join(f'{float(q):g}' for q in quantiles)}"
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
