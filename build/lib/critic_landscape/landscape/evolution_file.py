"""Reading an evolution file: the variables it must hold, opening it checked, finding a snapshot.

Read-only and light (numpy, xarray, :mod:`critic_landscape.io`): the evolution step
(:mod:`critic_landscape.landscape.evolution`) writes the file, and the figures
(:mod:`critic_landscape.figures.evolution`) read it through this module without loading any
landscape engine. The file's layout is in docs/evolution_curvature.md.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import xarray as xr

from critic_landscape import CriticLandscapeError
from critic_landscape.contracts import EVOLUTION_REQUIRED
from critic_landscape.io import open_checked


def open_evolution(path: str | Path) -> xr.Dataset:
    """Open an evolution file written by ``landscape.evolution.write_evolution``, checked."""
    return open_checked(path, kind="evolution", required=EVOLUTION_REQUIRED, what="evolution file")


def snapshot_index(evo: xr.Dataset, episode: Any) -> int:
    """Position (0-based) along ``snapshot`` of the snapshot of ``episode``; raises if none."""
    eps = [int(e) for e in evo["snapshot_episode"].values]
    try:
        ep = int(episode)
    except (TypeError, ValueError):
        raise CriticLandscapeError(f"episode must be an integer, got {episode!r}") from None
    if ep not in eps:
        raise CriticLandscapeError(f"episode {ep} is not a snapshot (snapshots: {eps})")
    return eps.index(ep)
