"""The plan of a config (critic_landscape.settings.plan): the jobs and files `snakemake all`
makes of config.yaml and of each config in config/, worked out from what each config asks for.

The dry runs of tests/test_workflow_checks.py check that Snakemake plans exactly these jobs and files;
here the plan is checked in Python, without Snakemake's DAG."""

from __future__ import annotations

import re
import string

import pytest
from helpers.workflow import ROOT, SMALL, plan_of

from critic_landscape.files import layout
from critic_landscape.settings.workflow_config import ConfigKeyError

CONFIGS = ["power", "variants", "offpolicy", "offpolicy_heldout", "sensitivity"]
WILDCARDS = {"system", "seed", "projection", "episode", "outcome", "recording", "shape"}
WILDCARDS |= {"batch", "ext"}

# representative runs as docs/measurements.md M10 found them over ten seeds (the seeds are made
# up: the plan does not care which): both cart-pole readings converged and failed, every
# spacecraft run failed
DEFAULT_CHOSEN = {
    "cartpole": {"converged": 3, "failed": 7},
    "spacecraft": {"failed": 4},
    "cartpole_literal": {"converged": 1, "failed": 0},
    "spacecraft_literal": {"failed": 2},
}


@pytest.fixture(scope="module")
def default():
    return plan_of()


def config_plan(name: str):
    return plan_of(None, ROOT / "config" / f"{name}.yaml")


def fields(pattern: str) -> set[str]:
    return {f for _, f, _, _ in string.Formatter().parse(pattern) if f}


def test_every_path_pattern_is_under_results_with_wildcard_fields():
    patterns = {k: v for k, v in vars(layout).items() if k.isupper() and isinstance(v, str)}
    assert {"RUN", "KERNEL", "RECORD", "LANDSCAPE", "INDICES", "TD_SPECTRUM"} <= set(patterns)
    for name, pattern in patterns.items():
        assert pattern.startswith("results/"), name
        assert fields(pattern) <= WILDCARDS, name


def test_default_plan_before_the_representative_choice(default):
    """What a dry run of config.yaml on a fresh directory lists (the plan stops at the
    checkpoint representative)."""
    runs = 4 * 10  # cart-pole and spacecraft, each in the residual and the literal reading
    assert default.job_counts() == {
        # the literal reading changes the critic update, not the network: one shape per model
        "kernel": 2,
        "train": runs,
        "evaluate": runs,
        "landscape": runs * 2 * 2,  # pca and random, at the final and mid snapshots
        "indices": runs * 2 * 2,
        "representative": 4,
        "aggregate": 1,
        "stats": 1,
        "plot_stats": 1,
        "pd": 1,  # pd.system: spacecraft
        "plot_pd": 1,
        "curvature": runs,
        "curvature_table": 1,
        "interactive": 1,  # one page holds every surface
        "probe": 4,  # one probe batch per system, for the comparable and TD-spectrum jobs
        "plot_probe": 4,
        "comparable": runs,  # one job per run makes all its comparable landscapes
        "diagnosis": 1,
        "plot_diagnosis": 1,  # one job draws every system's figure
        "td_spectrum": runs,
        "td_spectrum_stats": 1,
        "td_spectrum_summary": 1,
        "truth": runs,  # one job per run: every batch and the closed loop
        "truth_summary": 4,  # a figure per ADHDP system
        "truth_table": 4,  # and a table
        "forecast": 1,  # the landmark study: one job across runs
        "all": 1,
        "total": 595,  # no settings sweep (off by default) and no record job (no numbered snapshot)
    }
    assert not default.numbered and default.episodes == ["final", "mid"]
    assert list(default.kernel_shapes) == [
        "cartpole-critic6-actor4-nobias-bipolar",
        "spacecraft-critic10-actor10-bias-bipolar",
    ]


def test_default_plan_with_the_representative_runs(default):
    before = default.job_counts()
    after = default.job_counts(DEFAULT_CHOSEN)
    added = {rule: n - before.get(rule, 0) for rule, n in after.items() if n != before.get(rule)}
    # 6 representative runs, each with its figures, evolution, framework and TD spectrum
    assert added == {
        "plot_run": 6,
        "plot_landscape": 6 * 4,  # 2 planes x 2 snapshots
        "record_evolution": 6,  # the evolution's replay of each representative run
        "evolution": 6,
        "actor_landscape": 6 * 4,  # 2 actor planes x 2 snapshots
        "actor_indices": 6 * 4,
        "trajectory": 6 * 2,  # one per actor plane
        "state_td": 6 * 2,  # one per snapshot
        "plot_framework": 6,
        "framework_summary": 1,
        "framework_table": 1,
        "plot_td_spectrum": 6,
        "plot_truth": 6,
        "explain": 6,  # a page per representative run
        "total": 140,
    }
    outputs = default.representative_outputs(DEFAULT_CHOSEN)
    assert "results/figures/spacecraft/failed/pca/final_contour.png" in outputs
    assert not [p for p in outputs if p.startswith("results/figures/spacecraft/converged/")]
    assert "results/records/cartpole/seed3/evolution.nc" in outputs
    assert "results/evolution/cartpole_literal/converged.nc" in outputs
    assert default.td_spectrum_figures(DEFAULT_CHOSEN)[:2] == [
        "results/figures/cartpole/converged/td_spectrum.png",
        "results/figures/cartpole/converged/td_spectrum.pdf",
    ]
    # the summary figures read the first actor plane at the final episode of each representative
    assert default.summary_framework("trajectory", {**DEFAULT_CHOSEN}) == [
        f"results/trajectories/{system}/seed{seed}/pca.nc"
        for system, seeds in DEFAULT_CHOSEN.items()
        for seed in seeds.values()
    ]


def test_the_chosen_runs_are_looked_up_only_for_the_systems_a_list_needs(default):
    """Snakemake reads a system's checkpoint when the plan looks it up: the framework's lists
    ask only for ADHDP systems, a disabled TD spectrum for none."""

    class Recording(dict):
        looked_up: list[str]

        def __getitem__(self, system):
            self.looked_up.append(system)
            return super().__getitem__(system)

    chosen = Recording(DEFAULT_CHOSEN)
    chosen.looked_up = []
    off = plan_of({**default.config, "td_spectrum": {**default.td_spectrum, "enabled": False}})
    assert off.td_spectrum_figures(chosen) == [] and chosen.looked_up == []
    offpolicy = config_plan("offpolicy")
    chosen = Recording(spacecraft_literal={"failed": 0}, spacecraft_sac={"converged": 1})
    chosen.looked_up = []
    assert offpolicy.representative_actor_indices(chosen) == offpolicy.framework_files(
        "actor_indices", "spacecraft_literal", 0
    )
    assert chosen.looked_up == ["spacecraft_literal"]  # not the SAC systems


def test_comparable_requests_of_one_run(default):
    """14 landscapes per run: the matched batch at each snapshot of each plane, the probe also
    at the early episodes 1, 4 and 11."""
    requests = default.comparable_requests()
    assert len(requests) == 2 * 2 + 2 * (2 + 3)
    assert requests[:2] == [("matched", "pca", "final"), ("matched", "pca", "mid")]
    assert ("probe", "random", "11") in requests and ("matched", "random", "11") not in requests
    assert default.comparable_outputs(layout.COMPARABLE_INDICES)[0] == (
        "results/indices_matched/{system}/seed{seed}/pca/final.json"
    )
    # the diagnosis tests every comparable index JSON of the matched and probe batches
    assert len(default.comparable_index_files()) == 40 * 14
    # Table 1 shows the probe batch's indices beside the own batch's, at pca final
    assert default.probe_table_indices()[0] == "results/indices_probe/cartpole/seed0/pca/final.json"


def test_power_config_runs_only_the_cartpole_systems_on_81_seeds():
    plan = config_plan("power")
    # its systems replace config.yaml's (the Snakefile does that for a command-line config)
    assert plan.systems == ["cartpole", "cartpole_literal"] and plan.seeds == list(range(81))
    counts = plan.job_counts()
    assert counts["train"] == counts["evaluate"] == counts["comparable"] == 162
    assert counts["kernel"] == 1  # both readings have cart-pole's network
    # pd.system null: no PD run; evolution, curvature and TD spectrum are off
    assert not {"pd", "plot_pd", "curvature", "td_spectrum"} & set(counts)
    # the settings sweep is on, on the first 20 seeds of each system
    assert counts["settings_sweep"] == counts["plot_settings_sweep"] == 2
    assert plan.sweep_seeds == list(range(20))
    chosen = {"cartpole": {"converged": 0, "failed": 1}, "cartpole_literal": {"failed": 2}}
    assert "evolution" not in plan.job_counts(chosen) and plan.job_counts(chosen)["plot_run"] == 3
    assert "results/stats/settings_sweep_cartpole.csv" in plan.all_targets()


def test_variants_config_trains_six_spacecraft_readings_with_one_kernel():
    plan = config_plan("variants")
    assert len(plan.systems) == 6 and all(s.startswith("spacecraft") for s in plan.systems)
    assert list(plan.kernel_shapes) == ["spacecraft-critic10-actor10-bias-bipolar"]
    assert plan.td_spectrum_pairs == [["spacecraft_literal", "spacecraft"]]
    assert plan.job_counts()["train"] == 60


def test_offpolicy_systems_have_no_adhdp_only_steps():
    plan = config_plan("offpolicy")
    assert plan.offpolicy_systems == ["spacecraft_sac", "spacecraft_sac_divergent"]
    assert plan.adhdp_systems == ["spacecraft_literal"]
    assert plan.system_kernel("spacecraft_sac") == []
    targets = plan.all_targets()
    for step in ("records", "curvature", "td_spectrum", "landscapes_matched", "probes"):
        assert not [p for p in targets if p.startswith(f"results/{step}/spacecraft_sac")], step
    counts = plan.job_counts()
    # ADHDP's steps for its one system, the shared steps for all three x 3 seeds
    assert counts["kernel"] == counts["probe"] == 1
    assert counts["curvature"] == counts["td_spectrum"] == counts["comparable"] == 3
    assert counts["train"] == counts["evaluate"] == 9 and counts["comparison"] == 1
    chosen = {"spacecraft_sac": {"converged": 1}, "spacecraft_sac_divergent": {"failed": 0}}
    chosen |= {"spacecraft_literal": {"failed": 2}}
    outputs = plan.representative_outputs(chosen)
    assert "results/figures/spacecraft_sac/converged/evaluation.png" in outputs
    assert not [p for p in outputs if "spacecraft_sac/" in p and "final_states" in p]
    assert "results/evolution/spacecraft_sac/converged.nc" not in outputs
    # a compared outcome without runs is listed with no seed, and has no files
    runs = plan.comparison_runs(chosen)
    assert [r["seed"] for r in runs] == [1, None, 0, 2]
    assert plan.comparison_files(layout.EVALUATION, chosen) == [
        "results/evaluation/spacecraft_sac/seed1.json",
        "results/evaluation/spacecraft_sac_divergent/seed0.json",
        "results/evaluation/spacecraft_literal/seed2.json",
    ]
    assert plan.job_counts(chosen)["plot_offpolicy_run"] == 2


def test_heldout_config_has_no_adhdp_system_and_so_no_adhdp_job():
    plan = config_plan("offpolicy_heldout")
    assert plan.adhdp_systems == [] and plan.seeds == [3, 4, 5]
    assert plan.job_counts() == {
        "train": 3,
        "evaluate": 3,
        "landscape": 12,
        "indices": 12,
        "representative": 1,
        "aggregate": 1,
        "stats": 1,
        "plot_stats": 1,
        "diagnosis": 1,
        "plot_diagnosis": 1,
        "all": 1,
        "total": 37,
    }


def test_sensitivity_config_plans_the_paper_match_on_pca_final_only():
    plan = config_plan("sensitivity")
    assert len(plan.systems) == 16 and plan.seeds == list(range(10))
    assert plan.projections == ["pca"] and plan.episodes == ["final"]
    counts = plan.job_counts()
    assert counts["train"] == counts["landscape"] == counts["indices"] == 160
    assert counts["paper_match"] == counts["plot_paper_match"] == 1
    assert len(plan.paper_match_files("indices")) == 160
    assert not [p for p in plan.all_targets() if "/random/" in p]
    assert "results/figures/paper_match.png" in plan.paper_match_outputs()


def test_a_minimal_config_gets_the_schema_defaults():
    plan = plan_of({"seeds": [3]})
    assert plan.job_counts()["train"] == 4 and plan.job_counts()["landscape"] == 4 * 2 * 2
    assert "results/runs/spacecraft_literal/seed3.nc" in plan.per_run_files()


def variant_config(snapshots: list) -> dict:
    return {
        "systems": {
            "cartpole": {"model": "cartpole", "episodes": 5},
            "cartpole_siwang": {"model": "cartpole", "preset": "si_wang", "episodes": 5},
        },
        "seeds": [0],
        "projections": {"pca": {}, "filter": {"seed": 2}},
        "snapshots": snapshots,
        "pd": {"system": None},
    }


def test_a_numbered_snapshot_adds_a_record_job_per_run():
    plan = plan_of(variant_config(["final", 3]))
    counts = plan.job_counts()
    assert counts["record"] == 2 and counts["landscape"] == 2 * 2 * 2
    assert "pd" not in counts and "plot_pd" not in counts
    assert plan.snapshot_records("cartpole", 0, "3") == [
        "results/records/cartpole/seed0/episode3.nc"
    ]
    assert plan.snapshot_records("cartpole", 0, "final") == []
    assert "results/landscapes/cartpole_siwang/seed0/filter/3.nc" in plan.per_run_files()
    # a numbered snapshot beyond a system's episodes is refused, naming the system
    with pytest.raises(ConfigKeyError, match="7") as refused:
        plan_of(variant_config(["final", 7]))
    assert refused.value.key == "systems.cartpole"


def test_disabled_extras_are_not_planned(default):
    config = {**default.config, "seeds": [0]}
    for key in ("evolution", "curvature", "interactive", "framework", "diagnosis", "td_spectrum"):
        config[key] = {**config[key], "enabled": False}
    plan = plan_of(config)
    counts = plan.job_counts(DEFAULT_CHOSEN | {"cartpole": {"converged": 0}})
    off = {"evolution", "record_evolution", "curvature", "curvature_table", "interactive"}
    off |= {"diagnosis", "plot_diagnosis", "td_spectrum", "plot_td_spectrum", "actor_landscape"}
    assert not off & set(counts)
    # the comparable landscapes stay: nothing but the diagnosis reads them, but they are asked for
    assert counts["comparable"] == 4


def test_small_config_records_every_episode_of_a_representative_run():
    plan = plan_of(SMALL)
    assert plan.evolution_episodes("cartpole") == [1, 2, 3, 4, 5, 6]
    assert plan.evolution_records("spacecraft", 1) == [
        "results/records/spacecraft/seed1/evolution.nc"
    ]


@pytest.mark.parametrize("name", [None, *CONFIGS])
def test_the_targets_are_distinct_filled_in_paths(name, default):
    plan = default if name is None else config_plan(name)
    chosen = {s: {"converged": plan.seeds[0], "failed": plan.seeds[-1]} for s in plan.systems}
    targets = plan.all_targets(chosen)
    assert len(targets) == len(set(targets))
    assert all(p.startswith("results/") and not re.search(r"[{}]", p) for p in targets)
    assert set(plan.all_targets()) < set(targets)


def test_explain_reads_what_the_workflow_makes(default):
    """The page of a representative run reads files and PNGs the workflow makes anyway."""
    made = set(default.all_targets(DEFAULT_CHOSEN))
    made |= set(
        default.framework_files("actor_landscape", "cartpole", 3)
    )  # plot_framework's inputs
    inputs = default.explain_inputs("cartpole", 3)
    assert set(inputs.values()) <= made, set(inputs.values()) - made
    assert {"outcome", "landscape_own_final", "landscape_probe_1", "td_spectrum", "truth_onpolicy",
            "closed_loop", "actor_mid"} <= set(inputs)  # fmt: skip
    figures = default.explain_figures("cartpole", "converged")
    assert set(figures.values()) <= made, set(figures.values()) - made
    assert default.explain_episodes("cartpole") == ["1", "final", "mid"]
    assert "results/explain/spacecraft/failed/index.html" in default.explain_pages(DEFAULT_CHOSEN)


def sweep_plan(config: dict | None = None):
    """The plan of config.yaml (or ``config``) with sweep.bundle on."""
    from helpers.workflow import workflow_config

    return plan_of({**workflow_config(config), "sweep": {"bundle": True}})


def test_a_bundle_makes_exactly_the_per_run_files_of_its_run(default):
    sweep = sweep_plan()
    assert not default.sweep_bundle and sweep.sweep_bundle
    targets = set(default.all_targets(DEFAULT_CHOSEN))
    for system in default.systems:
        seed = 5  # not a representative of any system
        mine = {p.format(system=system, seed=seed) for p in sweep.bundle_outputs(True)}
        of_run = {
            p
            for p in targets
            if re.search(rf"/{system}/seed{seed}[/.]", p)
            and not p.startswith((layout.RUN.split("{")[0], layout.EVALUATION.split("{")[0]))
        }
        assert mine == of_run, (system, mine ^ of_run)
        steps = sweep.run_steps(system, seed)
        # each step reads only what the run has or an earlier step made
        made = {layout.RUN.format(system=system, seed=seed), layout.PROBE.format(system=system)}
        made |= set(sweep.runs(system))
        for step in steps:
            for paths in step["input"].values():
                assert set([paths] if isinstance(paths, str) else paths) <= made, step["rule"]
            for paths in step["output"].values():
                made |= set([paths] if isinstance(paths, str) else paths)
        assert sweep.bundle_inputs(system, seed)[0] == layout.RUN.format(system=system, seed=seed)


def test_sweep_mode_plans_a_job_per_non_representative_run(default):
    sweep = sweep_plan()
    runs, reps = 4 * 10, 6  # DEFAULT_CHOSEN: two outcomes in the cart-pole systems, one else
    assert sweep.job_counts() == {
        "kernel": 2,
        "train": runs,
        "evaluate": runs,
        "representative": 4,
        "all": 1,
        "total": 2 + 2 * runs + 4 + 1,
    }
    fine, bundled = default.job_counts(DEFAULT_CHOSEN), sweep.job_counts(DEFAULT_CHOSEN)
    assert bundled["bundle"] == runs - reps and "bundle_offpolicy" not in bundled
    for rule in ("landscape", "indices"):
        assert bundled[rule] == reps * 2 * 2
    for rule in ("curvature", "comparable", "td_spectrum", "truth"):
        assert bundled[rule] == reps
    per_run = {"landscape", "indices", "curvature", "comparable", "td_spectrum", "truth"}
    others = set(fine) - per_run - {"total"}
    assert {r: bundled[r] for r in others} == {r: fine[r] for r in others}
    # each non-representative run: 12 fine jobs (4 landscapes, 4 indices, 4 others) become 1
    assert fine["total"] - bundled["total"] == (runs - reps) * (12 - 1)


def test_the_study_configs_plan_the_protocol_s_study():
    """config/forecast.yaml: the protocol's configurations, seeds and landmarks (sections 1-3);
    config/forecast_interim_c1.yaml: C1 alone, without the truth candidates (docs/results.md
    R19); config/forecast_spacecraft.yaml: C3 and C4 on section 2's own split, without the truth
    (amendment 2)."""
    study = config_plan("forecast")
    assert study.forecast_configurations() == {
        "cartpole": "C1",
        "cartpole_literal": "C2",
        "si2001_1Nm_scaled_fail": "C3",
        "si2001_1Nm_scaled_nofail": "C4",
    }
    assert study.seeds == list(range(300))
    assert study.forecast_training_seeds() == list(range(100))
    assert study.forecast_landmarks() == [1, 2, 3, 5, 8]
    inputs = study.forecast_inputs()
    assert len(inputs["run"]) == len(inputs["truth"]) == 4 * 300
    assert inputs["truth"][0].endswith("/onpolicy.nc")
    assert len(inputs["indices"]) == 4 * 300 * 5
    assert "results/forecast/figures/forecast_C4.png" in study.forecast_files()
    interim = config_plan("forecast_interim_c1")
    assert interim.forecast_configurations() == {"cartpole": "C1"}
    assert interim.forecast_inputs()["truth"] == []
    assert interim.job_counts()["forecast"] == 1
    cartpole = config_plan("forecast_cartpole")
    assert cartpole.forecast_configurations() == {"cartpole": "C1", "cartpole_literal": "C2"}
    assert cartpole.seeds == study.seeds
    assert cartpole.forecast_training_seeds() == study.forecast_training_seeds()
    assert len(cartpole.forecast_inputs()["truth"]) == 2 * 300
    screen = config_plan("forecast_screen")  # section 1's screen for C5
    assert screen.seeds == list(range(1000, 1020))
    assert len(screen.systems) == 6
    spacecraft = config_plan("forecast_spacecraft")
    assert spacecraft.forecast_configurations() == {
        "si2001_1Nm_scaled_fail": "C3",
        "si2001_1Nm_scaled_nofail": "C4",
    }
    assert spacecraft.seeds == list(range(210))
    assert spacecraft.forecast_training_seeds() == list(range(60))
    assert spacecraft.forecast_landmarks() == [1, 2, 3, 5, 8]
    assert spacecraft.forecast_inputs()["truth"] == []
    assert len(spacecraft.forecast_inputs()["td_spectrum"]) == 2 * 210
