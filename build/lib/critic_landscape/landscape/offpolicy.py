"""Landscapes of off-policy runs (SAC, TD3, DDPG; docs/offpolicy.md): the critic match loss of a
fixed replay batch with precomputed targets, per Q head and for the mean of the heads.

For head j, ``L_j(w) = mean_i 1/2 (Q_w(s_i, a_i) - y_i)^2`` over the replay batch sampled at the
reference episode, y_i precomputed then (td_form ``replay``); the plane is made from head j's own
trajectory. The ``mean`` landscape is ``L(w_1, .., w_H) = mean_j L_j(w_j)`` in the joint space
of every head's weights (plane from the joint trajectory): its file stores the mean as ``loss``
and each head's ``L_j`` on the same plane as ``head_loss``. Its critic is a StackSpec with
``heads`` = H, whose batch stacks the H heads' rows (a head-index column added), so that every
tool that recomputes a landscape's loss from its file (indices, curvature) sees the mean loss.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.agents.networks import StackSpec
from critic_landscape.contracts import OFFPOLICY_RUN_REQUIRED, cf_attrs, spec_from_attrs
from critic_landscape.landscape.batch import REPLAY_FORM, ReferenceBatch
from critic_landscape.landscape.dataset import landscape_data
from critic_landscape.landscape.loss import grid_loss
from critic_landscape.landscape.projection import Plane
from critic_landscape.landscape.runs import check_landscape_request, episode_number, make_plane
from critic_landscape.ncfile import NcData, read_nc, values_in

MEAN_HEAD = "mean"


def read_offpolicy_run(path: str | Path) -> NcData:
    """An off-policy run file (kind ``offpolicy_run``, CriticRecorder), checked."""
    return read_nc(
        path, kind="offpolicy_run", required=OFFPOLICY_RUN_REQUIRED, what="off-policy run file"
    )


def head_names(ds: NcData) -> list[str]:
    """The run's Q head names (its ``critic`` coordinate), e.g. ["q1", "q2"]."""
    return [str(h) for h in values_in(ds, "critic")]


def check_head(ds: NcData, head: str | None, where: str = "run file") -> str:
    """``head`` if the run has it (or ``mean``); None means ``mean``. Unknown names are refused."""
    head = MEAN_HEAD if head is None else head
    known = [*head_names(ds), MEAN_HEAD]
    if head not in known:
        raise CriticLandscapeError(f"{where}: unknown head {head!r} (known: {', '.join(known)})")
    return head


def offpolicy_episode(ds: NcData, episode: Any, where: str = "run file") -> int:
    """``final``, ``mid`` or a number, as an episode whose replay batch the run holds."""
    ep = episode_number(ds, episode, where)
    have = sorted({int(e) for e in values_in(ds, "replay_episode")})
    if ep not in have:
        raise CriticLandscapeError(
            f"{where}: episode {ep} has no replay batch (batches at episodes {have}; "
            "CriticRecorder(snapshot_episodes=...) samples more)"
        )
    return ep


def head_trajectory(ds: NcData, head: str, where: str = "run file") -> tuple[StackSpec, np.ndarray]:
    """(spec, weights (E, P)) of one head, or of every head side by side for ``mean``."""
    spec = spec_from_attrs(ds.attrs, "critic_spec", where)
    if not isinstance(spec, StackSpec):
        raise CriticLandscapeError(f"{where}: critic_spec is not a layer stack (StackSpec)")
    w = values_in(ds, "critic_weights", ("episode", "critic", "critic_param")).astype(np.float64)
    if w.shape[2] != spec.head_params:
        raise CriticLandscapeError(
            f"{where}: critic_weights has {w.shape[2]} weights per head, critic_spec needs {spec.head_params}"
        )
    if head == MEAN_HEAD:
        return StackSpec(spec.sizes, spec.activation, heads=w.shape[1]), w.reshape(w.shape[0], -1)
    return spec, w[:, head_names(ds).index(head)]


def replay_reference_batch(ds: NcData, episode: int, heads: int = 1) -> ReferenceBatch:
    """The replay batch of ``episode`` as a ReferenceBatch of td_form ``replay``.

    heads > 1: the rows repeated once per head with the head index as a last input column (the
    batch of a StackSpec with that many heads, whose loss is the mean of the heads' losses).
    """
    rows = values_in(ds, "replay_episode") == episode
    x = values_in(ds, "replay_critic_input", ("sample", ...))[rows].astype(np.float64)
    y = values_in(ds, "replay_target")[rows].astype(np.float64)
    r = values_in(ds, "replay_reward")[rows].astype(np.float64)
    done = values_in(ds, "replay_done")[rows].astype(np.int8)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise CriticLandscapeError(
            f"the replay batch of episode {episode} has non-finite inputs or targets (diverged critic)"
        )
    if heads > 1:
        n = x.shape[0]
        x = np.concatenate(
            [np.hstack([x, np.full((n, 1), float(h))]) for h in range(heads)], axis=0
        )
        y, r, done = np.tile(y, heads), np.tile(r, heads), np.tile(done, heads)
    x = np.ascontiguousarray(x)
    return ReferenceBatch(x, x, r, done, y, float(ds.attrs["gamma"]), REPLAY_FORM)


def head_planes(plane: Plane, spec: StackSpec) -> list[Plane]:
    """Each head's slice of a joint plane: centre and directions restricted to its weights."""
    P = spec.head_params
    return [
        Plane(
            center=plane.center[j * P : (j + 1) * P],
            directions=plane.directions[:, j * P : (j + 1) * P],
            kind=plane.kind,
        )
        for j in range(spec.heads)
    ]


def offpolicy_landscape_data(
    run_path: str | Path,
    projection: str,
    episode: Any = "final",
    head: str | None = None,
    resolution: int = 51,
    seed: int = 0,
    margin: float = 0.25,
    engine: str = "auto",
) -> NcData:
    """The landscape of an off-policy run's head (``q1``, ``q2``, ..) or of the heads' ``mean``
    (default) at ``episode`` (final, mid or a number with a replay batch)."""
    resolution, margin = check_landscape_request(projection, resolution, margin, seed, engine)
    if engine in ("numpy", "mlp"):
        raise CriticLandscapeError(
            f"engine {engine!r} evaluates the paper's one-hidden-layer critics; an off-policy "
            "run's Q heads take the torch engine (auto)"
        )
    where = f"off-policy run file {run_path}"
    ds = read_offpolicy_run(run_path)
    head = check_head(ds, head, where)
    ep = offpolicy_episode(ds, episode, where)
    spec, weights = head_trajectory(ds, head, where)
    episodes = values_in(ds, "episode")
    row = int(np.flatnonzero(episodes == ep)[0])
    center = weights[row]
    if not np.all(np.isfinite(center)):
        raise CriticLandscapeError(f"{where}: the critic weights of episode {ep} are not finite")
    if head == MEAN_HEAD:
        single = replay_reference_batch(ds, ep, 1)
        batch = replay_reference_batch(ds, ep, spec.heads)
    else:
        batch = replay_reference_batch(ds, ep, 1)
    if projection == "hessian":
        from critic_landscape.landscape.lanczos import lanczos_hessian_plane

        plane = lanczos_hessian_plane(spec, center, batch, seed=seed)
    else:
        plane = make_plane(projection, spec, center, weights, None, seed)
    per_head: list[np.ndarray] = []

    def mean_grid(alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
        for sub in head_planes(plane, spec):
            per_head.append(grid_loss(spec.head(), sub, alpha, beta, single, "torch"))
        return np.mean(per_head, axis=0)

    out = landscape_data(
        spec,
        plane,
        batch,
        weights,
        episodes,
        resolution,
        margin,
        engine="torch",
        grid=mean_grid if head == MEAN_HEAD else None,
    )
    if head == MEAN_HEAD:
        out.add(
            "critic", ("critic",), np.array(head_names(ds)), {"long_name": "Q head"}, coord=True
        )
        out.add(
            "head_loss",
            ("critic", "alpha", "beta"),
            np.stack(per_head),
            cf_attrs(
                "1", "each Q head's critic match loss on the plane (its slice of the joint weights)"
            ),
        )
    out.attrs.update(
        {
            "algorithm": ds.attrs.get("algorithm", "unknown"),
            "head": head,
            "heads": json.dumps(head_names(ds)),
            "reference_episode": ep,
            "reference_episode_label": str(episode),
            "system": ds.attrs.get("system", ds.attrs.get("env_id", "unknown")),
            "model": ds.attrs.get("model", "unknown"),
            "seed": int(ds.attrs.get("seed", -1)),
            "samples_dropped": 0,
            "run_file": str(run_path),
            "final_episode": int(ds.attrs.get("final_episode", episodes.max())),
            "target_rule": ds.attrs.get("target_rule", ""),
        }
    )
    return out
