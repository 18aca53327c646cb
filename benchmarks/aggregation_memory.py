"""Peak memory and time of the across-run jobs at 10, 100 and 1,000 seeds.

The tree is synthetic: a finished run's per-run outputs (``--source``, a ``results/`` folder of
``snakemake all``) copied under new seed numbers, seed ``k`` of the new tree being source seed
``k mod n`` of each system (n = the seeds the source has). JSON files are rewritten with their
new seed (the jobs join evaluations and indices on system and seed); NetCDF files are hard
links (the jobs only read them). So the numbers measure how a job grows with the count of runs,
not with new outcomes: the outcome mix of the source repeats.

Each job is the package function its rule's thin script (workflow/scripts/*.py) calls, with the
rule's parameters from ``config.yaml``, run in a fresh interpreter per (job, N); peak RSS is that
child's ``ru_maxrss`` (os.wait4), CPU its user + system time. A job over ``--timeout`` seconds
is stopped and shown as such, with its peak RSS until then (VmHWM) and its CPU seconds.

    python benchmarks/aggregation_memory.py --source /work/before/results --out /tmp/aggmem \
        --seeds 10 100 1000
    python benchmarks/aggregation_memory.py ... --jobs stats diagnosis --keep-outputs

Outputs of each (job, N) are written under ``OUT/outputs/N/JOB`` (kept with --keep-outputs, so
two versions of the code can be compared byte for byte with cmp).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import netCDF4
import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
SEED_FILE = re.compile(r"^(?P<kind>[a-z_]+)/(?P<system>[A-Za-z0-9_]+)/seed(?P<seed>\d+)(?P<rest>(\.|/).*)$")  # fmt: skip
# per-run outputs the across-run jobs read
# NetCDF files the jobs join on their seed attribute: copied with the new seed (the others are
# hard links)
SEED_ATTR = ("truth", "closed_loop")
KINDS = ("evaluation", "indices", "indices_matched", "indices_probe", "curvature", "runs", "td_spectrum", "truth", "closed_loop")  # fmt: skip
JOBS = (
    "representative",
    "aggregate",
    "stats",
    "curvature_table",
    "diagnosis",
    "td_spectrum_stats",
    "paper_match",
    "plot_probe",
    "truth_summary",
    "truth_table",
)


def config() -> dict[str, Any]:
    return yaml.safe_load((ROOT / "config.yaml").read_text())


def source_seeds(source: Path) -> dict[str, list[int]]:
    """system -> the seeds with an evaluation JSON in the source tree."""
    out: dict[str, list[int]] = {}
    for path in sorted((source / "evaluation").glob("*/seed*.json")):
        out.setdefault(path.parent.name, []).append(int(path.stem[4:]))
    return {s: sorted(v) for s, v in out.items()}


def build_tree(source: Path, dest: Path, n: int) -> None:
    """``dest`` (a results/ folder) with ``n`` seeds per system made from ``source``'s."""
    if (dest / ".complete").exists():
        return
    seeds = source_seeds(source)
    files: dict[tuple[str, str, int], list[tuple[Path, str]]] = {}
    for kind in KINDS:
        for path in (source / kind).rglob("*"):
            if not path.is_file():
                continue
            m = SEED_FILE.match(str(path.relative_to(source)))
            if m:
                key = (m["kind"], m["system"], int(m["seed"]))
                files.setdefault(key, []).append((path, m["rest"]))
    # the truth jobs read the first ADHDP system's summary batch (truth_inputs): only those
    # files are copied, the others would be GB of copies no job reads
    truth_system = next(iter(sorted({s for k, s, _ in files if k == "truth"})), None)
    truth_rest = f"/{truth_batch(config()['truth']['batches'])}.nc"
    for (kind, system, seed), entries in files.items():
        have = seeds.get(system, [])
        if seed not in have:
            continue
        for new in range(seed_index(have, seed), n, len(have)):
            for path, rest in entries:
                target = dest / kind / system / f"seed{new}{rest}"
                if target.exists():  # a tree left half-made by a stopped build
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                if path.suffix == ".json":
                    record = json.loads(path.read_text())
                    if isinstance(record, dict) and "seed" in record:
                        record["seed"] = new
                    tmp = target.with_name(target.name + ".part")
                    tmp.write_text(json.dumps(record))
                    tmp.replace(target)
                elif kind in SEED_ATTR:
                    if kind == "truth" and (system != truth_system or rest != truth_rest):
                        continue
                    tmp = target.with_name(target.name + ".part")
                    shutil.copyfile(path, tmp)
                    with netCDF4.Dataset(tmp, "r+") as nc:
                        nc.setncattr("seed", np.int64(new))
                    tmp.replace(target)
                else:
                    os.link(path, target)
    for extra in ("probes",):
        if (source / extra).exists() and not (dest / extra).exists():
            shutil.copytree(source / extra, dest / extra, copy_function=os.link)
    (dest / ".complete").write_text(str(n))


def seed_index(have: list[int], seed: int) -> int:
    return have.index(seed)


def inputs(tree: Path, n: int, cfg: dict[str, Any]) -> dict[str, Any]:
    """The input lists of the rules (workflow/rules/common.smk), over the systems the tree has."""
    systems = [s for s in cfg["systems"] if (tree / "evaluation" / s).exists()]
    adhdp = [s for s in systems if (tree / "td_spectrum" / s).exists() or (tree / "curvature" / s).exists()]  # fmt: skip
    seeds = range(n)
    projections = list(cfg["projections"])
    episodes = [str(e) for e in cfg["snapshots"]]

    def existing(pattern: str, **lists: Any) -> list[str]:
        paths = [
            str(tree / pattern.format(**dict(zip(lists, combo, strict=True))))
            for combo in product(*lists.values())
        ]
        return [p for p in paths if Path(p).exists()]

    evaluations = existing("evaluation/{system}/seed{seed}.json", system=systems, seed=seeds)
    own = existing(
        "indices/{system}/seed{seed}/{projection}/{episode}.json",
        system=systems, seed=seeds, projection=projections, episode=episodes,
    )  # fmt: skip
    comparable = [
        str(p)
        for batch in cfg["diagnosis"]["batches"]
        if batch != "own"
        for system in adhdp
        for seed in seeds
        for p in sorted((tree / f"indices_{batch}" / system / f"seed{seed}").rglob("*.json"))
    ]
    probe_table = existing(
        "indices_probe/{system}/seed{seed}/" + cfg["tables"]["projection"] + "/"
        + str(cfg["tables"]["episode"]) + ".json",
        system=adhdp, seed=seeds,
    )  # fmt: skip
    spacecraft = [s for s in systems if s.startswith("spacecraft")]
    return {
        "systems": systems,
        "adhdp": adhdp,
        "evaluations": evaluations,
        "indices": own,
        "diagnosis_indices": own + comparable,
        "probe_indices": probe_table,
        "curvatures": existing("curvature/{system}/seed{seed}.json", system=adhdp, seed=seeds),
        "spectra": existing("td_spectrum/{system}/seed{seed}.nc", system=adhdp, seed=seeds),
        **paper_match_inputs(tree, spacecraft, seeds),
        "probe_runs": {s: existing(f"runs/{s}/seed{{seed}}.nc", seed=seeds) for s in adhdp},
        **truth_inputs(tree, adhdp, seeds, cfg["truth"]["batches"]),
    }


def truth_batch(batches: list[str]) -> str:
    """The batch the truth summary reads (Targets.truth_summary_inputs)."""
    return next(b for b in ("onpolicy", "probe", "own") if b in batches)


def truth_inputs(tree: Path, systems: list[str], seeds: range, batches: list[str]) -> dict:
    """The first ADHDP system's aligned truth, closed-loop and evaluation lists (the summary's
    batch: Targets.truth_summary_inputs), over the seeds that have all three."""
    batch = truth_batch(batches)
    out: dict[str, Any] = {"truth_batch": batch, "truth": [], "closed_loop": [], "truth_evaluations": []}  # fmt: skip
    for system in sorted(systems)[:1]:
        for seed in seeds:
            trio = (
                tree / "truth" / system / f"seed{seed}" / f"{batch}.nc",
                tree / "closed_loop" / system / f"seed{seed}.nc",
                tree / "evaluation" / system / f"seed{seed}.json",
            )
            if all(p.exists() for p in trio):
                for key, path in zip(("truth", "closed_loop", "truth_evaluations"), trio, strict=True):  # fmt: skip
                    out[key].append(str(path))
    return out


def paper_match_inputs(tree: Path, systems: list[str], seeds: range) -> dict[str, list[str]]:
    """The aligned run, evaluation and PCA final indices lists of the spacecraft runs that have all three."""
    out: dict[str, list[str]] = {"paper_runs": [], "paper_evaluations": [], "paper_indices": []}
    for system in systems:
        for seed in seeds:
            trio = (
                tree / "runs" / system / f"seed{seed}.nc",
                tree / "evaluation" / system / f"seed{seed}.json",
                tree / "indices" / system / f"seed{seed}" / "pca" / "final.json",
            )
            if all(p.exists() for p in trio):
                for key, path in zip(out, trio, strict=True):
                    out[key].append(str(path))
    return out


def product(*lists: Any) -> Any:
    import itertools

    return itertools.product(*lists)


def representatives(tree: Path, systems: list[str]) -> list[str]:
    """The representative JSON of every system (made once per tree, as the checkpoint does)."""
    from critic_landscape.analysis.representatives import write_representative

    out = []
    for system in systems:
        path = tree / "representative" / f"{system}.json"
        if not path.exists():
            evaluations = sorted((tree / "evaluation" / system).glob("seed*.json"))
            write_representative([str(p) for p in evaluations], path)
        out.append(str(path))
    return out


def run_job(job: str, tree: Path, n: int, out: Path) -> None:
    """Run one job's package function on the tree (in this interpreter)."""
    cfg = config()
    io = inputs(tree, n, cfg)
    out.mkdir(parents=True, exist_ok=True)
    stats, diag, tds = cfg["stats"], cfg["diagnosis"], cfg["td_spectrum"]
    from critic_landscape.settings.workflow_config import canonical

    if job == "representative":
        from critic_landscape.analysis.representatives import write_representative

        system = io["systems"][0]
        write_representative(
            [p for p in io["evaluations"] if f"/evaluation/{system}/" in p], out / f"{system}.json"
        )
    elif job == "aggregate":
        from critic_landscape.analysis.tables import TABLE_FILES, aggregate

        names = {
            "cross_system_csv": "cross_system.csv",
            "cross_system_md": "cross_system.md",
            "cross_system_tex": "cross_system.tex",
            "runs": "runs.csv",
            "indices_long": "indices_long.csv",
            "indices_summary": "indices_summary.csv",
        }
        aggregate(
            io["evaluations"],
            io["indices"],
            representatives(tree, io["systems"]),
            outputs={name: out / names[name] for name in TABLE_FILES},
            projection=cfg["tables"]["projection"],
            episode=str(cfg["tables"]["episode"]),
            systems=io["systems"],
            index_settings=canonical(cfg["indices"]),
            horizon=cfg["evaluation"]["horizon"],
            probe_indices_paths=io["probe_indices"],
        )
    elif job == "stats":
        from critic_landscape.analysis.stats_job import write_statistics

        write_statistics(
            io["evaluations"], io["indices"], out_dir=out,
            n_resamples=stats["n_resamples"], n_permutations=stats["n_permutations"],
            seed=stats["seed"],
        )  # fmt: skip
    elif job == "curvature_table":
        from critic_landscape.analysis.curvature_table import write_curvature_table

        write_curvature_table(io["curvatures"], out / "curvature.csv")
    elif job == "diagnosis":
        from critic_landscape.diagnosis.index_table import write_diagnosis

        write_diagnosis(
            io["evaluations"],
            io["diagnosis_indices"],
            outputs={
                "diagnosis": out / "diagnosis.csv",
                "diagnosis_md": out / "diagnosis.md",
                "regression": out / "diagnosis_regression.csv",
                "regression_md": out / "diagnosis_regression.md",
            },
            names=list(diag["indices"]),
            n_resamples=diag["n_resamples"],
            n_permutations=diag["n_permutations"],
            seed=diag["seed"],
        )
    elif job == "td_spectrum_stats":
        from critic_landscape.td_spectrum.warning import write_td_warning

        pairs = [list(p) for p in tds["pairs"] if all(s in cfg["systems"] for s in p)]
        write_td_warning(
            io["spectra"], out / "stats_td_spectrum.csv", out / "tables_td_spectrum.csv",
            pairs=pairs, episodes=tds["early_episodes"], n_resamples=stats["n_resamples"],
            n_permutations=stats["n_permutations"], seed=stats["seed"],
        )  # fmt: skip
    elif job == "paper_match":
        from critic_landscape.analysis.paper_match import paper_match

        pm = cfg["paper_match"]
        paper_match(
            io["paper_runs"],
            io["paper_evaluations"],
            io["paper_indices"],
            outputs={
                "table_csv": out / "paper_match.csv",
                "table_md": out / "paper_match.md",
                "runs_csv": out / "paper_match_runs.csv",
            },
            spike_factor=pm["spike_factor"],
            spike_after=pm["spike_after"],
        )
    elif job == "plot_probe":
        from critic_landscape.comparable.figures import probe_coverage_figure

        system = io["adhdp"][0]
        probe_coverage_figure(
            tree / "probes" / f"{system}.nc",
            io["probe_runs"][system],
            [out / f"probe_{system}.png"],
            dpi=cfg["figures"]["dpi"],
        )
    elif job in ("truth_summary", "truth_table"):
        from critic_landscape.truth.table import seed_outcomes, write_truth_table

        outcomes = seed_outcomes(io["truth_evaluations"])
        if job == "truth_table":
            write_truth_table(
                io["truth"], io["closed_loop"], outcomes, out / "truth.csv", out / "truth.md"
            )
        else:
            from critic_landscape.truth.figures import write_truth_summary_figure

            write_truth_summary_figure(
                io["truth"], io["closed_loop"], outcomes, [out / "truth.png"],
                batch=io["truth_batch"], dpi=cfg["figures"]["dpi"],
            )  # fmt: skip
    else:
        raise SystemExit(f"unknown job {job!r}")


def measure(job: str, tree: Path, n: int, out: Path, timeout: float) -> dict[str, Any]:
    """Run ``job`` in a fresh interpreter: its peak RSS [MB], wall and CPU seconds."""
    log = out.with_suffix(".log")
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, __file__, "--run-job", job, "--tree", str(tree), "--n", str(n),
           "--job-out", str(out)]  # fmt: skip
    t0 = time.perf_counter()
    with open(log, "w") as fh:
        proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT)
    status = "ok"
    while True:
        pid, code, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        if time.perf_counter() - t0 > timeout:
            so_far = peak_so_far(proc.pid)
            proc.kill()
            pid, code, usage = os.wait4(proc.pid, 0)
            status = "timeout"
            break
        time.sleep(0.2)
    wall = time.perf_counter() - t0
    if status == "ok" and code != 0:
        status = f"failed (see {log})"
    return {
        "job": job,
        "n": n,
        "status": status,
        # kB on Linux; of a stopped job, its peak until then
        "peak_mb": (so_far if status == "timeout" else usage.ru_maxrss) / 1024.0,
        "wall_s": wall,
        "cpu_s": usage.ru_utime + usage.ru_stime,
    }


def peak_so_far(pid: int) -> float:
    """A running process's peak RSS so far [kB] (VmHWM), NaN where /proc does not say."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return float("nan")
    found = re.search(r"VmHWM:\s+(\d+) kB", status)
    return float(found[1]) if found else float("nan")


def table(rows: list[dict[str, Any]], ns: list[int]) -> str:
    """One line per job: peak MB and CPU seconds per N, and the CPU ratio of the two largest N."""
    head = "| job | " + " | ".join(f"N={n} peak MB | N={n} wall s | N={n} CPU s" for n in ns)
    head += " | CPU ratio, largest N / next (both finished) |\n"
    head += "|---" * (1 + 3 * len(ns) + 1) + "|\n"
    body = ""
    for job in dict.fromkeys(r["job"] for r in rows):
        mine = {r["n"]: r for r in rows if r["job"] == job}
        cells = []
        for n in ns:
            r = mine.get(n)
            if r is None:
                cells += ["", "", ""]
            elif r["status"] == "timeout":
                cells += [
                    f">={r['peak_mb']:.0f} (stopped)",
                    f">{r['wall_s']:.0f}",
                    f">{r['cpu_s']:.0f}",
                ]
            elif r["status"] != "ok":
                cells += [r["status"], "", ""]
            else:
                cells += [f"{r['peak_mb']:.0f}", f"{r['wall_s']:.1f}", f"{r['cpu_s']:.1f}"]
        last = [mine.get(n) for n in ns[-2:]]
        done = len(ns) > 1 and all(r is not None and r["status"] == "ok" for r in last)
        ratio = f"{last[1]['cpu_s'] / last[0]['cpu_s']:.1f}" if done and last[0]["cpu_s"] else ""
        body += f"| {job} | " + " | ".join(cells) + f" | {ratio} |\n"
    return head + body


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--source", type=Path, help="a finished run's results/ folder (read only)")
    p.add_argument("--out", type=Path, default=Path("/tmp/aggmem"))
    p.add_argument("--seeds", type=int, nargs="+", default=[10, 100, 1000])
    p.add_argument("--jobs", nargs="+", default=list(JOBS), choices=JOBS)
    p.add_argument("--timeout", type=float, default=1800.0, help="seconds per (job, N)")
    p.add_argument("--json", type=Path, help="also write the rows as JSON here")
    p.add_argument("--run-job", help=argparse.SUPPRESS)
    p.add_argument("--tree", type=Path, help=argparse.SUPPRESS)
    p.add_argument("--n", type=int, help=argparse.SUPPRESS)
    p.add_argument("--job-out", type=Path, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.run_job:
        run_job(args.run_job, args.tree, args.n, args.job_out)
        return
    if args.source is None or not (args.source / "evaluation").is_dir():
        raise SystemExit("--source must be a results/ folder with evaluation/ in it")
    seeds = source_seeds(args.source)
    print(
        f"synthetic trees: the per-run outputs of {args.source} "
        f"({', '.join(f'{s}: {len(v)} seeds' for s, v in seeds.items())}) copied under new "
        "seed numbers (seed k = source seed k mod n)"
    )
    rows = []
    for n in args.seeds:
        tree = args.out / f"tree{n}" / "results"
        build_tree(args.source, tree, n)
        for job in args.jobs:
            row = measure(job, tree, n, args.out / "outputs" / str(n) / job, args.timeout)
            rows.append(row)
            print(
                f"{job:18s} N={n:5d} {row['status']:8s} peak {row['peak_mb']:8.0f} MB "
                f"wall {row['wall_s']:8.1f} s CPU {row['cpu_s']:8.1f} s",
                flush=True,
            )
    print()
    print(table(rows, args.seeds))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
