"""The screen of docs/forecast_protocol.md section 1: does a candidate configuration's outcome mix?

Seeds 1000-1019 of each configuration are trained and evaluated (config/forecast_screen.yaml). A
configuration enters the study if its rarer outcome has at least :data:`MIN_RARER` of the 20;
otherwise it is reported as "not studied: outcomes do not mix (k of 20)". Each outcome split is
counted: diverged (the evaluation record's ``diverged``, the run file's copied) and failed
(``analysis.representatives.run_outcome``: the frozen final policy failed its evaluation, or the
run diverged).

    python -m critic_landscape.analysis.screen results/evaluation
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from critic_landscape.analysis.representatives import run_outcome

MIN_RARER = 4


def screen_table(records: Iterable[Mapping[str, Any]]) -> pd.DataFrame:
    """One row per system of the evaluation ``records`` (their ``system``, ``seed``,
    ``diverged``, ``failed``): runs, diverged, failed, the rarer count of each split, and the
    verdict ("enters the study: <split> mixes" or "not studied: outcomes do not mix (k of n)")."""
    rows = pd.DataFrame(
        {
            "system": r["system"],
            "seed": int(r["seed"]),
            "diverged": bool(r.get("diverged")),
            "failed": run_outcome(r) == "failed",
        }
        for r in records
    )
    out = []
    for system, runs in rows.groupby("system", sort=False):
        n = len(runs)
        counts = {split: int(runs[split].sum()) for split in ("diverged", "failed")}
        rarer = {split: min(k, n - k) for split, k in counts.items()}
        mixing = [split for split, k in rarer.items() if k >= MIN_RARER]
        best = max(rarer.values())
        verdict = (
            f"enters the study: {' and '.join(mixing)} mixes"
            if mixing
            else f"not studied: outcomes do not mix ({best} of {n})"
        )
        out.append(
            {
                "system": system,
                "runs": n,
                "seeds": f"{runs['seed'].min()}-{runs['seed'].max()}",
                "diverged": counts["diverged"],
                "failed": counts["failed"],
                "rarer_diverged": rarer["diverged"],
                "rarer_failed": rarer["failed"],
                "verdict": verdict,
            }
        )
    return pd.DataFrame(out)


def read_records(folder: str | Path) -> list[dict[str, Any]]:
    """Every ``{system}/seed{seed}.json`` evaluation record under ``folder``."""
    return [json.loads(p.read_text()) for p in sorted(Path(folder).glob("*/seed*.json"))]


def main(argv: list[str] | None = None) -> None:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        raise SystemExit("usage: python -m critic_landscape.analysis.screen results/evaluation")
    print(screen_table(read_records(args[0])).to_markdown(index=False))


if __name__ == "__main__":
    main()
