"""Sweep mode (config sweep.bundle): the small config run with a bundle job per non-representative
run makes the fine DAG's files byte for byte, with the representative runs' fine jobs."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
import yaml
from helpers.workflow import SMALL, make_workdir, plan_of, representatives, snakemake

pytestmark = pytest.mark.slow


def digests(workdir: Path) -> dict[str, str]:
    """sha256 of every file under results/ but the job benchmarks (timings)."""
    results = workdir / "results"
    return {
        path.relative_to(results).as_posix(): hashlib.sha256(path.read_bytes()).hexdigest()
        for path in sorted(results.rglob("*"))
        if path.is_file() and path.relative_to(results).parts[0] != "benchmarks"
    }


@pytest.fixture(scope="module")
def bundled_run(tmp_path_factory) -> Path:
    config = {**yaml.safe_load(SMALL.read_text()), "sweep": {"bundle": True}}
    workdir = make_workdir(tmp_path_factory.mktemp("bundle") / "small", config)
    proc = snakemake(workdir, "-j2", "all", timeout=1800)
    assert proc.returncode == 0, proc.output[-6000:]  # type: ignore[attr-defined]
    return workdir


def test_sweep_mode_makes_the_fine_dags_files_byte_for_byte(small_run, bundled_run):
    fine, bundled = digests(small_run.workdir), digests(bundled_run)
    assert sorted(bundled) == sorted(fine)
    differ = sorted(name for name in fine if fine[name] != bundled[name])
    assert not differ, differ


def test_the_non_representative_runs_were_bundled_and_the_representatives_not(bundled_run):
    chosen = representatives(bundled_run)
    counts = plan_of({**yaml.safe_load(SMALL.read_text()), "sweep": {"bundle": True}}).job_counts(
        chosen
    )
    assert counts.get("bundle", 0) >= 1  # the small run's spacecraft has one outcome, two seeds
    bench = bundled_run / "results" / "benchmarks"
    for rule in ("bundle", "landscape", "indices", "comparable", "td_spectrum", "truth"):
        assert len(list((bench / rule).rglob("*.tsv"))) == counts.get(rule, 0), rule
    for tsv in (bench / "bundle").rglob("*.tsv"):
        system, seed = tsv.parent.name, int(tsv.stem.removeprefix("seed"))
        assert seed not in chosen[system].values()
        # every fine step of the bundle logged
        assert len(list((bundled_run / "logs" / "bundle" / system / tsv.stem).glob("*.log"))) > 8
