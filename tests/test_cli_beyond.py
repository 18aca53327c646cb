"""The `evolution`, `curvature` and `pd`/`evaluate` commands end to end on a tiny run."""

import json

import pytest
import xarray as xr
from PIL import Image

from critic_landscape.cli.main import main


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "run.nc"
    argv = ["train", "--system", "cartpole", "--seed", "1", "--out", str(out), "--quiet"]
    argv += ["--set", "episodes=8", "--set", "max_steps=150", "--set", "record_every=2"]
    assert main(argv) == 0
    return out


def test_evolution_command(tiny_run, tmp_path, capsys):
    out, gif = tmp_path / "evo.nc", tmp_path / "evo.gif"
    argv = ["evolution", "--run", str(tiny_run), "--out", str(out), "--gif", str(gif)]
    assert main([*argv, "--resolution", "11", "--every", "2"]) == 0
    summary = json.loads(capsys.readouterr().out)
    ds = xr.open_dataset(out)
    assert list(ds["snapshot_episode"].values) == summary["snapshots"]
    assert set(ds["loss"].dims) == {"snapshot", "alpha", "beta"}
    assert Image.open(gif).n_frames == len(summary["snapshots"])


def test_evolution_bad_stride_leaves_nothing(tiny_run, tmp_path, capsys):
    out = tmp_path / "evo.nc"
    assert main(["evolution", "--run", str(tiny_run), "--out", str(out), "--every", "0"]) == 2
    assert "every" in capsys.readouterr().err
    assert not out.exists()


def test_curvature_command(tiny_run, tmp_path, capsys):
    out = tmp_path / "curv.json"
    assert main(["curvature", "--run", str(tiny_run), "--out", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["hessian"]["captured_fraction"] == pytest.approx(1.0, abs=1e-9)
    assert 0.0 <= printed["random"]["captured_fraction"] <= 1.0 + 1e-12
    assert out.exists()
    bad = tmp_path / "curv.txt"
    assert main(["curvature", "--run", str(tiny_run), "--out", str(bad)]) == 2
    assert ".json or .nc" in capsys.readouterr().err and not bad.exists()


def test_pd_and_evaluate_commands(tiny_run, tmp_path, capsys):
    pd_out = tmp_path / "pd.nc"
    assert main(["pd", "--out", str(pd_out), "--duration", "20"]) == 0
    ds = xr.open_dataset(pd_out)
    assert float(ds["time"][-1]) == pytest.approx(20.0)
    assert main(["evaluate", "--run", str(tiny_run)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result) >= {"normalized_cost", "mean_cost", "failed", "steps"}
    assert 0.0 <= result["normalized_cost"] <= 1.0
    assert main(["pd", "--out", str(tmp_path / "x.nc"), "--system", "cartpole"]) == 2
    assert not (tmp_path / "x.nc").exists()
