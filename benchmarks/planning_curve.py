"""How planning the DAG grows with the number of seeds: ``snakemake -n all`` on the default
config with 10, 100, 1,000 (and 4,000, ``--sizes``) seeds, in a fresh copy of the workflow each
time, fine (a job per file) and in sweep mode (``--modes fine bundle``: sweep.bundle true);
prints per size the jobs planned, the wall and CPU time and the peak memory of the Snakemake
process (``/usr/bin/time -v``), and, unless ``--no-profile``, the share spent in the workflow's
own code (the Snakefile, the rules' input functions and config checks, and the package
functions they call), measured with cProfile in a second run of the same size.

    python benchmarks/planning_curve.py [--sizes 10 100 1000] [--modes fine bundle]
        [--stages before after] [--config config.yaml] [--no-profile] [--max-fine 1000]

Two stages (``--stages``). ``before``: a fresh directory, where the dry run plans the jobs up to
the representative checkpoint (fine: the training, evaluation, landscape and index jobs of every
seed and the tables; sweep mode: the training, evaluation and the choice only, since its
per-run files are planned after the choice). ``after``: the checkpoint done, every run trained,
evaluated and its representative choice written (empty stand-ins with ordered mtimes: the
seeds 0 and 1 are each system's representatives), so the dry run plans everything left, as a
run does once the choice is made: the per-run jobs and tables, and the representatives' fine
jobs and figures. Fine sizes above ``--max-fine`` seeds are skipped.
"""

from __future__ import annotations

import argparse
import json
import os
import pstats
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
JOB_TOTAL = re.compile(r"^total\s+(\d+)", re.M)


def workdir(dest: Path, config: Path, seeds: int, bundle: bool) -> Path:
    dest.mkdir(parents=True)
    shutil.copy(ROOT / "Snakefile", dest / "Snakefile")
    shutil.copytree(ROOT / "workflow", dest / "workflow")
    settings = yaml.safe_load(config.read_text())
    settings["seeds"] = list(range(seeds))
    settings["sweep"] = {"bundle": bundle}
    (dest / "config.yaml").write_text(yaml.safe_dump(settings, sort_keys=False))
    return dest


def choice_made(cwd: Path, seeds: int) -> None:
    """Stand-ins of everything before the representative choice, oldest first: the kernels,
    the runs, the evaluations, the choices (seed 0 converged, seed 1 failed, in every system)."""
    from snakemake.utils import validate

    from critic_landscape.files import layout
    from critic_landscape.settings.plan import Plan

    config = yaml.safe_load((cwd / "config.yaml").read_text())
    validate(config, str(ROOT / "workflow" / "schemas" / "config.schema.yaml"))
    plan = Plan.from_config(config)
    chosen = {"outcomes": {"converged": {"seed": 0}, "failed": {"seed": 1}}}
    groups = [
        [layout.KERNEL.format(shape=shape) for shape in plan.kernel_shapes],
        [f for system in plan.systems for f in plan.runs(system)],
        plan.all_evaluations(),
        plan.representative_files(),
    ]
    t = time.time() - 3600.0
    for rank, paths in enumerate(groups):
        for path in paths:
            target = cwd / path
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(json.dumps(chosen) if rank == 3 else "{}")
            os.utime(target, (t + 60 * rank, t + 60 * rank))


def dry_run(snakemake: str, cwd: Path, profile_to: Path | None = None) -> dict:
    """Wall and CPU seconds, peak RSS [MB] (``/usr/bin/time -v``) and output of
    ``snakemake -n all``."""
    cmd = [snakemake, "-n", "all"]
    if profile_to is not None:
        cmd = [sys.executable, "-m", "cProfile", "-o", str(profile_to), *cmd]
    timing = cwd / "time.txt"
    t0 = time.perf_counter()
    proc = subprocess.run(
        ["/usr/bin/time", "-v", "-o", str(timing), *cmd], cwd=cwd, capture_output=True, text=True
    )
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"snakemake -n failed in {cwd}:\n{(proc.stdout + proc.stderr)[-3000:]}")
    report = timing.read_text()

    def field(name: str) -> float:
        return float(re.search(rf"{re.escape(name)}: ([0-9.]+)", report).group(1))

    return {
        "wall_s": round(wall, 1),
        "cpu_s": round(field("User time (seconds)") + field("System time (seconds)"), 1),
        "peak_rss_mb": round(field("Maximum resident set size (kbytes)") / 1024),
        "output": proc.stdout + proc.stderr,
    }


def ours(filename: str) -> bool:
    """A frame of the workflow's own code: the Snakefile, a rule file, the package."""
    return filename.endswith((".smk", "Snakefile")) or "critic_landscape" in filename


def own_seconds(stats_path: Path) -> float:
    """Seconds spent in the workflow's own code and what it calls (expand, the settings
    checks): the cumulative time of each of its functions that no other of its functions
    called, plus the top-level statements of its files (their own time; their cumulative time
    holds Snakemake's parsing of the included rules)."""
    total = 0.0
    for (filename, _line, name), (_, _, own, cumulative, callers) in pstats.Stats(
        str(stats_path)
    ).stats.items():
        if not ours(filename):
            continue
        if name == "<module>":
            total += own
        elif not any(ours(caller[0]) and caller[2] != "<module>" for caller in callers):
            total += cumulative
    return total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10, 100, 1000])
    ap.add_argument("--modes", nargs="+", default=["fine", "bundle"], choices=["fine", "bundle"])
    ap.add_argument("--stages", nargs="+", default=["before", "after"], choices=["before", "after"])
    ap.add_argument("--config", type=Path, default=ROOT / "config.yaml")
    ap.add_argument("--no-profile", action="store_true", help="skip the cProfile runs")
    ap.add_argument("--max-fine", type=int, default=1000, help="largest fine size planned")
    args = ap.parse_args()
    snakemake = str(Path(sys.executable).with_name("snakemake"))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            for mode in args.modes:
                for stage in args.stages:
                    if mode == "fine" and n > args.max_fine:
                        print(
                            json.dumps({"seeds": n, "mode": mode, "stage": stage, "skipped": True})
                        )
                        continue
                    cwd = workdir(Path(tmp) / f"{mode}{n}{stage}", args.config, n, mode == "bundle")
                    if stage == "after":
                        choice_made(cwd, n)
                    measured = dry_run(snakemake, cwd)
                    found = JOB_TOTAL.findall(measured.pop("output"))
                    jobs = int(found[-1]) if found else 0
                    row = {"seeds": n, "mode": mode, "stage": stage, "jobs": jobs, **measured}
                    if not args.no_profile:
                        prof = Path(tmp) / f"{mode}{n}{stage}.prof"
                        shutil.rmtree(cwd / ".snakemake", ignore_errors=True)
                        dry_run(snakemake, cwd, prof)
                        total = pstats.Stats(str(prof)).total_tt
                        row["workflow_own_share"] = round(own_seconds(prof) / total, 3)
                    row["ms_per_job"] = round(1000 * row["wall_s"] / max(jobs, 1), 2)
                    rows.append(row)
                    print(json.dumps(row), flush=True)
                    shutil.rmtree(cwd, ignore_errors=True)
    print(table(rows))


def table(rows: list[dict]) -> str:
    """The rows as a Markdown table."""
    head = "| seeds | mode | stage | jobs planned | wall s | CPU s | peak RSS MB |"
    lines = [head, "| ---: | --- | --- | ---: | ---: | ---: | ---: |"]
    for r in rows:
        lines.append(
            f"| {r['seeds']:,} | {r['mode']} | {r['stage']} | {r['jobs']:,} | {r['wall_s']} "
            f"| {r['cpu_s']} | {r['peak_rss_mb']:,} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
