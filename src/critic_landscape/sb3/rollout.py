"""Roll out an off-policy run file's recorded actor on any gymnasium environment
(``critic-landscape evaluate --run run.nc --env-id Pendulum-v1``), and rebuild the SB3 model
a run file's layout describes (also used by ``from-sb3``'s tests and the examples).

The model is rebuilt from the file alone: the algorithm, the actor's parameter layout
(``actor_layout``) and the Q head's spec (``critic_spec``) give SB3's ``net_arch`` and
activation; the recorded weights are then loaded into its actor. An observation normalizer
(VecNormalize) is not part of the run file: a run trained under one sees raw observations here.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import load_vector
from critic_landscape.settings.checks import whole_number

ACTIVATIONS = {"relu": "ReLU", "tanh": "Tanh", "elu": "ELU", "leaky_relu": "LeakyReLU",
               "silu": "SiLU", "gelu": "GELU"}  # fmt: skip


def policy_kwargs_of(attrs: dict[str, Any]) -> dict[str, Any]:
    """SB3 ``policy_kwargs`` (net_arch pi/qf, activation_fn) of a run file's attributes."""
    import torch

    algorithm = str(attrs.get("algorithm"))
    layout = json.loads(attrs["actor_layout"])
    spec = json.loads(attrs["critic_spec"])
    stack = "latent_pi" if algorithm == "sac" else "mu"
    pi = [int(s[0]) for n, s in layout if n.startswith(stack + ".") and n.endswith(".weight")]
    if algorithm != "sac":
        pi = pi[:-1]  # TD3/DDPG's mu stack ends in the action layer
    return {
        "net_arch": {"pi": pi, "qf": [int(n) for n in spec["sizes"][1:-1]]},
        "activation_fn": getattr(torch.nn, ACTIVATIONS[spec.get("activation", "relu")]),
        "n_critics": int(attrs.get("n_critics", 2)),
    }


def model_for_run(attrs: dict[str, Any], env: Any, seed: int = 0):
    """An SB3 SAC/TD3/DDPG model on ``env`` with the layout of a run file's attributes."""
    from stable_baselines3 import DDPG, SAC, TD3

    algorithm = str(attrs.get("algorithm"))
    cls = {"sac": SAC, "td3": TD3, "ddpg": DDPG}.get(algorithm)
    if cls is None:
        raise CriticLandscapeError(f"algorithm {algorithm!r} is not SB3's SAC, TD3 or DDPG")
    kwargs = policy_kwargs_of(attrs)
    if algorithm == "ddpg":
        kwargs.pop("n_critics")
    model = cls("MlpPolicy", env, policy_kwargs=kwargs, seed=seed, device="cpu", buffer_size=1)
    want = [[n, list(p.shape)] for n, p in model.actor.named_parameters()]
    if want != json.loads(attrs["actor_layout"]):
        raise CriticLandscapeError(
            f"the environment's actor layout {want} differs from the run's actor_layout "
            "(another observation or action space?)"
        )
    return model


def evaluate_on_env(
    run_path: str | Path, env_id: str | None = None, episodes: int = 10, seed: int = 0,
    episode: Any = "final",
) -> dict[str, Any]:  # fmt: skip
    """Roll the run's actor (of ``episode``, default final) out deterministically for
    ``episodes`` episodes of gymnasium env ``env_id`` (default: the run's ``env_id``), reset
    with seeds seed, seed + 1, ..; returns the returns, lengths and their mean and std."""
    import gymnasium as gym

    from critic_landscape.files.ncfile import read_file, values_in
    from critic_landscape.files.runs import episode_number

    whole_number(episodes, "--episodes", 1)
    ds = read_file(run_path, "offpolicy_run")
    env_id = env_id or str(ds.attrs.get("env_id", "unknown"))
    if env_id in ("", "unknown"):
        raise CriticLandscapeError(
            f"{run_path} names no environment (env_id unknown): give --env-id, e.g. Pendulum-v1"
        )
    try:
        env = gym.make(env_id)
    except Exception as exc:  # gymnasium raises its own errors for unknown or broken ids
        raise CriticLandscapeError(f"gymnasium cannot make {env_id!r}: {type(exc).__name__}: {exc}") from None  # fmt: skip
    ep = episode_number(ds, episode, str(run_path))
    rows = np.flatnonzero(values_in(ds, "episode") == ep)
    if not rows.size:
        raise CriticLandscapeError(f"{run_path}: episode {ep} is not in the run")
    actor = values_in(ds, "actor_weights", ("episode", ...))[rows[0]]
    if not np.all(np.isfinite(actor)):
        raise CriticLandscapeError(f"{run_path}: the actor weights of episode {ep} are not finite")
    model = model_for_run(ds.attrs, env, seed)
    load_vector(model.actor, actor)
    returns, lengths = [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        total, steps, done = 0.0, 0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            steps += 1
            done = terminated or truncated
        returns.append(total)
        lengths.append(steps)
    return {
        "env_id": env_id,
        "episode": int(ep),
        "algorithm": str(ds.attrs.get("algorithm")),
        "episodes": episodes,
        "seed": seed,
        "returns": returns,
        "lengths": lengths,
        "mean_return": float(np.mean(returns)),
        "std_return": float(np.std(returns)),
        "mean_length": float(np.mean(lengths)),
    }
