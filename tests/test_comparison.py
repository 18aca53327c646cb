"""The off-policy comparison's table (critic_landscape.analysis.comparison) from its JSON inputs,
without Snakemake: a twin-critic SAC row beside an ADHDP row, as rule comparison writes them
(tests/test_offpolicy_workflow.py, slow, checks the rule's table and figure end to end)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.comparison import comparison_frame, write_comparison_table

RUNS = (
    {"label": "SAC (16 x 16)", "system": "spacecraft_sac", "outcome": "converged"},
    {"label": "ADHDP", "system": "spacecraft", "outcome": "failed"},
)


def write_json(path: Path, record: dict) -> Path:
    path.write_text(json.dumps(record))
    return path


@pytest.fixture
def inputs(tmp_path):
    """(indices, evaluations, head losses) of RUNS: the SAC run within limits with two Q heads,
    the ADHDP run at a state limit, without a plane Hessian or PCA variances."""
    indices = [
        write_json(
            tmp_path / "sac_indices.json",
            {"seed": 0, "loss_center": 1.5, "sharpness": 2.0, "basin_area_fraction": 0.25}
            | {"plane_log_kappa": 3.0, "explained_variance_ratio": [0.6, 0.3, 0.1]},
        ),
        write_json(
            tmp_path / "adhdp_indices.json",
            {"seed": 4, "loss_center": 0.5, "sharpness": 7.0, "basin_area_fraction": 0.5}
            | {"plane_log_kappa": None},
        ),
    ]
    evaluations = [
        write_json(
            tmp_path / "sac_eval.json",
            {"algorithm": "sac", "failed": False, "final_attitude_error": 0.01}
            | {"normalized_cost": 0.2, "mean_cost": 0.1},
        ),
        write_json(tmp_path / "adhdp_eval.json", {"failed": True, "normalized_cost": 0.9}),
    ]
    return indices, evaluations, [[1.0, 2.0], None]


def test_a_row_per_run_with_its_result_indices_and_heads(inputs):
    indices, evaluations, heads = inputs
    frame = comparison_frame(RUNS, indices, evaluations, heads)
    sac, adhdp = frame.to_dict("records")
    assert (sac["run"], sac["system"], sac["algorithm"], sac["seed"]) == (
        "SAC (16 x 16)",
        "spacecraft_sac",
        "SAC",
        0,
    )
    assert sac["evaluation"] == "within limits" and adhdp["evaluation"] == "state limit"
    assert (adhdp["algorithm"], adhdp["seed"], adhdp["outcome"]) == ("ADHDP", 4, "failed")
    assert sac["sharpness"] == 2.0 and sac["basin area / grid area"] == 0.25
    assert sac["PC1 + PC2 variance [%]"] == pytest.approx(90.0)
    assert sac["Q head losses at centre"] == "1 / 2"
    assert sac["head loss spread"] == pytest.approx((2.0 - 1.0) / 1.5)
    # what an ADHDP run lacks is NaN, not a number
    assert adhdp["Q head losses at centre"] == "one critic"
    for column in ("head loss spread", "log kappa (plane Hessian)", "PC1 + PC2 variance [%]"):
        assert np.isnan(adhdp[column]), column
    assert np.isnan(adhdp["final attitude error [rad]"]) and np.isnan(adhdp["mean stage cost"])


def test_the_table_is_written_as_csv_and_markdown_with_its_note(inputs, tmp_path):
    frame = comparison_frame(RUNS, *inputs)
    csv, md = tmp_path / "comparison.csv", tmp_path / "comparison.md"
    write_comparison_table(frame, csv, md, note="the reading note")
    back = pd.read_csv(csv)
    assert list(back.columns) == list(frame.columns) and len(back) == 2
    assert back["sharpness"].tolist() == [2.0, 7.0]
    text = md.read_text()
    assert text.startswith("# Off-policy comparison\n")
    assert "| SAC (16 x 16) | spacecraft_sac | SAC |" in text
    assert "| ADHDP | spacecraft | ADHDP |" in text
    assert "| - |" in text  # a missing number shown as a dash
    assert text.rstrip().endswith("the reading note")


def test_one_json_per_run_or_a_clear_error(inputs):
    indices, evaluations, heads = inputs
    with pytest.raises(CriticLandscapeError, match="one indices and evaluation JSON per run"):
        comparison_frame(RUNS, indices[:1], evaluations, heads)
