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
from critic_landscape.files.variables import declared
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
        "state_dim": declared("run", "state_dim", np.array(state_names, dtype=object)),
        "action_dim": declared("run", "action_dim", np.array(action_names, dtype=object)),
        "critic_input": declared("run", "critic_input", np.array(input_names, dtype=object)),
    }


def record_variables(
    model: str, records: Mapping[int, dict[str, np.ndarray]], recorded: list[int]
) -> dict[str, Any]:
    """The ``record_*`` variables of the episodes ``recorded`` (sorted), concatenated."""
    recs = [records[e] for e in recorded]
    rec_len = [len(r["reward"]) for r in recs]
    state_units = json.dumps(STATE_UNITS[model])

    def cat(field: str) -> np.ndarray:
        return np.concatenate([r[field] for r in recs])

    return {
        "record_episode": declared(
            "run", "record_episode", np.repeat(np.asarray(recorded, dtype=np.int32), rec_len)
        ),
        "record_t": declared(
            "run", "record_t", np.concatenate([np.arange(n, dtype=np.int32) for n in rec_len])
        ),
        "record_state": declared("run", "record_state", cat("state"), component_units=state_units),
        "record_action": declared("run", "record_action", cat("action")),
        "record_next_state": declared(
            "run", "record_next_state", cat("next_state"), component_units=state_units
        ),
        "record_reward": declared("run", "record_reward", cat("reward")),
        "record_failed": declared(
            "run", "record_failed", cat("failed").astype(np.int8), flag_values=[0, 1]
        ),
        "record_critic_input": declared("run", "record_critic_input", cat("input")),
        "record_prev_critic_input": declared("run", "record_prev_critic_input", cat("prev_input")),
        "record_actor_weights": declared("run", "record_actor_weights", cat("actor_weights")),
        "record_td_error": declared(
            "run", "record_td_error", cat("td_error"), comment=TD_ERROR_FORMS
        ),
        "record_critic_update_sq": declared("run", "record_critic_update_sq", cat("update_sq")),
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
        "critic_weights": declared("run", "critic_weights", run["wc"]),
        "actor_weights": declared("run", "actor_weights", run["wa"]),
        "critic_weights_initial": declared("run", "critic_weights_initial", run["wc0"]),
        "actor_weights_initial": declared("run", "actor_weights_initial", run["wa0"]),
        "critic_param_name": declared(
            "run", "critic_param_name", np.array(cspec.param_names(), dtype=object)
        ),
        "actor_param_name": declared(
            "run", "actor_param_name", np.array(aspec.param_names(), dtype=object)
        ),
        "episode_length": declared("run", "episode_length", run["lengths"].astype(np.int32)),
        "episode_failed": declared("run", "episode_failed", run["failed"], flag_values=[0, 1]),
        "episode_reinitialized": declared("run", "episode_reinitialized", run["reinit"]),
        "episode_critic_lr_factor": declared(
            "run",
            "episode_critic_lr_factor",
            np.array([critic_lr_factor(settings, int(e)) for e in episodes]),
        ),
        "critic_loss": declared("run", "critic_loss", run["loss"]),
        "dJ_du": declared("run", "dJ_du", run["dJdu"]),
        "step_episode": declared("run", "step_episode", step_episode),
        **record_variables(model, run["records"], recorded),
    }
    coords = {
        "episode": declared("run", "episode", episodes),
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
