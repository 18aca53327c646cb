"""The landscape evolution drawn: one frame per snapshot, as a figure or an animated GIF.

Input: an evolution dataset or file (docs/evolution_curvature.md, written by
:mod:`critic_landscape.landscape.evolution`): ``loss(snapshot, alpha, beta)`` on one grid of
offsets from each snapshot's centre, ``snapshot_episode(snapshot)`` and the per-frame path
``path_alpha/path_beta(snapshot, episode)``.

Each frame draws the snapshot's filled contours on a colour scale common to all frames
(logarithmic when the losses span more than three decades), the path up to that episode, and a
title; :func:`animate` writes the frames as an animated GIF with Pillow (a matplotlib
dependency; no ffmpeg).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from critic_landscape import CriticLandscapeError
from critic_landscape.figures.labels import (
    PROJECTION_LABELS,
    axis_labels,
    dot_interval,
    seed_label,
    system_label,
)
from critic_landscape.figures.style import balanced_wrap, fit_texts, new_figure
from critic_landscape.files.contracts import EVOLUTION_REQUIRED
from critic_landscape.files.io import atomic_path, open_file
from critic_landscape.landscape.evolution import snapshot_index
from critic_landscape.settings.checks import whole_number

DEFAULT_FPS = 2.0
GIF_SUFFIXES = (".gif",)


def check_gif_path(path: str | Path) -> Path:
    """``path`` as a Path, refused unless it ends in ``.gif`` (checked before any work)."""
    path = Path(path)
    if path.suffix.lower() not in GIF_SUFFIXES:
        raise CriticLandscapeError(f"animation path must end in .gif, got {path}")
    return path


def _color_scale(loss: np.ndarray, scale: str, levels: int) -> tuple[str, np.ndarray]:
    """Scale kind and the contour levels common to all frames.

    ``auto``: log when every finite loss is positive and max / min > 1e3 (three decades).
    """
    whole_number(levels, "levels", 2)
    v = loss[np.isfinite(loss)]
    if v.size == 0:
        raise CriticLandscapeError("the evolution has no finite loss values to draw")
    lo, hi = float(v.min()), float(v.max())
    if scale == "auto":
        scale = "log" if lo > 0 and hi > 1e3 * lo else "linear"
    if scale == "log":
        if hi <= 0:
            raise CriticLandscapeError("log colour scale needs positive losses")
        lo = float(v[v > 0].min())
        if hi <= lo:
            hi = lo * 10.0
        lv = np.geomspace(lo, hi, levels + 1)
    elif scale == "linear":
        if hi <= lo:
            hi = lo + (abs(lo) or 1.0)
        lv = np.linspace(lo, hi, levels + 1)
    else:
        raise CriticLandscapeError(f"scale must be auto, linear or log, got {scale!r}")
    lv[0], lv[-1] = lo, hi
    return scale, lv


class FrameRenderer:
    """Draws evolution frames into one reused Agg figure (contours, path, markers, title)."""

    def __init__(
        self,
        evo: xr.Dataset,
        scale: str = "auto",
        levels: int = 30,
        cmap: str = "viridis",
        figsize: tuple[float, float] = (6.4, 4.8),
        dpi: int = 100,
        show_future: bool = True,
    ) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.colors import LogNorm, Normalize

        missing = [n for n in EVOLUTION_REQUIRED if n not in evo.variables]
        if missing:
            raise CriticLandscapeError(f"evolution dataset lacks {', '.join(missing)}")
        self.evo = evo
        self.alpha = np.asarray(evo["alpha"].values, dtype=float)
        self.beta = np.asarray(evo["beta"].values, dtype=float)
        self.loss = np.asarray(evo["loss"].transpose("snapshot", "beta", "alpha").values, float)
        self.scale, self.levels = _color_scale(self.loss, scale, levels)
        lo, hi = float(self.levels[0]), float(self.levels[-1])
        self.norm = LogNorm(lo, hi) if self.scale == "log" else Normalize(lo, hi)
        self.cmap = cmap
        self.snap_eps = [int(e) for e in evo["snapshot_episode"].values]
        self.episodes = np.asarray(evo["episode"].values, dtype=int)
        self.path_a = np.asarray(evo["path_alpha"].transpose("snapshot", "episode").values, float)
        self.path_b = np.asarray(evo["path_beta"].transpose("snapshot", "episode").values, float)
        self.dot_every = dot_interval(len(self.episodes))
        self.show_future = show_future
        self.fig = new_figure(figsize, dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        self.ax = self.fig.subplots()
        xl, yl = axis_labels(evo)
        self.ax.set_xlabel(f"{xl}, offset from centre")
        self.ax.set_ylabel(f"{yl}, offset from centre")
        self.ax.set_xlim(self.alpha.min(), self.alpha.max())
        self.ax.set_ylim(self.beta.min(), self.beta.max())
        self._artists: list[Any] = []
        self._cbar = None
        self._layout_frozen = False
        self._title_lines = 0

    def _colorbar(self, mappable: Any) -> Any:
        """Colour bar with readable ticks: decades (or 1-2-5) on a log scale, ~7 round values."""
        from matplotlib.ticker import LogFormatterSciNotation, LogLocator, MaxNLocator

        label = "critic match loss $L$" + (" (log scale)" if self.scale == "log" else "")
        cbar = self.fig.colorbar(mappable, ax=self.ax, label=label)
        lo, hi = float(self.levels[0]), float(self.levels[-1])
        if self.scale == "log":
            decades = math.log10(hi / lo)
            subs = (1.0,) if decades > 2.5 else (1.0, 2.0, 5.0) if decades > 0.7 else None
            cbar.locator = LogLocator(base=10.0, subs=subs if subs else "auto", numticks=12)
            cbar.formatter = LogFormatterSciNotation(base=10.0, labelOnlyBase=False)
        else:
            cbar.locator = MaxNLocator(nbins=7)
        cbar.minorticks_off()
        cbar.update_ticks()
        return cbar

    def _title(self, k: int) -> str:
        a = self.evo.attrs
        proj = str(a.get("projection", "?"))
        head = f"{system_label(self.evo)}, {seed_label(self.evo)}: {PROJECTION_LABELS.get(proj, proj)} plane"
        ep = self.snap_eps[k]
        return (
            f"{head}\nepisode {ep} (snapshot {k + 1}/{len(self.snap_eps)}): "
            f"centre = its end weights, loss on its data"
        )

    def draw(self, k: int) -> None:
        """Draw snapshot k (0-based) into the figure, replacing the previous frame."""
        from matplotlib.lines import Line2D

        ax = self.ax
        for artist in self._artists:
            artist.remove()
        self._artists = []
        z = np.ma.masked_invalid(self.loss[k])
        if self.scale == "log":
            z = np.ma.clip(z, self.levels[0], self.levels[-1])
        cf = ax.contourf(
            self.alpha, self.beta, z, levels=self.levels, norm=self.norm, cmap=self.cmap
        )
        cl = ax.contour(
            self.alpha, self.beta, z, levels=self.levels, colors="k", linewidths=0.3, alpha=0.3
        )
        self._artists += [cf, cl]
        if self._cbar is None:
            self._cbar = self._colorbar(cf)
        ep_now = self.snap_eps[k]
        pa, pb = self.path_a[k], self.path_b[k]
        ok = np.isfinite(pa) & np.isfinite(pb)
        past = ok & (self.episodes <= ep_now)
        future = ok & (self.episodes >= ep_now)
        handles: list[Any] = []
        if self.show_future and future.sum() > 1:
            (fl,) = ax.plot(
                pa[future], pb[future], color="white", lw=0.8, ls=(0, (2, 2)), alpha=0.6, zorder=3
            )
            self._artists.append(fl)
            handles.append(
                Line2D([], [], color="white", lw=0.8, ls=(0, (2, 2)), label="later path")
            )
        (line,) = ax.plot(pa[past], pb[past], color="white", lw=1.3, zorder=4)
        dots = past & ((self.episodes - self.episodes[0]) % self.dot_every == 0)
        sc = ax.scatter(
            pa[dots], pb[dots], s=12, color="k", edgecolors="white", linewidths=0.5, zorder=5
        )
        self._artists += [line, sc]
        handles.append(
            Line2D(
                [], [], color="white", lw=1.3, marker="o", markersize=3.5, markerfacecolor="k",
                markeredgecolor="white",
                label="path so far" + ("" if self.dot_every == 1 else f" (dot every {self.dot_every} ep.)"),
            )
        )  # fmt: skip
        if ok.any():
            i0 = int(np.flatnonzero(ok)[0])
            st = ax.scatter(
                pa[i0], pb[i0], marker="^", s=80, color="tab:green", edgecolors="k", zorder=6,
                label=f"start (episode {int(self.episodes[i0])})",
            )  # fmt: skip
            self._artists.append(st)
            handles.append(st)
        cur = np.flatnonzero(self.episodes == ep_now)
        if cur.size and ok[cur[0]]:
            cm = ax.scatter(
                pa[cur[0]], pb[cur[0]], marker="*", s=170, color="tab:red", edgecolors="k",
                zorder=7, label=f"episode {ep_now} (centre)",
            )  # fmt: skip
            self._artists.append(cm)
            handles.append(cm)
        leg = ax.legend(handles=handles, loc="upper right", fontsize="x-small", framealpha=0.85)
        leg.get_frame().set_facecolor("0.85")
        self._artists.append(leg)
        title = self._title(k)
        if self._title_lines:
            title = balanced_wrap(title, self._title_lines)
        ax.set_title(title, fontsize="medium")  # replaces the previous frame's
        if not self._layout_frozen:
            fit_texts(self.fig)
            self.canvas.draw()
            # Freeze the layout after the first frame: later frames keep the axes in place,
            # and their titles the first one's line count (the room the layout made for it).
            self.fig.set_layout_engine("none")
            self._layout_frozen = True
            self._title_lines = ax.title.get_text().count("\n") + 1

    def rgb(self) -> np.ndarray:
        """The current frame as an (height, width, 3) uint8 array."""
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()


def plot_evolution_frame(
    evo: xr.Dataset,
    episode: int,
    scale: str = "auto",
    levels: int = 30,
    cmap: str = "viridis",
    figsize: tuple[float, float] = (6.4, 4.8),
    dpi: int = 150,
) -> Figure:
    """One animation frame (the snapshot of ``episode``) as a matplotlib Figure.

    The colour scale is the animation's (common to all snapshots), so a saved frame matches the
    GIF. Save with ``fig.savefig(path)`` or :func:`critic_landscape.figures.style.save_to`.
    """
    k = snapshot_index(evo, episode)
    r = FrameRenderer(evo, scale, levels, cmap, figsize, dpi)
    r.draw(k)
    return r.fig


def animate(
    evolution: xr.Dataset | str | Path,
    path: str | Path,
    *,
    fps: float = DEFAULT_FPS,
    hold_last: float = 3.0,
    scale: str = "auto",
    levels: int = 30,
    cmap: str = "viridis",
    figsize: tuple[float, float] = (6.4, 4.8),
    dpi: int = 100,
    show_future: bool = True,
) -> Path:
    """Write an animated GIF of the evolution's frames, one per snapshot, in episode order.

    evolution: a dataset from ``landscape.evolution.evolution_from_run_file`` or an
    evolution file. Each frame:
    filled contours of the snapshot's loss on a colour scale common to all frames (``auto``:
    logarithmic when the losses span more than three decades), colour bar, axes labelled as the
    single landscapes (PCA explained variance), the path up to the snapshot episode (dots, a
    triangle at the start, a star at the current episode = the centre; the later path dashed when
    ``show_future``), and a title with system, seed, projection and episode. fps: frames per
    second; the last frame is shown ``hold_last`` times as long. Pixels: figsize x dpi.
    The file is written atomically (temporary name, then renamed).
    """
    from PIL import Image

    path = check_gif_path(path)
    try:
        fps_v = float(fps)
        hold_v = float(hold_last)
    except (TypeError, ValueError):
        raise CriticLandscapeError(f"fps and hold_last must be numbers, got {fps!r}, {hold_last!r}") from None  # fmt: skip
    if not (math.isfinite(fps_v) and fps_v > 0 and math.isfinite(hold_v) and hold_v >= 1):
        raise CriticLandscapeError(f"need fps > 0 and hold_last >= 1, got {fps!r}, {hold_last!r}")
    evo = open_file(evolution, "evolution") if isinstance(evolution, (str, Path)) else evolution
    renderer = FrameRenderer(evo, scale, levels, cmap, figsize, dpi, show_future)
    frames = []
    for k in range(evo.sizes["snapshot"]):
        renderer.draw(k)
        img = Image.fromarray(renderer.rgb())
        # Max-coverage keeps small markers' colours (median cut merged the red star into the
        # contours: 61/255 off); <= 10/255 per channel on the frames measured.
        frames.append(
            img.quantize(256, method=Image.Quantize.MAXCOVERAGE, dither=Image.Dither.NONE)
        )
    step = max(20, int(round(1000.0 / fps_v)))  # GIF delays are in 10 ms units
    durations = [step] * len(frames)
    durations[-1] = int(round(step * hold_v))
    with atomic_path(path) as tmp:
        frames[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=frames[1:],
            duration=durations,
            loop=0,
            disposal=1,
            optimize=False,
        )
    return path
