"""Every output's permissions follow the umask, as those of a plain ``open()`` would.

The writers go through temporary files from ``tempfile.mkstemp``, which are created 0600
whatever the umask; an output renamed into place without a chmod stays unreadable to the
group and others (results/tables/ once did).
"""

from __future__ import annotations

import os
import stat

import matplotlib
import numpy as np
import pytest
import xarray as xr
from helpers.datasets import make_landscape
from helpers.records import evaluations, indices, write_records, write_representatives

import critic_landscape.analysis.stats_job as S
import critic_landscape.analysis.tables as T
from critic_landscape.analysis.bootstrap import as_table, correlations
from critic_landscape.analysis.job_json import read_json_files
from critic_landscape.diagnosis.auroc_table import read_auroc_table
from critic_landscape.diagnosis.figures import write_separation_figures
from critic_landscape.figures.interactive import surface_html
from critic_landscape.figures.stats import plot_index_vs_cost
from critic_landscape.figures.style import new_figure, save_figure, save_to
from critic_landscape.files import io

matplotlib.use("Agg")

CASES = [(0o022, 0o644), (0o077, 0o600)]


@pytest.fixture
def umask():
    """Set the process umask for one test, and restore it afterwards."""
    saved = os.umask(0o022)
    os.umask(saved)

    def set_umask(value: int) -> None:
        os.umask(value)

    yield set_umask
    os.umask(saved)


def mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def modes(paths) -> dict[str, str]:
    return {os.path.basename(p): oct(mode(p)) for p in paths}


def no_temporaries(folder) -> list[str]:
    return [p.name for p in folder.rglob("*.tmp")]


@pytest.mark.parametrize(("mask", "expected"), CASES)
def test_tables_follow_the_umask(tmp_path, umask, mask, expected):
    umask(mask)
    ev_paths = write_records(tmp_path, evaluations(), "ev")
    ind_paths = write_records(tmp_path, indices(), "ind")
    reps = write_representatives(tmp_path, ev_paths)
    folder = tmp_path / "results" / "tables"
    outputs = {
        "cross_system_csv": folder / "cross_system.csv",
        "cross_system_md": folder / "cross_system.md",
        "cross_system_tex": folder / "cross_system.tex",
        "runs": folder / "runs.csv",
        "indices_long": folder / "indices_long.csv",
        "indices_summary": folder / "indices_summary.csv",
    }
    written = T.aggregate(ev_paths, ind_paths, reps, outputs, systems=["cartpole", "spacecraft"])
    assert len(written) == len(outputs)
    assert set(modes(written.values()).values()) == {oct(expected)}, modes(written.values())
    assert set(modes(reps).values()) == {oct(expected)}
    assert no_temporaries(tmp_path) == []


@pytest.mark.parametrize(("mask", "expected"), CASES)
def test_statistics_follow_the_umask(tmp_path, umask, mask, expected):
    umask(mask)
    ev_paths = write_records(tmp_path, evaluations(), "ev")
    ind_paths = write_records(tmp_path, indices(), "ind")
    out = S.write_statistics(
        ev_paths, ind_paths, tmp_path / "stats", n_resamples=100, n_permutations=100
    )
    # the workflow's plot_stats draws the figures alone, from the records and auroc.csv
    figures = [tmp_path / "fig" / "index_vs_cost.png", tmp_path / "fig" / "index_vs_cost.pdf"]
    table = as_table(S.stats_frame(read_json_files(ev_paths), read_json_files(ind_paths)))
    plot_index_vs_cost(table, correlations(table, n_permutations=100), *figures, dpi=40)
    auroc = [tmp_path / "fig2" / "auroc_cartpole.png", tmp_path / "fig2" / "auroc_cartpole.pdf"]
    write_separation_figures(
        read_auroc_table(out["auroc"], "separation"), {"cartpole": auroc}, dpi=40
    )
    paths = list(out.values()) + figures + auroc
    assert set(modes(paths).values()) == {oct(expected)}, modes(paths)
    assert no_temporaries(tmp_path) == []


@pytest.mark.parametrize(("mask", "expected"), CASES)
def test_netcdf_json_text_figures_and_html_follow_the_umask(tmp_path, umask, mask, expected):
    umask(mask)
    ds = xr.Dataset({"x": ("i", np.arange(3.0))})
    paths = [
        io.write_netcdf(ds, tmp_path / "a.nc", kind="test", title="t"),
        io.write_json({"a": 1}, tmp_path / "a.json"),
        io.write_text("a\n", tmp_path / "a.md"),
    ]
    fig = new_figure((2, 2), 40)
    fig.add_subplot().plot([0, 1])
    paths += save_figure(fig, tmp_path / "fig" / "a")
    paths += save_to(fig, [tmp_path / "fig" / "b.png"])
    surface_html(make_landscape(), tmp_path / "a.html")
    paths.append(tmp_path / "a.html")
    assert set(modes(paths).values()) == {oct(expected)}, modes(paths)
    assert no_temporaries(tmp_path) == []


def test_a_failed_write_leaves_neither_output_nor_temporary(tmp_path):
    target = tmp_path / "out" / "a.csv"
    with pytest.raises(RuntimeError), io.atomic_open(target) as fh:
        fh.write("half")
        raise RuntimeError("interrupted")
    assert not target.exists()
    assert no_temporaries(tmp_path) == []
