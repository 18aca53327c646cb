"""The AUROC tables: one schema (columns, names, types) and one reader and writer for all.

Three tables hold rows of :func:`~critic_landscape.diagnosis.separation.auroc_test`, one row per
group of runs and landscape index, each its own kind here (:data:`AUROC_TABLES`):

- ``separation``: ``auroc.{csv,md}``, per system x projection x episode
  (:func:`critic_landscape.diagnosis.separation.separation`);
- ``diagnosis``: ``diagnosis.{csv,md}``, per system x index x batch x projection x episode
  (:func:`critic_landscape.diagnosis.index_table.diagnosis_table`);
- ``settings_sweep``: ``settings_sweep_{system}.csv``, per system x batch x projection x
  setting x value, with each index's spread
  (:func:`critic_landscape.diagnosis.settings_sweep.sweep_table`).

Each names its columns from :data:`STATISTICS` (the test's outputs and their types). The
permutation p is ``p_value`` in the test's dict and in ``auroc.csv``, and ``p`` in the two later
tables' files; a table's :attr:`AurocTable.p` says which, so the files keep their bytes.
:func:`auroc_markdown` writes the Markdown of the tables that have one (``auroc.md``,
``diagnosis.md``), each in its declared :class:`MarkdownLayout`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from critic_landscape import CriticLandscapeError
from critic_landscape.analysis.bootstrap import holm
from critic_landscape.files.io import write_csv
from critic_landscape.files.markdown import escape, format_number, interval, markdown_table

#: The outputs of ``auroc_test`` and of the Holm adjustment over a table, with their types:
#: counts of runs, the AUROC and its interval (unit-free, in [0, 1]), the interval's confidence
#: and method, the permutation p (``p_value``), Holm's p and family size, the p's method
#: (exact, randomized), why no test was possible and the interval's caveats.
STATISTICS: dict[str, type] = {
    "n_converged": int,
    "n_failed": int,
    "n_dropped": int,
    "auroc": float,
    "ci_low": float,
    "ci_high": float,
    "confidence": float,
    "ci_method": str,
    "p_value": float,
    "p_holm": float,
    "family_size": int,
    "method": str,
    "reason": str,
    "note": str,
}


@dataclass(frozen=True)
class MarkdownLayout:
    """How :func:`auroc_markdown` lays out an AUROC table.

    intro: the first paragraph, ``{m}`` in it replaced by the size of Holm's family; keys: the
    columns that name a row, shown first; none_tested: the line of a table without a tested
    row; not_tested: the title over the untested rows, counted per ``not_tested_by`` and
    reason; star: mark AUROCs whose Holm p < 0.05; dropped: list the tested rows that left
    undefined values out, with ``undefined_reasons``.
    """

    intro: str
    keys: tuple[str, ...]
    none_tested: str
    not_tested: str
    not_tested_by: tuple[str, ...]
    star: bool = False
    dropped: bool = False


@dataclass(frozen=True)
class AurocTable:
    """The schema of one AUROC table: its file's name, its columns and their types.

    columns: (name, type) in the file's order, type one of str, int, float, bool; markdown:
    its Markdown's layout (None: the table has no Markdown).
    """

    what: str
    columns: tuple[tuple[str, type], ...]
    markdown: MarkdownLayout | None = None

    @property
    def p(self) -> str:
        """The column of the permutation p: ``p`` or ``p_value``."""
        return "p" if "p" in self.names else "p_value"

    @property
    def names(self) -> tuple[str, ...]:
        """The column names, in order."""
        return tuple(name for name, _ in self.columns)

    @property
    def text(self) -> tuple[str, ...]:
        """The text columns: read as text (an episode ``5`` stays ``"5"``), empty as ``""``."""
        return tuple(name for name, kind in self.columns if kind is str)

    def statistics(self, test: Mapping[str, Any]) -> dict[str, Any]:
        """The table's columns of one ``auroc_test`` dict, ``p_value`` under :attr:`p`."""
        renamed = {(self.p if k == "p_value" else k): v for k, v in test.items()}
        return {k: v for k, v in renamed.items() if k in self.names}


def _statistic_columns(*names: str, p: str = "p_value") -> tuple[tuple[str, type], ...]:
    # the statistics' columns, the permutation p named ``p``
    return tuple((p if name == "p_value" else name, STATISTICS[name]) for name in names)


def _text_columns(*names: str) -> tuple[tuple[str, type], ...]:
    return tuple((name, str) for name in names)


_TESTED = ("n_converged", "n_failed", "n_dropped", "auroc", "ci_low", "ci_high", "confidence")
_HOLM = ("ci_method", "p_value", "p_holm", "family_size", "method", "reason", "note")

#: The AUROC tables by kind.
AUROC_TABLES: dict[str, AurocTable] = {
    "separation": AurocTable(
        "auroc table",
        (
            *_text_columns("system", "projection", "episode", "index"),
            *_statistic_columns(*_TESTED, *_HOLM),
        ),
        MarkdownLayout(
            "AUROC of each landscape index between the converged and the failed runs of one "
            "system: the probability that a converged run has the larger index (ties count half; "
            "0.5 = no separation). Interval: stratified bootstrap; `p`: two-sided permutation "
            "test; `p_holm`: Holm-adjusted over the family of all {m} tests in this table (every "
            "system with both outcomes x projection x episode x index). Converged: the frozen "
            "final policy runs the evaluation horizon without failure (docs/statistics.md).",
            keys=("system", "projection", "episode", "index"),
            none_tested="(no system has runs of both outcomes)",
            not_tested="Not tested (no test possible):",
            not_tested_by=("system",),
        ),
    ),
    "diagnosis": AurocTable(
        "diagnosis table",
        (
            *_text_columns("system", "index", "batch", "projection", "episode"),
            *_statistic_columns(*_TESTED, *_HOLM, p="p"),
            ("undefined_reasons", str),
        ),
        MarkdownLayout(
            "AUROC of each landscape index between the converged and the failed runs of one "
            "system, per batch (own: the run's reference episode; matched: its last k steps; "
            "probe: the system's fixed probe transitions) and snapshot. Interval: stratified "
            "bootstrap; `p`: two-sided permutation test; `p_holm`: Holm over all {m} tests of "
            "this table. Converged: the frozen final policy runs the evaluation horizon without "
            'failure (docs/statistics.md, "The diagnosis").',
            keys=("system", "index", "batch", "projection", "episode"),
            none_tested="(no group has runs of both outcomes)",
            not_tested="Not tested:",
            not_tested_by=("system", "batch", "episode"),
            star=True,
            dropped=True,
        ),
    ),
    "settings_sweep": AurocTable(
        "settings-sweep table",
        (
            *_text_columns("system", "batch", "projection", "setting"),
            ("value", float),
            ("is_base", bool),
            ("index", str),
            ("n", int),
            ("n_undefined", int),
            *((name, float) for name in ("median", "q1", "q3")),
            *((name, float) for name in ("median_converged", "median_failed")),
            *_statistic_columns(
                "n_converged", "n_failed", "auroc", "ci_low", "ci_high", "p_value", "reason", p="p"
            ),
        ),
    ),
}


def auroc_schema(kind: str) -> AurocTable:
    """The schema of an AUROC table kind (:data:`AUROC_TABLES`), refusing an unknown one."""
    if kind not in AUROC_TABLES:
        raise CriticLandscapeError(
            f"unknown AUROC table {kind!r} (known: {', '.join(AUROC_TABLES)})"
        )
    return AUROC_TABLES[kind]


def with_holm(table: pd.DataFrame, p: str) -> pd.DataFrame:
    """``table`` with ``p_holm`` (Holm's adjustment of column ``p`` over every row with a finite
    p: one family) and ``family_size`` (that number of tests) added."""
    values = table[p].to_numpy(dtype=float)
    return table.assign(p_holm=holm(values), family_size=int(np.isfinite(values).sum()))


def write_auroc_table(table: pd.DataFrame, path: str | Path, kind: str) -> Path:
    """``table`` as the kind's csv, atomically; a frame not in the kind's columns is refused."""
    schema = auroc_schema(kind)
    if tuple(table.columns) != schema.names:
        raise CriticLandscapeError(
            f"{schema.what}: columns {list(table.columns)} are not {list(schema.names)}"
        )
    return write_csv(table, path)


def read_auroc_table(path: str | Path, kind: str) -> pd.DataFrame:
    """An AUROC table's csv as its builder returned it (text columns as text, empty as "")."""
    schema = auroc_schema(kind)
    try:
        table = pd.read_csv(path, dtype={c: str for c in schema.text})
    except FileNotFoundError:
        raise CriticLandscapeError(f"{schema.what} not found: {path}") from None
    missing = [c for c in schema.names if c not in table.columns]
    if missing:
        raise CriticLandscapeError(f"{path} lacks column(s) {', '.join(missing)}")
    return table.fillna({c: "" for c in schema.text})


def auroc_markdown(table: pd.DataFrame, kind: str) -> str:
    """An AUROC table as GitHub Markdown, in its kind's :class:`MarkdownLayout`: the intro, the
    tested rows, the untested ones counted with their reason (``reason``, else
    ``undefined_reasons`` where the kind has it, else "no finite value"), the tested rows that
    left undefined values out."""
    schema = auroc_schema(kind)
    layout, p = schema.markdown, schema.p
    if layout is None:
        raise CriticLandscapeError(f"the {schema.what} has no Markdown")
    m = int(table["family_size"].iloc[0]) if len(table) else 0
    finite = np.isfinite(table[p].to_numpy(dtype=float))
    rows = []
    for _, r in table[finite].iterrows():
        mark = " *" if layout.star and r["p_holm"] < 0.05 else ""
        rows.append(
            [
                *(r[k] for k in layout.keys),
                r["n_converged"],
                r["n_failed"],
                format_number(r["auroc"]) + mark,
                interval(r["ci_low"], r["ci_high"]),
                format_number(r[p], ".3g"),
                format_number(r["p_holm"], ".3g"),
            ]
        )
    header = [*layout.keys, "converged", "failed", "AUROC", "interval", "p", "p_holm"]
    align = ["---"] * len(layout.keys) + ["---:"] * 3 + ["---"] + ["---:"] * 2
    lines = [layout.intro.format(m=m), ""]
    lines += markdown_table(header, rows, align, empty=layout.none_tested)
    if layout.star:
        lines += ["", "`*`: Holm-adjusted p < 0.05."]
    untested = table[~finite].copy()
    if not untested.empty:
        # one line per group and reason: a system whose runs all fail has identical rows
        fallback = untested["undefined_reasons"] if "undefined_reasons" in untested else ""
        untested["why"] = untested["reason"].where(untested["reason"] != "", fallback)
        untested["why"] = untested["why"].replace("", "no finite value")
        groups = untested.groupby([*layout.not_tested_by, "why"], sort=True)
        counted = [[*key[:-1], len(grp), escape(key[-1])] for key, grp in groups]
        align = ["---"] * len(layout.not_tested_by) + ["---:", "---"]
        lines += ["", layout.not_tested, ""]
        lines += markdown_table([*layout.not_tested_by, "rows", "reason"], counted, align)
    dropped = table[(table["n_dropped"] > 0) & finite]
    if layout.dropped and not dropped.empty:
        rows = [
            [
                *(r[k] for k in ("system", "index", "batch", "episode", "n_dropped")),
                escape(r["undefined_reasons"] or "not finite"),
            ]
            for _, r in dropped.iterrows()
        ]
        header = ["system", "index", "batch", "episode", "left out", "reasons"]
        lines += ["", "Tested rows with undefined values left out:", ""]
        lines += markdown_table(header, rows, ["---"] * 4 + ["---:", "---"])
    return "\n".join(lines) + "\n"
