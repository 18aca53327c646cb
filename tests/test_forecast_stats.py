"""The landmark study's statistics (critic_landscape.forecast) on synthetic tables whose answers
are known (tests/helpers/forecast.py), and on hand-made cases."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from helpers.forecast import synthetic_features
from scipy import stats
from sklearn.metrics import roc_auc_score

from critic_landscape import CriticLandscapeError
from critic_landscape.files.markdown import format_number, interval
from critic_landscape.forecast.attribution import attribution_table, classify_runs
from critic_landscape.forecast.auroc import (
    bootstrap_aurocs,
    inversion_p,
    percentile_interval,
    rank_auroc,
    stratified_counts,
)
from critic_landscape.forecast.landmark import baseline_table, landmark_table
from critic_landscape.forecast.models import fit_logit
from critic_landscape.forecast.multiplicity import (
    ADDS,
    CEILING,
    INCONCLUSIVE,
    PREDICTIVE,
    PRIMARY_BOUNDED,
    SECONDARY_BOUNDED,
    label_tests,
)
from critic_landscape.forecast.report import output_files, write_study


@pytest.fixture(scope="module")
def features() -> pd.DataFrame:
    return synthetic_features("C1", landmarks=(1, 3))


@pytest.fixture(scope="module")
def tests(features) -> pd.DataFrame:
    return label_tests(landmark_table(features))


def rows_of(tests: pd.DataFrame, candidate: str) -> pd.DataFrame:
    return tests[tests["candidate"] == candidate]


# --- AUROC and the bootstrap --------------------------------------------------------------------


def test_rank_auroc_is_sklearns_with_ties():
    rng = np.random.default_rng(1)
    score = rng.integers(0, 5, 80).astype(float)  # many ties
    y = (rng.random(80) < 0.4).astype(int)
    assert rank_auroc(score, y) == pytest.approx(roc_auc_score(y, score))


def test_bootstrap_resamples_are_the_drawn_runs():
    rng = np.random.default_rng(2)
    y = (rng.random(60) < 0.3).astype(int)
    scores = rng.standard_normal((2, 60))
    counts = stratified_counts(y, n_resamples=5, seed=0)
    boot = bootstrap_aurocs(scores, y, counts)
    pos, neg = np.flatnonzero(y == 1), np.flatnonzero(y == 0)
    assert counts[0].sum(axis=1).tolist() == [len(pos)] * 5  # stratified: as many of each
    for b in range(5):
        drawn = np.concatenate([np.repeat(pos, counts[0][b]), np.repeat(neg, counts[1][b])])
        for i in range(2):
            assert boot[i, b] == pytest.approx(roc_auc_score(y[drawn], scores[i, drawn]))
    assert np.array_equal(counts[0], stratified_counts(y, n_resamples=5, seed=0)[0])


def test_bootstrap_interval_covers_the_population_auroc():
    # binormal scores of separation d: the population AUROC is Phi(d / sqrt 2)
    rng = np.random.default_rng(3)
    d, truth, covered, reps = 1.0, stats.norm.cdf(1.0 / np.sqrt(2)), 0, 200
    for rep in range(reps):
        y = np.repeat([1, 0], [40, 60])
        score = rng.standard_normal(100) + d * y
        boot = bootstrap_aurocs(score[None], y, stratified_counts(y, 500, seed=rep))[0]
        low, high = percentile_interval(boot)
        covered += low <= truth <= high
    assert 0.88 <= covered / reps <= 0.99


def test_inversion_p():
    assert inversion_p(np.array([0.1, 0.2, -0.1, 0.3])) == pytest.approx(0.5)
    assert inversion_p(np.full(100, 0.2)) == pytest.approx(0.01)  # the finest level resolved
    assert inversion_p(np.zeros(10)) == 1.0


# --- the gain on a synthetic table --------------------------------------------------------------


def test_baseline_plus_noise_adds_nothing(tests):
    for row in rows_of(tests, "truth_direction_agreement").itertuples():
        assert row.status == "tested"
        assert row.gain_low <= 0 <= row.gain_high
        assert abs(row.gain) < 0.02
        assert row.label in (PRIMARY_BOUNDED, SECONDARY_BOUNDED)  # the bound, not "adds"


def test_outcome_itself_has_the_largest_gain_through_penalised_fits(tests):
    for _, at_k in tests[tests["status"] == "tested"].groupby("landmark"):
        best = at_k.loc[at_k["gain"].idxmax()]
        assert best["candidate"] == "roa_share"
        assert best["penalised"] and np.isnan(best["lr_p"]) and "separation" in best["note"]
        assert best["label"] == ADDS


def test_a_real_signal_adds(tests):
    for row in rows_of(tests, "td_feature_abscissa").itertuples():
        assert row.gain_low > 0 and row.lr_p < 0.05 and row.label == ADDS


def test_landmark_one_drops_the_repeated_length(tests):
    first = rows_of(tests, "td_feature_abscissa").set_index("landmark")
    assert "without log_length" in first.loc[1, "note"]
    assert "without" not in first.loc[3, "note"]


def test_undefined_for_more_than_a_fifth(tests, features):
    basin = rows_of(tests, "probe_random_basin")
    assert (basin["status"] == "undefined").all()
    assert basin["label"].eq("not tested: undefined").all()
    kappa = rows_of(tests, "probe_random_log_kappa").set_index("landmark")
    at_risk = features[(features["landmark"] == 3) & features["at_risk"]]
    held = at_risk[at_risk["split"] == "held_out"]
    assert kappa.loc[3, "status"] == "tested"
    assert kappa.loc[3, "n_undefined"] == at_risk["probe_random_log_kappa"].isna().sum()
    assert kappa.loc[3, "n_held_out_tested"] == held["probe_random_log_kappa"].notna().sum()


def test_the_fifth_itself_is_tested_and_absent_is_not_measured(features):
    table = features[features["landmark"] == 1].drop(columns="probe_random_basin")
    table = table.copy()
    n = len(table)
    table["td_step_radius"] = table["td_feature_abscissa"]
    table.iloc[: n // 5, table.columns.get_loc("td_step_radius")] = np.nan  # exactly a fifth
    table["td_relative_abscissa"] = np.nan  # no run has it
    table["td_curvature_abscissa"] = 1.0  # the same for every run
    out = landmark_table(table, n_resamples=50).set_index("candidate")
    assert out.loc["td_step_radius", "status"] == "tested"
    assert out.loc["probe_random_basin", "status"] == "not measured"
    assert out.loc["td_relative_abscissa", "status"] == "not measured"
    assert out.loc["td_curvature_abscissa", "status"] == "redundant"


def test_fit_logit_names_separation():
    x = np.linspace(-1, 1, 40)[:, None]
    assert "separation" in fit_logit(x, (x[:, 0] > 0).astype(float)).separation
    rng = np.random.default_rng(4)
    x = rng.standard_normal((80, 1))
    y = (rng.random(80) < 1 / (1 + np.exp(-x[:, 0]))).astype(float)
    assert fit_logit(x, y).separation == ""


def test_bad_tables_are_refused(features):
    with pytest.raises(CriticLandscapeError, match="lacks the columns"):
        landmark_table(features.drop(columns="return_so_far"))
    bad = features.copy()
    bad.loc[0, "at_risk"] = not bad.loc[0, "at_risk"]
    with pytest.raises(CriticLandscapeError, match="at_risk"):
        landmark_table(bad)
    with pytest.raises(CriticLandscapeError, match="undeclared"):
        landmark_table(features.assign(mystery=1.0))


# --- multiplicity and labels --------------------------------------------------------------------


def labelled(rows: list[dict]) -> pd.DataFrame:
    base = {
        "status": "tested",
        "lr_p": 0.001,
        "gain": 0.1,
        "gain_upper95": 0.2,
        "baseline_auroc": 0.7,
    }
    return label_tests(pd.DataFrame([base | r for r in rows]))


def test_holm_within_a_system_and_bh_over_the_secondary():
    out = labelled(
        [
            {"configuration": "C1", "primary": True, "p_bootstrap": 0.01},
            {"configuration": "C2", "primary": True, "p_bootstrap": 0.04},
            {"configuration": "C3", "primary": True, "p_bootstrap": 0.04},  # its own family
            *(
                {"configuration": "C1", "primary": False, "p_bootstrap": p}
                for p in (0.01, 0.02, 0.03, 0.5)
            ),
        ]
    )
    # Holm by hand: 2 x 0.01, then max(0.02, 0.04); BH by hand: 4/3 x 0.03 for the first three
    assert out["p_adjusted"].tolist() == pytest.approx([0.02, 0.04, 0.04, 0.04, 0.04, 0.04, 0.5])
    assert out["correction"].tolist()[:3] == ["primary cartpole"] * 2 + ["primary spacecraft"]
    assert out["label"].tolist() == [
        PREDICTIVE,
        PREDICTIVE,
        PREDICTIVE,
        ADDS,
        ADDS,
        ADDS,
        INCONCLUSIVE,
    ]


def test_labels_need_the_lr_test_a_positive_gain_and_give_the_bound():
    out = labelled(
        [
            {"configuration": "C1", "primary": True, "p_bootstrap": 0.001, "lr_p": 0.2},
            {"configuration": "C3", "primary": True, "p_bootstrap": 0.5, "gain_upper95": 0.04},
            {
                "configuration": "C4",
                "primary": True,
                "p_bootstrap": 0.001,
                "gain": -0.1,
                "gain_upper95": -0.05,
            },
            {
                "configuration": "C1",
                "primary": False,
                "p_bootstrap": 0.001,
                "gain": -0.1,
                "gain_upper95": -0.05,
            },
            {"configuration": "C1", "primary": False, "p_bootstrap": 0.9, "gain_upper95": 0.06},
            {"configuration": "C1", "primary": False, "p_bootstrap": np.nan, "status": "undefined"},
            # the baseline alone separates the held-out runs: a bound on the gain says nothing
            {
                "configuration": "C2",
                "primary": False,
                "p_bootstrap": 0.9,
                "gain": 0.0,
                "gain_upper95": 0.0,
                "baseline_auroc": 1.0,
            },
        ]
    )
    assert out["label"].tolist() == [
        INCONCLUSIVE,
        PRIMARY_BOUNDED,
        PRIMARY_BOUNDED,
        SECONDARY_BOUNDED,
        INCONCLUSIVE,
        "not tested: undefined",
        CEILING,
    ]


# --- attribution --------------------------------------------------------------------------------


def attribution_features() -> pd.DataFrame:
    """Training: 20 converged runs whose abscissa is 0..19 at each landmark, agreement 0.6 and
    ROA share 0.5. Held-out runs, each made for one class."""
    rows = []

    def run(seed, split, failed, values):
        for k, (absc, agree, roa, left) in zip((1, 2, 3), values, strict=True):
            rows.append(
                {
                    "configuration": "C1",
                    "seed": seed,
                    "split": split,
                    "failed": failed,
                    "landmark": k,
                    "at_risk": left == "",
                    "left_out": left,
                    **dict.fromkeys(
                        [
                            "log_mean_length",
                            "log_length",
                            "return_so_far",
                            "log_critic_norm",
                            "log_actor_norm",
                        ],
                        0.0,
                    ),
                    "td_feature_abscissa": absc,
                    "truth_direction_agreement": agree,
                    "roa_share": roa,
                }
            )

    for s in range(20):
        run(s, "training", 0, [(float(s), 0.6 + 0.01 * s, 0.5, "")] * 3)
    run(
        100, "held_out", 1, [(1.0, 0.6, 0.5, ""), (30.0, 0.6, 0.5, ""), (1.0, 0.6, 0.5, "")]
    )  # unstable at 2
    run(
        101,
        "held_out",
        1,
        [(1.0, 0.6, 0.5, ""), (1.0, 0.6, 0.5, ""), (np.nan, np.nan, np.nan, "diverged")],
    )
    run(
        102, "held_out", 1, [(1.0, 0.4, 0.5, ""), (1.0, 0.4, 0.5, ""), (1.0, 0.4, 0.5, "")]
    )  # critic at 1
    run(
        103, "held_out", 1, [(1.0, 0.7, 0.3, ""), (1.0, 0.7, 0.3, ""), (1.0, 0.7, 0.4, "")]
    )  # actor at 2
    run(104, "held_out", 0, [(1.0, 0.7, 0.3, ""), (1.0, 0.7, 0.4, ""), (1.0, 0.7, 0.6, "")])  # none
    run(
        105, "held_out", 0, [(1.0, 0.4, 0.5, ""), (30.0, 0.4, 0.5, ""), (1.0, 0.6, 0.5, "")]
    )  # critic at 1
    return pd.DataFrame(rows)


def test_attribution_rules_on_a_hand_made_table():
    classified = classify_runs(attribution_features()).set_index("seed")
    assert classified["class"].to_dict() == {
        100: "unstable update",
        101: "unstable update",
        102: "critic failure",
        103: "actor failure",
        104: "none",
        105: "critic failure",  # both rules hold at 2, but critic failure already at 1
    }
    assert classified["episode"].fillna(-1).to_dict() == {
        100: 2,
        101: 3,
        102: 1,
        103: 2,
        104: -1,
        105: 1,
    }
    table = attribution_table(attribution_features()).set_index("class")
    assert table["failed_n"].to_dict() == {
        "unstable update": 2,
        "critic failure": 1,
        "actor failure": 1,
        "none": 0,
    }
    assert table["converged_n"].to_dict() == {
        "unstable update": 0,
        "critic failure": 1,
        "actor failure": 0,
        "none": 1,
    }
    assert table.loc[
        "unstable update", ["failed_first_median", "failed_first_min", "failed_first_max"]
    ].tolist() == [2.5, 2, 3]


# --- the written study --------------------------------------------------------------------------


def test_write_study_sentences_hold_the_csv_numbers(tmp_path):
    from helpers.figures import png_size

    table = pd.concat(
        [
            synthetic_features("C1", landmarks=(1, 3)),
            synthetic_features("C3", 60, 150, (1,), seed=1, first_held_out=60),
        ]
    )
    write_study(
        table,
        tmp_path,
        {"C1": "cart-pole, residual update", "C5": "a variant"},
        n_resamples=200,
        not_studied={"C5": "outcomes do not mix (2 of 20)"},
    )
    for name in output_files(["C1", "C3"]):
        assert (tmp_path / name).is_file(), name
    findings = pd.read_csv(tmp_path / "findings.csv", keep_default_na=False, na_values=[""])
    assert set(findings["seeds"]) == {"100-299", "60-209"}
    tested = findings[findings["label"].str.startswith("not tested") == False]  # noqa: E712
    assert len(tested) > 0
    for r in tested.itertuples():
        assert f"{format_number(r.gain)} AUROC {interval(r.gain_low, r.gain_high)}" in r.sentence
        assert f"held-out seeds {r.seeds}, {r.n_held_out} at risk" in r.sentence
        assert r.sentence.endswith(f"{r.label}.")
    primary = findings[findings["primary"]]
    assert primary["configuration"].tolist() == ["C1", "C3"]
    text = (tmp_path / "findings.md").read_text()
    for sentence in primary["sentence"]:
        assert sentence in text
    assert "C1 (cart-pole, residual update)" in text
    assert "## C5 (a variant)\n\n- Not studied: outcomes do not mix (2 of 20)." in text
    per_config = pd.read_csv(tmp_path / "C1.csv")
    assert len(per_config) == 2 * 22 and set(per_config["landmark"]) == {1, 3}
    assert png_size(tmp_path / "figures" / "forecast_C1.png") == (1500, 1350)
    with pytest.raises(CriticLandscapeError, match="not in the features table"):
        write_study(table, tmp_path, {"C9": "nothing"})


def test_the_figure_keeps_its_texts_inside(tests, features):
    from helpers.figures import drawn_texts_outside

    from critic_landscape.forecast.figures import forecast_figure

    fig = forecast_figure(tests, baseline_table(features, n_resamples=50), "C1: a long title " * 6)
    assert drawn_texts_outside(fig) == []


def test_too_few_runs_of_an_outcome_are_not_tested():
    """Four failed held-out runs: no test, and the baseline's AUROC is not computed either
    (docs/forecast_protocol.md, amendment 1, item 8)."""
    small = synthetic_features("C1", n_train=40, n_held_out=40, landmarks=(1,), seed=3)
    held_failed = small.index[(small["split"] == "held_out") & (small["failed"] == 1)]
    # every held-out failing run but four is made converged
    small.loc[held_failed[4:], "failed"] = 0
    out = landmark_table(small, n_resamples=200)
    assert set(out["status"]) <= {"too few runs", "not measured", "undefined"}
    assert (out["status"] == "too few runs").any()
    assert set(baseline_table(small, n_resamples=200)["status"]) == {"too few runs"}


def test_findings_name_the_system_of_each_configuration(tmp_path):
    features = synthetic_features("C1", n_train=40, n_held_out=40, landmarks=(1,))
    write_study(features, tmp_path, n_resamples=200, systems={"C1": "cartpole"})
    findings = pd.read_csv(tmp_path / "findings.csv")
    assert set(findings["system"]) == {"cartpole"}
    assert set(findings["configuration"]) == {"C1"}
