"""The package's import rules (docs/architecture.md, "Imports"), read from the source, and what
each job's step actually loads, measured in a fresh interpreter."""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "critic_landscape"

# (importer prefix, imported prefix, why): arrows that must never exist.
NEVER = [
    (
        "critic_landscape.landscape",
        "critic_landscape.agents.training",
        "the method never needs the trainer",
    ),
    (
        "critic_landscape.landscape",
        "critic_landscape.agents.kernels",
        "the method never needs the trainer",
    ),
    (
        "critic_landscape.landscape",
        "critic_landscape.agents.reference",
        "the method never needs the trainer",
    ),
    ("critic_landscape.landscape", "critic_landscape.figures", "figures come after the data"),
    ("critic_landscape.analysis", "critic_landscape.figures", "figures come after the data"),
    (
        "critic_landscape.agents",
        "critic_landscape.landscape",
        "training knows nothing of landscapes",
    ),
    ("critic_landscape.agents", "critic_landscape.analysis", "training knows nothing of analysis"),
    ("critic_landscape.agents", "critic_landscape.figures", "training draws nothing"),
    ("critic_landscape.envs", "critic_landscape.agents", "the systems know no controller"),
    ("critic_landscape.envs", "critic_landscape.landscape", "the systems know no controller"),
    ("critic_landscape.figures", "critic_landscape.agents.training", "figures read datasets only"),
    ("critic_landscape.figures", "critic_landscape.agents.kernels", "figures read datasets only"),
    ("critic_landscape.figures", "critic_landscape.landscape.loss", "figures read datasets only"),
    ("critic_landscape.figures", "critic_landscape.landscape.runs", "figures read datasets only"),
    (
        "critic_landscape.figures",
        "critic_landscape.landscape.mlp_engine",
        "figures read datasets only",
    ),
    (
        "critic_landscape.figures",
        "critic_landscape.landscape.mlp_numpy",
        "figures read datasets only",
    ),
    (
        "critic_landscape.figures",
        "critic_landscape.landscape.torch_engine",
        "figures read datasets only",
    ),
    ("critic_landscape.figures", "torch", "figures read datasets only"),
    ("critic_landscape.figures", "sklearn", "figures read datasets only"),
    ("critic_landscape.figures", "numba", "figures read datasets only"),
    ("critic_landscape.analysis", "torch", "tables and statistics read records"),
    ("critic_landscape.analysis", "numba", "tables and statistics read records"),
    ("critic_landscape.landscape", "critic_landscape.sb3", "a landscape is computed from files"),
    ("critic_landscape.landscape", "stable_baselines3", "a landscape is computed from files"),
    ("critic_landscape.landscape", "gymnasium", "a landscape is computed from files"),
    ("critic_landscape.analysis", "critic_landscape.sb3", "tables and statistics read records"),
    ("critic_landscape.agents", "critic_landscape.sb3", "ADHDP needs no stable-baselines3"),
    ("critic_landscape.figures", "stable_baselines3", "figures read datasets only"),
    ("critic_landscape.figures", "critic_landscape.sb3", "figures read datasets only"),
    ("critic_landscape", "snakemake", "the package never imports the workflow"),
    ("critic_landscape", "workflow", "the package never imports the workflow"),
    ("critic_landscape", "_common", "the package never imports the workflow"),
]


def module_name(path: Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path) -> list[tuple[str, list[str], int]]:
    """(module, imported names, line) of every import in a file, relative ones resolved."""
    tree = ast.parse(path.read_text())
    here = module_name(path).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(alias.name, [], node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[: len(package) - node.level + 1] + ([base] if base else []))
            out.append((base, [a.name for a in node.names], node.lineno))
    return out


def source_files() -> list[Path]:
    return sorted((SRC / PACKAGE).rglob("*.py"))


def under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def test_never_arrows():
    found = []
    for path in source_files():
        me = module_name(path)
        for target, names, line in imports_of(path):
            targets = [target] + [f"{target}.{n}" for n in names]
            for importer, imported, why in NEVER:
                if under(me, importer) and any(under(t, imported) for t in targets):
                    found.append(f"{me}:{line} imports {target} ({why})")
    assert not found, "\n".join(found)


def test_no_private_names_across_modules():
    found = []
    for path in source_files():
        me = module_name(path)
        for target, names, line in imports_of(path):
            if under(target, PACKAGE) and target != me:
                private = [n for n in names if n.startswith("_") and not n.startswith("__")]
                if private:
                    found.append(f"{me}:{line} imports {', '.join(private)} from {target}")
    assert not found, "\n".join(found)


def test_no_helper_defined_twice():
    """A top-level function name lives in one module (private helpers included)."""
    homes: dict[str, list[str]] = {}
    for path in source_files():
        tree = ast.parse(path.read_text())
        for node in tree.body:
            if isinstance(node, ast.FunctionDef | ast.ClassDef):
                homes.setdefault(node.name, []).append(module_name(path))
    # main(): the CLI's entry point; __getattr__/__dir__: the lazy package namespaces;
    # learning_rates: the torch reference states the schedule from the settings on purpose,
    # as an oracle for the compiled kernel's (tests compare the two), not a shared helper.
    allowed = {"main", "__getattr__", "__dir__", "learning_rates"}
    twice = {k: v for k, v in homes.items() if len(v) > 1 and k not in allowed}
    assert not twice, twice


def test_every_file_reads_in_one_sitting():
    long = {
        module_name(p): n for p in source_files() if (n := len(p.read_text().splitlines())) > 700
    }
    # kernels.py is one algorithm top to bottom (the ADHDP update of every form), kept whole.
    long.pop("critic_landscape.agents.kernels", None)
    assert not long, long


def loaded_after(code: str) -> set[str]:
    """Top-level packages in sys.modules after running ``code`` in a fresh interpreter."""
    probe = (
        textwrap.dedent(code)
        + "\nimport sys\nprint(' '.join(sorted({m.split('.')[0] for m in sys.modules})))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=300
    )
    return set(out.stdout.split())


HEAVY = {"torch", "sklearn", "scipy", "xarray", "pandas", "numba", "matplotlib"}


@pytest.fixture(scope="module")
def landscape_file(tmp_path_factory):
    from landscape_fixtures import write_synthetic_run

    tmp = tmp_path_factory.mktemp("jobs")
    run = write_synthetic_run(tmp / "run.nc", system="spacecraft", episodes=20, steps=60)
    return run, tmp / "landscape.nc"


def test_the_landscape_and_indices_jobs_load_only_what_they_compute(landscape_file):
    run, out = landscape_file
    landscape_job = f"""
        from critic_landscape.landscape.dataset import write_landscape
        from critic_landscape.landscape.runs import landscape_data_from_run_file
        data = landscape_data_from_run_file({str(run)!r}, projection="pca", episode="final", resolution=21)
        assert data.attrs["engine"] == "numpy"
        write_landscape(data, {str(out)!r})
    """
    assert not loaded_after(landscape_job) & HEAVY
    indices_job = f"""
        from critic_landscape.analysis.records import indices_record
        from critic_landscape.io import write_json
        record = indices_record({str(out)!r}, None, None, None, "spacecraft", 0, "pca", "final")
        assert record["plane_log_kappa"] is not None
    """
    assert not loaded_after(indices_job) & HEAVY
    # the random plane needs nothing more
    random_job = landscape_job.replace('projection="pca"', 'projection="random"')
    assert not loaded_after(random_job) & HEAVY


def test_the_comparable_job_loads_only_what_it_computes(landscape_file):
    """The per-run comparable job: numpy and netCDF4, and numba only for its fused grids."""
    run, out = landscape_file
    job = f"""
        from critic_landscape.analysis.records import indices_record
        from critic_landscape.landscape.comparable import comparable_landscapes, write_comparable
        made = comparable_landscapes({str(run)!r}, [("matched", "pca", "final"), ("matched", "random", "mid")],
            matched_steps=9, scale="shared", resolution=11, uncertainty={{"resamples": 5}}, engine=ENGINE)
        for i, (_, _, _, data) in enumerate(made):
            path = write_comparable(data, {str(out)!r}.replace(".nc", f"_c{{i}}.nc"))
            assert indices_record(path, None, None, None, "spacecraft", 0, "pca", "final")["defined"]
    """
    assert not loaded_after(job.replace("ENGINE", '"numpy"')) & HEAVY
    # numba's own import loads scipy
    assert loaded_after(job.replace("ENGINE", '"mlp"')) & HEAVY == {"numba", "scipy"}


def test_the_actor_landscape_job_and_its_indices_load_only_what_they_compute(landscape_file):
    run, out = landscape_file
    actor_out = out.with_name("actor_landscape.nc")
    actor_job = f"""
        from critic_landscape.landscape.actor import (
            actor_landscape_data_from_run_file,
            write_actor_landscape,
        )
        data = actor_landscape_data_from_run_file({str(run)!r}, projection="pca", episode="final", resolution=21)
        assert data.attrs["engine"] == "numpy"
        write_actor_landscape(data, {str(actor_out)!r})
    """
    assert not loaded_after(actor_job) & HEAVY
    indices_job = f"""
        from critic_landscape.analysis.records import indices_record
        record = indices_record({str(actor_out)!r}, None, None, None, "spacecraft", 0, "pca", "final")
        assert record["plane_log_kappa"] is not None
    """
    assert not loaded_after(indices_job) & HEAVY
    filter_job = actor_job.replace('projection="pca"', 'projection="filter"')
    assert not loaded_after(filter_job) & HEAVY


@pytest.fixture(scope="module")
def step_run_file(tmp_path_factory):
    """A run file with the per-step record variables the trajectory and state-TD map read."""
    from test_trajectory import step_run_dataset

    from critic_landscape.io import write_netcdf

    tmp = tmp_path_factory.mktemp("framework_jobs")
    ds = step_run_dataset("spacecraft", episodes=20, steps=60)
    return write_netcdf(ds, tmp / "run.nc", kind="run", title="run"), tmp


def test_the_trajectory_and_state_td_jobs_load_only_what_they_compute(step_run_file):
    run, tmp = step_run_file
    # the trajectory's own work on a PCA plane of the actor weights (the CLI's plane comes from
    # landscape.actor; tests/test_framework_cli.py checks the whole job)
    trajectory_job = f"""
        from critic_landscape.landscape.projection import pca_plane
        from critic_landscape.landscape.trajectory import (
            TRAJECTORY_RUN_VARIABLES, read_run_steps, trajectory_data, write_trajectory,
        )
        ds = read_run_steps({str(run)!r}, variables=TRAJECTORY_RUN_VARIABLES)
        w = ds["actor_weights"]
        write_trajectory(trajectory_data(ds, pca_plane(w, w[-1]), 20), {str(tmp / "t.nc")!r})
    """
    assert not loaded_after(trajectory_job) & HEAVY
    state_td_job = f"""
        from critic_landscape.landscape.state_td import state_td_data_from_run_file, write_state_td
        data = state_td_data_from_run_file({str(run)!r}, episode="final", bins=25)
        write_state_td(data, {str(tmp / "s.nc")!r})
    """
    assert not loaded_after(state_td_job) & HEAVY


def test_the_trainer_loads_no_torch_and_figures_no_torch_or_sklearn():
    assert "torch" not in loaded_after("import critic_landscape.agents.training")
    figures = [p for p in (SRC / PACKAGE / "figures").glob("*.py") if p.name != "__init__.py"]
    code = "\n".join(f"import {module_name(p)}" for p in figures)
    assert not loaded_after(code) & {"torch", "sklearn", "numba"}
