"""The Snakemake workflow: end to end on a small config, dry runs, bad configs, lint, profiles.

Each test copies ``Snakefile``, ``workflow/`` and a config into a temporary directory and runs
Snakemake there with ``subprocess`` (the way a user does), so that nothing is written into the
repository. The end-to-end run (``tests/data/config.small.yaml``: 2 seeds, 6 cart-pole and 4
spacecraft episodes of at most 300 steps, every episode recorded for the evolution, 11 x 11
grids) takes about 2 minutes on 2 cores.
"""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from helpers.workflow import (
    ROOT,
    SMALL,
    finished_counts,
    job_counts,
    make_workdir,
    n_outcomes,
    plan_of,
    planned_outputs,
    representatives,
    snakemake,
    tool,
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


def changed_config(tmp_path: Path, edit) -> Path:
    """The small config with ``edit(config)`` applied, written for --configfile."""
    config = small_config()
    edit(config)
    path = tmp_path / "changed.yaml"
    path.write_text(yaml.safe_dump(config))
    return path


def plotly_bundles(text: str) -> list[str]:
    """The version of every copy of the plotly.js bundle in ``text`` (its licence header)."""
    return re.findall(r"\* plotly\.js v([0-9][^\s]*)\s*\n\* Copyright", text)


def png_size(path: Path) -> tuple[int, int]:
    img = imread(path)
    return img.shape[1], img.shape[0]


# --- end to end on the small config --------------------------------------------------------------


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """The small workflow, run once with -j2; yields (workdir, first run, seconds)."""
    workdir = make_workdir(tmp_path_factory.mktemp("small"), SMALL)
    t0 = time.perf_counter()
    # a loaded machine can take several times the idle run's minutes: the timing is asserted below
    proc = snakemake(workdir, "-j2", "all", timeout=1800)
    seconds = time.perf_counter() - t0
    assert proc.returncode == 0, proc.output[-6000:]
    print(f"\nsmall workflow: {seconds:.1f} s with -j2")
    return workdir, proc, seconds


def small_config() -> dict:
    return yaml.safe_load(SMALL.read_text())


def test_small_workflow_runs_every_job(small_run):
    workdir, proc, seconds = small_run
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
    workdir, _, _ = small_run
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

    workdir, _, _ = small_run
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

    workdir, _, _ = small_run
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

    workdir, _, _ = small_run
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
    workdir, _, _ = small_run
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
    # the diagnosis: an AUROC figure and an index-sensitivity figure per system
    n_diagnosis = 2 * n_sys
    # the TD spectrum (docs/td_spectrum.md): one per representative and the summary
    td = [png for png in pngs if png.name.startswith("td_spectrum")]
    assert len(td) == len(pairs) + 1
    # the probe's coverage, one per ADHDP system (every system of the small config)
    probes = [png for png in pngs if png.name.startswith("probe_")]
    assert len(probes) == n_sys
    n_all = (
        len(pairs) * (5 + n_proj * n_ep * 2)
        + 2
        + 1
        + n_sys
        + n_framework
        + n_diagnosis
        + len(td)
        + len(probes)
    )
    assert len(pngs) == n_all
    for png in framework + td + probes:  # their sizes follow their panels; drawn, with a PDF
        assert imread(png)[..., :3].std() > 0.05, f"{png} looks blank"
        assert png.with_suffix(".pdf").read_bytes().startswith(b"%PDF"), png
    pngs = [png for png in pngs if png not in framework + td + probes]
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
        if png.name.startswith("index_sensitivity_"):  # its panels decide its size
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
    workdir, _, _ = small_run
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
    runs = pd.read_csv(stats / "runs.csv")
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
    workdir, _, _ = small_run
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
        sens = pd.read_csv(stats / f"index_sensitivity_{system}.csv")
        assert set(sens["setting"]) >= {"epsilon", "rho", "fit_radius", "margin", "resolution"}


def test_td_spectrum_files_and_warning_table(small_run):
    import pandas as pd

    from critic_landscape.files.ncfile import read_nc

    workdir, _, _ = small_run
    config = small_config()
    for system in config["systems"]:
        for seed in config["seeds"]:
            ds = read_nc(
                workdir / f"results/td_spectrum/{system}/seed{seed}.nc", kind="td_spectrum"
            )
            assert ds.sizes["episode"] == ds.attrs["final_episode"]
            # the small config uses the system's probe batch (rule probe) at every episode end
            assert ds.attrs["batch"] == f"probe file {system}.nc"
    warn = pd.read_csv(workdir / "results/stats/td_spectrum.csv")
    # the configured pair is tested at each early episode for every statistic
    pair = warn[warn["comparison"] == "cartpole vs spacecraft"]
    assert len(pair) == 6 * len(config["td_spectrum"]["early_episodes"])
    assert pair["auroc"].between(0, 1).all()
    table = pd.read_csv(workdir / "results/tables/td_spectrum.csv")
    assert set(table["episode"].astype(str)) == {"1", "5", "mid", "final"}


def test_evolution_has_a_frame_per_recorded_episode(small_run):
    from PIL import Image

    from critic_landscape.files.io import open_file
    from critic_landscape.files.runs import open_run
    from critic_landscape.landscape.evolution import recorded_episodes

    workdir, _, _ = small_run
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
    workdir, _, _ = small_run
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

    workdir, _, _ = small_run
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
    workdir, _, _ = small_run
    counts = plan_of(SMALL).job_counts(representatives(workdir))
    logs = list((workdir / "logs").rglob("*.log"))
    assert len(logs) == counts["total"] - counts["all"]
    assert all(p.stat().st_size > 0 for p in logs)
    bench = workdir / "results" / "benchmarks"
    for rule in ("train", "record", "record_evolution", "landscape"):
        assert len(list((bench / rule).rglob("*.tsv"))) == counts.get(rule, 0), rule


def test_second_run_has_nothing_to_do(small_run):
    workdir, _, _ = small_run
    proc = snakemake(workdir, "-j2", "all")
    assert proc.returncode == 0, proc.output[-3000:]
    assert "Nothing to be done" in proc.output


def test_editing_one_projection_reruns_only_that_projection(small_run, tmp_path):
    workdir, _, _ = small_run
    config = small_config()
    changed = changed_config(tmp_path, lambda c: c["projections"]["random"].update(seed=7))
    proc = snakemake(workdir, "-n", "all", "--configfile", str(changed))
    assert proc.returncode == 0, proc.output[-3000:]
    n_sys, n_seeds, n_ep = len(config["systems"]), len(config["seeds"]), len(config["snapshots"])
    n_rep = n_outcomes(workdir)
    assert job_counts(proc.output) == {
        "landscape": n_sys * n_seeds * n_ep,
        "indices": n_sys * n_seeds * n_ep,
        "aggregate": 1,
        "stats": 1,
        "plot_stats": 1,
        "plot_landscape": n_rep * n_ep,
        "interactive": 1,
        "curvature": n_sys * n_seeds,  # its random plane uses the random landscapes' seed
        "curvature_table": 1,
        # a run's comparable job makes both planes' landscapes; the diagnosis reads them, and
        # the index sensitivity remakes random-plane landscapes
        "comparable": n_sys * n_seeds,
        "diagnosis": 1,
        "plot_diagnosis": 1,
        "index_sensitivity": n_sys,
        "plot_index_sensitivity": n_sys,
        "all": 1,
        "total": 2 * n_sys * n_seeds * n_ep + n_rep * n_ep + 2 * n_sys * n_seeds + 2 * n_sys + 8,
    }
    # a run's comparable job makes every plane's comparable landscapes at once (one job per run)
    own = [
        p
        for p in planned_outputs(proc.output)
        if not p.startswith(("results/landscapes_", "results/indices_"))
    ]
    assert "/pca/" not in "".join(own)


def test_framework_settings_rerun_only_the_framework_jobs_they_change(small_run, tmp_path):
    workdir, _, _ = small_run
    n_rep, n_ep = n_outcomes(workdir), len(small_config()["snapshots"])
    changed = changed_config(tmp_path, lambda c: c.setdefault("framework", {}).update(bins=9))
    proc = snakemake(workdir, "-n", "all", "--configfile", str(changed))
    assert proc.returncode == 0, proc.output[-3000:]
    counts = job_counts(proc.output)
    assert counts == {
        "state_td": n_rep * n_ep,
        "plot_framework": n_rep,
        "framework_summary": 1,
        "all": 1,
        "total": n_rep * n_ep + n_rep + 2,
    }
    # the random plane's seed: the random actor landscapes and their dependants, no PCA job
    changed = changed_config(tmp_path, lambda c: c.setdefault("framework", {}).update(seed=3))
    proc = snakemake(workdir, "-n", "all", "--configfile", str(changed))
    assert proc.returncode == 0, proc.output[-3000:]
    counts = job_counts(proc.output)
    assert counts["actor_landscape"] == counts["actor_indices"] == n_rep * n_ep
    assert counts["trajectory"] == n_rep
    assert set(counts) == {
        "actor_landscape",
        "actor_indices",
        "trajectory",
        "plot_framework",
        "framework_table",  # the summary figures show the first plane (pca): not rerun
        "all",
        "total",
    }
    assert "/pca" not in "".join(
        p for p in planned_outputs(proc.output) if "actor_landscapes" in p or "trajectories" in p
    )


def test_editing_one_system_retrains_only_that_system(small_run, tmp_path):
    workdir, _, _ = small_run
    config = small_config()
    changed = changed_config(tmp_path, lambda c: c["systems"]["cartpole"].update(lr_actor=2e-3))
    proc = snakemake(workdir, "-n", "all", "--configfile", str(changed))
    assert proc.returncode == 0, proc.output[-3000:]
    counts = job_counts(proc.output)
    assert counts["train"] == len(config["seeds"])
    # (rule all lists every run among its inputs: look at what the jobs make)
    assert not [p for p in planned_outputs(proc.output) if "/spacecraft/" in p]
    assert "pd" not in counts


# --- rerun scopes: train, then record; figure settings; a deleted intermediate ----------------


def test_editing_evolution_every_replays_only_the_representative_runs(small_run, tmp_path):
    workdir, _, _ = small_run
    changed = changed_config(tmp_path, lambda c: c["evolution"].update(every=2))
    proc = snakemake(workdir, "-n", "all", "--configfile", str(changed))
    assert proc.returncode == 0, proc.output[-3000:]
    n_rep = n_outcomes(workdir)
    n_ep = len(small_config()["snapshots"])
    # no training: only the replays of the representative runs, their evolutions and the
    # framework's step-level products, which read the replays' steps (no actor landscape)
    assert job_counts(proc.output) == {
        "record_evolution": n_rep,
        "evolution": n_rep,
        "trajectory": n_rep * 2,  # the default framework planes, pca and random
        "state_td": n_rep * n_ep,
        "plot_framework": n_rep,
        "framework_summary": 1,
        "all": 1,
        "total": 5 * n_rep + n_rep * n_ep + 2,
    }
    seeds = {
        (s, seed) for s, chosen in representatives(workdir).items() for seed in chosen.values()
    }
    replayed = set()
    for path in planned_outputs(proc.output):
        match = re.fullmatch(r"results/records/(\w+)/seed(\d+)/evolution\.nc", path)
        if match:
            replayed.add((match.group(1), int(match.group(2))))
        else:
            assert path.startswith(
                (
                    "results/evolution/",
                    "results/trajectories/",
                    "results/state_td/",
                    "results/figures/",
                )
            ), path
    assert replayed == seeds


def test_adding_a_numbered_snapshot_retrains_nothing(small_run, tmp_path):
    workdir, _, _ = small_run
    config = small_config()
    changed = changed_config(tmp_path, lambda c: c["snapshots"].append(3))
    proc = snakemake(workdir, "-n", "all", "--configfile", str(changed))
    assert proc.returncode == 0, proc.output[-3000:]
    counts = job_counts(proc.output)
    n_runs = len(config["systems"]) * len(config["seeds"])
    assert "train" not in counts and "evaluate" not in counts and "curvature" not in counts
    assert counts["record"] == n_runs  # episode 3 of every run, for its landscapes
    assert counts["landscape"] == n_runs * len(config["projections"])
    assert "results/records/spacecraft/seed0/episode3.nc" in planned_outputs(proc.output)


def test_a_figure_setting_reruns_only_figure_jobs(small_run, tmp_path):
    workdir, _, _ = small_run
    changed = changed_config(tmp_path, lambda c: c["figures"].update(dpi=70))
    proc = snakemake(workdir, "-n", "all", "--configfile", str(changed))
    assert proc.returncode == 0, proc.output[-3000:]
    counts = job_counts(proc.output)
    n_rep, n_planes = n_outcomes(workdir), len(small_config()["projections"])
    assert counts == {
        "plot_run": n_rep,
        "plot_landscape": n_rep * n_planes * len(small_config()["snapshots"]),
        "plot_pd": 1,
        "plot_stats": 1,
        "plot_framework": n_rep,
        "framework_summary": 1,
        "plot_diagnosis": 1,
        "plot_index_sensitivity": len(small_config()["systems"]),
        "plot_probe": len(small_config()["systems"]),
        "plot_td_spectrum": n_rep,
        "td_spectrum_summary": 1,
        "all": 1,
        "total": counts["total"],
    }
    assert all(path.startswith("results/figures/") for path in planned_outputs(proc.output))


def test_a_deleted_landscape_is_planned_with_its_dependants(small_run):
    workdir, _, _ = small_run
    name = "results/landscapes/cartpole/seed0/pca/final.nc"
    kept = workdir / "kept.nc"
    shutil.move(workdir / name, kept)  # a rename keeps the file's mtime for the restore
    try:
        proc = snakemake(workdir, "-n", "all")
    finally:
        shutil.move(kept, workdir / name)
    assert proc.returncode == 0, proc.output[-3000:]
    expected = {
        "landscape": 1,
        "indices": 1,
        "aggregate": 1,
        "stats": 1,
        "plot_stats": 1,
        "diagnosis": 1,  # it reads every own-batch index JSON
        "plot_diagnosis": 1,
        "all": 1,
    }
    cartpole = representatives(workdir)["cartpole"]
    shown = [outcome for outcome, seed in cartpole.items() if seed == 0]
    if shown:  # seed 0 is a representative run: its figures and the interactive page
        expected.update(plot_landscape=1, interactive=1)
    expected["total"] = sum(expected.values())
    assert job_counts(proc.output) == expected
    outputs = planned_outputs(proc.output)
    assert [p for p in outputs if p.startswith("results/landscapes/")] == [name]
    assert [p for p in outputs if p.startswith("results/indices/")] == [
        "results/indices/cartpole/seed0/pca/final.json"
    ]
    if shown:
        assert f"results/figures/cartpole/{shown[0]}/pca/final_contour.png" in outputs
    assert snakemake(workdir, "-n", "all").output.count("Nothing to be done") == 1


def test_report_is_generated_without_warnings_and_with_plotly_once(small_run):
    workdir, _, _ = small_run
    proc = snakemake(workdir, "--report", "report.html")
    assert proc.returncode == 0, proc.output[-3000:]
    # docutils reports rst problems in the log and on the report's pages
    assert "WARNING" not in proc.output, proc.output[-3000:]
    assert "Duplicate explicit target" not in proc.output, proc.output[-3000:]
    html = (workdir / "report.html").read_text(errors="replace")
    assert len(html) > 100_000
    assert "System Message" not in html and "Duplicate explicit target" not in html
    for name in (
        "cross_system.csv",
        "final_states.png",
        "final_contour.png",
        "states.png",
        "evolution.gif",
        "curvature.csv",
        "interactive_surfaces.html",
    ):
        assert name in html, name
    # the report embeds every result as a base64 data URI: look inside them too
    embedded = [html]
    for match in re.finditer(r"data:[^,\"']*?;base64,([A-Za-z0-9+/=]+)", html):
        embedded.append(base64.b64decode(match.group(1)).decode("utf-8", errors="replace"))
    bundles = [b for text in embedded for b in plotly_bundles(text)]
    assert len(bundles) == 1, f"plotly.js is embedded {len(bundles)} times"
    assert len(html) < 20_000_000, f"report of {len(html) / 1e6:.0f} MB"


# --- dry runs, bad configs, lint, profiles -------------------------------------------------------


def test_default_config_dry_run_is_the_plan(tmp_path):
    """Snakemake's plan of config.yaml on a fresh directory is the package's
    (critic_landscape.settings.plan; tests/test_plan.py checks that one): the same jobs, and the
    outputs of its jobs are the targets of all, before the representative choice."""
    workdir = make_workdir(tmp_path)
    proc = snakemake(workdir, "-n", "all")
    assert proc.returncode == 0, proc.output[-3000:]
    plan = plan_of()
    assert job_counts(proc.output) == plan.job_counts()
    assert sorted(planned_outputs(proc.output)) == sorted(plan.all_targets())
    assert not (workdir / "results").exists()


def test_power_config_replaces_the_systems_and_dry_runs_the_plan(tmp_path):
    workdir = make_workdir(tmp_path)
    (workdir / "config").mkdir()
    shutil.copy(ROOT / "config" / "power.yaml", workdir / "config" / "power.yaml")
    proc = snakemake(workdir, "-n", "all", "--configfile", "config/power.yaml")
    assert proc.returncode == 0, proc.output[-3000:]
    # config.yaml's spacecraft systems would be merged in without the Snakefile's replacement
    assert "spacecraft" not in proc.output
    plan = plan_of(None, ROOT / "config" / "power.yaml")
    assert job_counts(proc.output) == plan.job_counts()
    # every target is planned, and besides them only the index sensitivity's per-run tables
    planned = set(planned_outputs(proc.output))
    assert planned - set(plan.all_targets()) == {
        f"results/stats/index_sensitivity_{system}_runs.csv" for system in plan.systems
    }
    assert set(plan.all_targets()) <= planned


BAD_CONFIGS = {
    "diagnosis_without_own_batch": (
        {"diagnosis": {"batches": ["probe"]}},
        ["diagnosis.batches", "must hold own"],
    ),
    "sensitivity_even_resolution": (
        {"diagnosis": {"sensitivity": {"grid": {"resolution": [31, 40]}}}},
        ["diagnosis.sensitivity.grid", "odd integer"],
    ),
    "sensitivity_batch_not_diagnosed": (
        {"diagnosis": {"sensitivity": {"batch": "probe"}}},
        ["diagnosis.sensitivity.batch", "not among diagnosis.batches"],
    ),
    "seed_not_integer": ({"seeds": [0, "one"]}, ["'one' is not of type 'integer'", "seeds"]),
    "seed_negative": ({"seeds": [-1]}, ["-1 is less than the minimum of 0", "seeds"]),
    "unknown_projection": (
        {"projections": {"pca": {}, "tsne": {}}},
        ["'tsne' was unexpected", "projections"],
    ),
    "even_resolution": ({"landscape": {"resolution": 50}}, ["resolution", "odd"]),
    "evolution_every_zero": (
        {"evolution": {"every": 0}},
        ["every", "less than the minimum of 1"],
    ),
    "evolution_hessian_plane": (
        {"evolution": {"projection": "hessian"}},
        ["projection", "evolution"],
    ),
    "negative_resolution": (
        {"landscape": {"resolution": -3}},
        ["resolution", "less than the minimum of 3"],
    ),
    "system_without_model": (
        {"systems": {"cartpole_fast": {"episodes": 5}}},
        ["'model' is a required property", "cartpole_fast"],
    ),
    "unknown_system_setting": (
        {"systems": {"cartpole": {"model": "cartpole", "episodez": 5}}},
        ["systems.cartpole", "episodez"],
    ),
    "bad_system_setting_value": (
        {"systems": {"cartpole": {"model": "cartpole", "episodes": 0}}},
        ["systems.cartpole", "episodes"],
    ),
    "unknown_top_level_key": ({"seed": [0]}, ["'seed' was unexpected"]),
    "table_projection_not_computed": (
        {"projections": {"random": {"seed": 0}}},
        ["tables.projection", "'pca' is not among projections"],
    ),
    "pd_system_not_spacecraft": (
        {"systems": {"cartpole": {"model": "cartpole"}}},
        ["pd.system", "'spacecraft' is not among systems"],
    ),
    # YAML's .nan and .inf pass the schema's bounds; the workflow refuses them by name
    "margin_nan": (
        {"landscape": {"margin": float("nan")}},
        ["landscape.margin", "nan is not a finite number"],
    ),
    "margin_inf": (
        {"landscape": {"margin": float("inf")}},
        ["landscape.margin", "inf is not a finite number"],
    ),
    "pd_duration_inf": (
        {"pd": {"duration": float("inf")}},
        ["pd.duration", "inf is not a finite number"],
    ),
    "indices_nan": (
        {"indices": {"epsilon": float("nan"), "rho": float("inf")}},
        ["indices.epsilon", "nan is not a finite number", "also indices.rho"],
    ),
    "framework_hessian_plane": (
        {"framework": {"projections": ["pca", "hessian"]}},
        ["'hessian' is not one of ['pca', 'random', 'filter']", "['framework']['projections']"],
    ),
    "framework_one_bin": ({"framework": {"bins": 1}}, ["bins", "less than the minimum of 2"]),
    "framework_u_c_nan": (
        {"framework": {"u_c": float("nan")}},
        ["framework.u_c", "nan is not a finite number"],
    ),
    "paper_match_without_spacecraft": (
        {
            "systems": {"cartpole": {"model": "cartpole"}},
            "pd": {"system": None},
            "paper_match": {"enabled": True},
        },
        ["paper_match.enabled", "no ADHDP spacecraft system"],
    ),  # fmt: skip
    "system_setting_nan": (
        {"systems": {"spacecraft": {"model": "spacecraft", "lr_critic": float("nan")}}},
        ["systems.spacecraft.lr_critic", "nan is not a finite number"],
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_CONFIGS))
def test_bad_config_stops_before_any_job(case, tmp_path):
    config, messages = BAD_CONFIGS[case]
    workdir = make_workdir(tmp_path, config)
    proc = snakemake(workdir, "-j1", "all", timeout=120)
    assert proc.returncode != 0
    for message in messages:
        assert message in proc.output, f"{message!r} not in:\n{proc.output[-3000:]}"
    assert "Building DAG" not in proc.output and "rule train" not in proc.output
    assert not (workdir / "results").exists()
    assert not (workdir / "logs").exists()


def test_snakemake_lint_reports_nothing(tmp_path):
    workdir = make_workdir(tmp_path)
    proc = snakemake(workdir, "--lint")
    assert proc.returncode == 0, proc.output
    assert "Lints for" not in proc.output, proc.output
    assert "Congratulations, your workflow is in a good condition!" in proc.output


def test_snakefmt_check_passes():
    proc = subprocess.run(
        [tool("snakefmt"), "--check", "Snakefile", "workflow"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_schema_gives_a_description_and_default_for_every_setting():
    schema = yaml.safe_load((ROOT / "workflow" / "schemas" / "config.schema.yaml").read_text())
    assert schema["additionalProperties"] is False

    def walk(node, path):
        for key, sub in node.get("properties", {}).items():
            if "$ref" in sub:
                sub = schema["definitions"][sub["$ref"].rsplit("/", 1)[-1]]
            where = f"{path}.{key}".lstrip(".")
            assert "description" in sub, where
            # projections.pca etc. are optional members: their presence is the choice; a probe
            # model's keys default per model (critic_landscape.settings.probe.PROBE_DEFAULTS)
            assert "default" in sub or path in (
                "projections",
                "probe.cartpole",
                "probe.spacecraft",
            ), where
            if "properties" in sub:
                assert sub.get("additionalProperties") is False, where
                walk(sub, where)

    walk(schema, "")


def test_config_yaml_sets_every_schema_key():
    schema = yaml.safe_load((ROOT / "workflow" / "schemas" / "config.schema.yaml").read_text())
    config = yaml.safe_load((ROOT / "config.yaml").read_text())
    assert set(config) == set(schema["properties"])


def test_slurm_profile_dry_run(tmp_path):
    pytest.importorskip(
        "snakemake_executor_plugin_slurm", reason="snakemake-executor-plugin-slurm is not installed"
    )
    workdir = make_workdir(tmp_path, SMALL)
    proc = snakemake(workdir, "-n", "all", "--profile", "workflow/profiles/slurm")
    assert proc.returncode == 0, proc.output[-3000:]
    assert job_counts(proc.output) == plan_of(SMALL).job_counts()
    assert "runtime=60" in proc.output  # set-resources of rule train
    assert "mem_mb=2000" in proc.output  # default-resources
    assert not (workdir / "results").exists()


def test_slurm_profile_groups_every_rule_but_the_kernel_and_the_local_ones():
    """A new rule joins a job group on purpose: every rule is in one of the profile's groups,
    but the kernel compile (one per network shape, before the runs), the representative choice
    and `all` (both run where Snakemake runs), and the jobs across runs, whose inputs depend on
    that choice though they are planned before it, and which are queued behind the others;
    every grouped rule exists."""
    profile = yaml.safe_load((ROOT / "workflow" / "profiles" / "slurm" / "config.yaml").read_text())
    text = "\n".join(
        p.read_text() for p in [ROOT / "Snakefile", *ROOT.glob("workflow/rules/*.smk")]
    )
    rules = set(re.findall(r"^(?:rule|checkpoint) (\w+):", text, flags=re.M))
    rules |= set(re.findall(r"^use rule \w+ as (\w+) with:", text, flags=re.M))
    grouped = dict(entry.split("=") for entry in profile["groups"])
    assert set(grouped) <= rules, set(grouped) - rules
    # the jobs across runs: planned before the representative choice and depending on it or on
    # jobs that do (Snakemake re-creates them when it is made, which a group does not survive)
    across = {"aggregate", "stats", "plot_stats", "curvature_table", "interactive", "comparison"}
    across |= {"pd", "plot_pd", "plot_probe", "framework_summary", "framework_table"}
    across |= {"td_spectrum_stats", "td_spectrum_summary", "diagnosis", "plot_diagnosis"}
    across |= {"index_sensitivity", "plot_index_sensitivity", "paper_match", "plot_paper_match"}
    across |= {"truth_summary"}
    assert rules - set(grouped) == {"all", "kernel", "representative", *across}
    # they yield in the queue to the runs' and representatives' jobs, which nothing but `all`
    # waits for; a rule on that chain is not held back
    extra = {rule: res.get("slurm_extra", "") for rule, res in profile["set-resources"].items()}
    assert {rule for rule, flags in extra.items() if "--nice=" in flags} == across
    components = dict(entry.split("=") for entry in profile["group-components"])
    assert set(components) == set(grouped.values())
    assert all(int(n) >= 1 for n in components.values())
