"""SAC from stable-baselines3 on Pendulum-v1, recorded by ``CriticRecorder`` (rewriting its
file every 2000 steps), then the critic and actor landscapes computed and drawn, and the final
actor evaluated.

    python examples/sac_sb3.py                              # 4,000 steps, under a minute of CPU
    python examples/sac_sb3.py --steps 20000 --out results_sac

One torch thread (``--threads``): SB3's small networks run faster on one than on two.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import torch
from stable_baselines3 import SAC

from critic_landscape.cli.main import main as critic_landscape
from critic_landscape.sb3 import CriticRecorder
from critic_landscape.sb3.training import TrainingProgress


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=4_000, help="environment steps")
    ap.add_argument("--hidden", type=int, default=64, help="hidden units per layer")
    ap.add_argument("--resolution", type=int, default=25, help="landscape grid nodes per axis")
    ap.add_argument("--eval-episodes", type=int, default=2, help="evaluation rollouts")
    ap.add_argument("--threads", type=int, default=1, help="torch threads")
    ap.add_argument("--out", type=Path, default=Path("results_sac"), help="output folder")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    # learning rate 1e-3, as rl-baselines3-zoo's SAC on Pendulum-v1: it swings up within 4,000 steps
    model = SAC("MlpPolicy", gym.make("Pendulum-v1"), seed=0, learning_starts=200, learning_rate=1e-3,
                policy_kwargs={"net_arch": [args.hidden, args.hidden]}, device="cpu")  # fmt: skip
    run = args.out / "run.nc"
    print(f"training SAC for {args.steps} steps, recorded in {run}", flush=True)
    recorder = CriticRecorder(run, replay_batch=1024, save_freq=2000)
    model.learn(args.steps, callback=[recorder, TrainingProgress(args.steps)])
    for command, out in (("landscape", "critic.nc"), ("actor-landscape", "actor.nc")):
        print(f"{command} on the PCA plane ({args.resolution} x {args.resolution}) -> {args.out / out}", flush=True)  # fmt: skip
        critic_landscape([command, "--run", str(run), "--projection", "pca",
                          "--resolution", str(args.resolution), "--out", str(args.out / out)])  # fmt: skip
        critic_landscape(["plot", str(args.out / out), "--out", str(args.out / out.replace(".nc", ""))])  # fmt: skip
    print(f"evaluating the final actor on {args.eval_episodes} episodes", flush=True)
    critic_landscape(["evaluate", "--run", str(run), "--env-id", "Pendulum-v1",
                      "--episodes", str(args.eval_episodes)])  # fmt: skip
    print(f"the run explained as a page: critic-landscape explain --run {run} --out {args.out / 'explain'} --jobs 2", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
