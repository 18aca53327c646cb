"""The workflow with an off-policy system beside an ADHDP one (tests/data/config.offpolicy_small.yaml):
every job runs, the ADHDP-only steps are not planned for the SAC system, the comparison is made,
a second run does nothing and a SAC setting reruns only the SAC system's jobs.

A second end-to-end run beside the small one: marked slow (``pytest -m slow``; .ci/run runs it).
The fast set checks the off-policy plan (tests/test_plan.py) and the SAC run and landscape
files (tests/test_offpolicy.py) and the comparison's table (tests/test_comparison.py) without
Snakemake; the comparison's figure is checked here only."""

from __future__ import annotations

import json

import pytest
import xarray as xr
import yaml
from helpers.workflow import (
    ROOT,
    finished_counts,
    job_counts,
    make_workdir,
    n_outcomes,
    plan_of,
    representatives,
    snakemake,
)

CONFIG = ROOT / "tests" / "data" / "config.offpolicy_small.yaml"

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def offpolicy_run(tmp_path_factory):
    workdir = make_workdir(tmp_path_factory.mktemp("offpolicy"), CONFIG)
    # a loaded machine can take several times the idle run's minutes (as test_workflow's small run)
    proc = snakemake(workdir, "-j2", "all", timeout=1800)
    assert proc.returncode == 0, proc.output[-6000:]
    return workdir, proc


def config() -> dict:
    return yaml.safe_load(CONFIG.read_text())


def test_every_job_runs_and_adhdp_only_steps_skip_the_sac_system(offpolicy_run):
    workdir, proc = offpolicy_run
    plan = plan_of(CONFIG)
    assert job_counts(proc.output) == plan.job_counts()
    reps = representatives(workdir)
    assert n_outcomes(workdir) == len(reps["spacecraft"]) + len(reps["spacecraft_sac"])
    assert finished_counts(proc.output) == plan.job_counts(reps)
    results = workdir / "results"
    assert not list(results.glob("curvature/spacecraft_sac/*"))
    assert not list(results.glob("records/spacecraft_sac/*"))
    assert not list(results.glob("kernels/spacecraft-*sac*"))


def test_the_sac_run_and_its_landscapes_follow_their_contracts(offpolicy_run):
    workdir, _ = offpolicy_run
    run = xr.open_dataset(workdir / "results/runs/spacecraft_sac/seed0.nc")
    assert run.attrs["critic_landscape_kind"] == "offpolicy_run"
    assert run.sizes["critic"] == 2 and run.sizes["episode"] == 4
    land = xr.open_dataset(workdir / "results/landscapes/spacecraft_sac/seed0/pca/final.nc")
    assert land.attrs["head"] == "mean" and land.attrs["td_form"] == "replay"
    assert land["head_loss"].shape == (2, 11, 11)
    record = json.loads((workdir / "results/evaluation/spacecraft_sac/seed0.json").read_text())
    assert record["algorithm"] == "sac" and record["horizon"] == 300
    assert "final_attitude_error" in record


def test_comparison_table_and_figure(offpolicy_run):
    workdir, _ = offpolicy_run
    table = (workdir / "results/tables/comparison.md").read_text()
    assert "| SAC (16 x 16) | spacecraft_sac | SAC |" in table
    assert "| ADHDP | spacecraft | ADHDP |" in table
    for name in ("comparison.png", "comparison.pdf"):
        assert (workdir / "results/figures" / name).stat().st_size > 1000
    out = workdir / "results/figures/spacecraft_sac"
    outcome = next(iter(representatives(workdir)["spacecraft_sac"]))
    for name in ("evaluation", "training"):
        assert (out / outcome / f"{name}.png").exists()


def test_second_run_does_nothing_and_a_sac_setting_reruns_only_sac_jobs(offpolicy_run, tmp_path):
    workdir, _ = offpolicy_run
    proc = snakemake(workdir, "-n", "all")
    assert "Nothing to be done" in proc.output, proc.output[-3000:]
    cfg = config()
    cfg["systems"]["spacecraft_sac"]["learning_rate"] = 1.0e-3
    changed = tmp_path / "changed.yaml"
    changed.write_text(yaml.safe_dump(cfg))
    proc = snakemake(workdir, "-n", "all", "--configfile", str(changed))
    assert proc.returncode == 0, proc.output[-3000:]
    counts = job_counts(proc.output)
    assert counts["train"] == len(cfg["seeds"])
    assert "kernel" not in counts and "curvature" not in counts
    planned = [line for line in proc.output.splitlines() if "results/runs/" in line]
    assert planned and all("spacecraft_sac" in line for line in planned)
