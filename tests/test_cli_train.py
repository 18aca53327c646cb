"""``critic-landscape train`` end to end, and refusal of bad input before any work."""

import json
import os
import subprocess
import sys

import pytest

from critic_landscape.cli.main import main
from critic_landscape.files.runs import open_run


def test_train_command_end_to_end(tmp_path):
    out = tmp_path / "runs" / "r.nc"
    cmd = [sys.executable, "-m", "critic_landscape.cli.main", "train", "--system", "cartpole"]
    cmd += ["--seed", "0", "--out", str(out), "--set", "episodes=5", "--quiet"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["system"] == "cartpole" and summary["episodes_run"] == 5
    assert summary["out"] == str(out)
    ds = open_run(out)
    assert ds.sizes["episode"] == 5 and ds.attrs["seed"] == 0
    assert summary["final_episode_length"] == int(ds["episode_length"].values[-1])
    assert list(tmp_path.joinpath("runs").iterdir()) == [out]  # no temporary left behind


def test_train_in_process_with_config_and_progress(tmp_path, capsys):
    cfg = tmp_path / "config.yaml"
    cfg.write_text(
        "systems:\n  cp_sw:\n    model: cartpole\n    preset: si_wang\n    episodes: 3\n"
    )
    out = tmp_path / "sw.nc"
    assert (
        main(["train", "--system", "cp_sw", "--seed", "2", "--out", str(out), "--config", str(cfg)])
        == 0
    )
    captured = capsys.readouterr()
    assert json.loads(captured.out)["system"] == "cp_sw"
    assert "cp_sw" in captured.err  # the progress bar, on stderr
    ds = open_run(out)
    assert ds.attrs["system"] == "cp_sw" and ds.attrs["model"] == "cartpole"
    assert json.loads(ds.attrs["config"])["lr_schedule"] == "si_wang"


@pytest.mark.parametrize(
    "args,message",
    [
        (["--system", "pendulum"], "unknown system"),
        (["--system", "cartpole", "--set", "learning_speed=0.1"], "unknown setting"),
        (["--system", "cartpole", "--set", "learning_rate=0.1"], "for the off-policy algorithms"),
        (["--system", "cartpole", "--set", "episodes=abc"], "episodes"),
        (["--system", "cartpole", "--set", "lr_critic=fast"], "lr_critic"),
        (["--system", "cartpole", "--set", "bias=3"], "bias"),
        (["--system", "cartpole", "--set", "episodes=0"], "episodes"),
        (["--system", "spacecraft", "--set", "max_steps=0"], "max_steps"),
        (["--system", "cartpole", "--set", "episodes"], "key=value"),
        (["--system", "cartpole", "--seed", "-1"], "seed"),
        (["--system", "cartpole", "--set", "lr_critic=nan"], "'lr_critic' is nan"),
        (["--system", "cartpole", "--set", "gamma=inf"], "'gamma' is inf"),
        (["--system", "spacecraft", "--set", "initial_state=[0, .nan, 0, 0, 0, 0]"], "[1]"),
        (["--system", "cartpole", "--set", "critic_update=sarsa"], "critic_update"),
        (["--system", "cartpole", "--set", "critic_grad_clip=-1"], "critic_grad_clip"),
    ],
)
def test_bad_input_is_refused_without_output(tmp_path, capsys, args, message):
    out = tmp_path / "never.nc"
    if "--seed" not in args:
        args = [*args, "--seed", "0"]
    assert main(["train", *args, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "error" in err and message in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_the_command_sizes_the_blas_pool_before_numpy_loads():
    """Building the parser imports numpy; the pool size must be set before that, or OpenBLAS
    starts one thread per core whatever --threads says (results then differ in the last bits
    between machines)."""
    import subprocess
    import sys

    code = (
        "import importlib\n"
        "m = importlib.import_module('critic_landscape.cli.main')\n"
        "m.limit_threads(['--threads', '1', 'train'])\n"
        "m.build_parser()\n"
        "from threadpoolctl import threadpool_info\n"
        "print(sorted({i['num_threads'] for i in threadpool_info()}))\n"
    )
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[1]"
