"""How planning the DAG grows with the number of seeds: ``snakemake -n all`` on the default
config with 10, 100, 1,000 (and, with ``--max 4000``, 4,000) seeds, in a fresh copy of the
workflow each time; prints per size the jobs planned, the wall time, the peak memory (RSS of
the Snakemake process) and the share spent in the workflow's own code (the Snakefile, the
rules' input functions and config checks, and the package functions they call), measured with
cProfile in a second run of the same size.

    python benchmarks/planning_curve.py [--sizes 10 100 1000] [--config config.yaml] [--no-profile]

A dry run plans the jobs before the representative checkpoint (the training, evaluation,
landscape and index jobs of every seed and the tables); the figures of the representative runs
are planned after it has run, and are a fixed number of jobs whatever the seed count.
"""

from __future__ import annotations

import argparse
import json
import pstats
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
JOB_TOTAL = re.compile(r"^total\s+(\d+)", re.M)


def workdir(dest: Path, config: Path, seeds: int) -> Path:
    dest.mkdir(parents=True)
    shutil.copy(ROOT / "Snakefile", dest / "Snakefile")
    shutil.copytree(ROOT / "workflow", dest / "workflow")
    settings = yaml.safe_load(config.read_text())
    settings["seeds"] = list(range(seeds))
    (dest / "config.yaml").write_text(yaml.safe_dump(settings, sort_keys=False))
    return dest


def dry_run(snakemake: str, cwd: Path, profile_to: Path | None = None) -> tuple[float, int, str]:
    """(wall s, peak RSS of the child in MB, output) of ``snakemake -n all``."""
    cmd = [snakemake, "-n", "all"]
    if profile_to is not None:
        cmd = [sys.executable, "-m", "cProfile", "-o", str(profile_to), *cmd]
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    if proc.returncode != 0:
        sys.exit(f"snakemake -n failed in {cwd}:\n{(proc.stdout + proc.stderr)[-3000:]}")
    # ru_maxrss of the children is the largest so far: report it only when it grew
    return wall, max(peak, before) // 1024, proc.stdout + proc.stderr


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
    ap.add_argument("--config", type=Path, default=ROOT / "config.yaml")
    ap.add_argument("--no-profile", action="store_true", help="skip the cProfile runs")
    args = ap.parse_args()
    snakemake = str(Path(sys.executable).with_name("snakemake"))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            cwd = workdir(Path(tmp) / f"seeds{n}", args.config, n)
            wall, peak_mb, out = dry_run(snakemake, cwd)
            jobs = int(JOB_TOTAL.findall(out)[-1]) if JOB_TOTAL.findall(out) else -1
            row = {"seeds": n, "jobs": jobs, "wall_s": round(wall, 1), "peak_rss_mb": peak_mb}
            if not args.no_profile:
                prof = Path(tmp) / f"seeds{n}.prof"
                shutil.rmtree(cwd / ".snakemake", ignore_errors=True)
                dry_run(snakemake, cwd, prof)
                total = pstats.Stats(str(prof)).total_tt
                own = own_seconds(prof)
                row["workflow_own_share"] = round(own / total, 3)
            row["ms_per_job"] = round(1000 * wall / max(jobs, 1), 2)
            rows.append(row)
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
