"""Figures of the follow-up framework (actor landscape, trajectory, state-TD map) and the
actor-landscape index table, from synthetic datasets in the three file kinds' layouts."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from helpers.datasets import write
from helpers.figures import LONG_NAME, assert_pdf, drawn_texts_outside, texts
from helpers.framework_datasets import make_actor_landscape, make_state_td, make_trajectory
from helpers.runs import run_dataset
from matplotlib.collections import QuadMesh
from matplotlib.image import imread

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.framework_table import (
    ACTOR_TABLE_COLUMNS,
    actor_indices_frame,
    write_actor_indices_table,
)
from critic_landscape.files.contracts import (
    ACTOR_LANDSCAPE_REQUIRED,
    STATE_TD_REQUIRED,
    TRAJECTORY_REQUIRED,
)
from critic_landscape.files.io import open_checked
from critic_landscape.framework.figures import (
    TRAJECTORY_FIGSIZE,
    actor_landscape_figures,
    plot_actor_contour,
    plot_actor_surface,
    plot_trajectory,
    trajectory_figure,
)
from critic_landscape.framework.state_td_figures import (
    STATE_TD_PANELS,
    plot_state_td,
    state_name,
    state_td_figure,
)
from critic_landscape.framework.summary_figures import (
    SUMMARY_FIGURES,
    actor_landscape_summary,
    framework_summary_figures,
    state_td_summary,
    trajectory_summary,
)
from critic_landscape.indices.compute import compute_indices

SYSTEMS = ("cartpole", "spacecraft")
KEYS = [(s, o) for s in SYSTEMS for o in ("converged", "failed")]


def png_size(path) -> tuple[int, int]:
    img = imread(path)
    return img.shape[1], img.shape[0]


def representatives(make, **kw):
    return {key: make(key[0], seed=i, **kw) for i, key in enumerate(KEYS)}


# --- files written -------------------------------------------------------------------------------


@pytest.mark.parametrize("system", SYSTEMS)
def test_per_run_figures_write_png_and_pdf(tmp_path, system):
    land = make_actor_landscape(system)
    out = actor_landscape_figures(
        land, [tmp_path / "s.png", tmp_path / "s.pdf"], [tmp_path / "c.png", tmp_path / "c.pdf"],
        dpi=80, outcome="converged",
    )  # fmt: skip
    assert png_size(out["surface"][0]) == (512, 384) and png_size(out["contour"][0]) == (512, 384)
    assert_pdf(out["surface"][1])
    assert_pdf(out["contour"][1])
    paths = trajectory_figure(
        make_trajectory(system), [tmp_path / "t.png", tmp_path / "t.pdf"], land, dpi=60
    )
    assert png_size(paths[0]) == tuple(round(60 * v) for v in TRAJECTORY_FIGSIZE)
    assert_pdf(paths[1])
    paths = state_td_figure(make_state_td(system), [tmp_path / "m.png", tmp_path / "m.pdf"], dpi=40)
    assert png_size(paths[0])[0] == round(40 * 3.2 * len(STATE_TD_PANELS))
    assert_pdf(paths[1])


def test_per_run_figures_read_their_files_and_refuse_a_foreign_kind(tmp_path):
    for kind, ds in (
        ("actor_landscape", make_actor_landscape()),
        ("trajectory", make_trajectory()),
        ("state_td", make_state_td()),
    ):
        write(ds, tmp_path / f"{kind}.nc", kind)
    actor_landscape_figures(tmp_path / "actor_landscape.nc", tmp_path / "s.png",
                            tmp_path / "c.png", dpi=40)  # fmt: skip
    trajectory_figure(tmp_path / "trajectory.nc", tmp_path / "t.png",
                      tmp_path / "actor_landscape.nc", dpi=40)  # fmt: skip
    state_td_figure(tmp_path / "state_td.nc", tmp_path / "m.png", dpi=40)
    # the state names and units are string variables: they survive the file
    labels = texts(plot_state_td(open_checked(tmp_path / "state_td.nc", kind="state_td")))
    assert "pole angle θ [rad]" in labels and "cart velocity ẋ [m/s]" in labels
    assert all((tmp_path / f"{n}.png").stat().st_size > 1000 for n in "sctm")
    write(run_dataset("cartpole", episodes=12, style="training"), tmp_path / "run.nc", "run")
    with pytest.raises(CriticLandscapeError, match="not a critic-landscape trajectory file"):
        trajectory_figure(tmp_path / "run.nc", tmp_path / "x.png")
    # a dataset carrying another kind's attribute is refused too
    with pytest.raises(CriticLandscapeError, match="it is a trajectory file"):
        plot_state_td(make_trajectory())


def test_summary_figures_write_png_and_pdf(tmp_path):
    outputs = {name: [tmp_path / f"{name}.png", tmp_path / f"{name}.pdf"] for name in SUMMARY_FIGURES}  # fmt: skip
    written = framework_summary_figures(
        outputs,
        landscapes=representatives(make_actor_landscape, resolution=15),
        trajectories=representatives(make_trajectory),
        state_td=representatives(make_state_td),
        dpi=40,
    )
    assert set(written) == set(SUMMARY_FIGURES)
    for png, pdf in written.values():
        assert png.stat().st_size > 1000
        assert_pdf(pdf)
    with pytest.raises(CriticLandscapeError, match="needs its input files"):
        framework_summary_figures({"state_td": tmp_path / "x.png"})
    with pytest.raises(CriticLandscapeError, match="unknown summary figure"):
        framework_summary_figures({"nonsense": tmp_path / "x.png"})


# --- bad input -----------------------------------------------------------------------------------

BAD_INPUT = [
    *[(make_actor_landscape, plot_actor_contour, name) for name in ACTOR_LANDSCAPE_REQUIRED],
    *[(make_trajectory, plot_trajectory, name) for name in TRAJECTORY_REQUIRED],
    *[(make_state_td, plot_state_td, name) for name in STATE_TD_REQUIRED],
]


@pytest.mark.parametrize(
    ("make", "plot", "name"), BAD_INPUT, ids=[f"{p.__name__}-{n}" for _, p, n in BAD_INPUT]
)
def test_a_dataset_missing_a_required_variable_is_refused_by_name(make, plot, name):
    ds = make().drop_vars(name)
    with pytest.raises(CriticLandscapeError, match=rf"lacks required variable\(s\) {name}\b"):
        plot(ds)


def test_summaries_refuse_bad_input_by_name():
    lands = representatives(make_actor_landscape, resolution=11)
    lands[("spacecraft", "failed")] = lands[("spacecraft", "failed")].drop_vars("frozen_critic")
    with pytest.raises(CriticLandscapeError, match="frozen_critic"):
        actor_landscape_summary(lands)
    with pytest.raises(CriticLandscapeError, match="keyed \\(system, outcome\\)"):
        trajectory_summary({"cartpole": make_trajectory()})
    with pytest.raises(CriticLandscapeError, match="state pair 2 is not in the state-TD map of cartpole"):  # fmt: skip
        state_td_summary({("cartpole", "converged"): make_state_td("cartpole")}, pair=2)
    with pytest.raises(CriticLandscapeError, match="no trajectory"):
        trajectory_summary({})


# --- what the figures show -----------------------------------------------------------------------


def meshes(fig) -> list[QuadMesh]:
    """The maps' meshes, in panel order (a colour bar draws a mesh too, but has no title)."""
    return [
        c for ax in fig.axes if ax.get_title() for c in ax.collections if isinstance(c, QuadMesh)
    ]


@pytest.mark.parametrize("system", SYSTEMS)
def test_state_td_map_leaves_empty_bins_blank_and_draws_visited_zeros(system):
    ds = make_state_td(system)
    visits = ds["visits"].values
    assert (visits == 0).any() and (visits > 0).any()
    # a visited bin where the critic did not move: drawn (lowest colour), not blank
    k, i, j = np.argwhere(visits > 0)[0]
    ds["update_share_live"].values[k, i, j] = 0.0
    fig = plot_state_td(ds)
    drawn = meshes(fig)
    n_pairs = ds.sizes["pair"]
    assert len(drawn) == n_pairs * len(STATE_TD_PANELS)
    assert len(fig.axes) == 2 * len(drawn)  # one colour bar per panel
    for index, mesh in enumerate(drawn):
        pair = index // len(STATE_TD_PANELS)
        blank = np.ma.getmaskarray(mesh.get_array()).reshape(visits.shape[2], visits.shape[1])
        np.testing.assert_array_equal(blank, visits[pair].T == 0)
    live_share = drawn[k * len(STATE_TD_PANELS) + 2].get_array().reshape(visits.shape[2], -1)
    assert not np.ma.getmaskarray(live_share)[j, i]


def test_state_td_axes_name_states_with_units_and_colour_bars_name_quantities():
    fig = plot_state_td(make_state_td("cartpole"))
    labels = texts(fig)
    for label in ("pole angle θ [rad]", "pole angular rate θ̇ [rad/s]", "cart position x [m]",
                  "cart velocity ẋ [m/s]", "recorded steps per bin", "mean |e| (-)"):  # fmt: skip
        assert label in labels, label
    assert state_name("omega2") == "rate ω2" and state_name("theta3") == "attitude θ3"
    assert sum("share of" in t and "[%]" in t for t in labels) == 4


def test_state_td_shares_are_drawn_in_percent():
    ds = make_state_td("spacecraft")
    fig = plot_state_td(ds, log=False)
    share = meshes(fig)[2].get_array()
    assert share.sum() == pytest.approx(100.0)


def test_trajectory_axes_time_log_td_and_plane_coordinates():
    land = make_actor_landscape("spacecraft")
    traj = make_trajectory("spacecraft")
    fig = plot_trajectory(traj, land)
    ax3 = fig.axes[0]
    assert ax3.name == "3d"
    assert ax3.get_xlabel() == "training time [s]" and ax3.get_zlabel() == "α: PC1 (62.0 %)"
    assert "log" in ax3.get_ylabel()
    td_ax, alpha_ax, beta_ax = fig.axes[2:5]
    assert td_ax.get_yscale() == "log"
    assert alpha_ax.get_ylabel() == "α: PC1 (62.0 %)" and beta_ax.get_ylabel() == "β: PC2 (21.0 %)"
    assert beta_ax.get_xlabel() == "training time [s]"
    assert td_ax.get_shared_x_axes().joined(td_ax, beta_ax)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    last = int(traj["episode"].values[-1])
    assert "start (episode 1)" in legend and f"end (episode {last})" in legend
    assert any(t.startswith("centre (episode") for t in legend)
    # the 3-D curve: every episode end (dots) and one line per recorded episode
    recorded = np.unique(traj["step_episode"].values)
    assert len(ax3.get_lines()) == len(recorded) + 1
    dots = [c for c in ax3.collections if len(c.get_offsets()) == traj.sizes["episode"]]
    assert dots


def test_actor_landscape_figures_say_actor_loss_and_mark_path_and_centre():
    land = make_actor_landscape("cartpole", episodes=40, seed=2)
    contour = plot_actor_contour(land)
    legend = [t.get_text() for t in contour.axes[0].get_legend().get_texts()]
    assert {"start (episode 1)", "end (episode 40)", "centre (episode 40)"} <= set(legend)
    assert contour.axes[1].get_ylabel() == "actor loss $L_a$"
    assert "actor loss" in contour.axes[0].get_title()
    assert contour.axes[0].get_xlabel() == "α: PC1 (62.0 %)"
    surface = plot_actor_surface(land, scale="log")
    assert surface.axes[0].get_zlabel() == "$L_a$"
    assert surface.axes[1].get_ylabel() == r"$\log_{10}$ actor loss $L_a$"
    legend = [t.get_text() for t in surface.axes[0].get_legend().get_texts()]
    assert "path of episode-end weights" in legend and "end (episode 40)" in legend


def test_summary_panels_are_titled_with_system_and_outcome():
    keys = KEYS[:3]  # spacecraft without a failed run: its cell says so
    lands = {k: make_actor_landscape(k[0], seed=i, resolution=11) for i, k in enumerate(keys)}
    fig = actor_landscape_summary(lands)
    labels = texts(fig)
    assert any(t.startswith("cart-pole, converged (seed 0)") for t in labels)
    assert any(t.startswith("spacecraft attitude, converged (seed 2)") for t in labels)
    notes = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert notes == ["spacecraft attitude: no failed run"]
    fig = trajectory_summary(representatives(make_trajectory), lands)
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titles == ["cart-pole, converged (seed 0)", "cart-pole, failed (seed 1)",
                      "spacecraft attitude, converged (seed 2)", "spacecraft attitude, failed (seed 3)"]  # fmt: skip
    fig = state_td_summary(representatives(make_state_td))
    assert len(meshes(fig)) == 2 * len(KEYS)
    assert sum("frozen centre critic" in t for t in texts(fig)) == len(KEYS)


# --- every text inside the canvas ------------------------------------------------------------------


def _long(ds):
    ds.attrs["system"] = LONG_NAME
    return ds


FRAMEWORK_FIGURES = {
    "actor_surface": lambda: plot_actor_surface(_long(make_actor_landscape("spacecraft"))),
    "actor_contour": lambda: plot_actor_contour(_long(make_actor_landscape("spacecraft"))),
    "trajectory": lambda: plot_trajectory(_long(make_trajectory("spacecraft"))),
    "state_td": lambda: plot_state_td(_long(make_state_td("spacecraft"))),
    "summary_landscapes": lambda: actor_landscape_summary(
        representatives(make_actor_landscape, resolution=11)
    ),
    "summary_trajectories": lambda: trajectory_summary(representatives(make_trajectory)),
    "summary_state_td": lambda: state_td_summary(representatives(make_state_td)),
}


@pytest.mark.parametrize("name", sorted(FRAMEWORK_FIGURES))
def test_every_framework_text_lies_inside_the_canvas(name, tmp_path):
    fig = FRAMEWORK_FIGURES[name]()
    outside = drawn_texts_outside(fig)
    fig.savefig(tmp_path / f"{name}.png")
    assert not outside, f"{name}: texts leave the canvas:\n" + "\n".join(outside)


# --- the index table -------------------------------------------------------------------------------


def index_records():
    records = []
    for i, (system, outcome) in enumerate(KEYS):
        ds = make_actor_landscape(system, seed=i, resolution=21)
        record = compute_indices(ds, plane_hessian=False)
        record.update(system=system, outcome=outcome, seed=i, projection="pca", episode="final")
        records.append(record)
    return records


def test_actor_index_table_csv_and_markdown(tmp_path):
    records = index_records()
    records[1]["log_kappa"] = None  # a strict-JSON file's non-finite value
    out = write_actor_indices_table(records, tmp_path / "t.csv", tmp_path / "t.md")
    df = pd.read_csv(out["csv"])
    assert list(df.columns) == list(ACTOR_TABLE_COLUMNS)
    assert list(zip(df["system"], df["outcome"], strict=True)) == KEYS
    np.testing.assert_allclose(df["sharpness"], [r["sharpness"] for r in records], rtol=1e-9)
    np.testing.assert_allclose(df["basin_area"], [r["basin_area"] for r in records], rtol=1e-9)
    assert np.isnan(df["log_kappa"][1]) and np.isfinite(df["log_kappa"][0])
    md = out["md"].read_text()
    rows = [line for line in md.splitlines() if line.startswith("| cartpole")]
    assert len(rows) == 2 and "| converged | 0 | pca | final |" in rows[0]
    assert rows[1].endswith("| n/a |")
    assert "Basin area (α-β units²)" in md and "log κ" in md


def test_actor_index_table_refuses_a_record_without_its_identity():
    record = compute_indices(make_actor_landscape(resolution=11), plane_hessian=False)
    with pytest.raises(CriticLandscapeError, match="lacks system, outcome, projection, episode"):
        actor_indices_frame([record])
    with pytest.raises(CriticLandscapeError, match="no actor-landscape index JSON files"):
        actor_indices_frame([])


def test_summary_grid_puts_runs_of_one_outcome_on_up_to_three_columns():
    from critic_landscape.framework.summary_figures import summary_grid

    variants = [(f"spacecraft_{k}", "failed", None) for k in range(6)]
    assert summary_grid(variants) == (2, 3)
    assert summary_grid(variants[:4]) == (2, 3)
    assert summary_grid(variants[:1]) == (1, 1)
    both = [("cartpole", "converged", None), ("cartpole", "failed", None), ("sc", "failed", None)]
    assert summary_grid(both) == (2, 2)  # systems x outcomes, a cell without a run says so
