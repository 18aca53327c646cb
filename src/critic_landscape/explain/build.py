"""The explanation of one run: its analyses' files -> summary.json and index.html.

:func:`explain_run` is the command's whole job (plan, analyses, page); :func:`write_explanation`
makes the page from files that exist already (the pipeline's rule explain, which hands the
representative run's files and PNGs over and recomputes nothing).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import __version__
from critic_landscape.explain.captions import caption, fmt
from critic_landscape.explain.figures import draw_figures
from critic_landscape.explain.findings import finding, read_findings
from critic_landscape.explain.measures import measurements, number, outcome
from critic_landscape.explain.plan import (
    DEFAULT_EPISODES,
    OUTPUT_MARKER,
    ExplainPlan,
    check_output_folder,
    make_plan,
)


def outcome_text(plan: ExplainPlan, result: Mapping[str, Any] | None) -> str:
    """The outcome in words, from the evaluation record's numbers."""
    if result is None:
        return "not evaluated: " + dict(plan.absent).get("the outcome", "no evaluation")
    if result.get("verdict") is None:
        return (
            f"the final actor's mean return on {result['env_id']} was {fmt(result['mean_return'])} "
            f"(± {fmt(result['std_return'])}) over {result['episodes']} episodes"
        )
    text = f"{result['verdict']}: normalized cost J~_H {fmt(result['normalized_cost'])}"
    if "steps" in result and "horizon" in result:
        text += f", the final policy ran {result['steps']} of {result['horizon']} steps"
    if result["diverged"]:
        text += "; the training diverged"
    return text


def _run_series(plan: ExplainPlan) -> dict[str, Any]:
    from critic_landscape.files.ncfile import read_file, values_in

    returns = [] if plan.adhdp else ["episode_return"]
    ds = read_file(plan.run, plan.kind, ["episode", "episode_length", *returns])
    out = {
        "episodes": [int(e) for e in values_in(ds, "episode")],
        "episode_lengths": [int(n) for n in values_in(ds, "episode_length")],
    }
    if returns and "episode_return" in ds.variables:
        out["episode_returns"] = [number(r) for r in values_in(ds, "episode_return")]
    return out


def _td_positive(files: Mapping[str, Path]) -> list[int] | None:
    """[episode ends with a positive spectral abscissa, episode ends] of the TD spectrum."""
    if "td_spectrum" not in files:
        return None
    from critic_landscape.files.io import open_file

    with open_file(files["td_spectrum"], "td_spectrum") as ds:
        a = ds["spectral_abscissa"].values
    finite = np.isfinite(a)
    return [int(np.sum(a[finite] > 0)), int(finite.sum())]


ONPOLICY_ABSENT = "the truth on the on-policy pool"
NOT_MADE = "the workflow's config does not make it"
TD_UNDRAWN = (
    "an off-policy spectrum file holds no critic weight norm or loss, which the figure draws "
    "beside the spectrum; its numbers are in the verdict table"
)


def absent_sections(plan: ExplainPlan, files: Mapping[str, Path]) -> list[tuple[str, str]]:
    """(section, why) of what the page lacks: the plan's absent sections (but the on-policy
    truth where a pipeline's file has it) and any planned analysis without its file."""
    out = [(s, w) for s, w in plan.absent if s != "the outcome"]
    if "truth_onpolicy" in files:
        out = [(s, w) for s, w in out if s != ONPOLICY_ABSENT]
    return out + [(a.title, NOT_MADE) for a in plan.analyses if a.name not in files]


def by_episode(plan: ExplainPlan, named: Mapping[str, str | Path]) -> dict[str, Path]:
    """``named`` (the pipeline's names, ending in an episode as its wildcard spells it: final,
    mid, 4) renamed to the plan's (ending in the episode number); files of episodes the page
    does not show are left out."""
    from critic_landscape.files.ncfile import header_attrs

    attrs = header_attrs(plan.run)
    shown = set(plan.landmarks.values())
    out = {}
    for name, path in named.items():
        stem, _, token = name.rpartition("_")
        if stem in ("landscape_own", "landscape_probe", "actor"):
            ep = int(attrs[f"{token}_episode"]) if token in ("mid", "final") else int(token)
            if ep not in shown:
                continue
            name = f"{stem}_{ep}"
        out[name] = Path(path)
    return out


def _relative(path: str | Path, folder: str | Path | None) -> str:
    return str(path) if folder is None else os.path.relpath(path, folder)


def summary_of(plan: ExplainPlan, files: Mapping[str, Path], findings: str | Path | None = None,
               out: str | Path | None = None) -> dict[str, Any]:  # fmt: skip
    """Everything the page shows, as JSON-ready numbers and text."""
    rows = read_findings(findings)
    eps = list(plan.landmarks.values())
    measured = measurements(plan, files)
    for m in measured:
        m["finding"] = finding(rows, plan.system, m["id"], eps)
    result = outcome(plan, files)
    return {
        OUTPUT_MARKER: __version__,
        "run": {
            "file": plan.run.name,
            "kind": plan.kind,
            "system": plan.system,
            "model": plan.model,
            "algorithm": plan.algorithm,
            "seed": plan.seed,
            **_run_series(plan),
        },  # fmt: skip
        "landmarks": dict(plan.landmarks),
        "outcome": result,
        "outcome_text": outcome_text(plan, result),
        "measurements": measured,
        "td_positive_episodes": _td_positive(files),
        "absent": [{"section": s, "why": w} for s, w in absent_sections(plan, files)],
        "findings_file": None if findings is None else str(findings),
        # each file the numbers come from, relative to the page's folder
        "analyses": {name: _relative(path, out) for name, path in files.items()},
    }


def write_explanation(plan: ExplainPlan, files: Mapping[str, Path], out: str | Path,
                      findings: str | Path | None = None,
                      drawn: Mapping[str, Path] | None = None) -> dict[str, Any]:  # fmt: skip
    """Write ``out``/summary.json and ``out``/index.html from the analyses' ``files``
    (name -> path); ``drawn`` (figure name -> PNG) are embedded as they are. Returns the
    summary."""
    from critic_landscape.explain.page import page_html
    from critic_landscape.files.io import write_json, write_text

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = summary_of(plan, files, findings, out)
    verdict = (summary["outcome"] or {}).get("verdict")
    pngs = draw_figures(plan, files, verdict, drawn)
    if "td_spectrum" in files and "td_spectrum" not in pngs:
        summary["absent"].append({"section": "the TD spectrum figure", "why": TD_UNDRAWN})
    summary["figures"] = [{"name": n, "caption": caption(n, summary)} for n in pngs]
    write_json(summary, out / "summary.json")
    write_text(page_html(summary, pngs), out / "index.html")
    return summary


def explain_run(run: str | Path, out: str | Path, jobs: int = 1,
                episodes: str = DEFAULT_EPISODES, findings: str | Path | None = None,
                quiet: bool = False) -> dict[str, Any]:  # fmt: skip
    """``critic-landscape explain``: refuse bad input by name, run the analyses that apply into
    ``out``/data, write the page and the summary."""
    from critic_landscape import CriticLandscapeError
    from critic_landscape.explain.analyses import run_analyses

    out = check_output_folder(out)
    if jobs < 1:
        raise CriticLandscapeError(f"--jobs must be >= 1, got {jobs}")
    read_findings(findings)  # refused before any work
    plan = make_plan(run, episodes)
    data = out / "data"
    if data.exists():
        shutil.rmtree(data)  # a previous explanation's files
    files = run_analyses(plan, data, jobs, quiet)
    return write_explanation(plan, files, out, findings)


def pipeline_explanation(run: str | Path, files: Mapping[str, str | Path],
                         drawn: Mapping[str, str | Path], out: str | Path, episodes: str,
                         findings: str | Path | None = None) -> dict[str, Any]:  # fmt: skip
    """The rule explain's page: the representative run's ``files`` and PNGs ``drawn`` (both by
    the pipeline's names, :meth:`critic_landscape.settings.plan.Plan.explain_inputs`), nothing
    recomputed."""
    plan = make_plan(run, episodes)
    return write_explanation(plan, by_episode(plan, files), out, findings, by_episode(plan, drawn))
