"""Record a torch actor-critic from any training loop (CleanRL-style scripts, your own code)
into an off-policy run file, the file ``CriticRecorder`` writes for stable-baselines3 agents,
so that every ``critic-landscape`` subcommand for off-policy runs reads it (docs/own_agent.md).

    with record_offpolicy("run.nc", critics=[qf1, qf2], target_critics=[qf1_t, qf2_t],
                          actor=actor, target_actor=actor_t, gamma=0.99, algorithm="td3",
                          sampler=sample, targets=td3_targets) as rec:
        for step in range(total):
            ...                                   # act, store, update
            if done:
                rec.episode_end(episode_return, episode_length, terminated, stored=rb.size())

``sampler(n, rng, stored)`` returns (s, a, r, s', done) arrays of n transitions drawn with the
numpy Generator ``rng`` from the first ``stored`` transitions of your buffer (``stored`` as you
gave it at that episode's end). ``targets(batch, ent_coef)`` returns the critic targets y (N,)
of a batch dict (obs, action, reward, next_obs, done) computed with the modules you passed
(actor, target actor, target critics): for the final and middle episodes, whose batches are made
later, the recorder loads that episode's weights into those modules first and restores them
after. Each Q head must be a stack of Linear layers with one activation, input [s, a]
(checked numerically against the file's StackSpec).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.files.offpolicy_run import (
    OffPolicyRun,
    check_positive_int,
    write_offpolicy_run,
)

Sampler = Callable[[int, np.random.Generator, int | None], tuple]
Targets = Callable[[dict[str, np.ndarray], float], Any]


def flat_weights(module) -> np.ndarray:
    """A torch module's parameters as one float32 vector (parameters() order)."""
    import torch

    with torch.no_grad():
        return torch.nn.utils.parameters_to_vector(module.parameters()).cpu().numpy().copy()


def stack_spec_of(critic, activation: str, obs_dim: int, action_dim: int, call: Callable):
    """The StackSpec of a Q head (its Linear layers in parameters() order), checked: the
    StackSpec's torch module with the head's flat weights gives the head's Q(s, a)."""
    import torch

    from critic_landscape.adhdp.networks import StackSpec, load_vector, torch_module

    linears = [m for m in critic.modules() if isinstance(m, torch.nn.Linear)]
    if not linears or any(m.bias is None for m in linears):
        raise CriticLandscapeError("a Q head must be Linear layers with biases (and one activation)")  # fmt: skip
    sizes = (linears[0].in_features, *(m.out_features for m in linears))
    if sizes[0] != obs_dim + action_dim or sizes[-1] != 1:
        raise CriticLandscapeError(f"a Q head's layers {sizes} do not map [s, a] ({obs_dim} + {action_dim}) to one value")  # fmt: skip
    spec = StackSpec(tuple(int(n) for n in sizes), activation)
    twin = load_vector(torch_module(spec, torch.float64), flat_weights(critic).astype(np.float64))
    g = torch.Generator().manual_seed(0)
    s, a = torch.randn(16, obs_dim, generator=g), torch.rand(16, action_dim, generator=g) * 2 - 1
    with torch.no_grad():
        p0 = next(critic.parameters())
        q = call(critic, s.to(p0), a.to(p0)).double().reshape(-1).cpu()
        ours = twin(torch.cat([s, a], 1).double()).reshape(-1)
    if not torch.allclose(q, ours, rtol=1e-4, atol=1e-5):
        raise CriticLandscapeError(
            f"the Q head is not the stack of Linear layers {sizes} with activation {activation!r} "
            "applied to [s, a] (give activation= or critic_call=)"
        )
    return spec


def default_critic_call(critic, s, a):
    """Q(s, a): ``critic(s, a)``, CleanRL's signature."""
    return critic(s, a)


class LoopRecorder:
    """Record critics, target critics and actor at each episode end of any training loop, and
    fixed replay batches with their targets, into an off-policy run file (see the module).

    out: the run file, written by :meth:`finish` and every ``save_every`` episodes. obs_dim,
    action_dim: widths of s and a. ent_coef: SAC's alpha now (a float or a callable giving
    it), None for TD3/DDPG. activation: the Q heads' hidden activation. critic_call(critic, s,
    a) -> Q: how to call a head (default ``critic(s, a)``).
    """

    def __init__(
        self,
        out: str | Path | None,
        critics: Sequence[Any],
        target_critics: Sequence[Any],
        actor: Any,
        sampler: Sampler,
        targets: Targets,
        gamma: float,
        obs_dim: int,
        action_dim: int,
        algorithm: str = "custom",
        target_actor: Any = None,
        ent_coef: float | Callable[[], float] | None = None,
        activation: str = "relu",
        critic_call: Callable = default_critic_call,
        snapshot_episodes: Sequence[int] = (),
        record_every: int = 1,
        replay_batch: int = 4096,
        seed: int = 0,
        save_every: int | None = None,
        target_rule: str | None = None,
        attrs: dict[str, Any] | None = None,
    ) -> None:
        if len(critics) != len(target_critics) or not critics:
            raise CriticLandscapeError("give one target critic per critic (at least one)")
        if save_every is not None:
            check_positive_int(save_every, "save_every")
        self.out = None if out is None else Path(out)
        self.critics, self.target_critics = list(critics), list(target_critics)
        self.actor, self.target_actor = actor, target_actor
        self.sampler, self.targets, self.ent_coef = sampler, targets, ent_coef
        self.save_every = save_every
        spec = stack_spec_of(critics[0], activation, int(obs_dim), int(action_dim), critic_call)
        self.run = OffPolicyRun(
            algorithm=algorithm,
            critic_spec=spec.to_dict(),
            heads=[f"q{j + 1}" for j in range(len(critics))],
            gamma=gamma,
            actor_layout=[[n, list(p.shape)] for n, p in actor.named_parameters()],
            initial={"critic": self._heads(self.critics), "actor": flat_weights(actor)},
            obs_dim=obs_dim,
            action_dim=action_dim,
            snapshot_episodes=snapshot_episodes,
            record_every=record_every,
            replay_batch=replay_batch,
            seed=seed,
            target_rule=target_rule
            or "y = targets(batch) of the training loop, at the sampling episode",
            return_source="loop",
            attrs=attrs,
        )
        self.timesteps = 0
        self.data = None

    @staticmethod
    def _heads(modules: Sequence[Any]) -> np.ndarray:
        return np.stack([flat_weights(m) for m in modules])

    def _alpha(self) -> float:
        if self.ent_coef is None:
            return float("nan")
        return float(self.ent_coef() if callable(self.ent_coef) else self.ent_coef)

    def episode_end(self, episode_return: float, length: int, terminated: bool,
                    stored: int | None = None, timesteps: int | None = None) -> int:  # fmt: skip
        """Record an episode end (after its last transition is stored, before the next
        update); returns the episode number. stored: transitions in your buffer now (passed to
        the sampler); timesteps: environment steps so far (default: the lengths summed)."""
        self.timesteps = int(timesteps) if timesteps is not None else self.timesteps + int(length)
        row = {
            "critic": self._heads(self.critics),
            "target": self._heads(self.target_critics),
            "actor": flat_weights(self.actor),
            "ent_coef": self._alpha(),
            "return": float(episode_return),
            "length": int(length),
            "failed": bool(terminated),
            "timesteps": self.timesteps,
            "stored": stored,
        }
        if self.target_actor is not None:
            row["target_actor"] = flat_weights(self.target_actor)
        ep = self.run.add_episode(row)
        if ep in self.run.snapshot_episodes:
            self.run.add_batch(ep, self._batch(ep, stored, row["ent_coef"]))
        if self.save_every and ep % self.save_every == 0:
            self.write(compress=False)
        return ep

    def _batch(self, ep: int, stored: int | None, alpha: float) -> dict[str, np.ndarray]:
        rng = np.random.default_rng(self.run.seed + ep)
        s, a, r, s2, d = (np.asarray(v) for v in self.sampler(self.run.replay_batch, rng, stored))
        n = len(r)
        batch = {"obs": s.reshape(n, -1), "action": a.reshape(n, -1), "reward": r.reshape(n),
                 "next_obs": s2.reshape(n, -1), "done": d.reshape(n)}  # fmt: skip
        y = self.targets(batch, alpha)
        batch["target"] = np.asarray(y.detach().cpu() if hasattr(y, "detach") else y, np.float64).reshape(n)  # fmt: skip
        return batch

    def _from_kept(self, ep: int) -> dict[str, np.ndarray]:
        from critic_landscape.adhdp.networks import load_vector

        row = self.run.episode_rows()[ep]
        pairs = [(self.actor, row["actor"])]
        pairs += list(zip(self.target_critics, row["target"], strict=True))
        if self.target_actor is not None:
            pairs.append((self.target_actor, row["target_actor"]))
        saved = [flat_weights(m) for m, _ in pairs]
        try:
            for m, w in pairs:
                load_vector(m, w)
            return self._batch(ep, row["stored"], row["ent_coef"])
        finally:
            for (m, _), w in zip(pairs, saved, strict=True):
                load_vector(m, w)

    def write(self, compress: bool = True):
        """Build the run (the final and middle batches made now) and write it if ``out``
        (zlib-compressed unless ``compress`` is False, as for the periodic rewrites)."""
        final, mid, diverged = self.run.make_batches(self._from_kept)
        self.data = self.run.dataset(final, mid, diverged)
        self.data.attrs["total_timesteps"] = self.timesteps
        if self.out is not None:
            write_offpolicy_run(self.data, self.out, compress=compress)
        return self.data

    finish = write


@contextmanager
def record_offpolicy(out: str | Path | None, **kwargs: Any) -> Iterator[LoopRecorder]:
    """A :class:`LoopRecorder` (same keywords) that writes the run file when the block ends,
    also when it ends with an exception (the episodes up to there are data)."""
    rec = LoopRecorder(out, **kwargs)
    try:
        yield rec
    finally:
        if rec.run.n_episodes:
            rec.write()
