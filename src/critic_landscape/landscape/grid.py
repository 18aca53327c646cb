"""The loss grid: odd resolutions with a node at the centre, half-extents covering the path."""

from __future__ import annotations

from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.settings.checks import finite_real, whole_number
from critic_landscape.settings.grid_defaults import DEFAULT_MARGIN, DEFAULT_RESOLUTION  # noqa: F401

# Shortest grid axis as a fraction of the longest (see grid_half_extents).
DEFAULT_MIN_ASPECT = 0.1


def check_resolution(resolution: Any) -> int:
    """Validate a grid resolution: an odd integer >= 3 (so that the centre is a node)."""
    whole_number(resolution, "resolution", None, what="an odd integer >= 3")
    if resolution < 3 or resolution % 2 == 0:
        raise CriticLandscapeError(f"resolution must be an odd integer >= 3, got {resolution}")
    check_grid_memory(int(resolution))
    return int(resolution)


# float64 (R, R) arrays a grid evaluation holds at once: the loss, the two node coordinate
# arrays, and one per-head or working copy.
GRID_ARRAYS = 4


def machine_memory() -> int:
    """Physical memory of the machine [bytes] (0 if the OS does not say)."""
    import os

    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 0


def check_grid_memory(resolution: int) -> None:
    """Refuse, before any work, a grid whose arrays would not fit in the machine's memory,
    naming the memory it would need."""
    need = GRID_ARRAYS * 8 * int(resolution) ** 2
    have = machine_memory()
    if have and need > have:
        raise CriticLandscapeError(
            f"a {resolution} x {resolution} grid needs about {need / 1e9:,.1f} GB "
            f"({GRID_ARRAYS} float64 arrays of {resolution}^2 nodes), more than this machine's "
            f"{have / 1e9:.1f} GB: use a smaller --resolution"
        )


def symmetric_axis(half_extent: float, resolution: int) -> np.ndarray:
    """``resolution`` nodes from -half_extent to +half_extent, exactly antisymmetric, 0 in the middle."""
    resolution = check_resolution(resolution)
    axis = half_extent * np.linspace(-1.0, 1.0, resolution)
    axis = 0.5 * (axis - axis[::-1])
    axis[resolution // 2] = 0.0
    return axis


def grid_half_extents(
    path_alpha: np.ndarray,
    path_beta: np.ndarray,
    margin: float = DEFAULT_MARGIN,
    fallback: float = 1.0,
    min_aspect: float = DEFAULT_MIN_ASPECT,
) -> tuple[float, float]:
    """Half-extent per axis: (1 + margin) x max |path coordinate| (the centre counts as 0).

    The shorter axis is raised to at least ``min_aspect`` x the longer one: a path along one
    direction (a diverging run's PCA has explained variance 1.0 and 1e-9) would otherwise give
    a sliver of a grid whose short axis resolves nothing. With no extent at all (a single
    episode), ``fallback`` is used for both axes.
    """
    a = np.asarray(path_alpha, dtype=np.float64)
    b = np.asarray(path_beta, dtype=np.float64)
    ha = float(np.max(np.abs(a[np.isfinite(a)]), initial=0.0)) * (1.0 + margin)
    hb = float(np.max(np.abs(b[np.isfinite(b)]), initial=0.0)) * (1.0 + margin)
    if ha == 0.0 and hb == 0.0:
        return float(fallback), float(fallback)
    floor = min_aspect * max(ha, hb)
    return max(ha, floor), max(hb, floor)


def check_margin(margin: Any) -> float:
    """Validate a grid margin: a finite non-negative fraction of the path's extent."""
    return finite_real(margin, "margin", minimum=0)
