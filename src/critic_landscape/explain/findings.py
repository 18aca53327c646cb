"""What the within-configuration study found each measurement to mean: its generated table
``results/forecast/findings.csv`` (columns configuration, landmark, candidate, gain, gain_low,
gain_high, label; a ``system`` column, if present, is matched too), looked up by the run's
system, the landmark episode and the measurement's id. Nothing here is typed by hand: a
configuration the table lacks is said to be uncovered.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from critic_landscape import CriticLandscapeError
from critic_landscape.explain.measures import number

REQUIRED = ("configuration", "landmark", "candidate", "gain", "gain_low", "gain_high", "label")
# the study's candidate (critic_landscape.forecast.schema) of each measurement of the page that
# it tests: its truth candidates are on the on-policy pool, its landscape candidates on the
# random plane (the page's landscapes are on the PCA plane: no study row)
STUDY_CANDIDATES = {
    "td_feature_spectral_abscissa": "td_feature_abscissa",
    "td_relative_abscissa": "td_relative_abscissa",
    "td_step_spectral_radius": "td_step_radius",
    "truth_onpolicy_spearman": "truth_spearman",
    "truth_onpolicy_rmse_relative": "truth_rel_rmse",
    "truth_onpolicy_actor_agreement": "truth_direction_agreement",
    "truth_onpolicy_signal_cosine": "truth_gradient_cosine",
    "closed_loop_roa_share": "roa_share",
    "closed_loop_spectral_radius": "closed_loop_radius",
}
NOT_COVERED = "the study did not cover this configuration"
NOT_TESTED = "the study did not test this measurement at these episodes"


def read_findings(path: str | Path | None) -> list[dict[str, Any]]:
    """The rows of the findings CSV (none without a path); a file without the columns is
    refused by name."""
    if path is None:
        return []
    path = Path(path)
    if not path.is_file():
        raise CriticLandscapeError(f"--findings {path} does not exist")
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in REQUIRED if c not in (reader.fieldnames or [])]
        if missing:
            raise CriticLandscapeError(f"--findings {path} lacks the columns {missing} (needs {list(REQUIRED)})")  # fmt: skip
        return list(reader)


def finding(rows: list[dict[str, Any]], system: str, candidate: str,
            episodes: list[int]) -> dict[str, Any]:  # fmt: skip
    """What the study says of ``candidate`` in ``system`` at ``episodes``: ``{"covered",
    "text", "rows": [{landmark, gain, gain_low, gain_high, label}]}``. ``candidate`` is the
    page's measurement id, or the study's own candidate name."""
    mine = [r for r in rows if system in (r.get("configuration"), r.get("system"))]
    if not mine:
        return {"covered": False, "text": NOT_COVERED, "rows": []}
    candidate = STUDY_CANDIDATES.get(candidate, candidate)
    found = []
    for r in mine:
        try:
            landmark = int(float(r["landmark"]))
        except ValueError:
            continue
        if r["candidate"] == candidate and landmark in episodes:
            found.append({"landmark": landmark, "gain": number(r["gain"]),
                          "gain_low": number(r["gain_low"]), "gain_high": number(r["gain_high"]),
                          "label": r["label"]})  # fmt: skip
    found.sort(key=lambda f: f["landmark"])
    return {"covered": True, "text": NOT_TESTED if not found else "", "rows": found}
