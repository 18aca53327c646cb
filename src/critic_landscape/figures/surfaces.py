"""A landscape: the critic match loss L(alpha, beta) as a 3-D surface and as filled contours.

Input: a landscape file (``docs/architecture.md``) with ``loss(alpha, beta)``,
``path_alpha/path_beta(episode)`` and attrs ``projection``, ``reference_episode``,
``explained_variance_ratio``, ``system``, ``seed``. Any file of that layout draws the same way:
the actor landscape of the follow-up framework (:mod:`critic_landscape.framework.figures`)
passes its own loss label and title (``zlabel``, ``zsymbol``, ``title``).

Paper figures: Figs. 8-13 (3-D surface and 2-D contour with the optimization path).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from critic_landscape import CriticLandscapeError
from critic_landscape.figures.labels import (
    PROJECTION_LABELS,
    algorithm_label,
    axis_labels,
    dot_interval,
    power_of_ten,
    seed_label,
    system_label,
    with_factor,
)
from critic_landscape.figures.style import (
    DPI,
    FIGSIZE,
    as_paths,
    fit_texts,
    new_figure,
    no_offset,
    open_input,
    save_to,
)

# The loss a critic landscape draws; other surfaces of the same layout name theirs.
CRITIC_LOSS_LABEL = r"critic match loss $L$"


def episode_label(ds: xr.Dataset, episode: str | int | None = None) -> str:
    """``final policy (episode 100)``, ``mid-training (episode 50)`` or ``episode 25``."""
    ref = ds.attrs.get("reference_episode")
    ref_txt = f"episode {int(ref)}" if ref is not None and str(ref).lstrip("-").isdigit() else None
    if episode == "final":
        return f"final policy ({ref_txt})" if ref_txt else "final policy"
    if episode == "mid":
        return f"mid-training ({ref_txt})" if ref_txt else "mid-training"
    if episode is not None:
        return f"episode {episode}"
    return ref_txt or "reference episode"


def landscape_title(ds: xr.Dataset, episode: str | int | None = None) -> str:
    """System, seed, projection and reference episode of a landscape, for a figure title."""
    projection = str(ds.attrs.get("projection", "?"))
    system = system_label(ds)
    head = ds.attrs.get("head")
    if head is not None:  # an off-policy critic: which Q head, or the mean of them
        what = "mean of the Q heads" if head == "mean" else f"Q head {head}"
        system = f"{system} {algorithm_label(ds)} ({what})"
    return f"{system}, {seed_label(ds)}: {PROJECTION_LABELS.get(projection, projection)} plane, {episode_label(ds, episode)}"


def _surface_values(
    ds: xr.Dataset, scale: str, zlabel: str = CRITIC_LOSS_LABEL
) -> tuple[np.ndarray, np.ndarray, np.ndarray, str, Any]:
    """alpha (na,), beta (nb,), Z (nb, na) for plotting, the colour-bar label (of ``zlabel``)
    and the map from losses to Z (for the path's losses).

    Linear scale: Z = L / 10**k with the factor in the label (so no tick offset text is
    needed, which a 3-D axis would draw over its label). Log scale: Z = log10 L.
    """
    alpha = np.asarray(ds["alpha"].values, dtype=float)
    beta = np.asarray(ds["beta"].values, dtype=float)
    z = np.asarray(ds["loss"].transpose("beta", "alpha").values, dtype=float)
    if scale == "log":
        finite = z[np.isfinite(z) & (z > 0)]
        floor = finite.min() if finite.size else 1e-300

        def to_z(v: np.ndarray) -> np.ndarray:
            return np.log10(np.maximum(v, floor))

        return alpha, beta, to_z(z), rf"$\log_{{10}}$ {zlabel}", to_z
    if scale != "linear":
        raise CriticLandscapeError(f"landscape scale must be linear or log, got {scale!r}")
    k = power_of_ten(z)
    return alpha, beta, z / 10.0**k, with_factor(zlabel, k), lambda v: np.asarray(v) / 10.0**k


def plot_landscape_surface(
    ds: xr.Dataset,
    episode: str | int | None = None,
    scale: str = "linear",
    cmap: str = "viridis",
    figsize: tuple[float, float] = FIGSIZE,
    dpi: int = DPI,
    zlabel: str = CRITIC_LOSS_LABEL,
    zsymbol: str = r"$L$",
    title: str | None = None,
    path: bool = False,
) -> Figure:
    """3-D surface of the critic match loss L(alpha, beta) with a colour bar. Paper Figs. 8a-13a.

    The centre (alpha, beta) = (0, 0), the reference episode's weights, is marked in red.
    scale: ``linear`` (the paper's) or ``log`` (log10 L). zlabel: the colour bar's name of the
    loss, zsymbol: the z axis's; title: the figure's (None: :func:`landscape_title`). path:
    draw the path of the episode-end weights at their loss on the plane
    (``path_loss_on_plane``), start and end marked, over the surface.
    """
    alpha, beta, z, zlabel, to_z = _surface_values(ds, scale, zlabel)
    # 3-D axes draw a tick offset ("1e6") over their label: scale the axes instead.
    ka, kb = power_of_ten(alpha, -3, 3), power_of_ten(beta, -3, 3)
    alpha, beta = alpha / 10.0**ka, beta / 10.0**kb
    A, B = np.meshgrid(alpha, beta)
    fig = new_figure(figsize, dpi)
    ax = fig.add_subplot(projection="3d")
    zmasked = np.ma.masked_invalid(z)
    surf = ax.plot_surface(
        A,
        B,
        zmasked,
        cmap=cmap,
        linewidth=0,
        antialiased=True,
        rcount=min(len(beta), 101),
        ccount=min(len(alpha), 101),
    )
    ia, ib = int(np.argmin(np.abs(alpha))), int(np.argmin(np.abs(beta)))
    if path and {"path_alpha", "path_beta", "path_loss_on_plane"} <= set(ds.variables):
        # drawn over the surface in call order: mplot3d's depth sort would hide it in a bowl
        ax.computed_zorder = False
        surf.set_zorder(1)
        pa = np.asarray(ds["path_alpha"].values, dtype=float) / 10.0**ka
        pb = np.asarray(ds["path_beta"].values, dtype=float) / 10.0**kb
        pz = to_z(np.asarray(ds["path_loss_on_plane"].values, dtype=float))
        ax.plot(pa, pb, pz, color="white", lw=1.2, zorder=2)
        ok = np.flatnonzero(np.isfinite(pa) & np.isfinite(pb) & np.isfinite(pz))
        eps = np.asarray(ds["path_alpha"]["episode"].values) if "episode" in ds["path_alpha"].coords else np.arange(1, len(pa) + 1)  # fmt: skip
        handles = [Line2D([], [], color="white", lw=1.2, label="path of episode-end weights")]
        for i, marker, size, colour, what in (
            (0, "^", 50, "tab:green", "start"),
            (-1, "*", 90, "tab:red", "end"),
        ):
            if ok.size:
                j = ok[i]
                handles.append(
                    ax.scatter([pa[j]], [pb[j]], [pz[j]], marker=marker, s=size, color=colour,
                               edgecolors="k", depthshade=False, zorder=3,
                               label=f"{what} (episode {int(eps[j])})")
                )  # fmt: skip
        handles.append(Line2D([], [], ls="", marker="o", ms=5, color="red", label="centre"))
        leg = ax.legend(handles=handles, loc="upper left", fontsize="x-small", framealpha=0.85)
        leg.get_frame().set_facecolor("0.85")
    ax.scatter(
        [alpha[ia]], [beta[ib]], [z[ib, ia]], color="red", s=25, depthshade=False, label="centre",
        zorder=4,
    )  # fmt: skip
    xl, yl = axis_labels(ds, short=True)
    ax.set_xlabel(with_factor(xl, ka), labelpad=4)
    ax.set_ylabel(with_factor(yl, kb), labelpad=4)
    ax.set_zlabel(zsymbol, labelpad=2)
    ax.tick_params(labelsize="x-small", pad=1)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        no_offset(axis)
    ax.view_init(elev=30, azim=-60)
    ax.set_box_aspect(None, zoom=0.9)  # room for the axis labels inside the figure
    cbar = fig.colorbar(surf, ax=ax, shrink=0.6, pad=0.06, label=zlabel)
    no_offset(cbar.ax.yaxis)
    fig.suptitle(landscape_title(ds, episode) if title is None else title, fontsize="medium")
    return fit_texts(fig)


def plot_landscape_contour(
    ds: xr.Dataset,
    episode: str | int | None = None,
    scale: str = "linear",
    levels: int = 30,
    dot_every: int | None = None,
    cmap: str = "viridis",
    figsize: tuple[float, float] = FIGSIZE,
    dpi: int = DPI,
    zlabel: str = CRITIC_LOSS_LABEL,
    title: str | None = None,
    mark_centre: bool = False,
    ax: Any = None,
    legend: bool = True,
) -> Figure:
    """Filled contours of L(alpha, beta) with the critic's optimization path. Paper Figs. 8b-13b.

    The path joins the episode-end weights projected on the plane; dots mark every
    ``dot_every`` episodes (None: a round spacing giving about 20 dots), a triangle the first
    and a star the last recorded episode, a circle the reference episode (the centre) when it is
    not the last (or always, with ``mark_centre``). The view is the grid's extent. zlabel: the
    colour bar's name of the loss; title: the axes' (None: :func:`landscape_title`). ax: draw
    into this axes of an existing figure (a panel of a summary figure) instead of a new one;
    the figure is returned without fitting its texts, which is then the caller's job.
    legend: draw the markers' legend.
    """
    alpha, beta, z, zlabel, _ = _surface_values(ds, scale, zlabel)
    own = ax is None
    fig = new_figure(figsize, dpi) if own else ax.figure
    if own:
        ax = fig.subplots()
    zm = np.ma.masked_invalid(z)
    cf = ax.contourf(alpha, beta, zm, levels=levels, cmap=cmap)
    ax.contour(alpha, beta, zm, levels=cf.levels, colors="k", linewidths=0.3, alpha=0.35)
    cbar = fig.colorbar(cf, ax=ax, label=zlabel)
    no_offset(cbar.ax.yaxis)
    handles: list[Any] = []
    if "path_alpha" in ds and "path_beta" in ds:
        pa = np.asarray(ds["path_alpha"].values, dtype=float)
        pb = np.asarray(ds["path_beta"].values, dtype=float)
        eps = (
            np.asarray(ds["path_alpha"]["episode"].values)
            if "episode" in ds["path_alpha"].coords
            else np.arange(1, len(pa) + 1)
        )
        every = dot_every or dot_interval(len(pa))
        (line,) = ax.plot(pa, pb, color="white", lw=1.2, alpha=0.9, zorder=3)
        line.set_label("optimization path")
        handles.append(
            Line2D(
                [],
                [],
                color="white",
                lw=1.2,
                marker="o",
                markersize=3.5,
                markerfacecolor="k",
                markeredgecolor="white",
                label="path (dot every episode)"
                if every == 1
                else f"path (dot every {every} episodes)",
            )
        )
        dots = (np.asarray(eps) - eps[0]) % every == 0
        ax.scatter(
            pa[dots], pb[dots], s=12, color="k", edgecolors="white", linewidths=0.5, zorder=4
        )
        handles.append(
            ax.scatter(
                pa[0],
                pb[0],
                marker="^",
                s=90,
                color="tab:green",
                edgecolors="k",
                zorder=5,
                label=f"start (episode {int(eps[0])})",
            )
        )
        handles.append(
            ax.scatter(
                pa[-1],
                pb[-1],
                marker="*",
                s=160,
                color="tab:red",
                edgecolors="k",
                zorder=5,
                label=f"end (episode {int(eps[-1])})",
            )
        )
        ref = ds.attrs.get("reference_episode")
        if (
            ref is not None
            and str(ref).lstrip("-").isdigit()
            and (mark_centre or int(ref) != int(eps[-1]))
        ):
            handles.append(
                ax.scatter(
                    0.0,
                    0.0,
                    marker="o",
                    s=170,
                    facecolors="none",
                    edgecolors="tab:orange",
                    linewidths=2.0,
                    zorder=6,
                    label=f"centre (episode {int(ref)})",
                )
            )
    ax.set_xlim(alpha.min(), alpha.max())
    ax.set_ylim(beta.min(), beta.max())
    xl, yl = axis_labels(ds)
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    if handles and legend:
        leg = ax.legend(handles=handles, loc="best", fontsize="small", framealpha=0.85)
        leg.get_frame().set_facecolor("0.85")
    ax.set_title(landscape_title(ds, episode) if title is None else title, fontsize="medium")
    return fit_texts(fig) if own else fig


def landscape_figures(
    landscape_path: str | Path,
    surface: Sequence[str | Path],
    contour: Sequence[str | Path],
    episode: str | int | None = None,
    scale: str = "linear",
    levels: int = 30,
    dot_every: int | None = None,
    dpi: int = DPI,
    outcome: str | None = None,
) -> dict[str, list[Path]]:
    """Draw a landscape's 3-D surface and 2-D contour with path (paper Figs. 8-13).

    outcome: the run's outcome (``converged``, ``failed``), stated in the titles.
    """
    ds = open_input(landscape_path, "landscape", ["loss", "alpha", "beta"])
    if outcome:
        ds.attrs["outcome"] = str(outcome)
    return {
        "surface": save_to(
            plot_landscape_surface(ds, episode, scale=scale, dpi=dpi), as_paths(surface)
        ),
        "contour": save_to(
            plot_landscape_contour(
                ds, episode, scale=scale, levels=levels, dot_every=dot_every, dpi=dpi
            ),
            as_paths(contour),
        ),
    }
