"""What a landscape reads of an off-policy run (SAC, TD3, DDPG; docs/offpolicy.md): its Q heads,
their trajectories and the fixed replay batches with precomputed targets. The landscape itself,
per Q head and for the mean of the heads, is
:func:`critic_landscape.landscape.run_landscape.offpolicy_landscape_data`.

For head j, ``L_j(w) = mean_i 1/2 (Q_w(s_i, a_i) - y_i)^2`` over the replay batch sampled at the
reference episode, y_i precomputed then (td_form ``replay``); the plane is made from head j's own
trajectory. The ``mean`` landscape is ``L(w_1, .., w_H) = mean_j L_j(w_j)`` in the joint space
of every head's weights (plane from the joint trajectory): its file stores the mean as ``loss``
and each head's ``L_j`` on the same plane as ``head_loss``. Its critic is a StackSpec with
``heads`` = H, whose batch stacks the H heads' rows (a head-index column added), so that every
tool that recomputes a landscape's loss from its file (indices, curvature) sees the mean loss.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import StackSpec
from critic_landscape.files.contracts import spec_from_attrs
from critic_landscape.files.ncfile import NcData, values_in
from critic_landscape.files.runs import episode_number
from critic_landscape.landscape.batch import REPLAY_FORM, ReferenceBatch
from critic_landscape.landscape.projection import Plane
from critic_landscape.settings.checks import known_name

MEAN_HEAD = "mean"


def head_names(ds: NcData) -> list[str]:
    """The run's Q head names (its ``critic`` coordinate), e.g. ["q1", "q2"]."""
    return [str(h) for h in values_in(ds, "critic")]


def check_head(ds: NcData, head: str | None, where: str = "run file") -> str:
    """``head`` if the run has it (or ``mean``); None means ``mean``. Unknown names are refused."""
    head = MEAN_HEAD if head is None else head
    known = [*head_names(ds), MEAN_HEAD]
    known_name(head, known, "head", where)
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
