"""Snakemake executor ``slurm-groups``: snakemake-executor-plugin-slurm, with a job's rules run
side by side inside its allocation.

The SLURM plugin (2.8.0) starts every SLURM job's Snakemake with ``--executor slurm-jobstep
--jobs 1``. A group job's rules then run one after another, each as a nested ``srun`` and
Snakemake (reported upstream; docs/benchmarks.md B15). This executor
submits, queries and cancels exactly as the SLURM plugin does (same settings, under the prefix
``--slurm-groups-``), and only starts the job's Snakemake with the local executor instead: a
group job runs as many of its rules at once as the CPUs it asked for (the profile's ``cores``),
inside the job's cgroup, with one Snakemake per SLURM job instead of one per rule. One setting
more, ``--slurm-groups-max-seconds-between-status-checks``: the SLURM plugin waits 10 s longer
after every status query that finds no job finished, up to 180 s, so a dependent job may be
submitted minutes after the job it needs ended. It lives at the top of ``src/`` because
Snakemake finds executors by module name.
"""

from dataclasses import dataclass, field
from importlib.metadata import version

from snakemake_interface_common.exceptions import WorkflowError

#: the SLURM plugin's minor version this executor was written and tested against: it overrides
#: the plugin's job arguments and sets its internal ``next_seconds_between_status_checks``,
#: neither of which is the plugin's public API
TESTED_SERIES = "2.8."


def check_plugin_version(found: str) -> None:
    """Refuse a SLURM plugin of another minor version than :data:`TESTED_SERIES`, by name."""
    if not found.startswith(TESTED_SERIES):
        raise WorkflowError(
            f"the executor slurm-groups needs snakemake-executor-plugin-slurm {TESTED_SERIES}x "
            f"(it sets the plugin's internal status-query interval), found {found}: "
            f"pip install 'snakemake-executor-plugin-slurm=={TESTED_SERIES}*'"
        )


try:
    from snakemake_executor_plugin_slurm import Executor as SlurmExecutor
    from snakemake_executor_plugin_slurm import ExecutorSettings as SlurmSettings
    from snakemake_executor_plugin_slurm import common_settings
except ModuleNotFoundError as missing:  # Snakemake imports every executor it finds at startup
    from snakemake_interface_executor_plugins.executors.remote import RemoteExecutor
    from snakemake_interface_executor_plugins.settings import CommonSettings

    common_settings = CommonSettings(
        non_local_exec=True, implies_no_shared_fs=False, job_deploy_sources=False
    )
    _MISSING = str(missing)

    class Executor(RemoteExecutor):
        """Refuses to start: the SLURM plugin it builds on is not installed."""

        def __new__(cls, *args, **kwargs):
            raise WorkflowError(
                "the executor slurm-groups needs snakemake-executor-plugin-slurm "
                f"(pip install snakemake-executor-plugin-slurm): {_MISSING}"
            )

else:
    __all__ = ["Executor", "ExecutorSettings", "common_settings"]

    @dataclass
    class ExecutorSettings(SlurmSettings):
        """The SLURM plugin's settings, and a cap on its wait between status queries."""

        max_seconds_between_status_checks: int = field(
            default=180,
            metadata={
                "help": "At most this many seconds between two status queries (the SLURM "
                "plugin's own cap: 180). Lower it on a quick queue, so that a job's dependents "
                "are submitted soon after it ends.",
            },
        )

        def __post_init__(self) -> None:
            # settings are made, and refused, before any job is submitted
            check_plugin_version(version("snakemake-executor-plugin-slurm"))
            cap = self.max_seconds_between_status_checks
            if isinstance(cap, bool) or not isinstance(cap, int) or cap <= 0:
                raise WorkflowError(
                    "slurm-groups-max-seconds-between-status-checks must be a positive "
                    f"number of seconds, not {cap!r}"
                )
            super().__post_init__()

    class Executor(SlurmExecutor):
        """The SLURM executor; inside a SLURM job, Snakemake's local executor runs the rules."""

        def additional_general_args(self) -> str:
            # The job's Snakemake gets `--cores` from the profile (RemoteExecutor.get_job_args),
            # the number of CPUs the job asks SLURM for; the local executor runs that many
            # single-threaded rules at once.
            return "--executor local"

        async def sleep(self) -> None:
            cap = self.workflow.executor_settings.max_seconds_between_status_checks
            self.next_seconds_between_status_checks = min(
                self.next_seconds_between_status_checks, cap
            )
            await super().sleep()
