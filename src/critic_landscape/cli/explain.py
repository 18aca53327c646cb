"""The ``critic-landscape explain`` subcommand: one run explained as a page
(:mod:`critic_landscape.explain`); :func:`add_explain_command` adds it to the parser."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path


def cmd_explain(args: argparse.Namespace) -> int:
    from critic_landscape.explain.build import explain_run

    quiet = args.quiet or bool(os.environ.get("CRITIC_LANDSCAPE_QUIET"))
    summary = explain_run(args.run, args.out, args.jobs, args.episodes, args.findings, quiet)
    print(json.dumps({"out": str(args.out / "index.html"), "summary": str(args.out / "summary.json"),
                      "outcome": summary["outcome_text"], "figures": len(summary["figures"]),
                      "absent": [a["section"] for a in summary["absent"]]}))  # fmt: skip
    return 0


def add_explain_command(sub: argparse._SubParsersAction) -> None:
    """Add ``explain`` to the subcommands ``sub``."""
    from critic_landscape.explain.plan import DEFAULT_EPISODES

    ex = sub.add_parser(
        "explain",
        help="one run explained as a page for a browser: its outcome, landscapes, TD spectrum, "
        "the truth and closed loop, with what the study found each number to mean",
    )
    ex.add_argument("--run", required=True, type=Path, help="ADHDP or off-policy run file (.nc)")
    ex.add_argument("--out", required=True, type=Path, help="folder for index.html, summary.json and data/")  # fmt: skip
    ex.add_argument("--jobs", type=int, default=1, help="analyses run at once, in processes (1)")
    ex.add_argument("--episodes", default=DEFAULT_EPISODES,
                    help=f"landmark episodes: early, mid, final or numbers, comma-separated ({DEFAULT_EPISODES})")  # fmt: skip
    ex.add_argument("--findings", type=Path, default=None,
                    help="the landmark study's findings table (results/forecast/findings.csv)")  # fmt: skip
    ex.add_argument("--quiet", action="store_true", help="no progress lines")
    ex.set_defaults(func=cmd_explain)
