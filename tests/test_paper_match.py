"""The paper-match table and figure: loss spikes, per-setting criteria, files from run records."""

import json

import numpy as np
import pandas as pd
import pytest
from helpers.runs import write_run_dataset
from matplotlib.image import imread

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.paper_match import (
    CRITERIA,
    PAPER_MATCH_FILES,
    loss_profile,
    paper_match,
    setting_rows,
)
from critic_landscape.figures.paper_match import plot_paper_match


def _steps(means, per=5):
    """critic_loss and step_episode of episodes with the given mean losses (per steps each)."""
    loss = np.repeat(np.asarray(means, dtype=float), per)
    episode = np.repeat(np.arange(1, len(means) + 1), per)
    return loss, episode


def test_a_spike_rises_mid_run_and_falls():
    means = [1.0] * 30
    means[15] = 50.0
    p = loss_profile(*_steps(means))
    assert p["spiked"] and p["loss_peak_episode"] == 16 and p["peak_over_median"] == 50.0
    # a peak inside the first spike_after episodes is the initial transient, not a spike
    early = [50.0] + [1.0] * 29
    assert not loss_profile(*_steps(early))["spiked"]
    # a loss that rises and stays up, or explodes (non-finite), has no fall: no spike
    assert not loss_profile(*_steps([1.0] * 15 + [50.0] * 15))["spiked"]
    exploding = [1.0] * 20 + [np.nan] * 10
    p = loss_profile(*_steps(exploding))
    assert not p["spiked"] and p["loss_peak"] == np.inf
    # below the factor: no spike
    means[15] = 9.0
    assert not loss_profile(*_steps(means))["spiked"]
    assert loss_profile(*_steps(means), spike_factor=5.0)["spiked"]


def test_loss_profile_refuses_mismatched_arrays():
    with pytest.raises(CriticLandscapeError, match="differ in shape"):
        loss_profile(np.ones(5), np.ones(4))


def _row(system, seed, **kw):
    base = {
        "system": system, "seed": seed, "critic_update": "si2001", "torque_scale": 1.0,
        "input_scale": "raw", "failure_reward": None, "episodes": 300, "diverged": False,
        "episodes_run": 300, "bounded": True, "spiked": False, "frozen_failed": True,
        "normalized_cost": 0.15, "pc1": 80.0, "pc2": 9.0,
    }  # fmt: skip
    return {**base, **kw}


def test_a_setting_reproduces_the_paper_only_when_it_meets_all_five():
    runs = pd.DataFrame(
        [_row("match", s, spiked=s == 0) for s in range(4)]
        + [_row("diverges", s, diverged=True, bounded=False, episodes_run=5, pc1=100.0, pc2=0.0)
           for s in range(4)]
        + [_row("no_spike", s) for s in range(4)]
    )  # fmt: skip
    table = setting_rows(runs).set_index("system")
    assert table.loc["match", "reproduces"] and table.loc["match", "criteria_met"] == len(CRITERIA)
    d = table.loc["diverges"]
    assert d["diverged"] == 4 and not d["meets_bounded"] and not d["meets_pca"]
    assert d["meets_failing"] and d["meets_cost"] and not d["reproduces"]
    assert not table.loc["no_spike", "meets_spiking"] and not table.loc["no_spike", "reproduces"]


def test_paper_match_files_from_runs_and_records(tmp_path):
    """The rule's function on run files and records: the table, its rows and the figure."""
    runs, evs, idxs = [], [], []
    for seed in range(3):
        run = write_run_dataset(tmp_path / f"run{seed}.nc", episodes=12, seed=seed)
        ev = {"system": "sc", "seed": seed, "diverged": False, "episodes_run": 12,
              "failed": True, "normalized_cost": 0.1 * (seed + 1)}  # fmt: skip
        idx = {"system": "sc", "seed": seed, "explained_variance_ratio": [0.8, 0.1]}
        for rec, name, out in ((ev, "ev", evs), (idx, "idx", idxs)):
            path = tmp_path / f"{name}{seed}.json"
            path.write_text(json.dumps(rec))
            out.append(path)
        runs.append(run)
    outputs = {name: tmp_path / "out" / f"{name}.txt" for name in PAPER_MATCH_FILES}
    table, rows = paper_match(runs, evs, idxs, outputs)
    assert len(rows) == 3 and table.loc[0, "seeds"] == 3 and table.loc[0, "frozen_failed"] == 3
    assert table.loc[0, "normalized_cost_median"] == pytest.approx(0.2)
    assert table.loc[0, "pc1_median"] == pytest.approx(80.0)
    md = outputs["table_md"].read_text()
    assert md.startswith("| system |") and "| paper (one run) |" in md and "reproduces" in md
    png, pdf = tmp_path / "f" / "pm.png", tmp_path / "f" / "pm.pdf"
    plot_paper_match(outputs["runs_csv"], [png, pdf], dpi=60)
    assert imread(png).shape[0] > 100 and pdf.stat().st_size > 1000
    with pytest.raises(CriticLandscapeError, match="one evaluation and one indices"):
        paper_match(runs, evs[:2], idxs, outputs)
