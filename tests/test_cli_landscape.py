"""The ``landscape`` and ``indices`` subcommands: outputs, and refusals that leave nothing behind."""

import json

import numpy as np
import pytest
from helpers.runs import run_dataset, write_run_dataset

from critic_landscape.cli.main import main
from critic_landscape.files.io import open_file, write_netcdf


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return write_run_dataset(
        tmp_path_factory.mktemp("run") / "run.nc", model="cartpole", episodes=12, steps=80
    )


def test_landscape_then_indices(run, tmp_path, capsys):
    out = tmp_path / "l" / "pca_final.nc"
    rc = main(
        [
            "landscape",
            "--run",
            str(run),
            "--projection",
            "pca",
            "--episode",
            "final",
            "--out",
            str(out),
            "--resolution",
            "15",
        ]
    )
    assert rc == 0 and out.exists()
    ds = open_file(out, "landscape")
    assert (
        ds.sizes["alpha"] == 15
        and ds.attrs["reference_episode"] == 12
        and ds.attrs["td_form"] == "si2001"
        and ds.attrs["td_form_requested"] == "auto"
    )
    capsys.readouterr()
    js = tmp_path / "ind.json"
    assert main(["indices", str(out), "--rho", "0.2", "--out", str(js)]) == 0
    printed = json.loads(capsys.readouterr().out)
    for key in (
        "sharpness",
        "basin_area",
        "basin_area_connected",
        "log_kappa",
        "hessian_eigenvalues",
        "epsilon",
        "rho",
        "fit_radius",
        "plane_hessian_eigenvalues",
    ):
        assert key in printed, key
    assert printed["rho"] == 0.2 and json.loads(js.read_text()) == printed


def test_landscape_options(run, tmp_path):
    mid = tmp_path / "mid.nc"
    args = [
        "landscape",
        "--run",
        str(run),
        "--projection",
        "random",
        "--episode",
        "mid",
        "--out",
        str(mid),
    ]
    assert (
        main(
            [
                *args,
                "--resolution",
                "5",
                "--seed",
                "3",
                "--td-form",
                "semi_gradient",
                "--margin",
                "0.5",
                "--engine",
                "torch",
            ]
        )
        == 0
    )
    ds = open_file(mid, "landscape")
    assert ds.attrs["reference_episode"] == 6 and ds.attrs["direction_seed"] == 3
    assert ds.attrs["td_form"] == "semi_gradient" and ds.attrs["engine"] == "torch"
    np.testing.assert_allclose(ds["alpha"].values[-1], 1.5 * np.abs(ds["path_alpha"].values).max())


@pytest.mark.parametrize(
    ("extra", "expected"), [([], "semi_gradient"), (["--td-form", "residual"], "residual")]
)
def test_td_form_follows_the_runs_critic_update_unless_given(tmp_path, extra, expected):
    ds = run_dataset("cartpole", episodes=6, steps=20, critic_update="td0")
    run = write_netcdf(ds, tmp_path / "td0.nc", kind="run", title="t")
    out = tmp_path / "l.nc"
    args = ["landscape", "--run", str(run), "--projection", "pca", "--out", str(out)]
    assert main([*args, "--resolution", "3", *extra]) == 0
    back = open_file(out, "landscape")
    assert back.attrs["td_form"] == expected and back.attrs["critic_update"] == "td0"


def _files(d):
    return sorted(p.name for p in d.rglob("*") if p.is_file())


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--resolution", "4"], "odd integer"),
        (["--resolution", "1"], "odd integer"),
        (["--projection", "umap"], "unknown projection"),
        (["--td-form", "td0"], "unknown td_form"),
        (["--episode", "3"], "episode 3 was not recorded"),
        (["--episode", "soon"], "'final', 'mid' or an integer"),
        (["--engine", "cuda"], "unknown engine"),
    ],
)
def test_bad_arguments_exit_2_and_leave_no_output(run, tmp_path, capsys, extra, message):
    out = tmp_path / "out" / "l.nc"
    args = ["landscape", "--run", str(run), "--projection", "pca", "--out", str(out)]
    # later options win in argparse, so the bad value overrides the good default
    assert main([*args, *extra]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists() and _files(tmp_path) == []


def test_bad_run_files_exit_2_and_leave_no_output(tmp_path, capsys):
    ds = run_dataset("cartpole", episodes=6, steps=20)
    src = tmp_path / "src"
    cases = {
        "missing.nc": (
            lambda p: write_netcdf(ds.drop_vars("record_critic_input"), p, kind="run", title="t"),
            "record_critic_input",
        ),
        "foreign.nc": (
            lambda p: write_netcdf(ds, p, kind="pd", title="t"),
            "not a critic-landscape run file",
        ),
        "plain.nc": (lambda p: ds.to_netcdf(p), "no critic_landscape_kind"),
        "corrupt.nc": (
            lambda p: p.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(200)),
            "not a readable NetCDF",
        ),
        "absent.nc": (lambda p: None, "not found"),
    }
    src.mkdir()
    for name, (make, message) in cases.items():
        make(src / name)
        out = tmp_path / "out" / f"{name}.landscape.nc"
        assert (
            main(["landscape", "--run", str(src / name), "--projection", "pca", "--out", str(out)])
            == 2
        ), name
        assert message in capsys.readouterr().err, name
        assert not (tmp_path / "out").exists() or _files(tmp_path / "out") == [], name


def test_indices_refuses_bad_files(tmp_path, capsys):
    bad = tmp_path / "bad.nc"
    bad.write_text("garbage")
    out = tmp_path / "ind.json"
    assert main(["indices", str(bad), "--out", str(out)]) == 2
    assert "not a readable NetCDF" in capsys.readouterr().err and not out.exists()
