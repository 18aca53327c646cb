"""The off-policy truth's cost: one snapshot of a short SAC spacecraft run of the trainer
(config/offpolicy.yaml's ``spacecraft_sac``, 64 x 64 networks, 0.1 s control period, a few
episodes), and the worst case, a batch none of whose rollouts fails.

Timed: ``truth.offpolicy.offpolicy_truth_data`` at ``--samples`` replay states (13 rollouts
each: the base and u +- h, u +- h/2 per torque axis), warm (the second call), in CPU seconds;
then one control step of the same 13 x samples rows (the actor's forward pass and
``envs.gym_batch.env_period``) times the horizon, the cost of a snapshot whose rollouts all
run to gamma^T < 1e-8. One torch thread.

    python benchmarks/offpolicy_truth.py [--episodes 4] [--samples 256]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
import yaml

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=4, help="training episodes")
    ap.add_argument("--samples", type=int, default=256, help="replay states of the snapshot")
    args = ap.parse_args()
    torch.set_num_threads(1)
    from critic_landscape.adhdp.networks import load_vector
    from critic_landscape.envs.gym_batch import env_params, env_period
    from critic_landscape.envs.gym_envs import make_env
    from critic_landscape.files.offpolicy_run import write_offpolicy_run
    from critic_landscape.sb3.heads import deterministic_action
    from critic_landscape.sb3.rollout import model_for_run
    from critic_landscape.sb3.training import train_offpolicy
    from critic_landscape.settings.adhdp import resolve_settings
    from critic_landscape.truth.offpolicy import offpolicy_truth_data

    config = yaml.safe_load((ROOT / "config" / "offpolicy.yaml").read_text())
    overrides = {"episodes": args.episodes, "learning_starts": 200}
    settings = resolve_settings("spacecraft_sac", config, overrides)
    t0 = time.process_time()
    ds = train_offpolicy(settings, seed=0)
    print(f"training {args.episodes} episodes: {time.process_time() - t0:.1f} CPU s")
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run.nc"
        write_offpolicy_run(ds, run)
        offpolicy_truth_data(run, samples=2)  # compiles and loads
        t0 = time.process_time()
        tr = offpolicy_truth_data(run, samples=args.samples)
        seconds = time.process_time() - t0
    steps = tr["rollout_steps"][0, : int(tr["n_samples"][0])]
    print(f"one snapshot, {args.samples} samples: {seconds:.1f} CPU s (horizon {tr.attrs['horizon']}"
          f" control steps; base rollouts ran {np.mean(steps):.0f} on average, failure share "
          f"{float(tr['failure_share'][0]):.2f})")  # fmt: skip
    env = make_env(settings)
    model = model_for_run(ds.attrs, env)
    load_vector(model.actor, ds["actor_weights"].values[-1])
    act = deterministic_action(model.actor)
    rows = 13 * args.samples
    x, a, q = np.zeros((rows, 6)), np.zeros((rows, 3)), env_params(env)
    env_period(x[:2], a[:2], q)
    t0 = time.process_time()
    for _ in range(20):
        with torch.no_grad():
            act(torch.as_tensor(x / env.obs_divisor))
        env_period(x, a, q)
    step = (time.process_time() - t0) / 20
    print(f"one control step of {rows} rows: {step * 1e3:.1f} ms; a snapshot none of whose "
          f"rollouts fails: {step * tr.attrs['horizon']:.0f} CPU s")  # fmt: skip


if __name__ == "__main__":
    main()
