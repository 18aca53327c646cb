"""Every figure of one landscape file, whatever made it (``critic-landscape plot``): an ADHDP or
off-policy critic landscape (kind ``landscape``, any Q head or the heads' mean, the run's own or
a fixed probe batch: the layout is the same) or an actor landscape (kind ``actor_landscape``).

The figures are the pipeline's own (:mod:`critic_landscape.figures.surfaces`,
:mod:`critic_landscape.framework.figures`, :mod:`critic_landscape.figures.interactive`), in its
style: the 2-D contour with the optimization path, the 3-D surface with the path on it, and on
request the offline interactive page.
"""

from __future__ import annotations

from pathlib import Path

from critic_landscape import CriticLandscapeError
from critic_landscape.figures.style import DPI, save_to
from critic_landscape.files.contracts import KIND_ATTR, LANDSCAPE_REQUIRED

# The landscape file kinds ``plot`` draws.
PLOT_KINDS = ("landscape", "actor_landscape")
PLOT_SCALES = ("linear", "log")
PLOT_FORMATS = ("png", "pdf", "svg")


def plot_landscape_file(
    path: str | Path,
    out_dir: str | Path,
    interactive: bool = False,
    scale: str = "linear",
    formats: tuple[str, ...] = ("png",),
    dpi: int = DPI,
) -> list[Path]:
    """Draw ``path``'s contour with path (``contour.<fmt>``) and 3-D surface
    (``surface.<fmt>``) into ``out_dir``, and with ``interactive`` the offline page
    ``surface.html``. Returns the files written (each atomically)."""
    from critic_landscape.files.io import open_checked

    if scale not in PLOT_SCALES:
        raise CriticLandscapeError(f"scale must be one of {', '.join(PLOT_SCALES)}, got {scale!r}")
    bad = [f for f in formats if f not in PLOT_FORMATS]
    if bad or not formats:
        raise CriticLandscapeError(f"formats must be among {', '.join(PLOT_FORMATS)}, got {list(formats)}")  # fmt: skip
    ds = open_checked(path, kind=None, required=LANDSCAPE_REQUIRED, what="landscape file")
    kind = ds.attrs.get(KIND_ATTR)
    if kind not in PLOT_KINDS:
        raise CriticLandscapeError(
            f"{path} is a {kind or 'foreign'} file, not a landscape ({', '.join(PLOT_KINDS)}): "
            "make one with critic-landscape landscape or actor-landscape"
        )
    if set(ds["loss"].dims) != {"alpha", "beta"}:
        raise CriticLandscapeError(f"{path}: loss has dims {ds['loss'].dims}, not (alpha, beta)")
    out_dir = Path(out_dir)
    if kind == "actor_landscape":
        from critic_landscape.framework.figures import plot_actor_contour, plot_actor_surface

        contour = plot_actor_contour(ds, scale=scale, dpi=dpi)
        surface = plot_actor_surface(ds, scale=scale, dpi=dpi)
    else:
        from critic_landscape.figures.surfaces import (
            plot_landscape_contour,
            plot_landscape_surface,
        )

        episode = ds.attrs.get("reference_episode_label")
        episode = episode if episode in ("final", "mid") else None
        contour = plot_landscape_contour(ds, episode, scale=scale, dpi=dpi)
        surface = plot_landscape_surface(ds, episode, scale=scale, dpi=dpi, path=True)
    written = save_to(contour, [out_dir / f"contour.{f}" for f in formats])
    written += save_to(surface, [out_dir / f"surface.{f}" for f in formats])
    if interactive:
        from critic_landscape.figures.interactive import surface_html

        page = out_dir / "surface.html"
        surface_html(ds, page)
        written.append(page)
    return written
