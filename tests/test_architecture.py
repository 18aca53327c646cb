"""The package's import rules (docs/architecture.md, "Imports"), read from the source, and what
each job's step actually loads, measured in a fresh interpreter."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from helpers.imports import HEAVY, loaded_after

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "critic_landscape"

# (importer prefix, imported prefix, why): arrows that must never exist.
NEVER = [
    (
        "critic_landscape.landscape",
        "critic_landscape.adhdp.training",
        "the method never needs the trainer",
    ),
    (
        "critic_landscape.landscape",
        "critic_landscape.adhdp.kernels",
        "the method never needs the trainer",
    ),
    (
        "critic_landscape.landscape",
        "critic_landscape.adhdp.reference",
        "the method never needs the trainer",
    ),
    ("critic_landscape.landscape", "critic_landscape.figures", "figures come after the data"),
    ("critic_landscape.analysis", "critic_landscape.figures", "figures come after the data"),
    (
        "critic_landscape.adhdp",
        "critic_landscape.landscape",
        "training knows nothing of landscapes",
    ),
    ("critic_landscape.adhdp", "critic_landscape.analysis", "training knows nothing of analysis"),
    ("critic_landscape.adhdp", "critic_landscape.figures", "training draws nothing"),
    ("critic_landscape.envs", "critic_landscape.adhdp", "the systems know no controller"),
    ("critic_landscape.envs", "critic_landscape.landscape", "the systems know no controller"),
    ("critic_landscape.figures", "critic_landscape.adhdp.training", "figures read datasets only"),
    ("critic_landscape.figures", "critic_landscape.adhdp.kernels", "figures read datasets only"),
    ("critic_landscape.figures", "critic_landscape.landscape.loss", "figures read datasets only"),
    (
        "critic_landscape.figures",
        "critic_landscape.landscape.run_landscape",
        "figures read datasets only",
    ),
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
    ("critic_landscape.adhdp", "critic_landscape.sb3", "ADHDP needs no stable-baselines3"),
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


def module_imports() -> dict[str, set[str]]:
    """Each module of the package -> the package modules it imports (anywhere in its source, a
    function's deferred import included; a package's ``__init__`` counts as a module only where
    it is imported by name)."""
    modules = {module_name(p): p for p in source_files()}
    graph: dict[str, set[str]] = {}
    for me, path in modules.items():
        found = set()
        for target, names, _ in imports_of(path):
            subs = {f"{target}.{n}" for n in names} & set(modules)
            found |= subs
            if target in modules and (not names or len(subs) < len(names)):
                found.add(target)
        graph[me] = {m for m in found - {me} if modules[m].name != "__init__.py"}
    return graph


def test_no_import_circle():
    """No module reaches itself through imports (deferred ones included): each step's modules
    sit below the ones that call them."""
    graph = module_imports()
    circles = []
    for start in sorted(graph):
        seen, stack = set(), [(start, (start,))]
        while stack:
            node, path = stack.pop()
            for nxt in sorted(graph[node]):
                if nxt == start:
                    circles.append(" -> ".join((*path, start)))
                elif nxt not in seen:
                    seen.add(nxt)
                    stack.append((nxt, (*path, nxt)))
    assert not circles, "\n".join(sorted(set(circles)))


def test_every_file_reads_in_one_sitting():
    long = {
        module_name(p): n for p in source_files() if (n := len(p.read_text().splitlines())) > 600
    }
    # kernels.py is one algorithm top to bottom (the ADHDP update of every form), kept whole.
    long.pop("critic_landscape.adhdp.kernels", None)
    assert not long, long


def test_no_room_holds_more_than_twelve_modules():
    """A newcomer reads a room's file list at a glance (at most 12 modules each)."""
    package = SRC / PACKAGE
    crowded = {
        room.name: n
        for room in package.iterdir()
        if room.is_dir() and (room / "__init__.py").exists()
        if (n := len([p for p in room.glob("*.py") if p.name != "__init__.py"])) > 12
    }
    assert not crowded, crowded


@pytest.fixture(scope="module")
def landscape_file(tmp_path_factory):
    from helpers.runs import write_run_dataset

    tmp = tmp_path_factory.mktemp("jobs")
    run = write_run_dataset(tmp / "run.nc", model="spacecraft", episodes=20, steps=60)
    return run, tmp / "landscape.nc"


def test_the_landscape_and_indices_jobs_load_only_what_they_compute(landscape_file):
    run, out = landscape_file
    landscape_job = f"""
        from critic_landscape.files.ncfile import write_file
        from critic_landscape.landscape.run_landscape import landscape_data_from_run_file
        data = landscape_data_from_run_file({str(run)!r}, projection="pca", episode="final", resolution=21)
        assert data.attrs["engine"] == "numpy"
        write_file(data, {str(out)!r}, "landscape")
    """
    assert not loaded_after(landscape_job) & HEAVY
    indices_job = f"""
        from critic_landscape.analysis.job_json import indices_json
        from critic_landscape.files.io import write_json
        record = indices_json({str(out)!r}, None, None, None, "spacecraft", 0, "pca", "final")
        assert record["plane_log_kappa"] is not None
    """
    assert not loaded_after(indices_job) & HEAVY
    # the random plane needs nothing more
    random_job = landscape_job.replace('projection="pca"', 'projection="random"')
    assert not loaded_after(random_job) & HEAVY


def test_planning_the_workflow_loads_nothing_heavy():
    """What workflow/rules/common.smk runs whenever Snakemake starts (every dry run, and every
    SLURM job's own Snakemake): the plan of the config, its checks (the probe settings'
    included) and its target lists, import no dynamics and no numba."""
    config = Path(__file__).resolve().parents[1] / "config.yaml"
    job = f"""
        import yaml
        from critic_landscape.files import layout
        from critic_landscape.settings.plan import Plan
        plan = Plan.from_config(yaml.safe_load(open({str(config)!r})))
        assert plan.probe_settings and plan.settings and layout.RUN
        assert plan.all_targets({{s: {{"failed": 0}} for s in plan.systems}})
    """
    assert not loaded_after(job) & HEAVY


def test_the_comparable_job_loads_only_what_it_computes(landscape_file):
    """The per-run comparable job: numpy and netCDF4, and numba only for its fused grids."""
    run, out = landscape_file
    job = f"""
        from critic_landscape.analysis.job_json import indices_json
        from critic_landscape.comparable.landscapes import comparable_landscapes, write_comparable
        made = comparable_landscapes({str(run)!r}, [("matched", "pca", "final"), ("matched", "random", "mid")],
            matched_steps=9, scale="shared", resolution=11, uncertainty={{"resamples": 5}}, engine=ENGINE)
        for i, (_, _, _, data) in enumerate(made):
            path = write_comparable(data, {str(out)!r}.replace(".nc", f"_c{{i}}.nc"))
            assert indices_json(path, None, None, None, "spacecraft", 0, "pca", "final")["defined"]
    """
    assert not loaded_after(job.replace("ENGINE", '"numpy"')) & HEAVY
    # numba's own import loads scipy
    assert loaded_after(job.replace("ENGINE", '"mlp"')) & HEAVY == {"numba", "scipy"}


def test_the_actor_landscape_job_and_its_indices_load_only_what_they_compute(landscape_file):
    run, out = landscape_file
    actor_out = out.with_name("actor_landscape.nc")
    actor_job = f"""
        from critic_landscape.framework.actor_landscape import (
            actor_landscape_data_from_run_file,
        )
        from critic_landscape.files.ncfile import write_file
        data = actor_landscape_data_from_run_file({str(run)!r}, projection="pca", episode="final", resolution=21)
        assert data.attrs["engine"] == "numpy"
        write_file(data, {str(actor_out)!r}, "actor_landscape")
    """
    assert not loaded_after(actor_job) & HEAVY
    indices_job = f"""
        from critic_landscape.analysis.job_json import indices_json
        record = indices_json({str(actor_out)!r}, None, None, None, "spacecraft", 0, "pca", "final")
        assert record["plane_log_kappa"] is not None
    """
    assert not loaded_after(indices_job) & HEAVY
    filter_job = actor_job.replace('projection="pca"', 'projection="filter"')
    assert not loaded_after(filter_job) & HEAVY


@pytest.fixture(scope="module")
def step_run_file(tmp_path_factory):
    """A run file with the per-step record variables the trajectory and state-TD map read."""
    from helpers.runs import STEP_RUN, run_dataset

    from critic_landscape.files.io import write_netcdf

    tmp = tmp_path_factory.mktemp("framework_jobs")
    ds = run_dataset("spacecraft", episodes=20, steps=60, **STEP_RUN)
    return write_netcdf(ds, tmp / "run.nc", kind="run", title="run"), tmp


def test_the_trajectory_and_state_td_jobs_load_only_what_they_compute(step_run_file):
    run, tmp = step_run_file
    # the trajectory's own work on a PCA plane of the actor weights (the CLI's plane comes from
    # landscape.actor; tests/test_framework_cli.py checks the whole job)
    trajectory_job = f"""
        from critic_landscape.landscape.projection import pca_plane
        from critic_landscape.framework.tbw_trajectory import (
            TRAJECTORY_RUN_VARIABLES, read_run_steps, trajectory_data,
        )
        from critic_landscape.files.ncfile import write_file
        ds = read_run_steps({str(run)!r}, variables=TRAJECTORY_RUN_VARIABLES)
        w = ds["actor_weights"]
        write_file(trajectory_data(ds, pca_plane(w, w[-1]), 20), {str(tmp / "t.nc")!r}, "trajectory")
    """
    assert not loaded_after(trajectory_job) & HEAVY
    state_td_job = f"""
        from critic_landscape.framework.state_td import state_td_data_from_run_file
        from critic_landscape.files.ncfile import write_file
        data = state_td_data_from_run_file({str(run)!r}, episode="final", bins=25)
        write_file(data, {str(tmp / "s.nc")!r}, "state_td")
    """
    assert not loaded_after(state_td_job) & HEAVY


def test_the_trainer_loads_no_torch_and_figures_no_torch_or_sklearn():
    assert "torch" not in loaded_after("import critic_landscape.adhdp.training")
    figures = [p for p in (SRC / PACKAGE / "figures").glob("*.py") if p.name != "__init__.py"]
    code = "\n".join(f"import {module_name(p)}" for p in figures)
    assert not loaded_after(code) & {"torch", "sklearn", "numba"}


# --- the tests' own rules --------------------------------------------------------------------------

TESTS = Path(__file__).resolve().parent
# variables that only a run file has (a trajectory or state-TD dataset has episode_length,
# step_episode...): a Dataset built with one of them is a generator of run files
RUN_ONLY = {
    "critic_weights",
    "actor_weights",
    "critic_weights_initial",
    "actor_weights_initial",
    "record_episode",
    "record_critic_input",
    "dJ_du",
}
RUN_GENERATOR_HOME = TESTS / "helpers" / "runs.py"


def files_of_tests() -> list[Path]:
    """Every Python file of tests/: test modules, conftest.py, tests/helpers."""
    return sorted(p for p in TESTS.rglob("*.py") if "__pycache__" not in p.parts)


def test_no_test_module_imports_another():
    """What test modules share lives in tests/helpers or tests/conftest.py: a test module is
    never imported, by a test module or by a helper (nor is conftest.py imported by name)."""
    found = []
    for path in files_of_tests():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                targets = [node.module or ""]
            else:
                continue
            for target in targets:
                top = target.split(".")[0]
                if top.startswith("test_") or top == "conftest":
                    found.append(f"{path.relative_to(TESTS)}:{node.lineno} imports {target}")
    assert not found, "\n".join(found)


def built_run_datasets(path: Path) -> list[int]:
    """Lines of ``Dataset(...)`` calls in ``path`` whose variables include a run-only one."""
    lines = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
        if name != "Dataset":
            continue
        data = [*node.args[:1], *(k.value for k in node.keywords if k.arg == "data_vars")]
        keys = {
            k.value
            for d in data
            if isinstance(d, ast.Dict)
            for k in d.keys
            if isinstance(k, ast.Constant) and isinstance(k.value, str)
        }
        if keys & RUN_ONLY:
            lines.append(node.lineno)
    return lines


def run_variables_set_by_helpers(path: Path) -> list[str]:
    """Module-level helper functions of ``path`` (neither tests nor fixtures) that set a
    run-only or ``record_*`` variable of a dataset (``ds["record_td_error"] = ...``): generators
    of run files made by changing one."""
    found = []
    for fn in ast.parse(path.read_text()).body:
        if not isinstance(fn, ast.FunctionDef) or fn.name.startswith("test_"):
            continue
        if any("fixture" in ast.unparse(d) for d in fn.decorator_list):
            continue
        for node in ast.walk(fn):
            if not isinstance(node, ast.Assign):
                continue
            for target in node.targets:
                key = target.slice if isinstance(target, ast.Subscript) else None
                if isinstance(key, ast.Constant) and isinstance(key.value, str):
                    if key.value in RUN_ONLY or key.value.startswith("record_"):
                        found.append(f"{fn.name}:{node.lineno} sets {key.value}")
    return found


def test_every_synthetic_run_file_comes_from_one_generator():
    """tests/helpers/runs.py builds every synthetic run dataset (run_dataset); no other test
    file builds one (a test may change or drop variables of one it was given)."""
    assert built_run_datasets(RUN_GENERATOR_HOME), "the generator itself is no longer found"
    elsewhere = {
        str(p.relative_to(TESTS)): lines
        for p in files_of_tests()
        if p != RUN_GENERATOR_HOME and (lines := built_run_datasets(p))
    }
    assert not elsewhere, elsewhere
    changed = {
        str(p.relative_to(TESTS)): found
        for p in files_of_tests()
        if p != RUN_GENERATOR_HOME and (found := run_variables_set_by_helpers(p))
    }
    assert not changed, changed
    # and there it is one public function, with its writer
    tree = ast.parse(RUN_GENERATOR_HOME.read_text())
    public = {
        n.name for n in tree.body if isinstance(n, ast.FunctionDef) and not n.name.startswith("_")
    }
    assert {"run_dataset", "write_run_dataset"} <= public
    assert not {n for n in public if "run" in n} - {"run_dataset", "write_run_dataset"}
