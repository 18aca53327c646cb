"""Within-system AUROC tests of converged against failed runs, their table and figure, and power."""

import math
import struct

import numpy as np
import pandas as pd
import pytest
from helpers.records import separation_table
from scipy import stats as sps

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.bootstrap import LANDSCAPE_INDICES, bca_or_percentile, holm
from critic_landscape.diagnosis.auroc_table import AUROC_TABLES, auroc_markdown, read_auroc_table
from critic_landscape.diagnosis.figures import (
    plot_separation,
    separation_figure,
    write_separation_figures,
)
from critic_landscape.diagnosis.separation import (
    auroc,
    auroc_power,
    auroc_shift,
    auroc_test,
    power_curve,
    runs_needed,
    seeds_needed,
    separation,
    write_separation,
)

FAST = {"n_resamples": 999, "n_permutations": 999}


# ----------------------------------------------------------------------------- the test


def test_perfect_separation_gives_auroc_one_and_the_smallest_attainable_p():
    high, low = [5.0, 6, 7, 8, 9], [0.0, 1, 2, 3, 4]
    res = auroc_test(high, low, **FAST)
    assert res["auroc"] == 1.0 and res["method"] == "exact"
    # every one of the C(10, 5) = 252 relabellings enumerated: one per tail is as extreme
    assert res["p_value"] == pytest.approx(2 / math.comb(10, 5))
    assert res["ci_low"] == res["ci_high"] == 1.0 and res["ci_method"] == "percentile"
    flipped = auroc_test(low, high, **FAST)
    assert flipped["auroc"] == 0.0 and flipped["p_value"] == pytest.approx(res["p_value"])
    # too many relabellings to enumerate: the randomized floor 2 / (n_permutations + 1)
    big = auroc_test(np.arange(15.0) + 100, np.arange(15.0), n_resamples=199, n_permutations=999)
    assert big["method"] == "randomized" and big["p_value"] == pytest.approx(2 / 1000)


def test_identical_distributions_give_about_one_half():
    rng = np.random.default_rng(0)
    res = auroc_test(rng.normal(size=200), rng.normal(size=200), **FAST)
    assert abs(res["auroc"] - 0.5) < 0.1 and res["p_value"] > 0.01
    assert res["ci_low"] < 0.5 < res["ci_high"]
    same = auroc_test([2.0, 2.0, 2.0], [2.0, 2.0, 2.0, 2.0], **FAST)
    assert same["auroc"] == 0.5 and same["p_value"] == 1.0
    assert same["ci_low"] == same["ci_high"] == 0.5 and same["ci_method"] == "degenerate"


def test_auroc_is_mann_whitney_u_over_n1_n0_and_p_is_its_exact_test():
    rng = np.random.default_rng(3)
    # ties across and within the groups count half
    a, b = rng.integers(0, 5, size=7).astype(float), rng.integers(1, 6, size=6).astype(float)
    u = sps.mannwhitneyu(a, b).statistic
    assert auroc(a, b) == pytest.approx(u / (7 * 6))
    assert auroc_test(a, b, **FAST)["auroc"] == pytest.approx(u / 42)
    # without ties the permutation distribution is the exact Mann-Whitney null: same p
    x, y = rng.normal(0.8, 1, size=6), rng.normal(0, 1, size=7)
    res = auroc_test(x, y, n_resamples=199, n_permutations=10000)
    assert res["method"] == "exact"
    exact = sps.mannwhitneyu(x, y, alternative="two-sided", method="exact").pvalue
    assert res["p_value"] == pytest.approx(exact)


def pairwise_auroc(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    """The AUROC by counting every pair, batched over the other axes: the O(n1 n0) oracle."""
    a, b = np.moveaxis(a, axis, -1), np.moveaxis(b, axis, -1)
    gt = (a[..., :, None] > b[..., None, :]).sum(axis=(-2, -1))
    eq = (a[..., :, None] == b[..., None, :]).sum(axis=(-2, -1))
    return (gt + 0.5 * eq) / (a.shape[-1] * b.shape[-1])


@pytest.mark.parametrize("n1, n0", [(1, 1), (1, 9), (7, 6), (40, 3), (300, 200)])
def test_rank_auroc_equals_the_pairwise_count_with_ties(n1, n0):
    rng = np.random.default_rng(n1 * 1000 + n0)
    for values in (4, 50, 10**6):  # heavy ties, some, almost none
        a = rng.integers(0, values, size=n1).astype(float)
        b = rng.integers(1, values + 1, size=n0).astype(float)
        a[rng.random(n1) < 0.1], b[rng.random(n0) < 0.1] = np.inf, -np.inf
        assert abs(auroc(a, b) - float(pairwise_auroc(a, b))) <= 1e-12
        # the bootstrap interval resamples through the same statistic, batched over resamples
        if min(n1, n0) >= 3 and values == 4:
            mine = auroc_test(a, b, n_resamples=499, n_permutations=99, seed=2)
            oracle = bca_or_percentile((a, b), pairwise_auroc, 499, 0.95, 2, vectorized=True)
            assert mine["ci_method"] == oracle[2]
            assert abs(mine["ci_low"] - oracle[0]) <= 1e-12
            assert abs(mine["ci_high"] - oracle[1]) <= 1e-12


def test_auroc_test_is_deterministic_for_a_fixed_seed():
    rng = np.random.default_rng(5)
    a, b = rng.normal(0.5, 1, size=12), rng.normal(0, 1, size=11)
    first = auroc_test(a, b, seed=4, **FAST)
    assert first == auroc_test(a, b, seed=4, **FAST)
    other = auroc_test(a, b, seed=5, **FAST)
    assert first["auroc"] == other["auroc"]
    assert (first["ci_low"], first["p_value"]) != (other["ci_low"], other["p_value"])


def test_auroc_test_degenerate_inputs_are_named_not_raised():
    res = auroc_test([1.0, 2.0, np.nan], [], **FAST)
    assert np.isnan(res["auroc"]) and np.isnan(res["p_value"]) and res["method"] == "none"
    assert "2 converged, 0 failed" in res["reason"] and res["n_dropped"] == 1
    few = auroc_test([3.0, 4.0], [1.0, 2.0, 0.0], **FAST)
    assert few["auroc"] == 1.0 and np.isfinite(few["p_value"])
    assert np.isnan(few["ci_low"]) and few["ci_method"] == "none" and "fewer than 3" in few["note"]
    # one run of an outcome: it sits at each of the 5 pooled ranks in turn; the top one gives
    # the one-sided 1/5, two-sided 2/5, as the exact Mann-Whitney test does
    single = auroc_test([9.0], [1.0, 2.0, 3.0, 4.0], **FAST)
    assert single["auroc"] == 1.0 and single["p_value"] == pytest.approx(0.4)
    exact = sps.mannwhitneyu([9.0], [1.0, 2.0, 3.0, 4.0], method="exact").pvalue
    assert single["p_value"] == pytest.approx(exact) and single["method"] == "exact"
    other = auroc_test([1.0, 2.0, 3.0, 4.0], [2.5], **FAST)
    assert other["auroc"] == 0.5 and other["p_value"] == 1.0
    with pytest.raises(CriticLandscapeError, match="both outcomes"):
        auroc([1.0], [np.nan])
    with pytest.raises(CriticLandscapeError, match="confidence"):
        auroc_test([1.0], [2.0], confidence=1.0)


# ----------------------------------------------------------------------------- the table


def test_separation_rows_family_and_holm_order():
    out = separation(separation_table(), **FAST)
    assert list(out.columns) == list(AUROC_TABLES["separation"].names)
    assert len(out) == 3 * 2 * 2 * len(LANDSCAPE_INDICES)
    tested = out[np.isfinite(out["p_value"])]
    # the family: both systems with both outcomes x 2 projections x 2 episodes x 4 indices
    assert set(tested["system"]) == {"cartpole", "cartpole_literal"} and len(tested) == 32
    assert (out["family_size"] == 32).all()
    np.testing.assert_array_equal(out["p_holm"], holm(out["p_value"]))
    # Holm keeps the order of the p-values, never lowers one, and caps at 1
    order = np.argsort(tested["p_value"].to_numpy(), kind="stable")
    assert np.all(np.diff(tested["p_holm"].to_numpy()[order]) >= 0)
    assert (tested["p_holm"] >= tested["p_value"]).all() and (tested["p_holm"] <= 1).all()
    sharp = tested[(tested["system"] == "cartpole") & (tested["index"] == "sharpness")]
    assert (sharp["auroc"] == 1.0).all() and (sharp["n_converged"] == 5).all()
    np.testing.assert_allclose(sharp["p_value"], 2 / 252)
    # the smallest p's adjustment is m p (Holm's first step)
    np.testing.assert_allclose(sharp["p_holm"], 32 * 2 / 252)
    lk = tested[(tested["system"] == "cartpole") & (tested["index"] == "log_kappa")]
    assert (lk["n_failed"] == 4).all() and (lk["n_dropped"] == 1).all()
    space = out[out["system"] == "spacecraft"]
    assert len(space) == 16 and space["auroc"].isna().all() and space["p_holm"].isna().all()
    assert space["reason"].str.contains("0 converged, 10 failed").sum() == 12
    # the counts are of finite values: seed 9's log kappa is NaN
    assert space["reason"].str.contains("0 converged, 9 failed").sum() == 4


def test_separation_needs_the_outcome_column():
    rows = [{k: v for k, v in r.items() if k != "converged"} for r in separation_table(4)]
    with pytest.raises(CriticLandscapeError, match="converged"):
        separation(rows, **FAST)


def test_markdown_lists_every_test_and_the_untested_systems():
    out = separation(separation_table(), **FAST)
    md = auroc_markdown(out, "separation")
    assert "family of all 32 tests" in md
    lines = md.splitlines()
    tested_rows = [line for line in lines if line.startswith("| cartpole")]
    assert len(tested_rows) == 32
    # one line per system and reason: 12 rows with 10 failed runs, 4 (log kappa) with 9
    untested = [line for line in lines if line.startswith("| spacecraft")]
    assert untested == [
        "| spacecraft | 12 | only one outcome (0 converged, 10 failed): no test possible |",
        "| spacecraft | 4 | only one outcome (0 converged, 9 failed): no test possible |",
    ]


def test_write_separation_writes_the_table_and_a_figure_per_system(tmp_path):
    figures = {
        s: [tmp_path / "fig" / f"auroc_{s}.png", tmp_path / "fig" / f"auroc_{s}.pdf"]
        for s in ("cartpole", "spacecraft")
    }
    out = write_separation(separation_table(), tmp_path / "stats", **FAST)
    out.update(
        write_separation_figures(read_auroc_table(out["auroc"], "separation"), figures, dpi=50)
    )
    assert set(out) == {"auroc", "auroc_md", "auroc_cartpole", "auroc_spacecraft"}
    table = pd.read_csv(out["auroc"])
    assert list(table.columns) == list(AUROC_TABLES["separation"].names) and len(table) == 48
    for png, pdf in figures.values():
        data = png.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        assert struct.unpack(">II", data[16:24]) == (400, 250)  # 8 x 5 in at 50 dpi
        assert pdf.read_bytes()[:5] == b"%PDF-"
    assert not list(tmp_path.rglob(".*.tmp"))
    with pytest.raises(CriticLandscapeError, match="no separation rows"):
        separation_figure(separation(separation_table(4), **FAST), "pd")


def test_figures_drawn_from_the_csv_equal_those_drawn_from_the_table(tmp_path):
    """The workflow draws the AUROC figures from auroc.csv in a figure job: the file must give
    back the table, and the same picture."""
    sep = separation(separation_table(), **FAST)
    out = write_separation(separation_table(), tmp_path / "stats", **FAST)
    back = read_auroc_table(out["auroc"], "separation")
    pd.testing.assert_frame_equal(
        back, sep.fillna({c: "" for c in ("reason", "note")}), check_dtype=False
    )
    direct = {s: [tmp_path / "a" / f"{s}.png"] for s in ("cartpole", "spacecraft")}
    from_csv = {s: [tmp_path / "b" / f"{s}.png"] for s in ("cartpole", "spacecraft")}
    for s, paths in direct.items():
        plot_separation(sep, s, paths[0], dpi=50)
    written = write_separation_figures(
        read_auroc_table(out["auroc"], "separation"), from_csv, dpi=50
    )
    assert set(written) == {"auroc_cartpole", "auroc_spacecraft"}
    for s in direct:
        assert direct[s][0].read_bytes() == from_csv[s][0].read_bytes()


# ----------------------------------------------------------------------------- power


def test_auroc_shift_and_power_known_answers():
    assert auroc_shift(0.8) == pytest.approx(math.sqrt(2) * sps.norm.ppf(0.8))
    assert auroc_shift(0.8) == pytest.approx(1.1902, abs=1e-4)
    assert auroc_shift(0.5) == 0.0
    # under the null the test rejects at (at most) its level alpha / m
    assert auroc_power(20, 20, auroc=0.5, alpha=0.05, m=1, n_sim=4000) <= 0.05 + 0.01
    # 5 vs 5 cannot reach p <= 0.05 / 32 (the smallest attainable p is 2/252 = 0.0079)
    assert auroc_power(5, 5, m=32, n_sim=500) == 0.0
    a = auroc_power(15, 15, n_sim=2000, seed=1)
    assert a == auroc_power(15, 15, n_sim=2000, seed=1)
    curve = power_curve([10, 20, 30], n_sim=2000)
    assert list(curve["n_per_outcome"]) == [10, 20, 30]
    assert curve["power"].is_monotonic_increasing and (curve["level"] == 0.05 / 32).all()


def test_runs_needed_for_auroc_0_8_after_holm_over_32_tests():
    # the number docs/statistics.md reports: 27 runs of each outcome (26 gives 0.795)
    assert runs_needed(auroc=0.8, power=0.8, alpha=0.05, m=32) == 27
    assert auroc_power(26, 26) < 0.8 <= auroc_power(27, 27)


def test_seeds_needed_binomial_known_answers():
    # N = 2: P(K = 1) = 0.5; N = 3: P(1 <= K <= 2) = 0.75
    assert seeds_needed(1, 0.5, probability=0.75) == 3
    k = sps.binom(seeds_needed(27, 0.4), 0.4)
    n = seeds_needed(27, 0.4)
    assert k.cdf(n - 27) - k.cdf(26) >= 0.9
    k = sps.binom(n - 1, 0.4)
    assert k.cdf(n - 1 - 27) - k.cdf(26) < 0.9
    with pytest.raises(CriticLandscapeError, match="rate"):
        seeds_needed(5, 1.0)


def test_figure_p_values_fit_four_characters():
    from critic_landscape.diagnosis.figures import short_p

    shown = [short_p(p) for p in (0.912, 0.056, 0.0185, 0.00064, 2e-05, float("nan"))]
    assert shown == ["0.91", "0.06", "0.02", "6e-4", "2e-5", "n/a"]
    assert all(len(s) <= 4 for s in shown)
