"""Fixtures shared by the test modules.

Synthetic run files come from the one generator, tests/helpers/runs.py (``run_dataset``,
``write_run_dataset``); ``run_file`` writes one into the test's temporary directory. The
session-scoped fixtures hold the expensive artefacts that several modules read, made once per
session: a real tiny cart-pole training run and a tiny SAC run, and the small workflow run
(``small_run``, made once for all pytest-xdist workers). They must be read, never changed: a test
that changes the small run works on ``small_copy``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from helpers.runs import write_run_dataset

# The small workflow run's file is collected first and the file that reruns it last: pytest-xdist
# (--dist loadfile) hands files out in collection order, so one worker makes the run while the
# other goes through the unit tests, and the reruns find it made instead of waiting for it.
FIRST, LAST = "test_workflow.py", "test_workflow_reruns.py"


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    items.sort(key=lambda item: {FIRST: 0, LAST: 2}.get(item.path.name, 1))  # a stable sort


@pytest.fixture
def run_file(tmp_path) -> Callable[..., Path]:
    """``run_file(name="run.nc", **run_dataset keywords)``: a synthetic run file in tmp_path."""

    def make(name: str = "run.nc", **kwargs) -> Path:
        return write_run_dataset(tmp_path / name, **kwargs)

    return make


@pytest.fixture(scope="session")
def trained_cartpole_run(tmp_path_factory) -> Path:
    """A real (tiny) cart-pole run of seed 0, 8 episodes of at most 200 steps, recording
    episodes 2, 4 (mid), 6 and 8 (final) while training (tests/test_curvature.py,
    tests/test_evolution.py)."""
    from critic_landscape.adhdp.training import train, write_run
    from critic_landscape.settings.adhdp import resolve_settings

    settings = resolve_settings(
        "cartpole", overrides={"episodes": 8, "max_steps": 200, "snapshot_episodes": [2, 4, 6]}
    )
    return write_run(train(settings, seed=0), tmp_path_factory.mktemp("trained") / "cp.nc")


@pytest.fixture(scope="session")
def sac_spacecraft_300(tmp_path_factory):
    """(run file, model) of ``helpers.offpolicy.learn(SAC, path)`` (300 steps, seed 3, the
    recorder on), trained on one torch thread (tests/test_offpolicy.py,
    tests/test_td_spectrum.py)."""
    import torch
    from helpers.offpolicy import learn
    from stable_baselines3 import SAC

    path = tmp_path_factory.mktemp("sac300") / "sac.nc"
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        model, _ = learn(SAC, path)
    finally:
        torch.set_num_threads(before)
    return path, model


@pytest.fixture(scope="session")
def small_run(tmp_path_factory):
    """The small workflow (tests/data/config.small.yaml) run once with -j2 for the session, in a
    directory every pytest-xdist worker reads (``helpers.workflow.shared_run``): a
    ``WorkflowRun`` (workdir, returncode, output, seconds)."""
    from helpers.workflow import SMALL, shared_run

    # a loaded machine can take several times the idle run's minutes: the timing is asserted
    # in tests/test_workflow.py
    run = shared_run(tmp_path_factory, "small", SMALL, timeout=1800)
    assert run.returncode == 0, run.output[-6000:]
    print(f"\nsmall workflow: {run.seconds:.1f} s with -j2")
    return run


@pytest.fixture
def small_copy(small_run, tmp_path) -> Path:
    """A copy of the small run's directory that the test may change (hard-linked results,
    ``helpers.workflow.linked_copy``)."""
    from helpers.workflow import linked_copy

    return linked_copy(small_run.workdir, tmp_path / "small")
