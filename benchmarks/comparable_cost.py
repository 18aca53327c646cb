"""What the comparable landscapes add to a run's landscape work, measured job by job.

    python benchmarks/comparable_cost.py RUNS_DIR PROBES_DIR [--config config.yaml] [--seeds 0 1]

For every run file RUNS_DIR/{system}/seed{seed}.nc (ADHDP) and, interleaved so that a changing
machine load weighs on both alike, times in fresh interpreters (a job is one):

* the existing jobs of the run: one landscape job and one indices job per projection x
  snapshot of the config, as workflow/scripts/landscape.py and indices.py call them;
* the run's comparable job (workflow/scripts/comparable.py's call): every comparable landscape
  and index JSON of the run;

and, once per system, the probe job and its coverage figure (counted as "probe"), each the CPU
seconds of its interpreter. Prints the sums and their ratio. Snakemake's own ~0.2 s
per job (its script preamble) is in neither, which makes the ratio larger than in the pipeline
(the existing side has 8 jobs per run, the comparable side 1).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

LANDSCAPE_JOB = """
from critic_landscape.files.ncfile import write_file
from critic_landscape.landscape.run_landscape import landscape_data_from_run_file
write_file(landscape_data_from_run_file({run!r}, projection={projection!r}, episode={episode!r},
    resolution={resolution}, seed={seed}, td_form={td_form!r}, margin={margin}), {out!r}, "landscape")
"""
INDICES_JOB = """
from critic_landscape.analysis.job_json import indices_json
from critic_landscape.files.io import write_json
write_json(indices_json({out!r}, None, None, None, "s", 0, {projection!r}, {episode!r}), {out!r} + ".json")
"""
COMPARABLE_JOB = """
from critic_landscape.analysis.job_json import indices_json
from critic_landscape.files.io import write_json
from critic_landscape.comparable.landscapes import comparable_landscapes, write_comparable
made = comparable_landscapes({run!r}, {requests!r}, probe={probe!r}, projection_seeds={seeds!r},
    matched_steps={k}, scale={scale!r}, shared_extent={extent}, resolution={resolution},
    td_form={td_form!r}, margin={margin}, uncertainty={uncertainty!r}, indices={{}}, engine="mlp")
for i, (_, projection, episode, data) in enumerate(made):
    path = write_comparable(data, {tmp!r} + f"/c{{i}}.nc")
    write_json(indices_json(path, None, None, None, "s", 0, projection, episode), str(path) + ".json")
"""
PROBE_JOB = """
from critic_landscape.settings.adhdp import load_yaml, resolve_settings
from critic_landscape.comparable.probe import probe_data
from critic_landscape.settings.probe import probe_overrides, probe_settings
from critic_landscape.files.ncfile import write_file
config = load_yaml({config!r})
settings = resolve_settings({system!r}, config)
probe = probe_settings(settings["model"], probe_overrides(config, settings["model"]))
write_file(probe_data(settings, probe, {system!r}), {out!r}, "probe")
"""


PLOT_JOB = """
from critic_landscape.comparable.figures import probe_coverage_figure
probe_coverage_figure({probe!r}, {runs!r}, [{out!r} + ".png", {out!r} + ".pdf"])
"""


def timed(code: str) -> float:
    """CPU seconds (user + system) of ``code`` in a fresh interpreter, one thread as the rules
    run: on a shared machine a job's CPU time is what it costs; its wall time is mostly the
    other jobs' (measured load averages of 20-27 on 2 cores)."""
    env = {"OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-c", code], env={**os.environ, **env})
    _, status, usage = os.wait4(proc.pid, 0)
    if status != 0:
        raise RuntimeError(f"job failed (status {status}):\n{code}")
    return usage.ru_utime + usage.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", type=Path)
    parser.add_argument("probes", type=Path)
    parser.add_argument("--config", default="config.yaml")
    parser.add_argument("--seeds", type=int, nargs="*", default=None, help="only these seeds")
    parser.add_argument("--systems", nargs="*", default=None, help="only these systems")
    args = parser.parse_args()
    config = yaml.safe_load(Path(args.config).read_text())
    c, land = config["comparable"], config["landscape"]
    projections = list(config["projections"])
    seeds = {p: (e or {}).get("seed", 0) for p, e in config["projections"].items()}
    snapshots = [str(e) for e in config["snapshots"]]
    early = [str(e) for e in c["early_episodes"] if str(e) not in snapshots]
    requests = [
        (b, p, e)
        for b in c["batches"]
        for p in projections
        for e in snapshots + (early if b == "probe" else [])
    ]
    common = dict(resolution=land["resolution"], td_form=land["td_form"], margin=land["margin"])
    resolution = c.get("resolution", 31)
    totals = {"existing": 0.0, "comparable": 0.0, "probe": 0.0}
    args.probes.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        systems = sorted(p for p in args.runs.iterdir() if p.is_dir())
        if args.systems:
            systems = [p for p in systems if p.name in args.systems]
        for system_dir in systems:
            system = system_dir.name
            probe = args.probes / f"{system}.nc"
            dt = timed(PROBE_JOB.format(config=args.config, system=system, out=str(probe)))
            totals["probe"] += dt
            for run in sorted(system_dir.glob("seed*.nc")):
                if args.seeds is not None and int(run.stem.removeprefix("seed")) not in args.seeds:
                    continue
                existing = 0.0
                for projection in projections:
                    for episode in snapshots:
                        out = f"{tmp}/l.nc"
                        kw = dict(run=str(run), projection=projection, episode=episode, out=out)
                        existing += timed(
                            LANDSCAPE_JOB.format(seed=seeds[projection], **kw, **common)
                        )
                        existing += timed(INDICES_JOB.format(**kw))
                comparable = timed(
                    COMPARABLE_JOB.format(
                        run=str(run), requests=requests, probe=str(probe), seeds=seeds,
                        k=c["matched_steps"], scale=c["scale"], extent=c["shared_extent"],
                        uncertainty=c["uncertainty"], tmp=tmp,
                        **{**common, "resolution": resolution},
                    )
                )  # fmt: skip
                totals["existing"] += existing
                totals["comparable"] += comparable
                print(json.dumps({"run": str(run), "existing_s": round(existing, 2),
                                  "comparable_s": round(comparable, 2)}), flush=True)  # fmt: skip
            runs = [str(r) for r in sorted(system_dir.glob("seed*.nc"))]
            totals["probe"] += timed(PLOT_JOB.format(probe=str(probe), runs=runs, out=f"{tmp}/p"))
    totals["ratio"] = (totals["comparable"] + totals["probe"]) / totals["existing"]
    print(json.dumps({k: round(v, 3) for k, v in totals.items()}))


if __name__ == "__main__":
    main()
