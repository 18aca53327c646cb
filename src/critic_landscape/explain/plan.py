"""What ``explain`` does with one run file: its landmark episodes, the analyses that apply, the
sections that are absent and why. Every refusal happens here, before any work.

The analyses run with the pipeline's defaults (config.yaml; tests/test_explain.py holds the
values below equal to it): PCA planes, the own-batch grid of ``landscape``, the probe grid of
``comparable`` on the shared scale, the TD spectrum over every episode end on the probe, the
truth's probe size and the closed loop's starts.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from critic_landscape import CriticLandscapeError
from critic_landscape.settings.grid_defaults import (
    DEFAULT_MARGIN,
    DEFAULT_RESOLUTION,
    DEFAULT_SHARED_EXTENT,
)

#: config.yaml's values the explanation uses (tests hold them equal to config.yaml)
PIPELINE_DEFAULTS = {
    "projection": "pca",  # tables.projection
    "early_episode": 1,  # the first of comparable.early_episodes
    "comparable_resolution": 31,  # comparable.resolution
    "truth_probe_size": 500,  # truth.probe_size
    "closed_loop_starts": 100,  # truth.starts
}
DEFAULT_EPISODES = "early,mid,final"
#: what a previous explain output folder holds (and nothing else)
OUTPUT_ENTRIES = {"index.html", "summary.json", "data"}
#: summary.json's marker: a folder whose summary.json has it is an explain output
OUTPUT_MARKER = "critic_landscape_explain"
RUN_KINDS = ("run", "offpolicy_run")


@dataclass(frozen=True)
class Analysis:
    """One analysis: ``function`` ("module:name") called with ``kwargs`` (``"@probe"`` stands for
    the probe file made first), its result written by ``writer`` to ``name``.nc (or .json)."""

    name: str
    title: str
    function: str
    kwargs: dict[str, Any]
    writer: str  # a file kind for files.ncfile.write_file, "comparable" or "json"

    @property
    def filename(self) -> str:
        return f"{self.name}.json" if self.writer == "json" else f"{self.name}.nc"


@dataclass(frozen=True)
class ExplainPlan:
    """The explanation of one run: its identity, landmarks (label -> episode), analyses."""

    run: Path
    kind: str  # "run" (ADHDP) or "offpolicy_run"
    system: str
    model: str
    seed: int | None
    algorithm: str
    landmarks: dict[str, int]
    batch_episodes: list[int]  # the landmarks with the run's own batch (recorded steps)
    analyses: list[Analysis] = field(default_factory=list)
    absent: list[tuple[str, str]] = field(default_factory=list)  # (section, why)

    @property
    def adhdp(self) -> bool:
        return self.kind == "run"

    def names(self) -> list[str]:
        return [a.name for a in self.analyses]


def run_kind(path: str | Path) -> str:
    """``run`` or ``offpolicy_run``; anything else is refused by name."""
    from critic_landscape.files.ncfile import file_kind

    path = Path(path)
    if not path.is_file():
        raise CriticLandscapeError(f"run file {path} does not exist")
    try:
        kind = file_kind(path, "run file")
    except CriticLandscapeError as exc:
        raise CriticLandscapeError(f"{path} is not a run file: {exc}") from None
    except OSError:
        raise CriticLandscapeError(f"{path} is not a run file (not NetCDF)") from None
    if kind not in RUN_KINDS:
        raise CriticLandscapeError(
            f"{path} is a {kind or 'foreign'} file, not a run file (an ADHDP run from train, or "
            "an off-policy run from CriticRecorder, from-sb3 or the loop recorder)"
        )
    return kind


def check_output_folder(out: str | Path) -> Path:
    """Refuse an output folder that holds something other than a previous explanation."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise CriticLandscapeError(f"--out {out} is a file, not a folder")
    if not out.exists() or not any(out.iterdir()):
        return out
    entries = {p.name for p in out.iterdir()}
    summary = out / "summary.json"
    ours = False
    if summary.is_file():
        try:
            ours = OUTPUT_MARKER in json.loads(summary.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError):
            ours = False
    if not ours or not entries <= OUTPUT_ENTRIES:
        other = sorted(entries - OUTPUT_ENTRIES) or sorted(entries)
        raise CriticLandscapeError(
            f"--out {out} holds something else ({', '.join(other[:5])}): give an empty folder "
            "or a previous explain output"
        )
    return out


def _run_episodes(attrs: dict, kind: str, path: Path) -> tuple[list[int], list[int]]:
    """(every episode of the run, the episodes with the run's own batch)."""
    from critic_landscape.files.ncfile import read_file, values_in

    variables = ["episode"] if kind == "offpolicy_run" else ["episode", "record_episode"]
    if kind == "offpolicy_run":
        variables.append("replay_episode")
    ds = read_file(path, kind, variables)
    episodes = sorted(int(e) for e in values_in(ds, "episode"))
    own = values_in(ds, "replay_episode" if kind == "offpolicy_run" else "record_episode")
    batch = {int(e) for e in own}
    if "recorded_episodes" in attrs:
        batch &= {int(e) for e in json.loads(attrs["recorded_episodes"])}
    return episodes, sorted(batch)


def landmarks_of(
    selection: str, attrs: dict, episodes: list[int], batch: list[int], where: str, adhdp: bool
) -> dict[str, int]:
    """label -> episode of a comma-separated ``selection`` of early, mid, final and episode
    numbers; one the run does not have is refused. Labels of the same episode are merged."""
    tokens = [t.strip() for t in str(selection).split(",") if t.strip()]
    if not tokens:
        raise CriticLandscapeError(f"--episodes {selection!r} names no episode")
    out: dict[str, int] = {}
    for token in tokens:
        if token == "early":
            # ADHDP: the pipeline's first prospective episode; off-policy: the first batch
            ep = PIPELINE_DEFAULTS["early_episode"] if adhdp else None
            ep = ep if ep in episodes else (batch[0] if batch else episodes[0])
        elif token in ("mid", "final"):
            key = f"{token}_episode"
            ep = (
                int(attrs[key])
                if key in attrs
                else (episodes[len(episodes) // 2] if token == "mid" else episodes[-1])
            )
        else:
            try:
                ep = int(token)
            except ValueError:
                raise CriticLandscapeError(
                    f"--episodes: {token!r} is not early, mid, final or an episode number"
                ) from None
        if ep not in episodes:
            raise CriticLandscapeError(
                f"--episodes: {where} has no episode {ep} ({token}; episodes {episodes[0]}..{episodes[-1]})"
            )
        label = token if token in ("early", "mid", "final") else str(ep)
        same = [k for k, v in out.items() if v == ep]
        # one label per episode: final or mid rather than early (a short run's early is its mid)
        if same and (same[0] != "early" or label == "early"):
            continue
        for k in same:
            del out[k]
        out[label] = ep
    return dict(sorted(out.items(), key=lambda kv: kv[1]))


def make_plan(run: str | Path, episodes: str = DEFAULT_EPISODES) -> ExplainPlan:
    """The plan for ``run`` at ``episodes`` (refused by name: not a run file, an episode the
    run does not have)."""
    from critic_landscape.files.ncfile import header_attrs

    run = Path(run)
    kind = run_kind(run)
    attrs = header_attrs(run)
    all_eps, batch = _run_episodes(attrs, kind, run)
    if kind == "offpolicy_run" and "algorithm" not in attrs:
        attrs["algorithm"] = "off-policy"
    landmarks = landmarks_of(episodes, attrs, all_eps, batch, str(run), kind == "run")
    settings = json.loads(attrs["config"]) if "config" in attrs else {}
    model = str(attrs.get("model", settings.get("model", attrs.get("env_id", "?"))))
    plan = ExplainPlan(
        run=run,
        kind=kind,
        system=str(attrs.get("system", attrs.get("env_id", model))),
        model=model,
        seed=int(attrs["seed"]) if "seed" in attrs else None,
        algorithm="ADHDP" if kind == "run" else str(attrs.get("algorithm")).upper(),
        landmarks=landmarks,
        batch_episodes=[e for e in landmarks.values() if e in batch],
    )
    if kind == "run":
        _adhdp_analyses(plan)
    else:
        _offpolicy_analyses(plan, attrs)
    for label, ep in landmarks.items():
        if ep not in batch:
            plan.absent.append(
                (f"own-batch landscapes at episode {ep}" + ("" if label == str(ep) else f" ({label})"),
                 "the run recorded no steps (ADHDP) or replay batch (off-policy) of that episode")
            )  # fmt: skip
    return plan


def _landscape(plan: ExplainPlan, ep: int) -> Analysis:
    return Analysis(
        f"landscape_own_{ep}",
        f"critic landscape, own batch, episode {ep}",
        "critic_landscape.landscape.run_landscape:landscape_data_from_run_file",
        {"run_path": str(plan.run), "projection": PIPELINE_DEFAULTS["projection"], "episode": ep,
         "resolution": DEFAULT_RESOLUTION, "margin": DEFAULT_MARGIN},
        "landscape",
    )  # fmt: skip


def _adhdp_analyses(plan: ExplainPlan) -> None:
    run, eps = str(plan.run), list(plan.landmarks.values())
    projection = PIPELINE_DEFAULTS["projection"]
    add = plan.analyses.append
    add(Analysis("outcome", "outcome (final policy rollout)",
                 "critic_landscape.adhdp.evaluation:evaluate_run_file", {"path": run}, "json"))  # fmt: skip
    for ep in plan.batch_episodes:
        add(_landscape(plan, ep))
    for ep in eps:
        add(Analysis(
            f"landscape_probe_{ep}", f"critic landscape, probe batch, episode {ep}",
            "critic_landscape.comparable.landscapes:comparable_landscape_data",
            {"run_path": run, "projection": projection, "episode": ep, "batch": "probe",
             "probe": "@probe", "scale": "shared", "shared_extent": DEFAULT_SHARED_EXTENT,
             "resolution": PIPELINE_DEFAULTS["comparable_resolution"]},
            "comparable",
        ))  # fmt: skip
    add(Analysis("td_spectrum", "TD spectrum, every episode end, probe batch",
                 "critic_landscape.td_spectrum.spectrum:td_spectrum_data_from_run_file",
                 {"run_path": run, "episode": "all", "probe": "@probe"}, "td_spectrum"))  # fmt: skip
    if plan.batch_episodes:
        add(Analysis("truth_own", "critic against the truth, own batch",
                     "critic_landscape.truth.truth_file:truth_data_from_run_file",
                     {"run_path": run, "episode": list(plan.batch_episodes), "batch": "own"},
                     "truth"))  # fmt: skip
    add(Analysis("truth_probe", "critic against the truth, probe batch",
                 "critic_landscape.truth.truth_file:truth_data_from_run_file",
                 {"run_path": run, "episode": eps, "batch": "probe", "probe": "@probe",
                  "probe_size": PIPELINE_DEFAULTS["truth_probe_size"]}, "truth"))  # fmt: skip
    add(Analysis("closed_loop", "closed loop of the frozen actors",
                 "critic_landscape.closed_loop.closed_loop_file:closed_loop_data_from_run_file",
                 {"run_path": run, "episode": eps,
                  "starts": PIPELINE_DEFAULTS["closed_loop_starts"]}, "closed_loop"))  # fmt: skip
    for ep in plan.batch_episodes:
        add(Analysis(
            f"actor_{ep}", f"actor landscape, episode {ep}",
            "critic_landscape.framework.actor_landscape:actor_landscape_data_from_run_file",
            {"run_path": run, "projection": projection, "episode": ep,
             "resolution": DEFAULT_RESOLUTION, "margin": DEFAULT_MARGIN},
            "actor_landscape",
        ))  # fmt: skip
    plan.absent.append(
        ("the truth on the on-policy pool",
         "it pools the states of the system's other seeds; one run has none (the pipeline's page has it)")
    )  # fmt: skip


def _offpolicy_analyses(plan: ExplainPlan, attrs: dict) -> None:
    run = str(plan.run)
    add = plan.analyses.append
    if "config" in attrs:
        add(Analysis("outcome", "outcome (final policy rollout)",
                     "critic_landscape.sb3.training:evaluate_offpolicy_run_file", {"path": run},
                     "json"))  # fmt: skip
    elif str(attrs.get("env_id", "unknown")) not in ("", "unknown"):
        add(Analysis("outcome", f"outcome (final actor on {attrs['env_id']})",
                     "critic_landscape.sb3.rollout:evaluate_on_env",
                     {"run_path": run, "episodes": 10, "seed": 0}, "json"))  # fmt: skip
    else:
        plan.absent.append(("the outcome", "the run names no environment (env_id) to roll its actor out on"))  # fmt: skip
    for ep in plan.batch_episodes:
        add(_landscape(plan, ep))
    if plan.batch_episodes:
        add(Analysis("td_spectrum", "TD spectrum, every episode with a replay batch",
                     "critic_landscape.td_spectrum.spectrum:td_spectrum_data_from_run_file",
                     {"run_path": run, "episode": "all"}, "td_spectrum"))  # fmt: skip
    for ep in plan.batch_episodes:
        add(Analysis(
            f"actor_{ep}", f"actor landscape, episode {ep}",
            "critic_landscape.framework.offpolicy_actor:offpolicy_actor_landscape_data",
            {"run_path": run, "projection": PIPELINE_DEFAULTS["projection"], "episode": ep,
             "resolution": DEFAULT_RESOLUTION, "seed": 0, "margin": DEFAULT_MARGIN},
            "actor_landscape",
        ))  # fmt: skip
    plan.absent.extend([
        ("probe landscapes", "a probe batch is a system's (cart-pole, spacecraft) seeded rollouts; "
         "an off-policy run's environment has none"),
        ("the critic against the truth", "the page does not run it for an off-policy run yet: "
         "`critic-landscape truth --run R` gives each Q head against the deterministic actor's "
         "truth on the project's own environments (docs/truth.md)"),
        ("the closed loop", "it rolls the ADHDP actor out in the kernel's plant, which cannot be "
         "set to a state of this run's environment"),
    ])  # fmt: skip
