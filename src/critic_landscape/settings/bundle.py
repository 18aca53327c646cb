"""Sweep mode (config ``sweep.bundle``): the per-run steps one bundle job runs for one run.

With the mode on, each non-representative run's files after training (its records, landscapes,
indices, curvature, comparable landscapes, TD spectrum and truth) are made by one job, rule
``bundle`` (workflow/rules/bundle.smk), instead of a job per file. The job runs the fine rules'
own scripts one after another in one interpreter (workflow/scripts/bundle.py), each given what
its rule would give it: :meth:`Bundles.run_steps` lists them, with each step's wildcards,
inputs, outputs, params and log, in the order a step's inputs are made before it reads them.
The params are the fine rules' (workflow/rules/landscape.smk, train.smk, comparable.smk,
td_spectrum.smk, truth.smk); tests/test_workflow_bundle.py checks that the files are the fine
DAG's byte for byte. :class:`~critic_landscape.settings.plan.Plan` inherits these methods.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from critic_landscape.files import layout
from critic_landscape.settings.targets import Chosen, Targets
from critic_landscape.settings.workflow_config import canonical

Step = dict[str, Any]
"""One fine job of a bundle: ``rule``, ``script`` (in workflow/scripts), ``wildcards``,
``input``, ``output`` (name -> path or list of paths), ``params`` (name -> value), ``log``."""


class Bundles(Targets):
    """The steps of a bundle job (the base of :class:`~critic_landscape.settings.plan.Plan`,
    which sets the attributes, and whose input methods of the fine rules, ``truth_inputs``,
    ``comparable_records``, ``comparable_probe``, ``td_spectrum_probe``, these call)."""

    settings: dict
    curvature_seed: int
    comparable_params: dict
    truth: Mapping[str, Any]
    truth_episodes: list[str]

    @property
    def sweep_bundle(self) -> bool:
        """Whether sweep mode is on (config sweep.bundle)."""
        return bool(self.config.get("sweep", {}).get("bundle", False))

    def job_counts(self, chosen: Chosen | None = None) -> dict[str, int]:
        """:meth:`Targets.job_counts`, in sweep mode with the bundles: before the choice only
        the training, evaluation and choice (the rest is planned after it); with the chosen
        runs, the fine per-run jobs of the representative runs and a bundle per other run."""
        counts = super().job_counts(chosen)
        if not self.sweep_bundle:
            return counts
        counts.pop("total")
        if chosen is None:
            before = ("kernel", "train", "evaluate", "representative", "all")
            counts = {rule: n for rule, n in counts.items() if rule in before}
        else:
            n_seeds = len(self.seeds)
            reps = {s: len(set(chosen[s].values())) for s in self.systems}
            adhdp = sum(reps[s] for s in self.adhdp_systems)
            every = sum(reps.values())
            for rule in ("record", "curvature", "comparable", "td_spectrum", "truth"):
                if rule in counts:
                    counts[rule] = counts[rule] // (len(self.adhdp_systems) * n_seeds) * adhdp
            for rule in ("landscape", "indices"):
                counts[rule] = counts[rule] // (len(self.systems) * n_seeds) * every
            counts["bundle"] = len(self.adhdp_systems) * n_seeds - adhdp
            counts["bundle_offpolicy"] = len(self.offpolicy_systems) * n_seeds - (every - adhdp)
            counts = {rule: n for rule, n in counts.items() if n}
        counts["total"] = sum(counts.values())
        return counts

    def bundle_kinds(self, adhdp: bool) -> list[str]:
        """The fine rules a bundle of an ADHDP (``adhdp``) or an off-policy run stands for, in
        the order it runs them: those whose files `snakemake all` asks of every run."""
        if not adhdp:
            return ["landscape", "indices"]
        kinds = ["record", "landscape", "indices"]
        kinds += ["curvature"] * bool(self.config["curvature"]["enabled"])
        kinds += ["comparable"] * bool(self.comparable_requests())
        kinds += ["td_spectrum"] * bool(self.td_spectrum["enabled"])
        kinds += ["truth"] * bool(self.truth["enabled"])
        return kinds

    def bundle_outputs(self, adhdp: bool) -> list[str]:
        """Every file a bundle job makes, system and seed left as wildcards (its rule's outputs)."""
        return [
            path
            for step in self.step_files(adhdp, "{system}", "{seed}")
            for paths in step["output"].values()
            for path in ([paths] if isinstance(paths, str) else paths)
        ]

    def bundle_logs(self, adhdp: bool) -> list[str]:
        """A log file per step, system and seed left as wildcards (its rule's logs)."""
        return [step["log"] for step in self.step_files(adhdp, "{system}", "{seed}")]

    def bundle_inputs(self, system: str, seed: int | str) -> list[str]:
        """What a bundle job of one run reads that it does not make itself: the run, the
        probe; for the other runs of the truth's on-policy pool, the system's representative
        choice. A bundle is planned after that choice, which reads every run's evaluation, so
        the pool's runs exist, and the choice is remade whenever one of them is: it reruns the
        bundles as the pool's runs would, with one input where they are N - 1 (at 1,000 seeds
        4,000 bundles of 999 inputs each took more than 4 GB to plan, docs/benchmarks.md B26)."""
        steps = self.step_files(system in self.adhdp_systems, system, seed)
        pool = set(self.truth_inputs(system, seed)["pool"]) if self.truth["enabled"] else set()
        made = {
            path
            for step in steps
            for paths in step["output"].values()
            for path in ([paths] if isinstance(paths, str) else paths)
        }
        read = (
            path
            for step in steps
            for paths in step["input"].values()
            for path in ([paths] if isinstance(paths, str) else paths)
        )
        own = [path for path in dict.fromkeys(read) if path not in made and path not in pool]
        return own + [layout.REPRESENTATIVE.format(system=system)] * bool(pool)

    def step_files(self, adhdp: bool, system: str, seed: int | str) -> list[Step]:
        """The steps of a run with their wildcards, inputs, outputs and logs (no params): the
        paths are the fine rules' (``system`` and ``seed`` may be ``{system}``, ``{seed}``)."""
        where = {"system": system, "seed": seed}
        run = layout.RUN.format(**where)
        logs = f"logs/bundle/{system}/seed{seed}"
        steps: list[Step] = []
        for kind in self.bundle_kinds(adhdp):
            if kind == "record":
                steps += [
                    {
                        "rule": "record",
                        "wildcards": {**where, "recording": f"episode{e}"},
                        "input": {"run": run},
                        "output": {
                            "records": layout.RECORD.format(**where, recording=f"episode{e}")
                        },
                        "log": f"{logs}/record_episode{e}.log",
                    }
                    for e in self.numbered
                ]
            elif kind in ("landscape", "indices"):
                for p in self.projections:
                    for e in self.episodes:
                        plane = {**where, "projection": p, "episode": e}
                        landscape = layout.LANDSCAPE.format(**plane)
                        # the fine rule's snapshot_records: a numbered snapshot's of an ADHDP run
                        records = [layout.RECORD.format(**where, recording=f"episode{e}")]
                        records = records if adhdp and e in self.numbered else []
                        steps.append(
                            {
                                "rule": kind,
                                "wildcards": plane,
                                "input": {"run": run, "records": records}
                                if kind == "landscape"
                                else {"landscape": landscape},
                                "output": {"landscape": landscape}
                                if kind == "landscape"
                                else {"indices": layout.INDICES.format(**plane)},
                                "log": f"{logs}/{kind}_{p}_{e}.log",
                            }
                        )
            elif kind == "curvature":
                steps.append(self._one(kind, where, {"run": run}, layout.CURVATURE, logs))
            elif kind == "comparable":
                out = {
                    name: [
                        pattern.format(batch=b, projection=p, episode=e, **where)
                        for b, p, e in self.comparable_requests()
                    ]
                    for name, pattern in (
                        ("landscapes", layout.COMPARABLE_LANDSCAPE),
                        ("indices", layout.COMPARABLE_INDICES),
                    )
                }
                inputs = {
                    "run": run,
                    "records": self.comparable_records(system, seed),
                    "probe": self.comparable_probe(system),
                }
                steps.append(
                    {"rule": kind, "wildcards": where, "input": inputs, "output": out}
                    | {"log": f"{logs}/{kind}.log"}
                )
            elif kind == "td_spectrum":
                inputs = {"run": run, "probe": self.td_spectrum_probe(system)}
                steps.append(self._one(kind, where, inputs, layout.TD_SPECTRUM, logs))
            elif kind == "truth":
                inputs = {"run": run, **self.truth_inputs(system, seed)}
                files = [p.format(**where) for p in self.truth_outputs()]
                steps.append(
                    {"rule": kind, "wildcards": where, "input": inputs}
                    | {"output": {"files": files}, "log": f"{logs}/{kind}.log"}
                )
        return steps

    def run_steps(self, system: str, seed: int | str) -> list[Step]:
        """The steps of one run, each with its fine rule's script and params."""
        steps = self.step_files(system in self.adhdp_systems, system, seed)
        for step in steps:
            # as Snakemake gives them: strings
            step["wildcards"] = {k: str(v) for k, v in step["wildcards"].items()}
            step["script"] = f"{step['rule']}.py"
            step["params"] = self.step_params(step["rule"], system, int(seed), step["wildcards"])
        return steps

    def step_params(
        self, rule: str, system: str, seed: int, wildcards: Mapping[str, Any]
    ) -> dict[str, Any]:
        """The params the fine ``rule`` gives its script for these wildcards."""
        config = self.config
        landscape = config["landscape"]
        if rule == "record":
            episodes = [int(str(wildcards["recording"]).removeprefix("episode"))]
            return {"settings": self.settings[system], "seed": seed, "episodes": episodes}
        if rule == "landscape":
            return {
                "projection": self.projection_entry(wildcards["projection"]),
                "resolution": landscape["resolution"],
                "margin": landscape["margin"],
                "td_form": landscape["td_form"],
            }
        if rule == "indices":
            indices = config["indices"]
            return {
                "epsilon": indices["epsilon"],
                "rho": indices["rho"],
                "fit_radius": indices["fit_radius"],
                "seed": seed,
            }
        if rule == "curvature":
            return {
                "projections": config["curvature"]["projections"],
                "seed": self.curvature_seed,
                "td_form": landscape["td_form"],
            }
        if rule == "comparable":
            return {
                "requests": self.comparable_requests(),
                "projection_seeds": {
                    name: entry.get("seed", 0) for name, entry in config["projections"].items()
                },
                "resolution": self.comparable["resolution"],
                "margin": landscape["margin"],
                "td_form": landscape["td_form"],
                "comparable": self.comparable_params,
                "indices": canonical(config["indices"]),
                "seed": seed,
                "engine": "mlp",
            }
        if rule == "td_spectrum":
            return {"episode": "all"}
        if rule == "truth":
            return {
                "batches": self.truth["batches"],
                "episodes": self.truth_episodes,
                "own_episodes": self.episodes,
                "settings": canonical(
                    {k: v for k, v in self.truth.items() if k not in ("enabled", "batches")}
                ),
            }
        raise KeyError(f"no bundle step of rule {rule!r}")

    @staticmethod
    def _one(
        rule: str, where: Mapping[str, Any], inputs: dict[str, Any], pattern: str, logs: str
    ) -> Step:
        name = {"curvature": "curvature", "td_spectrum": "spectrum"}[rule]
        return {
            "rule": rule,
            "wildcards": dict(where),
            "input": inputs,
            "output": {name: pattern.format(**where)},
            "log": f"{logs}/{rule}.log",
        }
