"""A landscape on the probe batch holds the probe by reference, not by copy (docs/landscape.md,
"Comparable landscapes"; docs/architecture.md, the landscape file).

Every landscape of a system made on its probe carries the same transitions (ten a run in the
default workflow). Its file stores instead the probe file's path relative to the results root
(global attribute ``probe_file``, e.g. ``probes/cartpole.nc``) and the probe's sha256
(``probe_sha256``); the variables of :data:`PROBE_BATCH` are the probe's and are not written.
Both readers (:func:`critic_landscape.files.ncfile.read_nc`,
:func:`critic_landscape.files.io.open_checked`) put them back, so a reader gets the dataset the
job computed, and every value in the file can still be recomputed from the file and its probe.

Where the probe is found: the results root is the deepest folder holding both the landscape and
the probe when the landscape was written (their common ancestor, ``results/`` in the workflow);
a reader walks up from the landscape's folder and takes the first folder F where
``F / probe_file`` is a file. A results tree moved or copied whole keeps working, and so does a
landscape moved to another depth under the same root; a probe that is missing, or whose bytes
changed (its sha256 differs), is refused by name (:func:`resolve_probe`).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.files.variables import declared_attrs

if TYPE_CHECKING:
    from critic_landscape.files.ncfile import NcData

PROBE_FILE_ATTR = "probe_file"
PROBE_HASH_ATTR = "probe_sha256"
# landscape variable -> the probe variable it holds (the batch a probe landscape refers to);
# the per-run reference_target (frozen with the run's centre critic) stays in the file.
PROBE_BATCH = {
    "reference_input": "probe_critic_input",
    "reference_prev_input": "probe_prev_critic_input",
    "reference_reward": "probe_reward",
    "reference_failed": "probe_failed",
    "reference_t": "probe_t",
}
# reference_t is a (non-dimension) coordinate on ``sample``; the others are data variables.
PROBE_BATCH_COORDS = ("reference_t",)
# reference_t's attributes in a comparable landscape (comparable.landscapes writes them).
REFERENCE_T_ATTRS = {
    "units": "1",
    "long_name": "step index within its episode or rollout (0-based)",
}
# The file kind that may hold its probe by reference.
KIND = "landscape"


def file_sha256(path: str | Path) -> str:
    """Hex sha256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def holds_probe_by_reference(attrs: dict[str, Any]) -> bool:
    """True if a file's global attributes say it is a landscape holding its probe by reference."""
    from critic_landscape.files.contracts import KIND_ATTR

    return attrs.get(KIND_ATTR) == KIND and PROBE_FILE_ATTR in attrs


def relative_probe_path(probe: str | Path, landscape: str | Path) -> str:
    """The probe's path relative to the deepest folder holding both it and the landscape
    (POSIX separators): what a landscape file stores as ``probe_file``."""
    probe_abs = os.path.abspath(probe)
    root = os.path.commonpath([probe_abs, os.path.dirname(os.path.abspath(landscape))])
    return Path(os.path.relpath(probe_abs, root)).as_posix()


def resolve_probe(landscape: str | Path, attrs: dict[str, Any]) -> Path:
    """The probe file a by-reference landscape names, found by walking up from the landscape's
    folder (module docstring) and checked against the stored sha256.

    Refused by name (both files, and the expected and actual hash): a probe found in no folder
    above the landscape, or one whose bytes changed since the landscape was made."""
    rel = str(attrs[PROBE_FILE_ATTR])
    expected = str(attrs.get(PROBE_HASH_ATTR, ""))
    start = Path(os.path.abspath(landscape)).parent
    found = next((f / rel for f in (start, *start.parents) if (f / rel).is_file()), None)
    if found is None:
        raise CriticLandscapeError(
            f"landscape file {landscape} holds its probe batch by reference to {rel!r} "
            f"(sha256 {expected}), a path relative to its results root, but no folder above it "
            f"(from {start} up) holds {rel}: the probe file is missing"
        )
    actual = file_sha256(found)
    if actual != expected:
        raise CriticLandscapeError(
            f"landscape file {landscape} was made on probe file {found} with sha256 {expected}, "
            f"but that file's sha256 is now {actual}: the probe changed, remake the landscape"
        )
    return found


def probe_batch(
    probe: str | Path, names: Any = None
) -> dict[str, tuple[tuple[str, ...], np.ndarray, dict]]:
    """The landscape variables of :data:`PROBE_BATCH` (``names`` of them; None: all) as
    (dims, values, attrs), read from a probe file: what a probe landscape's file leaves out."""
    from critic_landscape.files.ncfile import read_file

    names = list(PROBE_BATCH) if names is None else [n for n in PROBE_BATCH if n in set(names)]
    ds = read_file(probe, "probe", variables=[PROBE_BATCH[n] for n in names])
    out = {}
    for name in names:
        var = ds.variables[PROBE_BATCH[name]]
        attrs = REFERENCE_T_ATTRS if name == "reference_t" else declared_attrs(KIND, name)
        out[name] = (var.dims, var.values, dict(attrs))
    return out


def attach_probe_batch(ds: NcData, landscape: str | Path, names: Any = None) -> NcData:
    """Put the probe's batch (``names`` of :data:`PROBE_BATCH`; None: all) back into a
    by-reference landscape read as NcData, the probe found and checked by
    :func:`resolve_probe`; returns ``ds``."""
    if names is not None and not set(names) & set(PROBE_BATCH):
        return ds
    probe = resolve_probe(landscape, ds.attrs)
    for name, (dims, values, attrs) in probe_batch(probe, names).items():
        ds.add(name, dims, values, attrs, coord=name in PROBE_BATCH_COORDS)
    return ds


def probe_by_reference(ds: NcData, landscape: str | Path) -> NcData:
    """A probe landscape to write at ``landscape`` with its probe by reference: the variables
    of :data:`PROBE_BATCH` left out and ``probe_file`` stored relative to the results root.

    ds: the landscape as computed, whose attribute ``probe_file`` is the probe's path as given
    to the job. Before anything is left out, each variable is checked to be exactly what a
    reader will put back (dims, dtype, values, attributes) from the probe, whose sha256 must be
    the landscape's ``probe_sha256``."""
    from critic_landscape.files.ncfile import NcData

    probe = Path(str(ds.attrs[PROBE_FILE_ATTR]))
    if not probe.is_file():
        raise CriticLandscapeError(f"{landscape}: its probe file {probe} does not exist")
    actual = file_sha256(probe)
    if actual != ds.attrs.get(PROBE_HASH_ATTR):
        raise CriticLandscapeError(
            f"{landscape}: probe file {probe} has sha256 {actual}, the landscape was made on "
            f"{ds.attrs.get(PROBE_HASH_ATTR)}"
        )
    for name, (dims, values, attrs) in probe_batch(probe).items():
        var = ds.variables.get(name)
        same = (
            var is not None
            and var.dims == dims
            and var.values.dtype == values.dtype
            and np.array_equal(var.values, values)
            and var.attrs == attrs
            and (name in ds.coords) == (name in PROBE_BATCH_COORDS)
        )
        if not same:
            raise CriticLandscapeError(
                f"{landscape}: variable {name!r} is not the probe's {PROBE_BATCH[name]!r} of "
                f"{probe}: the landscape cannot hold its batch by reference"
            )
    return NcData(
        variables={n: v for n, v in ds.variables.items() if n not in PROBE_BATCH},
        coords=[n for n in ds.coords if n not in PROBE_BATCH],
        attrs={**ds.attrs, PROBE_FILE_ATTR: relative_probe_path(probe, landscape)},
    )
