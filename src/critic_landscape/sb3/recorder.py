"""``CriticRecorder``: a stable-baselines3 callback that records an off-policy agent's critic
trajectory and fixed replay batches into an off-policy run file (docs/offpolicy.md).

    model = SAC("MlpPolicy", env)
    model.learn(50_000, callback=CriticRecorder("run.nc"))
    # critic-landscape landscape --run run.nc --projection pca --episode final --out pca.nc

At every episode end (when the episode's last transition enters the replay buffer, before the
gradient steps that follow it) it keeps the actor, every Q head and every target head as flat
float32 vectors. For the snapshot episodes (the final one, the middle one, and any listed) it
samples a fixed replay batch with a seed from the transitions stored by that episode's end and
precomputes its critic targets with that episode's target critics and actor (heads.critic_targets).
The final and middle batches are made when training ends, from the weights kept for those
episodes, so nothing about them has to be known in advance; listed episodes are sampled as they
end. The callback never touches the global numpy or torch random streams: training with it draws
the same numbers as without it (tested).
"""

from __future__ import annotations

import copy
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium.spaces import Box
from stable_baselines3.common.callbacks import BaseCallback

from critic_landscape import CriticLandscapeError
from critic_landscape.agents.networks import load_vector
from critic_landscape.sb3.heads import (
    HEAD_NAMES,
    algorithm_of,
    critic_targets,
    entropy_coefficient,
    flat,
    head_input,
    head_spec,
    head_weights,
    replay_batch,
    replay_count,
)

DEFAULT_REPLAY_BATCH = 4096


class CriticRecorder(BaseCallback):
    """Record an SB3 SAC / TD3 / DDPG agent's critics per episode and its snapshot replay batches.

    out: the off-policy run file written when training ends (None: keep it in memory, see
    :meth:`dataset`). snapshot_episodes: extra episodes (1-based) whose replay batch to sample
    at their end, besides the final and middle ones. replay_batch: samples per batch. seed: the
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
    ) -> None:
        super().__init__(verbose)
        if isinstance(replay_batch, bool) or int(replay_batch) != replay_batch or replay_batch < 1:
            raise CriticLandscapeError(
                f"replay_batch must be a positive integer, got {replay_batch!r}"
            )
        bad = [e for e in snapshot_episodes if isinstance(e, bool) or int(e) != e or e < 1]
        if bad:
            raise CriticLandscapeError(f"snapshot episodes must be integers >= 1, got {bad}")
        self.out = None if out is None else Path(out)
        self.snapshot_episodes = sorted({int(e) for e in snapshot_episodes})
        self.batch_size = int(replay_batch)
        self.seed = int(seed)
        self.extra_attrs = dict(attrs or {})
        self._data: Any = None

    # --- SB3 callback hooks ----------------------------------------------------------------
    def _on_training_start(self) -> None:
        model = self.model
        self.algorithm = algorithm_of(model)
        if not isinstance(model.observation_space, Box):
            raise CriticLandscapeError(
                f"CriticRecorder records agents with a Box observation space, not "
                f"{type(model.observation_space).__name__} (a Q head's input is [s, a] with s flat)"
            )
        self.spec = head_spec(model)
        self.has_target_actor = hasattr(model, "actor_target")
        self.rows: list[dict[str, Any]] = []
        self.batches: dict[int, dict[str, np.ndarray]] = {}
        self.pending: list[tuple[float, int, bool]] = []
        self.returns = np.zeros(model.get_env().num_envs)
        self.lengths = np.zeros(model.get_env().num_envs, dtype=np.int64)
        self.initial = {
            "critic": head_weights(model.critic),
            "actor": flat(model.actor),
        }

    def _on_step(self) -> bool:
        rewards = np.asarray(self.locals["rewards"], dtype=np.float64).reshape(-1)
        dones = np.asarray(self.locals["dones"]).reshape(-1)
        infos = self.locals.get("infos", [{}] * dones.size)
        self.returns += rewards
        self.lengths += 1
        for i in np.flatnonzero(dones):
            truncated = bool(infos[i].get("TimeLimit.truncated", False))
            self.pending.append((float(self.returns[i]), int(self.lengths[i]), not truncated))
            self.returns[i] = 0.0
            self.lengths[i] = 0
        return True

    def _on_rollout_end(self) -> None:
        # The episode's last transition is in the buffer now; its gradient steps come next.
        for ret, length, failed in self.pending:
            self._keep_episode(ret, length, failed)
        self.pending = []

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
        if self._data is not None:
            return
        if not self.rows:
            raise CriticLandscapeError(
                "CriticRecorder: training ended before the first episode did; nothing to record"
            )
        finite = [
            i + 1
            for i, row in enumerate(self.rows)
            if all(np.all(np.isfinite(row[k])) for k in ("critic", "target", "actor"))
        ]
        if not finite:
            raise CriticLandscapeError("CriticRecorder: no episode ended with finite weights")
        final = finite[-1]
        mid = max(1, final // 2)
        for ep in sorted({final, mid} - set(self.batches)):
            self._sample_from_kept(ep)
        self._data = self._build(final, mid)
        self._data.attrs["diverged"] = int(diverged or len(finite) < len(self.rows))
        if self.out is not None:
            write_offpolicy_run(self._data, self.out)

    # --- recording -------------------------------------------------------------------------
    def _keep_episode(self, ret: float, length: int, failed: bool) -> None:
        model = self.model
        row = {
            "critic": head_weights(model.critic),
            "target": head_weights(model.critic_target),
            "actor": flat(model.actor),
            "ent_coef": entropy_coefficient(model),
            "return": ret,
            "length": length,
            "failed": failed,
            "timesteps": int(model.num_timesteps),
            "stored": replay_count(model.replay_buffer),
            "full": bool(model.replay_buffer.full),
        }
        if self.has_target_actor:
            row["target_actor"] = flat(model.actor_target)
        self.rows.append(row)
        ep = len(self.rows)
        if ep in self.snapshot_episodes:
            self.batches[ep] = self._sample(ep, model, row["stored"])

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

    def _sample_from_kept(self, ep: int) -> None:
        """Episode ``ep``'s batch at training end, from the weights kept at its end."""
        model, row = self.model, self.rows[ep - 1]
        since = model.num_timesteps - row["timesteps"]
        buffer = model.replay_buffer
        if row["full"] or since > (buffer.buffer_size - row["stored"]) * buffer.n_envs:
            if self.verbose:
                print(
                    f"CriticRecorder: the replay buffer overwrote episode {ep}'s transitions; "
                    "list it in snapshot_episodes to sample it when it ends"
                )
            return
        snapshot = copy.copy(model)
        snapshot.actor = _loaded(model.actor, row["actor"])
        snapshot.critic_target = _loaded(model.critic_target, row["target"].reshape(-1))
        if self.has_target_actor:
            snapshot.actor_target = _loaded(model.actor_target, row["target_actor"])
        if self.algorithm == "sac":
            snapshot.log_ent_coef = None
            snapshot.ent_coef_tensor = torch.tensor(row["ent_coef"])
        self.batches[ep] = self._sample(ep, snapshot, row["stored"])

    def dataset(self):
        """The recorded run as an xarray Dataset (after training)."""
        if self._data is None:
            raise CriticLandscapeError("CriticRecorder: nothing recorded yet (train first)")
        return self._data

    def _build(self, final: int, mid: int):
        import stable_baselines3
        import xarray as xr

        from critic_landscape.contracts import cf_attrs

        rows, model = self.rows, self.model
        heads = [
            HEAD_NAMES[i] if i < len(HEAD_NAMES) else f"q{i + 1}"
            for i in range(len(model.critic.q_networks))
        ]
        episodes = np.arange(1, len(rows) + 1)
        eps = sorted(self.batches)
        parts = [self.batches[e] for e in eps]
        n_obs = parts[0]["obs"].shape[1]
        n_act = parts[0]["action"].shape[1]
        cat = lambda key: np.concatenate([p[key] for p in parts])  # noqa: E731
        head_in = head_input(cat("obs"), cat("action"))
        per_episode = lambda key, dt=None: np.array([r[key] for r in rows], dtype=dt)  # noqa: E731
        data = {
            "critic_weights": (
                ("episode", "critic", "critic_param"),
                per_episode("critic", np.float32),
                cf_attrs("1", "Q head flat weights at the end of each episode"),
            ),
            "target_critic_weights": (
                ("episode", "critic", "critic_param"),
                per_episode("target", np.float32),
                cf_attrs("1", "target Q head flat weights at the end of each episode"),
            ),
            "actor_weights": (
                ("episode", "actor_param"),
                per_episode("actor", np.float32),
                cf_attrs("1", "actor flat weights at the end of each episode"),
            ),
            "critic_weights_initial": (
                ("critic", "critic_param"),
                self.initial["critic"],
                cf_attrs("1", "Q head flat weights before training"),
            ),
            "actor_weights_initial": (
                ("actor_param",),
                self.initial["actor"],
                cf_attrs("1", "actor flat weights before training"),
            ),
            "replay_episode": (
                ("sample",),
                np.concatenate(
                    [np.full(len(p["reward"]), e) for e, p in zip(eps, parts, strict=True)]
                ),
                cf_attrs("1", "episode whose end the replay sample was drawn at"),
            ),
            "replay_obs": (("sample", "obs_dim"), cat("obs"), cf_attrs("1", "observation s")),
            "replay_action": (
                ("sample", "action_dim"),
                cat("action"),
                cf_attrs("1", "action a as the replay buffer stores it (scaled to [-1, 1])"),
            ),
            "replay_reward": (("sample",), cat("reward"), cf_attrs("1", "reward r")),
            "replay_next_obs": (
                ("sample", "obs_dim"),
                cat("next_obs"),
                cf_attrs("1", "next observation s'"),
            ),
            "replay_done": (
                ("sample",),
                cat("done"),
                cf_attrs("1", "1 at a terminal transition (time-limit truncations are 0)"),
            ),
            "replay_critic_input": (
                ("sample", "critic_input"),
                head_in,
                cf_attrs("1", "Q head input [s, a]"),
            ),
            "replay_target": (
                ("sample",),
                np.concatenate([p["target"] for p in parts]),
                cf_attrs("1", "critic target y precomputed at the sampling episode"),
            ),
        }
        for name, key, dtype, units, long_name in EPISODE_SERIES:
            data[name] = (("episode",), per_episode(key, dtype), cf_attrs(units, long_name))
        if self.has_target_actor:
            data["target_actor_weights"] = (
                ("episode", "actor_param"),
                per_episode("target_actor", np.float32),
                cf_attrs("1", "target actor flat weights at the end of each episode"),
            )
        ds = xr.Dataset(
            data,
            coords={
                "episode": ("episode", episodes, cf_attrs("1", "episode (1-based)")),
                "critic": ("critic", np.array(heads)),
            },
        )
        assert n_obs + n_act == self.spec.sizes[0], (n_obs, n_act, self.spec.sizes)
        env = model.get_env()
        env_id = getattr(getattr(env, "envs", [None])[0], "spec", None)
        ds.attrs.update(
            {
                "algorithm": self.algorithm,
                "critic_spec": json.dumps(self.spec.to_dict()),
                "n_critics": len(heads),
                "actor_layout": json.dumps(
                    [[n, list(p.shape)] for n, p in model.actor.named_parameters()]
                ),
                "gamma": float(model.gamma),
                "final_episode": int(final),
                "mid_episode": int(mid),
                "recorded_episodes": json.dumps(eps),
                "replay_batch": self.batch_size,
                "replay_seed": self.seed,
                "env_id": str(env_id.id) if env_id is not None else "unknown",
                "stable_baselines3_version": stable_baselines3.__version__,
                "total_timesteps": int(model.num_timesteps),
                "target_rule": _TARGET_RULES[self.algorithm],
                **self.extra_attrs,
            }
        )
        return ds


# (variable, row key, dtype, units, long_name) of the per-episode series of the run file
EPISODE_SERIES = (
    ("episode_return", "return", np.float64, "1", "undiscounted episode return"),
    ("episode_length", "length", np.int64, "1", "environment steps of the episode"),
    ("episode_failed", "failed", np.int8, "1", "1 if the episode terminated (not truncated by a time limit)"),
    ("episode_timesteps", "timesteps", np.int64, "1", "environment steps since training began, at the episode end"),
    ("entropy_coefficient", "ent_coef", np.float64, "1", "SAC entropy coefficient alpha (NaN: TD3, DDPG)"),
)  # fmt: skip

_TARGET_RULES = {
    "sac": "y = r + gamma (1 - done) (min_j Q_targ,j(s', a') - alpha log pi(a'|s')), a' ~ pi(.|s') drawn once",
    "td3": "y = r + gamma (1 - done) min_j Q_targ,j(s', a'), a' = clip(pi_targ(s') + clip(eps, -c, c), -1, 1) drawn once",
    "ddpg": "y = r + gamma (1 - done) Q_targ(s', pi_targ(s'))",
}


def _loaded(module, vector: np.ndarray):
    """A copy of ``module`` holding the flat weights ``vector``."""
    return load_vector(copy.deepcopy(module), vector)


def write_offpolicy_run(ds, path: str | Path) -> Path:
    """Write an off-policy run Dataset atomically (``critic_landscape_kind = "offpolicy_run"``)."""
    from critic_landscape.io import write_netcdf

    title = f"{ds.attrs.get('algorithm', 'off-policy').upper()} critic trajectory recorded by CriticRecorder"
    return write_netcdf(ds, path, kind="offpolicy_run", title=title)
