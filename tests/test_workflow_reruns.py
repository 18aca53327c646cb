"""What the small workflow run does again: nothing on a second run, and on an edited config
key or a deleted result only the jobs that depend on it (dry runs); its report.

The run is the session's ``small_run`` (tests/conftest.py); a dry run (``snakemake -n``) neither
locks nor writes its directory, so those read it in place; a test that runs jobs, deletes a file
or writes the report works on ``small_copy``. Marked slow with the run (tests/test_workflow.py).
"""

from __future__ import annotations

import base64
import re
import shutil

import pytest
from helpers.workflow import (
    changed_config,
    job_counts,
    n_outcomes,
    planned_outputs,
    plotly_bundles,
    representatives,
    small_config,
    snakemake,
)

pytestmark = pytest.mark.slow


def test_second_run_has_nothing_to_do(small_copy):
    workdir = small_copy  # a real run: it locks and logs into its directory
    proc = snakemake(workdir, "-j2", "all")
    assert proc.returncode == 0, proc.output[-3000:]
    assert "Nothing to be done" in proc.output


def test_editing_one_projection_reruns_only_that_projection(small_run, tmp_path):
    workdir = small_run.workdir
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
        # the settings sweep remakes random-plane landscapes
        "comparable": n_sys * n_seeds,
        "diagnosis": 1,
        "plot_diagnosis": 1,
        "settings_sweep": n_sys,
        "plot_settings_sweep": n_sys,
        "explain": n_rep,  # its probe landscapes come from the comparable jobs
        "all": 1,
        "total": 2 * n_sys * n_seeds * n_ep
        + n_rep * n_ep
        + 2 * n_sys * n_seeds
        + 2 * n_sys
        + n_rep
        + 8,
    }
    # a run's comparable job makes every plane's comparable landscapes at once (one job per run)
    own = [
        p
        for p in planned_outputs(proc.output)
        if not p.startswith(("results/landscapes_", "results/indices_"))
    ]
    assert "/pca/" not in "".join(own)


def test_framework_settings_rerun_only_the_framework_jobs_they_change(small_run, tmp_path):
    workdir = small_run.workdir
    n_rep, n_ep = n_outcomes(workdir), len(small_config()["snapshots"])
    changed = changed_config(tmp_path, lambda c: c.setdefault("framework", {}).update(bins=9))
    proc = snakemake(workdir, "-n", "all", "--configfile", str(changed))
    assert proc.returncode == 0, proc.output[-3000:]
    counts = job_counts(proc.output)
    assert counts == {
        "state_td": n_rep * n_ep,
        "plot_framework": n_rep,
        "framework_summary": 1,
        "explain": n_rep,  # it embeds the actor contours plot_framework draws
        "all": 1,
        "total": n_rep * n_ep + 2 * n_rep + 2,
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
        "explain",
        "all",
        "total",
    }
    assert "/pca" not in "".join(
        p for p in planned_outputs(proc.output) if "actor_landscapes" in p or "trajectories" in p
    )


def test_editing_one_system_retrains_only_that_system(small_run, tmp_path):
    workdir = small_run.workdir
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
    workdir = small_run.workdir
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
        "explain": n_rep,
        "all": 1,
        "total": 6 * n_rep + n_rep * n_ep + 2,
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
                    "results/explain/",
                )
            ), path
    assert replayed == seeds


def test_adding_a_numbered_snapshot_retrains_nothing(small_run, tmp_path):
    workdir = small_run.workdir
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
    workdir = small_run.workdir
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
        "plot_settings_sweep": len(small_config()["systems"]),
        "plot_probe": len(small_config()["systems"]),
        "plot_td_spectrum": n_rep,
        "td_spectrum_summary": 1,
        "plot_truth": n_rep,  # every system of the small config is an ADHDP one
        "truth_summary": len(small_config()["systems"]),
        "explain": n_rep,  # the pages embed the figures
        "all": 1,
        "total": counts["total"],
    }
    assert all(
        path.startswith(("results/figures/", "results/explain/"))
        for path in planned_outputs(proc.output)
    )


def test_a_deleted_landscape_is_planned_with_its_dependants(small_copy):
    workdir = small_copy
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
        expected.update(plot_landscape=1, interactive=1, explain=1)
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


def test_report_is_generated_without_warnings_and_with_plotly_once(small_copy):
    workdir = small_copy  # the report locks the directory and is written into it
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
        "index.html",  # the explained runs' pages
    ):
        assert name in html, name
    # the report embeds every result as a base64 data URI: look inside them too
    embedded = [html]
    for match in re.finditer(r"data:[^,\"']*?;base64,([A-Za-z0-9+/=]+)", html):
        embedded.append(base64.b64decode(match.group(1)).decode("utf-8", errors="replace"))
    bundles = [b for text in embedded for b in plotly_bundles(text)]
    assert len(bundles) == 1, f"plotly.js is embedded {len(bundles)} times"
    assert len(html) < 20_000_000, f"report of {len(html) / 1e6:.0f} MB"
