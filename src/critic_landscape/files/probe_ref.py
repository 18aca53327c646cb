"""A landscape on the probe batch holds the probe by reference, not by copy (docs/landscape.md,
"Comparable landscapes"; docs/architecture.md, the landscape file).

Every landscape of a system made on its probe carries the same transitions (ten a run in the
default workflow). Its file stores instead the probe file's path relative to the results root
(global attribute ``probe_file``, e.g. ``probes/cartpole.nc``) and the probe's sha256
(``probe_sha256``); the variables of :data:`PROBE_BATCH` are the probe's and are not written.
The writer (:func:`critic_landscape.comparable.probe_file.probe_by_reference`) leaves them
out; both readers (:func:`critic_landscape.files.ncfile.read_nc`,
:func:`critic_landscape.files.io.open_checked`) put them back (:func:`resolve_probe`,
:func:`batch_entries`), so a reader gets the dataset the job computed, and every value in the
file can still be recomputed from the file and its probe.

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
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.files.contracts import KIND_ATTR
from critic_landscape.files.variables import declared_attrs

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
    """True if a file's global attributes say it is a landscape holding its probe by reference
    (its readers put back those of :data:`PROBE_BATCH` it lacks; a file written with the batch
    inline is read as it is)."""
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


def batch_entries(
    probe: Mapping[str, tuple[tuple[str, ...], np.ndarray]], names: Iterable[str] | None = None
) -> dict[str, tuple[tuple[str, ...], np.ndarray, dict]]:
    """The landscape variables of :data:`PROBE_BATCH` (``names`` of them; None: all) as
    (dims, values, attrs), from a probe file's variables (``probe``: probe name -> (dims,
    values), as its reader read them): what a probe landscape's file leaves out."""
    out = {}
    for name in probe_names(names):
        dims, values = probe[PROBE_BATCH[name]]
        attrs = REFERENCE_T_ATTRS if name == "reference_t" else declared_attrs(KIND, name)
        out[name] = (tuple(dims), values, dict(attrs))
    return out


def probe_names(names: Iterable[str] | None = None) -> list[str]:
    """The variables of :data:`PROBE_BATCH` among ``names`` (None: all), in its order."""
    return list(PROBE_BATCH) if names is None else [n for n in PROBE_BATCH if n in set(names)]
