"""The workflow's checks that need no finished run: Snakemake's plan of config.yaml and
config/power.yaml (dry runs), bad configs stopped before any job, lint, snakefmt, the schema and
the SLURM profile. Each copies the workflow into a temporary directory (nothing is written into
the repository) and runs Snakemake there with ``subprocess``, the way a user does."""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest
import yaml
from helpers.bad_configs import BAD_CONFIGS
from helpers.workflow import (
    ROOT,
    SMALL,
    job_counts,
    make_workdir,
    plan_of,
    planned_outputs,
    snakemake,
    tool,
)

# --- dry runs, bad configs, lint, profiles -------------------------------------------------------


def test_default_config_dry_run_is_the_plan(tmp_path):
    """Snakemake's plan of config.yaml on a fresh directory is the package's
    (critic_landscape.settings.plan; tests/test_plan.py checks that one): the same jobs, and the
    outputs of its jobs are the targets of all, before the representative choice."""
    workdir = make_workdir(tmp_path)
    proc = snakemake(workdir, "-n", "all")
    assert proc.returncode == 0, proc.output[-3000:]
    plan = plan_of()
    assert job_counts(proc.output) == plan.job_counts()
    assert sorted(planned_outputs(proc.output)) == sorted(plan.all_targets())
    assert not (workdir / "results").exists()


def test_power_config_replaces_the_systems_and_dry_runs_the_plan(tmp_path):
    workdir = make_workdir(tmp_path)
    (workdir / "config").mkdir()
    shutil.copy(ROOT / "config" / "power.yaml", workdir / "config" / "power.yaml")
    proc = snakemake(workdir, "-n", "all", "--configfile", "config/power.yaml")
    assert proc.returncode == 0, proc.output[-3000:]
    # config.yaml's spacecraft systems would be merged in without the Snakefile's replacement
    assert "spacecraft" not in proc.output
    plan = plan_of(None, ROOT / "config" / "power.yaml")
    assert job_counts(proc.output) == plan.job_counts()
    # every target is planned, and besides them only the settings sweep's per-run tables
    planned = set(planned_outputs(proc.output))
    assert planned - set(plan.all_targets()) == {
        f"results/stats/settings_sweep_{system}_runs.csv" for system in plan.systems
    }
    assert set(plan.all_targets()) <= planned


@pytest.mark.slow  # tests/test_workflow_config.py checks each refusal's words in process
@pytest.mark.parametrize("case", sorted(BAD_CONFIGS))
def test_bad_config_stops_before_any_job(case, tmp_path):
    config, messages = BAD_CONFIGS[case]
    workdir = make_workdir(tmp_path, config)
    proc = snakemake(workdir, "-j1", "all", timeout=120)
    assert proc.returncode != 0
    for message in messages:
        assert message in proc.output, f"{message!r} not in:\n{proc.output[-3000:]}"
    assert "Building DAG" not in proc.output and "rule train" not in proc.output
    assert not (workdir / "results").exists()
    assert not (workdir / "logs").exists()


def test_snakemake_lint_reports_nothing(tmp_path):
    workdir = make_workdir(tmp_path)
    proc = snakemake(workdir, "--lint")
    assert proc.returncode == 0, proc.output
    assert "Lints for" not in proc.output, proc.output
    assert "Congratulations, your workflow is in a good condition!" in proc.output


def test_snakefmt_check_passes():
    proc = subprocess.run(
        [tool("snakefmt"), "--check", "Snakefile", "workflow"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_schema_gives_a_description_and_default_for_every_setting():
    schema = yaml.safe_load((ROOT / "workflow" / "schemas" / "config.schema.yaml").read_text())
    assert schema["additionalProperties"] is False

    def walk(node, path):
        for key, sub in node.get("properties", {}).items():
            if "$ref" in sub:
                sub = schema["definitions"][sub["$ref"].rsplit("/", 1)[-1]]
            where = f"{path}.{key}".lstrip(".")
            assert "description" in sub, where
            # projections.pca etc. are optional members: their presence is the choice; a probe
            # model's keys default per model (critic_landscape.settings.probe.PROBE_DEFAULTS)
            assert "default" in sub or path in (
                "projections",
                "probe.cartpole",
                "probe.spacecraft",
            ), where
            if "properties" in sub:
                assert sub.get("additionalProperties") is False, where
                walk(sub, where)

    walk(schema, "")


def test_config_yaml_sets_every_schema_key():
    schema = yaml.safe_load((ROOT / "workflow" / "schemas" / "config.schema.yaml").read_text())
    config = yaml.safe_load((ROOT / "config.yaml").read_text())
    assert set(config) == set(schema["properties"])


def test_slurm_profile_dry_run(tmp_path):
    pytest.importorskip(
        "snakemake_executor_plugin_slurm", reason="snakemake-executor-plugin-slurm is not installed"
    )
    workdir = make_workdir(tmp_path, SMALL)
    proc = snakemake(workdir, "-n", "all", "--profile", "workflow/profiles/slurm")
    assert proc.returncode == 0, proc.output[-3000:]
    assert job_counts(proc.output) == plan_of(SMALL).job_counts()
    assert "runtime=60" in proc.output  # set-resources of rule train
    assert "mem_mb=2000" in proc.output  # default-resources
    assert not (workdir / "results").exists()


def test_slurm_profile_groups_every_rule_but_the_kernel_and_the_local_ones():
    """A new rule joins a job group on purpose: every rule is in one of the profile's groups,
    but the kernel compile (one per network shape, before the runs), the representative choice
    and `all` (both run where Snakemake runs), and the jobs across runs, whose inputs depend on
    that choice though they are planned before it, and which are queued behind the others;
    every grouped rule exists."""
    profile = yaml.safe_load((ROOT / "workflow" / "profiles" / "slurm" / "config.yaml").read_text())
    text = "\n".join(
        p.read_text() for p in [ROOT / "Snakefile", *ROOT.glob("workflow/rules/*.smk")]
    )
    rules = set(re.findall(r"^(?:rule|checkpoint) (\w+):", text, flags=re.M))
    rules |= set(re.findall(r"^use rule \w+ as (\w+) with:", text, flags=re.M))
    grouped = dict(entry.split("=") for entry in profile["groups"])
    assert set(grouped) <= rules, set(grouped) - rules
    # the jobs across runs: planned before the representative choice and depending on it or on
    # jobs that do (Snakemake re-creates them when it is made, which a group does not survive)
    across = {"aggregate", "stats", "plot_stats", "curvature_table", "interactive", "comparison"}
    across |= {"pd", "plot_pd", "plot_probe", "framework_summary", "framework_table"}
    across |= {"td_spectrum_stats", "td_spectrum_summary", "diagnosis", "plot_diagnosis"}
    across |= {"settings_sweep", "plot_settings_sweep", "paper_match", "plot_paper_match"}
    across |= {"truth_summary", "truth_table", "forecast"}
    assert rules - set(grouped) == {"all", "kernel", "representative", *across}
    # they yield in the queue to the runs' and representatives' jobs, which nothing but `all`
    # waits for; a rule on that chain is not held back
    extra = {rule: res.get("slurm_extra", "") for rule, res in profile["set-resources"].items()}
    assert {rule for rule, flags in extra.items() if "--nice=" in flags} == across
    components = dict(entry.split("=") for entry in profile["group-components"])
    assert set(components) == set(grouped.values())
    assert all(int(n) >= 1 for n in components.values())
