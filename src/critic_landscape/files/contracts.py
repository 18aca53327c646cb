"""The data contracts between DAG steps: file kinds, the variables each kind must hold, and the
CF-style attributes every variable carries (docs/architecture.md, the sections per file kind).

One home for what more than one step relies on: the trainer writes the run file that the
landscape, evolution, curvature and evaluation steps read, so its variables are named here
once, and so is the way a file stores its critic's shape.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec, StackSpec, network_spec

# Global attribute naming what a file is ("run", "record", "landscape", ...).
KIND_ATTR = "critic_landscape_kind"

# The run file (kind "run", rule train): per-episode weights and statistics, per-step series,
# and the record_* steps of the recorded episodes (the reference batches of the landscapes).
RUN_REQUIRED = (
    "episode",
    "critic_weights",
    "actor_weights",
    "critic_weights_initial",
    "actor_weights_initial",
    "episode_length",
    "episode_failed",
    "critic_loss",
    "dJ_du",
    "step_episode",
    "record_episode",
    "record_t",
    "record_state",
    "record_action",
    "record_next_state",
    "record_reward",
    "record_failed",
    "record_critic_input",
    "record_prev_critic_input",
    "record_actor_weights",
    "record_td_error",
    "record_critic_update_sq",
)
# The steps of recorded episodes, in a run file or a record file (kind "record", rule record).
RECORD_VARIABLES = tuple(name for name in RUN_REQUIRED if name.startswith("record_"))

# The off-policy run file (kind "offpolicy_run", sb3.CriticRecorder; docs/offpolicy.md): the run
# file's per-episode weights with a ``critic`` dimension for the Q heads, their target heads, and
# the fixed replay batches of the snapshot episodes with their precomputed targets.
OFFPOLICY_RUN_REQUIRED = (
    "episode",
    "critic",
    "critic_weights",
    "target_critic_weights",
    "actor_weights",
    "episode_return",
    "episode_length",
    "episode_failed",
    "replay_episode",
    "replay_critic_input",
    "replay_reward",
    "replay_done",
    "replay_target",
)

# An off-policy spacecraft evaluation is converged when every attitude angle ends within this
# [rad] of the target (sb3.training; its figures draw it; docs/offpolicy.md).
ATTITUDE_TOLERANCE = 1e-2

# The landscape file (kind "landscape", rule landscape): the loss grid, the plane and the
# reference batch, enough to recompute any value in it.
LANDSCAPE_REQUIRED = ("loss", "alpha", "beta", "direction", "center")

# The probe file (kind "probe", rule probe; docs/landscape.md "Comparable landscapes"): fixed
# transitions of one system that no run produced (seeded rollouts of a fixed behaviour), the
# same bytes for every run of the system, so that landscapes and TD spectra of different runs
# are measured on one batch. Dims: sample, critic_input, state_dim, action_dim. Each sample is
# one step t of a rollout: the critic input x_c(t) = [x(t) / scale, u(t)] whose J(t) the
# backward forms score, the input of J(t-1), r(t) and the failure flag, exactly as the
# trainer's record_* variables of a recorded episode.
PROBE_REQUIRED = (
    "probe_critic_input",
    "probe_prev_critic_input",
    "probe_reward",
    "probe_failed",
    "probe_state",
    "probe_action",
    "probe_rollout",
    "probe_t",
)

# The evolution file (kind "evolution", rule evolution): landscapes of many episodes on one plane.
EVOLUTION_REQUIRED = (
    "loss",
    "alpha",
    "beta",
    "snapshot_episode",
    "center",
    "direction",
    "path_alpha",
    "path_beta",
)

# The follow-up framework (docs/framework.md): the actor loss landscape under a frozen critic
# (kind "actor_landscape", rule actor_landscape), the time-Bellman-weights trajectory (kind
# "trajectory", rule trajectory) and the state-TD map (kind "state_td", rule state_td).
ACTOR_LANDSCAPE_REQUIRED = (
    "loss",
    "alpha",
    "beta",
    "direction",
    "center",
    "frozen_critic",
    "actor_input",
    "path_alpha",
    "path_beta",
)
TRAJECTORY_REQUIRED = (
    "step_time",
    "step_episode",
    "td_error",
    "alpha",
    "beta",
    "episode_alpha",
    "episode_beta",
    "episode_time",
    "episode_td_rms",
)
STATE_TD_REQUIRED = (
    "x_edge",
    "y_edge",
    "visits",
    "mean_abs_td_live",
    "update_share_live",
    "mean_abs_td_frozen",
    "update_share_frozen",
)


class Variable(NamedTuple):
    """A declared variable of a file kind: its dimensions, CF units and long name (None: the
    builder gives a long name that depends on the file, e.g. on its TD form)."""

    dims: tuple[str, ...]
    units: str
    long_name: str | None


# The declared variables of the actor landscape file (kind "actor_landscape"), which both of its
# builders write (framework.actor_landscape for ADHDP runs, framework.offpolicy_actor for
# off-policy runs), so that the two files say the same thing.
ACTOR_LANDSCAPE_VARIABLES: dict[str, Variable] = {
    "alpha": Variable(("alpha",), "1", "plane coordinate along direction alpha (actor weight-space units)"),
    "beta": Variable(("beta",), "1", "plane coordinate along direction beta (actor weight-space units)"),
    "episode": Variable(("episode",), "1", "training episode (1-based)"),
    "loss": Variable(("alpha", "beta"), "1", "actor loss under the frozen critic on the plane"),
    "direction": Variable(("axis", "actor_param"), "1", "plane directions d1 (alpha), d2 (beta) in actor weight space"),
    "center": Variable(("actor_param",), "1", "actor weights at the plane centre"),
    "path_alpha": Variable(("episode",), "1", "alpha of the episode-end actor weights"),
    "path_beta": Variable(("episode",), "1", "beta of the episode-end actor weights"),
    "path_loss": Variable(("episode",), "1", "actor loss of the recorded actor weights"),
    "path_loss_on_plane": Variable(("episode",), "1", "actor loss at the weights' projections on the plane"),
    "path_distance": Variable(("episode",), "1", "Euclidean distance of the recorded actor weights from the plane"),
    "plane_hessian": Variable(("axis", "axis_j"), "1", "exact Hessian of the actor loss in plane coordinates at the centre"),
}  # fmt: skip
# The declared variables of the critic landscape file (kind "landscape"): the grid, the plane,
# the reference batch and the recorded path (landscape.dataset.landscape_data; the comparable and
# off-policy landscapes add their own variables beside these). The weights, losses and inputs
# are pure numbers: the critic's input is the scaled state and action, J is dimensionless.
LANDSCAPE_VARIABLES: dict[str, Variable] = {
    "alpha": Variable(("alpha",), "1", "plane coordinate along direction alpha (weight-space units)"),
    "beta": Variable(("beta",), "1", "plane coordinate along direction beta (weight-space units)"),
    "critic_param": Variable(("critic_param",), "1", "index into the flat critic weight vector"),
    "sample": Variable(("sample",), "1", "reference batch sample"),
    "episode": Variable(("episode",), "1", "training episode (1-based)"),
    "loss": Variable(("alpha", "beta"), "1", "critic match loss on the plane"),
    "direction": Variable(("axis", "critic_param"), "1", "plane directions d1 (alpha), d2 (beta)"),
    "center": Variable(("critic_param",), "1", "critic weights at the plane centre"),
    "reference_input": Variable(("sample", "critic_input"), "1", "critic input x(t) whose J(t) the critic cycles update"),
    "reference_prev_input": Variable(("sample", "critic_input"), "1", "critic input that produced J(t-1)"),
    "reference_target": Variable(("sample",), "1", None),
    "reference_reward": Variable(("sample",), "1", "reward / stage cost r(t)"),
    "reference_failed": Variable(("sample",), "1", "1 at a failure step"),
    "path_alpha": Variable(("episode",), "1", "alpha of the episode-end critic weights"),
    "path_beta": Variable(("episode",), "1", "beta of the episode-end critic weights"),
    "path_loss": Variable(("episode",), "1", "critic match loss of the recorded weights"),
    "path_loss_on_plane": Variable(("episode",), "1", "critic match loss at the weights' projections on the plane"),
    "path_offplane": Variable(("episode",), "1", "Euclidean distance of the recorded weights from the plane"),
    "plane_hessian": Variable(("axis", "axis_j"), "1", "exact Hessian of the critic match loss in plane coordinates at the centre"),
}  # fmt: skip
# The declared variables of the time-Bellman-weights trajectory file (kind "trajectory",
# framework.tbw_trajectory): every recorded step's actor weights on the actor plane with its TD
# error, and every episode's end weights, time and TD statistics.
TRAJECTORY_VARIABLES: dict[str, Variable] = {
    "episode": Variable(("episode",), "1", "training episode (1-based)"),
    "actor_param": Variable(("actor_param",), "1", "index into the flat actor weight vector"),
    "step_episode": Variable(("step",), "1", "episode of the recorded step"),
    "step_t": Variable(("step",), "1", "step index within the episode (0-based)"),
    "step_index": Variable(("step",), "1", "training step since the run started (0-based)"),
    "step_time": Variable(("step",), "s", "training time since the run started, at the end of the step"),
    "td_error": Variable(("step",), "1", "signed TD error e of the run's critic update at the step's first critic evaluation (1/2 e^2 = critic_loss)"),
    "critic_update_sq": Variable(("step",), "1", "squared Euclidean norm of the step's total critic weight change"),
    "alpha": Variable(("step",), "1", "alpha of the actor weights after the step's actor cycles"),
    "beta": Variable(("step",), "1", "beta of the actor weights after the step's actor cycles"),
    "distance": Variable(("step",), "1", "Euclidean distance of those weights from the plane"),
    "episode_alpha": Variable(("episode",), "1", "alpha of the episode-end actor weights"),
    "episode_beta": Variable(("episode",), "1", "beta of the episode-end actor weights"),
    "episode_distance": Variable(("episode",), "1", "distance of the episode-end actor weights from the plane"),
    "episode_time": Variable(("episode",), "s", "training time since the run started, at the end of the episode"),
    "episode_td_rms": Variable(("episode",), "1", "RMS over the episode's steps of |e| = sqrt(2 critic_loss)"),
    "episode_td_max": Variable(("episode",), "1", "max over the episode's steps of |e|"),
    "episode_length": Variable(("episode",), "1", "time steps executed in the episode"),
    "episode_recorded": Variable(("episode",), "1", "1 if the episode's steps are recorded"),
    "direction": Variable(("axis", "actor_param"), "1", "plane directions d1 (alpha), d2 (beta) in actor weight space"),
    "center": Variable(("actor_param",), "1", "actor weights at the plane centre"),
}  # fmt: skip
# Declared variables by file kind.
VARIABLES: dict[str, dict[str, Variable]] = {
    "actor_landscape": ACTOR_LANDSCAPE_VARIABLES,
    "landscape": LANDSCAPE_VARIABLES,
    "trajectory": TRAJECTORY_VARIABLES,
}


def declared_attrs(kind: str, name: str, **extra: Any) -> dict[str, Any]:
    """The CF attributes (:func:`cf_attrs`) the contract of file ``kind`` declares for ``name``;
    a declared long name of None is the builder's (``long_name=`` in ``extra``)."""
    var = VARIABLES[kind][name]
    long_name = extra.pop("long_name", None) if var.long_name is None else var.long_name
    if long_name is None:
        raise CriticLandscapeError(f"{kind} variable {name!r}: give its long_name")
    return cf_attrs(var.units, long_name, **extra)


def declared(kind: str, name: str, values: Any, **extra: Any) -> tuple[tuple[str, ...], Any, dict]:
    """(dims, values, attrs) of the declared variable ``name`` of file ``kind``: the triple a
    builder adds to its dataset."""
    return VARIABLES[kind][name].dims, values, declared_attrs(kind, name, **extra)


def check_declared(
    kind: str, variables: Mapping[str, tuple[tuple[str, ...], Mapping]]
) -> dict[str, dict[str, Any]]:
    """The writer's check of the declared variables of ``kind`` among ``variables`` (name ->
    (dims, attrs)) before any byte: each must have its declared dims, and its units and long
    name where it gives them; returns, per variable that lacks them, the declared units and long
    name to add (a surface made elsewhere, written as this kind)."""
    fill: dict[str, dict[str, Any]] = {}
    for name, var in VARIABLES.get(kind, {}).items():
        if name not in variables:
            continue
        dims, attrs = variables[name]
        if tuple(dims) != var.dims:
            raise CriticLandscapeError(
                f"{kind} variable {name!r} has dims {tuple(dims)}, its contract {var.dims}"
            )
        want = {"units": var.units, "long_name": var.long_name}
        for key, value in want.items():
            if value is None:
                continue
            if key in attrs and attrs[key] != value:
                raise CriticLandscapeError(
                    f"{kind} variable {name!r}: {key} {attrs[key]!r} differs from its contract "
                    f"({value!r})"
                )
            if key not in attrs:
                fill.setdefault(name, {})[key] = value
    return fill


@dataclass(frozen=True)
class FileContract:
    """What a file of one kind must be: its ``critic_landscape_kind``, how errors name it, and
    the variables (or coordinates) it must hold."""

    kind: str
    what: str
    required: tuple[str, ...]
    # The file's global ``title``: a format string of its attributes, with these defaults.
    title: str = ""
    title_defaults: tuple[tuple[str, str], ...] = ()

    def title_of(self, attrs: Mapping[str, Any]) -> str:
        """The ``title`` of a file of this kind with global attributes ``attrs``."""
        fields = dict(self.title_defaults)
        fields.update({k: attrs[k] for k in fields if k in attrs})
        return self.title.format_map(fields)


# Every file kind read by :func:`critic_landscape.files.io.open_file` (xarray) and
# :func:`critic_landscape.files.ncfile.read_file` (numpy), checked against its contract.
CONTRACTS: dict[str, FileContract] = {
    c.kind: c
    for c in (
        FileContract("run", "run file", RUN_REQUIRED),
        FileContract("record", "record file", RECORD_VARIABLES),
        FileContract("offpolicy_run", "off-policy run file", OFFPOLICY_RUN_REQUIRED),
        FileContract(
            "landscape",
            "landscape file",
            LANDSCAPE_REQUIRED,
            "critic match loss landscape ({system}, {projection} plane)",
            (("system", "critic"), ("projection", "?")),
        ),
        FileContract("probe", "probe file", PROBE_REQUIRED),
        FileContract("evolution", "evolution file", EVOLUTION_REQUIRED),
        FileContract(
            "actor_landscape",
            "actor landscape file",
            ACTOR_LANDSCAPE_REQUIRED,
            "actor loss landscape under a frozen critic ({system}, {projection} plane)",
            (("system", "actor"), ("projection", "?")),
        ),
        FileContract(
            "trajectory",
            "trajectory file",
            TRAJECTORY_REQUIRED,
            "time-Bellman-weights trajectory ({system}, {projection} actor plane)",
            (("system", "run"), ("projection", "?")),
        ),
        FileContract(
            "state_td",
            "state-TD file",
            STATE_TD_REQUIRED,
            "state-TD map ({system}, {td_form} frozen critic)",
            (("system", "run"), ("td_form", "?")),
        ),
    )
}


def contract(kind: str) -> FileContract:
    """The contract of file ``kind``, or an error naming the known kinds."""
    if kind not in CONTRACTS:
        raise CriticLandscapeError(f"unknown file kind {kind!r} (known: {', '.join(CONTRACTS)})")
    return CONTRACTS[kind]


def cf_attrs(units: str, long_name: str, **extra: Any) -> dict[str, Any]:
    """A variable's CF attributes: ``units`` (UDUNITS, "1" for a pure number) and ``long_name``."""
    return {"units": units, "long_name": long_name, **extra}


def spec_from_attrs(
    attrs: Mapping[str, Any], name: str = "critic_spec", where: str = "file"
) -> MLPSpec | StackSpec:
    """The network spec a file stores as the JSON attribute ``name`` (an MLPSpec, or a StackSpec
    for stable-baselines3 critics), or an error naming the file."""
    if name not in attrs:
        raise CriticLandscapeError(f"{where}: attribute {name!r} missing")
    try:
        fields = json.loads(attrs[name])
        if not isinstance(fields, dict):
            raise TypeError("not a JSON object")
        return network_spec(fields)
    except json.JSONDecodeError:
        raise CriticLandscapeError(f"{where}: attribute {name!r} is not valid JSON") from None
    except (TypeError, ValueError) as exc:
        raise CriticLandscapeError(
            f"{where}: attribute {name!r} is not a valid network spec ({exc})"
        ) from None
