"""A CleanRL-style TD3 loop on Pendulum-v1 (one file, no framework), recorded with
``critic_landscape.loop_recorder.record_offpolicy``, then its critic landscape computed and drawn.

    python examples/td3_cleanrl.py                          # 8,000 steps, under a minute of CPU
    python examples/td3_cleanrl.py --steps 20000 --out results_td3

The loop is CleanRL's td3_continuous_action.py in small: an SB3 ReplayBuffer, two Q networks
``QNetwork(s, a)``, a tanh actor rescaled to the action bounds, target networks with Polyak
averaging, target policy smoothing and a delayed actor update. One torch thread
(``--threads``): networks this small run faster on one than on two.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.utils import set_random_seed
from torch import nn
from tqdm import tqdm

from critic_landscape.cli.main import main as critic_landscape
from critic_landscape.loop_recorder import record_offpolicy


class QNetwork(nn.Module):
    def __init__(self, n_obs: int, n_act: int, hidden: int):
        super().__init__()
        self.fc1 = nn.Linear(n_obs + n_act, hidden)
        self.fc2 = nn.Linear(hidden, hidden)
        self.fc3 = nn.Linear(hidden, 1)

    def forward(self, x, a):
        x = torch.cat([x, a], 1)
        return self.fc3(F.relu(self.fc2(F.relu(self.fc1(x)))))


class Actor(nn.Module):
    def __init__(self, n_obs: int, n_act: int, hidden: int, high: float):
        super().__init__()
        self.fc1 = nn.Linear(n_obs, hidden)
        self.fc2 = nn.Linear(hidden, hidden)
        self.fc_mu = nn.Linear(hidden, n_act)
        self.high = high

    def forward(self, x):
        return self.high * torch.tanh(self.fc_mu(F.relu(self.fc2(F.relu(self.fc1(x))))))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=8_000, help="environment steps")
    ap.add_argument("--hidden", type=int, default=64, help="hidden units per layer")
    ap.add_argument("--resolution", type=int, default=25, help="landscape grid nodes per axis")
    ap.add_argument("--threads", type=int, default=1, help="torch threads")
    ap.add_argument("--out", type=Path, default=Path("results_td3"), help="output folder")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    set_random_seed(0)  # torch's, and numpy's global stream that ReplayBuffer.sample draws from
    gamma, tau, batch_size, noise, clip, delay, starts = 0.99, 0.005, 64, 0.2, 0.5, 2, 200
    env = gym.make("Pendulum-v1")
    n_obs, n_act = env.observation_space.shape[0], env.action_space.shape[0]
    high = float(env.action_space.high[0])
    qf1, qf2 = QNetwork(n_obs, n_act, args.hidden), QNetwork(n_obs, n_act, args.hidden)
    qf1_t, qf2_t = QNetwork(n_obs, n_act, args.hidden), QNetwork(n_obs, n_act, args.hidden)
    qf1_t.load_state_dict(qf1.state_dict())
    qf2_t.load_state_dict(qf2.state_dict())
    actor, actor_t = Actor(n_obs, n_act, args.hidden, high), Actor(n_obs, n_act, args.hidden, high)
    actor_t.load_state_dict(actor.state_dict())
    q_opt = torch.optim.Adam([*qf1.parameters(), *qf2.parameters()], lr=1e-3)
    a_opt = torch.optim.Adam(actor.parameters(), lr=1e-3)
    rb = ReplayBuffer(args.steps, env.observation_space, env.action_space, device="cpu")

    def td3_targets(batch: dict, ent_coef: float) -> torch.Tensor:
        """TD3's target with the current target networks, smoothing noise from torch's RNG
        forked so that training draws the same numbers with and without the recorder."""
        s2 = torch.as_tensor(batch["next_obs"], dtype=torch.float32)
        with torch.random.fork_rng(), torch.no_grad():
            torch.manual_seed(1)
            a2 = actor_t(s2)
            a2 = (a2 + (torch.randn_like(a2) * noise * high).clamp(-clip * high, clip * high)).clamp(-high, high)  # fmt: skip
            q2 = torch.min(qf1_t(s2, a2), qf2_t(s2, a2)).reshape(-1)
        r, d = torch.as_tensor(batch["reward"]), torch.as_tensor(batch["done"])
        return r + gamma * (1 - d) * q2

    def sample(n: int, rng: np.random.Generator, stored: int | None):
        idx = rng.choice(stored, size=n, replace=stored < n)
        done = rb.dones[idx, 0] * (1 - rb.timeouts[idx, 0])
        return (rb.observations[idx, 0], rb.actions[idx, 0], rb.rewards[idx, 0],
                rb.next_observations[idx, 0], done)  # fmt: skip

    obs, _ = env.reset(seed=0)
    env.action_space.seed(0)
    explore = np.random.default_rng(0)  # exploration noise
    ret, length = 0.0, 0
    print(f"training TD3 for {args.steps} steps, recorded in {args.out / 'run.nc'}", flush=True)
    with record_offpolicy(
        args.out / "run.nc", critics=[qf1, qf2], target_critics=[qf1_t, qf2_t], actor=actor,
        target_actor=actor_t, sampler=sample, targets=td3_targets, gamma=gamma,
        obs_dim=n_obs, action_dim=n_act, algorithm="td3", replay_batch=1024,
        attrs={"env_id": "Pendulum-v1"},
    ) as rec:  # fmt: skip
        # a bar on a terminal only (tqdm's disable=None), as the package's own bars
        for step in tqdm(range(args.steps), desc="training", unit="step", disable=None):
            if step < starts:
                action = env.action_space.sample()
            else:
                with torch.no_grad():
                    action = actor(torch.as_tensor(obs[None], dtype=torch.float32))[0].numpy()
                action = np.clip(action + explore.normal(0, 0.1 * high, n_act), -high, high)
            obs2, r, term, trunc, info = env.step(action)
            rb.add(obs, obs2, action, np.array([r]), np.array([term]), [{"TimeLimit.truncated": trunc}])  # fmt: skip
            obs, ret, length = obs2, ret + float(r), length + 1
            if term or trunc:
                rec.episode_end(ret, length, term, stored=rb.size())
                obs, _ = env.reset()
                ret, length = 0.0, 0
            if step >= starts:
                data = rb.sample(batch_size)
                with torch.no_grad():
                    a2 = actor_t(data.next_observations)
                    a2 = (a2 + (torch.randn_like(a2) * noise * high).clamp(-clip * high, clip * high)).clamp(-high, high)  # fmt: skip
                    q2 = torch.min(qf1_t(data.next_observations, a2), qf2_t(data.next_observations, a2))  # fmt: skip
                    y = data.rewards.flatten() + (1 - data.dones.flatten()) * gamma * q2.view(-1)
                q_loss = F.mse_loss(qf1(data.observations, data.actions).view(-1), y) + F.mse_loss(qf2(data.observations, data.actions).view(-1), y)  # fmt: skip
                q_opt.zero_grad()
                q_loss.backward()
                q_opt.step()
                if step % delay == 0:
                    a_loss = -qf1(data.observations, actor(data.observations)).mean()
                    a_opt.zero_grad()
                    a_loss.backward()
                    a_opt.step()
                    for net, tgt in ((actor, actor_t), (qf1, qf1_t), (qf2, qf2_t)):
                        for p, tp in zip(net.parameters(), tgt.parameters(), strict=True):
                            tp.data.copy_(tau * p.data + (1 - tau) * tp.data)
    landscape = args.out / "landscape.nc"
    print(f"landscape on the PCA plane ({args.resolution} x {args.resolution}) -> {landscape}", flush=True)  # fmt: skip
    critic_landscape(["landscape", "--run", str(args.out / "run.nc"), "--projection", "pca",
                      "--resolution", str(args.resolution), "--out", str(landscape)])  # fmt: skip
    critic_landscape(["plot", str(landscape), "--out", str(args.out / "figures")])
    print(f"the run explained as a page: critic-landscape explain --run {args.out / 'run.nc'} --out {args.out / 'explain'} --jobs 2", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
