"""``CriticRecorder``: a stable-baselines3 callback that records an off-policy agent's critic
trajectory and fixed replay batches into an off-policy run file (docs/offpolicy.md).

    model = SAC("MlpPolicy", env)
    model.learn(50_000, callback=CriticRecorder("run.nc", save_freq=10_000))
    # critic-landscape landscape --run run.nc --projection pca --episode final --out pca.nc

At every episode end (when the episode's last transition enters the replay buffer, before the
gradient steps that follow it) it keeps the actor, every Q head and every target head as flat
float32 vectors (every ``record_every``-th episode, the snapshot episodes and the latest one).
For the snapshot episodes (the final one, the middle one, and any listed) it samples a fixed
replay batch with a seed from the transitions stored by that episode's end and precomputes its
critic targets with that episode's target critics and actor (heads.critic_targets). The final
and middle batches are made when the file is written (every ``save_freq`` steps and when
training ends), from the weights kept for those episodes, so nothing about them has to be known
in advance; listed episodes are sampled as they end. Episodes accumulate over ``learn()`` calls
that do not reset the timesteps. The callback never touches the global numpy or torch random
streams: training with it draws the same numbers as without it (tested).
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium.spaces import Box
from stable_baselines3.common.callbacks import BaseCallback

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import load_vector
from critic_landscape.files.offpolicy_run import (
    OffPolicyRun,
    check_positive_int,
    check_snapshot_episodes,
    write_offpolicy_run,
)
from critic_landscape.sb3.heads import (
    HEAD_NAMES,
    algorithm_of,
    critic_targets,
    entropy_coefficient,
    flat,
    head_spec,
    head_weights,
    replay_batch,
    replay_count,
)

DEFAULT_REPLAY_BATCH = 4096

__all__ = ["CriticRecorder", "DEFAULT_REPLAY_BATCH", "write_offpolicy_run"]


class CriticRecorder(BaseCallback):
    """Record an SB3 SAC / TD3 / DDPG agent's critics per episode and its snapshot replay batches.

    out: the off-policy run file (None: keep it in memory, see :meth:`dataset`), written when
    training ends and, with ``save_freq`` = N, rewritten atomically every N environment steps
    (a killed run leaves a readable file with every episode up to the last write).
    snapshot_episodes: extra episodes (1-based) whose replay batch to sample at their end,
    besides the final and middle ones. record_every: keep the weights of every k-th episode end
    (and of the snapshot episodes and the last one). replay_batch: samples per batch. seed: the
    batch of episode e is drawn by numpy Generator(seed + e) and its next actions by torch seed
    seed + e. attrs: extra global attributes for the file (e.g. the settings).
    """

    def __init__(
        self,
        out: str | Path | None,
        snapshot_episodes: Sequence[int] = (),
        replay_batch: int = DEFAULT_REPLAY_BATCH,
        seed: int = 0,
        attrs: dict[str, Any] | None = None,
        verbose: int = 0,
        save_freq: int | None = None,
        record_every: int = 1,
    ) -> None:
        super().__init__(verbose)
        check_positive_int(replay_batch, "replay_batch")
        check_positive_int(record_every, "record_every")
        if save_freq is not None:
            check_positive_int(save_freq, "save_freq")
            if out is None:
                raise CriticLandscapeError("save_freq needs an output file (out)")
        self.out = None if out is None else Path(out)
        self.snapshot_episodes = check_snapshot_episodes(snapshot_episodes)
        self.batch_size = int(replay_batch)
        self.seed = int(seed)
        self.save_freq = None if save_freq is None else int(save_freq)
        self.record_every = int(record_every)
        self.extra_attrs = dict(attrs or {})
        self.run: OffPolicyRun | None = None
        self._data: Any = None
        self._seen = 0  # the model's num_timesteps when this recorder last saw it

    # --- SB3 callback hooks ----------------------------------------------------------------
    def _on_training_start(self) -> None:
        model = self.model
        if self.run is not None and 0 < model.num_timesteps and model.num_timesteps >= self._seen:
            return  # learn(..., reset_num_timesteps=False): the same run goes on
        if self.run is not None and self.run.n_episodes:
            warnings.warn(
                "CriticRecorder: learn() reset the timesteps; the episodes recorded so far are "
                "dropped and a new run begins (reset_num_timesteps=False keeps them)",
                stacklevel=2,
            )
        self.algorithm = algorithm_of(model)
        if not isinstance(model.observation_space, Box):
            raise CriticLandscapeError(
                f"CriticRecorder records agents with a Box observation space, not "
                f"{type(model.observation_space).__name__} (a Q head's input is [s, a] with s flat)"
            )
        spec = head_spec(model)
        self.has_target_actor = hasattr(model, "actor_target")
        n_heads = len(model.critic.q_networks)
        self.run = OffPolicyRun(
            algorithm=self.algorithm,
            critic_spec=spec.to_dict(),
            heads=[HEAD_NAMES[i] if i < len(HEAD_NAMES) else f"q{i + 1}" for i in range(n_heads)],
            gamma=float(model.gamma),
            actor_layout=[[n, list(p.shape)] for n, p in model.actor.named_parameters()],
            initial={"critic": head_weights(model.critic), "actor": flat(model.actor)},
            obs_dim=int(np.prod(model.observation_space.shape)),
            action_dim=int(np.prod(model.action_space.shape)),
            snapshot_episodes=self.snapshot_episodes,
            record_every=self.record_every,
            replay_batch=self.batch_size,
            seed=self.seed,
            attrs=self.extra_attrs,
        )
        self.pending: list[tuple[float, int, bool, str]] = []
        self.returns = np.zeros(model.get_env().num_envs)
        self.lengths = np.zeros(model.get_env().num_envs, dtype=np.int64)
        self._written = 0
        self._data = None

    def _on_step(self) -> bool:
        dones = np.asarray(self.locals["dones"]).reshape(-1)
        infos = self.locals.get("infos", [{}] * dones.size)
        vec_normalize = self.model.get_vec_normalize_env()
        # VecNormalize hands the model normalized rewards: sum the environment's own.
        raw = vec_normalize.get_original_reward() if vec_normalize is not None else None
        rewards = np.asarray(self.locals["rewards"] if raw is None else raw, np.float64)
        self.returns += rewards.reshape(-1)
        self.lengths += 1
        for i in np.flatnonzero(dones):
            truncated = bool(infos[i].get("TimeLimit.truncated", False))
            monitor = infos[i].get("episode")
            if isinstance(monitor, dict) and "r" in monitor:
                ret, length, source = float(monitor["r"]), int(monitor["l"]), "monitor"
            else:
                ret, length, source = float(self.returns[i]), int(self.lengths[i]), "environment"
            self.pending.append((ret, length, not truncated, source))
            self.returns[i] = 0.0
            self.lengths[i] = 0
        self._seen = int(self.model.num_timesteps)
        return True

    def _on_rollout_end(self) -> None:
        # The episode's last transition is in the buffer now; its gradient steps come next.
        for ret, length, failed, source in self.pending:
            self._keep_episode(ret, length, failed, source)
        self.pending = []
        due = self.save_freq is not None and self.run.n_episodes
        if due and self.model.num_timesteps - self._written >= self.save_freq:
            self._write(final=False)

    def _on_training_end(self) -> None:
        # Episodes still pending ended at a step a callback aborted (returned False): SB3 stored
        # no transition of that step, so they did not end in the buffer.
        self.pending = []
        self.finish()

    def finish(self, diverged: bool = False) -> None:
        """Make (and write) the run file from what was recorded: called when training ends,
        or by hand when training stopped with an error (a diverged agent whose weights became
        NaN: SB3's distributions refuse them). The final episode is the last one whose weights
        are all finite."""
        if self.run is None or not self.run.n_episodes:
            raise CriticLandscapeError(
                "CriticRecorder: training ended before the first episode did; nothing to record"
            )
        self._write(diverged)

    def _write(self, diverged: bool = False, final: bool = True) -> None:
        """Build the file and write it (periodic rewrites uncompressed, the last compressed)."""
        import stable_baselines3

        try:
            final, mid, div = self.run.make_batches(self._sample_from_kept)
        except CriticLandscapeError as exc:
            raise CriticLandscapeError(f"CriticRecorder: {exc}") from None
        ds = self.run.dataset(final, mid, diverged or div)
        env = self.model.get_env()
        env_id = getattr(getattr(env, "envs", [None])[0], "spec", None)
        ds.attrs.update(
            {
                "env_id": str(env_id.id) if env_id is not None else "unknown",
                "stable_baselines3_version": stable_baselines3.__version__,
                "total_timesteps": int(self.model.num_timesteps),
                # the model's own seed (None: not seeded), unless attrs name one
                "seed": -1 if self.model.seed is None else int(self.model.seed),
                **self.extra_attrs,
            }
        )
        self._data = ds
        self._written = int(self.model.num_timesteps)
        if self.out is not None:
            write_offpolicy_run(ds, self.out, compress=final)

    # --- recording -------------------------------------------------------------------------
    def _keep_episode(self, ret: float, length: int, failed: bool, source: str) -> None:
        model = self.model
        row = {
            "critic": head_weights(model.critic),
            "target": head_weights(model.critic_target),
            "actor": flat(model.actor),
            "ent_coef": entropy_coefficient(model),
            "return": ret,
            "length": length,
            "failed": failed,
            "source": source,
            "timesteps": int(model.num_timesteps),
            "stored": replay_count(model.replay_buffer),
            "full": bool(model.replay_buffer.full),
        }
        if self.has_target_actor:
            row["target_actor"] = flat(model.actor_target)
        ep = self.run.add_episode(row)
        if ep in self.snapshot_episodes:
            self.run.add_batch(ep, self._sample(ep, model, row["stored"]))

    def _sample(self, ep: int, target_model: Any, stored: int) -> dict[str, np.ndarray]:
        """Episode ``ep``'s batch, targets from ``target_model``'s actor and target critics."""
        model = self.model
        batch = replay_batch(
            model.replay_buffer,
            stored,
            self.batch_size,
            self.seed + ep,
            model.get_vec_normalize_env(),
        )
        batch["target"] = critic_targets(target_model, batch, self.seed + ep)
        return batch

    def _sample_from_kept(self, ep: int) -> dict[str, np.ndarray] | str:
        """Episode ``ep``'s batch now, from the weights kept at its end (or why not)."""
        model, row = self.model, self.run.episode_rows()[ep]
        since = model.num_timesteps - row["timesteps"]
        buffer = model.replay_buffer
        # the slots after the episode's last one are overwritten once the steps since exceed them
        if since > (buffer.buffer_size - row["stored"]) * buffer.n_envs:
            return (
                "the replay buffer overwrote its transitions; list it in snapshot_episodes to "
                "sample it when it ends"
            )
        snapshot = copy.copy(model)
        snapshot.actor = _loaded(model.actor, row["actor"])
        snapshot.critic_target = _loaded(model.critic_target, row["target"].reshape(-1))
        if self.has_target_actor:
            snapshot.actor_target = _loaded(model.actor_target, row["target_actor"])
        if self.algorithm == "sac":
            snapshot.log_ent_coef = None
            snapshot.ent_coef_tensor = torch.tensor(row["ent_coef"])
        return self._sample(ep, snapshot, row["stored"])

    def dataset(self):
        """The recorded run as an xarray Dataset (after training)."""
        if self._data is None:
            raise CriticLandscapeError("CriticRecorder: nothing recorded yet (train first)")
        return self._data


def _loaded(module, vector: np.ndarray):
    """A copy of ``module`` holding the flat weights ``vector``."""
    return load_vector(copy.deepcopy(module), vector)
