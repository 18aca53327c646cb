"""What the workflow makes of a config: :class:`Plan`, its derived settings and inputs.

:meth:`Plan.from_config` checks a config (:func:`settings.workflow_config.checked_config`) and
derives what the rules read: the systems (ADHDP and off-policy), seeds, planes, snapshots, the
kernel shapes, the direction seeds, the comparable requests, the diagnosis batches, the TD
spectrum pairs. Its methods give a rule's inputs and params from its wildcards; those it
inherits from :class:`settings.targets.Targets` list the targets of ``snakemake all`` and count
its jobs, and those of :class:`settings.bundle.Bundles` the steps of a sweep-mode bundle job. The path patterns are :mod:`critic_landscape.files.layout`'s. workflow/rules/common.smk
builds one Plan when Snakemake starts and the rules call it. Pure functions of the config: no
Snakemake, and nothing heavy is imported.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from critic_landscape.files import layout
from critic_landscape.settings.adhdp import is_offpolicy
from critic_landscape.settings.bundle import Bundles
from critic_landscape.settings.targets import Chosen, both
from critic_landscape.settings.workflow_config import canonical, checked_config

# the settings a training kernel is compiled for (and nothing else, so that editing a learning
# rate reruns no kernel job)
SHAPE_KEYS = ("model", "critic_hidden", "actor_hidden", "bias", "activation")


def kernel_shape_name(settings: Mapping[str, Any]) -> str:
    """The network shape the training kernel is compiled for (adhdp.kernels.network_shape)."""
    bias = "bias" if settings["bias"] else "nobias"
    return (
        f"{settings['model']}-critic{settings['critic_hidden']}"
        f"-actor{settings['actor_hidden']}-{bias}-{settings['activation']}"
    )


def recording_episodes(recording: str) -> list[int]:
    """The episode a numbered snapshot's record file holds (``episodeN``)."""
    return [int(recording.removeprefix("episode"))]


@dataclass(frozen=True)
class Plan(Bundles):
    """The derived settings of a checked config; its methods list the workflow's files."""

    config: Mapping[str, Any]
    settings: dict  # system -> training settings (the train rule's)
    recordings: dict  # system -> snapshot_episodes and record_every of its evolution
    probe_settings: dict  # system -> probe batch settings
    systems: list[str]
    adhdp_systems: list[str]
    # off-policy systems (stable-baselines3, docs/offpolicy.md): the replay-based steps (record,
    # evolution, framework, curvature) are ADHDP's
    offpolicy_systems: list[str]
    seeds: list[int]
    projections: list[str]
    episodes: list[str]  # the snapshots, as the episode wildcard spells them
    numbered: list[str]  # the numbered snapshots (not final, mid)
    pd_system: str | None
    # random (and filter) directions of the evolution and curvature use the random landscapes'
    # seed; 0 when they have no such plane, so that editing the seed reruns only what it changes
    evolution_seed: int
    curvature_seed: int
    kernel_shapes: dict  # shape -> the settings that make it: one kernel job each
    framework: Mapping[str, Any]
    framework_projections: list[str]
    framework_figure_names: list[str]
    # the summary figures compare the systems at one plane and episode: the final policy's if asked
    summary_episode: str
    comparison: Mapping[str, Any]
    comparable: Mapping[str, Any]
    comparable_batches: list[str]
    early_episodes: list[str]  # the prospective snapshots: probe landscapes only
    comparable_params: dict  # what a comparable job reads of the config (editing it reruns them)
    diagnosis: Mapping[str, Any]
    # the batches other than the run's own that the diagnosis tests (among comparable.batches)
    diagnosis_batches: list[str]
    settings_sweep: Mapping[str, Any]
    sweep_seeds: list[int]  # the first max_seeds seeds: they bound its cost
    td_spectrum: Mapping[str, Any]
    td_spectrum_pairs: list[list[str]]  # the configured pairs whose two systems are both trained
    paper_match: Mapping[str, Any]
    paper_match_systems: list[str]  # the ADHDP spacecraft systems
    truth: Mapping[str, Any]
    forecast: Mapping[str, Any]
    # the truth's landmark episodes: the prospective early episodes and the snapshots
    truth_episodes: list[str]

    @classmethod
    def from_config(cls, config: Mapping[str, Any]) -> Plan:
        """The plan of a config validated by the schema (its defaults filled in); a bad one is
        refused by :func:`checked_config` (a ``ConfigKeyError`` naming the key)."""
        settings, recordings, probes = checked_config(config)
        systems = list(config["systems"])
        offpolicy = [s for s in systems if is_offpolicy(settings[s])]
        adhdp = [s for s in systems if s not in offpolicy]
        episodes = [str(e) for e in config["snapshots"]]
        direction_seed = config["projections"].get("random", {}).get("seed", 0)
        randomized = {"random", "filter"} & set(config["curvature"]["projections"])
        framework = config["framework"]
        fw_projections = list(framework["projections"])
        comparable = config["comparable"]
        diagnosis = config["diagnosis"]
        kernel_shapes: dict = {}
        for system in adhdp:
            kernel_shapes.setdefault(
                kernel_shape_name(settings[system]), {k: settings[system][k] for k in SHAPE_KEYS}
            )
        return cls(
            config=config,
            settings=settings,
            recordings=recordings,
            probe_settings=probes,
            systems=systems,
            adhdp_systems=adhdp,
            offpolicy_systems=offpolicy,
            seeds=list(config["seeds"]),
            projections=list(config["projections"]),
            episodes=episodes,
            numbered=[str(e) for e in config["snapshots"] if isinstance(e, int)],
            pd_system=config["pd"]["system"],
            evolution_seed=direction_seed if config["evolution"]["projection"] == "random" else 0,
            curvature_seed=direction_seed if randomized else 0,
            kernel_shapes=kernel_shapes,
            framework=framework,
            framework_projections=fw_projections,
            framework_figure_names=[
                *(
                    f"actor_{projection}_{episode}_{view}"
                    for projection in fw_projections
                    for episode in episodes
                    for view in ("surface", "contour")
                ),
                *(f"trajectory_{projection}" for projection in fw_projections),
                *(f"state_td_{episode}" for episode in episodes),
            ],
            summary_episode="final" if "final" in episodes else episodes[0],
            comparison=config["comparison"],
            comparable=comparable,
            comparable_batches=list(comparable["batches"]),
            early_episodes=[str(e) for e in comparable["early_episodes"] if str(e) not in episodes],
            comparable_params=canonical(
                {
                    key: comparable[key]
                    for key in ("matched_steps", "scale", "shared_extent", "uncertainty")
                }
            ),
            diagnosis=diagnosis,
            diagnosis_batches=[b for b in diagnosis["batches"] if b != "own"],
            settings_sweep=diagnosis["settings_sweep"],
            sweep_seeds=list(config["seeds"])[: diagnosis["settings_sweep"]["max_seeds"]],
            td_spectrum=config["td_spectrum"],
            td_spectrum_pairs=[
                list(pair)
                for pair in config["td_spectrum"]["pairs"]
                if all(system in config["systems"] for system in pair)
            ],
            paper_match=config["paper_match"],
            paper_match_systems=[s for s in adhdp if settings[s]["model"] == "spacecraft"],
            truth=config["truth"],
            forecast=config["forecast"],
            truth_episodes=list(
                dict.fromkeys([*(str(e) for e in comparable["early_episodes"]), *episodes])
            ),
        )

    # --- a rule's inputs and params, given its wildcards ----------------------------------------

    def system_kernel(self, system: str) -> str | list[str]:
        """The compiled kernel a system trains with (none for an off-policy system)."""
        if system in self.offpolicy_systems:
            return []
        return layout.KERNEL.format(shape=kernel_shape_name(self.settings[system]))

    def snapshot_records(self, system: str, seed: int | str, episode: str) -> list[str]:
        """The record file of a numbered snapshot (none for final and mid: train records those,
        nor for an off-policy run: it samples every snapshot's replay batch while it trains)."""
        if episode in self.numbered and system in self.adhdp_systems:
            return [layout.RECORD.format(system=system, seed=seed, recording=f"episode{episode}")]
        return []

    def evolution_records(self, system: str, seed: int | str) -> list[str]:
        """Record files of the evolution of a run: its own and the numbered snapshots'."""
        return [
            layout.EVOLUTION_RECORD.format(system=system, seed=seed),
            *self.numbered_records(system, seed),
        ]

    def evolution_episodes(self, system: str) -> list[int]:
        """The episodes the evolution's record file holds: every record_every-th and the
        system's own snapshot_episodes."""
        own = self.recordings[system]
        every, last = own["record_every"], self.settings[system]["episodes"]
        return sorted(set(range(every, last + 1, every)) | set(own["snapshot_episodes"]))

    def projection_entry(self, projection: str) -> Any:
        """Only this projection's settings, so that editing another one reruns nothing."""
        return canonical(self.config["projections"][projection])

    def probe(self, system: str) -> list[str]:
        """The system's probe batch file."""
        return [layout.PROBE.format(system=system)]

    def comparable_records(self, system: str, seed: int | str) -> list[str]:
        """The numbered snapshots' record files (the matched batch's episodes); a probe
        landscape needs none (only the episode-end weights, which the run file holds)."""
        if "matched" not in self.comparable_batches:
            return []
        return self.numbered_records(system, seed)

    def comparable_probe(self, system: str) -> list[str]:
        return self.probe(system) if "probe" in self.comparable_batches else []

    def framework_direction_seed(self, projection: str) -> int:
        """The seed of random and filter actor planes; 0 for PCA, so that editing it reruns
        no PCA job."""
        return self.framework["seed"] if projection in ("random", "filter") else 0

    def framework_records(self, system: str, seed: int | str) -> list[str]:
        """Record files whose every step the trajectory and the state-TD map add to the run's:
        the evolution's replay (every evolution.every-th episode) and the numbered snapshots'."""
        evolution = [layout.EVOLUTION_RECORD.format(system=system, seed=seed)]
        return (evolution if self.config["evolution"]["enabled"] else []) + self.numbered_records(
            system, seed
        )

    def sweep_probe(self, system: str) -> list[str]:
        """The system's probe file when the sweep is measured on the probe batch."""
        return self.probe(system) if self.settings_sweep["batch"] == "probe" else []

    def sweep_batch_options(self) -> dict:
        """The comparable landscapes' settings when the sweep is measured on their batch
        (the probe file itself is an input)."""
        batch = self.settings_sweep["batch"]
        if batch == "own":
            return {}
        options = {
            "scale": self.comparable["scale"],
            "shared_extent": self.comparable["shared_extent"],
        }
        if batch == "matched":
            options["matched_steps"] = self.comparable["matched_steps"]
        return options

    def sweep_base(self) -> dict:
        """The pipeline's grid, the base every swept setting varies from."""
        landscape = self.config["landscape"]
        plane = self.config["projections"].get(self.settings_sweep["projection"], {})
        return {
            "resolution": landscape["resolution"],
            "margin": landscape["margin"],
            "plane_seed": plane.get("seed", 0),
        }

    def td_spectrum_probe(self, system: str) -> list[str]:
        """The system's probe batch when td_spectrum.probe is set, else none (the run's final
        episode is the fixed batch)."""
        return self.probe(system) if self.td_spectrum["probe"] else []

    def paper_match_files(self, kind: str) -> list[str]:
        """The run, evaluation or PCA final indices file of every paper-match system x seed."""
        pattern = {"run": layout.RUN, "evaluation": layout.EVALUATION, "indices": layout.INDICES}[
            kind
        ]
        return [
            pattern.format(system=s, seed=seed, projection="pca", episode="final")
            for s in self.paper_match_systems
            for seed in self.seeds
        ]

    def truth_inputs(self, system: str, seed: int | str) -> dict[str, list[str]]:
        """The truth job's inputs beside the run: the numbered snapshots' records (the own
        batch), the system's probe, the system's other runs (the on-policy pool)."""
        batches = self.truth["batches"]
        return {
            "records": self.numbered_records(system, seed) if "own" in batches else [],
            "probe": self.probe(system) if "probe" in batches else [],
            "pool": [
                layout.RUN.format(system=system, seed=s)
                for s in self.seeds
                if "onpolicy" in batches and str(s) != str(seed)
            ],
        }

    # --- the landmark study (docs/forecast_protocol.md) -------------------------------------

    def forecast_landmarks(self) -> list[int]:
        """The study's landmark episodes: the numbered prospective early episodes, whose truth,
        closed-loop and probe landscapes every run already has."""
        return sorted({int(e) for e in self.comparable["early_episodes"] if str(e).isdigit()})

    def forecast_configurations(self) -> dict[str, str]:
        """ADHDP system -> its configuration's name in the study: the protocol's id
        (forecast.protocol_ids, e.g. C1) where it has one, else the system's name."""
        ids = self.forecast["protocol_ids"]
        return {system: ids.get(system, system) for system in self.adhdp_systems}

    def forecast_training_seeds(self) -> list[int]:
        """forecast.training_seeds, or when it is empty the first half of the seeds (rounded
        down): the rest are held out."""
        chosen = list(self.forecast["training_seeds"])
        return chosen or list(self.seeds)[: len(self.seeds) // 2]

    def forecast_inputs(self) -> dict[str, list[str]]:
        """The study's inputs, each list in system-then-seed order: every ADHDP run and its
        evaluation, and where their steps are on, its truth file (the batch the truth summary
        reads), closed-loop file, probe TD spectrum and random-plane probe index files at the
        landmarks."""
        runs = [(system, seed) for system in self.adhdp_systems for seed in self.seeds]
        out = {
            "run": [layout.RUN.format(system=s, seed=k) for s, k in runs],
            "evaluation": [layout.EVALUATION.format(system=s, seed=k) for s, k in runs],
            "truth": [],
            "closed_loop": [],
            "td_spectrum": [],
            "indices": [],
        }
        if self.truth["enabled"]:
            batch = self.truth_summary_inputs(self.adhdp_systems[0])["batch"][0]
            out["truth"] = [layout.TRUTH.format(system=s, seed=k, batch=batch) for s, k in runs]
            out["closed_loop"] = [layout.CLOSED_LOOP.format(system=s, seed=k) for s, k in runs]
        if self.td_spectrum["enabled"] and self.td_spectrum["probe"]:
            out["td_spectrum"] = [layout.TD_SPECTRUM.format(system=s, seed=k) for s, k in runs]
        if any(b == "probe" and p == "random" for b, p, _ in self.comparable_requests()):
            out["indices"] = [
                layout.COMPARABLE_INDICES.format(
                    batch="probe", system=s, seed=k, projection="random", episode=e
                )
                for s, k in runs
                for e in self.forecast_landmarks()
            ]
        return out

    def forecast_files(self) -> list[str]:
        """The study's features, a table and a figure per configuration (ADHDP system, by its
        :meth:`forecast_configurations` name), the baseline's AUROC, the attribution and the
        findings; none when forecast.enabled is false, no landmark is numbered, or fewer than
        two seeds are training or held out."""
        training = set(self.forecast_training_seeds())
        held_out = set(self.seeds) - training
        if not (self.forecast["enabled"] and self.adhdp_systems and self.forecast_landmarks()):
            return []
        if len(training) < 2 or len(held_out) < 2:  # nothing to fit, or to evaluate on
            return []
        names = list(self.forecast_configurations().values())
        return [
            layout.FORECAST_FEATURES,
            *(f"{layout.FORECAST_TABLE.format(system=c)}.{x}" for c in names
              for x in ("csv", "md")),
            *(f for c in names for f in both(layout.FORECAST_FIGURE, system=c)),
            layout.FORECAST_BASELINE,
            *(f"{layout.FORECAST_ATTRIBUTION}.{x}" for x in ("csv", "md")),
            *(f"{layout.FORECAST_FINDINGS}.{x}" for x in ("csv", "md")),
        ]  # fmt: skip

    # --- the explained runs (critic_landscape.explain) -------------------------------------------

    def explain_pages(self, chosen: Chosen) -> list[str]:
        """The page and summary of each representative run (rule explain)."""
        pages = (layout.EXPLAIN_PAGE, layout.EXPLAIN_SUMMARY)
        return [
            p.format(system=s, outcome=o) for s in self.systems for o in chosen[s] for p in pages
        ]

    def explain_episodes(self, system: str) -> list[str]:
        """The page's landmark episodes: the first prospective episode (ADHDP, where the probe
        landscapes have it) and the snapshots."""
        early = [str(e) for e in self.comparable["early_episodes"][:1]]
        probe = self.comparable["enabled"] and "probe" in self.comparable_batches
        first = early if system in self.adhdp_systems and probe else []
        return list(dict.fromkeys([*first, *self.episodes]))

    def explain_inputs(self, system: str, seed: int | str) -> dict[str, str]:
        """The representative run's files the page reads, by the names of
        :mod:`critic_landscape.explain.plan` with the episode as the wildcard spells it."""
        where = {"system": system, "seed": seed}
        pca = "pca"
        out = {"outcome": layout.EVALUATION.format(**where)}
        if pca in self.projections:
            out |= {f"landscape_own_{e}": layout.LANDSCAPE.format(**where, projection=pca, episode=e)
                    for e in self.episodes}  # fmt: skip
        if system not in self.adhdp_systems:
            return out
        probe = [(b, p, e) for b, p, e in self.comparable_requests() if b == "probe" and p == pca]
        out |= {
            f"landscape_probe_{e}": layout.COMPARABLE_LANDSCAPE.format(**where, batch="probe", projection=pca, episode=e)
            for _, _, e in probe
            if e in self.explain_episodes(system)
        }  # fmt: skip
        if self.td_spectrum["enabled"]:
            out["td_spectrum"] = layout.TD_SPECTRUM.format(**where)
        if self.truth["enabled"]:
            out |= {
                f"truth_{b}": layout.TRUTH.format(**where, batch=b) for b in self.truth["batches"]
            }
            out["closed_loop"] = layout.CLOSED_LOOP.format(**where)
        if self.framework["enabled"] and pca in self.framework_projections:
            out |= {f"actor_{e}": path for e, path in zip(
                self.episodes, self.framework_files("actor_landscape", system, seed, [pca]), strict=True)}  # fmt: skip
        return out

    def explain_figures(self, system: str, outcome: str) -> dict[str, str]:
        """The representative run's PNGs the workflow draws anyway, by the page's figure names
        (the page embeds them instead of drawing them again)."""
        figures = layout.REP_FIGURES.format(system=system, outcome=outcome)
        if system not in self.adhdp_systems:
            out = {"training": f"{figures}/training.png", "evaluation": f"{figures}/evaluation.png"}
        else:
            out = {"training": f"{figures}/episode_lengths.png", "critic_loss": f"{figures}/critic_loss.png"}  # fmt: skip
        if "pca" in self.projections:
            out |= {f"landscape_own_{e}": f"{figures}/pca/{e}_contour.png" for e in self.episodes}
        if system not in self.adhdp_systems:
            return out
        if self.td_spectrum["enabled"]:
            out["td_spectrum"] = f"{figures}/td_spectrum.png"
        if self.truth["enabled"]:
            out["truth"] = f"{layout.TRUTH_FIGURE.format(system=system, outcome=outcome)}.png"
        if self.framework["enabled"] and "pca" in self.framework_projections:
            framework = layout.FRAMEWORK_FIGURES.format(system=system, outcome=outcome)
            out |= {f"actor_{e}": f"{framework}/actor_pca_{e}_contour.png" for e in self.episodes}
        return out
