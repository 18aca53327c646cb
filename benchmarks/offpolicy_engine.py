"""The generic torch engine on an off-policy critic: a 256 x 256 twin head against torch matmul.

Workload: SB3's SAC critic on the spacecraft, two heads Linear(9, 256), ReLU, Linear(256, 256),
ReLU, Linear(256, 1) (9 = obs 6 + action 3), float64; per head a random orthonormal plane through
random centre weights, a 51 x 51 grid and a 4096-sample replay batch (random inputs and fixed
random targets, one J term with coefficient 1). Timed in one process and dtype:

* the engine: ``landscape.loss.grid_loss(head, plane, alpha, beta, batch, engine="torch")`` per
  head; its flops are the forward matmuls of every grid point and head,
  2 N (9 x 256 + 256 x 256 + 256 x 1) each (biases and ReLU not counted);
* torch matmul: the same three products as one forward pass, (N, 9) @ (9, 256),
  (N, 256) @ (256, 256), (N, 256) @ (256, 1), in a loop, before and after the engine (the
  better of the two: the machine is shared, so the ratio is if anything pessimistic);
* peak memory: the process's peak RSS (VmHWM, reset before each phase through
  /proc/self/clear_refs where the kernel allows, else the ever-growing ru_maxrss) of a small
  grid and of the full one, which must be the same: chunks are sized from the activations, not
  the grid.

A few grid points are checked against a plain forward pass of the head with those weights.
Prints a table and a JSON line; exits 1 if the engine is below half the matmul throughput.

    python benchmarks/offpolicy_engine.py [--resolution 51] [--samples 4096] [--threads 1]
        [--small-resolution 11] [--quick]
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path

import numpy as np
import torch

from critic_landscape.landscape import ReferenceBatch, grid_loss, symmetric_axis
from critic_landscape.landscape.batch import REPLAY_FORM
from critic_landscape.landscape.projection import random_plane

HIDDEN = 256
N_IN = 9  # spacecraft observation 6 + action 3
CLEAR_REFS = Path("/proc/self/clear_refs")


def sac_head(seed: int) -> torch.nn.Module:
    torch.manual_seed(seed)
    return torch.nn.Sequential(
        torch.nn.Linear(N_IN, HIDDEN),
        torch.nn.ReLU(),
        torch.nn.Linear(HIDDEN, HIDDEN),
        torch.nn.ReLU(),
        torch.nn.Linear(HIDDEN, 1),
    ).double()


def replay_batch(n: int, seed: int = 0) -> ReferenceBatch:
    """A replay batch of the off-policy form (td_form "replay": one J term, coefficient 1,
    fixed targets), with random inputs and targets."""
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((n, N_IN))
    y = rng.standard_normal(n)
    zeros = np.zeros(n)
    return ReferenceBatch(
        critic_input=x,
        prev_critic_input=x,
        reward=zeros,
        failed=zeros.astype(np.int8),
        target=y,
        gamma=1.0,
        td_form=REPLAY_FORM,
    )


def forward_flops(n: int) -> float:
    """Flops of one forward pass's matmuls over n samples (2 m n k each)."""
    return 2.0 * n * (N_IN * HIDDEN + HIDDEN * HIDDEN + HIDDEN * 1)


def reset_peak() -> bool:
    """Reset the peak RSS to the current RSS (Linux >= 4.0); False if not allowed."""
    try:
        CLEAR_REFS.write_text("5")
        return True
    except OSError:
        return False


def peak_mb() -> float:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def matmul_gflops(n: int, seconds: float) -> float:
    """GFLOP/s of the forward pass's three matmuls, best of 5 timed loops of ~seconds / 5."""
    g = torch.Generator().manual_seed(0)
    x = torch.randn(n, N_IN, dtype=torch.float64, generator=g)
    h = torch.randn(n, HIDDEN, dtype=torch.float64, generator=g)
    w1 = torch.randn(N_IN, HIDDEN, dtype=torch.float64, generator=g)
    w2 = torch.randn(HIDDEN, HIDDEN, dtype=torch.float64, generator=g)
    w3 = torch.randn(HIDDEN, 1, dtype=torch.float64, generator=g)
    o1 = torch.empty(n, HIDDEN, dtype=torch.float64)
    o2 = torch.empty(n, HIDDEN, dtype=torch.float64)
    o3 = torch.empty(n, 1, dtype=torch.float64)

    def once():
        torch.mm(x, w1, out=o1)
        torch.mm(h, w2, out=o2)
        torch.mm(h, w3, out=o3)

    once()
    t0 = time.perf_counter()
    once()
    loops = max(1, int(seconds / 5 / max(time.perf_counter() - t0, 1e-6)))
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(loops):
            once()
        best = min(best, (time.perf_counter() - t0) / loops)
    return forward_flops(n) / best / 1e9


def engine_run(heads, planes, axis: np.ndarray, batch: ReferenceBatch):
    """(losses per head, wall time [s], GFLOP/s, peak RSS [MB]) of grid_loss on every head."""
    reset_peak()
    t0 = time.perf_counter()
    losses = [
        grid_loss(head, plane, axis, axis, batch, engine="torch")
        for head, plane in zip(heads, planes, strict=True)
    ]
    wall = time.perf_counter() - t0
    flops = len(heads) * axis.size**2 * forward_flops(batch.n_samples)
    return losses, wall, flops / wall / 1e9, peak_mb()


def check_points(head, plane, axis, batch, losses, picks) -> float:
    """Largest relative difference of grid losses from a plain forward pass at those points."""
    worst = 0.0
    x = torch.as_tensor(batch.critic_input)
    y = torch.as_tensor(batch.target)
    for i, j in picks:
        w = plane.points(axis[i], axis[j])
        module = sac_head(0)
        torch.nn.utils.vector_to_parameters(torch.as_tensor(w), module.parameters())
        with torch.no_grad():
            e = module(x).reshape(-1) - y
            ref = float(0.5 * (e * e).mean())
        worst = max(worst, abs(losses[i, j] - ref) / abs(ref))
    return worst


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, default=51)
    ap.add_argument("--small-resolution", type=int, default=11)
    ap.add_argument("--samples", type=int, default=4096)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="a 5 x 5 and a 3 x 3 grid, 1024 samples")
    args = ap.parse_args(argv)
    if args.quick:
        args.resolution, args.small_resolution, args.samples = 5, 3, 1024
    torch.set_num_threads(args.threads)

    heads = [sac_head(0), sac_head(1)]
    centers = [
        torch.nn.utils.parameters_to_vector(h.parameters()).detach().numpy().copy() for h in heads
    ]
    planes = [random_plane(c, seed=k) for k, c in enumerate(centers)]
    batch = replay_batch(args.samples)
    n_params = centers[0].size
    base = peak_mb()
    seconds = 2.0 if args.quick else 6.0

    mm_before = matmul_gflops(args.samples, seconds)
    small_axis = symmetric_axis(1.0, args.small_resolution)
    _, small_wall, small_gflops, small_peak = engine_run(heads, planes, small_axis, batch)
    axis = symmetric_axis(1.0, args.resolution)
    losses, wall, gflops, peak = engine_run(heads, planes, axis, batch)
    mm_after = matmul_gflops(args.samples, seconds)
    mm = max(mm_before, mm_after)
    r = args.resolution
    picks = [(0, 0), (r // 2, r // 2), (r - 1, r // 3)]
    diff = max(
        check_points(heads[0], planes[0], axis, batch, losses[0], picks),
        check_points(heads[1], planes[1], axis, batch, losses[1], picks),
    )
    ratio = gflops / mm

    print(
        f"twin critic 2 x ({N_IN}-{HIDDEN}-{HIDDEN}-1), P = {n_params} per head, "
        f"{args.samples} samples, float64, torch {torch.__version__}, {args.threads} thread(s), "
        f"td_form {batch.td_form}"
    )
    print(f"{'what':<34} {'wall [s]':>9} {'GFLOP/s':>8} {'peak RSS [MB]':>14}")
    print(f"{'matmul (before / after)':<34} {'':>9} {mm_before:>4.1f}/{mm_after:<4.1f}")
    print(
        f"{f'engine {args.small_resolution} x {args.small_resolution} (2 heads)':<34} "
        f"{small_wall:>9.2f} {small_gflops:>8.1f} {small_peak:>14.0f}"
    )
    print(f"{f'engine {r} x {r} (2 heads)':<34} {wall:>9.2f} {gflops:>8.1f} {peak:>14.0f}")
    print(
        f"engine / matmul = {ratio:.2f} (need >= 0.5); peak RSS before the engine "
        f"{base:.0f} MB; grid losses vs a plain forward pass: {diff:.1e} relative"
    )
    print(
        json.dumps(
            {
                "resolution": r,
                "samples": args.samples,
                "threads": args.threads,
                "engine_seconds": round(wall, 3),
                "engine_gflops": round(gflops, 2),
                "matmul_gflops": round(mm, 2),
                "ratio": round(ratio, 3),
                "peak_mb": round(peak),
                "small_peak_mb": round(small_peak),
                "max_rel_diff": diff,
            }
        )
    )
    return 0 if ratio >= 0.5 and diff < 1e-10 else 1


if __name__ == "__main__":
    sys.exit(main())
