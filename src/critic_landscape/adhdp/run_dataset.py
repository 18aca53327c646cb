"""The run file's and the record file's datasets (kinds ``run`` and ``record``; the variables of
:data:`~critic_landscape.files.contracts.RUN_REQUIRED`), assembled from what the trainer
collected (:mod:`critic_landscape.adhdp.training`): the per-episode weights and statistics, the
per-step series and the ``record_*`` steps of the recorded episodes, with their CF attributes.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from critic_landscape.adhdp.kernels import (
    OK,
    STATUS_REASONS,
)
from critic_landscape.adhdp.setup import actor_spec, critic_lr_factor, critic_spec
from critic_landscape.envs.systems import (
    ACTION_DIM,
    STATE_NAMES,
    STATE_UNITS,
)
from critic_landscape.files.contracts import cf_attrs
from critic_landscape.settings.adhdp import settings_json

# The signed error of each critic update form (docs/training.md, "Critic update forms"), J_w
# the live critic before the step's updates. With a target critic, si2001's J(t-1) is its
# J(x_p) and td0's J(x_c) is its value; otherwise J(t-1) is the stored number, J = J_w.
TD_ERROR_FORMS = (
    "si2001: e = gamma J_w(x_c) - (J(t-1) - r); residual: e = gamma J_w(x_c) - J_w(x_p) + r; "
    "td0: e = J_w(x_p) - (r + gamma J(x_c)), r alone at a failure step"
)


def _names(model: str) -> tuple[list[str], list[str], list[str]]:
    """State, action and critic-input names of a model."""
    state_names = list(STATE_NAMES[model])
    ad = ACTION_DIM[model]
    action_names = [f"u{i + 1}" for i in range(ad)] if ad > 1 else ["u"]
    return state_names, action_names, [f"{n}/scale" for n in state_names] + action_names


def record_coords(model: str) -> dict[str, Any]:
    """The coordinates of the record variables (state, action and critic-input names)."""
    state_names, action_names, input_names = _names(model)
    return {
        "state_dim": ("state_dim", np.array(state_names, dtype=object), {"long_name": "state"}),
        "action_dim": ("action_dim", np.array(action_names, dtype=object), {"long_name": "action"}),
        "critic_input": (
            "critic_input",
            np.array(input_names, dtype=object),
            {"long_name": "critic input"},
        ),
    }


def record_variables(
    model: str, records: Mapping[int, dict[str, np.ndarray]], recorded: list[int]
) -> dict[str, Any]:
    """The ``record_*`` variables of the episodes ``recorded`` (sorted), concatenated."""
    recs = [records[e] for e in recorded]
    rec_len = [len(r["reward"]) for r in recs]
    state_units = json.dumps(STATE_UNITS[model])
    mixed = "mixed (see component_units)"

    def cat(field: str) -> np.ndarray:
        return np.concatenate([r[field] for r in recs])

    return {
        "record_episode": (
            ("record",),
            np.repeat(np.asarray(recorded, dtype=np.int32), rec_len),
            cf_attrs("1", "episode of the recorded step"),
        ),
        "record_t": (
            ("record",),
            np.concatenate([np.arange(n, dtype=np.int32) for n in rec_len]),
            cf_attrs("1", "step index within the episode (0-based)"),
        ),
        "record_state": (
            ("record", "state_dim"),
            cat("state"),
            cf_attrs(mixed, "state x(t) before the step's action", component_units=state_units),
        ),
        "record_action": (
            ("record", "action_dim"),
            cat("action"),
            cf_attrs("1", "actor output u(t) applied at this step (before force/torque scaling)"),
        ),
        "record_next_state": (
            ("record", "state_dim"),
            cat("next_state"),
            cf_attrs(mixed, "state after the step", component_units=state_units),
        ),
        "record_reward": (
            ("record",),
            cat("reward"),
            cf_attrs(
                "1",
                "reinforcement r(t) (cart-pole: -1 at failure) or stage cost (spacecraft)",
            ),
        ),
        "record_failed": (
            ("record",),
            cat("failed").astype(np.int8),
            cf_attrs("1", "1 at a failure step", flag_values=[0, 1]),
        ),
        "record_critic_input": (
            ("record", "critic_input"),
            cat("input"),
            cf_attrs("1", "critic input [x(t+1)/scale, u] whose J the critic cycles update"),
        ),
        "record_prev_critic_input": (
            ("record", "critic_input"),
            cat("prev_input"),
            cf_attrs("1", "critic input that produced J(t-1) at this step"),
        ),
        "record_actor_weights": (
            ("record", "actor_param"),
            cat("actor_weights"),
            cf_attrs("1", "actor flat weights after the step's actor cycles"),
        ),
        "record_td_error": (
            ("record",),
            cat("td_error"),
            cf_attrs(
                "1",
                "signed critic error e_c at the step's first critic evaluation "
                "(critic_loss = 1/2 e_c^2)",
                comment=TD_ERROR_FORMS,
            ),
        ),
        "record_critic_update_sq": (
            ("record",),
            cat("update_sq"),
            cf_attrs("1", "squared norm of the step's critic weight change (cycles and rescaling)"),
        ),
    }


def run_dataset(
    settings: Mapping[str, Any],
    seed: int,
    system: str,
    run: dict[str, Any],
    recorded: list[int],
    mid: int,
) -> xr.Dataset:
    model = settings["model"]
    cspec, aspec = critic_spec(settings), actor_spec(settings)
    n_ep = run["episodes_run"]
    episodes = np.arange(1, n_ep + 1, dtype=np.int64)
    step_episode = np.repeat(episodes, run["lengths"]).astype(np.int32)

    status = run["status"]
    final_len = int(run["lengths"][-1])
    success = int(final_len == settings["max_steps"] and not run["failed"][-1] and status == OK)

    data_vars = {
        "critic_weights": (
            ("episode", "critic_param"),
            run["wc"],
            cf_attrs("1", "critic flat weights at the end of each episode"),
        ),
        "actor_weights": (
            ("episode", "actor_param"),
            run["wa"],
            cf_attrs("1", "actor flat weights at the end of each episode"),
        ),
        "critic_weights_initial": (
            ("critic_param",),
            run["wc0"],
            cf_attrs("1", "critic flat weights before episode 1"),
        ),
        "actor_weights_initial": (
            ("actor_param",),
            run["wa0"],
            cf_attrs("1", "actor flat weights before episode 1"),
        ),
        "critic_param_name": (
            ("critic_param",),
            np.array(cspec.param_names(), dtype=object),
            cf_attrs("1", "critic parameter label (W1[i,j], b1[i], W2, b2)"),
        ),
        "actor_param_name": (
            ("actor_param",),
            np.array(aspec.param_names(), dtype=object),
            cf_attrs("1", "actor parameter label (W1[i,j], b1[i], W2, b2)"),
        ),
        "episode_length": (
            ("episode",),
            run["lengths"].astype(np.int32),
            cf_attrs("1", "time steps executed in the episode"),
        ),
        "episode_failed": (
            ("episode",),
            run["failed"],
            cf_attrs("1", "1 if the episode ended by failure or state limit", flag_values=[0, 1]),
        ),
        "episode_reinitialized": (
            ("episode",),
            run["reinit"],
            cf_attrs("1", "1 if both networks were re-drawn after this episode (stall rule)"),
        ),
        "episode_critic_lr_factor": (
            ("episode",),
            np.array([critic_lr_factor(settings, int(e)) for e in episodes]),
            cf_attrs("1", "critic learning-rate growth factor in force during the episode"),
        ),
        "critic_loss": (
            ("step",),
            run["loss"],
            cf_attrs(
                "1",
                "critic error E_c = 1/2 e_c^2 at the first critic evaluation of each step",
            ),
        ),
        "dJ_du": (
            ("step", "action_dim"),
            run["dJdu"],
            cf_attrs("1", "dJ/du at the actor output, first actor cycle of each step"),
        ),
        "step_episode": (("step",), step_episode, cf_attrs("1", "episode of each training step")),
        **record_variables(model, run["records"], recorded),
    }
    coords = {
        "episode": ("episode", episodes, cf_attrs("1", "training episode (1-based)")),
        **record_coords(model),
    }
    attrs = {
        "system": system,
        "model": model,
        "seed": seed,
        "config": settings_json(settings),
        "episodes_run": n_ep,
        "diverged": int(status != OK),
        "divergence_reason": STATUS_REASONS[status],
        "final_episode": n_ep,
        "mid_episode": mid,
        "recorded_episodes": json.dumps(recorded),
        "critic_spec": json.dumps(cspec.to_dict()),
        "actor_spec": json.dumps(aspec.to_dict()),
        "success": success,
        "total_steps": int(run["lengths"].sum()),
    }
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)
