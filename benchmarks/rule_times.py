"""Per-rule wall time of a pipeline run and the share of it that is start-up.

Reads Snakemake's benchmark files (``results/benchmarks/{rule}/...tsv``, one per job: the
column ``s`` is the job's wall time) and prints, per rule, the jobs, their mean and median wall
time, and the job's start-up: the wall time of a fresh interpreter that does only what the
rule's script does before its work (Snakemake's script preamble, the script's own imports),
timed here, median of five (measured apart from the jobs, so a share is approximate, and
shown at most 100 %). Given a second benchmark folder (a baseline run, e.g. of the code
before a change, on the same machine), it prints each rule's ratio of mean wall times.

    python benchmarks/rule_times.py results/benchmarks [--baseline OTHER/results/benchmarks]
"""

from __future__ import annotations

import argparse
import ast
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / "workflow" / "scripts"


def job_times(folder: Path) -> dict[str, list[float]]:
    """Wall seconds (column ``s``) of every job, by rule (the first folder below ``folder``)."""
    out: dict[str, list[float]] = {}
    for tsv in sorted(folder.rglob("*.tsv")):
        lines = tsv.read_text().splitlines()
        if len(lines) < 2:
            continue
        header, row = lines[0].split("\t"), lines[-1].split("\t")
        # a rule with wildcards has a folder of files, one without a single {rule}.tsv
        rule = tsv.relative_to(folder).parts[0].removesuffix(".tsv")
        out.setdefault(rule, []).append(float(row[header.index("s")]))
    return out


def startup_code(rule: str) -> str | None:
    """What the rule's script runs before its work: the preamble's and the script's imports."""
    script = SCRIPTS / f"{rule}.py"
    if not script.exists():
        return None
    lines = ["import sys", f"sys.path.insert(0, {str(SCRIPTS)!r})", "import snakemake.script"]
    for node in ast.walk(ast.parse(script.read_text())):
        if isinstance(node, ast.Import | ast.ImportFrom):
            lines.append(ast.unparse(node))
    return "\n".join(lines)


def startup_seconds(code: str, repeats: int = 5) -> float:
    """Median wall seconds of ``python -c code`` in a fresh interpreter."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("benchmarks", type=Path, help="a run's results/benchmarks folder")
    parser.add_argument("--baseline", type=Path, help="another run's benchmarks, for ratios")
    args = parser.parse_args()
    runs = job_times(args.benchmarks)
    base = job_times(args.baseline) if args.baseline else {}
    head = f"{'rule':16s} {'jobs':>5s} {'mean s':>8s} {'median s':>9s} {'start-up s':>10s} {'share':>6s}"
    if base:
        head += f" {'baseline mean s':>16s} {'ratio':>6s}"
    print(head)
    total = total_base = 0.0
    for rule in sorted(runs, key=lambda r: -sum(runs[r])):
        t = runs[rule]
        mean = statistics.mean(t)
        code = startup_code(rule)
        startup = startup_seconds(code) if code else float("nan")
        line = (
            f"{rule:16s} {len(t):5d} {mean:8.2f} {statistics.median(t):9.2f} "
            f"{startup:10.2f} {min(startup / mean, 1.0):6.0%}"
        )
        total += sum(t)
        if base:
            b = base.get(rule)
            if b:
                total_base += sum(b)
                line += f" {statistics.mean(b):16.2f} {mean / statistics.mean(b):6.2f}"
            else:
                line += f" {'(no file)':>16s} {'':>6s}"
        print(line)
    print(f"job wall time summed over all jobs: {total:.0f} s", end="")
    if base:
        print(f"; baseline (rules with files in both): {total_base:.0f} s", end="")
    print()


if __name__ == "__main__":
    main()
