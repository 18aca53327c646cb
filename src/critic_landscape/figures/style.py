"""What every static figure shares: canvas size, text fitting, reading inputs and saving.

Figures are built with the object-oriented API (:class:`matplotlib.figure.Figure`, rendered by
the Agg canvas), never through ``pyplot``, so that no GUI backend or global figure state is
involved and many figures can be made in one process without leaking memory. Every figure has a
fixed size in pixels (``FIGSIZE`` x ``DPI`` unless given), saved without ``bbox_inches="tight"``
so that the pixel size of a PNG is known in advance; ``constrained_layout`` keeps labels inside,
and :func:`fit_texts` wraps a title or label that would still be wider than the canvas. The
texts themselves (names, titles, axis labels) are :mod:`critic_landscape.figures.labels`.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import matplotlib
import xarray as xr
from matplotlib.figure import Figure

from critic_landscape import CriticLandscapeError
from critic_landscape.files.io import atomic_path, open_checked

FIGSIZE: tuple[float, float] = (6.4, 4.8)  # inches
TALL_FIGSIZE: tuple[float, float] = (6.4, 7.2)  # inches, stacked state panels
DPI: int = 150  # PNG pixels per inch: 6.4 x 4.8 in -> 960 x 720 px
FORMATS: tuple[str, ...] = ("png", "pdf")


# --- canvas and text fitting --------------------------------------------------------------------


def new_figure(figsize: tuple[float, float] = FIGSIZE, dpi: int = DPI) -> Figure:
    """A blank Agg figure of ``figsize`` inches at ``dpi`` with constrained layout."""
    return Figure(figsize=figsize, dpi=dpi, layout="constrained")


# a word is a run of non-blank characters; $...$ math stays whole even when it holds blanks
_WORD = re.compile(r"(?:\$[^$]*\$|[^\s$])+")


def wrap_text(text: str, width: int) -> str:
    """``text`` with its lines broken at blanks into lines of at most ``width`` characters.

    Existing line breaks are kept; mathtext (``$...$``) and words longer than ``width`` are
    never split.
    """
    out = []
    for para in text.split("\n"):
        line = ""
        for word in _WORD.findall(para):
            if line and len(line) + 1 + len(word) > width:
                out.append(line)
                line = word
            else:
                line = f"{line} {word}" if line else word
        out.append(line)
    return "\n".join(out)


def _layout_texts(fig: Figure) -> list[Any]:
    # Titles and axis labels are the texts whose length the data decides (system names,
    # episode outcomes); tick labels and legends are sized by matplotlib itself.
    texts = [getattr(fig, "_suptitle", None), *fig.texts]
    for ax in fig.axes:
        for child in (ax, *ax.child_axes):
            texts += [child.title, child.xaxis.label, child.yaxis.label]
            if hasattr(child, "zaxis"):
                texts.append(child.zaxis.label)
    return [t for t in texts if t is not None and t.get_visible() and t.get_text()]


def _lines(text: str) -> int:
    return text.count("\n") + 1


def balanced_wrap(text: str, lines: int) -> str:
    """``text`` wrapped into at most ``lines`` lines of about equal length (see :func:`wrap_text`).

    Returns the narrowest wrapping with that many lines, or the fewest lines possible when
    its words cannot be spread over ``lines``.
    """
    longest = max(len(line) for line in text.split("\n"))
    for width in range(1, longest + 1):
        wrapped = wrap_text(text, width)
        if _lines(wrapped) <= lines:
            return wrapped
    return text


def fit_texts(fig: Figure, rounds: int = 6, margin: float = 4.0) -> Figure:
    """Wrap the titles and axis labels of ``fig`` that would leave the canvas; return ``fig``.

    A constrained layout makes room for a long title by shrinking the axes, but cannot make
    the title narrower than itself: one wider than the figure is cut at both ends. Each round
    lays the figure out, measures every title and label against the room it has (a centred
    text: twice the distance from its centre to the nearer canvas edge, less ``margin``
    pixels) and spreads each one that overflows over one more line than it has; wrapped texts
    get taller, so the layout is run again, until nothing overflows.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    originals: dict[Any, str] = {}
    for _ in range(rounds):
        fig.draw_without_rendering()
        renderer = canvas.get_renderer()
        changed = False
        for text in _layout_texts(fig):
            ext = text.get_window_extent(renderer)
            vertical = abs(text.get_rotation() % 180 - 90) < 1
            lo, hi, size = (ext.y0, ext.y1, ext.height) if vertical else (ext.x0, ext.x1, ext.width)
            end = fig.bbox.height if vertical else fig.bbox.width
            centre = 0.5 * (lo + hi)
            if size <= 2.0 * min(centre, end - centre) - 2.0 * margin:
                continue
            # always re-wrap the text as it was given, so the lines stay balanced
            original = originals.setdefault(text, text.get_text())
            wrapped = balanced_wrap(original, _lines(text.get_text()) + 1)
            if wrapped != text.get_text():
                text.set_text(wrapped)
                changed = True
        if not changed:
            break
    return fig


def no_offset(axis: Any) -> None:
    """Turn off the tick offset text ("+1e6") of a matplotlib axis; labels carry the factor."""
    fmt = axis.get_major_formatter()
    if hasattr(fmt, "set_useOffset"):
        fmt.set_useOffset(False)


# --- reading inputs and saving figures ----------------------------------------------------------


def open_input(path: str | Path, kind: str, required: Sequence[str]) -> xr.Dataset:
    """A figure's input file, checked to be of ``kind`` and to hold ``required`` variables."""
    return open_checked(path, kind=kind, required=required, what=f"{kind} file")


def as_paths(value: str | Path | Sequence[str | Path]) -> list[Path]:
    """One path or several, as a list of paths."""
    if isinstance(value, (str, Path)):
        return [Path(value)]
    return [Path(v) for v in value]


def savefig_reproducibly(fig: Figure, path: str | Path, fmt: str, dpi: float) -> None:
    """``fig.savefig`` with a file's bytes a function of the figure alone: matplotlib stamps
    PDFs and SVGs with the time they were written and gives SVG elements random ids unless told
    not to."""
    metadata = {"CreationDate": None} if fmt == "pdf" else {"Date": None} if fmt == "svg" else None
    with matplotlib.rc_context({"svg.hashsalt": "critic-landscape"}):
        fig.savefig(path, format=fmt, dpi=dpi, metadata=metadata)


def save_figure(
    fig: Figure, stem: str | Path, formats: Iterable[str] = FORMATS, dpi: int | None = None
) -> list[Path]:
    """Save ``fig`` as ``stem.png``, ``stem.pdf`` (any of ``formats``); return the paths.

    A suffix on ``stem`` that is one of ``formats`` is dropped first, so ``save_figure(fig,
    "a.png")`` writes ``a.png`` and ``a.pdf``. The PNG keeps the figure's pixel size.
    """
    stem = Path(stem)
    if stem.suffix.lstrip(".") in set(formats) | set(FORMATS):
        stem = stem.with_suffix("")
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        path = stem.with_name(f"{stem.name}.{fmt}")
        with atomic_path(path) as tmp:
            savefig_reproducibly(fig, tmp, fmt, dpi or fig.dpi)
        paths.append(path)
    return paths


def save_to(fig: Figure, paths: Sequence[str | Path], dpi: int | None = None) -> list[Path]:
    """Save ``fig`` to each of ``paths``, the format taken from each suffix (png, pdf, svg)."""
    out = []
    if len(paths) > 1 and fig.get_layout_engine() is not None:
        # Lay the figure out once for every format: the constrained layout measures every
        # artist's extent, and each savefig would run it again (most of a figure's save time).
        if fig.stale:  # not laid out since its last change (fit_texts leaves it laid out)
            fig.draw_without_rendering()
        fig.set_layout_engine("none")
    for path in paths:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fmt = path.suffix.lstrip(".").lower()
        if not fmt:
            raise CriticLandscapeError(f"figure path {path} has no suffix naming its format")
        with atomic_path(path) as tmp:
            savefig_reproducibly(fig, tmp, fmt, dpi or fig.dpi)
        out.append(path)
    return out
