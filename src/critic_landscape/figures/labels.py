"""The words on every figure: system and seed names, run titles, plane axis labels, factors.

Plain text from dataset attributes, with no plotting library, so that the static figures and
the interactive page (plotly) label a landscape alike.
"""

from __future__ import annotations

import json
import math

import numpy as np
import xarray as xr

from critic_landscape import CriticLandscapeError

PROJECTION_LABELS: dict[str, str] = {
    "pca": "PCA",
    "random": "random",
    "filter": "filter-normalized",
    "hessian": "Hessian eigenvector",
}
SYSTEM_LABELS: dict[str, str] = {"cartpole": "cart-pole", "spacecraft": "spacecraft attitude"}


# --- numbers on axes ----------------------------------------------------------------------------


def power_of_ten(values: np.ndarray, lo: int = -2, hi: int = 3) -> int:
    """Exponent k such that values / 10**k read well: 0 when floor(log10 max |value|) lies in
    [lo, hi], else that exponent."""
    v = np.asarray(values, dtype=float)
    v = np.abs(v[np.isfinite(v)])
    if v.size == 0 or v.max() == 0:
        return 0
    k = math.floor(math.log10(v.max()))
    return 0 if lo <= k <= hi else k


def with_factor(label: str, k: int) -> str:
    """``label [x 10^k]`` for values drawn divided by 10**k (see :func:`power_of_ten`)."""
    return rf"{label} [$\times 10^{{{k}}}$]" if k else label


def dot_interval(n: int, target: int = 20) -> int:
    """A round spacing (1, 2, 5, 10, 20, 50, ...) in episodes giving about ``target`` dots on a path of n episodes."""
    raw = max(1.0, n / target)
    mag = 10 ** math.floor(math.log10(raw))
    for step in (1, 2, 5, 10):
        if step * mag >= raw:
            return int(step * mag)
    return int(10 * mag)


# --- labels -------------------------------------------------------------------------------------


def system_label(ds: xr.Dataset) -> str:
    """Readable system name: the config's name, with the model's long name when they agree."""
    system = str(ds.attrs.get("system", ds.attrs.get("model", "system")))
    return SYSTEM_LABELS.get(system, system)


def seed_label(ds: xr.Dataset) -> str:
    """``seed 3`` or, with an ``outcome`` attribute, ``seed 3 (converged)``."""
    outcome = ds.attrs.get("outcome")
    value = ds.attrs.get("seed", "?")
    # -1: a run recorded outside the pipeline that named no seed
    seed = "seed unknown" if str(value) in ("-1", "?") else f"seed {value}"
    return f"{seed} ({outcome})" if outcome else seed


def algorithm_label(ds: xr.Dataset) -> str:
    """``ADHDP`` (the paper's runs), ``SAC``, ``TD3`` or ``DDPG`` (off-policy runs)."""
    return str(ds.attrs.get("algorithm", "adhdp")).upper()


def run_title(run: xr.Dataset, what: str) -> str:
    """Title of a run's figure: ``cart-pole ADHDP, seed 3 (converged): {what}``."""
    return f"{system_label(run)} {algorithm_label(run)}, {seed_label(run)}: {what}"


def explained_variance(ds: xr.Dataset) -> list[float] | None:
    """The ``explained_variance_ratio`` attribute as a list of fractions, or None if absent.

    Accepts a JSON list string (as :func:`critic_landscape.files.io.write_netcdf` may store it), a
    float array or list (as netCDF returns a numeric list attribute), or a single float.
    """
    raw = ds.attrs.get("explained_variance_ratio")
    if raw is None or (isinstance(raw, str) and raw.strip().lower() in ("", "none", "null")):
        return None
    if isinstance(raw, str):
        try:
            raw = json.loads(raw)
        except json.JSONDecodeError:
            raise CriticLandscapeError(
                f"attribute 'explained_variance_ratio' is not valid JSON: {raw!r}"
            ) from None
    if raw is None:
        return None
    values = np.atleast_1d(np.asarray(raw, dtype=float)).ravel()
    return [float(v) for v in values]


def axis_labels(ds: xr.Dataset, short: bool = False) -> tuple[str, str]:
    """Axis labels of a landscape plane: ``α: PC1 (69.9 %)`` for PCA, the direction kind otherwise.

    short: ``α: random dir. 1`` instead of ``α: random orthonormal direction 1`` (3-D axes).
    """
    projection = str(ds.attrs.get("projection", ""))
    ev = explained_variance(ds) if projection == "pca" else None
    if ev is not None and len(ev) >= 2 and np.isfinite(ev[:2]).all():
        return f"α: PC1 ({100 * ev[0]:.1f} %)", f"β: PC2 ({100 * ev[1]:.1f} %)"
    if projection == "pca":
        return "α: PC1", "β: PC2"
    if short:
        kind = projection or "direction"
        return f"α: {kind} dir. 1", f"β: {kind} dir. 2"
    kind = PROJECTION_LABELS.get(projection, projection or "direction")
    return f"α: {kind} direction 1", f"β: {kind} direction 2"
