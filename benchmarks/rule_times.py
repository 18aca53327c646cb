"""Per-rule wall time of a pipeline run and the share of it that is start-up; per job, its CPU
split into start-up, numba compilation and the rest.

Reads Snakemake's benchmark files (``results/benchmarks/{rule}/...tsv``, one per job: the
column ``s`` is the job's wall time) and prints, per rule, the jobs, their mean and median wall
time, and the job's start-up: the wall time of a fresh interpreter that does only what the
rule's script does before its work (Snakemake's script preamble, the script's own imports),
timed here, median of five (measured apart from the jobs, so a share is approximate, and
shown at most 100 %). Given a second benchmark folder (a baseline run, e.g. of the code
before a change, on the same machine), it prints each rule's ratio of mean wall times.

    python benchmarks/rule_times.py results/benchmarks [--baseline OTHER/results/benchmarks]

Snakemake's ``cpu_time`` column is the job's CPU at its last sample (every 0.5 s for the first
15 s, every 30 s after): what the job spends after that sample is left out, up to 30 s of a long
job's wall time (docs/benchmarks.md B25). To measure a job's CPU and split it,
keep the scripts Snakemake runs (``snakemake --skip-script-cleanup ...`` on a finished run's
copy, ``--forcerun RULE`` with a target of that rule; they land in ``.snakemake/scripts/`` as
``tmpXXXX.{rule}.py``; rename them at will) and give the folder:

    python benchmarks/rule_times.py --scripts COPY/.snakemake/scripts --workdir COPY

Each script is run from ``COPY`` (it rewrites that job's outputs there, atomically, with the
same bytes), CPU seconds (user + sys) of each run: the job with an empty numba cache
(``NUMBA_CACHE_DIR``: what a fresh clone's first job of the rule pays), the job again on the
cache that run filled (warm), and a fresh interpreter importing every module the warm job had
imported by its end, nothing else (start-up: the interpreter, Snakemake's preamble, the imports,
lazy ones included). Compilation = cold - warm; the rest = warm - start-up (the work and the
file I/O; the MB the job wrote are shown beside it).
"""

from __future__ import annotations

import argparse
import ast
import os
import resource
import statistics
import subprocess
import sys
import tempfile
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


def child_cpu(cmd: list[str], cwd: Path, env: dict[str, str]) -> tuple[float, float]:
    """(CPU seconds, user + sys; MB written) of ``cmd`` run to its end in a child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, cwd=cwd, env=env, check=True, capture_output=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, (after.ru_oublock - before.ru_oublock) * 512 / 1e6


# Run a kept script as Snakemake does, then list the modules it had imported.
RUN_AND_LIST = (
    "import runpy, sys\n"
    "runpy.run_path({script!r}, run_name='__main__')\n"
    "open({out!r}, 'w').write('\\n'.join(sorted(sys.modules)))\n"
)


def import_code(modules: Path) -> str:
    """Code importing each module of the list (one a line) that a fresh interpreter can."""
    names = [m for m in modules.read_text().split() if m not in ("__main__", "_common")]
    lines = ["import importlib", f"for name in {names!r}:", "    try:"]
    lines += ["        importlib.import_module(name)", "    except Exception:", "        pass"]
    return "\n".join(lines)


def split_scripts(folder: Path, workdir: Path) -> None:
    """Print each kept script's CPU: start-up, numba compilation (cold - warm), the rest."""
    print(
        f"{'script':34s} {'cold s':>7s} {'warm s':>7s} {'start-up':>9s} {'compile':>8s} "
        f"{'rest':>6s} {'written MB':>10s}"
    )
    for script in sorted(folder.glob("*.py")):
        with tempfile.TemporaryDirectory(prefix="numba-cold-") as cache:
            env = {**os.environ, "NUMBA_CACHE_DIR": cache}
            modules = Path(cache) / "modules.txt"
            cold, _ = child_cpu([sys.executable, str(script)], workdir, env)
            warm, mb = child_cpu(
                [sys.executable, "-c", RUN_AND_LIST.format(script=str(script), out=str(modules))],
                workdir,
                env,
            )
            start = child_cpu([sys.executable, "-c", import_code(modules)], workdir, env)[0]
        print(
            f"{script.stem:34s} {cold:7.2f} {warm:7.2f} {start:9.2f} {cold - warm:8.2f} "
            f"{warm - start:6.2f} {mb:10.1f}",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("benchmarks", type=Path, nargs="?", help="a run's results/benchmarks")
    parser.add_argument("--baseline", type=Path, help="another run's benchmarks, for ratios")
    parser.add_argument("--scripts", type=Path, help="kept Snakemake scripts: split their CPU")
    parser.add_argument("--workdir", type=Path, help="the run copy the scripts belong to")
    args = parser.parse_args()
    if args.scripts:
        if not args.workdir:
            parser.error("--scripts needs --workdir (the run copy they were kept from)")
        split_scripts(args.scripts, args.workdir)
        return
    if not args.benchmarks:
        parser.error("give a results/benchmarks folder, or --scripts")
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
