"""The files `snakemake all` makes of a config, and its jobs: the target lists of a
:class:`critic_landscape.settings.plan.Plan`.

:class:`Targets` holds the methods that list the files of the rule ``all`` and of the rules
across runs, from the plan's derived settings (the attributes below, set by
:meth:`Plan.from_config`). Those of the representative runs take the chosen ones, a mapping
system -> {outcome: seed}, and look up only the systems they need (a Snakemake checkpoint is
read when its system is looked up). :meth:`Targets.job_counts` is the plan's count of jobs per
rule, Snakemake's 'Job stats'.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from critic_landscape.files import layout

PNG_PDF = ("png", "pdf")

Chosen = Mapping[str, Mapping[str, int]]
"""The representative runs: system -> outcome -> seed (an outcome without runs is absent)."""


def both(pattern: str, **fields: Any) -> list[str]:
    """``pattern`` with ``fields`` filled in, as PNG and PDF (an ``{ext}`` field or suffix)."""
    if "{ext}" in pattern:
        return [pattern.format(**fields, ext=ext) for ext in PNG_PDF]
    return [f"{pattern.format(**fields)}.{ext}" for ext in PNG_PDF]


class Targets:
    """The target lists of a plan (the base of :class:`~critic_landscape.settings.plan.Plan`,
    which sets these attributes)."""

    config: Mapping[str, Any]
    systems: list[str]
    adhdp_systems: list[str]
    offpolicy_systems: list[str]
    seeds: list[int]
    projections: list[str]
    episodes: list[str]
    numbered: list[str]
    pd_system: str | None
    kernel_shapes: dict
    framework: Mapping[str, Any]
    framework_projections: list[str]
    framework_figure_names: list[str]
    summary_episode: str
    comparison: Mapping[str, Any]
    comparable: Mapping[str, Any]
    comparable_batches: list[str]
    early_episodes: list[str]
    diagnosis: Mapping[str, Any]
    diagnosis_batches: list[str]
    settings_sweep: Mapping[str, Any]
    td_spectrum: Mapping[str, Any]
    paper_match: Mapping[str, Any]
    truth: Mapping[str, Any]

    def runs(self, system: str, seeds: Sequence[int] | None = None) -> list[str]:
        """Run files of ``seeds`` (default: every seed) of a system."""
        seeds = self.seeds if seeds is None else seeds
        return [layout.RUN.format(system=system, seed=seed) for seed in seeds]

    def evaluations(self, system: str, seeds: Sequence[int] | None = None) -> list[str]:
        """Evaluation JSON files of ``seeds`` (default: every seed) of a system."""
        seeds = self.seeds if seeds is None else seeds
        return [layout.EVALUATION.format(system=system, seed=seed) for seed in seeds]

    def numbered_records(self, system: str, seed: int | str) -> list[str]:
        """The record files of every numbered snapshot of a run."""
        return [
            layout.RECORD.format(system=system, seed=seed, recording=f"episode{e}")
            for e in self.numbered
        ]

    def framework_files(
        self,
        kind: str,
        system: str,
        seed: int | str,
        projections: Sequence[str] | None = None,
        episodes: Sequence[str] | None = None,
    ) -> list[str]:
        """The framework files of ``kind`` (actor_landscape, actor_indices, trajectory,
        state_td) of a run, on ``projections`` and at ``episodes`` (default: all)."""
        projections = self.framework_projections if projections is None else projections
        episodes = self.episodes if episodes is None else episodes
        where = {"system": system, "seed": seed}
        if kind == "state_td":
            return [layout.STATE_TD.format(**where, episode=e) for e in episodes]
        if kind == "trajectory":
            return [layout.TRAJECTORY.format(**where, projection=p) for p in projections]
        pattern = {
            "actor_landscape": layout.ACTOR_LANDSCAPE,
            "actor_indices": layout.ACTOR_INDICES,
        }[kind]
        return [
            pattern.format(**where, projection=p, episode=e) for p in projections for e in episodes
        ]

    # --- comparable landscapes -------------------------------------------------------------------

    def comparable_requests(self) -> list[tuple[str, str, str]]:
        """(batch, projection, episode) of every comparable landscape of one run, in the order
        of the comparable rule's outputs: each batch at every snapshot, the probe also at the
        early episodes."""
        if not self.comparable["enabled"]:
            return []
        return [
            (batch, projection, episode)
            for batch in self.comparable_batches
            for projection in self.projections
            for episode in self.episodes + (self.early_episodes if batch == "probe" else [])
        ]

    def comparable_outputs(self, pattern: str) -> list[str]:
        """``pattern`` (COMPARABLE_LANDSCAPE or COMPARABLE_INDICES) of every request, the
        system and seed left as wildcards: the outputs of one comparable job."""
        return [
            pattern.format(batch=b, projection=p, episode=e, system="{system}", seed="{seed}")
            for b, p, e in self.comparable_requests()
        ]

    def comparable_of_runs(
        self,
        pattern: str,
        batches: Sequence[str] | None = None,
        systems: Sequence[str] | None = None,
    ) -> list[str]:
        """``pattern`` of every request of each batch of ``batches`` (default
        comparable.batches) x ADHDP system of ``systems`` (default all) x seed. [] when
        comparable.enabled is false."""
        batches = self.comparable_batches if batches is None else list(batches)
        systems = self.adhdp_systems if systems is None else list(systems)
        return [
            pattern.format(batch=b, system=system, seed=seed, projection=p, episode=e)
            for system in systems
            for seed in self.seeds
            for b, p, e in self.comparable_requests()
            if b in batches
        ]

    def comparable_indices(
        self, batches: Sequence[str] | None = None, systems: Sequence[str] | None = None
    ) -> list[str]:
        """Every comparable index JSON (:meth:`comparable_of_runs` of COMPARABLE_INDICES)."""
        return self.comparable_of_runs(layout.COMPARABLE_INDICES, batches, systems)

    def comparable_files(self) -> list[str]:
        """The probes, their coverage figures and every comparable landscape and index JSON
        (targets of all)."""
        if not self.comparable_requests():
            return []
        probes = []
        if "probe" in self.comparable_batches:
            probes = [layout.PROBE.format(system=s) for s in self.adhdp_systems]
            probes += [f for s in self.adhdp_systems for f in both(layout.PROBE_FIGURE, system=s)]
        landscapes = self.comparable_of_runs(layout.COMPARABLE_LANDSCAPE)
        return [*probes, *landscapes, *self.comparable_indices()]

    # --- the static targets of `snakemake all` --------------------------------------------------

    def all_evaluations(self) -> list[str]:
        return [f for system in self.systems for f in self.evaluations(system)]

    def all_indices(self) -> list[str]:
        return [
            layout.INDICES.format(system=system, seed=seed, projection=projection, episode=episode)
            for system in self.systems
            for seed in self.seeds
            for projection in self.projections
            for episode in self.episodes
        ]

    def representative_files(self) -> list[str]:
        """The representative choices, one record per system."""
        return [layout.REPRESENTATIVE.format(system=s) for s in self.systems]

    def per_run_files(self) -> list[str]:
        """Every run, record, evaluation, landscape, index and curvature file: targets of all,
        so that a deleted one is planned again with its dependants."""
        files = [
            *(layout.KERNEL.format(shape=shape) for shape in self.kernel_shapes),
            *(f for system in self.systems for f in self.runs(system)),
            *(
                f
                for system in self.adhdp_systems
                for seed in self.seeds
                for f in self.numbered_records(system, seed)
            ),
            *self.all_evaluations(),
            *(
                layout.LANDSCAPE.format(system=system, seed=seed, projection=p, episode=e)
                for system in self.systems
                for seed in self.seeds
                for p in self.projections
                for e in self.episodes
            ),
            *self.all_indices(),
            *self.representative_files(),
        ]
        if self.config["curvature"]["enabled"]:
            files += [
                layout.CURVATURE.format(system=system, seed=seed)
                for system in self.adhdp_systems
                for seed in self.seeds
            ]
        if self.pd_system is not None:
            files.append(layout.PD_RUN)
        return files

    def pd_figure_files(self, ext: str) -> list[str]:
        if self.pd_system is None:
            return []
        return [f"{layout.FIGURES}/pd/{name}.{ext}" for name in ("states", "actions")]

    def curvature_files(self) -> list[str]:
        if not self.config["curvature"]["enabled"] or not self.adhdp_systems:
            return []
        return [f"{layout.TABLES}/curvature.csv"]

    def interactive_files(self) -> list[str]:
        return [layout.INTERACTIVE] if self.config["interactive"]["enabled"] else []

    def table_files(self) -> list[str]:
        names = ("cross_system.csv", "cross_system.md", "cross_system.tex", "runs.csv")
        return [
            f"{layout.TABLES}/{name}"
            for name in (*names, "indices_long.csv", "indices_summary.csv")
        ]

    def stats_files(self) -> list[str]:
        names = ("run_indices.csv", "index_summary.csv", "correlations.csv", "correlations.md")
        return [
            *(f"{layout.STATS}/{name}" for name in names),
            *both(f"{layout.FIGURES}/index_vs_cost"),
            f"{layout.STATS}/auroc.csv",
            f"{layout.STATS}/auroc.md",
            *(f for system in self.systems for f in both(layout.AUROC_FIGURE, system=system)),
        ]

    def comparison_outputs(self) -> list[str]:
        if not self.comparison["enabled"]:
            return []
        return [
            *(f"{layout.TABLES}/comparison.{ext}" for ext in ("csv", "md")),
            *both(f"{layout.FIGURES}/comparison"),
        ]

    def comparable_index_files(self) -> list[str]:
        """The comparable index files the diagnosis tests: each batch of diagnosis.batches but
        own, every ADHDP run x plane x snapshot, and the probe's at the early episodes too."""
        if not self.diagnosis_batches:
            return []
        return self.comparable_indices(batches=self.diagnosis_batches)

    def diagnosis_index_files(self) -> list[str]:
        """Every index file the diagnosis tests: the own batch's and the comparable batches'."""
        return [*self.all_indices(), *self.comparable_index_files()]

    def probe_table_indices(self) -> list[str]:
        """The probe-batch index files of Table 1's plane and episode (none without a probe
        batch)."""
        if "probe" not in self.diagnosis_batches:
            return []
        tables = self.config["tables"]
        return [
            layout.COMPARABLE_INDICES.format(
                batch="probe",
                system=system,
                seed=seed,
                projection=tables["projection"],
                episode=str(tables["episode"]),
            )
            for system in self.adhdp_systems
            for seed in self.seeds
        ]

    def diagnosis_outputs(self) -> list[str]:
        if not self.diagnosis["enabled"]:
            return []
        names = ("diagnosis", "diagnosis_regression")
        out = [f"{layout.STATS}/{name}.{ext}" for name in names for ext in ("csv", "md")]
        out += [f for s in self.systems for f in both(layout.DIAGNOSIS_FIGURE, system=s)]
        if self.settings_sweep["enabled"]:
            out += [layout.SWEEP_TABLE.format(system=s) for s in self.systems]
            out += [f for s in self.systems for f in both(layout.SWEEP_FIGURE, system=s)]
        return out

    def td_spectrum_all(self) -> list[str]:
        """The spectrum of every seed of every ADHDP system."""
        return [
            layout.TD_SPECTRUM.format(system=system, seed=seed)
            for system in self.adhdp_systems
            for seed in self.seeds
        ]

    def td_spectrum_files(self) -> list[str]:
        """What `snakemake all` makes of the TD spectrum before the representative choice:
        per-seed files, tables, the summary figure."""
        if not self.td_spectrum["enabled"] or not self.adhdp_systems:
            return []
        return [
            *self.td_spectrum_all(),
            *(f"{layout.TD_WARNING}.{ext}" for ext in ("csv", "md")),
            *(f"{layout.TD_EPISODES}.{ext}" for ext in ("csv", "md")),
            *both(f"{layout.FIGURES}/td_spectrum_summary"),
        ]

    def truth_outputs(self) -> list[str]:
        """The truth job's files of one run, system and seed left as wildcards: a truth file per
        batch of truth.batches, then the closed-loop file."""
        return [
            *(
                layout.TRUTH.format(system="{system}", seed="{seed}", batch=batch)
                for batch in self.truth["batches"]
            ),
            layout.CLOSED_LOOP,
        ]

    def truth_of_system(self, system: str) -> list[str]:
        """Every truth and closed-loop file of the system's runs."""
        return [
            path.format(system=system, seed=seed)
            for seed in self.seeds
            for path in self.truth_outputs()
        ]

    def truth_summary_inputs(self, system: str) -> dict[str, list[str]]:
        """The summary's inputs: every seed's truth file of one batch (the on-policy one, else
        the probe, else the own) and closed-loop file."""
        batch = next(b for b in ("onpolicy", "probe", "own") if b in self.truth["batches"])
        return {
            "truth": [layout.TRUTH.format(system=system, seed=s, batch=batch) for s in self.seeds],
            "closed_loop": [layout.CLOSED_LOOP.format(system=system, seed=s) for s in self.seeds],
            "batch": [batch],
        }

    def truth_files(self) -> list[str]:
        """The truth's per-run files and each ADHDP system's summary figure and table."""
        if not self.truth["enabled"]:
            return []
        return [
            *(f for s in self.adhdp_systems for f in self.truth_of_system(s)),
            *(f for s in self.adhdp_systems for f in both(layout.TRUTH_SUMMARY_FIGURE, system=s)),
            *(
                f"{layout.TRUTH_TABLE.format(system=s)}.{ext}"
                for s in self.adhdp_systems
                for ext in ("csv", "md")
            ),
        ]

    def truth_figures(self, chosen: Chosen) -> list[str]:
        """The J-against-Q figure of each representative ADHDP run."""
        if not self.truth["enabled"]:
            return []
        return [
            f
            for system in self.adhdp_systems
            for outcome in chosen[system]
            for f in both(layout.TRUTH_FIGURE, system=system, outcome=outcome)
        ]

    def paper_match_outputs(self) -> list[str]:
        """The paper-match table and figure, when enabled."""
        if not self.paper_match["enabled"]:
            return []
        return [
            f"{layout.TABLES}/paper_match.csv",
            f"{layout.TABLES}/paper_match.md",
            f"{layout.TABLES}/paper_match_runs.csv",
            *both(f"{layout.FIGURES}/paper_match"),
        ]

    def final_outputs(self) -> list[str]:
        """Everything `snakemake all` makes that does not depend on the representative choice
        (:meth:`representative_outputs` and :meth:`td_spectrum_figures` add the rest)."""
        return [
            *self.per_run_files(),
            *self.table_files(),
            *self.stats_files(),
            *self.pd_figure_files("png"),
            *self.pd_figure_files("pdf"),
            *self.curvature_files(),
            *self.interactive_files(),
            *self.comparison_outputs(),
            *self.comparable_files(),
            *self.diagnosis_outputs(),
            *self.truth_files(),
        ]

    # --- the targets of the representative runs (given the chosen ones) -------------------------

    def representative_landscapes(self, chosen: Chosen) -> list[str]:
        """Landscapes of every representative run, by system, outcome, projection, episode."""
        return [
            layout.LANDSCAPE.format(system=system, seed=seed, projection=p, episode=e)
            for system in self.systems
            for seed in chosen[system].values()
            for p in self.projections
            for e in self.episodes
        ]

    def representative_outputs(self, chosen: Chosen) -> list[str]:
        """Everything `snakemake all` makes of the representative runs of every outcome (but
        the TD spectrum figures, :meth:`td_spectrum_figures`)."""
        out = []
        for system in self.systems:
            for outcome, seed in chosen[system].items():
                where = {"system": system, "outcome": outcome}
                figures = layout.REP_FIGURES.format(**where)
                adhdp = system in self.adhdp_systems
                names = layout.RUN_FIGURES if adhdp else layout.OFFPOLICY_RUN_FIGURES
                out += [f for name in names for f in both(f"{figures}/{name}")]
                out += [
                    f
                    for p in self.projections
                    for e in self.episodes
                    for kind in ("surface", "contour")
                    for f in both(f"{figures}/{p}/{e}_{kind}")
                ]
                if not adhdp:
                    continue
                if self.config["evolution"]["enabled"]:
                    out += [
                        layout.EVOLUTION_RECORD.format(system=system, seed=seed),
                        layout.EVOLUTION.format(**where),
                        f"{figures}/evolution.gif",
                    ]
                if self.framework["enabled"]:
                    framework = layout.FRAMEWORK_FIGURES.format(**where)
                    out += [
                        f
                        for name in self.framework_figure_names
                        for f in both(f"{framework}/{name}")
                    ]
        if self.framework["enabled"] and any(chosen[s] for s in self.adhdp_systems):
            names = ("actor_landscapes", "trajectories", "state_td")
            out += [f for name in names for f in both(f"{layout.FIGURES}/framework/{name}")]
            out += [f"{layout.TABLES}/framework_actor_indices.{ext}" for ext in ("csv", "md")]
        return out

    def comparison_runs(self, chosen: Chosen) -> list[dict]:
        """The compared runs, each with its representative seed; a system outcome without runs
        has seed None (the table says so) rather than failing the workflow."""
        return [
            {**run, "seed": chosen[run["system"]].get(run["outcome"])}
            for run in self.comparison["runs"]
        ]

    def comparison_files(self, pattern: str, chosen: Chosen) -> list[str]:
        """``pattern`` (LANDSCAPE, INDICES, EVALUATION) of each compared run that exists."""
        return [
            pattern.format(
                system=run["system"],
                seed=run["seed"],
                projection=self.comparison["projection"],
                episode=self.comparison["episode"],
            )
            for run in self.comparison_runs(chosen)
            if run["seed"] is not None
        ]

    def summary_framework(self, kind: str, chosen: Chosen) -> list[str]:
        """The framework files of ``kind`` of every representative at the summary's plane and
        episode, ordered by system and outcome."""
        return [
            path
            for system in self.adhdp_systems
            for seed in chosen[system].values()
            for path in self.framework_files(
                kind, system, seed, self.framework_projections[:1], [self.summary_episode]
            )
        ]

    def representative_actor_indices(self, chosen: Chosen) -> list[str]:
        return [
            path
            for system in self.adhdp_systems
            for seed in chosen[system].values()
            for path in self.framework_files("actor_indices", system, seed)
        ]

    def td_spectrum_figures(self, chosen: Chosen) -> list[str]:
        """The TD spectrum figure of each representative ADHDP run."""
        if not self.td_spectrum["enabled"]:
            return []
        return [
            f
            for system in self.adhdp_systems
            for outcome in chosen[system]
            for f in both(f"{layout.REP_FIGURES}/td_spectrum", system=system, outcome=outcome)
        ]

    def all_targets(self, chosen: Chosen | None = None) -> list[str]:
        """The inputs of rule all: before the representative choice (``chosen`` None), or with
        the chosen runs' targets."""
        out = [
            *self.final_outputs(),
            *self.paper_match_outputs(),
            *self.td_spectrum_files(),
            *self.forecast_files(),
        ]
        if chosen is not None:
            out += [
                *self.representative_outputs(chosen),
                *self.td_spectrum_figures(chosen),
                *self.truth_figures(chosen),
                *self.explain_pages(chosen),
            ]
        return out

    # --- the jobs -------------------------------------------------------------------------------

    def job_counts(self, chosen: Chosen | None = None) -> dict[str, int]:
        """rule -> jobs of `snakemake all` on a fresh directory, and their ``total``: before the
        representative choice (``chosen`` None: Snakemake's dry run, whose plan stops at the
        checkpoint), or with the chosen runs' jobs (what a full run finishes)."""
        n_runs, n_adhdp_runs = (
            len(self.systems) * len(self.seeds),
            len(self.adhdp_systems) * len(self.seeds),
        )
        n_planes = len(self.projections) * len(self.episodes)
        config = self.config
        probes = bool(self.adhdp_systems) and (
            "probe" in self.comparable_batches
            and bool(self.comparable_requests())
            or self.td_spectrum["enabled"]
            and self.td_spectrum["probe"]
            or self.diagnosis["enabled"]
            and self.settings_sweep["enabled"]
            and self.settings_sweep["batch"] == "probe"
            or self.truth["enabled"]
            and "probe" in self.truth["batches"]
        )
        counts = {
            "kernel": len(self.kernel_shapes),
            "train": n_runs,
            "record": n_adhdp_runs * len(self.numbered),
            "evaluate": n_runs,
            "landscape": n_runs * n_planes,
            "indices": n_runs * n_planes,
            "representative": len(self.systems),
            "aggregate": 1,
            "stats": 1,
            "plot_stats": 1,
            "pd": self.pd_system is not None,
            "plot_pd": self.pd_system is not None,
            "curvature": n_adhdp_runs * config["curvature"]["enabled"],
            "curvature_table": len(self.curvature_files()),
            "interactive": config["interactive"]["enabled"],
            "comparison": self.comparison["enabled"],
            "probe": len(self.adhdp_systems) * probes,
            "plot_probe": len(self.comparable_files())
            and len(self.adhdp_systems) * ("probe" in self.comparable_batches),
            "comparable": n_adhdp_runs * bool(self.comparable_requests()),
            "diagnosis": self.diagnosis["enabled"],
            "plot_diagnosis": self.diagnosis["enabled"],
            "settings_sweep": len(self.systems)
            * (self.diagnosis["enabled"] and self.settings_sweep["enabled"]),
            "plot_settings_sweep": len(self.systems)
            * (self.diagnosis["enabled"] and self.settings_sweep["enabled"]),
            "td_spectrum": len(self.td_spectrum_all()) * bool(self.td_spectrum_files()),
            "td_spectrum_stats": bool(self.td_spectrum_files()),
            "td_spectrum_summary": bool(self.td_spectrum_files()),
            "truth": n_adhdp_runs * self.truth["enabled"],
            "truth_summary": len(self.adhdp_systems) * self.truth["enabled"],
            "truth_table": len(self.adhdp_systems) * self.truth["enabled"],
            "forecast": bool(self.forecast_files()),
            "paper_match": self.paper_match["enabled"],
            "plot_paper_match": self.paper_match["enabled"],
            "all": 1,
        }
        if chosen is not None:
            adhdp = sum(len(chosen[s]) for s in self.adhdp_systems)
            offpolicy = sum(len(chosen[s]) for s in self.offpolicy_systems)
            evolution, framework = config["evolution"]["enabled"], self.framework["enabled"]
            n_actor = len(self.framework_projections) * len(self.episodes)
            counts |= {
                "plot_run": adhdp,
                "plot_offpolicy_run": offpolicy,
                "plot_landscape": (adhdp + offpolicy) * n_planes,
                "record_evolution": adhdp * evolution,
                "evolution": adhdp * evolution,
                "actor_landscape": adhdp * framework * n_actor,
                "actor_indices": adhdp * framework * n_actor,
                "trajectory": adhdp * framework * len(self.framework_projections),
                "state_td": adhdp * framework * len(self.episodes),
                "plot_framework": adhdp * framework,
                "framework_summary": framework and adhdp > 0,
                "framework_table": framework and adhdp > 0,
                "plot_td_spectrum": adhdp * self.td_spectrum["enabled"],
                "plot_truth": adhdp * self.truth["enabled"],
                "explain": adhdp + offpolicy,
            }
        counts = {rule: int(n) for rule, n in counts.items() if n}
        counts["total"] = sum(counts.values())
        return counts
