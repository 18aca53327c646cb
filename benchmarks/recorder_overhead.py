"""What CriticRecorder costs an SB3 SAC training run: the same run with and without it, in one
process, rounds interleaved (on, off, on, off, ...) so that drifts of the machine's speed fall on
both; prints the median wall time of each and their ratio (must be <= 1.05).

    python benchmarks/recorder_overhead.py [--steps 3000] [--rounds 3] [--net 256] [--threads 1]
                                           [--save-freq 1000]

With --save-freq N (default 1000: every 5 episodes) the recorder also rewrites its file
atomically every N steps, as a run that must survive a crash does; --save-freq 0 writes only at
the end.

The run: SAC ("MlpPolicy", net_arch [net, net], one gradient step per env step) on the
spacecraft attitude environment with 20 s episodes of 0.1 s control periods (200 steps), so a
3000-step run ends 15 episodes; the recorder keeps every episode's actor, twin critics and
target critics and samples two 4096-sample replay batches with their targets at the end.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import torch
from stable_baselines3 import SAC

from critic_landscape.envs.gym_envs import SpacecraftAttitudeEnv
from critic_landscape.sb3 import CriticRecorder
from critic_landscape.settings.adhdp import resolve_settings


def one_run(
    steps: int, net: int, record: bool, out: Path, save_freq: int | None = None
) -> tuple[float, float]:
    """(wall, CPU) seconds of one training run; CPU time is this process's alone, so it holds
    on a machine that other jobs load, where wall time measures them too."""
    settings = resolve_settings("spacecraft")
    settings["max_steps"] = 2000
    env = SpacecraftAttitudeEnv(
        settings, control_period=0.1, torque_scale=0.1, initial_state_noise=0.05
    )
    model = SAC(
        "MlpPolicy",
        env,
        seed=0,
        learning_starts=100,
        policy_kwargs={"net_arch": [net, net]},
        device="cpu",
    )
    callback = CriticRecorder(out, save_freq=save_freq) if record else None
    t0, c0 = time.perf_counter(), time.process_time()
    model.learn(steps, callback=callback)
    return time.perf_counter() - t0, time.process_time() - c0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--net", type=int, default=256)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--save-freq", type=int, default=1000, help="rewrite every N steps (0: never)")
    args = ap.parse_args()
    save_freq = args.save_freq or None
    torch.set_num_threads(args.threads)
    on, off, on_cpu, off_cpu = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            wall, cpu = one_run(args.steps, args.net, True, Path(tmp) / f"run{r}.nc", save_freq)
            on.append(wall)
            on_cpu.append(cpu)
            wall, cpu = one_run(args.steps, args.net, False, Path(tmp) / "unused.nc")
            off.append(wall)
            off_cpu.append(cpu)
            print(
                f"round {r + 1}: recorder on {on[-1]:.2f} s ({on_cpu[-1]:.2f} s CPU), "
                f"off {off[-1]:.2f} s ({off_cpu[-1]:.2f} s CPU)",
                flush=True,
            )
        size = (Path(tmp) / "run0.nc").stat().st_size
    ratio = statistics.median(on) / statistics.median(off)
    cpu_ratio = statistics.median(on_cpu) / statistics.median(off_cpu)
    print(
        f"CPU time: median on {statistics.median(on_cpu):.2f} s, off {statistics.median(off_cpu):.2f} s, ratio {cpu_ratio:.4f}"
    )
    print(
        f"SAC {args.net} x {args.net}, {args.steps} steps, {args.threads} thread(s), "
        f"save_freq {save_freq}: median "
        f"on {statistics.median(on):.2f} s, off {statistics.median(off):.2f} s, "
        f"ratio {ratio:.4f} (must be <= 1.05); run file {size / 1e6:.1f} MB"
    )
    record = {"on": on, "off": off, "ratio": ratio, "on_cpu": on_cpu, "off_cpu": off_cpu,
              "cpu_ratio": cpu_ratio, "file_bytes": size, "save_freq": save_freq}  # fmt: skip
    print(json.dumps(record))
    raise SystemExit(0 if ratio <= 1.05 else 1)


if __name__ == "__main__":
    main()
