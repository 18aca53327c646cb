"""The off-policy run file (kind ``offpolicy_run``, docs/offpolicy.md) built episode by episode:
what every off-policy recorder shares (the stable-baselines3 callback ``sb3.CriticRecorder``,
the recorder of any training loop ``critic_landscape.loop_recorder``, and ``from-sb3``'s checkpoints).

:class:`OffPolicyRun` keeps one row per kept episode end (every ``record_every``-th episode,
the snapshot episodes, and always the latest one, which may turn out to be the final one) and
the fixed replay batches of the snapshot episodes, and writes the file atomically and
zlib-compressed. It imports neither torch nor stable-baselines3: the recorders give it numpy
arrays.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.settings.checks import whole_number

# The per-episode series: the file's variable, the episode row's key, its dtype (declared in
# files.variables; episode_return's long name says where the returns came from, RETURN_SOURCES).
EPISODE_SERIES = (
    ("episode_return", "return", np.float64),
    ("episode_length", "length", np.int64),
    ("episode_failed", "failed", np.int8),
    ("episode_timesteps", "timesteps", np.int64),
    ("entropy_coefficient", "ent_coef", np.float64),
)

# Where an episode's return came from, and what the file calls it.
RETURN_SOURCES = {
    "monitor": "undiscounted episode return from the Monitor wrapper (info['episode']['r'])",
    "environment": "undiscounted sum of the environment's rewards over the episode (summed by the recorder; VecNormalize's original rewards)",
    "loop": "episode return as the training loop reported it",
    "unknown": "episode return (not recorded)",
}

TARGET_RULES = {
    "sac": "y = r + gamma (1 - done) (min_j Q_targ,j(s', a') - alpha log pi(a'|s')), a' ~ pi(.|s') drawn once",
    "td3": "y = r + gamma (1 - done) min_j Q_targ,j(s', a'), a' = clip(pi_targ(s') + clip(eps, -c, c), -1, 1) drawn once",
    "ddpg": "y = r + gamma (1 - done) Q_targ(s', pi_targ(s'))",
}

# zlib level of the run file's arrays: level 1 compresses float32 weights almost as well as
# level 4 (docs/offpolicy.md has the sizes) at a fraction of the time, which matters when a
# recorder rewrites the file every save_freq steps during training.
RUN_COMPLEVEL = 1

Batch = dict[str, np.ndarray]


def check_positive_int(value: Any, name: str) -> int:
    """``value`` as an int >= 1, or an error naming ``name``."""
    return whole_number(value, name, 1)


def check_snapshot_episodes(episodes: Sequence[int]) -> list[int]:
    """Snapshot episodes as a sorted list of ints >= 1, or an error naming the bad ones."""
    bad = [e for e in episodes if isinstance(e, bool) or int(e) != e or e < 1]
    if bad:
        raise CriticLandscapeError(f"snapshot episodes must be integers >= 1, got {bad}")
    return sorted({int(e) for e in episodes})


class OffPolicyRun:
    """An off-policy run being recorded: episode rows, replay batches, and the file they make.

    algorithm: ``sac``, ``td3``, ``ddpg`` (or any name: a loop's own rule goes in
    ``target_rule``). critic_spec: the StackSpec of one Q head (a dict, ``StackSpec.to_dict``).
    heads: Q head names. gamma: discount. actor_layout: [[name, shape], ..] of the actor's
    parameters. initial: ``critic`` (H, P) and ``actor`` (A,) weights before training.
    obs_dim, action_dim: the batch's widths (for a file without any batch). record_every: keep
    every k-th episode end (and the snapshots and the last one). attrs: extra file attributes.
    """

    def __init__(
        self,
        algorithm: str,
        critic_spec: dict[str, Any],
        heads: Sequence[str],
        gamma: float,
        actor_layout: list,
        initial: dict[str, np.ndarray] | None,
        obs_dim: int,
        action_dim: int,
        snapshot_episodes: Sequence[int] = (),
        record_every: int = 1,
        replay_batch: int = 4096,
        seed: int = 0,
        target_rule: str | None = None,
        return_source: str = "unknown",
        attrs: dict[str, Any] | None = None,
    ) -> None:
        self.algorithm = str(algorithm)
        self.critic_spec = dict(critic_spec)
        self.heads = [str(h) for h in heads]
        self.gamma = float(gamma)
        self.actor_layout = actor_layout
        self.initial = initial
        self.obs_dim, self.action_dim = int(obs_dim), int(action_dim)
        self.snapshot_episodes = check_snapshot_episodes(snapshot_episodes)
        self.record_every = check_positive_int(record_every, "record_every")
        self.replay_batch = check_positive_int(replay_batch, "replay_batch")
        self.seed = int(seed)
        self.target_rule = target_rule or TARGET_RULES.get(self.algorithm, "")
        self.return_sources: set[str] = set() if return_source == "unknown" else {return_source}
        self.attrs = dict(attrs or {})
        self.rows: dict[int, dict[str, Any]] = {}  # kept episode -> row
        self.latest: tuple[int, dict[str, Any]] | None = None
        # every batch sampled (a cache: the same episode always gives the same batch)
        self.batches: dict[int, Batch] = {}
        self.missing: dict[int, str] = {}  # episode -> why its batch could not be made
        self.n_episodes = 0

    # --- episodes ---------------------------------------------------------------------------
    def keeps(self, episode: int) -> bool:
        """Whether episode ``episode``'s end gets a row for good (not only as the latest)."""
        return episode % self.record_every == 0 or episode in self.snapshot_episodes

    def add_episode(self, row: dict[str, Any]) -> int:
        """Add the next episode's row (critic, target (H, P), actor, return, length, failed,
        timesteps, ent_coef, optional target_actor and source); return its number (1-based)."""
        self.n_episodes += 1
        ep = self.n_episodes
        if "source" in row:
            self.return_sources.add(str(row.pop("source")))
        if self.keeps(ep):
            self.rows[ep] = row
        self.latest = (ep, row)
        return ep

    def episode_rows(self) -> dict[int, dict[str, Any]]:
        """Every row the file holds: the kept episodes and the latest one."""
        rows = dict(self.rows)
        if self.latest is not None:
            rows.setdefault(*self.latest)
        return dict(sorted(rows.items()))

    def final_and_mid(self) -> tuple[int, int, bool]:
        """(final, mid, diverged): the last episode with finite weights, the kept episode
        nearest below half of it (the first kept one if none), and whether any later one had
        non-finite weights."""
        rows = self.episode_rows()
        if not rows:
            raise CriticLandscapeError(
                "training ended before the first episode did; nothing to record"
            )
        finite = [e for e, r in rows.items() if all(np.all(np.isfinite(r[k])) for k in ("critic", "target", "actor"))]  # fmt: skip
        if not finite:
            raise CriticLandscapeError("no episode ended with finite weights")
        final = finite[-1]
        below = [e for e in finite if e <= max(1, final // 2)]
        mid = below[-1] if below else finite[0]
        return final, mid, final < max(rows)

    def make_batches(self, sample: Callable[[int], Batch | str]) -> tuple[int, int, bool]:
        """Sample the final and middle episodes' batches if missing: ``sample(ep)`` returns the
        batch (obs, action, reward, next_obs, done, target) or why it cannot be made (a
        ``warnings.warn`` then says so). Returns :meth:`final_and_mid`."""
        final, mid, diverged = self.final_and_mid()
        for ep in sorted({final, mid}):
            if ep not in self.batches:
                self.add_batch(ep, sample(ep))
        return final, mid, diverged

    def add_batch(self, ep: int, batch: Batch | str) -> None:
        """Keep episode ``ep``'s batch, or record and warn why it has none (a string)."""
        if isinstance(batch, str):
            if self.missing.get(ep) != batch:
                warnings.warn(f"episode {ep} gets no replay batch: {batch}", stacklevel=3)
            self.missing[ep] = batch
            return
        self.missing.pop(ep, None)
        self.batches[ep] = {k: np.asarray(v) for k, v in batch.items()}

    # --- the file ---------------------------------------------------------------------------
    def dataset(self, final: int, mid: int, diverged: bool):
        """The run as an xarray Dataset (the ``offpolicy_run`` schema)."""
        import xarray as xr

        from critic_landscape.files.variables import declared

        rows = self.episode_rows()
        episodes = np.array(list(rows), dtype=np.int64)
        per = lambda key, dt=None: np.array([r[key] for r in rows.values()], dtype=dt)  # noqa: E731
        wanted = {*self.snapshot_episodes, final, mid}
        # batches sampled for an earlier flush's final or middle episode stay cached, unused
        eps = sorted(e for e in self.batches if e in wanted)
        missing = sorted(e for e in self.missing if e in wanted)
        parts = [self.batches[e] for e in eps]

        def cat(key: str, width: int | None = None) -> np.ndarray:
            if parts:
                return np.concatenate([np.asarray(p[key]) for p in parts])
            return np.zeros((0, width) if width else (0,))

        obs, act = cat("obs", self.obs_dim), cat("action", self.action_dim)
        head_in = np.concatenate(
            [obs.astype(np.float64).reshape(len(obs), self.obs_dim), act.astype(np.float64).reshape(len(act), self.action_dim)],
            axis=1,
        )  # fmt: skip
        data = {
            "critic_weights": declared("offpolicy_run", "critic_weights", per("critic", np.float32)),
            "target_critic_weights": declared("offpolicy_run", "target_critic_weights", per("target", np.float32)),
            "actor_weights": declared("offpolicy_run", "actor_weights", per("actor", np.float32)),
            "has_replay_batch": declared("offpolicy_run", "has_replay_batch", np.isin(episodes, eps).astype(np.int8)),
            "replay_episode": declared("offpolicy_run", "replay_episode", np.concatenate([np.full(len(p["reward"]), e) for e, p in zip(eps, parts, strict=True)]) if parts else np.zeros(0, np.int64)),
            "replay_obs": declared("offpolicy_run", "replay_obs", obs.astype(np.float32)),
            "replay_action": declared("offpolicy_run", "replay_action", act.astype(np.float32)),
            "replay_reward": declared("offpolicy_run", "replay_reward", cat("reward").astype(np.float32)),
            "replay_next_obs": declared("offpolicy_run", "replay_next_obs", cat("next_obs", self.obs_dim).astype(np.float32)),
            "replay_done": declared("offpolicy_run", "replay_done", cat("done").astype(np.float32)),
            "replay_critic_input": declared("offpolicy_run", "replay_critic_input", head_in),
            "replay_target": declared("offpolicy_run", "replay_target", cat("target").astype(np.float64)),
        }  # fmt: skip
        if self.initial is not None:  # checkpoints (from-sb3) have no weights before training
            data["critic_weights_initial"] = declared("offpolicy_run", "critic_weights_initial", np.asarray(self.initial["critic"], np.float32))  # fmt: skip
            data["actor_weights_initial"] = declared("offpolicy_run", "actor_weights_initial", np.asarray(self.initial["actor"], np.float32))  # fmt: skip
        source = self.return_source()
        for name, key, dtype in EPISODE_SERIES:
            worded = {"long_name": RETURN_SOURCES[source]} if name == "episode_return" else {}
            data[name] = declared("offpolicy_run", name, per(key, dtype), **worded)
        if all("target_actor" in r for r in rows.values()):
            data["target_actor_weights"] = declared("offpolicy_run", "target_actor_weights", per("target_actor", np.float32))  # fmt: skip
        ds = xr.Dataset(
            data,
            coords={
                "episode": declared("offpolicy_run", "episode", episodes),
                "critic": ("critic", np.array(self.heads)),
            },
        )
        ds.attrs.update(
            {
                "algorithm": self.algorithm,
                "critic_spec": json.dumps(self.critic_spec),
                "n_critics": len(self.heads),
                "actor_layout": json.dumps(self.actor_layout),
                "gamma": self.gamma,
                "final_episode": int(final),
                "mid_episode": int(mid),
                "recorded_episodes": json.dumps(eps),
                "snapshot_episodes_without_batch": json.dumps(missing),
                "episodes_ended": int(self.n_episodes),
                "record_every": self.record_every,
                "replay_batch": self.replay_batch,
                "replay_seed": self.seed,
                "episode_return_source": source,
                "target_rule": self.target_rule,
                "diverged": int(diverged),
                **self.attrs,
            }
        )
        return ds

    def return_source(self) -> str:
        """monitor, environment, loop, unknown, or mixed (episodes from several)."""
        if not self.return_sources:
            return "unknown"
        return self.return_sources.copy().pop() if len(self.return_sources) == 1 else "mixed"


RETURN_SOURCES["mixed"] = "episode return: from the Monitor wrapper where it gave one, else summed by the recorder"  # fmt: skip


def write_offpolicy_run(ds, path: str | Path, compress: bool = True) -> Path:
    """Write an off-policy run Dataset atomically (``critic_landscape_kind = "offpolicy_run"``),
    every array zlib-compressed (shuffled, level RUN_COMPLEVEL) unless ``compress`` is False:
    the recorders' periodic rewrites during training skip it, because trained float32 weights
    barely compress (1.16x) at about 0.03 s of CPU per MB, and the final file has it."""
    from critic_landscape.files.io import write_netcdf

    ds = ds.copy()
    for name in ds.data_vars:
        if compress and ds[name].ndim and ds[name].dtype.kind in "fiu":
            ds[name].encoding.update(zlib=True, complevel=RUN_COMPLEVEL, shuffle=True)
    title = f"{str(ds.attrs.get('algorithm', 'off-policy')).upper()} critic trajectory recorded by critic-landscape"
    return write_netcdf(ds, path, kind="offpolicy_run", title=title)
