"""Training outcomes over seeds: success, trials to success, divergence, state limits, run time.

Trains each configuration below for seeds 0..9 (``--seeds``) with ``critic_landscape.train``,
two runs at a time (``--jobs``, as ``snakemake -j2`` would), and writes a markdown report:
one summary row per configuration and one row per run. docs/training.md quotes the numbers.

Per run it also measures what tells the critic update forms apart (docs/training.md, "Critic
update forms"): the largest critic weight, the frozen final policy's failure and J~_H
(critic_landscape.adhdp.evaluation), the critic-loss profile (per-episode mean E_c: its peak over
its final value, and whether it spikes mid-run, see :func:`loss_profile`) and the PCA plane of
the episode-end critic weights centred at the final ones, as the default landscape uses it
(explained variance of PC1 and PC2, and the grid half-extents with the default margin).

    python benchmarks/measure_training.py [--seeds 10] [--jobs 2] [--out FILE] [--only NAME ...]

The committed benchmarks/training_measurements.md ran every configuration (no ``--only``).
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

import numpy as np  # noqa: E402

# name -> (system, --set overrides, what it measures)
LITERAL = {"critic_update": "si2001"}
CONFIGS: dict[str, tuple[str, dict, str]] = {
    "cartpole-si2001-K1": (
        "cartpole",
        {**LITERAL, "critic_epochs": 1, "actor_epochs": 1},
        "paper rates, 1 + 1 epochs, literal update",
    ),
    "cartpole-si2001-K5": (
        "cartpole",
        {**LITERAL, "critic_epochs": 5, "actor_epochs": 5},
        "paper rates, 5 + 5 epochs, literal update",
    ),
    "cartpole-si_wang": ("cartpole", {"preset": "si_wang"}, "Si & Wang preset, stop at success"),
    "spacecraft-si2001-rescale1.5": (
        "spacecraft",
        {**LITERAL, "critic_rescale_max": 1.5},
        "paper + Si & Wang critic rescaling (layer max abs w 1.5), literal update",
    ),
}
# The critic update forms and the follow-up's stabilizers and target updates (ADHDP variants),
# the options on the forms where they apply.
FORMS = {
    "si2001": LITERAL,
    "residual": {"critic_update": "residual"},
    "td0": {"critic_update": "td0"},
}
for _form, _over in FORMS.items():
    CONFIGS[f"cartpole-{_form}"] = ("cartpole", _over, f"paper settings, critic_update {_form}")
    CONFIGS[f"spacecraft-{_form}"] = ("spacecraft", _over, f"paper settings, critic_update {_form}")
SPACECRAFT_OPTIONS = {
    "si2001-target-tau0.01": {**LITERAL, "target_critic_tau": 0.01},
    "si2001-target-every100": {**LITERAL, "target_critic_every": 100},
    "si2001-clip1": {**LITERAL, "critic_grad_clip": 1.0},
    "si2001-decay1e-3": {**LITERAL, "critic_weight_decay": 1e-3},
    "td0-target-tau0.01": {"critic_update": "td0", "target_critic_tau": 0.01},
    "td0-target-every100": {"critic_update": "td0", "target_critic_every": 100},
    "td0-clip1": {"critic_update": "td0", "critic_grad_clip": 1.0},
    "td0-clip0.01": {"critic_update": "td0", "critic_grad_clip": 0.01},
    "residual-clip1": {"critic_update": "residual", "critic_grad_clip": 1.0},
    "residual-clip0.01": {"critic_update": "residual", "critic_grad_clip": 0.01},
    "residual-decay1e-3": {"critic_update": "residual", "critic_weight_decay": 1e-3},
}
for _name, _over in SPACECRAFT_OPTIONS.items():
    CONFIGS[f"spacecraft-{_name}"] = (
        "spacecraft",
        _over,
        "paper settings, " + ", ".join(f"{k} {v}" for k, v in _over.items()),
    )
FORM_CONFIGS = [f"{s}-{f}" for s in ("cartpole", "spacecraft") for f in FORMS] + [
    f"spacecraft-{n}" for n in SPACECRAFT_OPTIONS
]


def loss_profile(loss: np.ndarray, step_episode: np.ndarray) -> dict:
    """Per-episode mean critic loss: peak / final, peak / start, and whether it peaks mid-run.

    Mid-run peak: the largest episode mean lies in the middle 80 % of the episodes and is at
    least twice both the median of the first 10 % and the median of the last 10 % (the
    paper's spacecraft loss: low early, high mid-training, low again at the end).
    """
    import numpy as np

    eps = np.unique(step_episode)
    means = np.array([np.mean(loss[step_episode == e], dtype=np.float64) for e in eps])
    n = len(means)
    k = max(1, n // 10)
    head, tail = float(np.median(means[:k])), float(np.median(means[-k:]))
    i = int(np.argmax(means))
    peak = float(means[i])
    return {
        "loss_peak_over_final": peak / means[-1] if means[-1] > 0 else float("inf"),
        "loss_peak_over_start": peak / head if head > 0 else float("inf"),
        "loss_peak_episode": int(eps[i]),
        "loss_spike": bool(n > 2 * k and k <= i < n - k and peak >= 2 * max(head, tail)),
    }


def landscape_plane(ds) -> dict:
    """PC1, PC2 explained variance and grid half-extents of the final-episode PCA plane."""
    import numpy as np

    from critic_landscape.landscape import grid_half_extents
    from critic_landscape.landscape.projection import pca_plane, project

    w = ds["critic_weights"].values
    if len(w) < 3 or not np.all(np.isfinite(w)):
        return {"pc1": None, "pc2": None, "half_extent": None}
    plane = pca_plane(w, w[-1])
    a, b, _ = project(plane, w)
    evr = plane.explained_variance_ratio
    return {
        "pc1": float(evr[0]),
        "pc2": float(evr[1]),
        "half_extent": [float(h) for h in grid_half_extents(a, b)],
    }


def one_run(job: tuple[str, int]) -> dict:
    """Train one configuration and seed; return its outcome and timings."""
    import numpy as np

    from critic_landscape.adhdp.training import train
    from critic_landscape.settings.adhdp import resolve_settings

    name, seed = job
    system, over, _ = CONFIGS[name]
    st = resolve_settings(system, overrides=over)
    t0, c0 = time.perf_counter(), time.process_time()
    ds = train(st, seed=seed, system=system)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    lengths = ds["episode_length"].values
    failed = ds["episode_failed"].values
    full = np.flatnonzero((lengths == st["max_steps"]) & (failed == 0))
    extra = {}
    if name in FORM_CONFIGS:
        from critic_landscape.adhdp.evaluation import evaluate_run

        ev = evaluate_run(ds)
        extra = {
            "critic_max_abs_w": float(np.nanmax(np.abs(ds["critic_weights"].values))),
            # how far the critic moved from its initial weights, relative to their norm
            "critic_moved": float(
                np.linalg.norm(
                    ds["critic_weights"].values[-1] - ds["critic_weights_initial"].values
                )
                / np.linalg.norm(ds["critic_weights_initial"].values)
            ),
            "eval_failed": int(ev["failed"]),
            "eval_steps": int(ev["steps"]),
            "normalized_cost": float(ev["normalized_cost"]),
            **loss_profile(ds["critic_loss"].values, ds["step_episode"].values),
            **landscape_plane(ds),
        }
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
        **extra,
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
    form_names = [n for n in names if n in FORM_CONFIGS]
    if form_names:
        lines += ["", *forms_table(results, form_names)]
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


def _med_range(values: list[float], fmt: str) -> str:
    import numpy as np

    if not values:
        return "-"
    return f"{np.median(values):{fmt}} ({min(values):{fmt}}-{max(values):{fmt}})"


def forms_table(results: list[dict], names: list[str]) -> list[str]:
    """The critic update forms and options: one row per configuration (docs/training.md)."""
    import numpy as np

    lines = [
        "## Critic update forms, target critics and stabilizers",
        "",
        "Median (range) over the seeds. Frozen policy: the final actor rolled out without "
        "learning for eval_horizon steps. Loss: per-episode mean critic loss E_c; mid-run peak: "
        "its maximum lies in the middle 80 % of the episodes and is at least twice the median "
        "of both the first and the last 10 %. Critic moved: |w_final - w_initial| / "
        "|w_initial|. PCA: the plane of the episode-end critic weights "
        "centred at the final ones (the default landscape's), with its grid half-extent "
        "(margin 0.25, longest axis).",
        "",
        "| configuration | runs | diverged | episodes run | final episode steps | "
        "frozen policy fails | J~_H | critic max abs w | critic moved | loss peak / final | "
        "mid-run loss peak | PC1 + PC2 | grid half-extent |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name in names:
        rs = [r for r in results if r["config"] == name]
        if not rs:
            continue
        pcs = [(r["pc1"], r["pc2"]) for r in rs if r.get("pc1") is not None]
        pc = (
            f"{np.median([a for a, _ in pcs]):.1%} + {np.median([b for _, b in pcs]):.1%}"
            if pcs
            else "-"
        )
        ext = [max(r["half_extent"]) for r in rs if r.get("half_extent")]
        lines.append(
            f"| {name} | {len(rs)} | {sum(r['diverged'] for r in rs)} | "
            f"{_med_range([r['episodes_run'] for r in rs], '.0f')} | "
            f"{_med_range([r['final_length'] for r in rs], '.0f')} | "
            f"{sum(r['eval_failed'] for r in rs)} | "
            f"{_med_range([r['normalized_cost'] for r in rs], '.3f')} | "
            f"{_med_range([r['critic_max_abs_w'] for r in rs], '.2g')} | "
            f"{_med_range([r['critic_moved'] for r in rs], '.2g')} | "
            f"{_med_range([r['loss_peak_over_final'] for r in rs], '.3g')} | "
            f"{sum(r['loss_spike'] for r in rs)} | {pc} | {_med_range(ext, '.2g')} |"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", nargs="*", choices=sorted(CONFIGS), help="default: all")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/training_measurements.md"))
    ap.add_argument("--json", type=Path, default=None, help="also write the raw results here")
    ap.add_argument("--from-json", type=Path, default=None, help="only rewrite the report")
    args = ap.parse_args(argv)
    names = args.only or list(CONFIGS)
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
