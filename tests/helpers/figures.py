"""What the figure tests read off a figure or its files: sizes, PDF headers, texts, and texts
drawn outside the canvas."""

from __future__ import annotations

from matplotlib.image import imread


def png_size(path) -> tuple[int, int]:
    """(width, height) in pixels of a PNG."""
    img = imread(path)
    return img.shape[1], img.shape[0]


def assert_pdf(path) -> None:
    data = path.read_bytes()
    assert data.startswith(b"%PDF") and len(data) > 1000


def texts(fig) -> list[str]:
    out = [t.get_text() for t in fig.texts]
    for ax in fig.axes:
        out += [ax.get_title(), ax.get_xlabel(), ax.get_ylabel()]
        if hasattr(ax, "get_zlabel"):
            out.append(ax.get_zlabel())
        legend = ax.get_legend()
        if legend is not None:
            out += [t.get_text() for t in legend.get_texts()]
    return out


def drawn_texts_outside(fig) -> list[str]:
    """Every text artist the canvas actually draws whose window extent leaves the figure."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.text import Text

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    drawn = []
    original = Text.draw

    def recording_draw(self, renderer):
        # tick labels of ticks outside the view exist but are never drawn: only test drawn ones
        original(self, renderer)
        if self.get_visible() and self.get_text().strip():
            drawn.append((self.get_text(), self.get_window_extent(renderer)))

    Text.draw = recording_draw
    try:
        canvas.draw()
    finally:
        Text.draw = original
    assert drawn, "the figure drew no text"
    box = fig.bbox
    tol = 1.0  # pixels: antialiasing of the outermost glyph column
    return [
        f"{text!r} at x {e.x0:.0f}..{e.x1:.0f}, y {e.y0:.0f}..{e.y1:.0f} "
        f"(canvas {box.width:.0f} x {box.height:.0f})"
        for text, e in drawn
        if e.x0 < box.x0 - tol or e.y0 < box.y0 - tol or e.x1 > box.x1 + tol or e.y1 > box.y1 + tol
    ]


LONG_NAME = "spacecraft_slow_critic_with_a_long_variant_name"
