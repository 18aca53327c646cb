"""The state-TD map's figure of one run (kind ``state_td``; docs/framework.md): per state pair,
visits, mean |TD error| and the share of the squared critic update per bin, for the live and
the frozen centre critic (:func:`plot_state_td`). :func:`state_td_figure` takes a Dataset or a
file path and writes the figure to the paths given (PNG, PDF); the panel helper
(:func:`draw_state_td_panel`) is shared with :mod:`critic_landscape.framework.summary_figures`.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from critic_landscape.figures.labels import run_title
from critic_landscape.figures.style import DPI, as_paths, fit_texts, save_to
from critic_landscape.files.contracts import STATE_TD_REQUIRED
from critic_landscape.framework.figures import framework_dataset, reference_of, with_outcome

# --- state-TD map ----------------------------------------------------------------------------------

#: The columns of the state-TD figure: variable, panel title, colour-bar label, colour map.
STATE_TD_PANELS: tuple[tuple[str, str, str, str], ...] = (
    ("visits", "visits", "recorded steps per bin", "viridis"),
    ("mean_abs_td_live", "mean |e|, live critic", "mean |e| (-)", "magma"),
    (
        "update_share_live",
        "share of the critic update, live",
        r"share of $\sum\Vert\Delta w_c\Vert^2$ [%]",
        "plasma",
    ),
    ("mean_abs_td_frozen", "mean |e|, frozen centre critic", "mean |e| (-)", "magma"),
    (
        "update_share_frozen",
        "share of the update, frozen critic",
        r"share of $\sum\Vert e\,\partial e/\partial w\Vert^2$ [%]",
        "plasma",
    ),
)
STATE_NAMES: dict[str, str] = {
    "theta": "pole angle θ",
    "theta_dot": "pole angular rate θ̇",
    "x": "cart position x",
    "x_dot": "cart velocity ẋ",
}


def state_name(name: str) -> str:
    """A state's axis name: ``pole angle θ`` (cart-pole), ``attitude θ1``, ``rate ω2``, else
    the name with Greek letters (``theta`` -> θ, ``_dot`` -> a dot above)."""
    if name in STATE_NAMES:
        return STATE_NAMES[name]
    m = re.fullmatch(r"(theta|omega)(\d+)", name)
    if m:
        return f"{'attitude θ' if m.group(1) == 'theta' else 'rate ω'}{m.group(2)}"
    text = name[:-4] + "\u0307" if name.endswith("_dot") else name
    return text.replace("theta", "θ").replace("omega", "ω")


def pair_text(ds: xr.Dataset, name: str, pair: int, default: str) -> str:
    """The string variable ``name(pair)`` (bytes decoded), or ``default`` when absent."""
    if name not in ds:
        return default
    value = np.asarray(ds[name].values).ravel()[pair]
    return value.decode() if isinstance(value, bytes) else str(value)


def pair_axis_labels(ds: xr.Dataset, pair: int) -> tuple[str, str]:
    """``pole angle θ [rad]``, ``pole angular rate θ̇ [rad/s]`` of state pair ``pair``."""
    labels = []
    for axis in ("x", "y"):
        name = state_name(pair_text(ds, f"{axis}_name", pair, f"{axis} state"))
        units = pair_text(ds, f"{axis}_units", pair, "")
        labels.append(f"{name} [{units}]" if units and units != "1" else name)
    return labels[0], labels[1]


def bin_values(ds: xr.Dataset, name: str, pair: int) -> np.ndarray:
    """``name`` of one pair as an (x bins, y bins) float array."""
    var = ds[name].isel(pair=pair)
    if {"x_bin", "y_bin"} <= set(var.dims):
        var = var.transpose("x_bin", "y_bin")
    return np.asarray(var.values, dtype=float)


def light_end_cut(name: str, top: float = 0.85) -> Any:
    """Colour map ``name`` without its lightest part (above ``top``): magma ends near white,
    which would read as an empty (blank) bin."""
    from matplotlib import colormaps
    from matplotlib.colors import ListedColormap

    return ListedColormap(colormaps[name](np.linspace(0.0, top, 256)), name=f"{name}_cut")


def panel_norm(values: np.ndarray, log: bool | None) -> Any:
    """A colour scale for the finite values: logarithmic when ``log``, or (None) when the positive
    values span more than two decades; linear otherwise."""
    from matplotlib.colors import LogNorm, Normalize

    v = values[np.isfinite(values)]
    pos = v[v > 0]
    if log is None:
        log = pos.size > 1 and pos.max() > 100.0 * pos.min()
    if log and pos.size:
        lo, hi = float(pos.min()), float(pos.max())
        return LogNorm(lo, hi if hi > lo else 10.0 * lo)
    lo, hi = (float(v.min()), float(v.max())) if v.size else (0.0, 1.0)
    return Normalize(lo, hi if hi > lo else lo + 1.0)


def draw_state_td_panel(
    ax: Any,
    ds: xr.Dataset,
    pair: int,
    name: str,
    log: bool | None = None,
    colorbar: bool = True,
    labels: bool = True,
) -> Any:
    """Draw ``name`` (a :data:`STATE_TD_PANELS` variable) of one state pair on its bin edges.

    Bins without a visit are not drawn (masked: the axes' background shows); visited bins whose
    value is 0 take the colour map's lowest colour. Shares are drawn in %. visits are always on a
    log colour scale; the others when ``log`` (None: when they span more than two decades).
    Returns the mesh.
    """
    from matplotlib import colormaps
    from matplotlib.colors import LogNorm

    _, title, cbar_label, cmap = next(p for p in STATE_TD_PANELS if p[0] == name)
    visits = bin_values(ds, "visits", pair)
    values = bin_values(ds, name, pair) * (100.0 if name.startswith("update_share") else 1.0)
    empty = ~(visits > 0) | ~np.isfinite(values)
    norm = panel_norm(np.where(empty, np.nan, values), True if name == "visits" else log)
    shown = values.copy()
    if isinstance(norm, LogNorm):
        # log scales cannot show 0: a visited bin without updates gets the lowest colour
        shown = np.where(empty | (values > 0), values, norm.vmin)
    x_edge = np.asarray(ds["x_edge"].isel(pair=pair).values, float)
    y_edge = np.asarray(ds["y_edge"].isel(pair=pair).values, float)
    mesh = ax.pcolormesh(
        x_edge,
        y_edge,
        np.ma.masked_array(shown, empty).T,
        cmap=light_end_cut(cmap) if cmap == "magma" else colormaps[cmap],
        norm=norm,
        shading="flat",
        rasterized=True,  # a PDF gets one image per panel instead of a path per bin
    )
    if colorbar:
        cbar = ax.figure.colorbar(mesh, ax=ax, label=cbar_label, pad=0.02)
        # a log colour bar's minor ticks are unlabelled Tick artists, dozens per bar: drawing
        # them was most of this figure's time
        cbar.minorticks_off()
        cbar.ax.tick_params(labelsize="x-small")
        cbar.ax.yaxis.label.set_size("small")
    if labels:
        xl, yl = pair_axis_labels(ds, pair)
        ax.set_xlabel(xl, fontsize="small")
        ax.set_ylabel(yl, fontsize="small")
    ax.set_xlim(x_edge[0], x_edge[-1])
    ax.set_ylim(y_edge[0], y_edge[-1])
    ax.tick_params(labelsize="x-small")
    ax.set_title(title, fontsize="small")
    return mesh


def plot_state_td(ds: xr.Dataset, log: bool | None = None, dpi: int = DPI) -> Figure:
    """The state-TD map: a row per state pair, the columns of :data:`STATE_TD_PANELS` (visits,
    mean |e| and update share of the live critic, then of the frozen centre critic), one colour
    bar per panel; empty bins blank. log: the colour scale of the non-visit panels (None: log
    when they span more than two decades)."""
    ds = framework_dataset(ds, "state_td", STATE_TD_REQUIRED)
    n_pairs = int(ds.sizes["pair"])
    height = 2.9 * n_pairs + 0.7
    # A fixed grid instead of the constrained layout: with a colour bar per panel the layout
    # engine measured some 30 axes per draw, most of the figure's time. Margins in inches.
    fig = Figure(figsize=(3.2 * len(STATE_TD_PANELS), height), dpi=dpi)
    axes = fig.subplots(
        n_pairs,
        len(STATE_TD_PANELS),
        squeeze=False,
        gridspec_kw={
            "left": 0.045,
            "right": 0.96,  # the last colour bar's label inside the canvas
            "bottom": 0.5 / height,
            "top": 1.0 - 0.65 / height,
            "wspace": 0.6,  # a colour bar and its label clear of the next panel
            "hspace": 0.36,
        },
    )
    for k in range(n_pairs):
        for j, (name, *_rest) in enumerate(STATE_TD_PANELS):
            draw_state_td_panel(axes[k, j], ds, k, name, log)
            if j:  # one y label per row: the panels of a row share their axes
                axes[k, j].set_ylabel("")
    ref = reference_of(ds)
    what = "state-TD map: where the TD error and the critic's updates fall in state space"
    if ref is not None:
        what += f" (frozen critic: episode {ref} end weights)"
    fig.suptitle(run_title(ds, what), fontsize="medium")
    return fit_texts(fig)


def state_td_figure(
    state_td: xr.Dataset | str | Path,
    paths: str | Path | Sequence[str | Path],
    log: bool | None = None,
    dpi: int = DPI,
    outcome: str | None = None,
) -> list[Path]:
    """Write :func:`plot_state_td` to ``paths`` (``.png``, ``.pdf``); outcome: in the title."""
    ds = with_outcome(framework_dataset(state_td, "state_td", STATE_TD_REQUIRED), outcome)
    return save_to(plot_state_td(ds, log, dpi=dpi), as_paths(paths))
