"""An off-policy run file from stable-baselines3 checkpoints (``critic-landscape from-sb3``):
the zips of a ``CheckpointCallback`` (or of ``model.save``), one checkpoint per episode row in
the order of their timesteps, and optionally saved replay buffers for the batches.

Weights are read without unpickling anything: an SB3 zip's ``policy.pth`` and
``pytorch_variables.pth`` are torch state dicts, loaded with ``torch.load(weights_only=True)``,
and its ``data`` member is JSON, of which only the plain entries are read (gamma, timesteps,
policy_kwargs, the target noise). A replay buffer file is a pickle: unpickling it runs
whatever code it names, so give ``--replay-buffer`` only files from a source you trust
(docs/own_agent.md).

A checkpoint at step t gets a batch of the transitions of steps 1..t, the ones stored before
its next gradient step (as ``CriticRecorder`` samples an episode ending at step t), from the
first buffer, in the order of their save steps, that still holds them all: a buffer saved
later (by a later checkpoint, or by ``model.save_replay_buffer`` after ``learn()``) that has
not overwritten them. A buffer ``CheckpointCallback(save_replay_buffer=True)`` saves at step t
lacks step t's own transition (SB3 calls the callbacks of a step before it stores that step's
transition), so a checkpoint that only its own buffer covers, as the last one, gets the
transitions of steps 1..t-1.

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

_BUFFER_STEPS = re.compile(r"_(\d+)_steps\.pkl$")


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
    replay_buffer: str | Path | Sequence[str | Path] | None = None,
    snapshot_episodes: Sequence[int] = (),
    replay_batch: int = 4096,
    seed: int = 0,
):
    """The off-policy run Dataset of SB3 checkpoints (see the module docstring), with the
    batches of the final, middle and ``snapshot_episodes`` checkpoints from the replay buffer
    pickles ``replay_buffer`` (a file, a folder of them or a list; see _batches), each batch's
    buffer and steps in the attribute ``replay_batch_sources`` (JSON {episode: "file: steps a..b"})."""
    import stable_baselines3

    check_positive_int(replay_batch, "replay_batch")
    buffers = [] if replay_buffer is None else replay_buffer_paths(replay_buffer)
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
    final, mid, _ = run.final_and_mid()
    wanted = sorted({*(e for e in run.snapshot_episodes if e <= len(cks)), final, mid})
    batches, why = _batches(cks, run, buffers, algorithm, wanted) if buffers else ({}, {})
    for ep in wanted if buffers else ():
        run.add_batch(ep, batches[ep][0] if ep in batches else why[ep])
    nothing = "no replay buffer was given (from-sb3 --replay-buffer)"
    final, mid, diverged = run.make_batches(lambda ep: why.get(ep, nothing))
    sources = {str(ep): src for ep, (_, src) in batches.items()}
    ds = run.dataset(final, mid, diverged)
    ds.attrs.update({
        "env_id": "unknown",
        "stable_baselines3_version": stable_baselines3.__version__,
        "total_timesteps": int(cks[-1]["data"].get("num_timesteps", 0)),
        "made_by": "critic-landscape from-sb3",
        "replay_batch_sources": json.dumps(sources),
    })  # fmt: skip
    return ds


def replay_buffer_paths(sources: str | Path | Sequence[str | Path]) -> list[Path]:
    """The replay buffer pickles named by ``sources`` (.pkl files, or folders whose ``*.pkl``
    are taken), in the order of the steps in their names (CheckpointCallback's
    ``<prefix>_replay_buffer_<steps>_steps.pkl``; names without steps last)."""
    paths: list[Path] = []
    for src in map(Path, [sources] if isinstance(sources, (str, Path)) else sources):
        if src.is_dir():
            paths += sorted(src.glob("*.pkl"))
        elif src.is_file():
            paths.append(src)
        else:
            raise CriticLandscapeError(f"replay buffer not found: {src}")
    if not paths:
        raise CriticLandscapeError(f"no replay buffer pickles in {sources}")
    return sorted(dict.fromkeys(paths), key=lambda p: (_saved_at(p) is None, _saved_at(p) or 0, p.name))  # fmt: skip


def _saved_at(path: Path) -> int | None:
    found = _BUFFER_STEPS.search(path.name)
    return int(found.group(1)) if found else None


def written_rows(buffer, path: Path, last_step: int) -> int:
    """Rows (one transition per environment each) SB3 wrote into ``buffer`` since training
    began: its write position, or for a full (wrapped) buffer the count its save step gives.

    A buffer saved by ``CheckpointCallback`` at step t holds the transitions of steps 1..t-1
    only: SB3 calls the callbacks of a step before it stores that step's transition
    (OffPolicyAlgorithm.collect_rollouts). One saved after ``learn()`` holds 1..t. The save
    step t is the one in the file name, else ``last_step`` (the last checkpoint's).
    """
    if not buffer.full:
        return int(buffer.pos)
    saved = _saved_at(path)
    for short in (1, 0) if saved is not None else (0, 1):
        rows = (last_step if saved is None else saved) // buffer.n_envs - short
        if rows % buffer.buffer_size == buffer.pos:
            return rows
    raise CriticLandscapeError(
        f"{path}: a full replay buffer whose write position {buffer.pos} fits no save step "
        f"{saved or last_step}; name it as CheckpointCallback does (<prefix>_replay_buffer_<steps>_steps.pkl)"
    )  # fmt: skip


def _holds(rows: int, size: int, want: int) -> bool:
    """Whether a buffer of ``size`` slots after ``rows`` writes still holds the first ``want``
    rows' slots as they were after the ``want``-th write (what replay_batch samples)."""
    return 0 < want <= rows and (rows <= size or rows == want)


def _batches(cks, run, paths: list[Path], algorithm: str, episodes: list[int]):
    """({ep: (batch, source)}, {ep: why none}) for checkpoints ``episodes`` from the replay
    buffer pickles ``paths``, loaded one at a time in the order of their save steps.

    Checkpoint ep at step t gets the transitions of steps 1..t (the slots stored before its
    next gradient step, as CriticRecorder samples an episode ending at step t) from the first
    buffer that still holds them all; if none does, the transitions of steps 1..t-1 from the
    buffer saved by the same CheckpointCallback call (see written_rows). Seeds: seed + ep.
    """
    import torch
    from stable_baselines3.common.save_util import load_from_pkl

    from critic_landscape.sb3.heads import critic_targets, replay_batch

    steps = {ep: int(cks[ep - 1]["data"].get("num_timesteps", 0)) for ep in episodes}
    last_step = int(cks[-1]["data"].get("num_timesteps", 0))
    found: dict[int, tuple[dict, str]] = {}
    short: dict[int, tuple[dict, str]] = {}  # batches of steps 1..t-1, if nothing better
    held: list[str] = []
    model = None
    for path in paths:
        pending = [ep for ep in episodes if ep not in found]
        saved = _saved_at(path)
        if not pending or (saved is not None and saved < min(steps[ep] for ep in pending)):
            held.append(f"{path.name} was saved at step {saved}")
            continue  # saved before every pending checkpoint: it holds none of them
        buffer = load_from_pkl(path)  # a pickle: runs code (docs/own_agent.md)
        if not hasattr(buffer, "observations") or not hasattr(buffer, "buffer_size"):
            raise CriticLandscapeError(f"{path} is not an SB3 replay buffer")
        n_obs, n_act = int(np.prod(buffer.obs_shape)), int(buffer.action_dim)
        if (n_obs, n_act) != (run.obs_dim, run.action_dim):
            raise CriticLandscapeError(f"{path} holds {n_obs} observations and {n_act} actions per transition, the checkpoints' networks {run.obs_dim} and {run.action_dim}")  # fmt: skip
        n_envs, size = buffer.n_envs, buffer.buffer_size
        rows = written_rows(buffer, path, last_step)
        lo = max(rows - size, 0)
        held.append(f"{path.name} holds steps {lo * n_envs + 1}..{rows * n_envs}")
        if model is None:
            model = _target_model(cks[0]["data"], run, algorithm, buffer)
        for ep in pending:
            want = steps[ep] // n_envs
            for count, into in ((want, found), (want - 1, short)):
                if _holds(rows, size, count) and ep not in into:
                    model.policy.load_state_dict(cks[ep - 1]["policy"])
                    if algorithm == "sac":
                        model.log_ent_coef = None
                        model.ent_coef_tensor = torch.tensor(run.episode_rows()[ep]["ent_coef"])
                    batch = replay_batch(buffer, min(count, size), run.replay_batch, run.seed + ep)  # fmt: skip
                    batch["target"] = critic_targets(model, batch, run.seed + ep)
                    first = (count - min(count, size)) * n_envs + 1
                    into[ep] = (batch, f"{path.name}: steps {first}..{count * n_envs}")
                    break
        del buffer
    batches = {ep: found.get(ep) or short[ep] for ep in episodes if ep in found or ep in short}
    why = {ep: f"no replay buffer given holds the transitions of checkpoint {ep} (steps 1..{steps[ep]}): {'; '.join(held)}" for ep in episodes}  # fmt: skip
    return batches, why


def _target_model(data: dict[str, Any], run, algorithm: str, buffer):
    """An SB3 model of the checkpoints' layout on the buffer's spaces, for critic_targets."""
    from stable_baselines3 import DDPG, SAC, TD3

    from critic_landscape.sb3.rollout import policy_kwargs_of

    kwargs = policy_kwargs_of({"algorithm": algorithm, "actor_layout": json.dumps(run.actor_layout),
                               "critic_spec": json.dumps(run.critic_spec), "n_critics": len(run.heads)})  # fmt: skip
    if algorithm == "ddpg":
        kwargs.pop("n_critics")
    extra = {} if algorithm == "sac" else {k: data[k] for k in ("target_policy_noise", "target_noise_clip") if k in data}  # fmt: skip
    cls = {"sac": SAC, "td3": TD3, "ddpg": DDPG}[algorithm]
    env = _SpacesEnv(buffer.observation_space, buffer.action_space)
    return cls("MlpPolicy", env, policy_kwargs=kwargs, buffer_size=1, device="cpu", gamma=float(data.get("gamma", 0.99)), **extra)  # fmt: skip
