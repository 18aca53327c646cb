"""Truth rollouts against training: plant steps per second of the frozen-actor rollouts
(truth/rollout.py: dynamics + actor forward, no learning) and of the training kernel
(dynamics + the critic and actor inner cycles), in the same process, per system.

Training: ``adhdp.training.train`` with the system's default settings and a short schedule
(its steps counted by ``total_steps``). Rollouts: ``truth.rollout.run_rollouts`` from the
trained run's final actor, from the states its recorded episodes reached, each rolled out to
the truth's horizon (gamma^T < 1e-8) or failure. Both are timed warm (compiled) in CPU seconds
of this process (``time.process_time``), one thread.

    python benchmarks/truth_rollouts.py [--systems cartpole spacecraft] [--episodes 5]
                                        [--states 2000]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from critic_landscape.adhdp.training import train  # noqa: E402
from critic_landscape.settings.adhdp import resolve_settings  # noqa: E402
from critic_landscape.truth.rollout import (  # noqa: E402
    actions,
    actor_params,
    discount_horizon,
    plant_params,
    run_rollouts,
)

SCHEDULE = {"cartpole": {"episodes": 60, "max_steps": 2000}, "spacecraft": {"episodes": 10, "max_steps": 2000}}  # fmt: skip


def training_rate(settings: dict, seed: int) -> tuple[float, object]:
    """(training steps per CPU second, the run dataset) of one run."""
    t0 = time.process_time()
    ds = train(settings, seed=seed, progress=False)
    return int(ds.attrs["total_steps"]) / (time.process_time() - t0), ds


def rollout_rate(settings: dict, ds, n_states: int) -> tuple[float, int]:
    """(rollout plant steps per CPU second, steps timed) from the run's recorded states."""
    x = np.asarray(ds["record_next_state"].values, dtype=np.float64)
    x = x[(np.asarray(ds["record_failed"].values) == 0) & np.all(np.isfinite(x), axis=1)]
    x = np.ascontiguousarray(np.resize(x, (n_states, x.shape[1])))
    theta = actor_params(settings, np.asarray(ds["actor_weights"].values)[-1])
    plant = plant_params(settings)
    T = discount_horizon(float(settings["gamma"]), 1e-8, 100_000)
    u0 = actions("actor", theta, x)
    run_rollouts("adhdp", plant, "actor", theta, x[:2], u0[:2], 0.95, 5)  # warm
    t0 = time.process_time()
    out = run_rollouts("adhdp", plant, "actor", theta, x, u0, settings["gamma"], T)
    steps = int(out.steps.sum())
    return steps / (time.process_time() - t0), steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--systems", nargs="+", default=["cartpole", "spacecraft"])
    ap.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="training episodes (default: cart-pole 60, spacecraft 10)",
    )
    ap.add_argument("--states", type=int, default=2000, help="rollout start states")
    args = ap.parse_args()
    for system in args.systems:
        overrides = dict(SCHEDULE[system])
        if args.episodes is not None:
            overrides["episodes"] = args.episodes
        overrides["mid_episode"] = 1
        settings = resolve_settings(system, overrides=overrides)
        train(resolve_settings(system, overrides={"episodes": 1, "max_steps": 5}), seed=0,
              progress=False)  # fmt: skip
        train_rate, ds = training_rate(settings, seed=0)
        roll_rate, steps = rollout_rate(settings, ds, args.states)
        print(
            f"{system}: training {train_rate:,.0f} steps/s ({int(ds.attrs['total_steps'])} steps), "
            f"truth rollouts {roll_rate:,.0f} steps/s ({steps} steps from {args.states} states), "
            f"ratio rollout/training {roll_rate / train_rate:.1f}"
        )


if __name__ == "__main__":
    main()
