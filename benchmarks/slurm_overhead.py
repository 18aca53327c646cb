"""What running the workflow under SLURM costs per job: the small test config run locally
(``snakemake -j2``, the baseline) and then through the SLURM profile on a running cluster, in
one process; prints both wall times, their ratio, the number of SLURM jobs and, per SLURM job,
the time SLURM accounted for it beyond what the job's own rules took (Snakemake's benchmarks).
With ``--ungrouped`` it also runs the profile without its job groups (one SLURM job per rule
job, as before the groups), so that both counts and ratios come from one process.

    sudo tests/slurm/cluster.sh start        # or a site's cluster, with --account/--partition
    python benchmarks/slurm_overhead.py [--account ci] [--partition debug] [--init-seconds 5] [--ungrouped]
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
import yaml

ROOT = Path(__file__).resolve().parents[1]
SUBMITTED = re.compile(r"has been submitted with SLURM jobid (\d+) \(log: .*?/slurm_logs/([^ )]+)")


def workdir(dest: Path, account: str, partition: str, grouped: bool = True) -> Path:
    dest.mkdir(parents=True)
    shutil.copy(ROOT / "Snakefile", dest / "Snakefile")
    shutil.copytree(ROOT / "workflow", dest / "workflow")
    shutil.copy(ROOT / "tests" / "data" / "config.small.yaml", dest / "config.yaml")
    profile = (ROOT / "workflow" / "profiles" / "slurm" / "config.yaml").read_text()
    site = profile.replace("# slurm_account: abc123", f"slurm_account: {account}").replace(
        "# slurm_partition: short", f"slurm_partition: {partition}"
    )
    if not grouped:
        settings = yaml.safe_load(site)
        for key in ("groups", "group-components", "cores"):
            settings.pop(key, None)
        site = yaml.safe_dump(settings, sort_keys=False)
    (dest / "site").mkdir()
    (dest / "site" / "config.yaml").write_text(site)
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


def slurm_run(snakemake: str, dest: Path, args: argparse.Namespace, grouped: bool) -> dict:
    """Run the small config through the (grouped or ungrouped) site profile; its figures."""
    slurm = workdir(dest, args.account, args.partition, grouped)
    init = ["--slurm-init-seconds-before-status-checks", str(args.init_seconds)]
    wall, out = timed([snakemake, "--profile", "site", "all", *init], slurm)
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
    return {
        "sbatch_jobs": n,
        "slurm_wall_s": round(wall, 1),
        "rules_own_s": round(own, 1),
        "slurm_elapsed_s": sum(elapsed.values()),
        "overhead_per_job_s": round((sum(elapsed.values()) - own) / n, 2),
        "median_elapsed_per_job_s": statistics.median(elapsed.values()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--account", default="ci")
    ap.add_argument("--partition", default="debug")
    ap.add_argument("--init-seconds", type=int, default=5)
    ap.add_argument(
        "--ungrouped", action="store_true", help="also run the profile without its job groups"
    )
    args = ap.parse_args()
    snakemake = str(Path(sys.executable).with_name("snakemake"))
    with tempfile.TemporaryDirectory() as tmp:
        local = workdir(Path(tmp) / "local", args.account, args.partition)
        local_wall, _ = timed([snakemake, "-j2", "all"], local)
        report = {"local_wall_s": round(local_wall, 1)}
        variants = {"grouped": True, **({"ungrouped": False} if args.ungrouped else {})}
        for name, grouped in variants.items():
            got = slurm_run(snakemake, Path(tmp) / name, args, grouped)
            got["slurm_over_local"] = round(got["slurm_wall_s"] / local_wall, 2)
            report[name] = got
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
