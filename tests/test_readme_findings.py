"""README's findings quote the record: every number in its "What it found" section appears in
docs/results.md or docs/benchmarks.md, where each measured figure lives once with its command
(the landmark study's numbers come from its generated results/forecast/findings.md and are
recorded there)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NUMBER = re.compile(r"(?<![\w.])-?\d+(?:[.,]\d+)*")


def findings_section(readme: str) -> str:
    start = readme.index("## What it found")
    return readme[start : readme.index("\n## ", start + 1)]


def test_every_number_in_the_readme_findings_is_on_record():
    section = findings_section((ROOT / "README.md").read_text())
    record = "".join((ROOT / "docs" / name).read_text() for name in ("results.md", "benchmarks.md"))
    on_record = set(NUMBER.findall(record))
    numbers = NUMBER.findall(section)
    assert len(numbers) >= 20  # the section is found, and it holds the findings
    missing = sorted({n for n in numbers if n not in on_record})
    assert not missing, f"README findings quote numbers that no record holds: {missing}"


def test_the_check_catches_a_number_off_record():
    section = "## What it found\n- a made-up AUROC of 0.123456 here\n## Next\n"
    numbers = NUMBER.findall(findings_section(section))
    assert numbers == ["0.123456"]
