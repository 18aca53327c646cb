"""The landmark study's features of a run (critic_landscape.forecast.features): the at-risk
rule, the baseline, and candidates read at episode k only."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from critic_landscape.forecast.features import NOT_MEASURED, at_risk, run_rows, with_split


def cartpole_run(lengths, failed, seed=3, max_steps=100, limit=50.0):
    e = len(lengths)
    rng = np.random.default_rng(seed)
    return {
        "model": "cartpole",
        "seed": seed,
        "max_steps": max_steps,
        "weight_limit": limit,
        "episode_length": np.asarray(lengths),
        "episode_failed": np.asarray(failed),
        "critic_weights": rng.normal(size=(e, 7)),
        "actor_weights": rng.normal(size=(e, 5)),
        "reinforcement_per_failure": -1.0,
    }


def test_at_risk_rules():
    ok = np.ones(4, bool)
    lengths, failed = np.array([10, 20, 100, 30]), np.array([1, 1, 0, 1])
    assert at_risk("cartpole", 2, lengths, failed, 100, ok) == ""
    # episode 3 ran max_steps without failure: balanced from k = 3 on
    assert at_risk("cartpole", 3, lengths, failed, 100, ok) == "balanced"
    assert at_risk("cartpole", 4, lengths, failed, 100, ok) == "balanced"
    # an episode the run never reached, or weights beyond the limit at k
    assert at_risk("cartpole", 5, lengths, failed, 100, ok) == "diverged"
    bad = np.array([True, False, True, True])
    assert at_risk("spacecraft", 2, lengths, failed, 100, bad) == "weights"
    # the spacecraft has no balancing rule: a run of max_steps stays at risk
    assert at_risk("spacecraft", 3, lengths, failed, 100, ok) == ""


def test_baseline_uses_episodes_up_to_k_only():
    run = cartpole_run([10, 20, 40, 80], [1, 1, 1, 1])
    rows = run_rows(run, True, [1, 2, 3])
    r2 = rows[1]
    assert r2["log_mean_length"] == pytest.approx(math.log(15.0))
    assert r2["log_length"] == pytest.approx(math.log(20.0))
    assert r2["return_so_far"] == -2.0
    assert r2["log_critic_norm"] == pytest.approx(
        math.log(np.linalg.norm(run["critic_weights"][1]))
    )
    # changing an episode after k changes nothing at k
    later = cartpole_run([10, 20, 40, 5000], [1, 1, 1, 0])
    assert run_rows(later, True, [2])[0] == r2
    assert [r["failed"] for r in rows] == [1, 1, 1]


def test_candidates_read_at_their_episode_and_nan_where_absent():
    run = cartpole_run([10, 20, 40, 80, 90], [1] * 5)
    truth = {
        "episode": np.array([1, 3]),
        "spearman": np.array([0.1, 0.3]),
        "rmse_relative": np.array([2.0, 4.0]),
        "actor_agreement": np.array([[0.5], [0.75]]),
        "signal_cosine": np.array([np.nan, np.nan]),
    }
    td = {"episode": np.arange(1, 6), "feature_spectral_abscissa": np.arange(1, 6) * 0.1}
    indices = {3: {"defined": True, "sharpness": 2.5, "basin_area_fraction": 0.4, "log_kappa": 1.0}}
    rows = run_rows(run, False, [1, 3], truth=truth, td=td, indices=indices)
    first, third = rows
    assert first["truth_direction_agreement"] == 0.5
    assert third["truth_direction_agreement"] == 0.75
    assert third["truth_spearman"] == 0.3
    assert math.isnan(third["truth_gradient_cosine"])  # bang-bang: no cosine
    assert third["td_feature_abscissa"] == pytest.approx(0.3)
    assert math.isnan(third["td_curvature_abscissa"])  # not in the file
    assert third["probe_random_sharpness"] == 2.5
    assert math.isnan(first["probe_random_sharpness"])  # no index file at k = 1
    assert math.isnan(first["roa_share"])  # no closed-loop file
    # not measured: absent, not NaN (docs/forecast_protocol.md, amendment 1)
    assert not set(NOT_MEASURED) & set(third)


def test_undefined_landscape_gives_nan():
    run = cartpole_run([10, 20], [1, 1])
    indices = {1: {"defined": False, "sharpness": None}}
    (row,) = run_rows(run, True, [1], indices=indices)
    assert math.isnan(row["probe_random_sharpness"])


def test_with_split():
    rows = [{"seed": 1}, {"seed": 7}]
    out = with_split(rows, "C1", [0, 1, 2])
    assert [r["split"] for r in out] == ["training", "held_out"]
    assert {r["configuration"] for r in out} == {"C1"}


def test_run_study_writes_the_rule_outputs_from_run_files(tmp_path):
    """The study's job on 24 synthetic cart-pole run files with hand-set outcomes and no
    per-run analysis (every candidate not measured): the rule's outputs, the features table,
    and a refusal when the rule's outputs are not the study's files."""
    import json

    import pandas as pd
    from helpers.runs import write_run_dataset

    from critic_landscape import CriticLandscapeError
    from critic_landscape.forecast.report import output_files, run_study

    seeds = list(range(24))
    runs, evaluations = [], []
    for seed in seeds:
        runs.append(
            write_run_dataset(
                tmp_path / f"run{seed}.nc", model="cartpole", style="training", episodes=6,
                steps=60, seed=seed, success=seed % 3 == 0,
            )
        )  # fmt: skip
        evaluations.append(tmp_path / f"eval{seed}.json")
        evaluations[-1].write_text(json.dumps({"failed": seed % 2 == 0, "diverged": False}))
    out = tmp_path / "forecast"
    outputs = [str(out / "features.csv"), *(str(out / f) for f in output_files(["C1"]))]
    inputs = {"run": [str(p) for p in runs], "evaluation": [str(p) for p in evaluations]}
    line = run_study(inputs, {"cartpole": "C1"}, seeds, [1, 2], seeds[:12], outputs, 200)
    assert line.startswith("48 rows of 1 configurations")
    for path in outputs:
        assert Path(path).exists(), path
    table = pd.read_csv(outputs[0])
    assert len(table) == 24 * 2
    assert set(table["configuration"]) == {"C1"}
    assert table.groupby("split")["seed"].nunique().to_dict() == {"held_out": 12, "training": 12}
    assert table["failed"].tolist()[::2] == [s % 2 == 0 for s in seeds]
    tests = pd.read_csv(out / "C1.csv")
    assert set(tests["status"]) == {"not measured"}  # no truth, spectrum or landscape files
    with pytest.raises(CriticLandscapeError, match="outputs differ"):
        run_study(inputs, {"cartpole": "C1"}, seeds, [1, 2], seeds[:12], outputs[:-1], 200)


def test_the_spacecraft_s_event_is_divergence_the_cart_pole_s_failure(tmp_path):
    """Protocol section 1: C3 and C4 count a run as the event when it diverged, whatever its
    frozen policy's evaluation; C1 and C2 when the evaluation failed or the run diverged."""
    import json

    from helpers.runs import run_dataset

    from critic_landscape.files.io import write_netcdf
    from critic_landscape.forecast.features import outcome_event, run_rows_from_files

    assert outcome_event("spacecraft", True, "failed")
    assert not outcome_event("spacecraft", False, "failed")
    assert outcome_event("cartpole", False, "failed")
    assert not outcome_event("cartpole", False, "converged")
    evaluation = tmp_path / "eval.json"
    evaluation.write_text(json.dumps({"failed": True, "diverged": False}))
    for diverged in (0, 1):
        ds = run_dataset(model="spacecraft", style="training", episodes=4, steps=40, seed=1)
        ds.attrs["diverged"] = diverged
        path = write_netcdf(ds, tmp_path / f"run{diverged}.nc", kind="run", title="test")
        rows = run_rows_from_files(path, evaluation, [1, 2])
        assert [row["failed"] for row in rows] == [diverged, diverged]
