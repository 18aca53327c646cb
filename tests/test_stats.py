"""Bootstrap intervals, permutation Spearman tests, the tables and the index-vs-cost figure."""

import struct

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from helpers.records import synthetic_table
from scipy import stats as sps

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.bootstrap import (
    LANDSCAPE_INDICES,
    TABLE_COLUMNS,
    as_table,
    bootstrap_ci,
    correlations,
    holm,
    spearman_permutation,
    summarize,
    write_stats,
)
from critic_landscape.figures.stats import axis_scale, plot_index_vs_cost

FAST = {"n_resamples": 999}


# ----------------------------------------------------------------------------- bootstrap


def test_bootstrap_ci_covers_the_true_mean_and_is_reproducible():
    rng = np.random.default_rng(42)
    covered = 0
    for _ in range(40):
        sample = rng.normal(5.0, 2.0, size=30)
        mean, low, high = bootstrap_ci(sample, n_resamples=999, seed=7)
        assert low < mean < high and mean == pytest.approx(sample.mean())
        covered += low <= 5.0 <= high
    assert covered >= 33  # 95 % intervals: 38 of 40 expected, 33 is far in the tail
    sample = rng.exponential(1.0, size=20)
    a, b = bootstrap_ci(sample, seed=3, **FAST), bootstrap_ci(sample, seed=3, **FAST)
    assert tuple(a) == tuple(b)
    assert a.method == "BCa" and a.n == 20 and a.n_dropped == 0 and a.note == ""
    assert tuple(a) != tuple(bootstrap_ci(sample, seed=4, **FAST))
    wide = bootstrap_ci(sample, confidence=0.99, seed=3, **FAST)
    assert wide.low < a.low and wide.high > a.high


def test_bootstrap_ci_degenerate_inputs_are_named_not_raised():
    res = bootstrap_ci([1.0, np.nan, 3.0, np.inf, 2.0, 4.0], **FAST)
    assert res.n == 4 and res.n_dropped == 2 and res.mean == pytest.approx(2.5)
    assert "1 NaN" in res.note and "1 infinite" in res.note
    empty = bootstrap_ci([np.nan, np.nan], **FAST)
    assert np.isnan(empty.mean) and empty.method == "none" and "no finite" in empty.note
    two = bootstrap_ci([1.0, 2.0], **FAST)
    assert two.mean == 1.5 and np.isnan(two.low) and np.isnan(two.high)
    assert two.method == "none" and "n = 2 < 3" in two.note
    const = bootstrap_ci([0.3] * 6, **FAST)
    assert tuple(const) == (0.3, 0.3, 0.3) and const.method == "degenerate"
    # Three equal values and one other: BCa divides by zero on some resample sets; whatever
    # scipy does, the result is a finite interval inside the data range, named by its method.
    odd = bootstrap_ci([1.0, 1.0, 1.0, 2.0], **FAST)
    assert odd.method in ("BCa", "percentile") and 1.0 <= odd.low <= odd.high <= 2.0
    # One resample: its mean is above or below the sample mean, so the BCa bias correction
    # is infinite; the percentile interval (that one resample mean) is used and named.
    fallback = bootstrap_ci([1.0, 2.0, 3.0, 4.0, 5.0], n_resamples=1, seed=0)
    assert fallback.method == "percentile" and "BCa undefined" in fallback.note
    assert np.isfinite(fallback.low) and fallback.low == fallback.high
    with pytest.raises(CriticLandscapeError, match="confidence"):
        bootstrap_ci([1.0, 2.0, 3.0], confidence=1.5)


# ----------------------------------------------------------------------------- Spearman


def test_spearman_monotone_relation_is_exactly_one_with_small_p():
    x = np.linspace(0.0, 1.0, 25)
    res = spearman_permutation(x, np.exp(3 * x), n_permutations=1999, seed=0)
    assert res["rho"] == 1.0 and res["n"] == 25 and res["reason"] == ""
    assert res["method"] == "randomized"
    # The observed pairing counts among the random ones, per side: two-sided p >= 2 / 2000.
    assert res["p_value"] == pytest.approx(2 / 2000)
    neg = spearman_permutation(x, -(x**3), n_permutations=1999)
    assert neg["rho"] == -1.0 and neg["p_value"] < 0.01


def test_spearman_independent_data_gives_large_p_and_is_seeded():
    rng = np.random.default_rng(11)
    p_values = []
    for _ in range(30):
        x, y = rng.normal(size=30), rng.normal(size=30)
        res = spearman_permutation(x, y, n_permutations=499, seed=5)
        assert res["rho"] == pytest.approx(sps.spearmanr(x, y).statistic)
        # The permutation p agrees with scipy's t approximation at this n to within noise.
        assert res["p_value"] == pytest.approx(sps.spearmanr(x, y).pvalue, abs=0.08)
        p_values.append(res["p_value"])
    # Under independence p is uniform: median near 0.5, few below 0.05 (1.5 expected).
    assert 0.3 < np.median(p_values) < 0.7
    assert np.sum(np.array(p_values) < 0.05) <= 5
    assert res == spearman_permutation(x, y, n_permutations=499, seed=5)


def test_spearman_small_n_is_exact_and_ties_are_ranked():
    x = [1.0, 2.0, 3.0, 4.0, 5.0]
    y = [1.0, 1.0, 2.0, 2.0, 3.0]  # ties in y
    res = spearman_permutation(x, y, n_permutations=1999)
    assert res["method"] == "exact"  # 5! = 120 pairings enumerated
    assert res["rho"] == pytest.approx(sps.spearmanr(x, y).statistic)
    # Exact two-sided p: count of the 120 pairings with |rho| >= observed, by brute force.
    from itertools import permutations

    ry = sps.rankdata(y)
    rhos = [sps.pearsonr(sps.rankdata(x), ry[list(p)]).statistic for p in permutations(range(5))]
    extreme = np.mean(np.array(rhos) >= res["rho"] - 1e-12)
    assert res["p_value"] == pytest.approx(min(1.0, 2 * extreme))


def test_spearman_degenerate_inputs_have_reasons():
    const = spearman_permutation([1.0, 2.0, 3.0, 4.0], [2.0, 2.0, 2.0, 2.0])
    assert np.isnan(const["rho"]) and np.isnan(const["p_value"])
    assert "y constant" in const["reason"] and const["method"] == "none"
    both = spearman_permutation([1.0] * 4, [2.0] * 4)
    assert "x and y constant" in both["reason"]
    short = spearman_permutation([1.0, np.nan, 2.0, 3.0], [1.0, 2.0, np.nan, 3.0])
    assert short["n"] == 2 and short["n_dropped"] == 2 and "n = 2 < 3" in short["reason"]
    assert np.isnan(short["rho"])
    with pytest.raises(CriticLandscapeError, match="same length"):
        spearman_permutation([1.0, 2.0, 3.0], [1.0, 2.0])


def test_holm_adjustment():
    p = [0.01, 0.04, np.nan, 0.03, 0.5]
    # sorted 0.01, 0.03, 0.04, 0.5 with m = 4: 0.04, 0.09, max(0.09, 0.08), max(0.09, 0.5)
    np.testing.assert_allclose(holm(p), [0.04, 0.09, np.nan, 0.09, 0.5])
    assert np.isnan(holm([np.nan])).all()


# ----------------------------------------------------------------------------- tables


def test_summarize_groups_and_intervals():
    rows = synthetic_table()
    out = summarize(rows, **FAST)
    assert set(out["index"]) == {*LANDSCAPE_INDICES, "normalized_cost", "mean_cost"}
    assert len(out) == 2 * 2 * 2 * 6  # systems x projections x episodes x indices
    df = pd.DataFrame(rows)
    sel = (df.system == "spacecraft") & (df.projection == "pca") & (df.episode == "final")
    row = out[
        (out.system == "spacecraft")
        & (out.projection == "pca")
        & (out.episode == "final")
        & (out["index"] == "basin_area")
    ].iloc[0]
    assert row["mean"] == pytest.approx(df.loc[sel, "basin_area"].mean())
    assert row["std"] == pytest.approx(df.loc[sel, "basin_area"].std(ddof=1))
    assert row["ci_low"] < row["mean"] < row["ci_high"] and row["n"] == 8
    assert row["n_diverged"] == 4 and row["n_success"] == 4 and row["n_converged"] == 4
    lk = out[(out.system == "cartpole") & (out["index"] == "log_kappa")]
    assert (lk["n"] == 7).all() and (lk["n_dropped"] == 1).all()
    assert lk["note"].str.contains("NaN").all()


def test_correlations_recover_the_planted_relation():
    out = correlations(synthetic_table(), n_permutations=999, seed=0)
    assert list(out.columns[:4]) == ["system", "projection", "episode", "index"]
    assert {"rho", "p_value", "p_holm", "n", "reason"} <= set(out.columns)
    assert set(out["system"]) == {"all", "cartpole", "spacecraft"}
    # 3 scopes x 2 projections x 2 episodes x 4 indices
    assert len(out) == 48
    pooled = out[out.system == "all"]
    sharp = pooled[pooled["index"] == "sharpness"]
    assert len(sharp) == 4 and (sharp["rho"] == -1.0).all() and (sharp["n"] == 16).all()
    assert (sharp["p_value"] <= 0.002).all()
    noise = pooled[pooled["index"].isin(["basin_area", "basin_area_connected"])]
    assert (noise["rho"].abs() < 0.8).all()
    assert (pooled[pooled["index"] == "log_kappa"]["n"] == 14).all()  # 2 NaN rows dropped
    within = out[(out.system == "cartpole") & (out["index"] == "sharpness")]
    assert (within["rho"] == -1.0).all() and (within["n"] == 8).all()
    # Holm never lowers a p-value and stays in [0, 1].
    assert (out["p_holm"] >= out["p_value"] - 1e-15).all() and (out["p_holm"] <= 1).all()


def test_correlations_constant_index_gives_reason_not_crash():
    rows = synthetic_table(n_seeds=4)
    for r in rows:
        r["basin_area"] = 1.0
    out = correlations(rows, indices=("basin_area",), n_permutations=99)
    assert out["rho"].isna().all() and out["reason"].str.contains("basin_area constant").all()
    assert out["p_holm"].isna().all()


def test_table_input_forms_and_errors():
    rows = synthetic_table(n_seeds=3)
    a = summarize(rows, n_resamples=199)
    b = summarize(pd.DataFrame(rows), n_resamples=199)
    c = summarize(xr.Dataset.from_dataframe(pd.DataFrame(rows)), n_resamples=199)
    pd.testing.assert_frame_equal(a, b)
    pd.testing.assert_frame_equal(a, c)
    with pytest.raises(CriticLandscapeError, match="lacks column"):
        summarize([{k: v for k, v in rows[0].items() if k != "log_kappa"}])
    with pytest.raises(CriticLandscapeError, match="duplicate"):
        summarize(rows + rows[:1])
    with pytest.raises(CriticLandscapeError, match="system"):
        correlations(rows, by=("system",))
    with pytest.raises(CriticLandscapeError, match="no rows"):
        summarize([])
    with pytest.raises(CriticLandscapeError, match="diverged"):
        summarize([{**rows[0], "diverged": None}])
    with pytest.raises(CriticLandscapeError, match="reserved"):
        correlations([{**r, "system": "all"} for r in rows])


def test_write_stats_writes_every_file_with_its_columns(tmp_path):
    rows = synthetic_table(n_seeds=4)
    paths = write_stats(rows, tmp_path / "stats", n_resamples=199, n_permutations=199)
    assert set(paths) == {"runs", "index_summary", "correlations", "correlations_md"}
    runs = pd.read_csv(paths["runs"])
    assert list(runs.columns) == list(TABLE_COLUMNS) and len(runs) == len(rows)
    summary = pd.read_csv(paths["index_summary"])
    assert {
        "system",
        "projection",
        "episode",
        "index",
        "mean",
        "ci_low",
        "ci_high",
        "ci_method",
        "std",
        "n",
    } <= set(summary.columns)
    corr = pd.read_csv(paths["correlations"])
    assert list(corr.columns) == [
        "system",
        "projection",
        "episode",
        "index",
        "cost",
        "rho",
        "p_value",
        "p_holm",
        "n",
        "n_dropped",
        "method",
        "reason",
    ]
    md = paths["correlations_md"].read_text().splitlines()
    header = next(i for i, line in enumerate(md) if line.startswith("| system"))
    assert "p_holm" in md[header] and md[header + 1].startswith("| ---")
    assert len(md) - header - 2 == len(corr)  # one markdown row per correlation
    assert not list((tmp_path / "stats").glob(".*.tmp"))


# ----------------------------------------------------------------------------- figure


def test_axis_scale_rules():
    assert axis_scale(np.array([0.1, 0.5, 0.9])) == ("linear", None)
    assert axis_scale(np.array([1e-4, 1e-2, 0.2])) == ("log", None)
    kind, thresh = axis_scale(np.array([0.0, 3e-4, 0.2, np.nan]))
    assert kind == "symlog" and thresh == pytest.approx(1e-4)
    assert axis_scale(np.array([-1.0, 1e-4, 10.0])) == ("linear", None)


def test_plot_index_vs_cost_writes_png_of_expected_size(tmp_path):
    png = tmp_path / "fig" / "index_vs_cost.png"
    pdf = tmp_path / "fig" / "index_vs_cost.pdf"
    table = as_table(synthetic_table())
    corr = correlations(table, n_permutations=199)
    out = plot_index_vs_cost(table, corr, png, pdf, dpi=100)
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    assert (width, height) == (1100, 850)  # 11 x 8.5 in at 100 dpi
    assert pdf.read_bytes()[:5] == b"%PDF-"
    with pytest.raises(CriticLandscapeError, match="episode"):
        plot_index_vs_cost(table, corr, tmp_path / "x.png", episode="42")
    assert not (tmp_path / "x.png").exists()
