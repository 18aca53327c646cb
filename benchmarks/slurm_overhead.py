"""What running the workflow under SLURM costs per job: the small test config run locally
(``snakemake -j2``, the baseline) and then through the SLURM profile on a running cluster, in
one process; prints both wall times, their ratio and, per SLURM job, the time SLURM accounted
for it beyond what the job's own rule took (Snakemake's benchmark of it).

    sudo tests/slurm/cluster.sh start        # or a site's cluster, with --account/--partition
    python benchmarks/slurm_overhead.py [--account ci] [--partition debug] [--init-seconds 5]
    sudo tests/slurm/cluster.sh stop

Per job: overhead = SLURM's elapsed time of the job - the rule's benchmark seconds: sbatch's
batch script, the executor plugin's job-step Snakemake (which parses the workflow and builds
the job's DAG) and the nested ``srun``. The rest of the wall time is waiting: for a free core,
and for the plugin's next status query (``--init-seconds``, the plugin's default 40 s, then
growing intervals), which decides when a dependent job can be submitted.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
SUBMITTED = re.compile(r"has been submitted with SLURM jobid (\d+) \(log: .*?/slurm_logs/([^ )]+)")


def workdir(dest: Path, account: str, partition: str) -> Path:
    dest.mkdir(parents=True)
    shutil.copy(ROOT / "Snakefile", dest / "Snakefile")
    shutil.copytree(ROOT / "workflow", dest / "workflow")
    shutil.copy(ROOT / "tests" / "data" / "config.small.yaml", dest / "config.yaml")
    profile = (ROOT / "workflow" / "profiles" / "slurm" / "config.yaml").read_text()
    (dest / "site").mkdir()
    (dest / "site" / "config.yaml").write_text(
        profile.replace("# slurm_account: abc123", f"slurm_account: {account}").replace(
            "# slurm_partition: short", f"slurm_partition: {partition}"
        )
    )
    return dest


def timed(cmd: list[str], cwd: Path) -> tuple[float, str]:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"{' '.join(cmd[:3])} failed:\n{(proc.stdout + proc.stderr)[-3000:]}")
    return wall, proc.stdout + proc.stderr


def rule_seconds(results: Path) -> dict[str, float]:
    """benchmark path (under results/benchmarks, no suffix) -> the rule's seconds."""
    bench = results / "benchmarks"
    return {
        str(p.relative_to(bench).with_suffix("")): float(pd.read_csv(p, sep="\t")["s"].iloc[0])
        for p in bench.rglob("*.tsv")
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--account", default="ci")
    ap.add_argument("--partition", default="debug")
    ap.add_argument("--init-seconds", type=int, default=5)
    args = ap.parse_args()
    snakemake = str(Path(sys.executable).with_name("snakemake"))
    with tempfile.TemporaryDirectory() as tmp:
        local = workdir(Path(tmp) / "local", args.account, args.partition)
        local_wall, _ = timed([snakemake, "-j2", "all"], local)
        slurm = workdir(Path(tmp) / "slurm", args.account, args.partition)
        init = ["--slurm-init-seconds-before-status-checks", str(args.init_seconds)]
        slurm_wall, out = timed([snakemake, "--profile", "site", "all", *init], slurm)
        jobs = dict(SUBMITTED.findall(out))
        acct = subprocess.run(
            ["sacct", "-X", "-n", "--parsable2", "-j", ",".join(jobs)]
            + ["--format=JobIDRaw,ElapsedRaw"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split()
        elapsed = {row.split("|")[0]: int(row.split("|")[1]) for row in acct}
        own = sum(rule_seconds(slurm / "results").values())
    n = len(jobs)
    overhead = (sum(elapsed.values()) - own) / n
    print(
        json.dumps(
            {
                "jobs": n,
                "local_wall_s": round(local_wall, 1),
                "slurm_wall_s": round(slurm_wall, 1),
                "slurm_over_local": round(slurm_wall / local_wall, 2),
                "rules_own_s": round(own, 1),
                "slurm_elapsed_s": sum(elapsed.values()),
                "overhead_per_job_s": round(overhead, 2),
                "median_elapsed_per_job_s": statistics.median(elapsed.values()),
                "wall_per_job_s": round(slurm_wall / n, 2),
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
