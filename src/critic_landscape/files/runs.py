"""The one reader of run files (kind ``run``, rule train) and their record files (kind
``record``, rule record), and what every step asks of a run: an episode, its weights, gamma.

:func:`read_run` reads with netCDF4 alone (:class:`~critic_landscape.files.ncfile.NcData`, no
xarray: the landscape, trajectory, state-TD and evaluation jobs), :func:`open_run` gives the
same file as an :class:`xarray.Dataset` (the trainer's record replay, the figures). Both check
the run contract (:data:`~critic_landscape.files.contracts.RUN_REQUIRED`) and merge record files
by one rule (:func:`critic_landscape.adhdp.record_merge.merge_records`).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.adhdp.record_merge import merge_records
from critic_landscape.files.contracts import RECORD_VARIABLES, RUN_REQUIRED, spec_from_attrs
from critic_landscape.files.io import json_attr, open_checked
from critic_landscape.files.ncfile import NcData, read_nc, values_in

if TYPE_CHECKING:
    import xarray as xr

# What a landscape reads of a run file: the weights per episode and the recorded steps.
RUN_LANDSCAPE_VARIABLES = ("episode", "critic_weights", *RECORD_VARIABLES)


def read_run(
    run_path: str | Path,
    records: Sequence[str | Path] = (),
    variables: Iterable[str] | None = RUN_LANDSCAPE_VARIABLES,
    required: Iterable[str] = RUN_REQUIRED,
) -> NcData:
    """A run file's ``variables`` (None: every one) and its coordinates, read in one pass and
    checked (kind ``run`` with ``required``), with the record files' episodes merged in.

    records: record files (:func:`critic_landscape.adhdp.training.record_episodes`); their
    episodes are added to the run's ``record_*`` variables (read for the merge).
    """
    wanted = None if variables is None else tuple(dict.fromkeys(variables))
    if records and wanted is not None:
        wanted = (*wanted, *(n for n in RECORD_VARIABLES if n not in wanted))
    ds = read_nc(run_path, kind="run", required=required, what="run file", variables=wanted)
    if records:
        parts = []
        for path in records:
            rec = read_nc(path, kind="record", required=RECORD_VARIABLES, what="record file")
            parts.append(({n: rec[n] for n in RECORD_VARIABLES}, rec.attrs))
        merged, have = merge_records({n: ds[n] for n in RECORD_VARIABLES}, ds.attrs, parts)
        if merged is not None:
            for name in RECORD_VARIABLES:
                var = ds.variables[name]
                ds.add(name, var.dims, merged[name], var.attrs)
            ds.attrs["recorded_episodes"] = json.dumps(have)
    return ds


def open_records(path: str | Path) -> xr.Dataset:
    """Open a record file of :func:`critic_landscape.adhdp.training.write_records`, checked."""
    return open_checked(path, kind="record", required=("record_episode",), what="record file")


def with_records(run: xr.Dataset, records: Sequence[xr.Dataset]) -> xr.Dataset:
    """The run with the recorded episodes of ``records`` (record datasets) added.

    The rule is :func:`critic_landscape.adhdp.record_merge.merge_records`'s; ``recorded_episodes``
    lists the union.
    """
    merged, have = merge_records(
        {n: run[n].values for n in RECORD_VARIABLES},
        run.attrs,
        [({n: rec[n].values for n in RECORD_VARIABLES}, rec.attrs) for rec in records],
    )
    if merged is None:
        return run
    out = run.drop_vars(list(RECORD_VARIABLES)).assign(
        {n: (run[n].dims, merged[n], run[n].attrs) for n in RECORD_VARIABLES}
    )
    out.attrs["recorded_episodes"] = json.dumps(have)
    return out


def open_run(path: str | Path, records: Sequence[str | Path] = ()) -> xr.Dataset:
    """A run file as an :class:`xarray.Dataset`, checked to be one with every contract
    variable, with the episodes of the record files ``records`` merged in."""
    run = open_checked(path, kind="run", required=RUN_REQUIRED, what="run file")
    return with_records(run, [open_records(p) for p in records]) if records else run


# --- what every step asks of a run -----------------------------------------------------------


def episode_number(ds: NcData | xr.Dataset, episode: Any, where: str = "run file") -> int:
    """``final`` or ``mid`` (the run's attributes), an int or a numeric string, as a number."""
    if isinstance(episode, str) and episode in ("final", "mid"):
        key = f"{episode}_episode"
        if key not in ds.attrs:
            raise CriticLandscapeError(f"{where}: attribute {key!r} missing")
        ep = int(ds.attrs[key])
    else:
        try:
            ep = (
                int(str(episode).strip())
                if not isinstance(episode, (int, np.integer))
                else int(episode)
            )
        except ValueError:
            raise CriticLandscapeError(
                f"episode must be 'final', 'mid' or an integer, got {episode!r}"
            ) from None
        if isinstance(episode, bool):
            raise CriticLandscapeError(
                f"episode must be 'final', 'mid' or an integer, got {episode!r}"
            )
    return ep


def resolve_episode(ds: NcData | xr.Dataset, episode: Any, where: str = "run file") -> int:
    """Turn ``final``, ``mid``, an int or a numeric string into a recorded episode number."""
    ep = episode_number(ds, episode, where)
    recorded = json_attr(ds, "recorded_episodes") if "recorded_episodes" in ds.attrs else None
    rec_eps = np.unique(values_in(ds, "record_episode"))
    if ep not in set(values_in(ds, "episode").tolist()):
        raise CriticLandscapeError(
            f"{where}: episode {ep} is not in the run (episodes 1..{int(values_in(ds, 'episode').max())})"
        )
    if ep not in set(rec_eps.tolist()) or (recorded is not None and ep not in recorded):
        shown = recorded if recorded is not None else rec_eps.tolist()
        raise CriticLandscapeError(
            f"{where}: episode {ep} was not recorded (recorded episodes: {shown})"
        )
    return ep


def episode_weights(
    ds: NcData | xr.Dataset, name: str, ep: int, where: str = "run file"
) -> tuple[MLPSpec, np.ndarray, np.ndarray]:
    """(spec, every episode's flat weights (E, P), episode ``ep``'s row) of the run's ``name``
    network ("critic" or "actor"), checked: the shape against its spec and the row finite (a
    diverged run's weights are refused by name)."""
    spec = spec_from_attrs(ds.attrs, f"{name}_spec", where)
    episodes = values_in(ds, "episode")
    w = values_in(ds, f"{name}_weights", ("episode", ...))
    w = w.astype(np.float64)
    if w.ndim != 2 or w.shape != (episodes.size, spec.n_params):
        raise CriticLandscapeError(
            f"{where}: {name}_weights has shape {w.shape}, {name}_spec needs (episodes, {spec.n_params})"
        )
    row = w[int(np.flatnonzero(episodes == ep)[0])]
    if not np.all(np.isfinite(row)):
        raise CriticLandscapeError(
            f"{where}: the {name} weights of episode {ep} are not finite (diverged run)"
        )
    return spec, w, row


def gamma_of(ds: NcData | xr.Dataset, where: str = "run file") -> float:
    """The run's discount gamma (its config, else a ``gamma`` attribute)."""
    config = json_attr(ds, "config") if "config" in ds.attrs else None
    if isinstance(config, dict) and "gamma" in config:
        return float(config["gamma"])
    if "gamma" in ds.attrs:
        return float(ds.attrs["gamma"])
    raise CriticLandscapeError(f"{where}: no gamma in the 'config' attribute")
