"""What running the workflow under SLURM costs: the small test config run locally (``snakemake
-j2``, the baseline) and then through the SLURM profile on a running cluster, in one process;
prints both wall times, their ratio, the number of SLURM jobs and, per SLURM job, the time SLURM
accounted for it beyond what the job's own rules took (Snakemake's benchmarks).

Variants, each from the committed profile: ``grouped`` (the profile as it is: executor
``slurm-groups``, a SLURM job's rules run side by side); with ``--before``, the same groups
through the upstream ``slurm`` executor with ``cores: 1`` (the profile before ``slurm-groups``:
a group's rules one after another, each a nested job step); with ``--ungrouped``, the profile
without its groups (one SLURM job per rule job).

    tests/slurm/cluster.sh start        # as root; or a site's cluster, with --account/--partition
    python benchmarks/slurm_overhead.py [--account ci] [--partition debug] [--init-seconds 5] [--max-seconds 5] [--before] [--ungrouped]
    tests/slurm/cluster.sh stop

Per job: overhead = SLURM's elapsed time of the job - the rule's benchmark seconds: the batch
script and the job's Snakemake (which parses the workflow and builds the job's DAG), with the
upstream executor a nested ``srun`` and Snakemake per rule as well. The rest of the wall time is
waiting: for a free core, and for the plugin's next status query (``--init-seconds``, the
plugin's default 40 s, then 10 s longer after every query that finds no job finished, up to
``--max-seconds`` with slurm-groups), which decides when a dependent job can be submitted.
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
EXECUTOR = "slurm-groups"
SUBMITTED = re.compile(r"has been submitted with SLURM jobid (\d+) \(log: .*?/slurm_logs/([^ )]+)")


def workdir(dest: Path, account: str, partition: str, variant: str = "grouped") -> Path:
    """The workflow and the small config in ``dest``, with the site profile of ``variant``."""
    dest.mkdir(parents=True)
    shutil.copy(ROOT / "Snakefile", dest / "Snakefile")
    shutil.copytree(ROOT / "workflow", dest / "workflow")
    shutil.copy(ROOT / "tests" / "data" / "config.small.yaml", dest / "config.yaml")
    profile = (ROOT / "workflow" / "profiles" / "slurm" / "config.yaml").read_text()
    site = profile.replace("# slurm_account: abc123", f"slurm_account: {account}").replace(
        "# slurm_partition: short", f"slurm_partition: {partition}"
    )
    settings = yaml.safe_load(site)
    if variant == "ungrouped":
        for key in ("groups", "group-components", "cores"):
            settings.pop(key, None)
    elif variant == "before":
        settings = {key.replace(f"{EXECUTOR}-", "slurm-"): value for key, value in settings.items()}
        settings.update(executor="slurm", cores=1)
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


def slurm_run(snakemake: str, dest: Path, args: argparse.Namespace, variant: str) -> dict:
    """Run the small config through the site profile of ``variant``; its figures."""
    slurm = workdir(dest, args.account, args.partition, variant)
    executor = yaml.safe_load((slurm / "site" / "config.yaml").read_text())["executor"]
    init = [f"--{executor}-init-seconds-before-status-checks", str(args.init_seconds)]
    if executor == EXECUTOR:
        init += [f"--{executor}-max-seconds-between-status-checks", str(args.max_seconds)]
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
        # above 1: a SLURM job ran several of its rules at once
        "rules_own_over_slurm_elapsed": round(own / sum(elapsed.values()), 2),
        "median_elapsed_per_job_s": statistics.median(elapsed.values()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--account", default="ci")
    ap.add_argument("--partition", default="debug")
    ap.add_argument("--init-seconds", type=int, default=5)
    ap.add_argument(
        "--max-seconds",
        type=int,
        default=5,
        help="slurm-groups' cap on the wait between status queries (the upstream executor: 180)",
    )
    ap.add_argument(
        "--before",
        action="store_true",
        help="also run the groups through the upstream slurm executor, one rule at a time",
    )
    ap.add_argument(
        "--ungrouped", action="store_true", help="also run the profile without its job groups"
    )
    args = ap.parse_args()
    snakemake = str(Path(sys.executable).with_name("snakemake"))
    with tempfile.TemporaryDirectory() as tmp:
        local = workdir(Path(tmp) / "local", args.account, args.partition)
        local_wall, _ = timed([snakemake, "-j2", "all"], local)
        report = {"local_wall_s": round(local_wall, 1)}
        variants = ["grouped"] + ["before"] * args.before + ["ungrouped"] * args.ungrouped
        for name in variants:
            got = slurm_run(snakemake, Path(tmp) / name, args, name)
            got["slurm_over_local"] = round(got["slurm_wall_s"] / local_wall, 2)
            report[name] = got
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
