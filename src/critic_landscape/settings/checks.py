"""The recurring checks of a value: a whole number, a finite real number, a known name, and the
non-finite numbers inside a nested value. Each refuses by name, with a CriticLandscapeError whose
message says what the value must be and what it was."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError


def whole_phrase(minimum: int | None) -> str:
    """What a whole number at least ``minimum`` is called in a message."""
    if minimum is None:
        return "an integer"
    if minimum == 0:
        return "a non-negative integer"
    if minimum == 1:
        return "a positive integer"
    return f"an integer >= {minimum}"


def whole_number(
    value: Any,
    name: str,
    minimum: int | None = 0,
    *,
    maximum: int | None = None,
    integral_floats: bool = False,
    what: str | None = None,
    why: str = "",
) -> int:
    """``value`` as an int in [minimum, maximum] (None: unbounded), or an error naming ``name``.

    A bool is refused (YAML reads ``yes`` as True, and True < 2 is an int in Python); numpy
    integers pass. ``integral_floats``: a float with a whole value (``5.0``) passes too.
    ``what`` replaces the message's description of the value, ``why`` is appended to it.
    """
    whole = isinstance(value, (int, np.integer)) or (
        integral_floats
        and isinstance(value, (float, np.floating))
        and math.isfinite(value)
        and float(value).is_integer()
    )
    if (
        isinstance(value, bool)
        or not whole
        or (minimum is not None and value < minimum)
        or (maximum is not None and value > maximum)
    ):
        raise CriticLandscapeError(
            f"{name} must be {what or whole_phrase(minimum)}, got {value!r}{why}"
        )
    return int(value)


def real_phrase(minimum: float | None, above: float | None) -> str:
    """What a finite number at least ``minimum`` (or above ``above``) is called in a message."""
    if above == 0:
        return "a positive number"
    if minimum == 0:
        return "a non-negative number"
    if above is not None:
        return f"a number > {above}"
    if minimum is not None:
        return f"a number >= {minimum}"
    return "a finite number"


def finite_real(
    value: Any,
    name: str,
    *,
    minimum: float | None = None,
    above: float | None = None,
    maximum: float | None = None,
    strict: bool = False,
    what: str | None = None,
) -> float:
    """``value`` as a finite float, at least ``minimum``, above ``above`` and at most ``maximum``
    (None: unbounded), or an error naming ``name``.

    ``strict``: only numbers pass (no bool, no string); otherwise anything ``float()`` reads
    does (``"0.3"`` from a command line).
    """
    message = f"{name} must be {what or real_phrase(minimum, above)}, got {value!r}"
    if strict and (isinstance(value, bool) or not isinstance(value, (int, float, np.number))):
        raise CriticLandscapeError(message)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise CriticLandscapeError(message) from None
    if (
        not math.isfinite(v)
        or (minimum is not None and v < minimum)
        or (above is not None and v <= above)
        or (maximum is not None and v > maximum)
    ):
        raise CriticLandscapeError(message)
    return v


def known_name(value: Any, known: Iterable[Any], what: str, where: str = "") -> Any:
    """``value`` if it is one of ``known``, else ``unknown {what} {value!r} (known: ...)``,
    prefixed by ``where``."""
    known = list(known)
    try:
        ok = value in known
    except (TypeError, ValueError):  # an array, say
        ok = False
    if not ok:
        prefix = f"{where}: " if where else ""
        raise CriticLandscapeError(
            f"{prefix}unknown {what} {value!r} (known: {', '.join(map(str, known))})"
        )
    return value


def non_finite_numbers(value: Any, key: str = "") -> list[tuple[str, float]]:
    """(key, value) of every NaN or infinite number in a JSON-like value: mapping keys dotted,
    list items indexed (``a.b[2]``)."""
    if isinstance(value, float) and not math.isfinite(value):
        return [(key, value)]
    if isinstance(value, dict):
        items = ((f"{key}.{k}" if key else str(k), v) for k, v in value.items())
    elif isinstance(value, (list, tuple)):
        items = ((f"{key}[{i}]", v) for i, v in enumerate(value))
    else:
        return []
    return [found for k, v in items for found in non_finite_numbers(v, k)]
