"""Run a plan's analyses (:mod:`critic_landscape.explain.plan`): the probe batch first where one
is needed, then the rest, in ``jobs`` processes. Each analysis is a pure function of the run
file (and the probe), so the files are the same whatever ``jobs`` is. A progress line per
analysis goes to stderr.
"""

from __future__ import annotations

import importlib
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import TextIO

from critic_landscape.explain.plan import Analysis, ExplainPlan

PROBE_FILE = "probe.nc"
#: the analyses that take longest (rollouts, Arnoldi over twin heads)
LONGEST = ("truth_probe", "td_spectrum", "truth_own")


def _call(analysis: Analysis, folder: str, probe: str | None) -> tuple[str, str, float]:
    """Run one analysis and write its file into ``folder``: (name, path, seconds)."""
    t0 = time.perf_counter()
    module, name = analysis.function.split(":")
    kwargs = {k: (probe if v == "@probe" else v) for k, v in analysis.kwargs.items()}
    result = getattr(importlib.import_module(module), name)(**kwargs)
    path = Path(folder) / analysis.filename
    if analysis.writer == "json":
        from critic_landscape.files.io import write_json

        write_json(result, path)
    elif analysis.writer == "comparable":
        from critic_landscape.comparable.landscapes import write_comparable

        write_comparable(result, path)
    else:
        from critic_landscape.files.ncfile import write_file

        write_file(result, path, analysis.writer)
    return analysis.name, str(path), time.perf_counter() - t0


def make_probe(plan: ExplainPlan, folder: Path) -> Path:
    """The probe batch of the run's system with the pipeline's settings (config.yaml's probe
    section is probe_settings' defaults)."""
    from critic_landscape.comparable.probe import probe_data
    from critic_landscape.files.ncfile import read_file, write_file
    from critic_landscape.settings.probe import probe_settings

    settings = json.loads(read_file(plan.run, "run", ["episode"]).attrs["config"])
    path = folder / PROBE_FILE
    write_file(probe_data(settings, probe_settings(plan.model), plan.system), path, "probe")
    return path


class Progress:
    """``explain [k/n] title ... done in s`` lines on a stream (stderr)."""

    def __init__(self, total: int, stream: TextIO | None = None, quiet: bool = False) -> None:
        self.total, self.done, self.quiet = total, 0, quiet
        self.stream = sys.stderr if stream is None else stream
        self.t0 = time.perf_counter()

    def line(self, text: str) -> None:
        if not self.quiet:
            print(f"explain: {text}", file=self.stream, flush=True)

    def finished(self, title: str, seconds: float) -> None:
        self.done += 1
        width = 20
        bar = "#" * round(width * self.done / self.total)
        self.line(f"[{bar:<{width}}] {self.done}/{self.total} {title}: {seconds:.1f} s")


def run_analyses(
    plan: ExplainPlan, folder: str | Path, jobs: int = 1, quiet: bool = False
) -> dict[str, Path]:
    """Every analysis of ``plan`` into ``folder``: name -> file (the probe too, as ``probe``)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    needs_probe = any(v == "@probe" for a in plan.analyses for v in a.kwargs.values())
    progress = Progress(len(plan.analyses) + needs_probe, quiet=quiet)
    files: dict[str, Path] = {}
    probe = None
    if needs_probe:
        t0 = time.perf_counter()
        progress.line(f"probe batch of {plan.model} (needed first)")
        files["probe"] = make_probe(plan, folder)
        probe = str(files["probe"])
        progress.finished("probe batch", time.perf_counter() - t0)
    titles = {a.name: a.title for a in plan.analyses}
    if jobs <= 1:
        for analysis in plan.analyses:
            progress.line(f"{analysis.title} ...")
            name, path, seconds = _call(analysis, str(folder), probe)
            files[name] = Path(path)
            progress.finished(analysis.title, seconds)
        return files
    import multiprocessing

    # spawn: torch and numba in a forked child are not safe
    with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        # the longest first, so that the last one to finish is a short one
        order = sorted(plan.analyses, key=lambda a: a.name not in LONGEST)
        futures = [pool.submit(_call, a, str(folder), probe) for a in order]
        progress.line(f"{len(futures)} analyses in {jobs} processes ...")
        for future in as_completed(futures):
            name, path, seconds = future.result()
            files[name] = Path(path)
            progress.finished(titles[name], seconds)
    return {a: files[a] for a in ["probe", *titles] if a in files}
