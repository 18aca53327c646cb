"""Training outcomes over seeds: success, trials to success, divergence, state limits, run time.

Trains each configuration below for seeds 0..9 (``--seeds``) with ``critic_landscape.train``,
two runs at a time (``--jobs``, as ``snakemake -j2`` would), and writes a markdown report:
one summary row per configuration and one row per run. docs/training.md quotes the numbers.

    python benchmarks/measure_training.py [--seeds 10] [--jobs 2] [--out FILE] [--only NAME ...]

The committed benchmarks/training_measurements.md ran every configuration:
``--only cartpole-paper cartpole-paper-K1 cartpole-paper-K5 cartpole-si_wang spacecraft-paper
spacecraft-rescale1.5 --json results.json``.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

# name -> (system, --set overrides, what it measures)
CONFIGS: dict[str, tuple[str, dict, str]] = {
    "cartpole-paper": ("cartpole", {}, "paper: lr 1e-2/1e-3, 30 + 30 epochs, 100 trials"),
    "cartpole-paper-K1": (
        "cartpole",
        {"critic_epochs": 1, "actor_epochs": 1},
        "paper rates, 1 + 1 epochs",
    ),
    "cartpole-paper-K5": (
        "cartpole",
        {"critic_epochs": 5, "actor_epochs": 5},
        "paper rates, 5 + 5 epochs",
    ),
    "cartpole-si_wang": ("cartpole", {"preset": "si_wang"}, "Si & Wang preset, stop at success"),
    "spacecraft-paper": ("spacecraft", {}, "paper: 300 episodes, 30 + 30 epochs"),
    "spacecraft-rescale1.5": (
        "spacecraft",
        {"critic_rescale_max": 1.5},
        "paper + Si & Wang critic rescaling (layer max abs w 1.5)",
    ),
}
DEFAULT = ["cartpole-paper", "cartpole-paper-K1", "cartpole-si_wang", "spacecraft-paper"]


def one_run(job: tuple[str, int]) -> dict:
    """Train one configuration and seed; return its outcome and timings."""
    import numpy as np

    from critic_landscape.config import resolve_settings
    from critic_landscape.training import train

    name, seed = job
    system, over, _ = CONFIGS[name]
    st = resolve_settings(system, overrides=over)
    t0, c0 = time.perf_counter(), time.process_time()
    ds = train(st, seed=seed, system=system)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    lengths = ds["episode_length"].values
    failed = ds["episode_failed"].values
    full = np.flatnonzero((lengths == st["max_steps"]) & (failed == 0))
    return {
        "config": name,
        "seed": seed,
        "episodes_run": int(ds.attrs["episodes_run"]),
        "success": int(ds.attrs["success"]),
        "first_success": int(full[0] + 1) if len(full) else None,
        "diverged": int(ds.attrs["diverged"]),
        "reason": ds.attrs["divergence_reason"],
        "final_failed": int(failed[-1]),
        "final_length": int(lengths[-1]),
        "failed_episodes": int(failed.sum()),
        "reinit": int(ds["episode_reinitialized"].values.sum()),
        "steps": int(lengths.sum()),
        "wall_s": wall,
        "cpu_s": cpu,
    }


def _fmt_opt(v) -> str:
    return "-" if v is None else str(v)


def report(results: list[dict], names: list[str], jobs: int, total_wall: float) -> str:
    import numpy as np

    lines = [
        "# Training measurements",
        "",
        f"`benchmarks/measure_training.py`, {jobs} runs in parallel, total wall time "
        f"{total_wall:.0f} s. Success: the final episode ran max_steps without failure. "
        "Times are per run (wall, and CPU of the run's process).",
        "",
        "| configuration | settings | runs | final episode balanced / full length | "
        "first full-length episode (median, range) | diverged | final episode hit a limit | "
        "steps per run (median) | wall s per run: median, max | CPU s per run: median |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name in names:
        rs = [r for r in results if r["config"] == name]
        if not rs:
            continue
        firsts = [r["first_success"] for r in rs if r["first_success"] is not None]
        first = f"{np.median(firsts):.0f} ({min(firsts)}-{max(firsts)})" if firsts else "-"
        lines.append(
            f"| {name} | {CONFIGS[name][2]} | {len(rs)} | {sum(r['success'] for r in rs)} | "
            f"{first} (in {len(firsts)} runs) | {sum(r['diverged'] for r in rs)} | "
            f"{sum(r['final_failed'] for r in rs)} | "
            f"{np.median([r['steps'] for r in rs]):,.0f} | "
            f"{np.median([r['wall_s'] for r in rs]):.1f}, {max(r['wall_s'] for r in rs):.1f} | "
            f"{np.median([r['cpu_s'] for r in rs]):.1f} |"
        )
    lines += [
        "",
        "## Runs",
        "",
        "| configuration | seed | episodes run | success | first full-length episode | "
        "diverged (reason) | final episode failed | final length | failed episodes | "
        "re-draws | steps | wall s | CPU s |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in sorted(results, key=lambda r: (names.index(r["config"]), r["seed"])):
        div = f"{r['diverged']} ({r['reason']})" if r["diverged"] else "0"
        lines.append(
            f"| {r['config']} | {r['seed']} | {r['episodes_run']} | {r['success']} | "
            f"{_fmt_opt(r['first_success'])} | {div} | {r['final_failed']} | "
            f"{r['final_length']} | {r['failed_episodes']} | {r['reinit']} | {r['steps']:,} | "
            f"{r['wall_s']:.1f} | {r['cpu_s']:.1f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", nargs="*", choices=sorted(CONFIGS), help=f"default: {DEFAULT}")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/training_measurements.md"))
    ap.add_argument("--json", type=Path, default=None, help="also write the raw results here")
    ap.add_argument("--from-json", type=Path, default=None, help="only rewrite the report")
    args = ap.parse_args(argv)
    names = args.only or DEFAULT
    if args.from_json:
        results = json.loads(args.from_json.read_text())
        names = [n for n in CONFIGS if any(r["config"] == n for r in results)]
        args.out.write_text(report(results, names, args.jobs, float("nan")))
        return 0
    jobs = [(name, seed) for name in names for seed in range(args.seeds)]
    t0 = time.perf_counter()
    results = []
    with mp.get_context("fork").Pool(args.jobs) as pool:
        for r in pool.imap_unordered(one_run, jobs):
            results.append(r)
            print(json.dumps(r), flush=True)
    text = report(results, names, args.jobs, time.perf_counter() - t0)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
