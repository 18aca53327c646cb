"""The code base stays ruff-clean and formatted (the style the project promises)."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _ruff() -> list[str]:
    exe = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
    if not Path(exe).exists():
        pytest.fail("ruff is part of the test extra but was not found")
    return [exe]


@pytest.mark.parametrize("args", [["check"], ["format", "--check"]])
def test_ruff(args):
    paths = [p for p in ("src", "tests", "benchmarks", "workflow") if (ROOT / p).exists()]
    proc = subprocess.run([*_ruff(), *args, *paths], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


# --- references: self-contained repository, consistent figure numbers ----------------------------

#: What the repository's own text is made of (tests hold their own fixtures and are not searched
#: for references, except where a test says so).
TEXT_ROOTS = ("src", "docs", "workflow", "README.md", "Snakefile", "config.yaml", "benchmarks")
TEXT_SUFFIXES = {".py", ".md", ".rst", ".smk", ".yaml", ".yml", ".txt", ".toml", ".cfg", ""}


def tracked_text_files(roots=TEXT_ROOTS) -> list[Path]:
    """The git-tracked text files under ``roots`` (the working tree's copy of each)."""
    git = shutil.which("git")
    if git is None:
        pytest.skip("git is not installed")
    proc = subprocess.run(
        [git, "ls-files", "-z", "--", *roots], cwd=ROOT, capture_output=True, text=True
    )
    if proc.returncode != 0:
        pytest.skip(f"not a git checkout: {proc.stderr.strip()}")
    files = []
    for name in filter(None, proc.stdout.split("\0")):
        path = ROOT / name
        if path.is_file() and path.suffix in TEXT_SUFFIXES:
            files.append(path)
    assert files, "git ls-files found no text files"
    return files


def files_containing(needles: tuple[str, ...], roots=TEXT_ROOTS) -> dict[str, list[str]]:
    """{relative path: [needle, ...]} of the tracked text files containing any of ``needles``."""
    found = {}
    for path in tracked_text_files(roots):
        text = path.read_text(errors="replace")
        hits = [n for n in needles if n in text]
        if hits:
            found[path.relative_to(ROOT).as_posix()] = hits
    return found


def test_nothing_points_outside_the_repository():
    # the design note lives in the repository (docs/design.md); a clone must be complete
    found = files_containing(("DESIGN.md", "../shared"))
    assert not found, f"references outside the repository (cite docs/design.md): {found}"


def test_docs_design_md_has_the_sections_the_code_cites():
    text = (ROOT / "docs" / "design.md").read_text()
    cited = set()
    for path in tracked_text_files():
        cited |= set(re.findall(r"design\.md section (\d+)", path.read_text(errors="replace")))
    headings = set(re.findall(r"^## (\d+)\.", text, re.M))
    assert cited, "nothing cites docs/design.md by section"
    assert cited <= headings, f"cited sections missing from docs/design.md: {cited - headings}"


FIGURE_6 = re.compile(r"\bfig(?:ure|s)?\.?\s*(?:\d+[a-z]?\s*(?:,|/|and|-)\s*)*6(?![\d])", re.I)


def test_the_pd_baseline_is_paper_figure_5():
    # paper Fig. 5 is the PD baseline, Fig. 6 the spacecraft under ADHDP; a line naming the PD
    # baseline and Fig. 6 without the ADHDP run is a wrong figure number
    wrong = []
    for path in tracked_text_files((*TEXT_ROOTS, "tests")):
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if re.search(r"\bPD\b", line) and FIGURE_6.search(line) and "ADHDP" not in line:
                wrong.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()}")
    assert not wrong, "the PD baseline is paper Fig. 5:\n" + "\n".join(wrong)


ENTRY_HEADING = re.compile(r"^## ([RB]\d+)\. ", re.M)
ENTRY_CITED = re.compile(r"\b[RB][1-9]\d*\b")


def test_results_and_benchmarks_entries_are_in_order_and_every_cited_one_exists():
    # docs/results.md holds R1, R2, ... and docs/benchmarks.md B1, B2, ..., each numbered in
    # order; every entry the repository's text cites must be one of them
    entries: set[str] = set()
    for name, tag in (("results.md", "R"), ("benchmarks.md", "B")):
        ids = ENTRY_HEADING.findall((ROOT / "docs" / name).read_text())
        assert ids == [f"{tag}{i}" for i in range(1, len(ids) + 1)], (name, ids)
        entries |= set(ids)
    unknown, old = {}, []
    for path in tracked_text_files():
        text = path.read_text(errors="replace")
        cited = set(ENTRY_CITED.findall(text)) - entries
        if cited:
            unknown[path.relative_to(ROOT).as_posix()] = sorted(cited)
        if re.search(r"(?<![\w/])(docs/)?measurements\.md", text):
            old.append(path.relative_to(ROOT).as_posix())
    assert not unknown, f"cited entries missing from docs/results.md, docs/benchmarks.md: {unknown}"
    assert not old, f"docs/measurements.md was split into results.md and benchmarks.md: {old}"
