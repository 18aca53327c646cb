"""What a stable-baselines3 off-policy model holds, read as the run file needs it: the critic
heads' layer spec and flat weights, the actor's flat weights, the entropy coefficient, a seeded
replay batch and its critic targets.

SAC, TD3 and DDPG keep their Q heads in ``model.critic.q_networks`` (``nn.Sequential`` of
``create_mlp``) and the target heads in ``model.critic_target.q_networks``; a head's input is
``[features(s), a]`` with the action as the replay buffer stores it (scaled to [-1, 1]).
"""

from __future__ import annotations

import numpy as np
import torch

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import STACK_ACTIVATIONS, StackSpec

ALGORITHMS = ("sac", "td3", "ddpg")
# Head names of the run file's ``critic`` dimension, and the mean over heads.
HEAD_NAMES = ("q1", "q2", "q3", "q4")
_ACTIVATION_NAMES = {
    "ReLU": "relu",
    "Tanh": "tanh",
    "ELU": "elu",
    "LeakyReLU": "leaky_relu",
    "SiLU": "silu",
    "GELU": "gelu",
}


def algorithm_of(model) -> str:
    """``sac``, ``td3`` or ``ddpg``; an error naming the model for anything else."""
    critic = getattr(model, "critic", None)
    if critic is None or not hasattr(critic, "q_networks"):
        raise CriticLandscapeError(
            f"{type(model).__name__} has no Q critic (model.critic.q_networks): CriticRecorder "
            "records off-policy actor-critics (SAC, TD3, DDPG)"
        )
    # The class itself first, then its bases: DDPG subclasses TD3, SACSubclass SAC.
    for base in type(model).__mro__:
        if base.__name__.lower() in ALGORITHMS:
            return base.__name__.lower()
    raise CriticLandscapeError(
        f"{type(model).__name__}: unknown off-policy algorithm (known: SAC, TD3, DDPG and subclasses)"
    )


def head_spec(model) -> StackSpec:
    """The StackSpec of one Q head (all heads share it), checked layer by layer."""
    critic = model.critic
    if any(p.numel() for p in critic.features_extractor.parameters()):
        raise CriticLandscapeError(
            "the critic's features extractor has parameters (e.g. a CNN): only critics whose "
            "features are the flattened observation are recorded"
        )
    sizes: list[int] = []
    acts: set[str] = set()
    for layer in critic.q_networks[0]:
        kind = type(layer).__name__
        if kind == "Linear":
            if layer.bias is None:
                raise CriticLandscapeError("a Q head layer has no bias (StackSpec layers have)")
            if not sizes:
                sizes.append(int(layer.in_features))
            sizes.append(int(layer.out_features))
        elif kind in _ACTIVATION_NAMES:
            acts.add(_ACTIVATION_NAMES[kind])
        else:
            raise CriticLandscapeError(
                f"a Q head holds a {kind} layer: only Linear layers and one activation "
                f"({', '.join(STACK_ACTIVATIONS)}) are supported"
            )
    if len(acts) > 1:
        raise CriticLandscapeError(f"a Q head mixes activations {sorted(acts)}")
    return StackSpec(tuple(sizes), acts.pop() if acts else "relu")


def flat(module) -> np.ndarray:
    """A module's parameters as one float32 vector (parameters() order)."""
    with torch.no_grad():
        return torch.nn.utils.parameters_to_vector(module.parameters()).cpu().numpy().copy()


def head_weights(critic) -> np.ndarray:
    """(heads, P) float32 flat weights of each Q head of ``critic`` (a critic or its target)."""
    return np.stack([flat(q) for q in critic.q_networks])


def entropy_coefficient(model) -> float:
    """SAC's alpha (learned or fixed); NaN for TD3 and DDPG, which have none."""
    log_coef = getattr(model, "log_ent_coef", None)
    if log_coef is not None:
        return float(torch.exp(log_coef.detach()).item())
    coef = getattr(model, "ent_coef_tensor", None)
    return float(coef.item()) if coef is not None else float("nan")


def replay_count(buffer) -> int:
    """Transitions the replay buffer holds per environment."""
    return buffer.buffer_size if buffer.full else buffer.pos


def replay_batch(
    buffer, count: int, n: int, seed: int, vec_normalize=None
) -> dict[str, np.ndarray]:
    """``n`` transitions drawn without replacement (with, if fewer are stored) from the first
    ``count`` slots of every environment of an SB3 ReplayBuffer, by ``numpy`` Generator(seed).

    Returns obs (N, obs), action (N, act), reward (N,), next_obs (N, obs), done (N,) as SB3's
    own sampling makes them: done is the terminal flag without time-limit truncations, and a
    VecNormalize wrapper's observation and reward normalization is applied.
    """
    if count < 1:
        raise CriticLandscapeError("the replay buffer is empty: nothing to sample a batch from")
    rng = np.random.default_rng(seed)
    total = count * buffer.n_envs
    flat_idx = rng.choice(total, size=n, replace=total < n)
    idx, env = flat_idx // buffer.n_envs, flat_idx % buffer.n_envs
    obs = buffer.observations[idx, env]
    if buffer.optimize_memory_usage:
        next_obs = buffer.observations[(idx + 1) % buffer.buffer_size, env]
    else:
        next_obs = buffer.next_observations[idx, env]
    reward = buffer.rewards[idx, env]
    done = buffer.dones[idx, env] * (1.0 - buffer.timeouts[idx, env])
    if vec_normalize is not None:
        obs = vec_normalize.normalize_obs(obs)
        next_obs = vec_normalize.normalize_obs(next_obs)
        reward = vec_normalize.normalize_reward(reward)
    n_obs = int(np.prod(buffer.obs_shape))
    return {
        "obs": np.asarray(obs, np.float32).reshape(n, n_obs),
        "action": np.asarray(buffer.actions[idx, env], np.float32).reshape(n, -1),
        "reward": np.asarray(reward, np.float32).reshape(n),
        "next_obs": np.asarray(next_obs, np.float32).reshape(n, n_obs),
        "done": np.asarray(done, np.float32).reshape(n),
    }


def critic_targets(model, batch: dict[str, np.ndarray], seed: int) -> np.ndarray:
    """Targets y (N,) float64 of the model's own critic loss on a replay batch, with its current
    target critics and actor, the next actions drawn once with torch seed ``seed``:

    * SAC: y = r + gamma (1 - done) (min_j Q_targ,j(s', a') - alpha log pi(a'|s')), a' ~ pi(.|s');
    * TD3: y = r + gamma (1 - done) min_j Q_targ,j(s', a'), a' = clip(pi_targ(s') + clip(eps, -c,
      c), -1, 1), eps ~ N(0, target_policy_noise^2);
    * DDPG: TD3 with one head and no noise.

    The global torch RNG is forked, so training draws the same numbers as without the recorder.
    """
    algo = algorithm_of(model)
    device = model.device
    obs = torch.as_tensor(batch["next_obs"], device=device).reshape(
        -1, *model.observation_space.shape
    )
    reward = torch.as_tensor(batch["reward"], dtype=torch.float32, device=device).reshape(-1, 1)
    done = torch.as_tensor(batch["done"], dtype=torch.float32, device=device).reshape(-1, 1)
    with torch.random.fork_rng(devices=[]), torch.no_grad():
        torch.manual_seed(int(seed))
        if algo == "sac":
            next_action, log_prob = model.actor.action_log_prob(obs)
            q = torch.cat(model.critic_target(obs, next_action), dim=1)
            next_q = torch.min(q, dim=1, keepdim=True).values
            next_q = next_q - entropy_coefficient(model) * log_prob.reshape(-1, 1)
        else:
            noise_scale = float(getattr(model, "target_policy_noise", 0.0))
            clip = float(getattr(model, "target_noise_clip", 0.0))
            next_action = model.actor_target(obs)
            if noise_scale > 0:
                noise = (torch.randn_like(next_action) * noise_scale).clamp(-clip, clip)
                next_action = (next_action + noise).clamp(-1, 1)
            q = torch.cat(model.critic_target(obs, next_action), dim=1)
            next_q = torch.min(q, dim=1, keepdim=True).values
        y = reward + (1.0 - done) * model.gamma * next_q
    return y.reshape(-1).cpu().numpy().astype(np.float64)


def head_input(obs: np.ndarray, action: np.ndarray) -> np.ndarray:
    """[features(s), a] (N, n_in) float64: a Q head's input (SB3 flattens Box observations)."""
    obs = np.asarray(obs, np.float64).reshape(len(obs), -1)
    return np.concatenate([obs, np.asarray(action, np.float64).reshape(len(obs), -1)], axis=1)


def deterministic_action(actor):
    """obs (N, obs) float64 tensor -> the deterministic action (N, act) in [-1, 1] of a float64
    copy of an SB3 actor, layer by layer (SB3's feature extractor casts observations to
    float32): SAC's squashed mean tanh(mu(latent_pi(obs))), TD3's and DDPG's mu (its tanh
    included)."""
    import copy

    net = copy.deepcopy(actor).double()
    net.eval()
    if hasattr(net, "latent_pi"):
        return lambda obs: torch.tanh(net.mu(net.latent_pi(obs)))
    return net.mu
