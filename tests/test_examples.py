"""The scripts in examples/ run as a user runs them (a fresh interpreter, small budgets), each
in under 60 s of CPU, print a line per stage and write their run file, landscape and figures;
the docs/landscape.md library example runs as written."""

from __future__ import annotations

import os
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

EXAMPLES = {
    "td3_cleanrl.py": (["--steps", "600", "--hidden", "16", "--resolution", "5"], ["run.nc", "landscape.nc", "figures/contour.png", "figures/surface.png"]),
    "sac_sb3.py": (["--steps", "400", "--hidden", "16", "--resolution", "5", "--eval-episodes", "1"], ["run.nc", "critic.nc", "actor.nc", "critic/contour.png", "actor/surface.png"]),
    "adhdp.py": (["--episodes", "5", "--max-steps", "300", "--resolution", "11"], ["run.nc", "landscape.nc", "figures/contour.png"]),
}  # fmt: skip


@pytest.mark.parametrize("script", sorted(EXAMPLES))
def test_example_runs_in_under_a_minute(script, tmp_path):
    args, outputs = EXAMPLES[script]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}  # fmt: skip
    t0 = time.perf_counter()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run(
        [sys.executable, str(ROOT / "examples" / script), *args, "--out", str(tmp_path)],
        env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.startswith("training "), done.stdout[:300]  # a line per stage
    # each ends with the command that explains the run it made
    assert "critic-landscape explain --run" in done.stdout.splitlines()[-1], done.stdout[-300:]
    for name in outputs:
        assert (tmp_path / name).stat().st_size > 0, name
    print(f"{script}: {cpu:.1f} s CPU, {wall:.1f} s wall")
    # CPU time: what the script costs on one free core (one thread), whatever else the machine
    # runs; the wall time on a shared machine is printed beside it
    assert cpu < 60, f"{script} took {cpu:.1f} s of CPU"


def test_the_library_example_of_docs_landscape_md_runs_as_written():
    text = (ROOT / "docs" / "landscape.md").read_text()
    blocks = re.findall(r"<!-- tested example -->\n```python\n(.*?)```", text, re.S)
    assert len(blocks) == 1, "docs/landscape.md has one tested example block"
    namespace: dict = {}
    exec(compile(blocks[0], "docs/landscape.md", "exec"), namespace)  # noqa: S102
    assert 0 <= namespace["indices"]["sharpness"] < float("inf")
