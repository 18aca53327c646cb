"""Compare two pipeline runs' outputs: which files are byte-identical, and by how much the rest differ.

For the tables (``results/tables``, ``results/stats``), the per-job JSON files (``results/evaluation``,
``results/indices``, ``results/representative``) and the curvature reports: byte-identical or
not; for JSON files that differ, the largest relative difference of any number in them (and
whether anything but numbers differs). Used to check that a change of code leaves the results
as they were.

    python benchmarks/compare_outputs.py BEFORE/results AFTER/results
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

FOLDERS = ("tables", "stats", "evaluation", "indices", "representative", "curvature")
SUFFIXES = (".json", ".csv", ".md", ".tex")


def numbers(a, b, path: str = "") -> tuple[float, list[str]]:
    """Largest relative difference of paired numbers in two JSON values, and non-number diffs."""
    if isinstance(a, dict) and isinstance(b, dict):
        worst, other = 0.0, []
        if set(a) != set(b):
            other.append(f"{path}: keys {sorted(set(a) ^ set(b))}")
        for k in set(a) & set(b):
            w, o = numbers(a[k], b[k], f"{path}.{k}")
            worst, other = max(worst, w), other + o
        return worst, other
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        worst, other = 0.0, []
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            w, o = numbers(x, y, f"{path}[{i}]")
            worst, other = max(worst, w), other + o
        return worst, other
    num = (int, float)
    if isinstance(a, num) and isinstance(b, num) and not isinstance(a, bool):
        if a == b:
            return 0.0, []
        scale = max(abs(a), abs(b))
        return (abs(a - b) / scale if scale and math.isfinite(scale) else math.inf), []
    return (0.0, []) if a == b else (0.0, [f"{path}: {a!r} != {b!r}"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    args = parser.parse_args()
    for folder in FOLDERS:
        files = sorted(
            p.relative_to(args.before)
            for p in (args.before / folder).rglob("*")
            if p.suffix in SUFFIXES
        )
        if not files:
            continue
        same, missing, differ = 0, [], []
        worst = 0.0
        for rel in files:
            a, b = args.before / rel, args.after / rel
            if not b.exists():
                missing.append(str(rel))
            elif a.read_bytes() == b.read_bytes():
                same += 1
            else:
                note = ""
                if rel.suffix == ".json":
                    w, other = numbers(json.loads(a.read_text()), json.loads(b.read_text()))
                    worst = max(worst, w)
                    note = f"max rel diff {w:.1e}" + (f"; {other[:3]}" if other else "")
                differ.append(f"{rel} {note}")
        print(f"{folder}: {len(files)} files, {same} byte-identical, {len(differ)} differ, "
              f"{len(missing)} missing" + (f"; largest relative difference {worst:.1e}" if differ else ""))  # fmt: skip
        for line in differ[:8] + missing[:3]:
            print(f"  {line}")


if __name__ == "__main__":
    main()
