"""The states the truth is measured on (docs/truth.md, "The batches").

* ``own``: the states x(t) the episode's recorded steps reached (``record_next_state``, the state
  of ``record_critic_input``), in step order;
* ``probe``: the probe's states (``probe_state``, comparable/probe.py);
* ``onpolicy``: states pooled from the system's other training runs (:func:`onpolicy_pool`):
  every recorded step of the runs whose seed is not the measured run's (leave-one-seed-out), a
  seeded draw of at most ``size`` of them, hashed (sha256 of the pool's bytes), so that no run is
  measured on a pool holding its own states. :func:`coverage` measures how close the run's own
  states come to the pool.

Failure states (the step that failed: the episode ended there) and non-finite rows are left out
of every batch. The functions here take and return arrays; the run files are read by
:func:`pool_sources`, at the edge.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.files.ncfile import NcData, values_in
from critic_landscape.truth.defaults import DEFAULT_POOL_SEED, DEFAULT_POOL_SIZE


class States(NamedTuple):
    """A batch: states (N, state_dim) and their recorded critic inputs (N, critic_input)."""

    states: np.ndarray
    inputs: np.ndarray


def usable(states: np.ndarray, inputs: np.ndarray, failed: np.ndarray) -> States:
    """The rows that are finite and no failure step."""
    x, xc = np.asarray(states, np.float64), np.asarray(inputs, np.float64)
    keep = (np.asarray(failed) == 0) & np.all(np.isfinite(x), axis=1)
    keep &= np.all(np.isfinite(xc), axis=1)
    return States(np.ascontiguousarray(x[keep]), np.ascontiguousarray(xc[keep]))


def recorded_states(ds: NcData, episodes: Sequence[int] | None = None) -> States:
    """The usable states reached by the recorded steps of ``episodes`` (None: every recorded
    episode) of a run, ordered by episode and step."""
    ep = values_in(ds, "record_episode")
    rows = np.flatnonzero(np.isin(ep, episodes) if episodes is not None else np.ones(ep.size, bool))
    order = rows[np.lexsort((values_in(ds, "record_t")[rows], ep[rows]))]
    return usable(
        values_in(ds, "record_next_state", ("record", ...))[order],
        values_in(ds, "record_critic_input", ("record", ...))[order],
        values_in(ds, "record_failed")[order],
    )


def probe_states(probe: NcData) -> States:
    """The usable states of a probe file."""
    return usable(
        values_in(probe, "probe_state", ("sample", ...)),
        values_in(probe, "probe_critic_input", ("sample", ...)),
        values_in(probe, "probe_failed"),
    )


def subsample(states: States, size: int, seed: int = DEFAULT_POOL_SEED) -> States:
    """At most ``size`` rows of ``states`` drawn without replacement by
    ``np.random.default_rng(seed)``, kept in their order (all of them if there are fewer)."""
    if size < 1:
        raise CriticLandscapeError(f"the sample size must be >= 1, got {size}")
    n = states.states.shape[0]
    if n <= size:
        return states
    pick = np.sort(np.random.default_rng(seed).choice(n, size, replace=False))
    return States(
        np.ascontiguousarray(states.states[pick]), np.ascontiguousarray(states.inputs[pick])
    )


class Pool(NamedTuple):
    """The on-policy pool: states, inputs, the seed each came from (N,), and its sha256."""

    states: np.ndarray
    inputs: np.ndarray
    source_seed: np.ndarray
    sha256: str


def onpolicy_pool(
    sources: Mapping[int, States], held_out_seed: int, size: int = DEFAULT_POOL_SIZE,
    seed: int = DEFAULT_POOL_SEED,
) -> Pool:  # fmt: skip
    """The pool for the run of ``held_out_seed``: at most ``size`` states drawn without
    replacement (``np.random.default_rng(seed)``, kept in source order) from the states of every
    other seed in ``sources`` (seed -> :class:`States`), in increasing seed order."""
    others = sorted(s for s in sources if s != held_out_seed)
    if not others:
        raise CriticLandscapeError(
            f"the on-policy pool of seed {held_out_seed} has no other seed's runs to draw from "
            f"(seeds given: {sorted(sources)})"
        )
    if size < 1:
        raise CriticLandscapeError(f"the on-policy pool size must be >= 1, got {size}")
    x = np.concatenate([sources[s].states for s in others])
    xc = np.concatenate([sources[s].inputs for s in others])
    src = np.concatenate([np.full(sources[s].states.shape[0], s, np.int64) for s in others])
    if x.shape[0] == 0:
        raise CriticLandscapeError(f"the runs of seeds {others} have no usable recorded states")
    if x.shape[0] > size:
        pick = np.sort(np.random.default_rng(seed).choice(x.shape[0], size, replace=False))
        x, xc, src = x[pick], xc[pick], src[pick]
    x, xc = np.ascontiguousarray(x), np.ascontiguousarray(xc)
    digest = hashlib.sha256(x.tobytes() + xc.tobytes() + src.tobytes()).hexdigest()
    return Pool(x, xc, src, digest)


def coverage(own_inputs: np.ndarray, pool_inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(distance (N,) of each own critic input to its nearest pool input, the pool's own
    nearest-neighbour spacing (M,)), Euclidean in the scaled critic input [x / scale, u]."""
    from scipy.spatial import cKDTree

    tree = cKDTree(pool_inputs)
    d_own, _ = tree.query(own_inputs, k=1)
    spacing = (
        tree.query(pool_inputs, k=2)[0][:, 1] if pool_inputs.shape[0] > 1 else np.full(1, np.nan)
    )
    return np.asarray(d_own, np.float64), np.asarray(spacing, np.float64)


def pool_sources(
    paths: Sequence[str | Path], system: str, n_in: int, own_path: str | Path | None = None
) -> dict[int, States]:
    """seed -> the usable recorded states of the run files ``paths`` (the edge: file I/O),
    each checked to be of ``system`` with a critic of ``n_in`` inputs; the measured run's own
    file is refused, as are two files of one seed."""
    from critic_landscape.files.contracts import spec_from_attrs
    from critic_landscape.files.runs import read_run

    out: dict[int, States] = {}
    for path in paths:
        where = f"pool run file {path}"
        if own_path is not None and Path(path).resolve() == Path(own_path).resolve():
            raise CriticLandscapeError(
                f"{where} is the measured run itself: the on-policy pool holds other runs only"
            )
        ds = read_run(
            path,
            variables=("episode", "record_episode", "record_t", "record_next_state",
                       "record_critic_input", "record_failed"),
        )  # fmt: skip
        if str(ds.attrs.get("system")) != system:
            raise CriticLandscapeError(
                f"{where} is of system {ds.attrs.get('system')!r}, the measured run of {system!r}"
            )
        width = spec_from_attrs(ds.attrs, "critic_spec", where).n_in
        if width != n_in:
            raise CriticLandscapeError(
                f"{where}: its critic input has width {width}, the measured critic takes {n_in}"
            )
        seed = int(ds.attrs.get("seed", -1))
        if seed in out:
            raise CriticLandscapeError(f"{where}: a second run of seed {seed} in the pool")
        out[seed] = recorded_states(ds)
    return out
