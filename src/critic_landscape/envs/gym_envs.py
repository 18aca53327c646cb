"""Gymnasium environments of the two systems, on the same dynamics code as the ADHDP runs.

``critic_landscape/SpacecraftAttitude-v0`` and ``critic_landscape/CartPole-v0`` (registered when
this module is imported; ``gymnasium.make("critic_landscape.envs.gym_envs:critic_landscape/
SpacecraftAttitude-v0")`` imports it). Both take continuous actions in [-1, 1] and integrate the
numba RK4 step of :mod:`critic_landscape.envs.systems` (dt of the settings) with the action held
for a control period of ``control_period`` seconds (a whole number of dt steps).

``info["substep_states"]`` holds the state at the start of each dt step of the period (the
evaluation scores every dt step, as the ADHDP rollout does).

* Spacecraft: observation the state [theta1..3 (rad), omega1..3 (rad/s)] divided by
  ``observation_scale`` (the states are O(0.1): scaled, they reach the networks at O(1)); torque
  ``torque_scale * a`` [N m]; reward ``-reward_scale * (x'Px + u'Qu)`` at the end of the control
  period; terminated at the state limits (reward ``-failure_penalty`` there), truncated after
  ``max_steps * dt`` seconds.
* Cart-pole: observation [theta, theta_dot, x, x_dot] divided by ``input_scale``; force
  ``force * a`` [N] (continuous, not the ADHDP's bang-bang); reward 0 per period and
  ``-failure_penalty`` at failure (the system's reinforcement, scaled), terminated there.

A stage cost that only reaches 0 at the target makes termination attractive to an agent that
maximizes return; the failure penalty is what keeps leaving the state limits worse than any
flight inside them (docs/offpolicy.md).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.envs.systems import (
    SC_P,
    SC_Q,
    cartpole_failed,
    cartpole_params,
    cartpole_rk4,
    spacecraft_failed,
    spacecraft_params,
    spacecraft_reward,
    spacecraft_step,
)
from critic_landscape.files.contracts import ATTITUDE_TOLERANCE
from critic_landscape.settings.offpolicy import control_steps

SPACECRAFT_ID = "critic_landscape/SpacecraftAttitude-v0"
# The state scale of the "log" reward [rad, rad/s]: the attitude tolerance of a converged run.
LOG_REWARD_REF = ATTITUDE_TOLERANCE
CARTPOLE_ID = "critic_landscape/CartPole-v0"
# Settings the environments read beyond the dynamics', with their defaults.
ENV_DEFAULTS: dict[str, Any] = {
    "control_period": None,  # None: one dt per action
    "reward_scale": 1.0,
    "failure_penalty": 1.0,
    "initial_state_noise": 0.0,
    "reward": "quadratic",
    "observation_scale": 1.0,
}


# Observations are bounded at this multiple of the state limits, which a state crosses at most
# by one control period's motion before the episode ends.
OBSERVATION_BOUND = 10.0


def _observation_box(limits: np.ndarray) -> gym.spaces.Box:
    high = (OBSERVATION_BOUND * np.asarray(limits, dtype=np.float64)).astype(np.float32)
    return gym.spaces.Box(-high, high, dtype=np.float32)


class _SystemEnv(gym.Env):
    """Shared reset/step bookkeeping: settings, period, RNG of the initial-state noise."""

    metadata = {"render_modes": []}
    model = ""

    def __init__(self, settings: Mapping[str, Any] | None = None, **overrides: Any) -> None:
        from critic_landscape.settings.adhdp import resolve_settings

        base = dict(settings) if settings is not None else resolve_settings(self.model)
        if base.get("model") != self.model:
            raise CriticLandscapeError(
                f"{type(self).__name__} needs {self.model} settings, got model {base.get('model')!r}"
            )
        self.settings = {**ENV_DEFAULTS, **base, **overrides}
        self.substeps, self.horizon = control_steps(self.settings)
        self.control_period = self.substeps * float(self.settings["dt"])
        self.reward_scale = float(self.settings["reward_scale"])
        self.failure_penalty = float(self.settings["failure_penalty"])
        self.noise = float(self.settings["initial_state_noise"])
        self.state = np.zeros(self.state_dim)
        self.steps = 0

    state_dim = 0
    obs_divisor: float | np.ndarray = 1.0
    observation_space: gym.spaces.Box

    def initial(self) -> np.ndarray:
        return np.zeros(self.state_dim)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        x0 = self.initial()
        if self.noise > 0.0:
            x0 = x0 + self.np_random.uniform(-self.noise, self.noise, size=self.state_dim)
        self.state = np.asarray(x0, dtype=np.float64)
        self.steps = 0
        return self.observe(), {"state": self.state.copy()}

    def observe(self) -> np.ndarray:
        """The state divided by ``obs_divisor`` (1, or per state), inside the observation space."""
        return self.clip(self.state / self.obs_divisor)

    def outcome(self, x: np.ndarray, failed: bool, starts: list, reward: float, **info: Any):
        """The (obs, reward, terminated, truncated, info) of a step that ended at state x."""
        truncated = not failed and self.steps >= self.horizon
        info = {"state": x.copy(), **info, "substep_states": np.array(starts)}
        return self.observe(), reward, failed, truncated, info

    def failed(self, x: np.ndarray) -> bool:
        raise NotImplementedError

    def integrate(self, rk4_step) -> tuple[np.ndarray, bool, list[np.ndarray]]:
        """Hold the action over the control period: ``rk4_step(x)`` once per dt step, stopping at
        a failure. Returns the new state, whether it failed, and the state before each step."""
        x, starts = self.state, []
        failed = False
        for _ in range(self.substeps):
            starts.append(x)
            x = rk4_step(x)
            if self.failed(x):
                failed = True
                break
        self.state = x
        self.steps += 1
        return x, failed, starts

    def clip(self, obs: np.ndarray) -> np.ndarray:
        """obs inside the observation space (a failing step's state may lie beyond it)."""
        space = self.observation_space
        return np.clip(np.nan_to_num(obs, nan=0.0), space.low, space.high).astype(np.float32)


class SpacecraftAttitudeEnv(_SystemEnv):
    """Spacecraft attitude regulation to zero (docs/offpolicy.md); settings as resolve_settings."""

    model = "spacecraft"
    state_dim = 6

    def __init__(self, settings: Mapping[str, Any] | None = None, **overrides: Any) -> None:
        super().__init__(settings, **overrides)
        self.p = spacecraft_params(self.settings)
        self.torque_scale = float(self.settings["torque_scale"])
        self.reward_kind = self.settings["reward"]
        self.obs_divisor = float(self.settings["observation_scale"])
        limits = np.repeat([self.settings["theta_limit"], self.settings["omega_limit"]], 3)
        self.observation_space = _observation_box(limits / self.obs_divisor)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)

    def initial(self) -> np.ndarray:
        return np.asarray(self.settings["initial_state"], dtype=np.float64)

    def failed(self, x: np.ndarray) -> bool:
        return bool(spacecraft_failed(x, self.p))

    def step(self, action):
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(3), -1.0, 1.0)
        M = self.torque_scale * a
        x, failed, starts = self.integrate(lambda s: spacecraft_step(s, M, self.p))
        if failed:
            reward = -self.failure_penalty
        elif self.reward_kind == "absolute":
            # |x|_1 instead of x'x: a slope that does not vanish at the target (docs/offpolicy.md)
            reward = -self.reward_scale * (
                self.p[SC_P] * float(np.abs(x).sum()) + self.p[SC_Q] * float(np.abs(M).sum())
            )
        elif self.reward_kind == "log":
            # log(1 + |x|/x_ref): steepest near the target, where precision is asked for
            reward = -self.reward_scale * (
                self.p[SC_P] * float(np.log1p(np.abs(x) / LOG_REWARD_REF).sum())
                + self.p[SC_Q] * float(np.abs(M).sum())
            )
        else:
            reward = -self.reward_scale * float(spacecraft_reward(x, M, self.p))
        return self.outcome(x, failed, starts, reward, torque=M)


class CartPoleEnv(_SystemEnv):
    """Cart-pole balancing with a continuous force (docs/offpolicy.md)."""

    model = "cartpole"
    state_dim = 4

    def __init__(self, settings: Mapping[str, Any] | None = None, **overrides: Any) -> None:
        super().__init__(settings, **overrides)
        self.p = cartpole_params(self.settings)
        self.force = float(self.settings["force"])
        self.obs_divisor = np.asarray(self.settings["input_scale"], dtype=np.float64)
        limits = np.array(
            [math.radians(self.settings["theta_limit_deg"]), 0.0, self.settings["x_limit"], 0.0]
        )
        # the rates have no failure limit: their input scale stands in for one
        limits = np.where(limits > 0, limits, self.obs_divisor)
        self.observation_space = _observation_box(limits / self.obs_divisor)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def failed(self, x: np.ndarray) -> bool:
        return bool(cartpole_failed(x, self.p))

    def step(self, action):
        f = self.force * float(np.clip(np.asarray(action, dtype=np.float64).reshape(1)[0], -1, 1))
        x, failed, starts = self.integrate(lambda s: cartpole_rk4(s, f, self.p))
        reward = -self.failure_penalty if failed else 0.0
        return self.outcome(x, failed, starts, reward, force=f)


ENV_CLASSES = {"spacecraft": SpacecraftAttitudeEnv, "cartpole": CartPoleEnv}


def make_env(settings: Mapping[str, Any]) -> gym.Env:
    """The environment of resolved settings (its ``model``), wrapped as gymnasium.make would not:
    the step limit is the env's own truncation, so no TimeLimit is added."""
    return ENV_CLASSES[settings["model"]](settings)


def register_envs() -> None:
    """Register both ids with gymnasium (idempotent)."""
    for env_id, cls in ((SPACECRAFT_ID, SpacecraftAttitudeEnv), (CARTPOLE_ID, CartPoleEnv)):
        if env_id not in gym.registry:
            gym.register(env_id, entry_point=f"{__name__}:{cls.__name__}")


register_envs()
