"""Landscape evolution: frames equal separately built snapshot landscapes, the file contract,
the episode stride, the GIF, and refusals that leave nothing behind."""

import json

import numpy as np
import pytest
import xarray as xr
from helpers.runs import run_dataset, write_run_dataset
from PIL import Image, ImageSequence

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.adhdp.training import train, write_run
from critic_landscape.cli.main import evolution_files
from critic_landscape.figures.evolution import FrameRenderer, animate, plot_evolution_frame
from critic_landscape.files.io import KIND_ATTR, open_file, write_netcdf
from critic_landscape.indices.compute import compute_indices
from critic_landscape.landscape import (
    batch_from_landscape,
    grid_loss,
    landscape_data_from_run_file,
    plane_from_landscape,
)
from critic_landscape.landscape.evolution import (
    evolution_from_run_file,
    frame_landscape,
    select_snapshot_episodes,
    write_evolution,
)
from critic_landscape.settings.adhdp import resolve_settings

RES = 15


@pytest.fixture(scope="module")
def run(trained_cartpole_run):
    """A real (tiny) cart-pole run recording episodes 2, 4 (mid), 6 and 8 (final)."""
    return trained_cartpole_run


@pytest.fixture(scope="module")
def sc_run(tmp_path_factory):
    """A synthetic spacecraft run (critic with biases) recording episodes 3, 6, 9, 12."""
    return write_run_dataset(
        tmp_path_factory.mktemp("sc") / "sc.nc",
        model="spacecraft",
        episodes=12,
        steps=50,
        extra_recorded=(3, 9),
    )


@pytest.fixture(scope="module")
def evo(run):
    return evolution_from_run_file(run, "pca", resolution=RES)


def _rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.mark.parametrize("which", ["run", "sc_run"])
@pytest.mark.parametrize("projection", ["pca", "random"])
def test_frames_equal_single_snapshot_landscapes(request, which, projection):
    path = request.getfixturevalue(which)
    ev = evolution_from_run_file(path, projection, resolution=RES, seed=3)
    eps = [int(e) for e in ev["snapshot_episode"].values]
    assert eps == json.loads(xr.open_dataset(path).attrs["recorded_episodes"])
    singles = {ep: landscape_data_from_run_file(path, projection, episode=ep, resolution=RES, seed=3).to_xarray() for ep in eps}  # fmt: skip
    spec = MLPSpec(**json.loads(ev.attrs["critic_spec"]))
    for k, ep in enumerate(eps):
        s = singles[ep]
        np.testing.assert_array_equal(ev["center"].values[k], s["center"].values)
        np.testing.assert_array_equal(ev["direction"].values, s["direction"].values)
        # The frame = the single landscape's own plane and frozen batch, on the common grid.
        ref = grid_loss(
            spec, plane_from_landscape(s), ev["alpha"].values, ev["beta"].values,
            batch_from_landscape(s),
        )  # fmt: skip
        assert _rel(ev["loss"].values[k], ref) < 1e-12
        assert abs(ev["loss_center"].values[k] - s.attrs["loss_center"]) <= 1e-12 * s.attrs["loss_center"]  # fmt: skip
        for name in ("path_alpha", "path_beta", "path_offplane", "path_loss", "path_loss_on_plane"):
            np.testing.assert_allclose(ev[name].values[k], s[name].values, rtol=1e-12, atol=1e-14)
        n = int(ev["n_samples"].values[k])
        assert n == s.sizes["sample"]
        np.testing.assert_array_equal(ev["reference_target"].values[k, :n], s["reference_target"].values)  # fmt: skip
        assert np.all(np.isnan(ev["reference_target"].values[k, n:]))
    # The common grid covers every frame's single-landscape grid: the largest half-extents.
    assert ev.attrs["half_extent_alpha"] == max(s.attrs["half_extent_alpha"] for s in singles.values())  # fmt: skip
    assert ev.attrs["half_extent_beta"] == max(s.attrs["half_extent_beta"] for s in singles.values())  # fmt: skip


def test_frame_equals_single_landscape_on_its_own_grid(run):
    """With the single landscape's half-extents, frame k is that landscape node for node."""
    for ep in (2, 4, 6, 8):
        s = landscape_data_from_run_file(run, "pca", episode=ep, resolution=RES).to_xarray()
        ev = evolution_from_run_file(
            run, "pca", resolution=RES,
            half_extent=(s.attrs["half_extent_alpha"], s.attrs["half_extent_beta"]),
        )  # fmt: skip
        k = [int(e) for e in ev["snapshot_episode"].values].index(ep)
        np.testing.assert_array_equal(ev["alpha"].values, s["alpha"].values)
        np.testing.assert_array_equal(ev["beta"].values, s["beta"].values)
        assert _rel(ev["loss"].values[k], s["loss"].values) < 1e-12


def test_contract_and_round_trip(evo, tmp_path):
    S = evo.sizes["snapshot"]
    assert S == 4 and evo.sizes["alpha"] == evo.sizes["beta"] == RES
    assert evo["loss"].dims == ("snapshot", "alpha", "beta")
    assert evo["center"].dims == ("snapshot", "critic_param")
    assert evo["direction"].dims == ("axis", "critic_param")
    for name in ("path_alpha", "path_beta", "path_offplane", "path_loss", "path_loss_on_plane"):
        assert evo[name].dims == ("snapshot", "episode")
    assert evo["snapshot_episode"].dims == ("snapshot",)
    assert evo["reference_input"].dims == ("snapshot", "sample", "critic_input")
    for name in evo.variables:
        if name not in ("axis", "critic_param_name", "critic_input"):
            assert "units" in evo[name].attrs and "long_name" in evo[name].attrs, name
    for key in ("projection", "explained_variance_ratio", "system", "seed", "td_form", "critic_spec"):  # fmt: skip
        assert key in evo.attrs
    # Path coordinates are relative to each frame's centre: the frame's own episode sits at 0.
    for k, ep in enumerate(evo["snapshot_episode"].values):
        assert evo["path_alpha"].sel(episode=ep).values[k] == 0.0
        assert evo["path_beta"].sel(episode=ep).values[k] == 0.0
    # ... and on a trajectory-fixed plane they are shifts of each other.
    pa = evo["path_alpha"].values
    np.testing.assert_allclose(pa[0] - pa[0, 1], pa[1] - pa[1, 1], atol=1e-12)
    path = write_evolution(evo, tmp_path / "evo.nc")
    back = open_file(path, "evolution")
    assert back.attrs[KIND_ATTR] == "evolution" and back.attrs["Conventions"] == "CF-1.8"
    np.testing.assert_array_equal(back["loss"].values, evo["loss"].values)
    np.testing.assert_array_equal(back["snapshot_episode"].values, [2, 4, 6, 8])
    # A frame is a landscape: the indices of it equal those stored per snapshot.
    fr = frame_landscape(back, 6)
    assert fr["loss"].dims == ("alpha", "beta") and fr.attrs["reference_episode"] == 6
    ind = compute_indices(fr)
    k = 2
    for name in ("sharpness", "basin_area", "log_kappa", "plane_log_kappa"):
        assert ind[name] == pytest.approx(float(back[name].values[k]), rel=1e-12)
    np.testing.assert_allclose(ind["plane_hessian_eigenvalues"], back["plane_hessian_eigenvalues"].values[k], rtol=1e-12)  # fmt: skip
    with pytest.raises(CriticLandscapeError, match="not a snapshot"):
        frame_landscape(back, 5)


def test_every_selects_a_stride_of_recorded_episodes(run):
    assert select_snapshot_episodes([2, 4, 6, 8], 1) == [2, 4, 6, 8]
    assert select_snapshot_episodes([2, 4, 6, 8], 2) == [2, 6, 8]
    assert select_snapshot_episodes([2, 4, 6, 8], 3) == [2, 8]
    assert select_snapshot_episodes([2, 4, 6, 8], 100) == [2, 8]
    assert select_snapshot_episodes(list(range(10, 101, 10)), 3) == [10, 40, 70, 100]
    ev = evolution_from_run_file(run, "pca", every=2, resolution=5, indices=False)
    assert [int(e) for e in ev["snapshot_episode"].values] == [2, 6, 8]
    assert ev.attrs["snapshot_every"] == 2 and "sharpness" not in ev
    full = evolution_from_run_file(run, "pca", every=1, resolution=5, indices=False)
    # Frames do not depend on which others are chosen when the grid is the same.
    fixed = (full.attrs["half_extent_alpha"], full.attrs["half_extent_beta"])
    ev2 = evolution_from_run_file(run, "pca", every=2, resolution=5, indices=False, half_extent=fixed)  # fmt: skip
    np.testing.assert_array_equal(ev2["loss"].values, full["loss"].values[[0, 2, 3]])


def test_gif_has_one_frame_per_snapshot(evo, tmp_path):
    gif = animate(evo, tmp_path / "anim" / "evo.gif", fps=4, hold_last=2, dpi=50, figsize=(6, 4))
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.n_frames == evo.sizes["snapshot"]
        assert im.size == (300, 200)
        durations = [f.info["duration"] for f in ImageSequence.Iterator(im)]
        frames = [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(im)]
    assert durations == [250, 250, 250, 500]
    # The current-episode star keeps its colour through the GIF palette (tab:red).
    red = np.array([214, 39, 40])
    assert np.any(np.all(np.abs(frames[-1].astype(int) - red) <= 12, axis=-1))
    assert all(not np.array_equal(frames[0], f) for f in frames[1:])
    # A single frame (same renderer) as a PNG, the same pixel size per dpi.
    fig = plot_evolution_frame(evo, 4, dpi=50, figsize=(6, 4))
    png = tmp_path / "frame.png"
    fig.savefig(png)
    with Image.open(png) as im:
        assert im.size == (300, 200)


def test_color_scale_is_common_and_log_across_decades(evo):
    r = FrameRenderer(evo)
    assert r.levels[0] == evo["loss"].min() and r.levels[-1] == evo["loss"].max()
    spread = evo.copy()
    spread["loss"] = evo["loss"] * 10.0 ** (2 * evo["snapshot"])
    r = FrameRenderer(spread)
    assert r.scale == "log"
    assert np.allclose(np.diff(np.log(r.levels)), np.log(r.levels[1] / r.levels[0]))
    assert FrameRenderer(spread, scale="linear").scale == "linear"


def test_evolution_files_writes_both(run, tmp_path):
    out, gif = tmp_path / "e.nc", tmp_path / "e.gif"
    summary = evolution_files(run, out, gif, projection="random", every=3, resolution=5)
    assert summary["snapshots"] == [2, 8] and out.exists() and gif.exists()
    with Image.open(gif) as im:
        assert im.n_frames == 2


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"every": 0}, "stride 'every' must be >= 1"),
        ({"every": -2}, "stride 'every' must be >= 1"),
        ({"every": 1.5}, "stride 'every' must be an integer"),
        ({"projection": "filter"}, "depend on the centre"),
        ({"projection": "hessian"}, "depend on the centre"),
        ({"projection": "tsne"}, "unknown projection"),
        ({"resolution": 4}, "resolution"),
        ({"half_extent": (1.0, -1.0)}, "half_extent"),
    ],
)
def test_bad_arguments_refused_without_output(run, tmp_path, kwargs, match):
    out, gif = tmp_path / "e.nc", tmp_path / "e.gif"
    with pytest.raises(CriticLandscapeError, match=match):
        evolution_files(run, out, gif, **kwargs)
    assert not out.exists() and not gif.exists() and list(tmp_path.iterdir()) == []


def test_fewer_than_two_recorded_episodes_refused(tmp_path):
    one = write_run_dataset(tmp_path / "one.nc", model="cartpole", episodes=6, steps=20, mid=6)
    assert json.loads(xr.open_dataset(one).attrs["recorded_episodes"]) == [6]
    out = tmp_path / "e.nc"
    with pytest.raises(CriticLandscapeError, match=r"at least 2 recorded episodes.*\(\[6\]\)"):
        evolution_files(one, out)
    assert not out.exists()


def test_bad_gif_path_refused_before_any_output(run, tmp_path):
    out = tmp_path / "e.nc"
    with pytest.raises(CriticLandscapeError, match=r"\.gif"):
        evolution_files(run, out, tmp_path / "e.mp4", resolution=5)
    assert not out.exists()


def test_diverged_snapshot_skipped(tmp_path):
    ds = run_dataset("cartpole", episodes=9, steps=30, extra_recorded=(3, 6))
    w = ds["critic_weights"].values.copy()
    w[-1] = np.nan  # the final episode diverged
    ds["critic_weights"] = (("episode", "critic_param"), w)
    path = write_netcdf(ds, tmp_path / "div.nc", kind="run", title="diverged")
    ev = evolution_from_run_file(path, "pca", resolution=5)
    assert [int(e) for e in ev["snapshot_episode"].values] == [3, 4, 6]
    assert json.loads(ev.attrs["skipped_episodes"]) == [9]
    assert np.isnan(ev["path_alpha"].sel(episode=9).values).all()


@pytest.mark.parametrize("td_form", ["semi_gradient", "residual"])
def test_other_form_frames_equal_single_landscapes(run, td_form):
    ev = evolution_from_run_file(run, "random", td_form=td_form, resolution=5, seed=1)
    assert ev.attrs["td_form"] == ev.attrs["td_form_requested"] == td_form
    with xr.open_dataset(run) as ds:
        run_config = json.loads(ds.attrs["config"])
    assert ev.attrs["critic_update"] == run_config["critic_update"]
    frame = frame_landscape(ev, int(ev["snapshot_episode"].values[0]))
    assert batch_from_landscape(frame).td_form == td_form
    spec = MLPSpec(**json.loads(ev.attrs["critic_spec"]))
    for k, ep in enumerate(ev["snapshot_episode"].values):
        s = landscape_data_from_run_file(run, "random", episode=int(ep), resolution=5, seed=1, td_form=td_form).to_xarray()  # fmt: skip
        ref = grid_loss(spec, plane_from_landscape(s), ev["alpha"].values, ev["beta"].values, batch_from_landscape(s))  # fmt: skip
        assert _rel(ev["loss"].values[k], ref) < 1e-12


def test_auto_follows_the_runs_critic_update(tmp_path):
    ds = run_dataset("cartpole", episodes=6, steps=20, critic_update="td0")
    path = write_netcdf(ds, tmp_path / "td0.nc", kind="run", title="t")
    ev = evolution_from_run_file(path, "pca", resolution=3, indices=False)
    assert ev.attrs["td_form"] == "semi_gradient" and ev.attrs["td_form_requested"] == "auto"
    assert ev.attrs["critic_update"] == "td0"
    assert (
        ev["reference_target"]
        .attrs["formula"]
        .startswith("reference_target_t = reference_reward_t")
    )


def test_records_of_a_replay_give_the_same_evolution_and_landscapes(run, evo, tmp_path):
    """A run trained without the extra episodes plus the record file of their replay
    (training.record_episodes, as the workflow's record rule makes it) gives the evolution and
    snapshot landscapes of the run that recorded them while training."""
    from critic_landscape.adhdp.training import record_episodes, write_records

    settings = resolve_settings("cartpole", overrides={"episodes": 8, "max_steps": 200})
    plain = train(settings, seed=0)
    plain_path = write_run(plain, tmp_path / "plain.nc")
    records = write_records(record_episodes(settings, 0, [2, 6], plain), tmp_path / "rec.nc")
    replayed = evolution_from_run_file(
        plain_path, "pca", resolution=RES, records=[records], outcome="failed"
    )
    assert replayed.attrs["outcome"] == "failed"
    assert list(replayed["snapshot_episode"].values) == list(evo["snapshot_episode"].values)
    assert replayed["loss"].values.tobytes() == evo["loss"].values.tobytes()
    single = landscape_data_from_run_file(
        plain_path, "pca", episode=2, resolution=RES, records=[records]
    ).to_xarray()
    reference = landscape_data_from_run_file(run, "pca", episode=2, resolution=RES).to_xarray()
    assert single["loss"].values.tobytes() == reference["loss"].values.tobytes()
    with pytest.raises(CriticLandscapeError, match="not recorded"):
        landscape_data_from_run_file(plain_path, "pca", episode=2, resolution=RES).to_xarray()
