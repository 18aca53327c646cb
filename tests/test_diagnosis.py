"""The diagnosis: the AUROC table per index x batch x snapshot, the logistic
regression with covariates and its separation notes, the prospective snapshot choice, the
diagnosis figure and Table 1's probe-batch rows, on synthetic records."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from helpers.runs import run_dataset
from matplotlib.image import imread
from scipy import optimize

import critic_landscape.analysis.representatives as Rep
import critic_landscape.analysis.tables as T
from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.bootstrap import holm
from critic_landscape.diagnosis.auroc_table import AUROC_TABLES, auroc_markdown, read_auroc_table
from critic_landscape.diagnosis.figures import write_diagnosis_figures
from critic_landscape.diagnosis.index_table import (
    DIAGNOSIS_INDICES,
    diagnosis_frame,
    diagnosis_table,
    write_diagnosis,
)
from critic_landscape.diagnosis.logit import logit_fit, regression_row, regression_table
from critic_landscape.diagnosis.prospective import (
    choose_early_episodes,
    first_success,
    run_first_success,
    undefined_early,
)
from critic_landscape.diagnosis.separation import auroc_test
from critic_landscape.files.io import write_netcdf

N_SEEDS = 12
EPISODES = ("final", "mid", "4")


def evaluations(system: str = "cartpole", n: int = N_SEEDS) -> list[dict]:
    """Even seeds converge, odd seeds fail; seed 1 diverged (failed too)."""
    return [
        {
            "system": system,
            "seed": s,
            "normalized_cost": 0.01 if s % 2 == 0 else 0.9,
            "mean_cost": 0.0,
            "failed": s % 2 == 1,
            "diverged": s == 1,
            "steps": 100,
        }
        for s in range(n)
    ]


def records(system: str = "cartpole", n: int = N_SEEDS) -> list[dict]:
    """Own (no batch field), matched and probe records; sharpness separates on every batch,
    the own batch's length is the outcome, two failed runs have no matched batch."""
    rng = np.random.default_rng(3)
    out = []
    for s in range(n):
        conv = s % 2 == 0
        for batch in (None, "matched", "probe"):
            for episode in EPISODES:
                if batch != "probe" and episode == "4":
                    continue  # early episodes are the probe batch's only
                for projection in ("pca", "random"):
                    rec = {
                        "system": system,
                        "seed": s,
                        "projection": projection,
                        "episode": episode,
                        "sharpness": (2.0 if conv else 0.0) + 0.1 * s,
                        "basin_area_fraction": float(rng.uniform()),
                        "basin_area_connected_fraction": float(rng.uniform()),
                        "log_kappa": float(rng.normal()),
                        "plane_log_kappa": float(rng.normal()),
                        "center_gradient_norm": float(np.exp(rng.normal())),
                        "half_extent_alpha": 1.0 + 0.1 * s,
                        "half_extent_beta": 0.5 + 0.05 * s,
                    }
                    if batch is None:
                        rec["n_samples"] = 6000 if conv else 5 + s
                    else:
                        rec["batch"] = batch
                        rec["n_samples"] = 8 if batch == "matched" else 500
                    if batch == "matched" and s in (3, 5):
                        for name in DIAGNOSIS_INDICES:
                            rec[name] = None
                        rec["reasons"] = {"batch": "episode of 5 steps is shorter than k = 8"}
                    out.append(rec)
    return out


@pytest.fixture(scope="module")
def table() -> pd.DataFrame:
    frame = diagnosis_frame(evaluations(), records())
    return diagnosis_table(frame, n_resamples=300, n_permutations=500)


# --------------------------------------------------------------------------- the AUROC table


def test_frame_joins_outcomes_and_names_missing_covariates():
    recs = records()
    del recs[0]["center_gradient_norm"]
    frame = diagnosis_frame(evaluations(), recs)
    assert set(frame["batch"]) == {"own", "matched", "probe"}  # no batch field = own
    by_seed = frame.groupby("seed")["converged"].first()
    assert list(by_seed) == [int(s % 2 == 0) for s in range(N_SEEDS)]  # diverged seed 1: failed
    assert frame.loc[0, "covariates_missing"] == "center_gradient_norm"
    assert math.isnan(frame.loc[0, "center_gradient_norm"])
    assert (frame.loc[1:, "covariates_missing"] == "").all()
    undefined = frame[(frame["batch"] == "matched") & frame["seed"].isin([3, 5])]
    assert undefined["sharpness"].isna().all()
    assert (undefined["reason_sharpness"] == "episode of 5 steps is shorter than k = 8").all()


def test_frame_refuses_bad_records_by_name():
    ev, recs = evaluations(), records()
    with pytest.raises(CriticLandscapeError, match="unknown batch 'replay'"):
        diagnosis_frame(ev, [{**recs[0], "batch": "replay"}])
    with pytest.raises(CriticLandscapeError, match="duplicate"):
        diagnosis_frame(ev, [recs[0], dict(recs[0])])
    with pytest.raises(CriticLandscapeError, match="seed 99 have no evaluation JSON"):
        diagnosis_frame(ev, [{**recs[0], "seed": 99}])


def test_table_columns_rows_and_holm_family(table):
    assert list(table.columns) == list(AUROC_TABLES["diagnosis"].names)
    # own and matched at final and mid, probe also at episode 4; 2 planes; 5 indices
    assert len(table) == (2 + 2 + 3) * 2 * len(DIAGNOSIS_INDICES)
    assert list(dict.fromkeys(table["index"])) == list(DIAGNOSIS_INDICES)
    first = table[table["index"] == "sharpness"]
    assert list(dict.fromkeys(first["batch"])) == ["own", "matched", "probe"]
    probe = first[(first["batch"] == "probe") & (first["projection"] == "pca")]
    assert list(probe["episode"]) == ["final", "mid", "4"]
    finite = np.isfinite(table["p"])
    assert finite.all() and (table["family_size"] == finite.sum()).all()
    np.testing.assert_array_equal(table["p_holm"], holm(table["p"].to_numpy()))
    # every row is separation.auroc_test of its group (reused, not copied)
    frame = diagnosis_frame(evaluations(), records())
    g = frame[(frame["batch"] == "matched") & (frame["projection"] == "random")]
    g = g[g["episode"] == "final"]
    conv = g["converged"] == 1
    want = auroc_test(
        g.loc[conv, "sharpness"], g.loc[~conv, "sharpness"], n_resamples=300, n_permutations=500
    )
    row = table[
        (table["batch"] == "matched")
        & (table["projection"] == "random")
        & (table["episode"] == "final")
        & (table["index"] == "sharpness")
    ].iloc[0]
    assert row["auroc"] == want["auroc"] == 1.0 and row["p"] == want["p_value"]
    assert (row["n_converged"], row["n_failed"], row["n_dropped"]) == (6, 4, 2)
    assert row["undefined_reasons"] == "episode of 5 steps is shorter than k = 8"


def test_untested_groups_keep_their_rows_with_a_reason():
    ev = [dict(e, failed=True) for e in evaluations()]  # every run fails
    table = diagnosis_table(diagnosis_frame(ev, records()), n_resamples=100, n_permutations=100)
    assert table["p"].isna().all() and (table["family_size"] == 0).all()
    assert table["reason"].str.contains("only one outcome").all()
    md = auroc_markdown(table, "diagnosis")
    assert "Not tested" in md and "only one outcome" in md


def test_files_round_trip(tmp_path):
    ev_paths, ind_paths = [], []
    for i, rec in enumerate(evaluations()):
        ev_paths.append(tmp_path / f"ev{i}.json")
        ev_paths[-1].write_text(json.dumps(rec))
    for i, rec in enumerate(records()):
        ind_paths.append(tmp_path / f"ind{i}.json")
        ind_paths[-1].write_text(json.dumps(rec))
    outputs = {
        "diagnosis": tmp_path / "s" / "diagnosis.csv",
        "diagnosis_md": tmp_path / "s" / "diagnosis.md",
        "regression": tmp_path / "s" / "diagnosis_regression.csv",
        "regression_md": tmp_path / "s" / "diagnosis_regression.md",
    }
    written = write_diagnosis(ev_paths, ind_paths, outputs, n_resamples=200, n_permutations=200)
    assert set(written) == set(outputs)
    back = read_auroc_table(outputs["diagnosis"], "diagnosis")
    assert list(back["episode"].unique()) == ["final", "mid", "4"]  # "4" stays text
    assert "| cartpole | sharpness | probe | pca | 4 |" in outputs["diagnosis_md"].read_text()
    reg = pd.read_csv(outputs["regression"])
    assert len(reg) == len(back)
    again = tmp_path / "again.csv"
    write_diagnosis(
        ev_paths,
        ind_paths,
        {**outputs, "diagnosis": again},
        n_resamples=200,
        n_permutations=200,
    )
    assert again.read_bytes() == outputs["diagnosis"].read_bytes()  # deterministic


# --------------------------------------------------------------------------- the regression


def test_logit_known_answer_two_by_two_table():
    # one binary predictor: the MLE is the log odds ratio, its SE sqrt(1/a + 1/b + 1/c + 1/d)
    a, b, c, d = 7, 3, 4, 9  # x=1: 7 successes, 3 failures; x=0: 4 successes, 9 failures
    x = np.r_[np.ones(a + b), np.zeros(c + d)]
    y = np.r_[np.ones(a), np.zeros(b), np.ones(c), np.zeros(d)]
    fit = logit_fit(np.column_stack([np.ones(x.size), x]), y)
    assert fit["converged"] and fit["separation"] == ""
    np.testing.assert_allclose(
        fit["coef"], [math.log(c / d), math.log(a * d / (b * c))], rtol=1e-10
    )
    np.testing.assert_allclose(fit["se"][1], math.sqrt(1 / a + 1 / b + 1 / c + 1 / d), rtol=1e-8)


def test_logit_matches_scipy_optimize_on_a_continuous_problem():
    rng = np.random.default_rng(0)
    X = np.column_stack([np.ones(60), rng.normal(size=(60, 2))])
    y = (rng.uniform(size=60) < 1 / (1 + np.exp(-(0.3 + 1.2 * X[:, 1] - 0.7 * X[:, 2])))).astype(
        float
    )

    def nll(beta):
        eta = X @ beta
        return float(np.sum(np.logaddexp(0.0, eta) - y * eta))

    def grad(beta):
        return X.T @ (1 / (1 + np.exp(-(X @ beta))) - y)

    ref = optimize.minimize(nll, np.zeros(3), jac=grad, method="BFGS", options={"gtol": 1e-10})
    fit = logit_fit(X, y)
    np.testing.assert_allclose(fit["coef"], ref.x, atol=1e-6)
    # the SEs: the inverse of the numerical Hessian of the negative log-likelihood
    h = 1e-5
    H = np.array([(grad(ref.x + h * e) - grad(ref.x - h * e)) / (2 * h) for e in np.eye(3)])
    np.testing.assert_allclose(fit["se"], np.sqrt(np.diag(np.linalg.inv(H))), rtol=1e-5)


def test_separation_gives_a_named_note_not_a_number():
    x = np.arange(10.0)
    X = np.column_stack([np.ones(10), x])
    complete = logit_fit(X, (x > 4.5).astype(float))
    assert complete["separation"].startswith("complete separation")
    assert np.isnan(complete["coef"]).all() and np.isnan(complete["se"]).all()
    # quasi-complete: the runs at x = 5 have both outcomes, the rest are separated
    xq = np.r_[x, 5.0]
    yq = np.r_[(x > 5).astype(float), 1.0]
    yq[5] = 0.0
    quasi = logit_fit(np.column_stack([np.ones(11), xq]), yq)
    assert quasi["separation"].startswith("quasi-complete separation")
    with pytest.raises(CriticLandscapeError, match="collinear"):
        logit_fit(np.column_stack([np.ones(10), x, 2 * x]), (x > 4.5).astype(float))


def test_regression_row_names_covariates_and_separation():
    frame = diagnosis_frame(evaluations(), records())
    own = frame[(frame["batch"] == "own") & (frame["projection"] == "pca")]
    own = own[own["episode"] == "final"]
    row = regression_row(own, "log_kappa")
    # the own batch's length is the outcome: the adjusted model separates, and says by what
    assert np.isnan(row["coef"]) and np.isfinite(row["coef_unadjusted"])
    assert "separated by log_n_samples alone" in row["note"]
    assert row["covariates_used"] == "log_n_samples, log_center_gradient_norm, log_half_extent"
    probe = frame[(frame["batch"] == "probe") & (frame["projection"] == "pca")]
    probe = probe[probe["episode"] == "final"]
    row = regression_row(probe, "log_kappa")
    # the probe batch's length is one number: named as constant, not used
    assert row["covariates_constant"] == "log_n_samples"
    assert row["covariates_used"] == "log_center_gradient_norm, log_half_extent"
    assert np.isfinite(row["coef"]) and row["ci_low"] < row["coef"] < row["ci_high"]
    assert row["note"] == ""
    row = regression_row(probe, "sharpness")
    assert np.isnan(row["coef"]) and "separated by sharpness alone" in row["note"]
    # a covariate the records lack is named with its count, and left out
    row = regression_row(probe.assign(center_gradient_norm=np.nan), "log_kappa")
    assert "center_gradient_norm (12 of 12 runs lack it)" in row["covariates_missing"]
    assert "log_center_gradient_norm" not in row["covariates_used"]
    # too few runs of an outcome: a reason, no fit
    row = regression_row(probe[probe["converged"] == 1].head(6).pipe(lambda g: g), "log_kappa")
    assert "a logit needs 2 of each" in row["reason"]


def test_regression_table_rows(table):
    frame = diagnosis_frame(evaluations(), records())
    reg = regression_table(frame, DIAGNOSIS_INDICES)
    keys = ["system", "index", "batch", "projection", "episode"]
    assert reg[keys].values.tolist() == table[keys].values.tolist()


# --------------------------------------------------------------------------- prospective


def test_first_success_and_the_early_choice():
    assert first_success([10, 300, 6000, 6000], 6000) == 3
    assert first_success([10, 20], 6000) is None
    measured = [2, 2, 5, 10, 11, 12, 21, 28, 41, 49, 87, None, None]
    choice = choose_early_episodes(measured)
    # the episodes before the 0.1, 0.25, 0.5 quantiles (inverted CDF: 2, 5 and 12)
    assert choice["first_success_quantiles"] == {0.1: 2, 0.25: 5, 0.5: 12}
    assert choice["episodes"] == [1, 4, 11]
    assert choice["balanced_by"] == {1: 0, 4: 2, 11: 5}
    assert (choice["n_runs"], choice["n_success"], choice["earliest"]) == (13, 11, 2)
    assert choice["report_quantiles"][1.0] == 87
    with pytest.raises(CriticLandscapeError, match="ever balanced"):
        choose_early_episodes([None, None])
    with pytest.raises(CriticLandscapeError, match="quantiles must lie in"):
        choose_early_episodes(measured, quantiles=(0.5, 1.0))
    runs = [
        {"system": "cartpole", "seed": 0, "episodes_run": 100},
        {"system": "cartpole", "seed": 1, "episodes_run": 3},  # stopped at success
    ]
    assert undefined_early(runs, [1, 4, 11]) == {1: [], 4: [("cartpole", 1)], 11: [("cartpole", 1)]}


def test_run_first_success_reads_a_run_file(tmp_path):
    ds = run_dataset("cartpole", episodes=30, steps=200)
    config = json.loads(ds.attrs["config"])
    ds.attrs["config"] = json.dumps({**config, "max_steps": 200, "stop_at_success": False})
    path = write_netcdf(ds, tmp_path / "run.nc", kind="run", title="run")
    got = run_first_success(path)
    # the synthetic run's first third of episodes are short: episode 11 is the first full one
    assert got["first_success"] == 11 and got["successes"] == 20
    assert (got["episodes_run"], got["stop_at_success"], got["max_steps"]) == (30, False, 200)


# --------------------------------------------------------------------------- the figure


def test_diagnosis_figure_writes_a_png(table, tmp_path):
    png, pdf = tmp_path / "diagnosis_cartpole.png", tmp_path / "diagnosis_cartpole.pdf"
    written = write_diagnosis_figures(table, {"cartpole": [png, pdf]}, dpi=60)
    assert written == {"diagnosis_cartpole": png}
    img = imread(png)
    assert img.shape[:2] == (5 * 60, 12 * 60) and img[..., :3].std() > 0.05
    assert pdf.read_bytes().startswith(b"%PDF")
    with pytest.raises(CriticLandscapeError, match="no diagnosis rows"):
        write_diagnosis_figures(table, {"spacecraft": [png]})


# --------------------------------------------------------------------------- Table 1


def test_table_1_gains_the_probe_batch_rows(tmp_path):
    ev = evaluations()
    own = [r for r in records() if "batch" not in r]
    probe = [r for r in records() if r.get("batch") == "probe"]

    def dump(recs, kind):
        paths = []
        for i, rec in enumerate(recs):
            paths.append(tmp_path / kind / f"{i}.json")
            paths[-1].parent.mkdir(exist_ok=True)
            paths[-1].write_text(json.dumps(rec))
        return paths

    ev_paths = dump(ev, "ev")
    rep = tmp_path / "rep.json"
    Rep.write_representative(ev_paths, rep)
    outputs = {k: tmp_path / "t" / f"{k}.txt" for k in T.TABLE_FILES}
    T.aggregate(ev_paths, dump(own, "own"), [rep], outputs, probe_indices_paths=dump(probe, "p"))
    table = pd.read_csv(outputs["cross_system_csv"]).set_index("quantity")
    for key in ("probe_sharpness", "probe_basin_area_fraction", "probe_log_kappa"):
        assert key in table.index
    reps = Rep.representative_seeds(json.loads(rep.read_text()))
    want = next(
        r["sharpness"]
        for r in probe
        if r["seed"] == reps["converged"] and r["projection"] == "pca" and r["episode"] == "final"
    )
    assert float(table.loc["probe_sharpness", "cartpole_converged"]) == pytest.approx(want)
    assert "Sharpness Sharp_ε, probe batch" in outputs["cross_system_md"].read_text()
    assert "probe batch" in outputs["cross_system_tex"].read_text()
    with pytest.raises(CriticLandscapeError, match="not the probe batch"):
        T.aggregate(ev_paths, dump(own, "own2"), [rep], outputs, probe_indices_paths=dump(own, "x"))
