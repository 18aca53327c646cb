"""Tiny stable-baselines3 runs on the spacecraft environment (16 x 16 networks, a few hundred
steps) with the CriticRecorder, for the off-policy and TD-spectrum tests."""

from __future__ import annotations

from critic_landscape.envs.gym_envs import SpacecraftAttitudeEnv
from critic_landscape.sb3 import CriticRecorder
from critic_landscape.settings.adhdp import resolve_settings

KW = dict(learning_starts=20, batch_size=32, device="cpu")


def spacecraft_env(**kw):
    settings = resolve_settings("spacecraft")
    settings["max_steps"] = 500
    return SpacecraftAttitudeEnv(
        settings, control_period=0.05, torque_scale=0.05, initial_state_noise=0.02, **kw
    )


def learn(algo, path, steps=300, seed=3, recorder=True, **rec_kw):
    # a fresh policy_kwargs per model: SB3 adds its own keys to the dict it is given
    model = algo(
        "MlpPolicy", spacecraft_env(), seed=seed, policy_kwargs={"net_arch": [16, 16]}, **KW
    )
    cb = CriticRecorder(path, replay_batch=48, seed=5, **rec_kw) if recorder else None
    model.learn(steps, callback=cb)
    return model, cb
