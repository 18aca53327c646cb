"""Train SAC on the spacecraft with given settings and score its deterministic policy every so
many steps, as the pipeline scores a final policy (sb3.training.evaluate_policy_rollout): the
100 s evaluation from the paper's initial state, its final max |theta_i| and whether it failed.
This is how the settings of config/offpolicy.yaml were searched (docs/offpolicy.md section 6).

    python benchmarks/sac_settings_search.py --steps 60000 --every 10000 \\
        --set control_period=0.1 --set torque_scale=0.02 --set reward=absolute ...

Settings are the off-policy system keys of docs/settings.md (``--set key=value``, YAML values);
the training episodes are ``max_steps`` dt steps long (default 2000: 20 s). One JSON line per
evaluation: steps, wall seconds, failed, final max |theta_i| [rad], final max |omega_i| [rad/s].

With ``--config FILE --system NAME`` the settings are that system's, ``--set`` overriding them,
and training runs as the pipeline's train rule runs it (sb3.training.train_offpolicy): the
system's ``episodes``, the learning-rate schedule planned over them. For example, the
spacecraft_sac system with the biases of its actor's mean path back (docs/offpolicy.md
section 6):

    python benchmarks/sac_settings_search.py --config config/offpolicy.yaml \
        --system spacecraft_sac --set actor_bias=true --every 5000 --seed 0
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback

from critic_landscape.envs.gym_envs import make_env
from critic_landscape.sb3.training import (
    StopAfterEpisodes,
    build_model,
    evaluate_policy_rollout,
)
from critic_landscape.settings.adhdp import load_yaml, parse_set, resolve_settings


class Score(BaseCallback):
    """Evaluate the current deterministic policy every ``every`` environment steps."""

    def __init__(self, settings: dict, every: int) -> None:
        super().__init__(0)
        self.settings, self.every, self.t0 = settings, every, time.perf_counter()

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:
            ev = evaluate_policy_rollout(self.model, self.settings)
            final = ev["state"][-1]
            print(
                json.dumps(
                    {
                        "steps": int(self.num_timesteps),
                        "seconds": round(time.perf_counter() - self.t0, 1),
                        "failed": ev["failed"],
                        "attitude_error": float(np.max(np.abs(final[:3]))),
                        "rate": float(np.max(np.abs(final[3:]))),
                    }
                ),
                flush=True,
            )
        return True


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=60000)
    ap.add_argument("--every", type=int, default=10000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--config", help="a config file whose --system to start from")
    ap.add_argument("--system", help="the system of --config")
    args = ap.parse_args()
    torch.set_num_threads(1)
    if args.config:
        settings = resolve_settings(args.system, load_yaml(args.config), parse_set(args.set))
    else:
        entry = {"model": "spacecraft", "algorithm": "sac", "max_steps": 2000}
        entry.update({"eval_horizon": 10000, **parse_set(args.set)})
        settings = resolve_settings("search", {"systems": {"search": entry}})
    torch.manual_seed(args.seed)
    model = build_model(settings, args.seed)
    callbacks = [Score(settings, args.every)]
    steps = args.steps
    if args.config:
        steps = int(settings["episodes"]) * make_env(settings).horizon + 1
        callbacks.append(StopAfterEpisodes(int(settings["episodes"])))
    model.learn(steps, callback=callbacks)


if __name__ == "__main__":
    main()
