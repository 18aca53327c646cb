"""The Snakemake workflow end to end on the small config: every job, its tables, files, figures.

The run (``tests/data/config.small.yaml``: 2 seeds, 6 cart-pole and 4 spacecraft episodes of at
most 300 steps, every episode recorded for the evolution, 11 x 11 grids; about 2 minutes on 2
cores) is the session's ``small_run`` (tests/conftest.py), made once in a temporary directory
with ``subprocess`` (the way a user does) and shared with tests/test_workflow_reruns.py, so
nothing is written into the repository. The dry runs, bad configs, lint and profiles are in
tests/test_workflow_checks.py.

Marked slow (``pytest -m slow``; .ci/run runs it): the run is most of the suite's CPU. The fast
set checks the plan these jobs follow (tests/test_plan.py), that Snakemake plans it
(tests/test_workflow_checks.py) and each step's package code without Snakemake.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers.workflow import (
    SMALL,
    finished_counts,
    job_counts,
    n_outcomes,
    plan_of,
    plotly_bundles,
    representatives,
    small_config,
)
from matplotlib.image import imread

from critic_landscape.files.contracts import KIND_ATTR
from critic_landscape.files.variables import LANDSCAPE_VARIABLES as DECLARED_LANDSCAPE
from critic_landscape.files.variables import VARIABLES, check_declared

LANDSCAPE_VARIABLES = (
    "alpha",
    "beta",
    "loss",
    "path_alpha",
    "path_beta",
    "path_loss",
    "path_loss_on_plane",
    "path_offplane",
    "direction",
    "center",
    "reference_input",
    "reference_target",
    "reference_prev_input",
    "reference_reward",
    "reference_failed",
)
LANDSCAPE_ATTRS = (
    "gamma",
    "td_form",
    "projection",
    "reference_episode",
    "system",
    "seed",
    "critic_spec",
)

pytestmark = pytest.mark.slow


def png_size(path: Path) -> tuple[int, int]:
    img = imread(path)
    return img.shape[1], img.shape[0]


# --- end to end on the small config --------------------------------------------------------------


def test_small_workflow_runs_every_job(small_run):
    workdir, proc, seconds = small_run.workdir, small_run, small_run.seconds
    config = small_config()
    # the plan before the checkpoint, then every job once the outcomes are known
    plan = plan_of(SMALL)
    assert job_counts(proc.output) == plan.job_counts()
    reps = representatives(workdir)
    assert set(reps) == set(config["systems"])
    assert all(set(seeds) <= {"converged", "failed"} and seeds for seeds in reps.values())
    assert finished_counts(proc.output) == plan.job_counts(reps)
    assert seconds < 600  # about 80 s on 2 idle cores


def test_tables_have_table_1_rows_and_finite_numbers(small_run):
    workdir = small_run.workdir
    config = small_config()
    systems = list(config["systems"])
    tables = workdir / "results" / "tables"
    cross = pd.read_csv(tables / "cross_system.csv").set_index("quantity")
    for row in (
        "control_result",
        "sharpness",
        "basin_area",
        "basin_area_connected",
        "log_kappa",
        "normalized_cost",
        "mean_cost",
        "explained_variance_pc1",
        "explained_variance_pc2",
    ):
        assert row in cross.index, row
    reps = representatives(workdir)
    for system in systems:
        assert int(cross.loc["normalized_cost", f"{system}_n"]) == len(config["seeds"])
        # a column per outcome that has runs, with its seed count; together all the seeds
        n = {o: int(cross.loc["seed", f"{system}_{o}_n"]) for o in reps[system]}
        assert all(n.values()) and sum(n.values()) == len(config["seeds"])
        for outcome, seed in reps[system].items():
            column = f"{system}_{outcome}"
            assert int(cross.loc["seed", column]) == seed
            result = "stable" if outcome == "converged" else "unstable"
            assert cross.loc["control_result", column] == result
            for row in (
                "sharpness",
                "basin_area",
                "normalized_cost",
                "mean_cost",
                "explained_variance_pc1",
            ):
                value = float(cross.loc[row, column])
                mean = float(cross.loc[row, f"{system}_mean"])
                assert np.isfinite(value) and np.isfinite(mean), (system, row)
            assert 0.0 <= float(cross.loc["normalized_cost", column]) <= 1.0
        for outcome in {"converged", "failed"} - set(reps[system]):
            assert f"{system}_{outcome}" not in cross.columns
        ev = float(cross.loc["explained_variance_pc1", f"{system}_mean"]) + float(
            cross.loc["explained_variance_pc2", f"{system}_mean"]
        )
        assert 0.0 < ev <= 100.0 + 1e-9
    md = (tables / "cross_system.md").read_text()
    assert "median" in md and "seeds) |" in md and "mean ± std over all seeds" in md
    assert r"\begin{tabular}" in (tables / "cross_system.tex").read_text()

    runs = pd.read_csv(tables / "runs.csv")
    assert len(runs) == len(systems) * len(config["seeds"])
    assert runs.groupby("system")["representative"].sum().to_dict() == {
        system: len(seeds) for system, seeds in reps.items()
    }
    long = pd.read_csv(tables / "indices_long.csv")
    landscapes = long.groupby(["system", "seed", "projection", "episode"]).size()
    assert len(landscapes) == len(systems) * len(config["seeds"]) * len(
        config["projections"]
    ) * len(config["snapshots"])
    for index in ("sharpness", "basin_area", "basin_area_connected", "log_kappa"):
        assert (long["index"] == index).sum() == len(landscapes), index
    summary = pd.read_csv(tables / "indices_summary.csv")
    assert {"mean", "std", "median", "q1", "q3", "n"} <= set(summary.columns)


def test_representatives_are_the_median_cost_seeds_per_outcome(small_run):
    from critic_landscape.analysis.representatives import (
        choose_representatives,
        representative_seeds,
    )

    workdir = small_run.workdir
    runs = pd.read_csv(workdir / "results" / "tables" / "runs.csv")
    for system, seeds in representatives(workdir).items():
        evals = [
            json.loads(p.read_text())
            for p in sorted((workdir / "results" / "evaluation" / system).glob("seed*.json"))
        ]
        assert seeds == representative_seeds(choose_representatives(evals))
        for outcome, seed in seeds.items():
            failed = next(e for e in evals if e["seed"] == seed)["failed"]
            assert failed == (outcome == "failed")
        flagged = runs[(runs["system"] == system) & runs["representative"]]
        assert dict(zip(flagged["outcome"], flagged["seed"], strict=True)) == seeds


def test_landscape_files_follow_the_contract(small_run):
    from critic_landscape.files.io import open_checked
    from critic_landscape.landscape import resolve_td_form

    workdir = small_run.workdir
    config = small_config()
    files = sorted((workdir / "results" / "landscapes").rglob("*.nc"))
    assert len(files) == plan_of(SMALL).job_counts()["landscape"]
    res = config["landscape"]["resolution"]
    for path in files:
        system, seed, projection, episode = (
            path.relative_to(workdir / "results" / "landscapes").with_suffix("").parts
        )
        ds = open_checked(path, kind="landscape", required=LANDSCAPE_VARIABLES)
        for name, var in DECLARED_LANDSCAPE.items():  # the file kind's declared variables
            if name in ds.variables:
                assert ds[name].dims == var.dims and ds[name].attrs["units"] == var.units
                assert ds[name].attrs["long_name"] == (var.long_name or ds[name].long_name)
        assert ds.sizes["alpha"] == ds.sizes["beta"] == res
        assert np.isfinite(ds["loss"].values).all(), path
        assert ds["loss"].dims == ("alpha", "beta")
        for attr in LANDSCAPE_ATTRS:
            assert attr in ds.attrs, (path, attr)
        assert ds.attrs["projection"] == projection and ds.attrs["system"] == system
        assert f"seed{ds.attrs['seed']}" == seed
        requested = config["landscape"]["td_form"]
        assert ds.attrs["td_form_requested"] == requested
        assert ds.attrs["td_form"] == resolve_td_form(requested, ds.attrs["critic_update"])
        assert float(ds["alpha"].values[res // 2]) == 0.0 == float(ds["beta"].values[res // 2])


def test_every_output_file_carries_its_kinds_declared_variables_in_full(small_run):
    """The builders assemble from the declarations: no NetCDF output's declared variable lacks
    its declared units or long name (the writers would have filled them in), or has others."""
    import netCDF4

    workdir = small_run.workdir
    kinds: dict[str, int] = {}
    for path in sorted((workdir / "results").rglob("*.nc")):
        with netCDF4.Dataset(path) as nc:
            kind = nc.getncattr(KIND_ATTR)
            variables = {
                n: (v.dimensions, {k: v.getncattr(k) for k in v.ncattrs()})
                for n, v in nc.variables.items()
            }
        if kind not in VARIABLES:
            continue
        assert check_declared(kind, variables) == {}, path
        kinds[kind] = kinds.get(kind, 0) + 1
    expected = {"run", "record", "probe", "landscape", "evolution", "actor_landscape"}
    expected |= {"trajectory", "state_td", "td_spectrum", "pd"}
    assert expected <= set(kinds), kinds


def test_figures_are_png_of_the_expected_size_and_pdf(small_run):
    workdir = small_run.workdir
    config = small_config()
    dpi = config["figures"]["dpi"]
    figures = workdir / "results" / "figures"
    pngs = sorted(figures.rglob("*.png"))
    n_proj, n_ep = len(config["projections"]), len(config["snapshots"])
    pairs = [(s, o) for s, seeds in representatives(workdir).items() for o in seeds]
    # per representative: run and landscape figures; PD, index vs cost, one AUROC per system
    n_sys = len(config["systems"])
    # the framework's: actor surface and contour per plane and snapshot, a trajectory per plane,
    # a state-TD map per snapshot, per representative; three summary figures
    n_actor = len(config.get("framework", {}).get("projections", ["pca", "random"]))
    n_framework = len(pairs) * (n_actor * n_ep * 2 + n_actor + n_ep) + 3
    framework = [png for png in pngs if "framework" in png.parts]
    assert len(framework) == n_framework
    # the diagnosis: an AUROC figure and a settings-sweep figure per system
    n_diagnosis = 2 * n_sys
    # the TD spectrum (docs/td_spectrum.md): one per representative and the summary
    td = [png for png in pngs if png.name.startswith("td_spectrum")]
    assert len(td) == len(pairs) + 1
    # the probe's coverage, one per ADHDP system (every system of the small config)
    probes = [png for png in pngs if png.name.startswith("probe_")]
    assert len(probes) == n_sys
    # the truth (docs/truth.md): J against Q per representative, the summary per ADHDP system
    truth = [png for png in pngs if png.name.startswith("truth")]
    assert len(truth) == len(pairs) + n_sys
    n_all = (
        len(pairs) * (5 + n_proj * n_ep * 2)
        + 2
        + 1
        + n_sys
        + n_framework
        + n_diagnosis
        + len(td)
        + len(probes)
        + len(truth)
    )
    assert len(pngs) == n_all
    for png in framework + td + probes + truth:  # sizes follow their panels; drawn, with a PDF
        assert imread(png)[..., :3].std() > 0.05, f"{png} looks blank"
        assert png.with_suffix(".pdf").read_bytes().startswith(b"%PDF"), png
    pngs = [png for png in pngs if png not in framework + td + probes + truth]
    for system in config["systems"]:
        assert (figures / f"auroc_{system}.png").exists()
    for system, outcome in pairs:
        assert (figures / system / outcome / "final_states.png").exists()
        assert (figures / system / outcome / "pca" / "final_contour.png").exists()
    for png in pngs:
        tall = png.name in ("final_states.png", "states.png")
        if (
            png.name == "index_vs_cost.png"
        ):  # critic_landscape.analysis.bootstrap draws it at 11 x 8.5 in
            assert png_size(png) == (round(11 * dpi), round(8.5 * dpi)), png
            continue
        if png.name.startswith(
            "diagnosis_"
        ):  # critic_landscape.diagnosis.figures.diagnosis_figure: 12 x 5 in
            assert png_size(png) == (round(12 * dpi), round(5 * dpi)), png
            assert png.with_suffix(".pdf").read_bytes().startswith(b"%PDF")
            continue
        if png.name.startswith("settings_sweep_"):  # its panels decide its size
            assert imread(png)[..., :3].std() > 0.05, f"{png} looks blank"
            assert png.with_suffix(".pdf").read_bytes().startswith(b"%PDF")
            continue
        if png.name.startswith("auroc_"):  # critic_landscape.diagnosis.separation: 8 x 5 in
            assert png_size(png) == (round(8 * dpi), round(5 * dpi)), png
            assert png.with_suffix(".pdf").read_bytes().startswith(b"%PDF")
            continue
        assert png_size(png) == (round(6.4 * dpi), round((7.2 if tall else 4.8) * dpi)), png
        img = imread(png)
        assert img[..., :3].std() > 0.05, f"{png} looks blank"
        pdf = png.with_suffix(".pdf")
        assert pdf.read_bytes().startswith(b"%PDF"), pdf


def test_auroc_table_lists_every_system_with_a_test_or_a_reason(small_run):
    workdir = small_run.workdir
    config = small_config()
    stats = workdir / "results" / "stats"
    auroc = pd.read_csv(stats / "auroc.csv", keep_default_na=False, na_values=[""])
    n_proj, n_ep = len(config["projections"]), len(config["snapshots"])
    assert sorted(set(auroc["system"])) == sorted(config["systems"])
    assert len(auroc) == len(config["systems"]) * n_proj * n_ep * 4
    tested = auroc["p_value"].notna()
    # every row is a test in the Holm family or says why it is none
    assert (auroc.loc[~tested, "reason"].str.len() > 0).all()
    assert (auroc["family_size"] == tested.sum()).all()
    runs = pd.read_csv(stats / "run_indices.csv")
    evaluations = [
        json.loads(p.read_text()) for p in (workdir / "results" / "evaluation").rglob("*.json")
    ]
    converged = {
        (e["system"], e["seed"]): not e["failed"] and not e["diverged"] for e in evaluations
    }
    assert all(bool(r.converged) == converged[(r.system, r.seed)] for r in runs.itertuples())
    assert "confounded by the system" in (stats / "correlations.md").read_text()
    assert "Holm-adjusted over the family" in (stats / "auroc.md").read_text()


def test_diagnosis_tables_cover_every_index_batch_and_snapshot(small_run):
    workdir = small_run.workdir
    config = small_config()
    stats = workdir / "results" / "stats"
    diag = pd.read_csv(stats / "diagnosis.csv", keep_default_na=False, na_values=[""])
    n_proj, n_ep = len(config["projections"]), len(config["snapshots"])
    # the default batches (own) x the five default indices, every system, plane and snapshot
    assert len(diag) == len(config["systems"]) * n_proj * n_ep * 5
    assert set(diag["batch"]) == {"own"}
    tested = diag["p"].notna()
    assert (diag["family_size"] == tested.sum()).all()
    assert (diag.loc[~tested, "reason"].str.len() > 0).all()
    reg = pd.read_csv(
        stats / "diagnosis_regression.csv", dtype={"reason": str, "covariates_missing": str}
    )
    assert len(reg) == len(diag)
    # each row is fitted or says why not; today's own-batch records carry no batch length nor
    # centre gradient, so a fitted row names them as missing (not silently dropped)
    unfitted = reg["reason"].fillna("") != ""
    named = reg["covariates_missing"].fillna("").str.contains("n_samples")
    assert (unfitted | named).all()
    for system in config["systems"]:
        sens = pd.read_csv(stats / f"settings_sweep_{system}.csv")
        assert set(sens["setting"]) >= {"epsilon", "rho", "fit_radius", "margin", "resolution"}


def test_td_spectrum_files_and_warning_table(small_run):
    import pandas as pd

    from critic_landscape.files.ncfile import read_nc

    workdir = small_run.workdir
    config = small_config()
    for system in config["systems"]:
        for seed in config["seeds"]:
            ds = read_nc(
                workdir / f"results/td_spectrum/{system}/seed{seed}.nc", kind="td_spectrum"
            )
            assert ds.sizes["episode"] == ds.attrs["final_episode"]
            # the small config uses the system's probe batch (rule probe) at every episode end
            assert ds.attrs["batch"] == f"probe file {system}.nc"
    warn = pd.read_csv(workdir / "results/stats/td_warning.csv")
    # the configured pair is tested at each early episode for every statistic
    pair = warn[warn["comparison"] == "cartpole vs spacecraft"]
    assert len(pair) == 6 * len(config["td_spectrum"]["early_episodes"])
    assert pair["auroc"].between(0, 1).all()
    table = pd.read_csv(workdir / "results/tables/td_spectrum_episodes.csv")
    assert set(table["episode"].astype(str)) == {"1", "5", "mid", "final"}


def test_evolution_has_a_frame_per_recorded_episode(small_run):
    from PIL import Image

    from critic_landscape.files.io import open_file
    from critic_landscape.files.runs import open_run
    from critic_landscape.landscape.evolution import recorded_episodes

    workdir = small_run.workdir
    config = small_config()
    every = config["evolution"]["every"]
    results = workdir / "results"
    for system, seeds in representatives(workdir).items():
        for outcome, seed in seeds.items():
            run_file = results / "runs" / system / f"seed{seed}.nc"
            # the run itself records the final and mid episodes; rule record the others
            assert len(recorded_episodes(open_run(run_file))) <= 2
            records = results / "records" / system / f"seed{seed}" / "evolution.nc"
            run = open_run(run_file, [records])
            recorded = recorded_episodes(run)
            episodes_run = int(run.attrs["episodes_run"])
            assert set(range(every, episodes_run + 1, every)) <= set(recorded), (system, recorded)
            with open_file(results / "evolution" / system / f"{outcome}.nc", "evolution") as evo:
                n = evo.sizes["snapshot"]
                episodes = [int(e) for e in evo["snapshot_episode"].values]
                res = config["evolution"]["resolution"]
                assert evo["loss"].sizes["alpha"] == evo["loss"].sizes["beta"] == res
                assert evo.attrs["projection"] == config["evolution"]["projection"]
                assert evo.attrs["outcome"] == outcome and int(evo.attrs["seed"]) == seed
            assert n > 1 and episodes == recorded, (system, episodes, recorded)
            gif = results / "figures" / system / outcome / "evolution.gif"
            with Image.open(gif) as image:
                assert image.n_frames == n, system
    # only the representative runs are replayed for the evolution
    replayed = sorted((results / "records").rglob("evolution.nc"))
    assert len(replayed) == n_outcomes(workdir)


def test_curvature_table_has_a_row_per_run_and_plane(small_run):
    workdir = small_run.workdir
    config = small_config()
    planes = config["curvature"]["projections"]
    n_runs = len(config["systems"]) * len(config["seeds"])
    assert len(list((workdir / "results" / "curvature").rglob("seed*.json"))) == n_runs
    table = pd.read_csv(workdir / "results" / "tables" / "curvature.csv")
    assert len(table) == n_runs * len(planes)
    assert (
        table.groupby(["system", "seed"])["plane"].apply(list).map(sorted).tolist()
        == [sorted(planes)] * n_runs
    )
    for column in ("captured_fraction", "subspace_overlap", "eigenvalue_1", "eigenvalue_2"):
        assert np.isfinite(table[column]).all(), column
    assert table["captured_fraction"].between(0.0, 1.0 + 1e-9).all()
    assert table["subspace_overlap"].between(0.0, 1.0 + 1e-9).all()
    hessian = table[table["plane"] == "hessian"]
    assert np.allclose(hessian["captured_fraction"], 1.0, atol=1e-6)
    assert np.allclose(hessian["subspace_overlap"], 1.0, atol=1e-6)
    assert (table["eigenvalue_1"].abs() >= table["eigenvalue_2"].abs()).all()


def test_interactive_page_holds_every_surface_and_plotly_once(small_run):
    from critic_landscape.figures.interactive import DATA_ID, DIV_ID

    workdir = small_run.workdir
    config = small_config()
    figures = workdir / "results" / "figures"
    assert not list(figures.rglob("*_surface.html")), "per-surface pages each embed plotly.js"
    html = (figures / "interactive_surfaces.html").read_text()
    assert "<html" in html[:200].lower() and f'id="{DIV_ID}"' in html
    assert len(plotly_bundles(html)) == 1
    assert not re.search(r"<script[^>]*\ssrc=", html), "the page loads a script"
    match = re.search(rf'<script type="application/json" id="{DATA_ID}">(.*?)</script>', html, re.S)
    assert match, "no embedded surfaces"
    surfaces = json.loads(match.group(1))
    n_proj, n_ep = len(config["projections"]), len(config["snapshots"])
    assert len(surfaces) == n_outcomes(workdir) * n_proj * n_ep
    assert len({s["key"] for s in surfaces}) == len(surfaces)
    assert all(s["data"][0]["type"] == "surface" for s in surfaces)


def test_every_rule_logged_and_benchmarked(small_run):
    workdir = small_run.workdir
    counts = plan_of(SMALL).job_counts(representatives(workdir))
    logs = list((workdir / "logs").rglob("*.log"))
    assert len(logs) == counts["total"] - counts["all"]
    assert all(p.stat().st_size > 0 for p in logs)
    bench = workdir / "results" / "benchmarks"
    for rule in ("train", "record", "record_evolution", "landscape"):
        assert len(list((bench / rule).rglob("*.tsv"))) == counts.get(rule, 0), rule


def test_each_representative_run_has_its_page(small_run):
    """Rule explain: a page and its summary per representative run, made of the run's files
    (its probe and on-policy truth included), every figure embedded."""
    workdir = small_run.workdir
    for system, chosen in representatives(workdir).items():
        for outcome, seed in chosen.items():
            folder = workdir / "results" / "explain" / system / outcome
            summary = json.loads((folder / "summary.json").read_text())
            assert summary["run"]["seed"] == seed and summary["outcome"]["verdict"] == outcome
            ids = {m["id"] for m in summary["measurements"]}
            assert {"landscape_probe_sharpness", "truth_onpolicy_spearman", "td_spectral_abscissa"} <= ids  # fmt: skip
            html = (folder / "index.html").read_text()
            assert html.count("data:image/png;base64,") == len(summary["figures"]) >= 10
