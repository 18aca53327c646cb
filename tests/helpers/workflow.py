"""Helpers of the workflow tests (tests/test_workflow.py, tests/test_offpolicy_workflow.py,
tests/slurm): a copy of the workflow in a temporary directory, Snakemake run there with
``subprocess`` (the way a user does), and the jobs a config plans."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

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


def offpolicy_systems(config: dict) -> list[str]:
    """The config's off-policy (stable-baselines3) systems."""
    return [
        name
        for name, entry in config["systems"].items()
        if (entry or {}).get("algorithm", "adhdp") != "adhdp"
    ]


def n_kernel_shapes(config: dict) -> int:
    """The network shapes of the config's ADHDP systems: one kernel job each."""
    from critic_landscape.settings.adhdp import resolve_settings

    keys = ("model", "critic_hidden", "actor_hidden", "bias", "activation")
    off = offpolicy_systems(config)
    shapes = {
        tuple(resolve_settings(name, config)[k] for k in keys)
        for name in config["systems"]
        if name not in off
    }
    return len(shapes)


def expected_counts(
    config: dict, outcomes: int | None = None, offpolicy_outcomes: int = 0
) -> dict[str, int]:
    """Jobs of `snakemake all` on ``config``.

    outcomes: the number of (ADHDP system, outcome) pairs that have runs, each with a
    representative run; None gives the plan before the checkpoint representative has run, which
    has no job of the representative runs yet. offpolicy_outcomes: the same for the off-policy
    systems, which have no record, curvature, evolution or framework jobs.
    """
    n_off = len(offpolicy_systems(config))
    n_sys, n_seeds = len(config["systems"]), len(config["seeds"])
    n_adhdp = n_sys - n_off
    n_rep = (outcomes or 0) + offpolicy_outcomes
    n_proj, n_ep = len(config["projections"]), len(config["snapshots"])
    n_numbered = sum(isinstance(e, int) for e in config["snapshots"])
    evolution = config.get("evolution", {}).get("enabled", True)
    counts = {
        "kernel": n_kernel_shapes(config),
        "train": n_sys * n_seeds,
        "record": n_adhdp * n_seeds * n_numbered,
        "record_evolution": (outcomes or 0) * evolution,
        "evaluate": n_sys * n_seeds,
        "landscape": n_sys * n_seeds * n_proj * n_ep,
        "indices": n_sys * n_seeds * n_proj * n_ep,
        "representative": n_sys,
        "aggregate": 1,
        "stats": 1,
        "plot_stats": 1,
        "plot_run": outcomes or 0,
        "plot_offpolicy_run": offpolicy_outcomes,
        "plot_landscape": n_rep * n_proj * n_ep,
        "evolution": (outcomes or 0) * evolution,
        "pd": 1,
        "plot_pd": 1,
        "all": 1,
    }
    if config.get("curvature", {}).get("enabled", True) and n_adhdp:
        counts["curvature"] = n_adhdp * n_seeds
        counts["curvature_table"] = 1
    if config.get("interactive", {}).get("enabled", True):
        counts["interactive"] = 1  # one page holds every surface
    diagnosis = config.get("diagnosis", {})
    if diagnosis.get("enabled", True):
        counts["diagnosis"] = 1
        counts["plot_diagnosis"] = 1  # one job draws every system's figure
        if diagnosis.get("sensitivity", {}).get("enabled", False):
            counts["index_sensitivity"] = n_sys
            counts["plot_index_sensitivity"] = n_sys
    framework = config.get("framework", {})
    if framework.get("enabled", True) and outcomes:
        n_actor = len(framework.get("projections", ["pca", "random"]))
        counts["actor_landscape"] = outcomes * n_actor * n_ep
        counts["actor_indices"] = outcomes * n_actor * n_ep
        counts["trajectory"] = outcomes * n_actor  # on the final episode's plane
        counts["state_td"] = outcomes * n_ep
        counts["plot_framework"] = outcomes
        counts["framework_summary"] = 1
        counts["framework_table"] = 1
    if config.get("td_spectrum", {}).get("enabled", True) and n_adhdp:
        counts["td_spectrum"] = n_adhdp * n_seeds
        counts["td_spectrum_stats"] = 1
        counts["td_spectrum_summary"] = 1
        counts["plot_td_spectrum"] = outcomes or 0
    comparable = config.get("comparable", {})
    if comparable.get("enabled", True) and n_adhdp:
        # one comparable job per ADHDP run; one probe per ADHDP system if the probe batch is on
        counts["comparable"] = n_adhdp * n_seeds
        with_probe = "probe" in comparable.get("batches", ["matched", "probe"])
        counts["probe"] = n_adhdp * with_probe
        counts["plot_probe"] = n_adhdp * with_probe
    counts = {rule: n for rule, n in counts.items() if n}
    counts["total"] = sum(counts.values())
    return counts


def representatives(workdir: Path) -> dict[str, dict[str, int]]:
    """system -> outcome -> seed of a finished run's representative runs."""
    from critic_landscape.analysis.representatives import representative_seeds

    return {
        path.stem: representative_seeds(json.loads(path.read_text()))
        for path in sorted((workdir / "results" / "representative").glob("*.json"))
    }


def n_outcomes(workdir: Path) -> int:
    return sum(len(seeds) for seeds in representatives(workdir).values())
