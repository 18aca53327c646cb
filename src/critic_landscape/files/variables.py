"""The declared variables of every file kind: per variable its dimensions, CF units and long
name, the one place a builder takes them from (:func:`declared`) and both writers check them
against before a byte is written (:func:`check_declared`), and both readers check a file's
dimensions against (:func:`check_dims`); docs/architecture.md describes each kind.

Units: "1" for a pure number (the weights, losses and inputs are pure numbers: the critic's
input is the scaled state and action, J is dimensionless); None where the builder gives them
(a state whose units differ by system) or a string label has none. A long name of None is
the builder's, where it depends on the file (its TD form, its engine).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

from critic_landscape import CriticLandscapeError


class Variable(NamedTuple):
    """A declared variable of a file kind: its dimensions, CF units and long name (None: the
    builder's)."""

    dims: tuple[str, ...]
    units: str | None
    long_name: str | None


# The run file (kind "run", adhdp.run_dataset): per-episode weights and statistics, per-step
# series, the recorded episodes' steps (record_*) and their coordinates.
RUN_VARIABLES: dict[str, Variable] = {
    "critic_weights": Variable(("episode", "critic_param"), "1", "critic flat weights at the end of each episode"),
    "actor_weights": Variable(("episode", "actor_param"), "1", "actor flat weights at the end of each episode"),
    "critic_weights_initial": Variable(("critic_param",), "1", "critic flat weights before episode 1"),
    "actor_weights_initial": Variable(("actor_param",), "1", "actor flat weights before episode 1"),
    "critic_param_name": Variable(("critic_param",), "1", "critic parameter label (W1[i,j], b1[i], W2, b2)"),
    "actor_param_name": Variable(("actor_param",), "1", "actor parameter label (W1[i,j], b1[i], W2, b2)"),
    "episode_length": Variable(("episode",), "1", "time steps executed in the episode"),
    "episode_failed": Variable(("episode",), "1", "1 if the episode ended by failure or state limit"),
    "episode_reinitialized": Variable(("episode",), "1", "1 if both networks were re-drawn after this episode (stall rule)"),
    "episode_critic_lr_factor": Variable(("episode",), "1", "critic learning-rate growth factor in force during the episode"),
    "critic_loss": Variable(("step",), "1", "critic error E_c = 1/2 e_c^2 at the first critic evaluation of each step"),
    "dJ_du": Variable(("step", "action_dim"), "1", "dJ/du at the actor output, first actor cycle of each step"),
    "step_episode": Variable(("step",), "1", "episode of each training step"),
    "record_episode": Variable(("record",), "1", "episode of the recorded step"),
    "record_t": Variable(("record",), "1", "step index within the episode (0-based)"),
    "record_state": Variable(("record", "state_dim"), "mixed (see component_units)", "state x(t) before the step's action"),
    "record_action": Variable(("record", "action_dim"), "1", "actor output u(t) applied at this step (before force/torque scaling)"),
    "record_next_state": Variable(("record", "state_dim"), "mixed (see component_units)", "state after the step"),
    "record_reward": Variable(("record",), "1", "reinforcement r(t) (cart-pole: -1 at failure) or stage cost (spacecraft)"),
    "record_failed": Variable(("record",), "1", "1 at a failure step"),
    "record_critic_input": Variable(("record", "critic_input"), "1", "critic input [x(t+1)/scale, u] whose J the critic cycles update"),
    "record_prev_critic_input": Variable(("record", "critic_input"), "1", "critic input that produced J(t-1) at this step"),
    "record_actor_weights": Variable(("record", "actor_param"), "1", "actor flat weights after the step's actor cycles"),
    "record_td_error": Variable(("record",), "1", "signed critic error e_c at the step's first critic evaluation (critic_loss = 1/2 e_c^2)"),
    "record_critic_update_sq": Variable(("record",), "1", "squared norm of the step's critic weight change (cycles and rescaling)"),
    "episode": Variable(("episode",), "1", "training episode (1-based)"),
    "state_dim": Variable(("state_dim",), None, "state"),
    "action_dim": Variable(("action_dim",), None, "action"),
    "critic_input": Variable(("critic_input",), None, "critic input"),
}  # fmt: skip

# The off-policy run file (kind "offpolicy_run", files.offpolicy_run.OffPolicyRun): per-episode
# weights of the Q heads (``critic``: their names) and series, the replay batches of the
# snapshot episodes.
OFFPOLICY_RUN_VARIABLES: dict[str, Variable] = {
    "episode": Variable(("episode",), "1", "episode (1-based)"),
    "critic": Variable(("critic",), None, None),
    "critic_weights": Variable(("episode", "critic", "critic_param"), "1", "Q head flat weights at the end of each episode"),
    "target_critic_weights": Variable(("episode", "critic", "critic_param"), "1", "target Q head flat weights at the end of each episode"),
    "actor_weights": Variable(("episode", "actor_param"), "1", "actor flat weights at the end of each episode"),
    "target_actor_weights": Variable(("episode", "actor_param"), "1", "target actor flat weights at the end of each episode"),
    "has_replay_batch": Variable(("episode",), "1", "1 if the file holds a replay batch of this episode"),
    "replay_episode": Variable(("sample",), "1", "episode whose end the replay sample was drawn at"),
    "replay_obs": Variable(("sample", "obs_dim"), "1", "observation s"),
    "replay_action": Variable(("sample", "action_dim"), "1", "action a as the replay buffer stores it (SB3: scaled to [-1, 1])"),
    "replay_reward": Variable(("sample",), "1", "reward r"),
    "replay_next_obs": Variable(("sample", "obs_dim"), "1", "next observation s'"),
    "replay_done": Variable(("sample",), "1", "1 at a terminal transition (time-limit truncations are 0)"),
    "replay_critic_input": Variable(("sample", "critic_input"), "1", "Q head input [s, a]"),
    "replay_target": Variable(("sample",), "1", "critic target y precomputed at the sampling episode"),
    "critic_weights_initial": Variable(("critic", "critic_param"), "1", "Q head flat weights before training"),
    "actor_weights_initial": Variable(("actor_param",), "1", "actor flat weights before training"),
    "episode_return": Variable(("episode",), "1", None),
    "episode_length": Variable(("episode",), "1", "environment steps of the episode"),
    "episode_failed": Variable(("episode",), "1", "1 if the episode terminated (not truncated by a time limit)"),
    "episode_timesteps": Variable(("episode",), "1", "environment steps since training began, at the episode end"),
    "entropy_coefficient": Variable(("episode",), "1", "SAC entropy coefficient alpha (NaN: TD3, DDPG)"),
}  # fmt: skip

# The probe file (kind "probe", comparable.probe): fixed transitions of one system.
PROBE_VARIABLES: dict[str, Variable] = {
    "sample": Variable(("sample",), "1", "probe sample"),
    "state_dim": Variable(("state_dim",), None, "state component"),
    "action_dim": Variable(("action_dim",), None, "action component"),
    "critic_input": Variable(("critic_input",), None, "critic input component: the scaled state, then the action"),
    "rollout": Variable(("rollout",), "1", "probe rollout"),
    "probe_critic_input": Variable(("sample", "critic_input"), "1", "critic input x_c(t) = [x(t)/scale, u(t)] whose J(t) the critic cycles update"),
    "probe_prev_critic_input": Variable(("sample", "critic_input"), "1", "critic input [x(t-1)/scale, u(t-1)] that produced J(t-1)"),
    "probe_reward": Variable(("sample",), "1", "reward / stage cost r(t)"),
    "probe_failed": Variable(("sample",), "1", "1 at a failure step (it ends its rollout)"),
    "probe_state": Variable(("sample", "state_dim"), None, "state x(t) reached by the step"),
    "probe_action": Variable(("sample", "action_dim"), "1", "behaviour's actor-output-like action u(t) at x(t) (the critic input's action)"),
    "probe_rollout": Variable(("sample",), "1", "rollout of the sample"),
    "probe_t": Variable(("sample",), "1", "step index within the rollout (0-based)"),
    "probe_initial_state": Variable(("rollout", "state_dim"), None, "initial state x(0) of each rollout"),
    "input_scale": Variable(("state_dim",), "1", "divisors of the state in the critic input"),
}  # fmt: skip

# The evolution file (kind "evolution", landscape.evolution): landscapes of many episodes on
# one plane; its per-snapshot indices take indices.compute' units.
EVOLUTION_VARIABLES: dict[str, Variable] = {
    "loss": Variable(("snapshot", "alpha", "beta"), "1", "critic match loss of each snapshot at its centre + alpha d1 + beta d2"),
    "center": Variable(("snapshot", "critic_param"), "1", "critic weights at the end of the snapshot episode (the frame's centre)"),
    "direction": Variable(("axis", "critic_param"), "1", "plane directions d1 (alpha), d2 (beta), shared by all snapshots"),
    "path_alpha": Variable(("snapshot", "episode"), "1", "alpha of the episode-end critic weights relative to the frame's centre"),
    "path_beta": Variable(("snapshot", "episode"), "1", "beta of the episode-end critic weights relative to the frame's centre"),
    "path_offplane": Variable(("snapshot", "episode"), "1", "distance of the episode-end weights from the frame's plane"),
    "path_loss": Variable(("snapshot", "episode"), "1", "critic match loss (frame's batch) of the recorded weights"),
    "path_loss_on_plane": Variable(("snapshot", "episode"), "1", "critic match loss (frame's batch) at the weights' projections on the frame's plane"),
    "loss_center": Variable(("snapshot",), "1", "critic match loss at the frame's centre"),
    "n_samples": Variable(("snapshot",), "1", "reference batch samples of the frame (the rest of 'sample' is padding)"),
    "samples_dropped": Variable(("snapshot",), "1", "recorded steps dropped for non-finite entries"),
    "reference_input": Variable(("snapshot", "sample", "critic_input"), "1", "critic input x(t) whose J(t) the critic cycles update (NaN padding)"),
    "reference_prev_input": Variable(("snapshot", "sample", "critic_input"), "1", "critic input that produced J(t-1) (NaN padding)"),
    "reference_target": Variable(("snapshot", "sample"), "1", None),
    "reference_reward": Variable(("snapshot", "sample"), "1", "reward / stage cost r(t) (NaN padding)"),
    "reference_failed": Variable(("snapshot", "sample"), "1", "1 at a failure step, -1 padding"),
    "reference_t": Variable(("snapshot", "sample"), "1", "step index of the sample within its episode (0-based), -1 padding"),
    "plane_hessian_eigenvalues": Variable(("snapshot", "plane_eig"), "1", "eigenvalues (ascending) of the exact plane Hessian at the frame's centre"),
    "snapshot": Variable(("snapshot",), "1", "snapshot index (0-based)"),
    "snapshot_episode": Variable(("snapshot",), "1", "episode of the snapshot: its end weights are the frame's centre"),
    "alpha": Variable(("alpha",), "1", "offset from the frame's centre along direction alpha (weight-space units)"),
    "beta": Variable(("beta",), "1", "offset from the frame's centre along direction beta (weight-space units)"),
    "axis": Variable(("axis",), None, "plane axis"),
    "critic_param": Variable(("critic_param",), "1", "index into the flat critic weight vector"),
    "episode": Variable(("episode",), "1", "training episode (1-based)"),
    "sample": Variable(("sample",), "1", "reference batch sample"),
    "critic_param_name": Variable(("critic_param",), None, "critic weight label"),
    "critic_input": Variable(("critic_input",), None, "critic input"),
}  # fmt: skip

# The state-TD map (kind "state_td", framework.state_td).
STATE_TD_VARIABLES: dict[str, Variable] = {
    "pair": Variable(("pair",), None, "state pair (x, y)"),
    "x_edge": Variable(("pair", "x_bin_edge"), None, "x bin edges of each pair (SI units: x_units)"),
    "x_units": Variable(("pair",), None, "units of x"),
    "x_name": Variable(("pair",), None, "state on the x axis"),
    "x_index": Variable(("pair",), "1", "index of the x state in the run's state vector"),
    "y_edge": Variable(("pair", "y_bin_edge"), None, "y bin edges of each pair (SI units: y_units)"),
    "y_units": Variable(("pair",), None, "units of y"),
    "y_name": Variable(("pair",), None, "state on the y axis"),
    "y_index": Variable(("pair",), "1", "index of the y state in the run's state vector"),
    "visits": Variable(("pair", "x_bin", "y_bin"), "1", "recorded steps with x(t) in the bin"),
    "mean_abs_td_live": Variable(("pair", "x_bin", "y_bin"), "1", "mean |record_td_error| of the bin's steps (live critic); NaN: no visit"),
    "update_share_live": Variable(("pair", "x_bin", "y_bin"), "1", "share of the total record_critic_update_sq in the bin (0: no visit)"),
    "mean_abs_td_frozen": Variable(("pair", "x_bin", "y_bin"), "1", "mean |e_t| of the frozen centre critic; NaN: no visit"),
    "update_share_frozen": Variable(("pair", "x_bin", "y_bin"), "1", "share of the total |e_t de_t/dw|^2 of the frozen centre critic in the bin"),
    "step_episode": Variable(("step",), "1", "episode of the binned step"),
    "step_t": Variable(("step",), "1", "step index within the episode (0-based)"),
    "td_frozen": Variable(("step",), "1", "e_t of the frozen centre critic"),
    "update_sq_frozen": Variable(("step",), "1", "squared norm of the per-sample gradient e_t de_t/dw at the centre"),
}  # fmt: skip

# The TD spectrum file (kind "td_spectrum", td_spectrum.spectrum for ADHDP runs and
# td_spectrum.offpolicy for SB3 runs, whose long names say which eigenvalues were computed).
# The eigenvalues are per unit learning rate: g has the units of J^2 per weight, a pure number.
TD_SPECTRUM_VARIABLES: dict[str, Variable] = {
    "episode": Variable(("episode",), "1", "episode (1-based)"),
    "eigen": Variable(("eigen",), "1", None),
    "target_episode": Variable(("target_episode",), "1", "episode whose weights freeze the targets"),
    "eigenvalue_real": Variable(("episode", "eigen"), "1", None),
    "eigenvalue_imag": Variable(("episode", "eigen"), "1", None),
    "spectral_abscissa": Variable(("episode",), "1", None),
    "step_spectral_radius": Variable(("episode",), "1", None),
    "spectral_radius": Variable(("episode",), "1", "largest |lambda| of A"),
    "positive_share": Variable(("episode",), "1", "share of the eigenvalues of A with a positive real part"),
    "relative_abscissa": Variable(("episode",), "1", "max Re(lambda) / max |lambda| of A"),
    "excited_relative_abscissa": Variable(("episode",), "1", "max Re(lambda) of A restricted to the span of the batch's gradients of J, / max |lambda| of A"),
    "held_spectral_abscissa": Variable(("episode",), "1", "spectral abscissa of A with the bootstrapped term held (a target critic's inner cycles)"),
    "held_step_spectral_radius": Variable(("episode",), "1", "spectral radius of I + lr A_held"),
    # A = A_feature + A_curvature (td_spectrum.field.Jacobians; ADHDP runs only): the parts'
    # relative abscissae are over the full A's max |lambda|, on the scale of relative_abscissa.
    "feature_eigenvalue_real": Variable(("episode", "eigen"), "1", "real part of the eigenvalues of the feature part A_feature = -(1/N) sum_t G_t (grad e_t)^T of A, by decreasing real part"),
    "feature_eigenvalue_imag": Variable(("episode", "eigen"), "1", "imaginary part of the eigenvalues of the feature part A_feature of A"),
    "curvature_eigenvalue": Variable(("episode", "eigen"), "1", "eigenvalues (real: the part is symmetric) of the curvature part A_curvature = -(1/N) sum_t e_t dG_t/dw of A, decreasing"),
    "feature_spectral_abscissa": Variable(("episode",), "1", "spectral abscissa max Re(lambda) of the feature part A_feature"),
    "feature_relative_abscissa": Variable(("episode",), "1", "max Re(lambda) of A_feature / max |lambda| of A"),
    "curvature_spectral_abscissa": Variable(("episode",), "1", "largest eigenvalue of the curvature part A_curvature"),
    "curvature_relative_abscissa": Variable(("episode",), "1", "largest eigenvalue of A_curvature / max |lambda| of A"),
    "learning_rate": Variable(("episode",), "1", "critic learning rate of the episode (lr_critic x growth factor)"),
    "critic_weight_norm": Variable(("episode",), "1", "Euclidean norm of the episode-end critic weights"),
    "critic_loss_mean": Variable(("episode",), "1", "mean per-step critic loss E_c of the episode (training, run file)"),
    "loss_matrix": Variable(("episode", "target_episode"), "1", "frozen-target loss of the episode's weights against the targets frozen at target_episode's weights, fixed batch"),
    "update_cosine": Variable(("episode",), "1", "cosine between w(i+1) - w(i) and the negative gradient of the frozen-target loss at w(i)"),
    "update_cosine_form": Variable(("episode",), "1", "cosine between w(i+1) - w(i) and the form's field g(w(i))"),
}  # fmt: skip

# The spacecraft PD baseline (kind "pd", envs.baseline).
PD_VARIABLES: dict[str, Variable] = {
    "state": Variable(("time", "state_dim"), "rad or rad s-1", "spacecraft state"),
    "action": Variable(("time", "action_dim"), "N m", "control torque"),
    "time": Variable(("time",), "s", "time"),
}  # fmt: skip

# The curvature file (kind "curvature", curvature.curvature_file, the report's NetCDF form): the
# full Hessian at the centre, its eigenpairs, and per plane how much of it the plane captures.
CURVATURE_VARIABLES: dict[str, Variable] = {
    "hessian": Variable(("critic_param", "critic_param_b"), "1", "exact Hessian of the critic match loss at the centre"),
    "eigenvalues": Variable(("eig",), "1", "Hessian eigenvalues, decreasing |lambda|"),
    "eigenvectors": Variable(("critic_param", "eig"), "1", "unit eigenvectors (columns), largest-|entry| positive"),
    "center": Variable(("critic_param",), "1", "critic weights at the centre"),
    "direction": Variable(("plane", "axis", "critic_param"), "1", "plane directions d1 (alpha), d2 (beta)"),
    "plane_hessian": Variable(("plane", "axis", "axis_b"), "1", "D H D^T: Hessian of L(c + a d1 + b d2) in plane coordinates"),
    "restricted_eigenvalues": Variable(("plane", "plane_eig"), "1", "eigenvalues of Q H Q^T (Q orthonormal basis of the plane), decreasing |.|"),
    "captured_fraction": Variable(("plane",), "1", "||Q H Q^T||_F / sqrt(lambda_1^2 + lambda_2^2)"),
    "subspace_overlap": Variable(("plane",), "1", "||V2^T Q^T||_F^2 / 2, V2 = top-2 |eigenvalue| eigenvectors"),
    "frobenius_fraction": Variable(("plane",), "1", "||Q H Q^T||_F / ||H||_F"),
    "principal_angles": Variable(("plane", "angle"), "degree", "principal angles between the plane and span(v_1, v_2), ascending"),
    "rayleigh_quotient": Variable(("plane", "axis"), "1", "d_i^T H d_i / d_i^T d_i"),
    "direction_seed": Variable(("plane",), "1", "seed of random/filter directions, -1 otherwise"),
    "critic_param": Variable(("critic_param",), "1", "index into the flat critic weight vector"),
    "critic_param_b": Variable(("critic_param_b",), "1", "index into the flat critic weight vector (second Hessian index)"),
    "eig": Variable(("eig",), "1", "eigenvalue rank by decreasing magnitude"),
    "plane": Variable(("plane",), None, "projection of the plane"),
    "axis": Variable(("axis",), None, "plane axis"),
    "axis_b": Variable(("axis_b",), None, "plane axis (second index)"),
    "critic_param_name": Variable(("critic_param",), None, "critic weight label"),
}  # fmt: skip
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
# The closed-loop file (kind "closed_loop", closed_loop.closed_loop_file): per episode whether its
# frozen actor holds the plant (docs/closed_loop.md). State-valued entries take the state's
# units per component (``state_units``).
CLOSED_LOOP_VARIABLES: dict[str, Variable] = {
    "episode": Variable(("episode",), "1", "training episode (1-based) whose end actor is frozen"),
    "start": Variable(
        ("start",),
        "1",
        "start of the region-of-attraction spread (0: the evaluation's nominal start)",
    ),
    "state_dim": Variable(("state_dim",), None, "state"),
    "action_dim": Variable(("action_dim",), None, "action"),
    "eigen": Variable(("eigen",), "1", "eigenvalue rank by decreasing modulus"),
    "state_units": Variable(("state_dim",), None, "units of each state component"),
    "initial_state": Variable(
        ("start", "state_dim"), "mixed (see state_units)", "initial state of each start"
    ),
    "start_kept": Variable(
        ("episode", "start"),
        "1",
        "1 if the start stayed within the limits (cart-pole) or ended within the target tolerance without crossing one (spacecraft)",
    ),
    "start_failed_at": Variable(
        ("episode", "start"), "1", "step (0-based) whose new state crossed a limit, -1 if none"
    ),
    "roa_share": Variable(
        ("episode",), "1", "share of the starts kept (region of attraction on the spread)"
    ),
    "roa_low": Variable(("episode",), "1", "lower end of the Wilson score interval of roa_share"),
    "roa_high": Variable(("episode",), "1", "upper end of the Wilson score interval of roa_share"),
    "roa_starts": Variable(("episode",), "1", "starts run"),
    "roa_kept": Variable(("episode",), "1", "starts kept"),
    "fixed_point_found": Variable(
        ("episode",),
        "1",
        "1 if the one-step closed-loop map has a fixed point within tolerance and the limits, found from the target",
    ),
    "fixed_point": Variable(
        ("episode", "state_dim"),
        "mixed (see state_units)",
        "root of F(x) - x found from the target (the fixed point if found)",
    ),
    "fixed_point_residual": Variable(
        ("episode",), "mixed (see state_units)", "max |F(x) - x| at the root finder's end"
    ),
    "spectral_radius": Variable(
        ("episode",),
        "1",
        "largest |eigenvalue| of the closed-loop Jacobian DF at the fixed point (NaN: none found, or the cart-pole's relay loop)",
    ),
    "eigenvalue_real": Variable(
        ("episode", "eigen"), "1", "real part of the eigenvalues of DF at the fixed point"
    ),
    "eigenvalue_imag": Variable(
        ("episode", "eigen"), "1", "imaginary part of the eigenvalues of DF at the fixed point"
    ),
    "jacobian_difference": Variable(
        ("episode",),
        "mixed (see state_units)",
        "max |DF closed form - DF central differences| over the entries",
    ),
    "limit_cycle_theta_amplitude": Variable(
        ("episode",),
        "rad",
        "half the peak-to-peak pole angle after the transient, nominal start (cart-pole; NaN: the pole fell)",
    ),
    "limit_cycle_x_amplitude": Variable(
        ("episode",),
        "m",
        "half the peak-to-peak cart position after the transient, nominal start (cart-pole; NaN: the pole fell)",
    ),
    "lqr_gain": Variable(
        ("action_dim", "state_dim"),
        "N m per state unit (see state_units)",
        "LQR gain of the plant linearised at the target (yardstick)",
    ),
    "lqr_eigenvalue_real": Variable(
        ("eigen",), "1", "real part of the eigenvalues of the LQR loop A - B K"
    ),
    "lqr_eigenvalue_imag": Variable(
        ("eigen",), "1", "imaginary part of the eigenvalues of the LQR loop A - B K"
    ),
}


# The truth file (kind "truth", truth.truth_file; docs/truth.md): per episode end and batch
# sample the frozen actor's true action value and signal beside the critic's (samples past an
# episode's n_samples are NaN), and per episode their agreement. Values, signals and directions
# are pure numbers: J, Q and r are (cart-pole: the reinforcement, spacecraft: the training
# stage cost), u is the actor output.
TRUTH_VARIABLES: dict[str, Variable] = {
    "episode": Variable(("episode",), "1", "training episode whose end weights are frozen (1-based)"),
    "sample": Variable(("sample",), "1", "batch sample"),
    "state_dim": Variable(("state_dim",), None, "state component"),
    "action_dim": Variable(("action_dim",), None, "action component"),
    "quantile": Variable(("quantile",), "1", "quantile of the distances"),
    "sample_state": Variable(("episode", "sample", "state_dim"), None, "state x the rollouts start from"),
    "sample_action": Variable(("episode", "sample", "action_dim"), "1", "the frozen actor's output u = pi(x)"),
    "Q": Variable(("episode", "sample"), "1", "true action value Q(x, pi(x)) of the frozen actor, discounted sum of the run's reinforcement"),
    "Q_plus": Variable(("episode", "sample", "action_dim"), "1", "Q at u + h e_k (continuous) or at u = +1, force +F (bang-bang)"),
    "Q_minus": Variable(("episode", "sample", "action_dim"), "1", "Q at u - h e_k (continuous) or at u = -1, force -F (bang-bang)"),
    "true_signal": Variable(("episode", "sample", "action_dim"), "1", "true action signal: dQ/du by central differences (continuous) or sign(Q(+F) - Q(-F)) (bang-bang)"),
    "true_signal_half": Variable(("episode", "sample", "action_dim"), "1", "dQ/du by central differences at h/2 (continuous; NaN for bang-bang)"),
    "improvement_direction": Variable(("episode", "sample", "action_dim"), "1", "objective_sense x true_signal: the direction of u that improves Q"),
    "J": Variable(("episode", "sample"), "1", "critic value J(x/scale, pi(x)) of the episode-end critic"),
    "dJ_du": Variable(("episode", "sample", "action_dim"), "1", "dJ/du of the episode-end critic (the kernel's closed form)"),
    "actor_direction": Variable(("episode", "sample", "action_dim"), "1", "-(J - U_c) dJ/du: the direction the actor's update moves u"),
    "rollout_steps": Variable(("episode", "sample"), "1", "steps of the rollout from (x, pi(x))"),
    "rollout_failed": Variable(("episode", "sample"), "1", "1 if a failure ended the rollout from (x, pi(x))"),
    "signal_jump": Variable(("episode", "sample"), "1", "1 where the difference rollouts ended at another step or failure than the base one (continuous: true_signal NaN there)"),
    "jump_share": Variable(("episode",), "1", "share of the samples with signal_jump = 1"),
    "n_samples": Variable(("episode",), "1", "samples of the episode's batch (the rest of the sample axis is NaN)"),
    "pearson": Variable(("episode",), "1", "Pearson correlation of J with Q over the batch"),
    "spearman": Variable(("episode",), "1", "Spearman rank correlation of J with Q over the batch"),
    "bias": Variable(("episode",), "1", "mean over the batch of J - Q"),
    "rmse": Variable(("episode",), "1", "root mean square of J - Q over the batch"),
    "rmse_relative": Variable(("episode",), "1", "rmse / q_std"),
    "q_std": Variable(("episode",), "1", "standard deviation of Q over the batch"),
    "signal_agreement": Variable(("episode", "action_dim"), "1", "share of non-tie samples with sign(dJ/du) = sign(true_signal)"),
    "signal_strict_share": Variable(("episode", "action_dim"), "1", "share of samples whose true_signal is no tie (not 0)"),
    "signal_cosine": Variable(("episode",), "1", "cosine between dJ/du and dQ/du over the batch (continuous; NaN for bang-bang)"),
    "actor_agreement": Variable(("episode", "action_dim"), "1", "share of non-tie samples with sign(actor_direction) = sign(improvement_direction)"),
    "actor_strict_share": Variable(("episode", "action_dim"), "1", "share of samples whose improvement_direction is no tie (not 0)"),
    "actor_cosine": Variable(("episode",), "1", "cosine between actor_direction and improvement_direction over the batch (continuous; NaN for bang-bang)"),
    "failure_share": Variable(("episode",), "1", "share of the rollouts from (x, pi(x)) that failed"),
    "truncation_bound": Variable(("episode",), "1", "max |r| gamma^T / (1 - gamma): the most the steps beyond the horizon T could add to Q"),
    "halving_change": Variable(("episode",), "1", "max over samples of |dQ/du(h) - dQ/du(h/2)| / max |dQ/du(h)| (continuous; NaN for bang-bang)"),
    "coverage_distance": Variable(("quantile",), "1", "quantiles over the run's recorded states of the distance to the nearest pool state, in the scaled critic input"),
    "pool_spacing": Variable(("quantile",), "1", "quantiles of the distance from each pool state to its nearest other pool state, in the scaled critic input"),
}  # fmt: skip
# The off-policy truth file (kind "offpolicy_truth", truth.offpolicy; docs/truth.md): the truth's
# per-sample variables of a snapshot's replay batch under the deterministic actor (Q and r the
# environment's reward: higher is better), beside each Q head's value and action gradient, and
# per snapshot and head their agreement.
OFFPOLICY_TRUTH_VARIABLES: dict[str, Variable] = {
    **{name: TRUTH_VARIABLES[name] for name in (
        "episode", "sample", "state_dim", "action_dim", "sample_state", "Q_plus", "Q_minus",
        "true_signal_half", "rollout_steps", "rollout_failed", "signal_jump", "jump_share",
        "n_samples", "signal_strict_share", "failure_share", "truncation_bound",
        "halving_change")},
    "head": Variable(("head",), None, "Q head"),
    "sample_action": Variable(("episode", "sample", "action_dim"), "1", "the deterministic actor's action u = pi(x) in [-1, 1]"),
    "Q": Variable(("episode", "sample"), "1", "true action value Q(x, pi(x)) of the deterministic actor, discounted sum of the environment's reward without entropy bonus"),
    "true_signal": Variable(("episode", "sample", "action_dim"), "1", "dQ/du by central differences (NaN where u +- h leaves [-1, 1] or the failure step moved)"),
    "Q_head": Variable(("episode", "head", "sample"), "1", "Q head value at [x / observation_scale, pi(x)]"),
    "dQ_head_du": Variable(("episode", "head", "sample", "action_dim"), "1", "Q head action gradient (torch autograd)"),
    "pearson": Variable(("episode", "head"), "1", "Pearson correlation of the head's Q with the true Q over the batch"),
    "spearman": Variable(("episode", "head"), "1", "Spearman rank correlation of the head's Q with the true Q over the batch"),
    "bias": Variable(("episode", "head"), "1", "mean over the batch of Q_head - Q"),
    "rmse": Variable(("episode", "head"), "1", "root mean square of Q_head - Q over the batch"),
    "rmse_relative": Variable(("episode", "head"), "1", "rmse / q_std"),
    "q_std": Variable(("episode",), "1", "standard deviation of the true Q over the batch"),
    "signal_agreement": Variable(("episode", "head", "action_dim"), "1", "share of non-tie samples with sign(dQ_head/du) = sign(true_signal)"),
    "signal_cosine": Variable(("episode", "head"), "1", "cosine between dQ_head/du and dQ/du over the batch"),
    "edge_share": Variable(("episode",), "1", "share of sample actions within h of the action bound in some dimension (true_signal NaN there)"),
    "entropy_coefficient": Variable(("episode",), "1", "SAC entropy coefficient alpha at the snapshot (NaN: TD3, DDPG)"),
}  # fmt: skip
# Declared variables by file kind.
VARIABLES: dict[str, dict[str, Variable]] = {
    "run": RUN_VARIABLES,
    # the record file (rule record): the run file's record_* steps and their coordinates
    "record": {
        name: var
        for name, var in RUN_VARIABLES.items()
        if name.startswith("record_") or name in ("state_dim", "action_dim", "critic_input")
    },
    "offpolicy_run": OFFPOLICY_RUN_VARIABLES,
    "probe": PROBE_VARIABLES,
    "landscape": LANDSCAPE_VARIABLES,
    "evolution": EVOLUTION_VARIABLES,
    "curvature": CURVATURE_VARIABLES,
    "actor_landscape": ACTOR_LANDSCAPE_VARIABLES,
    "trajectory": TRAJECTORY_VARIABLES,
    "state_td": STATE_TD_VARIABLES,
    "td_spectrum": TD_SPECTRUM_VARIABLES,
    "pd": PD_VARIABLES,
    "closed_loop": CLOSED_LOOP_VARIABLES,
    "truth": TRUTH_VARIABLES,
    "offpolicy_truth": OFFPOLICY_TRUTH_VARIABLES,
}


def cf_attrs(units: str, long_name: str, **extra: Any) -> dict[str, Any]:
    """A variable's CF attributes: ``units`` (UDUNITS, "1" for a pure number) and ``long_name``."""
    return {"units": units, "long_name": long_name, **extra}


def declared_attrs(kind: str, name: str, **extra: Any) -> dict[str, Any]:
    """The CF attributes the contract of file ``kind`` declares for ``name``, then ``extra``;
    a declared units or long name of None is the builder's (``units=``, ``long_name=`` in
    ``extra``; a label without units gives none)."""
    var = VARIABLES[kind][name]
    fixed = [
        key for key in ("units", "long_name") if key in extra and getattr(var, key) is not None
    ]
    if fixed:
        raise CriticLandscapeError(
            f"{kind} variable {name!r} has a declared {fixed[0]}: a builder cannot set it"
        )
    units = extra.pop("units", None) if var.units is None else var.units
    long_name = extra.pop("long_name", None) if var.long_name is None else var.long_name
    if long_name is None:
        raise CriticLandscapeError(f"{kind} variable {name!r}: give its long_name")
    head = {"long_name": long_name} if units is None else cf_attrs(units, long_name)
    return {**head, **extra}


def declared(kind: str, name: str, values: Any, **extra: Any) -> tuple[tuple[str, ...], Any, dict]:
    """(dims, values, attrs) of the declared variable ``name`` of file ``kind``: the triple a
    builder adds to its dataset."""
    return VARIABLES[kind][name].dims, values, declared_attrs(kind, name, **extra)


def _dims_mismatch(
    kind: str, dims: Mapping[str, tuple[str, ...]]
) -> tuple[str, tuple[str, ...], tuple[str, ...]] | None:
    """The first declared variable of ``kind`` among ``dims`` (name -> dimension names) whose
    dimensions differ from its declaration: (name, its dims, the declared dims); None if none."""
    for name, var in VARIABLES.get(kind, {}).items():
        if name in dims and tuple(dims[name]) != var.dims:
            return name, tuple(dims[name]), var.dims
    return None


def check_declared(
    kind: str, variables: Mapping[str, tuple[tuple[str, ...], Mapping]]
) -> dict[str, dict[str, Any]]:
    """The writer's check of the declared variables of ``kind`` among ``variables`` (name ->
    (dims, attrs)) before any byte: each must have its declared dims, and its units and long
    name where it gives them; returns, per variable that lacks them, the declared units and long
    name to add (a surface made elsewhere, written as this kind)."""
    wrong = _dims_mismatch(kind, {name: dims for name, (dims, _) in variables.items()})
    if wrong:
        name, found, want = wrong
        raise CriticLandscapeError(
            f"{kind} variable {name!r} has dims {found}, its contract {want}"
        )
    fill: dict[str, dict[str, Any]] = {}
    for name, var in VARIABLES.get(kind, {}).items():
        if name not in variables:
            continue
        attrs = variables[name][1]
        for key, value in (("units", var.units), ("long_name", var.long_name)):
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


def check_dims(kind: str, dims: Mapping[str, tuple[str, ...]], where: str) -> None:
    """The readers' check of a file of ``kind`` (its variables' ``dims``, name -> dimension
    names): a declared variable with other dimensions is a foreign or corrupt file, named."""
    wrong = _dims_mismatch(kind, dims)
    if wrong:
        name, found, want = wrong
        raise CriticLandscapeError(
            f"{where} is not a valid {kind} file: its variable {name!r} has dimensions "
            f"{found}, a {kind} file's are {want}"
        )
