"""What a set of pipeline steps costs the default run: ``snakemake -j2 all`` on config.yaml with
and without them, back to back in fresh copies of the workflow, in one process.

    python benchmarks/pipeline_cost.py [--variant NAME:KEY=VALUE,KEY=VALUE ...] [--repeats 1]
                                       [--out DIR] [--nice -10]

Each variant is config.yaml with the dotted keys set (a YAML value each); the first variant is
the baseline. The default variants ask what the comparable landscapes and the TD spectrum cost:

* ``before``: ``comparable.enabled=false, diagnosis.enabled=false, diagnosis.batches=[own],
  td_spectrum.enabled=false`` (the default run before the comparable landscapes and the TD
  spectrum);
* ``comparable``: ``td_spectrum.enabled=false`` (with the comparable landscapes and diagnosis);
* ``default``: config.yaml as it is.

``--repeats`` runs the whole sequence that many times (ABCABC...), so that a drifting machine
load weighs on every variant alike. Per run it prints the wall time, the jobs run, the job CPU
summed over Snakemake's benchmark files, and the CPU of every rule absent from the baseline;
then each variant's median wall and CPU and their ratio to the baseline's.

numba caches the compiled kernels beside the installed package, so all copies share them: every
copy runs its ``kernel`` jobs, but only a first run on a fresh install compiles (run the
baseline once more first if the install is new). Stop other work on the machine while it runs.
"""

from __future__ import annotations

import argparse
import os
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
DEFAULT_VARIANTS = (
    "before:comparable.enabled=false,diagnosis.enabled=false,diagnosis.batches=[own],"
    "td_spectrum.enabled=false",
    "comparable:td_spectrum.enabled=false",
    "default:",
)


def parse_variant(text: str) -> tuple[str, dict]:
    """``NAME:KEY=VALUE,...`` -> (name, nested config overrides); a value is YAML."""
    name, _, sets = text.partition(":")
    if not name:
        raise SystemExit(f"variant {text!r}: give NAME:KEY=VALUE,...")
    overrides: dict = {}
    # split on commas outside brackets, so that a list value keeps its commas
    parts, depth, cur = [], 0, ""
    for ch in sets:
        depth += {"[": 1, "]": -1}.get(ch, 0)
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    if cur:
        parts.append(cur)
    for part in parts:
        key, eq, value = part.partition("=")
        if not eq:
            raise SystemExit(f"variant {name}: {part!r} is not KEY=VALUE")
        node = overrides
        *path, last = key.strip().split(".")
        for k in path:
            node = node.setdefault(k, {})
        node[last] = yaml.safe_load(value)
    return name, overrides


def copy_workflow(dest: Path, overrides: dict) -> Path:
    dest.mkdir(parents=True)
    shutil.copy(ROOT / "Snakefile", dest / "Snakefile")
    shutil.copytree(ROOT / "workflow", dest / "workflow")
    shutil.copy(ROOT / "config.yaml", dest / "config.yaml")
    (dest / "variant.yaml").write_text(yaml.safe_dump(overrides))
    return dest


def rule_cpu(results: Path) -> dict[str, float]:
    """rule -> CPU seconds summed over its jobs' benchmark files (results/benchmarks/{rule}/...)."""
    out: dict[str, float] = {}
    for p in (results / "benchmarks").rglob("*.tsv"):
        # results/benchmarks/{rule}/... per job, or results/benchmarks/{rule}.tsv for a lone job
        parts = p.relative_to(results / "benchmarks").parts
        rule = parts[0] if len(parts) > 1 else p.stem
        cpu = pd.read_csv(p, sep="\t")["cpu_time"].iloc[0]
        out[rule] = out.get(rule, 0.0) + (float(cpu) if pd.notna(cpu) else 0.0)
    return out


def run_variant(snakemake: str, dest: Path, nice: int) -> dict:
    cmd = [snakemake, "-j2", "all", "--configfile", "variant.yaml"]
    if nice:
        cmd = ["nice", "-n", str(nice), *cmd]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=dest, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"{dest.name} failed:\n{(proc.stdout + proc.stderr)[-4000:]}")
    cpu = rule_cpu(dest / "results")
    jobs = sum(1 for _ in (dest / "results" / "benchmarks").rglob("*.tsv"))
    return {"wall": wall, "cpu": sum(cpu.values()), "jobs": jobs, "rules": cpu}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--variant", action="append", help="NAME:KEY=VALUE,... (first: baseline)")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--out", type=Path, default=None, help="keep the copies here (default: temp)")
    ap.add_argument("--nice", type=int, default=0, help="nice value of the runs (root: < 0)")
    args = ap.parse_args()
    variants = [parse_variant(v) for v in (args.variant or DEFAULT_VARIANTS)]
    snakemake = shutil.which("snakemake")
    if snakemake is None:
        sys.exit("snakemake is not on PATH (pip install -e '.[workflow]')")
    base = args.out or Path(tempfile.mkdtemp(prefix="pipeline-cost-"))
    head = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
    ).stdout.strip()
    print(f"commit {head}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f} at start")
    runs: dict[str, list[dict]] = {name: [] for name, _ in variants}
    for r in range(args.repeats):
        for name, overrides in variants:
            dest = copy_workflow(base / f"{name}-{r}", overrides)
            load0 = os.getloadavg()[0]
            res = run_variant(snakemake, dest, args.nice)
            runs[name].append(res)
            print(
                f"{name} #{r}: wall {res['wall']:.0f} s, {res['jobs']} jobs, job CPU "
                f"{res['cpu']:.0f} s (load {load0:.2f} -> {os.getloadavg()[0]:.2f})",
                flush=True,
            )
    base_name = variants[0][0]
    base_rules = set().union(*(r["rules"] for r in runs[base_name]))
    b_wall = statistics.median(r["wall"] for r in runs[base_name])
    b_cpu = statistics.median(r["cpu"] for r in runs[base_name])
    print(
        f"\n| variant | wall (median) | vs {base_name} | job CPU | vs {base_name} | new rules' CPU |"
    )
    print("| --- | ---: | ---: | ---: | ---: | --- |")
    for name, _ in variants:
        wall = statistics.median(r["wall"] for r in runs[name])
        cpu = statistics.median(r["cpu"] for r in runs[name])
        new = {}
        for r in runs[name]:
            for rule, s in r["rules"].items():
                if rule not in base_rules:
                    new.setdefault(rule, []).append(s)
        extra = ", ".join(
            f"{rule} {statistics.median(v):.0f} s"
            for rule, v in sorted(new.items(), key=lambda kv: -statistics.median(kv[1]))
        )
        print(
            f"| {name} | {wall:.0f} s | {wall / b_wall:.2f}x | {cpu:.0f} s | {cpu / b_cpu:.2f}x "
            f"| {extra or '-'} |"
        )
    print(f"\ncopies in {base}")


if __name__ == "__main__":
    main()
