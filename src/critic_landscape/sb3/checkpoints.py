"""An off-policy run file from stable-baselines3 checkpoints (``critic-landscape from-sb3``):
the zips of a ``CheckpointCallback`` (or of ``model.save``), one checkpoint per episode row in
the order of their timesteps, and optionally the saved replay buffer for the batches.

Weights are read without unpickling anything: an SB3 zip's ``policy.pth`` and
``pytorch_variables.pth`` are torch state dicts, loaded with ``torch.load(weights_only=True)``,
and its ``data`` member is JSON, of which only the plain entries are read (gamma, timesteps,
policy_kwargs, the target noise). A replay buffer file is a pickle: unpickling it runs
whatever code it names, so give ``--replay-buffer`` only files from a source you trust
(docs/own_agent.md).

The file's ``episode`` coordinate numbers the checkpoints 1..C; ``episode_timesteps`` holds
each checkpoint's environment steps. Returns and lengths are not in a checkpoint: they are NaN
and -1 (``episode_return_source = unknown``).
"""

from __future__ import annotations

import json
import re
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.files.offpolicy_run import OffPolicyRun, check_positive_int
from critic_landscape.sb3.heads import HEAD_NAMES

_STEPS = re.compile(r"_(\d+)_steps\.zip$")


def checkpoint_paths(sources: Sequence[str | Path]) -> list[Path]:
    """The checkpoint zips named by ``sources`` (zips, or folders whose ``*.zip`` are taken)."""
    paths: list[Path] = []
    for src in map(Path, sources):
        if src.is_dir():
            paths += sorted(src.glob("*.zip"))
        elif src.is_file():
            paths.append(src)
        else:
            raise CriticLandscapeError(f"checkpoint not found: {src}")
    if not paths:
        raise CriticLandscapeError(f"no checkpoint zips in {', '.join(map(str, sources))}")
    return paths


def read_checkpoint(path: Path) -> dict[str, Any]:
    """{data (plain JSON entries), policy (state dict), variables (state dict)} of an SB3 zip."""
    import torch

    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            if not {"data", "policy.pth"} <= names:
                raise CriticLandscapeError(f"{path} is not a stable-baselines3 checkpoint (no data or policy.pth)")  # fmt: skip
            data = json.loads(z.read("data"))
            policy = torch.load(z.open("policy.pth"), map_location="cpu", weights_only=True)
            variables = (
                torch.load(z.open("pytorch_variables.pth"), map_location="cpu", weights_only=True)
                if "pytorch_variables.pth" in names else {}
            )  # fmt: skip
    except (zipfile.BadZipFile, json.JSONDecodeError, RuntimeError) as exc:
        raise CriticLandscapeError(f"{path} is not a readable SB3 checkpoint ({type(exc).__name__}: {exc})") from None  # fmt: skip
    return {"path": path, "data": data, "policy": policy, "variables": variables}


def checkpoint_algorithm(data: dict[str, Any], path: Path) -> str:
    """sac, td3 or ddpg, from the policy class's module and the TD3/DDPG settings (no unpickling)."""
    module = str((data.get("policy_class") or {}).get("__module__", ""))
    if ".sac." in module:
        return "sac"
    if ".td3." in module:
        ddpg = data.get("policy_delay") == 1 and float(data.get("target_noise_clip", 1)) == 0.0
        return "ddpg" if ddpg else "td3"
    raise CriticLandscapeError(
        f"{path}: policy {module or 'unknown'} is not SAC's, TD3's or DDPG's"
    )


def _activation(data: dict[str, Any], path: Path) -> str:
    fn = (data.get("policy_kwargs") or {}).get("activation_fn")
    if fn is None:
        return "relu"  # SB3's default for SAC, TD3, DDPG
    text = json.dumps(fn)
    for cls, name in (("LeakyReLU", "leaky_relu"), ("ReLU", "relu"), ("Tanh", "tanh"), ("ELU", "elu"), ("SiLU", "silu"), ("GELU", "gelu")):  # fmt: skip
        if cls in text:
            return name
    raise CriticLandscapeError(f"{path}: cannot read policy_kwargs' activation_fn without unpickling it")  # fmt: skip


def _flat(state: dict, prefix: str) -> np.ndarray:
    parts = [v.detach().double().reshape(-1).numpy() for k, v in state.items() if k.startswith(prefix)]  # fmt: skip
    return np.concatenate(parts).astype(np.float32)


def checkpoint_row(ck: dict[str, Any], heads: int) -> dict[str, Any]:
    """A run-file row of one checkpoint's weights."""
    sd, data = ck["policy"], ck["data"]
    row = {
        "critic": np.stack([_flat(sd, f"critic.qf{j}.") for j in range(heads)]),
        "target": np.stack([_flat(sd, f"critic_target.qf{j}.") for j in range(heads)]),
        "actor": _flat(sd, "actor."),
        "return": np.nan, "length": -1, "failed": 0, "source": "unknown",
        "timesteps": int(data.get("num_timesteps", 0)),
    }  # fmt: skip
    if any(k.startswith("actor_target.") for k in sd):
        row["target_actor"] = _flat(sd, "actor_target.")
    log_coef = ck["variables"].get("log_ent_coef")
    if log_coef is not None:
        row["ent_coef"] = float(np.exp(float(log_coef.detach().reshape(-1)[0])))
    else:
        ent = data.get("ent_coef")
        row["ent_coef"] = float(ent) if isinstance(ent, (int, float)) else float("nan")
    return row


class _SpacesEnv:
    """A gymnasium Env with given spaces only (to build an SB3 model for the targets)."""

    def __new__(cls, observation_space, action_space):
        import gymnasium as gym

        env = type("CheckpointSpaces", (gym.Env,), {"reset": lambda self, **kw: (observation_space.sample(), {}), "step": lambda self, a: (observation_space.sample(), 0.0, False, False, {})})()  # fmt: skip
        env.observation_space, env.action_space = observation_space, action_space
        return env


def run_from_checkpoints(
    sources: Sequence[str | Path],
    replay_buffer: str | Path | None = None,
    snapshot_episodes: Sequence[int] = (),
    replay_batch: int = 4096,
    seed: int = 0,
):
    """The off-policy run Dataset of SB3 checkpoints (see the module docstring)."""
    import stable_baselines3

    check_positive_int(replay_batch, "replay_batch")
    cks = [read_checkpoint(p) for p in checkpoint_paths(sources)]
    cks.sort(key=lambda c: int(c["data"].get("num_timesteps", 0)))
    first = cks[0]
    algorithm = checkpoint_algorithm(first["data"], first["path"])
    sd = first["policy"]
    heads = len({k.split(".")[1] for k in sd if k.startswith("critic.qf")})
    weights = sorted({k.rsplit(".", 1)[0] for k in sd if k.startswith("critic.qf0.") and k.endswith("weight")}, key=lambda k: int(k.split(".")[2]))  # fmt: skip
    sizes = [int(sd[f"{weights[0]}.weight"].shape[1])] + [int(sd[f"{w}.weight"].shape[0]) for w in weights]  # fmt: skip
    activation = _activation(first["data"], first["path"])
    actor_layout = [[k[len("actor."):], list(v.shape)] for k, v in sd.items() if k.startswith("actor.")]  # fmt: skip
    n_act = int(sd["actor.mu.weight"].shape[0]) if "actor.mu.weight" in sd else int(actor_layout[-1][1][0])  # fmt: skip
    for ck in cks[1:]:
        if set(ck["policy"]) != set(sd) or any(ck["policy"][k].shape != sd[k].shape for k in sd):
            raise CriticLandscapeError(f"{ck['path']} has another network layout than {first['path']}")  # fmt: skip
    run = OffPolicyRun(
        algorithm=algorithm,
        critic_spec={"sizes": sizes, "activation": activation, "heads": 1},
        heads=[HEAD_NAMES[j] if j < len(HEAD_NAMES) else f"q{j + 1}" for j in range(heads)],
        gamma=float(first["data"].get("gamma", 0.99)),
        actor_layout=actor_layout,
        initial=None,
        obs_dim=sizes[0] - n_act,
        action_dim=n_act,
        snapshot_episodes=snapshot_episodes,
        replay_batch=replay_batch,
        seed=seed,
        attrs={"checkpoints": json.dumps([str(c["path"]) for c in cks])},
    )
    for ck in cks:
        run.add_episode(checkpoint_row(ck, heads))
    if replay_buffer is not None:
        sample = _batch_sampler(cks, run, Path(replay_buffer), algorithm, seed, replay_batch)  # fmt: skip
        for ep in run.snapshot_episodes:
            if ep <= len(cks):
                run.add_batch(ep, sample(ep))
    else:
        sample = lambda ep: "no replay buffer was given (from-sb3 --replay-buffer)"  # noqa: E731
    final, mid, diverged = run.make_batches(sample)
    ds = run.dataset(final, mid, diverged)
    ds.attrs.update({
        "env_id": "unknown",
        "stable_baselines3_version": stable_baselines3.__version__,
        "total_timesteps": int(cks[-1]["data"].get("num_timesteps", 0)),
        "made_by": "critic-landscape from-sb3",
    })  # fmt: skip
    return ds


def _batch_sampler(cks, run, path: Path, algorithm: str, seed: int, n: int):
    """ep -> the batch of checkpoint ep from the replay buffer pickle (or why not)."""
    import torch
    from stable_baselines3 import DDPG, SAC, TD3
    from stable_baselines3.common.save_util import load_from_pkl

    from critic_landscape.sb3.heads import critic_targets, replay_batch
    from critic_landscape.sb3.rollout import policy_kwargs_of

    if not path.is_file():
        raise CriticLandscapeError(f"replay buffer not found: {path}")
    buffer = load_from_pkl(path)  # a pickle: runs code (docs/own_agent.md)
    if not hasattr(buffer, "observations") or not hasattr(buffer, "buffer_size"):
        raise CriticLandscapeError(f"{path} is not an SB3 replay buffer")
    saved = _STEPS.search(path.name.replace("_replay_buffer", "").replace(".pkl", ".zip"))
    t_save = int(saved.group(1)) if saved else int(cks[-1]["data"].get("num_timesteps", 0))
    env = _SpacesEnv(buffer.observation_space, buffer.action_space)
    data = cks[0]["data"]
    kwargs = policy_kwargs_of({"algorithm": algorithm, "actor_layout": json.dumps(run.actor_layout),
                               "critic_spec": json.dumps(run.critic_spec), "n_critics": len(run.heads)})  # fmt: skip
    if algorithm == "ddpg":
        kwargs.pop("n_critics")
    extra = {} if algorithm == "sac" else {k: data[k] for k in ("target_policy_noise", "target_noise_clip") if k in data}  # fmt: skip
    cls = {"sac": SAC, "td3": TD3, "ddpg": DDPG}[algorithm]
    model = cls("MlpPolicy", env, policy_kwargs=kwargs, buffer_size=1, device="cpu", gamma=float(data.get("gamma", 0.99)), **extra)  # fmt: skip

    def sample(ep: int):
        ck = cks[ep - 1]
        t_c = int(ck["data"].get("num_timesteps", 0))
        stored = min(t_c // buffer.n_envs, buffer.buffer_size)
        if t_save - t_c > (buffer.buffer_size - stored) * buffer.n_envs or stored > (buffer.buffer_size if buffer.full else buffer.pos):  # fmt: skip
            return f"the replay buffer {path.name} (saved at step {t_save}) no longer holds the transitions of checkpoint {ep} (step {t_c})"  # fmt: skip
        model.policy.load_state_dict(ck["policy"])
        if algorithm == "sac":
            model.log_ent_coef = None
            model.ent_coef_tensor = torch.tensor(run.episode_rows()[ep]["ent_coef"])
        batch = replay_batch(buffer, stored, n, seed + ep, None)
        batch["target"] = critic_targets(model, batch, seed + ep)
        return batch

    return sample
