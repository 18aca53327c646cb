"""Figures from synthetic run, PD and landscape files in the contract format."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.datasets import make_landscape, make_pd, write
from helpers.figures import LONG_NAME, assert_pdf, drawn_texts_outside, png_size, texts
from helpers.runs import run_dataset

from critic_landscape import CriticLandscapeError
from critic_landscape.figures.episode import (
    episode_states,
    pd_figures,
    plot_final_actions,
    plot_final_states,
    plot_pd_actions,
    plot_pd_states,
)
from critic_landscape.figures.labels import axis_labels, dot_interval, power_of_ten
from critic_landscape.figures.style import (
    balanced_wrap,
    new_figure,
    save_figure,
    save_to,
    wrap_text,
)
from critic_landscape.figures.surfaces import (
    landscape_figures,
    plot_landscape_contour,
    plot_landscape_surface,
)
from critic_landscape.figures.training_run import (
    RUN_FIGURES,
    envelope,
    plot_critic_loss,
    plot_dJ_du,
    plot_episode_lengths,
    run_figures,
)


def test_envelope_keeps_every_extreme_and_bounds_length():
    rng = np.random.default_rng(0)
    y = rng.normal(size=100_000)
    y[54_321] = 50.0
    y[7] = -40.0
    x = np.arange(len(y), dtype=float)
    xs, ys = envelope(x, y, max_points=1000)
    assert len(xs) <= 1000
    assert ys.max() == 50.0 and ys.min() == -40.0
    assert np.all(np.diff(xs) > 0)  # still in time order
    short_x, short_y = envelope(x[:10], y[:10], max_points=1000)
    np.testing.assert_array_equal(short_y, y[:10])


def test_envelope_ignores_nan():
    y = np.full(10_000, np.nan)
    y[5000] = 1.0
    _, ys = envelope(np.arange(10_000.0), y, max_points=100)
    assert np.nanmax(ys) == 1.0


@pytest.mark.parametrize(("n", "every"), [(10, 1), (100, 5), (300, 20), (30, 2), (1000, 50)])
def test_dot_interval_is_round_and_gives_about_20_dots(n, every):
    assert dot_interval(n) == every


def test_episode_trajectory_cartpole_has_final_state_and_bang_bang_force():
    run = run_dataset("cartpole", episodes=12, style="training")
    traj = episode_states(run)
    final = run.attrs["final_episode"]
    sel = run["record_episode"].values == final
    n = int(sel.sum())
    assert traj.sizes["time"] == n + 1
    np.testing.assert_allclose(traj["state"].values[-1], run["record_next_state"].values[sel][-1])
    np.testing.assert_allclose(traj["time"].values[1], 0.02)
    force = traj["action"].values[:-1, 0]
    assert set(np.unique(force)) <= {-10.0, 10.0}
    u = run["record_action"].values[sel][:, 0]
    np.testing.assert_array_equal(force > 0, u >= 0)
    assert np.isnan(traj["action"].values[-1, 0])


def test_episode_trajectory_mid_and_missing_episode():
    run = run_dataset("spacecraft", episodes=10, style="training")
    assert episode_states(run, "mid").attrs["episode"] == run.attrs["mid_episode"]
    with pytest.raises(CriticLandscapeError, match="episode 3 is not recorded"):
        episode_states(run, 3)


def test_run_figures_write_png_and_pdf_of_known_size(tmp_path):
    for model in ("cartpole", "spacecraft"):
        path = tmp_path / f"{model}.nc"
        write(run_dataset(model, episodes=12, seed=4, style="training"), path, "run")
        outputs = {
            name: [tmp_path / f"{model}_{name}.png", tmp_path / f"{model}_{name}.pdf"]
            for name in RUN_FIGURES
        }
        written = run_figures(path, outputs, dpi=100)
        assert set(written) == set(RUN_FIGURES)
        for name, (png, pdf) in outputs.items():
            expected = (640, 720) if name == "final_states" else (640, 480)
            assert png_size(png) == expected, name
            assert_pdf(pdf)


def test_run_figures_reject_unknown_names(tmp_path):
    path = tmp_path / "run.nc"
    write(run_dataset("cartpole", episodes=12, style="training"), path, "run")
    with pytest.raises(CriticLandscapeError, match="unknown run figure"):
        run_figures(path, {"nonsense": [tmp_path / "x.png"]})


def test_cartpole_state_panels_have_units_and_title():
    run = run_dataset("cartpole", episodes=12, seed=7, style="training")
    fig = plot_final_states(run)
    labels = texts(fig)
    for unit in ("[rad]", "[rad/s]", "[m]", "[m/s]"):
        assert any(unit in t for t in labels), unit
    assert any("time [s]" == t for t in labels)
    assert any("seed 7" in t and "episode 12 (all 300 steps, no failure)" in t for t in labels)
    assert len(fig.axes) == 4


def test_final_states_title_tells_how_the_episode_ended():
    run = run_dataset("spacecraft", episodes=6, style="training")
    final = np.flatnonzero(run["record_episode"].values == 6)
    run["record_failed"].values[final[-1]] = 1
    assert "(failed after 300 steps)" in plot_final_states(run).texts[0].get_text()
    run["record_failed"].values[:] = 0
    run.attrs["diverged"] = 1
    assert "(training diverged after 300 steps)" in plot_final_states(run).texts[0].get_text()
    run = run_dataset("spacecraft", episodes=6, style="training")
    run = run.isel(
        record=np.flatnonzero((run["record_episode"].values != 6) | (run["record_t"].values < 50))
    )
    run.attrs["diverged"] = 0
    assert "(50 steps, no failure)" in plot_final_states(run).texts[0].get_text()


def test_spacecraft_actions_are_torques_per_axis():
    run = run_dataset("spacecraft", episodes=6, style="training")
    fig = plot_final_actions(run)
    ax = fig.axes[0]
    assert ax.get_ylabel() == "control torque [N m]"
    assert len(ax.get_lines()) == 3


def test_critic_loss_scale_auto_and_episode_axis():
    run = run_dataset("cartpole", episodes=12, style="training")
    run["critic_loss"].values[:] = np.logspace(-8, 2, run.sizes["step"])
    fig = plot_critic_loss(run, scale="auto")
    assert fig.axes[0].get_yscale() == "log"
    assert plot_critic_loss(run).axes[0].get_yscale() == "linear"
    with pytest.raises(CriticLandscapeError):
        plot_critic_loss(run, scale="cubic")


def test_episode_lengths_marks_failures():
    run = run_dataset("cartpole", episodes=12, style="training")
    fig = plot_episode_lengths(run)
    labels = texts(fig)
    assert "ended by failure" in labels and "max_steps = 300" in labels


def test_pd_figures(tmp_path):
    path = tmp_path / "pd.nc"
    write(make_pd(), path, "pd")
    out = pd_figures(path, [tmp_path / "s.png", tmp_path / "s.pdf"], [tmp_path / "a.png"], dpi=100)
    assert png_size(out["states"][0]) == (640, 720)
    assert png_size(out["actions"][0]) == (640, 480)
    assert_pdf(out["states"][1])
    fig = plot_pd_states(make_pd())
    assert "Kp = 1 I" in fig.texts[0].get_text()


def test_axis_labels_show_explained_variance_for_pca_only():
    assert axis_labels(make_landscape("pca")) == ("α: PC1 (69.9 %)", "β: PC2 (25.7 %)")
    a, b = axis_labels(make_landscape("random"))
    assert "random" in a and "%" not in a and "direction 2" in b
    assert axis_labels(make_landscape("random"), short=True) == (
        "α: random dir. 1",
        "β: random dir. 2",
    )


def test_tiny_losses_get_a_power_of_ten_in_the_label():
    ds = make_landscape("random")
    ds["loss"] = ds["loss"] * 1e-5
    fig = plot_landscape_surface(ds)
    assert fig.axes[1].get_ylabel() == r"critic match loss $L$ [$\times 10^{-5}$]"
    assert power_of_ten(np.array([3.0, 2000.0])) == 0
    assert power_of_ten(np.array([1.5e11])) == 11


def test_axis_labels_survive_netcdf_round_trip(tmp_path):
    from critic_landscape.files.io import open_checked

    for projection in ("pca", "random"):
        path = tmp_path / f"{projection}.nc"
        write(make_landscape(projection), path, "landscape")
        ds = open_checked(path, kind="landscape")
        expected = axis_labels(make_landscape(projection))
        assert axis_labels(ds) == expected


def test_contour_has_path_markers_legend_colorbar_and_title():
    ds = make_landscape("pca", episodes=40, reference_episode=20, system="spacecraft", seed=3)
    fig = plot_landscape_contour(ds, episode="mid", dot_every=10)
    ax = fig.axes[0]
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "start (episode 1)" in legend
    assert "end (episode 40)" in legend
    assert "centre (episode 20)" in legend
    assert "path (dot every 10 episodes)" in legend
    assert len(fig.axes) == 2  # the contour and its colour bar
    assert fig.axes[1].get_ylabel() == "critic match loss $L$"
    title = ax.get_title()
    assert (
        "spacecraft" in title
        and "seed 3" in title
        and "PCA" in title
        and "mid-training (episode 20)" in title
    )
    # dots at episodes 1, 11, 21, 31
    dots = [c for c in ax.collections if len(c.get_offsets()) == 4]
    assert dots, "expected one scatter with 4 path dots"


def test_contour_of_final_policy_has_no_separate_centre_marker():
    fig = plot_landscape_contour(make_landscape("random", episodes=12), episode="final")
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert not any(t.startswith("centre") for t in legend)
    assert "final policy (episode 12)" in fig.axes[0].get_title()


def test_surface_has_3d_axes_labels_and_colorbar():
    fig = plot_landscape_surface(make_landscape("pca"), episode="final")
    ax = fig.axes[0]
    assert ax.name == "3d"
    assert ax.get_xlabel() == "α: PC1 (69.9 %)"
    assert ax.get_zlabel() == "$L$"
    assert fig.axes[1].get_ylabel() == "critic match loss $L$"
    assert "cart-pole, seed 0: PCA plane, final policy" in fig.texts[0].get_text()
    assert len(fig.axes) == 2


def test_log_scale_landscape():
    ds = make_landscape("pca")
    fig = plot_landscape_contour(ds, scale="log")
    assert fig.axes[1].get_ylabel().startswith(r"$\log_{10}$")
    with pytest.raises(CriticLandscapeError):
        plot_landscape_surface(ds, scale="sqrt")


def test_landscape_figures_files(tmp_path):
    path = tmp_path / "l.nc"
    write(make_landscape("random", resolution=11), path, "landscape")
    out = landscape_figures(
        path,
        surface=[tmp_path / "s.png", tmp_path / "s.pdf"],
        contour=[tmp_path / "c.png", tmp_path / "c.pdf"],
        episode="final",
        dpi=100,
    )
    assert png_size(out["surface"][0]) == (640, 480)
    assert png_size(out["contour"][0]) == (640, 480)
    assert_pdf(out["contour"][1])


def test_landscape_figures_refuse_a_run_file(tmp_path):
    path = tmp_path / "run.nc"
    write(run_dataset("cartpole", episodes=12, style="training"), path, "run")
    with pytest.raises(CriticLandscapeError, match="not a critic-landscape landscape file"):
        landscape_figures(path, [tmp_path / "s.png"], [tmp_path / "c.png"])


def test_save_figure_writes_each_format(tmp_path):
    fig = new_figure()
    fig.subplots().plot([0, 1], [0, 1])
    paths = save_figure(fig, tmp_path / "sub" / "line.png")
    assert [p.name for p in paths] == ["line.png", "line.pdf"]
    assert png_size(paths[0]) == (960, 720)
    with pytest.raises(CriticLandscapeError, match="no suffix"):
        save_to(fig, [tmp_path / "nosuffix"])


# --- every text inside the canvas ----------------------------------------------------------------


def _run(model, success, name=LONG_NAME):
    run = run_dataset(model, episodes=12, success=success, style="training")
    run.attrs["system"] = name if model == "spacecraft" else name.replace("spacecraft", "cartpole")
    return run


def _evolution_figure():
    import tempfile
    from pathlib import Path

    from helpers.runs import write_run_dataset

    from critic_landscape.figures.evolution import plot_evolution_frame
    from critic_landscape.landscape.evolution import evolution_from_run_file

    with tempfile.TemporaryDirectory() as tmp:
        path = write_run_dataset(
            Path(tmp) / "sc.nc", model="spacecraft", episodes=12, steps=30, extra_recorded=(3, 9)
        )
        evo = evolution_from_run_file(path, "pca", resolution=11)
    evo.attrs["system"] = LONG_NAME
    return plot_evolution_frame(evo, int(evo["snapshot_episode"].values[-1]))


def _index_vs_cost_figure():
    from helpers.records import synthetic_table

    from critic_landscape.analysis.bootstrap import as_table, correlations
    from critic_landscape.figures.stats import index_vs_cost_figure

    table = as_table(
        [
            {**row, "system": row["system"].replace("spacecraft", LONG_NAME)}
            for row in synthetic_table()
        ]
    )
    return index_vs_cost_figure(table, correlations(table, n_permutations=99), dpi=60)


def _separation_figure(system):
    from helpers.records import separation_table

    from critic_landscape.diagnosis.figures import separation_figure
    from critic_landscape.diagnosis.separation import separation

    table = [{**row, "system": row["system"] + LONG_NAME} for row in separation_table()]
    sep = separation(table, n_resamples=199, n_permutations=199)
    return separation_figure(sep, system + LONG_NAME, dpi=60)


RUN_PLOTS = {
    "final_states": plot_final_states,
    "final_actions": plot_final_actions,
    "episode_lengths": plot_episode_lengths,
    "critic_loss": plot_critic_loss,
    "dJ_du": plot_dJ_du,
}
LANDSCAPE_PLOTS = {"surface": plot_landscape_surface, "contour": plot_landscape_contour}
FIGURE_MAKERS = {
    **{
        f"{kind}_{model}_{'converged' if ok else 'failed'}": (
            lambda plot=plot, model=model, ok=ok: plot(_run(model, ok))
        )
        for kind, plot in RUN_PLOTS.items()
        for model in ("cartpole", "spacecraft")
        for ok in (True, False)
    },
    "pd_states": lambda: plot_pd_states(make_pd()),
    "pd_actions": lambda: plot_pd_actions(make_pd()),
    **{
        f"landscape_{kind}_{projection}_{episode}": (
            lambda plot=plot, projection=projection, episode=episode: plot(
                make_landscape(projection, system=LONG_NAME), episode=episode
            )
        )
        for kind, plot in LANDSCAPE_PLOTS.items()
        for projection in ("pca", "random")
        for episode in ("final", "mid")
    },
    "evolution_frame": _evolution_figure,
    "index_vs_cost": _index_vs_cost_figure,
    "auroc_tested": lambda: _separation_figure("cartpole"),
    "auroc_untested": lambda: _separation_figure("spacecraft"),
}


@pytest.mark.parametrize("name", sorted(FIGURE_MAKERS))
def test_every_text_lies_inside_the_canvas(name, tmp_path):
    fig = FIGURE_MAKERS[name]()
    outside = drawn_texts_outside(fig)
    # keep the PNG for a look when it fails
    fig.savefig(tmp_path / f"{name}.png")
    assert not outside, f"{name}: texts leave the canvas ({tmp_path / name}.png):\n" + "\n".join(
        outside
    )


def test_wrap_text_keeps_math_and_long_words_whole():
    text = r"critic loss $E_c = \frac{1}{2} e_c^2$ of a_very_long_system_name"
    wrapped = wrap_text(text, 12)
    assert r"$E_c = \frac{1}{2} e_c^2$" in wrapped.split("\n")
    assert "a_very_long_system_name" in wrapped.split("\n")
    assert wrapped.replace("\n", " ") == text
    balanced = balanced_wrap("aaa bbb ccc ddd eee fff", 2)
    assert balanced.split("\n") == ["aaa bbb ccc", "ddd eee fff"]


def test_titles_name_the_seed_and_the_outcome():
    import xarray as xr

    from critic_landscape.figures.labels import seed_label
    from critic_landscape.figures.surfaces import landscape_title

    ds = xr.Dataset(
        attrs={"system": "cartpole", "seed": 3, "projection": "pca", "reference_episode": 100}
    )
    assert seed_label(ds) == "seed 3"
    assert "seed 3: PCA plane, final policy (episode 100)" in landscape_title(ds, "final")
    ds.attrs["outcome"] = "converged"
    assert seed_label(ds) == "seed 3 (converged)"
    assert "seed 3 (converged): PCA plane" in landscape_title(ds, "final")


def _envelope_by_loop(x, y, max_points):
    """The envelope's definition, bin by bin: each bin's first minimum and first maximum in
    time order, NaN ignored, one NaN point for a bin without a finite value."""
    edges = np.linspace(0, len(y), max_points // 2 + 1).astype(int)
    xs, ys = [], []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        seg = y[a:b]
        if not np.isfinite(seg).any():
            xs.append(x[a])
            ys.append(np.nan)
            continue
        i, j = int(np.nanargmin(seg)), int(np.nanargmax(seg))
        for k in sorted({i, j}):
            xs.append(x[a + k])
            ys.append(seg[k])
    return np.asarray(xs), np.asarray(ys)


@pytest.mark.parametrize("case", ["normal", "nan", "inf", "ties"])
@pytest.mark.parametrize("n", [4001, 48066, 123457])
def test_vectorized_envelope_equals_its_definition(case, n):
    rng = np.random.default_rng(n)
    x, y = np.arange(n) * 0.5, rng.standard_normal(n)
    if case == "nan":
        y[rng.random(n) < 0.3] = np.nan
        y[1000:3000] = np.nan  # whole bins without a finite value
    elif case == "inf":
        y[5:50], y[60:70] = np.inf, -np.inf
    elif case == "ties":
        y = np.round(y)
    got = envelope(x, y, max_points=4000)
    want = _envelope_by_loop(x, y, 4000)
    assert np.array_equal(got[0], want[0])
    assert np.array_equal(got[1], want[1], equal_nan=True)


def test_saved_figures_are_the_same_bytes_every_time(tmp_path):
    """No time stamp in a PDF or SVG: a rerun (or a SLURM run) writes byte-identical figures."""
    import time

    import matplotlib.pyplot as plt

    from critic_landscape.figures.style import save_to

    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    first = save_to(fig, [tmp_path / "a.pdf", tmp_path / "a.svg", tmp_path / "a.png"])
    time.sleep(1.1)  # a stamp with one-second resolution would now differ
    again = save_to(fig, [tmp_path / "b.pdf", tmp_path / "b.svg", tmp_path / "b.png"])
    plt.close(fig)
    for a, b in zip(first, again, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.suffix
