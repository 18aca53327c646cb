"""Helpers of the workflow tests (tests/test_workflow*.py, tests/test_offpolicy_workflow.py,
tests/slurm): a copy of the workflow in a temporary directory, Snakemake run there with
``subprocess`` (the way a user does), the jobs it lists, and the config and plan a run sees.

A finished run that several test files read (:func:`shared_run`) is made once per session, by
whichever pytest-xdist worker asks first, and read by all; a test that changes it works on a
:func:`linked_copy`."""

from __future__ import annotations

import copy
import json
import os
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from critic_landscape.settings.plan import Plan
from critic_landscape.settings.workflow_config import check_renamed_keys

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "tests" / "data" / "config.small.yaml"


def tool(name: str) -> str:
    """An executable of the test environment (the venv's bin folder first)."""
    here = Path(sys.executable).with_name(name)
    found = str(here) if here.exists() else shutil.which(name)
    if not found:
        pytest.fail(f"{name} is part of the test extra but was not found")
    return found


def make_workdir(dest: Path, config: Path | dict | None = None) -> Path:
    """Copy the workflow into ``dest`` with ``config`` (a file, a dict, or the default config.yaml)."""
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copy(ROOT / "Snakefile", dest / "Snakefile")
    shutil.copytree(
        ROOT / "workflow", dest / "workflow", ignore=shutil.ignore_patterns("__pycache__")
    )
    if config is None:
        shutil.copy(ROOT / "config.yaml", dest / "config.yaml")
    elif isinstance(config, dict):
        (dest / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    else:
        shutil.copy(config, dest / "config.yaml")
    return dest


def snakemake(workdir: Path, *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    proc = subprocess.run(
        [tool("snakemake"), *args],
        cwd=workdir,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    proc.output = proc.stdout + proc.stderr  # type: ignore[attr-defined]
    return proc


@dataclass(frozen=True)
class WorkflowRun:
    """A finished ``snakemake -j2 all`` in ``workdir``: its exit code, output and wall seconds."""

    workdir: Path
    returncode: int
    output: str
    seconds: float


def shared_run(tmp_path_factory, name: str, config: Path, timeout: float = 1800) -> WorkflowRun:
    """``snakemake -j2 all`` of ``config`` in a fresh workflow copy, made once per test session.

    The pytest-xdist workers of a session share the parent of their temporary directories:
    the first to ask makes the run there under a file lock and marks it done in a JSON file
    (exit code, output, seconds), the others wait for the lock and read the mark, so a failed
    run is reported by every test that reads it, not made again. Read it, never change it:
    a test that changes a file or runs a job works on a :func:`linked_copy`.
    """
    from filelock import FileLock

    base = tmp_path_factory.getbasetemp()
    root = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    workdir, done = root / f"shared-{name}", root / f"shared-{name}.json"
    with FileLock(str(root / f"shared-{name}.lock")):
        if not done.exists():
            make_workdir(workdir, config)
            t0 = time.perf_counter()
            try:
                proc = snakemake(workdir, "-j2", "all", timeout=timeout)
                returncode, output = proc.returncode, proc.output  # type: ignore[attr-defined]
            except subprocess.TimeoutExpired as exc:
                returncode, output = -1, f"snakemake -j2 all timed out after {exc.timeout} s"
            record = {"returncode": returncode, "output": output}
            record["seconds"] = time.perf_counter() - t0
            done.write_text(json.dumps(record))
    return WorkflowRun(workdir, **json.loads(done.read_text()))


def linked_copy(workdir: Path, dest: Path) -> Path:
    """A copy of a finished run's ``workdir`` at ``dest`` that a test may change.

    Its results and logs are hard links (no bytes copied, the same mtimes, so Snakemake finds
    nothing to do as in the original); the workflow, config and Snakemake's ``.snakemake``
    metadata, which Snakemake rewrites in place, are real copies. A job that remakes a
    result deletes it first (a new file, the original's link untouched); a test that would
    write into a result in place must copy that file.
    """
    dest.mkdir(parents=True, exist_ok=True)
    for entry in workdir.iterdir():
        target = dest / entry.name
        if entry.is_dir() and entry.name in ("results", "logs"):
            shutil.copytree(entry, target, copy_function=os.link)
        elif entry.is_dir():
            shutil.copytree(entry, target, symlinks=True)
        else:
            shutil.copy2(entry, target)
    return dest


def job_counts(output: str) -> dict[str, int]:
    """The 'Job stats' table of a Snakemake run or dry run as {rule: count}."""
    match = re.search(r"Job stats:\n.*?\n-+\s+-+\n(.*?)\n\s*\n", output + "\n\n", re.S)
    assert match, f"no job stats in output:\n{output[-3000:]}"
    counts = {}
    for line in match.group(1).splitlines():
        name, count = line.split()
        counts[name] = int(count)
    return counts


def finished_counts(output: str) -> dict[str, int]:
    """{rule: count} of the jobs a Snakemake run finished, with their total.

    The 'Job stats' table of a run is its plan before the checkpoint; the jobs of the
    representative runs are added to the DAG once it has run.
    """
    counts: dict[str, int] = {}
    for rule in re.findall(r"Finished jobid: \d+ \(Rule: (\w+)\)", output):
        counts[rule] = counts.get(rule, 0) + 1
    counts["total"] = sum(counts.values())
    return counts


def workflow_config(config: Path | dict | None = None, configfile: Path | None = None) -> dict:
    """The config a workflow run sees: its config.yaml (``config``: a file, a dict, or the
    repository's), with a ``--configfile`` merged over it as the Snakefile does (key by key,
    its systems and projections replacing config.yaml's), validated with the schema's defaults
    filled in."""
    from snakemake.utils import update_config, validate

    if config is None or isinstance(config, Path):
        config = yaml.safe_load((config or ROOT / "config.yaml").read_text())
    config = copy.deepcopy(config)
    if configfile is not None:
        over = yaml.safe_load(configfile.read_text())
        update_config(config, over)
        for key in ("systems", "projections"):
            if key in over:
                config[key] = copy.deepcopy(over[key])
    check_renamed_keys(config)  # before the schema, as the Snakefile does
    validate(config, str(ROOT / "workflow" / "schemas" / "config.schema.yaml"))
    return config


def plan_of(config: Path | dict | None = None, configfile: Path | None = None) -> Plan:
    """The plan of the config a workflow run sees (:func:`workflow_config`)."""
    return Plan.from_config(workflow_config(config, configfile))


def representatives(workdir: Path) -> dict[str, dict[str, int]]:
    """system -> outcome -> seed of a finished run's representative runs."""
    from critic_landscape.analysis.representatives import representative_seeds

    return {
        path.stem: representative_seeds(json.loads(path.read_text()))
        for path in sorted((workdir / "results" / "representative").glob("*.json"))
    }


def n_outcomes(workdir: Path) -> int:
    return sum(len(seeds) for seeds in representatives(workdir).values())


def planned_outputs(output: str) -> list[str]:
    """Every output file of the jobs a dry run lists."""
    return [
        path.strip()
        for line in output.splitlines()
        if line.strip().startswith("output:")
        for path in line.split("output:", 1)[1].split(",")
    ]


def small_config() -> dict:
    """tests/data/config.small.yaml as a dict (a fresh copy each call)."""
    return yaml.safe_load(SMALL.read_text())


def changed_config(tmp_path: Path, edit) -> Path:
    """The small config with ``edit(config)`` applied, written for --configfile."""
    config = small_config()
    edit(config)
    path = tmp_path / "changed.yaml"
    path.write_text(yaml.safe_dump(config))
    return path


def plotly_bundles(text: str) -> list[str]:
    """The version of every copy of the plotly.js bundle in ``text`` (its licence header)."""
    return re.findall(r"\* plotly\.js v([0-9][^\s]*)\s*\n\* Copyright", text)
