"""The figures and the table of the critic against the truth and of the closed loop
(critic_landscape.truth.figures, critic_landscape.truth.table) on tiny real files: two cart-pole
runs, their truth files on three batches and their closed-loop files."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from critic_landscape import CriticLandscapeError
from critic_landscape.files.io import open_file
from critic_landscape.files.ncfile import write_file
from critic_landscape.truth.figures import (
    panel_episodes,
    truth_run_figure,
    write_truth_run_figure,
    write_truth_summary_figure,
)
from critic_landscape.truth.table import seed_outcomes, truth_table, write_truth_table

OUTCOMES = {0: "converged", 1: "failed"}


@pytest.fixture(scope="module")
def files(trained_cartpole_run, tmp_path_factory):
    """Truth files (seed 0: own, probe, onpolicy; seed 1: probe) and closed-loop files (both)."""
    from critic_landscape.adhdp.training import train, write_run
    from critic_landscape.closed_loop.closed_loop_file import closed_loop_data_from_run_file
    from critic_landscape.comparable.probe import probe_data
    from critic_landscape.settings.adhdp import resolve_settings
    from critic_landscape.truth.truth_file import truth_data_from_run_file

    d = tmp_path_factory.mktemp("truthfig")
    s1 = resolve_settings("cartpole", overrides={"episodes": 4, "max_steps": 100})
    run1 = write_run(train(s1, seed=1), d / "s1.nc")
    probe = d / "probe.nc"
    pr = probe_data(resolve_settings("cartpole"), {"rollouts": 3, "steps": 30}, "cartpole")
    write_file(pr, probe, "probe")
    run0 = trained_cartpole_run
    made = {
        "own0": truth_data_from_run_file(run0, "all"),
        "probe0": truth_data_from_run_file(run0, [1, 4, "final"], "probe", probe=probe),
        "onpolicy0": truth_data_from_run_file(run0, [1, 8], "onpolicy", pool_runs=[run1]),
        "probe1": truth_data_from_run_file(run1, "all", "probe", probe=probe),
    }
    truth = {}
    for name, ds in made.items():
        truth[name] = write_file(ds, d / f"{name}.nc", "truth")
    loops = {}
    for seed, run, episodes in ((0, run0, [1, 4, "final"]), (1, run1, "all")):
        ds = closed_loop_data_from_run_file(run, episode=episodes, horizon=60, starts=5)
        loops[seed] = write_file(ds, d / f"cl{seed}.nc", "closed_loop")
    return {"truth": truth, "loops": loops, "dir": d}


def test_probe_batch_and_closed_loop_take_episode_lists(files):
    ds = open_file(files["truth"]["probe0"], "truth")
    assert list(ds["episode"].values) == [1, 4, 8]
    assert ds.attrs["mid_episode"] == 4 and ds.attrs["final_episode"] == 8
    own = open_file(files["truth"]["own0"], "truth")
    assert list(own["episode"].values) == [2, 4, 6, 8]
    assert list(open_file(files["loops"][0], "closed_loop")["episode"].values) == [1, 4, 8]


def test_probe_subsample_is_seeded_and_refused_elsewhere(trained_cartpole_run, files):
    from critic_landscape.truth.truth_file import truth_data_from_run_file

    probe = files["dir"] / "probe.nc"
    full = open_file(files["truth"]["probe0"], "truth")
    part = truth_data_from_run_file(trained_cartpole_run, [1], "probe", probe=probe,
                                    probe_size=10)  # fmt: skip
    again = truth_data_from_run_file(trained_cartpole_run, [1], "probe", probe=probe,
                                     probe_size=10)  # fmt: skip
    assert int(np.asarray(part["n_samples"])[0]) == 10 and part.attrs["probe_sample_size"] == 10
    np.testing.assert_array_equal(np.asarray(part["Q"]), np.asarray(again["Q"]))
    # the draw keeps rows of the whole probe, in their order
    rows = full["sample_state"].sel(episode=1).values
    drawn = np.asarray(part["sample_state"])[0]
    idx = [int(np.flatnonzero((rows == x).all(axis=1))[0]) for x in drawn]
    assert idx == sorted(idx)
    np.testing.assert_array_equal(np.asarray(part["Q"])[0], full["Q"].sel(episode=1).values[idx])
    with pytest.raises(CriticLandscapeError, match="only with batch 'probe'"):
        truth_data_from_run_file(trained_cartpole_run, "final", probe_size=10)


def test_panel_episodes():
    assert panel_episodes([1, 4, 11, 50, 100], mid=50, final=100) == [1, 50, 100]
    assert panel_episodes([2, 4, 6, 8]) == [2, 4, 8]
    assert panel_episodes([8]) == [8]
    with pytest.raises(CriticLandscapeError, match="no episode"):
        panel_episodes([])


def test_run_figure_draws_every_batch(files):
    t = files["truth"]
    out = files["dir"] / "fig" / "truth_seed0"
    made = write_truth_run_figure([t["own0"], t["probe0"], t["onpolicy0"]],
                                  [out.with_suffix(".png"), out.with_suffix(".pdf")])  # fmt: skip
    assert all(p.exists() and p.stat().st_size > 0 for p in made)
    fig = truth_run_figure([t["own0"], t["probe0"], t["onpolicy0"]])
    titles = [ax.get_title() for ax in fig.axes]
    assert titles == ["episode 1", "episode 4", "episode 8"]  # early, the run's mid, final
    # every panel names each batch it holds with its numbers from the file
    probe = open_file(t["probe0"], "truth")
    note = fig.axes[2].texts[0].get_text()
    n8 = int(probe["n_samples"].sel(episode=8))
    if float(probe["q_std"].sel(episode=8)) > 0:
        assert f"Pearson {float(probe['pearson'].sel(episode=8)):.2f}" in note
    assert f"{n8} samples" in note or f"n = {n8}" in note
    assert "own steps" not in fig.axes[0].texts[0].get_text()  # episode 1 was not recorded
    with pytest.raises(CriticLandscapeError, match="several runs"):
        truth_run_figure([t["probe0"], t["probe1"]])


def test_constant_q_batch_says_no_variance(files):
    ds = xr.load_dataset(files["truth"]["probe1"])
    ds["Q"][:] = np.where(np.isfinite(ds["Q"].values), -0.5, np.nan)
    ds["q_std"][:] = 0.0
    ds["pearson"][:] = np.nan
    ds["spearman"][:] = np.nan
    path = files["dir"] / "constant.nc"
    ds.to_netcdf(path)
    fig = truth_run_figure([path])
    notes = [ax.texts[0].get_text() for ax in fig.axes if ax.texts]
    assert notes and all("no variance in Q" in n and "Q = -0.5" in n for n in notes)


def test_summary_figure_and_table_hold_the_files_numbers(files):
    t, loops, d = files["truth"], files["loops"], files["dir"]
    truth = [t["own0"], t["probe0"], t["onpolicy0"], t["probe1"]]
    cl = [loops[0], loops[1]]
    made = write_truth_summary_figure(truth, cl, OUTCOMES, [d / "sum.png", d / "sum.pdf"])
    assert all(p.exists() and p.stat().st_size > 0 for p in made)
    paths = write_truth_table(truth, cl, OUTCOMES, d / "t.csv", d / "t.md")
    table = pd.read_csv(paths["csv"])
    assert list(table.columns) == ["system", "row", "seed", "outcome", "episode", "batch",
                                   "n_samples", "pearson", "spearman", "rmse_relative",
                                   "signal_agreement", "signal_strict_share", "actor_agreement",
                                   "actor_strict_share", "roa_share", "roa_low", "roa_high",
                                   "spectral_radius", "limit_cycle_theta_amplitude"]  # fmt: skip
    runs = table[table["row"] == "run"]
    assert len(runs) == sum(open_file(p, "truth").sizes["episode"] for p in truth)
    for name, seed in (("own0", 0), ("probe0", 0), ("onpolicy0", 0), ("probe1", 1)):
        ds = open_file(t[name], "truth")
        cl_ds = open_file(loops[seed], "closed_loop")
        for ep in ds["episode"].values:
            row = runs[(runs["seed"] == seed) & (runs["batch"] == ds.attrs["batch"])
                       & (runs["episode"] == ep)]  # fmt: skip
            assert len(row) == 1 and row["outcome"].iloc[0] == OUTCOMES[seed]
            at = ds.sel(episode=ep)
            for col in ("n_samples", "pearson", "spearman", "rmse_relative"):
                np.testing.assert_allclose(row[col].iloc[0], float(at[col]), rtol=1e-9)
            for col in ("actor_agreement", "signal_strict_share"):
                np.testing.assert_allclose(row[col].iloc[0], float(at[col].mean()), rtol=1e-9)
            for col in ("roa_share", "roa_low", "roa_high", "limit_cycle_theta_amplitude"):
                if ep in cl_ds["episode"].values:
                    want = float(cl_ds[col].sel(episode=ep))
                    np.testing.assert_allclose(row[col].iloc[0], want, rtol=1e-9)
                else:  # seed 0's closed loop holds episodes 1, 4 and 8 only
                    assert np.isnan(row[col].iloc[0])
            assert np.isnan(row["spectral_radius"].iloc[0])  # the cart-pole's relay loop
    # a summary row is the median over the seeds of its outcome, episode and batch
    med = table[(table["row"] == "median") & (table["batch"] == "probe") & (table["episode"] == 4)]
    assert set(med["outcome"]) == {"converged", "failed"}  # both runs hold episode 4
    for outcome, seed in (("converged", 0), ("failed", 1)):
        want = runs[(runs["seed"] == seed) & (runs["batch"] == "probe") & (runs["episode"] == 4)]
        got = med[med["outcome"] == outcome]
        np.testing.assert_allclose(got["roa_share"].iloc[0], want["roa_share"].iloc[0])
    md = paths["md"].read_text()
    assert "## Summary over seeds" in md and "| 0 | converged | 8 | probe |" in md
    frame = truth_table(truth, cl, OUTCOMES)
    assert frame["seed"].dtype == "Int64"
    with pytest.raises(CriticLandscapeError, match="outcome None"):
        truth_table(truth, cl, {0: "converged"})


def test_seed_outcomes_reads_the_evaluation_json(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps({"seed": 3, "failed": False, "diverged": 0}))
    b.write_text(json.dumps({"seed": 4, "failed": False, "diverged": 1}))
    assert seed_outcomes([a, b]) == {3: "converged", 4: "failed"}


def test_spacecraft_summary_shows_the_spectral_radius(tmp_path):
    from critic_landscape.adhdp.training import train, write_run
    from critic_landscape.closed_loop.closed_loop_file import closed_loop_data_from_run_file
    from critic_landscape.settings.adhdp import resolve_settings
    from critic_landscape.truth.figures import truth_summary_figure
    from critic_landscape.truth.truth_file import truth_data_from_run_file

    settings = resolve_settings("spacecraft", overrides={"episodes": 3, "max_steps": 60})
    run = write_run(train(settings, seed=0), tmp_path / "sc.nc")
    truth = write_file(truth_data_from_run_file(run, "all"), tmp_path / "t.nc", "truth")
    loop = closed_loop_data_from_run_file(run, episode="all", horizon=30, starts=3)
    cl = write_file(loop, tmp_path / "c.nc", "closed_loop")
    fig = truth_summary_figure([truth], [cl], {0: "failed"}, batch="own")
    ax_c = fig.axes[2]
    assert "spectral radius" in ax_c.get_title()
    lqr = float(loop.attrs["lqr_spectral_radius"])
    assert any(np.allclose(line.get_ydata(), lqr) for line in ax_c.get_lines())
    table = truth_table([truth], [cl], {0: "failed"})
    runs = table[table["row"] == "run"]
    for ep, radius in zip(loop["episode"].values, loop["spectral_radius"].values, strict=True):
        got = runs.loc[runs["episode"] == ep, "spectral_radius"]
        if len(got):
            np.testing.assert_allclose(got.iloc[0], radius, rtol=1e-12, equal_nan=True)
    assert len(runs) == open_file(truth, "truth").sizes["episode"]


def _script(name: str, tmp_path, **parts) -> None:
    """Run workflow/scripts/{name}.py as Snakemake's script directive would, with a stand-in
    ``snakemake`` object (input, output, params as Snakemake's named lists)."""
    import logging
    import runpy
    import sys
    from pathlib import Path
    from types import SimpleNamespace

    from snakemake.iocontainers import Namedlist, Params

    scripts = Path(__file__).resolve().parents[1] / "workflow" / "scripts"
    sm = SimpleNamespace(
        input=Namedlist(fromdict=parts.get("input", {})),
        output=Namedlist(fromdict=parts["output"]),
        params=Params(fromdict=parts.get("params", {})),
        log=[str(tmp_path / f"{name}.log")], threads=1, rule=name, wildcards={},
    )  # fmt: skip
    saved = sys.stdout, sys.stderr, list(logging.getLogger().handlers), list(sys.path)
    sys.path.insert(0, str(scripts))
    try:
        runpy.run_path(str(scripts / f"{name}.py"), init_globals={"snakemake": sm})
    finally:
        sys.stdout, sys.stderr = saved[0], saved[1]
        logging.getLogger().handlers[:] = saved[2]
        sys.path[:] = saved[3]


def test_workflow_scripts_write_their_outputs(trained_cartpole_run, files, tmp_path):
    d = files["dir"]
    run1 = d / "s1.nc"
    out = {b: str(tmp_path / f"{b}.nc") for b in ("own", "probe", "onpolicy")}
    cl = {0: str(tmp_path / "cl0.nc"), 1: str(tmp_path / "cl1.nc")}
    # episode 50 is beyond the run: left out and named, not an error
    _script("truth", tmp_path, output={"files": [*out.values(), cl[0]]},
            params={"batches": list(out), "episodes": [1, 50, "mid", "final"],
                    "own_episodes": ["mid", "final"],
                    "settings": {"horizon": 30, "starts": 3}},
            input={"run": str(trained_cartpole_run), "records": [],
                   "probe": [str(d / "probe.nc")], "pool": [str(run1)]})  # fmt: skip
    for batch, path in out.items():
        ds = open_file(path, "truth")
        assert ds.attrs["batch"] == batch and list(ds["episode"].values) == (
            [4, 8] if batch == "own" else [1, 4, 8]
        )
        left_out = json.loads(ds.attrs["episodes_left_out"])
        assert left_out == ([] if batch == "own" else ["50: not reached (the run ran 8 episodes)"])
    assert list(open_file(cl[0], "closed_loop")["episode"].values) == [1, 4, 8]
    from critic_landscape.closed_loop.closed_loop_file import closed_loop_data_from_run_file
    from critic_landscape.files.ncfile import write_file

    write_file(
        closed_loop_data_from_run_file(run1, episode=[1, "final"], horizon=30, starts=3),
        cl[1],
        "closed_loop",
    )
    _script("plot_truth", tmp_path, input={"truth": list(out.values())},
            output={"png": str(tmp_path / "r.png"), "pdf": str(tmp_path / "r.pdf")})  # fmt: skip
    evals = []
    for seed, failed in ((0, False), (1, True)):
        evals.append(tmp_path / f"seed{seed}.json")
        evals[-1].write_text(json.dumps({"seed": seed, "failed": failed, "diverged": 0}))
    probe1 = files["truth"]["probe1"]
    summary_input = {"truth": [out["probe"], str(probe1)], "closed_loop": list(cl.values()),
                     "evaluation": [str(p) for p in evals]}  # fmt: skip
    _script("truth_summary", tmp_path, input=summary_input,
            output={k: str(tmp_path / f"s.{k}") for k in ("png", "pdf")})  # fmt: skip
    _script("truth_table", tmp_path, input=summary_input,
            output={k: str(tmp_path / f"s.{k}") for k in ("csv", "md")})  # fmt: skip
    for name in ("r.png", "r.pdf", "s.png", "s.pdf", "s.csv", "s.md"):
        assert (tmp_path / name).stat().st_size > 0
    table = pd.read_csv(tmp_path / "s.csv")
    assert set(table.loc[table["row"] == "run", "outcome"]) == {"converged", "failed"}
