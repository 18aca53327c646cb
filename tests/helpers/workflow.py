"""Helpers of the workflow tests (tests/test_workflow.py, tests/test_offpolicy_workflow.py,
tests/slurm): a copy of the workflow in a temporary directory, Snakemake run there with
``subprocess`` (the way a user does), the jobs it lists, and the config and plan a run sees."""

from __future__ import annotations

import copy
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from critic_landscape.settings.plan import Plan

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
