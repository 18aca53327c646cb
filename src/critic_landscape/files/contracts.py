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
from typing import Any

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

# The TD spectrum (kind "td_spectrum", rule td_spectrum; docs/td_spectrum.md): per episode the
# eigenvalues of the expected update's Jacobian and the statistics read from them.
TD_SPECTRUM_REQUIRED = (
    "episode",
    "eigenvalue_real",
    "eigenvalue_imag",
    "spectral_abscissa",
    "step_spectral_radius",
)
# The truth file (kind "truth", truth.truth_file; docs/truth.md): per episode end and sample the
# frozen actor's true action value and signal beside the critic's, per episode their agreement.
TRUTH_REQUIRED = (
    "episode",
    "Q",
    "J",
    "true_signal",
    "dJ_du",
    "n_samples",
    "pearson",
    "spearman",
    "signal_agreement",
)
# The off-policy truth file (kind "offpolicy_truth", truth.offpolicy; docs/truth.md): per
# snapshot and sample the deterministic actor's true action value and signal beside each Q head's.
OFFPOLICY_TRUTH_REQUIRED = (
    "episode",
    "head",
    "Q",
    "Q_head",
    "true_signal",
    "dQ_head_du",
    "n_samples",
    "pearson",
    "signal_agreement",
)
# The curvature report's NetCDF form (kind "curvature", curvature.curvature_file).
CURVATURE_REQUIRED = ("hessian", "eigenvalues", "eigenvectors", "center")
# The spacecraft PD baseline's trajectory (kind "pd", rule pd).
PD_REQUIRED = ("state", "action", "time")
# The closed-loop result (kind "closed_loop", rule-free: critic-landscape closed-loop;
# docs/closed_loop.md): per episode the region-of-attraction share of its frozen actor, the
# linearised loop at its fixed point (spacecraft) and the relay loop's limit cycle (cart-pole).
CLOSED_LOOP_REQUIRED = (
    "episode",
    "roa_share",
    "roa_low",
    "roa_high",
    "roa_starts",
    "spectral_radius",
    "eigenvalue_real",
    "eigenvalue_imag",
    "fixed_point_found",
    "limit_cycle_theta_amplitude",
    "limit_cycle_x_amplitude",
)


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
        FileContract(
            "probe",
            "probe file",
            PROBE_REQUIRED,
            "probe batch of {system} ({model})",
            (("system", "?"), ("model", "?")),
        ),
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
        FileContract(
            "td_spectrum",
            "TD spectrum file",
            TD_SPECTRUM_REQUIRED,
            "stability spectrum of the critic update",
        ),
        FileContract("curvature", "curvature file", CURVATURE_REQUIRED),
        FileContract(
            "truth",
            "truth file",
            TRUTH_REQUIRED,
            "the critic against the frozen actor's true action values ({system}, {batch} batch)",
            (("system", "run"), ("batch", "?")),
        ),
        FileContract(
            "offpolicy_truth",
            "off-policy truth file",
            OFFPOLICY_TRUTH_REQUIRED,
            "the Q heads against the deterministic actor's true action values ({system}, "
            "{algorithm})",
            (("system", "run"), ("algorithm", "?")),
        ),
        FileContract("pd", "PD baseline file", PD_REQUIRED, "Spacecraft attitude under PD control"),
        FileContract(
            "closed_loop",
            "closed-loop file",
            CLOSED_LOOP_REQUIRED,
            "frozen actor in closed loop with its plant ({system})",
            (("system", "?"),),
        ),
    )
}


def contract(kind: str) -> FileContract:
    """The contract of file ``kind``, or an error naming the known kinds."""
    if kind not in CONTRACTS:
        raise CriticLandscapeError(f"unknown file kind {kind!r} (known: {', '.join(CONTRACTS)})")
    return CONTRACTS[kind]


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
