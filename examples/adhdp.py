"""The package's own ADHDP on cart-pole (the paper's settings, fewer trials), then its critic
landscape on the PCA plane with the optimization path, and the indices.

    python examples/adhdp.py --out results_adhdp            # 30 trials, under a minute of CPU
"""

from __future__ import annotations

import argparse
from pathlib import Path

from critic_landscape.cli.main import main as critic_landscape


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=30, help="training trials")
    ap.add_argument("--max-steps", type=int, default=6000, help="steps per trial at most")
    ap.add_argument("--resolution", type=int, default=51, help="landscape grid nodes per axis")
    ap.add_argument("--out", type=Path, default=Path("results_adhdp"), help="output folder")
    args = ap.parse_args(argv)
    run, landscape = args.out / "run.nc", args.out / "landscape.nc"
    print(f"training ADHDP on cart-pole for {args.episodes} trials -> {run}", flush=True)
    critic_landscape(["train", "--system", "cartpole", "--seed", "7", "--out", str(run),
                      "--set", f"episodes={args.episodes}", "--set", f"max_steps={args.max_steps}"])  # fmt: skip
    print(f"landscape on the PCA plane ({args.resolution} x {args.resolution}) -> {landscape}", flush=True)  # fmt: skip
    critic_landscape(["landscape", "--run", str(run), "--projection", "pca",
                      "--resolution", str(args.resolution), "--out", str(landscape)])  # fmt: skip
    critic_landscape(["indices", str(landscape)])
    critic_landscape(["plot", str(landscape), "--out", str(args.out / "figures")])
    print(f"the run explained as a page: critic-landscape explain --run {run} --out {args.out / 'explain'} --jobs 2", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
