"""Aggregation of evaluation and indices JSON files into Table 1 and the tidy tables."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from helpers.datasets import write
from helpers.records import evaluations, indices, write_records, write_representatives
from helpers.runs import run_dataset

import critic_landscape.analysis.frames as F
import critic_landscape.analysis.job_json as R
import critic_landscape.analysis.representatives as Rep
import critic_landscape.analysis.stats_job as S
import critic_landscape.analysis.tables as T
from critic_landscape import CriticLandscapeError
from critic_landscape.files.markdown import format_number


def test_representative_is_the_median_seed():
    ev = [r for r in evaluations() if r["system"] == "cartpole"]
    rep = Rep.choose_representative(ev)
    assert (
        rep["seed"] == 4 and rep["normalized_cost"] == 0.003 and rep["n"] == 5 and rep["rank"] == 2
    )
    assert rep["seeds_by_cost"] == [1, 2, 4, 0, 3]


def test_representatives_per_outcome():
    ev = [r for r in evaluations() if r["system"] == "cartpole"]
    reps = Rep.choose_representatives(ev)
    assert reps["rule"] == Rep.REPRESENTATIVE_RULE and reps["n"] == 5
    assert list(reps["outcomes"]) == ["converged", "failed"]
    # converged seeds 0, 1, 2, 4 ordered by cost 1, 2, 4, 0: the lower median is seed 2
    converged = reps["outcomes"]["converged"]
    assert converged["seed"] == 2 and converged["n"] == 4
    assert converged["seeds_by_cost"] == [1, 2, 4, 0]
    assert reps["outcomes"]["failed"]["seed"] == 3 and reps["outcomes"]["failed"]["n"] == 1
    assert Rep.representative_seeds(reps) == {"converged": 2, "failed": 3}
    # spacecraft: every run failed, so it has no converged representative
    sc = Rep.choose_representatives([r for r in evaluations() if r["system"] == "spacecraft"])
    assert Rep.representative_seeds(sc) == {"failed": 3}
    # a diverged run is failed even if its frozen policy got through the horizon
    diverged = {"system": "s", "seed": 0, "normalized_cost": 0.1, "failed": False}
    assert Rep.run_outcome(diverged) == "converged"
    assert Rep.run_outcome({**diverged, "diverged": True}) == "failed"


def test_representative_lower_median_ties_and_missing_costs():
    sc = [r for r in evaluations() if r["system"] == "spacecraft"]
    assert Rep.choose_representative(sc)["seed"] == 3
    tied = [{"system": "s", "seed": s, "normalized_cost": 0.5} for s in (5, 2, 9)]
    assert Rep.choose_representative(tied)["seed"] == 5  # order 2, 5, 9 -> middle
    nan = [
        {"system": "s", "seed": 0, "normalized_cost": float("nan")},
        {"system": "s", "seed": 1, "normalized_cost": 0.2},
        {"system": "s", "seed": 2, "normalized_cost": 0.1},
    ]
    assert Rep.choose_representative(nan)["seeds_by_cost"] == [2, 1, 0]
    assert Rep.choose_representative(nan[:1])["normalized_cost"] is None


def test_representative_refuses_bad_input():
    with pytest.raises(CriticLandscapeError, match="no evaluation JSON files"):
        Rep.choose_representatives([])
    with pytest.raises(CriticLandscapeError, match="several systems"):
        Rep.choose_representatives(evaluations())
    dup = [{"system": "s", "seed": 1, "normalized_cost": 0.1}] * 2
    with pytest.raises(CriticLandscapeError, match="duplicate seeds"):
        Rep.choose_representatives(dup)


def test_write_representative_writes_the_outcomes(tmp_path):
    rep = tmp_path / "rep.json"
    Rep.write_representative(
        write_records(tmp_path, [r for r in evaluations() if r["system"] == "cartpole"], "ev"), rep
    )
    written = json.loads(rep.read_text())
    assert written["system"] == "cartpole"
    assert Rep.representative_seeds(written) == {"converged": 2, "failed": 3}


def test_indices_long_frame_is_tidy():
    long = F.indices_long_frame(indices())
    n_landscapes = (5 + 4) * 2 * 2
    assert list(long.columns) == [
        "system",
        "seed",
        "projection",
        "episode",
        "reference_episode",
        "index",
        "value",
    ]
    per = long.groupby(["system", "seed", "projection", "episode"]).size()
    assert len(per) == n_landscapes
    pca_names = set(long[long["projection"] == "pca"]["index"])
    assert {
        "sharpness",
        "basin_area",
        "basin_area_connected",
        "log_kappa",
        "hessian_eigenvalue_min",
        "hessian_eigenvalue_max",
        "epsilon",
        "rho",
        "explained_variance_pc1",
        "explained_variance_pc2",
    } == pca_names
    assert "explained_variance_pc1" not in set(long[long["projection"] == "random"]["index"])
    ev = long[(long["index"] == "explained_variance_pc1")]["value"]
    np.testing.assert_allclose(ev, 70.0)


def test_aggregate_writes_table_1(tmp_path):
    ev_paths = write_records(tmp_path, evaluations(), "ev")
    ind_paths = write_records(tmp_path, indices(), "ind")
    reps = write_representatives(tmp_path, ev_paths)
    outputs = {
        "cross_system_csv": tmp_path / "t" / "cross_system.csv",
        "cross_system_md": tmp_path / "t" / "cross_system.md",
        "cross_system_tex": tmp_path / "t" / "cross_system.tex",
        "runs": tmp_path / "t" / "runs.csv",
        "indices_long": tmp_path / "t" / "indices_long.csv",
        "indices_summary": tmp_path / "t" / "indices_summary.csv",
    }
    written = T.aggregate(
        ev_paths,
        ind_paths,
        reps,
        outputs,
        systems=["cartpole", "spacecraft"],
        index_settings={"epsilon": None, "rho": 0.25, "fit_radius": None},
    )
    assert set(written) == set(T.TABLE_FILES)

    table = pd.read_csv(outputs["cross_system_csv"]).set_index("quantity")
    assert list(table.index) == [
        "seed",
        "control_result",
        *T.SHAPE_ROWS,
        "sharpness",
        "basin_area",
        "basin_area_connected",
        "log_kappa",
        "normalized_cost",
        "mean_cost",
        "explained_variance_pc1",
        "explained_variance_pc2",
    ]
    # a column per system and outcome that has seeds, with the outcome's seed count
    assert [c for c in table.columns if not c.endswith(("_mean", "_std", "_n"))] == [
        "label",
        "cartpole_converged",
        "cartpole_failed",
        "spacecraft_failed",
    ]
    seeds = table.loc["seed"]
    assert [int(seeds[f"{c}"]) for c in ("cartpole_converged", "cartpole_failed")] == [2, 3]
    assert int(seeds["spacecraft_failed"]) == 3
    assert int(table.loc["sharpness", "cartpole_converged_n"]) == 4
    assert int(table.loc["sharpness", "cartpole_failed_n"]) == 1
    assert int(table.loc["sharpness", "spacecraft_failed_n"]) == 4
    assert table.loc["control_result", "cartpole_converged"] == "stable"
    assert table.loc["control_result", "cartpole_failed"] == "unstable"
    assert table.loc["control_result", "spacecraft_failed"] == "unstable"
    assert float(table.loc["control_result", "cartpole_mean"]) == pytest.approx(0.8)
    # converged cart-pole seed 2: sharpness 10 + 2 + 0.1; failed seed 3: 13.1
    assert float(table.loc["sharpness", "cartpole_converged"]) == pytest.approx(12.1)
    assert float(table.loc["sharpness", "cartpole_failed"]) == pytest.approx(13.1)
    assert float(table.loc["sharpness", "cartpole_mean"]) == pytest.approx(
        np.mean([10.1, 11.1, 12.1, 13.1, 14.1])
    )
    assert float(table.loc["sharpness", "cartpole_std"]) == pytest.approx(
        np.std([10.1, 11.1, 12.1, 13.1, 14.1], ddof=1)
    )
    assert int(table.loc["log_kappa", "cartpole_n"]) == 4  # seed 0 has NaN
    assert float(table.loc["normalized_cost", "spacecraft_failed"]) == pytest.approx(0.15)
    assert float(table.loc["explained_variance_pc1", "spacecraft_mean"]) == pytest.approx(70.0)
    numeric = table.drop(index=["seed", "control_result", *T.SHAPE_ROWS])[
        [c for c in table.columns if c != "label"]
    ].astype(float)
    assert np.isfinite(numeric.to_numpy()).all()

    md = outputs["cross_system_md"].read_text()
    assert "cartpole: converged, seed 2 (4 of 5 seeds)" in md
    assert "cartpole: failed, seed 3 (1 of 5 seeds)" in md
    assert "spacecraft: failed, seed 3 (4 of 4 seeds)" in md
    assert "spacecraft: converged" not in md
    assert Rep.REPRESENTATIVE_RULE in md
    assert "4/5 stable" in md and "0/4 stable" in md
    assert "epsilon = relative default, rho = 0.25" in md
    tex = outputs["cross_system_tex"].read_text()
    assert tex.count(r"\begin{tabular}") == 1 and r"\end{table}" in tex
    assert r"Sharpness $\mathrm{Sharp}_{\epsilon}$" in tex and r"$\tilde J_H$" in tex
    assert "failed, seed 3 (1 of 5 seeds) & mean $\\pm$ std ($n$)" in tex
    assert r"\multicolumn{3}{c}{\textbf{cartpole}}" in tex

    runs = pd.read_csv(outputs["runs"])
    assert len(runs) == 9 and runs["representative"].sum() == 3
    chosen = runs[runs["representative"]]
    assert set(zip(chosen["system"], chosen["outcome"], chosen["seed"], strict=True)) == {
        ("cartpole", "converged", 2),
        ("cartpole", "failed", 3),
        ("spacecraft", "failed", 3),
    }
    long = pd.read_csv(outputs["indices_long"])
    assert len(long) == len(F.indices_long_frame(indices()))
    summary = pd.read_csv(outputs["indices_summary"])
    row = summary[
        (summary["system"] == "cartpole")
        & (summary["projection"] == "pca")
        & (summary["episode"] == "final")
        & (summary["index"] == "sharpness")
    ]
    assert float(row["median"].iloc[0]) == pytest.approx(12.1) and int(row["n"].iloc[0]) == 5


def test_aggregate_refuses_a_table_landscape_that_was_not_computed(tmp_path):
    ev_paths = write_records(tmp_path, evaluations(), "ev")
    ind_paths = write_records(tmp_path, indices(projections=("random",)), "ind")
    reps = write_representatives(tmp_path, ev_paths)
    outputs = {name: tmp_path / name for name in T.TABLE_FILES}
    with pytest.raises(CriticLandscapeError, match="tables.projection"):
        T.aggregate(ev_paths, ind_paths, reps, outputs, projection="pca")
    with pytest.raises(CriticLandscapeError, match="no output path"):
        T.aggregate(ev_paths, ind_paths, reps, {})


def test_indices_long_frame_reads_a_generator_once():
    # the aggregate job streams the records: a generator gives the table a list gives
    records = indices()
    pd.testing.assert_frame_equal(
        F.indices_long_frame(iter(records)), F.indices_long_frame(records)
    )
    assert list(F.indices_long_frame(iter([])).columns) == list(F.indices_long_frame([]).columns)


def test_iter_json_files_reads_one_file_at_a_time(tmp_path):
    paths = [tmp_path / f"{i}.json" for i in range(3)]
    for i, path in enumerate(paths):
        path.write_text(json.dumps({"seed": i}))
    stream = R.iter_json_files([*paths, tmp_path / "missing.json"])
    assert next(stream) == {"seed": 0}  # read before the missing file is reached
    assert [r["seed"] for r in (next(stream), next(stream))] == [1, 2]
    with pytest.raises(CriticLandscapeError, match="record not found"):
        next(stream)


def test_read_records_names_bad_files(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(CriticLandscapeError, match="bad.json is not valid JSON"):
        R.read_json_files([bad])
    with pytest.raises(CriticLandscapeError, match="record not found"):
        R.read_json_files([tmp_path / "missing.json"])


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (7.952687, "7.953"),
        (0.001029, "0.001029"),
        (0.0001, "1.000e-04"),
        (20596.6, "2.060e+04"),
        (float("nan"), "n/a"),
        (None, "n/a"),
        (0, "0"),
        ("stable", "stable"),
    ],
)
def test_table_digits(value, text):
    assert format_number(value, **T.TABLE_DIGITS) == text


def test_tex_escape():
    assert T.tex_escape("cartpole_siwang 50%") == r"cartpole\_siwang 50\%"


def test_evaluation_record_adds_run_metadata(tmp_path):
    path = tmp_path / "run.nc"
    write(
        run_dataset("cartpole", episodes=6, seed=2, system="cartpole_variant", style="training"),
        path,
        "run",
    )
    rec = R.evaluation_json(path, horizon=50, system="cartpole_variant", seed=2)
    assert rec["system"] == "cartpole_variant" and rec["seed"] == 2
    assert (
        rec["horizon"] == 50
        and 0.0 <= rec["normalized_cost"] <= 1.0
        and math.isfinite(rec["mean_cost"])
    )
    assert rec["episodes_run"] == 6 and rec["success"] == 1
    json.dumps(rec)  # JSON-ready


def test_stats_frame_and_statistics(tmp_path):
    from critic_landscape.analysis.bootstrap import TABLE_COLUMNS

    table = S.stats_frame(evaluations(), indices())
    assert list(table.columns) == list(TABLE_COLUMNS)
    assert len(table) == len(indices())
    row = table[(table["system"] == "cartpole") & (table["seed"] == 0)].iloc[0]
    assert math.isnan(row["log_kappa"]) and row["normalized_cost"] == 0.004 and row["success"] == 0
    assert row["converged"] == 1  # its evaluation did not fail
    assert table.groupby("system")["converged"].sum().to_dict() == {"cartpole": 16, "spacecraft": 0}
    with pytest.raises(CriticLandscapeError, match="lacks 'failed'"):
        S.stats_frame(
            [{k: v for k, v in r.items() if k != "failed"} for r in evaluations()], indices()
        )
    with pytest.raises(CriticLandscapeError, match="no evaluation JSON"):
        S.stats_frame(evaluations()[:1], indices())
    ev_paths = write_records(tmp_path, evaluations(), "ev")
    ind_paths = write_records(tmp_path, indices(), "ind")
    out = S.write_statistics(
        ev_paths, ind_paths, tmp_path / "stats", n_resamples=200, n_permutations=200
    )
    assert {"runs", "index_summary", "correlations", "correlations_md"} <= set(out)
    auroc = pd.read_csv(out["auroc"])
    # cart-pole: 4 converged runs and the failed seed 3; every spacecraft run failed
    assert auroc.groupby("system")["p_value"].count().to_dict() == {"cartpole": 16, "spacecraft": 0}
    # the figures, drawn in their own job (workflow plot_stats)
    from critic_landscape.analysis.bootstrap import as_table, correlations
    from critic_landscape.diagnosis.auroc_table import read_auroc_table
    from critic_landscape.diagnosis.figures import write_separation_figures
    from critic_landscape.figures.stats import plot_index_vs_cost

    figures = write_separation_figures(
        read_auroc_table(out["auroc"], "separation"), {"spacecraft": [tmp_path / "a.png"]}, dpi=50
    )
    assert figures["auroc_spacecraft"] == tmp_path / "a.png" and (tmp_path / "a.png").exists()
    checked = as_table(table)
    rho = correlations(checked, n_permutations=200)
    plot_index_vs_cost(checked, rho, tmp_path / "f.png", tmp_path / "f.pdf", dpi=50)
    corr = pd.read_csv(out["correlations"])
    assert set(corr["system"]) == {"all", "cartpole", "spacecraft"}
    assert (tmp_path / "f.pdf").read_bytes().startswith(b"%PDF")


def test_table_1_landscape_shape_rows_beside_the_papers_words(tmp_path):
    """The measured shape of each representative and the classes' counts over the seeds, the
    local minima and basins, beside the paper's word for the model (Table 1's row)."""
    evs = [{**r, "model": r["system"]} for r in evaluations()]
    recs = indices()
    for r in recs:
        slope = r["system"] == "cartpole" and r["seed"] != 3
        r.update(
            landscape_shape="single-slope" if slope else "multi-basin",
            local_minima=1 if slope else 4,
            local_minima_interior=0 if slope else 2,
            basin_regions=1 if slope else 2,
        )
    ev_paths = write_records(tmp_path, evs, "ev")
    reps = write_representatives(tmp_path, ev_paths)
    outputs = {name: tmp_path / "t" / f"{name}.txt" for name in T.TABLE_FILES}
    T.aggregate(ev_paths, write_records(tmp_path, recs, "ind"), reps, outputs,
                systems=["cartpole", "spacecraft"])  # fmt: skip
    table = pd.read_csv(outputs["cross_system_csv"]).set_index("quantity")
    assert table.loc["landscape_shape_paper", "cartpole_converged"] == "Sloped"
    assert table.loc["landscape_shape_paper", "spacecraft_failed"] == "non-convex"
    # converged cart-pole representative seed 2, failed seed 3 (the one multi-basin cart-pole)
    assert table.loc["landscape_shape", "cartpole_converged"] == "single-slope"
    assert table.loc["landscape_shape", "cartpole_failed"] == "multi-basin"
    assert table.loc["landscape_shape", "cartpole_mean"] == "single-slope 4, multi-basin 1 (n=5)"
    assert table.loc["local_minima", "spacecraft_failed"] == "4 (2)"
    assert table.loc["basin_regions", "spacecraft_mean"] == "median 2, 2-2 (n=4)"
    md = outputs["cross_system_md"].read_text()
    assert "| Landscape shape, the paper's words | Sloped | Sloped | (one run) | non-convex |" in md
    assert "single-slope 4, multi-basin 1 (n=5)" in md and "multi-basin:" in md
    assert "single-slope 4, multi-basin 1 ($n$=5)" in outputs["cross_system_tex"].read_text()
