"""The ``slurm-groups`` executor (src/snakemake_executor_plugin_slurm_groups) without a cluster:
Snakemake finds it, it starts a SLURM job's Snakemake with the local executor, it caps the wait
between status queries, and without the SLURM plugin it names what is missing (on a cluster:
tests/slurm)."""

import asyncio
import subprocess
import sys
import types

import pytest

pytest.importorskip(
    "snakemake_executor_plugin_slurm", reason="snakemake-executor-plugin-slurm is not installed"
)

from snakemake_interface_executor_plugins.registry import ExecutorPluginRegistry  # noqa: E402

import snakemake_executor_plugin_slurm_groups as groups  # noqa: E402


def test_snakemake_finds_it_with_the_slurm_plugins_settings_and_its_own():
    plugin = ExecutorPluginRegistry().get_plugin("slurm-groups")
    assert plugin.executor is groups.Executor
    fields = plugin._executor_settings_cls.__dataclass_fields__
    assert {"status_command", "init_seconds_before_status_checks"} <= set(fields)
    assert fields["max_seconds_between_status_checks"].default == 180


def test_a_slurm_jobs_snakemake_runs_its_rules_with_the_local_executor():
    from snakemake_executor_plugin_slurm import Executor as SlurmExecutor

    bare = object.__new__(groups.Executor)
    assert isinstance(bare, SlurmExecutor)
    assert bare.additional_general_args() == "--executor local"
    # the upstream executor runs them one at a time, each a job step
    upstream = object.__new__(SlurmExecutor)
    upstream.workflow = types.SimpleNamespace(
        executor_settings=types.SimpleNamespace(pass_command_as_script=False)
    )
    assert upstream.additional_general_args() == "--executor slurm-jobstep --jobs 1"


def executor_waiting(next_seconds: int, cap: int) -> groups.Executor:
    executor = object.__new__(groups.Executor)
    executor.workflow = types.SimpleNamespace(
        executor_settings=types.SimpleNamespace(max_seconds_between_status_checks=cap)
    )
    executor._next_seconds_between_status_checks = next_seconds
    return executor


@pytest.mark.parametrize(("planned", "cap", "waits"), [(170, 10, 10), (5, 10, 5), (180, 180, 180)])
def test_the_wait_between_status_queries_is_capped(monkeypatch, planned, cap, waits):
    slept = []

    async def record(seconds):
        slept.append(seconds)

    monkeypatch.setattr(asyncio, "sleep", record)
    asyncio.run(executor_waiting(planned, cap).sleep())
    assert slept == [waits]


@pytest.mark.parametrize("cap", [0, -5])
def test_a_cap_that_is_not_positive_is_refused_by_name_before_any_submission(cap):
    from snakemake_interface_common.exceptions import WorkflowError

    # Snakemake makes the settings from the command line and profile before it submits a job
    assert groups.ExecutorSettings().max_seconds_between_status_checks == 180
    with pytest.raises(WorkflowError, match="max-seconds-between-status-checks must be a posi"):
        groups.ExecutorSettings(max_seconds_between_status_checks=cap)


def test_without_the_slurm_plugin_snakemake_still_starts_and_the_executor_names_it():
    # Snakemake imports every executor module it finds whenever it starts, so this module must
    # import without the plugin (a local run needs no SLURM); using it then says what to install.
    code = "\n".join(
        [
            "import sys",
            "sys.modules['snakemake_executor_plugin_slurm'] = None",  # as if not installed
            "import snakemake_executor_plugin_slurm_groups as g",
            "from snakemake_interface_executor_plugins.registry import ExecutorPluginRegistry",
            # what Snakemake's start does with each executor module it finds (not collecting
            # the others: the SLURM plugin is installed here, only hidden from this import)
            "registry = ExecutorPluginRegistry.__new__(ExecutorPluginRegistry)",
            "registry.plugins = {}",
            "registry.register_plugin('snakemake_executor_plugin_slurm_groups', g)",
            "assert registry.get_plugin('slurm-groups').executor is g.Executor",
            "try:",
            "    g.Executor(None, None)",
            "except Exception as error:",
            "    print(type(error).__name__, error)",
        ]
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("WorkflowError")
    assert "pip install snakemake-executor-plugin-slurm" in proc.stdout


@pytest.mark.parametrize("found", ["2.9.0", "3.0.1", "2.7.4"])
def test_a_slurm_plugin_of_another_minor_version_is_refused_by_name(found):
    from snakemake_interface_common.exceptions import WorkflowError

    from snakemake_executor_plugin_slurm_groups import check_plugin_version

    with pytest.raises(WorkflowError, match=f"found {found}"):
        check_plugin_version(found)
    check_plugin_version("2.8.0")  # the tested series passes
