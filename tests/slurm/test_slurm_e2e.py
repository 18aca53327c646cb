"""The workflow under a real SLURM scheduler, end to end (issue: the SLURM profile, run for real).

``tests/slurm/cluster.sh`` starts a single-node cluster (munged, MariaDB, slurmdbd, slurmctld,
slurmd on localhost; as root, installing Debian's packages if needed) and stops it afterwards.
The small test config then runs with ``snakemake --profile <site profile>``, where the site
profile is ``workflow/profiles/slurm`` with its account and partition lines filled in, the
change docs/pipeline.md tells a user to make. One run of the workflow shows:

- the profile's job groups carry the small jobs: a handful of SLURM jobs instead of one per
  rule job (docs/pipeline.md, "Job groups");
- a grouped job killed with ``scancel`` (both attempts of the group of training runs: the
  profile retries once) fails the workflow, which keeps going with the jobs that do not need it
  and then exits non-zero naming the job, the group and SLURM's state CANCELLED;
- ``--rerun-incomplete`` then completes it;
- every job of the two runs went through ``sbatch`` (SLURM's accounting lists each one), with
  the account and partition of the profile, a lone rule's memory and time limit as the profile
  gives them, a group's CPUs as the profile's ``cores`` and its memory and time within what its
  member rules add up to;
- the outputs equal a local ``snakemake -j2`` run's, byte for byte.

These tests are marked ``slurm`` and are not part of the default ``pytest`` run (pyproject's
addopts deselect them); ``.ci/run`` runs them as their own step, ``pytest -m slurm -n 0
tests/slurm`` (one process: one cluster). Where the cluster cannot start, the fixture fails with cluster.sh's reason.
"""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from helpers.workflow import SMALL, make_workdir, tool

ROOT = Path(__file__).resolve().parents[2]
CLUSTER = ROOT / "tests" / "slurm" / "cluster.sh"
PROFILE = ROOT / "workflow" / "profiles" / "slurm" / "config.yaml"
ACCOUNT, PARTITION = "ci", "debug"
# the job killed with scancel: the group of the training runs (group `run`, four runs a job, so
# the small config's four runs are one job), which every landscape and figure needs
KILLED_GROUP = "run"
# files a run writes that record the run itself (timings, logs), not results
RUN_RECORDS = ("benchmarks",)

pytestmark = pytest.mark.slurm


def run(*cmd: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, **kw)


def site_workdir(dest: Path) -> Path:
    """The workflow and the small config in ``dest``, with a site profile in ``dest/site``."""
    make_workdir(dest, SMALL)
    text = PROFILE.read_text()
    site = text.replace("# slurm_account: abc123", f"slurm_account: {ACCOUNT}").replace(
        "# slurm_partition: short", f"slurm_partition: {PARTITION}"
    )
    assert site != text, "the profile no longer has the account and partition lines to fill"
    (dest / "site").mkdir()
    (dest / "site" / "config.yaml").write_text(site)
    return dest


@pytest.fixture(scope="module")
def cluster():
    """A running single-node cluster; fails with cluster.sh's reason when it cannot start."""
    started = run("bash", str(CLUSTER), "start", timeout=600)
    if started.returncode != 0:
        pytest.fail(f"the SLURM cluster did not start:\n{started.stdout}{started.stderr}")
    yield
    run("bash", str(CLUSTER), "stop", timeout=120)


def sacct_jobs() -> dict[str, dict[str, str]]:
    """Every job SLURM's accounting knows: jobid -> fields."""
    fields = [
        "JobIDRaw",
        "JobName",
        "State",
        "Account",
        "Partition",
        "ReqCPUS",
        "ReqMem",
        "Timelimit",
        "ElapsedRaw",
    ]
    proc = run(
        "sacct",
        "-X",
        "-a",
        "-n",
        "--parsable2",
        "--starttime",
        "now-1days",
        f"--format={','.join(fields)}",
    )
    assert proc.returncode == 0, proc.stderr
    rows = [dict(zip(fields, line.split("|"), strict=True)) for line in proc.stdout.splitlines()]
    return {row["JobIDRaw"]: row for row in rows}


SUBMITTED = re.compile(r"has been submitted with SLURM jobid (\d+) \(log: .*?/slurm_logs/([^ )]+)")


def submissions(output: str) -> dict[str, str]:
    """SLURM jobid -> its log path under slurm_logs/ (rule_<rule>/<wildcards>/<jobid>.log)."""
    return dict(SUBMITTED.findall(output))


def snakemake_on_slurm(workdir: Path, *args: str, on_line=None) -> tuple[int, str, float]:
    """Run the workflow with the site profile; returns (exit code, output, seconds).

    on_line(line) is called for every line of output while Snakemake runs.
    """
    cmd = [
        tool("snakemake"),
        "--profile",
        "site",
        "all",
        # the plugin's first status query comes 40 s after a submission by default, and it
        # waits 10 s longer after every query that finds no job finished: far more than these
        # jobs take; a site's queues make those defaults the right ones there
        "--slurm-groups-init-seconds-before-status-checks",
        "5",
        "--slurm-groups-max-seconds-between-status-checks",
        "5",
        *args,
    ]
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        cmd, cwd=workdir, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    lines = []
    for line in proc.stdout:
        lines.append(line)
        if on_line:
            on_line(line)
    code = proc.wait(timeout=1800)
    return code, "".join(lines), time.perf_counter() - t0


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    """The small config run locally with -j2 (the reference outputs)."""
    workdir = site_workdir(tmp_path_factory.mktemp("local"))
    t0 = time.perf_counter()
    proc = run(tool("snakemake"), "-j2", "all", cwd=workdir, timeout=1800)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-4000:]
    print(f"\nlocal run: {time.perf_counter() - t0:.1f} s with -j2")
    return workdir


@pytest.fixture(scope="module")
def slurm_runs(cluster, tmp_path_factory):
    """The small config on SLURM: a first run whose training job is killed (every attempt),
    then ``--rerun-incomplete``. Returns (workdir, first, second) with (code, output, s) each."""
    workdir = site_workdir(tmp_path_factory.mktemp("slurm"))
    killed: list[str] = []

    def kill_the_training_job(line: str) -> None:
        for jobid, log in SUBMITTED.findall(line):
            if log.startswith(f"group_{KILLED_GROUP}_"):
                # cancelled as soon as it is queued: before it can write anything
                run("scancel", jobid, timeout=60)
                killed.append(jobid)

    first = snakemake_on_slurm(workdir, on_line=kill_the_training_job)
    assert len(killed) == 2, f"expected the job and its one retry to be submitted: {killed}"
    second = snakemake_on_slurm(workdir, "--rerun-incomplete")
    print(
        f"\nSLURM runs: {first[2]:.1f} s until the failure, {second[2]:.1f} s to complete "
        f"with --rerun-incomplete; jobs cancelled: {killed}"
    )
    return workdir, first, second, killed


def test_a_cancelled_job_fails_the_workflow_with_a_clear_message(slurm_runs):
    _, (code, output, _), _, killed = slurm_runs
    assert code != 0
    # a failed group job is reported as the group, then each of its jobs by rule and files
    assert f"message: Error in group {KILLED_GROUP}" in output
    assert "Error in rule train:" in output
    assert "output: results/runs/cartpole/seed1.nc" in output
    # keep-going: the jobs that do not need the killed run still ran
    assert "Finished jobid" in output
    assert "Exiting because a job execution failed" in output
    states = sacct_jobs()
    assert all(states[j]["State"].startswith("CANCELLED") for j in killed)


def test_rerun_incomplete_completes_the_workflow(slurm_runs):
    workdir, _, (code, output, _), _ = slurm_runs
    assert code == 0, output[-4000:]
    assert re.search(r"\d+ of \d+ steps \(100%\) done", output)
    # and nothing is left to do
    proc = run(tool("snakemake"), "--profile", "site", "-n", "all", cwd=workdir, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "Nothing to be done" in proc.stdout + proc.stderr


def group_rules(log: str, groups: dict[str, list[str]]) -> tuple[str, list[str]]:
    """(group or rule, its rules) of a SLURM log path: group_<name>_<rules>/.. or rule_<rule>/.."""
    head = log.split("/")[0]
    if head.startswith("rule_"):
        return head, [head.removeprefix("rule_")]
    name = head.removeprefix("group_").split("_")[0]
    assert name in groups, f"{log}: group {name!r} is not in the profile"
    return name, groups[name]


def minutes(timelimit: str) -> int:
    hours, mins, _ = (int(v) for v in timelimit.split(":"))
    return 60 * hours + mins


def test_every_job_went_through_sbatch_with_the_profile_resources(slurm_runs):
    _, first, second, killed = slurm_runs
    submitted = {**submissions(first[1]), **submissions(second[1])}
    profile = yaml.safe_load(PROFILE.read_text())
    default, per_rule = profile["default-resources"], profile["set-resources"]
    groups: dict[str, list[str]] = {}
    for entry in profile["groups"]:
        rule, group = entry.split("=")
        groups.setdefault(group, []).append(rule)
    # the groups carry the per-run and per-representative jobs: before them the small config
    # made 138 SLURM jobs (docs/benchmarks.md B15); the jobs across runs (about 20) stay jobs of their own
    assert len(submitted) - len(killed) <= 32, sorted(submitted.values())
    states = sacct_jobs()
    for jobid, log in submitted.items():
        assert jobid in states, f"SLURM has no record of job {jobid} ({log})"
        row = states[jobid]
        assert row["Account"] == ACCOUNT and row["Partition"] == PARTITION, row
        name, rules = group_rules(log, groups)
        wants = [{**default, **per_rule.get(rule, {})} for rule in rules]
        if name.startswith("rule_"):
            (want,) = wants
            assert row["ReqMem"] == f"{want['mem_mb']}M", (name, row)
            assert minutes(row["Timelimit"]) == int(want["runtime"]), (name, row)
        else:
            # a group job asks for `cores` CPUs (it runs that many members at once), at least
            # one job's memory and at most `cores` jobs' of the largest, and the runtime of its
            # layers in a row
            assert int(row["ReqCPUS"]) <= profile["cores"], (name, row)
            mem = int(row["ReqMem"].removesuffix("M"))
            largest = max(int(w["mem_mb"]) for w in wants)
            assert min(int(w["mem_mb"]) for w in wants) <= mem <= profile["cores"] * largest
            assert minutes(row["Timelimit"]) >= min(int(w["runtime"]) for w in wants), row
        if jobid not in killed:
            assert row["State"] == "COMPLETED", (name, row)


def test_a_group_job_runs_its_rules_side_by_side(slurm_runs):
    """With slurm-groups a group job's Snakemake runs `cores` rules at once: its rules' own
    seconds add up to more than the group jobs' elapsed time (one at a time, as the upstream
    executor runs them, they add up to less)."""
    workdir, first, second, killed = slurm_runs
    submitted = {**submissions(first[1]), **submissions(second[1])}
    profile = yaml.safe_load(PROFILE.read_text())
    grouped = {entry.split("=")[0] for entry in profile["groups"]}
    states = sacct_jobs()
    elapsed = sum(
        int(states[jobid]["ElapsedRaw"])
        for jobid, log in submitted.items()
        if log.startswith("group_") and jobid not in killed
    )
    bench = workdir / "results" / "benchmarks"
    own = sum(
        float(path.read_text().splitlines()[1].split("\t")[0])
        for rule in grouped
        for path in (bench / rule).rglob("*.tsv")
    )
    assert profile["cores"] >= 2
    assert own > 1.2 * elapsed, (own, elapsed)


def result_files(workdir: Path) -> dict[str, bytes]:
    root = workdir / "results"
    return {
        str(p.relative_to(root)): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.relative_to(root).parts[0] not in RUN_RECORDS
    }


def test_outputs_equal_a_local_run_byte_for_byte(slurm_runs, local_run):
    workdir = slurm_runs[0]
    on_slurm, local = result_files(workdir), result_files(local_run)
    assert set(on_slurm) == set(local)
    differ = [name for name in local if on_slurm[name] != local[name]]
    assert not differ, f"{len(differ)} of {len(local)} files differ: {differ[:10]}"
    assert len(local) > 50


def test_the_cluster_honours_memory_limits(cluster, tmp_path):
    """OverMemoryKill: a job step over its --mem is killed, so the profile's mem_mb binds."""
    script = tmp_path / "hog.py"
    script.write_text(
        "import time\nx = bytearray(400 * 2**20)\nx[::4096] = b'1' * len(x[::4096])\ntime.sleep(8)\n"
    )
    proc = run(
        "sbatch",
        "--wait",
        "-A",
        ACCOUNT,
        "-p",
        PARTITION,
        "--mem=100M",
        "-t",
        "2",
        "-o",
        str(tmp_path / "hog.log"),
        "--wrap",
        f"srun {sys.executable} {script}",
        cwd=tmp_path,
        timeout=300,
    )
    assert proc.returncode != 0
    assert "memory limit" in (tmp_path / "hog.log").read_text().lower()
