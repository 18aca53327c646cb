"""The package's Markdown tables: one number formatter and one table writer.

Every ``*_markdown`` writer (the statistics, the diagnosis, Table 1, the actor indices, the TD
warning, the settings reference) formats its cells with :func:`format_number` and lays its
rows out with :func:`markdown_table`. Nothing here imports numpy or pandas: numpy's scalars
are :mod:`numbers` types, and the settings reference is made where no heavy module may load.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Sequence
from typing import Any

from critic_landscape import CriticLandscapeError

#: The text of a missing number (None, NaN, an infinity, pandas' NA) unless a table says other.
MISSING = "n/a"
#: Table 1's scientific range: a non-zero number outside [low, high) is written as ``.3e``.
SCIENTIFIC_RANGE = (1e-3, 1e4)


def format_number(
    value: Any,
    digits: str = ".3f",
    missing: str = MISSING,
    scientific: str | None = None,
) -> str:
    """One cell of a Markdown table.

    A real number (Python or numpy; not an integer or a bool) to the format spec ``digits``;
    with ``scientific`` (a spec such as ``".3e"``) a non-zero one outside
    :data:`SCIENTIFIC_RANGE` to that spec instead. Not finite, None or pandas' NA ->
    ``missing``. A string as it is; an integer, a bool or anything else as ``str``.
    """
    if isinstance(value, str):
        return value
    if value is None or type(value).__name__ in ("NAType", "NaTType"):
        return missing
    if isinstance(value, numbers.Integral) or not isinstance(value, numbers.Real):
        return str(value)  # bools are Integral: "True"
    x = float(value)
    if not math.isfinite(x):
        return missing
    low, high = SCIENTIFIC_RANGE
    if scientific and x != 0 and not low <= abs(x) < high:
        return f"{x:{scientific}}"
    return f"{x:{digits}}"


def interval(low: float, high: float, digits: str = ".3f", missing: str = MISSING) -> str:
    """``[low, high]`` with :func:`format_number`; ``missing`` when ``low`` is not finite
    (an interval that does not exist)."""
    if not math.isfinite(low):
        return missing
    return f"[{format_number(low, digits, missing)}, {format_number(high, digits, missing)}]"


def escape(cell: Any) -> str:
    """A cell's text with its ``|`` escaped, so that it stays one cell."""
    return str(cell).replace("|", "\\|")


def markdown_table(
    header: Sequence[str],
    rows: Iterable[Sequence[Any]],
    align: Sequence[str] | str = "---",
    empty: str | None = None,
) -> list[str]:
    """A GitHub Markdown table's lines: the header, the rule, one line per row.

    header: the column heads; rows: each row's cells (already text, or anything ``str``
    takes: a cell is not formatted here, and a ``|`` in it is the caller's to escape,
    :func:`escape`); align: per column ``"---"`` (left) or ``"---:"`` (right), or one for
    all; empty: the text of the one line a table without rows shows in its first cell
    (None: no line).
    """
    rules = [align] * len(header) if isinstance(align, str) else list(align)
    if len(rules) != len(header):
        raise CriticLandscapeError(f"{len(header)} columns but {len(rules)} alignments")
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(rules) + " |"]
    for row in rows:
        lines.append("| " + " | ".join(str(c) for c in row) + " |")
    if empty is not None and len(lines) == 2:
        lines.append(f"| {empty} |" + " |" * (len(header) - 1))
    return lines
