"""SAC from stable-baselines3 on Pendulum-v1, recorded by ``CriticRecorder`` (rewriting its
file every 2000 steps), then the critic and actor landscapes computed and drawn.

    python examples/sac_sb3.py --steps 20000 --out results_sac
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
from stable_baselines3 import SAC

from critic_landscape.cli.main import main as critic_landscape
from critic_landscape.sb3 import CriticRecorder


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000, help="environment steps")
    ap.add_argument("--hidden", type=int, default=64, help="hidden units per layer")
    ap.add_argument("--resolution", type=int, default=25, help="landscape grid nodes per axis")
    ap.add_argument("--eval-episodes", type=int, default=2, help="evaluation rollouts")
    ap.add_argument("--out", type=Path, default=Path("results_sac"), help="output folder")
    args = ap.parse_args(argv)
    model = SAC("MlpPolicy", gym.make("Pendulum-v1"), seed=0, learning_starts=200,
                policy_kwargs={"net_arch": [args.hidden, args.hidden]}, device="cpu")  # fmt: skip
    run = args.out / "run.nc"
    model.learn(args.steps, callback=CriticRecorder(run, replay_batch=1024, save_freq=2000))
    for command, out in (("landscape", "critic.nc"), ("actor-landscape", "actor.nc")):
        critic_landscape([command, "--run", str(run), "--projection", "pca",
                          "--resolution", str(args.resolution), "--out", str(args.out / out)])  # fmt: skip
        critic_landscape(["plot", str(args.out / out), "--out", str(args.out / out.replace(".nc", ""))])  # fmt: skip
    critic_landscape(["evaluate", "--run", str(run), "--env-id", "Pendulum-v1",
                      "--episodes", str(args.eval_episodes)])  # fmt: skip


if __name__ == "__main__":
    main()
