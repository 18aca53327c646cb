"""Train an off-policy system (``algorithm: sac``, ``td3``, ``ddpg``) with stable-baselines3 on
its gymnasium environment, recorded by CriticRecorder, and evaluate its final policy.

The evaluation rolls the deterministic final policy (the actor recorded at the last episode's
end) out from the system's initial state for ``eval_horizon`` dt steps, and scores it as the
ADHDP runs are scored (adhdp.evaluation): the normalized stage cost of every dt step, 1 from a
failure on, discounted by the ADHDP systems' evaluation gamma (0.95 per dt step), so that the
normalized costs of the two algorithms compare.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import load_vector
from critic_landscape.envs.gym_envs import make_env
from critic_landscape.envs.systems import (
    cartpole_normalized_cost,
    normalized_cost,
    spacecraft_normalized_cost,
)
from critic_landscape.files.contracts import ATTITUDE_TOLERANCE
from critic_landscape.files.ncfile import values_in
from critic_landscape.files.variables import cf_attrs
from critic_landscape.sb3.recorder import CriticRecorder
from critic_landscape.settings.adhdp import MODEL_DEFAULTS, OFFPOLICY, settings_json
from critic_landscape.settings.checks import whole_number


class StopAfterEpisodes(BaseCallback):
    """End training at the first step after ``episodes`` episodes, so that the last episode's
    final transition is in the buffer and its gradient step done (SB3's
    StopTrainingOnMaxEpisodes stops before that transition is stored)."""

    def __init__(self, episodes: int) -> None:
        super().__init__(0)
        self.episodes = int(episodes)
        self.done = 0

    def _on_step(self) -> bool:
        if self.done >= self.episodes:
            return False
        self.done += int(np.sum(self.locals["dones"]))
        return True


class TrainingProgress(BaseCallback):
    """A tqdm bar over environment steps (SB3's own ``progress_bar`` needs ``rich``, which is no
    dependency); silent when stderr is no terminal, as in the pipeline's logs."""

    def __init__(self, total: int) -> None:
        super().__init__(0)
        self.total = int(total)

    def _on_training_start(self) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=self.total, desc="training", unit="step", disable=None)

    def _on_step(self) -> bool:
        self.bar.update(self.model.num_timesteps - self.bar.n)
        return True

    def _on_training_end(self) -> None:
        self.bar.close()


def build_model(settings: Mapping[str, Any], seed: int):
    """The stable-baselines3 model of resolved off-policy settings on the system's env."""
    from stable_baselines3 import DDPG, SAC, TD3

    algo = settings["algorithm"]
    if algo not in OFFPOLICY:
        raise CriticLandscapeError(f"algorithm {algo!r} is not off-policy ({', '.join(OFFPOLICY)})")
    env = make_env(settings)
    lr = float(settings["learning_rate"])
    kwargs = dict(
        # SB3 calls a schedule with the fraction of the planned steps still to go
        learning_rate=(lambda remaining: lr * remaining)
        if settings["learning_rate_schedule"] == "linear"
        else lr,
        buffer_size=int(settings["buffer_size"]),
        learning_starts=int(settings["learning_starts"]),
        batch_size=int(settings["batch_size"]),
        tau=float(settings["tau"]),
        gamma=float(settings["gamma"]),
        train_freq=int(settings["train_freq"]),
        gradient_steps=int(settings["gradient_steps"]),
        policy_kwargs={"net_arch": list(settings["net_arch"])},
        seed=int(seed),
        device="cpu",
        verbose=0,
    )
    if algo == "sac":
        ent = settings["ent_coef"]
        model = SAC("MlpPolicy", env, ent_coef=ent if ent == "auto" else float(ent), **kwargs)
    else:
        model = (TD3 if algo == "td3" else DDPG)("MlpPolicy", env, **kwargs)
    if not settings["actor_bias"]:
        remove_actor_mean_bias(model)
    # SB3's default logger makes an empty SB3-<time> folder in the temp directory at every
    # learn(), even at verbose 0; a logger with no outputs writes nothing anywhere.
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def actor_mean_layers(model) -> list[torch.nn.Linear]:
    """The linear layers from the observation to the deterministic action of an SB3 SAC, TD3
    or DDPG actor (and of its target actor): SAC's latent_pi and mu; TD3/DDPG's mu stack."""
    actors = [model.actor] + ([model.actor_target] if hasattr(model, "actor_target") else [])
    layers = []
    for actor in actors:
        mods = [*actor.latent_pi, actor.mu] if hasattr(actor, "latent_pi") else list(actor.mu)
        layers += [m for m in mods if isinstance(m, torch.nn.Linear)]
    return layers


def remove_actor_mean_bias(model) -> None:
    """Zero the biases of the actor's mean path and keep them there (no gradient, so Adam
    leaves them): with ReLU hidden layers the deterministic action is then exactly 0 at
    observation 0, the target. SAC's log-std head keeps its bias: the exploration noise needs
    no zero at the target.

    Why (docs/offpolicy.md section 6): with biases, the trained actor is a steep controller
    around a nonzero action at the target, and the spacecraft comes to rest where that
    controller crosses zero, bias / gain away from the target.
    """
    with torch.no_grad():
        for layer in actor_mean_layers(model):
            layer.bias.zero_()
            layer.bias.requires_grad_(False)


def evaluate_policy_rollout(model, settings: Mapping[str, Any]) -> dict[str, Any]:
    """The deterministic policy from the initial state for eval_horizon dt steps (no noise).

    Returns state (n + 1, state_dim) and action (n, action_dim) per control step, the
    normalized cost per dt step, and the scores.
    """
    env = make_env({**settings, "initial_state_noise": 0.0})
    p = env.p
    horizon = int(settings["eval_horizon"])
    steps = -(-horizon // env.substeps)  # control steps covering the horizon
    obs, info = env.reset(seed=0)
    states, actions = [info["state"]], []
    cost = np.ones(steps * env.substeps)
    failed = False
    for k in range(steps):
        a, _ = model.predict(obs, deterministic=True)
        obs, _, failed, _, info = env.step(a)
        c = _period_costs(settings, env, info, np.asarray(a, np.float64), p, failed)
        cost[k * env.substeps : k * env.substeps + c.size] = c
        states.append(info["state"])
        actions.append(np.asarray(a, np.float64))
        if failed:
            break
    cost = cost[:horizon]
    final = np.asarray(states[-1])
    out = {
        "state": np.asarray(states),
        "action": np.asarray(actions),
        "cost": cost,
        "failed": bool(failed),
        "steps": len(actions),
        "normalized_cost": normalized_cost(cost, MODEL_DEFAULTS[settings["model"]]["gamma"]),
        "mean_cost": float(np.mean(cost)),
    }
    if settings["model"] == "spacecraft":
        out["final_attitude_error"] = float(np.max(np.abs(final[:3])))
        out["converged"] = bool(not failed and out["final_attitude_error"] < ATTITUDE_TOLERANCE)
    else:
        out["converged"] = not failed
    return out


def evaluate_final_policy(model, run, settings: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`evaluate_policy_rollout` of a run's final policy: the actor recorded at its final
    episode's end (an xarray Dataset or NcData), loaded into ``model``."""
    row = int(np.flatnonzero(values_in(run, "episode") == int(run.attrs["final_episode"]))[0])
    actor = values_in(run, "actor_weights", ("episode", ...))[row]
    load_vector(model.actor, actor)
    return evaluate_policy_rollout(model, settings)


def _period_costs(settings, env, info: dict, a: np.ndarray, p: np.ndarray, failed: bool):
    """Normalized stage cost (k,) of each dt step of one control period (1 at a failure)."""
    a = np.clip(a, -1.0, 1.0)
    if settings["model"] == "spacecraft":
        M = env.torque_scale * a
        c = [spacecraft_normalized_cost(x, M, False, p) for x in info["substep_states"]]
    else:
        c = [cartpole_normalized_cost(x, False, p) for x in info["substep_states"]]
    c = np.asarray(c)
    if failed:
        c[-1] = 1.0
    return c


def train_offpolicy(
    settings: Mapping[str, Any], seed: int = 0, system: str | None = None, progress: bool = False
):
    """Train, record and evaluate an off-policy system; the off-policy run file's Dataset.

    progress: a progress bar over the steps (on a terminal only)."""

    torch.manual_seed(int(seed))
    model = build_model(settings, seed)
    recorder = CriticRecorder(
        None,
        snapshot_episodes=[e for e in settings.get("snapshot_episodes", [])],
        replay_batch=int(settings["replay_batch"]),
        seed=int(seed),
        attrs={
            "config": settings_json(settings),
            "system": system or settings["model"],
            "model": settings["model"],
            "seed": int(seed),
        },
    )
    episodes = int(settings["episodes"])
    horizon = make_env(settings).horizon
    try:
        callbacks = [recorder, StopAfterEpisodes(episodes)]
        if progress:
            callbacks.append(TrainingProgress(episodes * horizon))
        model.learn(episodes * horizon + 1, callback=callbacks)
        stopped = ""
    except ValueError as exc:
        # A diverged agent: NaN weights make torch's Normal refuse its parameters. The run up
        # to there is data (docs/offpolicy.md); the evaluation below scores its last finite actor.
        stopped = f"{type(exc).__name__}: {str(exc).splitlines()[0]}"
        recorder.finish(diverged=True)
    ds = recorder.dataset()
    ds.attrs["training_stopped_by"] = stopped
    ev = evaluate_final_policy(model, ds, settings)
    ds = ds.assign(
        eval_state=(
            ("eval_step", "state_dim"),
            ev["state"],
            cf_attrs("rad or rad s-1", "state of the evaluation rollout per control step"),
        ),
        eval_action=(
            ("eval_step_action", "action_dim"),
            ev["action"],
            cf_attrs("1", "deterministic policy action per control step, in [-1, 1]"),
        ),
    )
    ds.attrs.update(
        {
            "episodes_run": int(ds.sizes["episode"]),
            "eval_failed": int(ev["failed"]),
            "eval_converged": int(ev["converged"]),
            "eval_normalized_cost": float(ev["normalized_cost"]),
            "eval_mean_cost": float(ev["mean_cost"]),
            "eval_steps": int(ev["steps"]),
            "control_period": float(make_env(settings).control_period),
        }
    )
    if "final_attitude_error" in ev:
        ds.attrs["eval_final_attitude_error"] = ev["final_attitude_error"]
    return ds


def evaluate_offpolicy_run_file(path: str | Path, horizon: int | None = None) -> dict[str, Any]:
    """The evaluation JSON of an off-policy run's final policy (the recorded final actor in a
    model rebuilt from the run's settings), as adhdp.evaluation scores an ADHDP run."""
    from critic_landscape.files.ncfile import read_file

    ds = read_file(path, "offpolicy_run")
    if "config" not in ds.attrs:
        raise CriticLandscapeError(
            f"{path}: no 'config' attribute (a run recorded outside critic-landscape's trainer "
            "has no settings to rebuild its environment from)"
        )
    settings = json.loads(ds.attrs["config"])
    if horizon is not None:
        what = "a positive number of steps"
        settings["eval_horizon"] = whole_number(
            horizon, "horizon", 1, integral_floats=True, what=what
        )
    model = build_model(settings, int(ds.attrs.get("seed", 0)))
    ev = evaluate_final_policy(model, ds, settings)
    record = {
        "normalized_cost": float(ev["normalized_cost"]),
        "mean_cost": float(ev["mean_cost"]),
        "failed": bool(ev["failed"]),
        "converged": bool(ev["converged"]),
        "steps": int(ev["steps"]),
        "horizon": int(settings["eval_horizon"]),
        "gamma": float(MODEL_DEFAULTS[settings["model"]]["gamma"]),
        "final_episode": int(ds.attrs["final_episode"]),
        "system": ds.attrs.get("system", settings["model"]),
        "seed": int(ds.attrs.get("seed", -1)),
        "diverged": bool(int(ds.attrs.get("diverged", 0))),
        "algorithm": settings["algorithm"],
        "episodes_run": int(ds.sizes["episode"]),
    }
    if "final_attitude_error" in ev:
        record["final_attitude_error"] = ev["final_attitude_error"]
    return record
