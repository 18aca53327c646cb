"""The settings sweep: the indices of a small landscape as epsilon, rho, fit radius,
margin, resolution and the plane seed vary; the summary over runs and its figure."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.runs import write_run_dataset
from matplotlib.image import imread

from critic_landscape import CriticLandscapeError
from critic_landscape.comparable.settings_sweep import (
    SWEPT_INDICES,
    check_sweep_grid,
    run_settings_sweep,
    sweep_landscape,
    system_settings_sweep,
)
from critic_landscape.diagnosis.auroc_table import AUROC_TABLES, read_auroc_table
from critic_landscape.diagnosis.figures import plot_settings_sweep
from critic_landscape.diagnosis.settings_sweep import (
    sweep_runs_frame,
    sweep_table,
    write_settings_sweep,
)
from critic_landscape.indices.compute import compute_indices
from critic_landscape.landscape.run_landscape import landscape_data_from_run_file

GRID = {
    "epsilon": [0.05, 0.1, 0.2],
    "rho": [0.05, 0.1, 0.3],
    "fit_radius": [0.2, 4.0],  # the thin synthetic grid enlarges small fit radii
    "margin": [0.25, 0.5],
    "resolution": [9, 11],
    "plane_seed": [0, 1],
}
BASE = {"resolution": 11, "margin": 0.25, "plane_seed": 0}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("settings_sweep")
    return [
        write_run_dataset(tmp / f"seed{s}.nc", model="spacecraft", episodes=12, steps=40, seed=s)
        for s in range(4)
    ]


def by(records, setting):
    return {r["value"]: r for r in records if r["setting"] == setting}


def test_one_run_varies_each_setting_alone(runs):
    records = run_settings_sweep(runs[0], "random", GRID, BASE)
    assert [r["setting"] for r in records] == [
        s for s in GRID for _ in GRID[s]
    ]  # every value of every setting, in order
    base = compute_indices(
        landscape_data_from_run_file(runs[0], "random", resolution=11, margin=0.25, seed=0)
    )
    eps, rho, fit = by(records, "epsilon"), by(records, "rho"), by(records, "fit_radius")
    # the base values reproduce the pipeline's indices
    for rec in (eps[0.1], rho[0.1], fit[0.2], by(records, "margin")[0.25]):
        assert rec["is_base"]
        assert rec["sharpness"] == pytest.approx(base["sharpness"])
        assert rec["basin_area_fraction"] == pytest.approx(base["basin_area_fraction"])
    # epsilon moves sharpness only, rho the basins only, the fit radius log kappa only
    assert eps[0.05]["sharpness"] != eps[0.2]["sharpness"]
    assert eps[0.05]["basin_area_fraction"] == eps[0.2]["basin_area_fraction"]
    assert rho[0.05]["basin_area_fraction"] <= rho[0.3]["basin_area_fraction"]
    assert rho[0.05]["sharpness"] == rho[0.3]["sharpness"]
    assert fit[0.2]["sharpness"] == fit[4.0]["sharpness"]
    assert fit[0.2]["hessian_fit_points"] < fit[4.0]["hessian_fit_points"]
    assert fit[0.2]["log_kappa"] != fit[4.0]["log_kappa"]
    assert fit[4.0]["fit_radius_used_relative"] == pytest.approx(4.0)
    # margin: a wider grid, the same plane Hessian at the centre
    margin = by(records, "margin")
    assert margin[0.5]["reference_half_extent"] == pytest.approx(
        margin[0.25]["reference_half_extent"] * 1.5 / 1.25
    )
    assert margin[0.5]["plane_log_kappa"] == pytest.approx(margin[0.25]["plane_log_kappa"])
    # another random plane: another plane Hessian
    seeds = by(records, "plane_seed")
    assert seeds[0]["is_base"] and not seeds[1]["is_base"]
    assert seeds[0]["plane_log_kappa"] != seeds[1]["plane_log_kappa"]
    assert by(records, "resolution")[9]["sharpness"] != by(records, "resolution")[11]["sharpness"]
    # the pca plane has no seed: no plane_seed records
    pca = run_settings_sweep(runs[0], "pca", GRID, BASE)
    assert "plane_seed" not in {r["setting"] for r in pca}


def test_bad_grids_and_batches_are_refused_by_name(runs):
    with pytest.raises(CriticLandscapeError, match="unknown index setting"):
        check_sweep_grid({"epsilonn": [0.1]})
    with pytest.raises(CriticLandscapeError, match="odd integer"):
        check_sweep_grid({"resolution": [10]})
    with pytest.raises(CriticLandscapeError, match="positive fraction"):
        check_sweep_grid({"epsilon": [0.0]})
    with pytest.raises(CriticLandscapeError, match="duplicate"):
        check_sweep_grid({"rho": [0.1, 0.1]})
    with pytest.raises(CriticLandscapeError, match="takes no batch options"):
        sweep_landscape(runs[0], "pca", 11, 0.25, 0, batch_options={"probe": "p.nc"})
    with pytest.raises(CriticLandscapeError, match="takes no option not_an_option"):
        sweep_landscape(
            runs[0], "pca", 11, 0.25, 0, batch="probe", batch_options={"not_an_option": 1}
        )
    with pytest.raises(CriticLandscapeError, match="unknown batch"):
        sweep_landscape(runs[0], "pca", 11, 0.25, 0, batch="replay")
    # the options it passes through are keywords of the comparable landscape's builder
    import inspect

    from critic_landscape.comparable.landscapes import BATCH_OPTIONS, comparable_landscape_data

    assert set(BATCH_OPTIONS) <= set(inspect.signature(comparable_landscape_data).parameters)


def test_the_probe_batch_is_the_comparable_landscapes_batch(runs, tmp_path):
    """On the probe (and matched) batch, the sweep's base landscape is the comparable
    landscape of the same settings, and its indices follow from it."""
    from critic_landscape.comparable.landscapes import comparable_landscape_data
    from critic_landscape.comparable.probe import probe_data
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.settings.adhdp import resolve_settings
    from critic_landscape.settings.probe import probe_settings

    settings = resolve_settings("spacecraft", None)
    small = {"rollouts": 2, "steps": 40}
    probe = write_file(
        probe_data(settings, probe_settings("spacecraft", small), "spacecraft"),
        tmp_path / "probe.nc",
        "probe",
    )
    options = {"probe": probe, "scale": "shared", "shared_extent": 0.25}
    mine = sweep_landscape(runs[0], "random", 11, 0.25, 0, batch="probe", batch_options=options)
    theirs = comparable_landscape_data(
        runs[0], "random", batch="probe", resolution=11, margin=0.25, seed=0, **options
    )
    assert np.array_equal(mine["loss"], theirs["loss"])
    assert mine.attrs["batch"] == "probe"
    records = run_settings_sweep(
        runs[0], "random", {"epsilon": [0.1]}, BASE, batch="probe", batch_options=options
    )
    assert records[0]["batch"] == "probe" and records[0]["error"] == ""
    assert records[0]["sharpness"] is not None
    # a matched batch longer than the episode is an error record, never a shorter batch
    long = run_settings_sweep(
        runs[0],
        "random",
        {"epsilon": [0.1]},
        BASE,
        batch="matched",
        batch_options={"matched_steps": 10_000},
    )
    assert long[0]["sharpness"] is None and "10000" in long[0]["error"]


def test_summary_over_runs_and_its_figure(runs, tmp_path):
    records = system_settings_sweep(
        runs, [("spacecraft", s) for s in range(4)], "random", GRID, BASE
    )
    evaluations = [
        {"system": "spacecraft", "seed": s, "failed": s >= 2, "diverged": False} for s in range(4)
    ]
    frame = sweep_runs_frame(records, evaluations, SWEPT_INDICES)
    assert list(frame["converged"].groupby(frame["seed"]).first()) == [1, 1, 0, 0]
    table = sweep_table(frame, SWEPT_INDICES, n_resamples=100, n_permutations=100)
    assert list(table.columns) == list(AUROC_TABLES["settings_sweep"].names)
    n_values = sum(len(v) for v in GRID.values())
    assert len(table) == n_values * len(SWEPT_INDICES)
    row = table[(table["setting"] == "epsilon") & (table["index"] == "sharpness")]
    values = frame[(frame["setting"] == "epsilon") & (frame["value"] == 0.1)]["sharpness"]
    assert row[row["value"] == 0.1]["median"].iloc[0] == pytest.approx(np.median(values))
    assert (table["n_converged"] == 2).all() and (table["n_failed"] == 2).all()
    assert table["auroc"].between(0, 1).all()
    paths = write_settings_sweep(
        records,
        evaluations,
        SWEPT_INDICES,
        tmp_path / "settings_sweep_spacecraft.csv",
        tmp_path / "settings_sweep_spacecraft_runs.csv",
        n_resamples=100,
        n_permutations=100,
    )
    back = read_auroc_table(paths["table"], "settings_sweep")
    png, pdf = tmp_path / "settings_sweep_spacecraft.png", tmp_path / "s.pdf"
    assert plot_settings_sweep(back, "spacecraft", [png, pdf], dpi=60) == png
    img = imread(png)
    assert img[..., :3].std() > 0.05 and pdf.read_bytes().startswith(b"%PDF")
    with pytest.raises(CriticLandscapeError, match="no settings-sweep rows"):
        plot_settings_sweep(back, "cartpole", [png])
