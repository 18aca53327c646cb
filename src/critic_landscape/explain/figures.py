"""The page's figures, drawn by the package's figure makers from the analyses' files (or, in
the pipeline, the representative's PNGs the workflow already drew): name -> PNG bytes.

Names: ``training`` (and ``critic_loss`` for ADHDP), ``evaluation`` (pipeline off-policy
runs), ``landscape_{own,probe}_{episode}``, ``td_spectrum``, ``truth``, ``closed_loop``,
``actor_{episode}``.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Mapping
from pathlib import Path

from matplotlib.figure import Figure

from critic_landscape.explain.plan import ExplainPlan
from critic_landscape.figures.style import FIGSIZE, fit_texts, new_figure, savefig_reproducibly

DPI = 110
#: the widest an embedded PNG of the workflow's is kept [pixels]: its 150-dpi figures are
#: halved, so that the Snakemake report, which embeds every page, stays small
EMBED_WIDTH = 800


def shrunk_png(path: str | Path, width: int = EMBED_WIDTH) -> bytes:
    """A PNG file's bytes, its pixels averaged in k x k blocks (k the smallest integer that
    brings it within ``width``)."""
    import matplotlib.image
    import numpy as np

    image = matplotlib.image.imread(path)
    k = -(-image.shape[1] // width)
    if k <= 1:
        return Path(path).read_bytes()
    h, w = (image.shape[0] // k) * k, (image.shape[1] // k) * k
    blocks = image[:h, :w].reshape(h // k, k, w // k, k, image.shape[2]).mean(axis=(1, 3))
    buffer = io.BytesIO()
    matplotlib.image.imsave(buffer, np.clip(blocks, 0, 1), format="png")
    return buffer.getvalue()


def png_bytes(fig: Figure, dpi: int = DPI) -> bytes:
    buffer = io.BytesIO()
    savefig_reproducibly(fig, buffer, "png", dpi)
    return buffer.getvalue()


def _label(plan: ExplainPlan, ep: int) -> str | None:
    """final or mid for the figure titles (the makers' own wording), else None."""
    names = {v: k for k, v in plan.landmarks.items()}
    return names.get(ep) if names.get(ep) in ("final", "mid") else None


def _replay_training(run, system: str) -> Figure:
    """Episode return and length of a run recorded outside the pipeline (no control period)."""
    from critic_landscape.figures.labels import run_title

    run.attrs.setdefault("system", system)
    fig = new_figure((FIGSIZE[0], FIGSIZE[1] * 1.3), DPI)
    top, bottom = fig.subplots(2, 1, sharex=True)
    ep = run["episode"].values
    top.plot(ep, run["episode_return"].values, "-o", ms=2, lw=1.0)
    top.set_ylabel("episode return [1]")
    bottom.plot(ep, run["episode_length"].values, "-o", ms=2, lw=1.0, color="C1")
    bottom.set_ylabel("episode length [steps]")
    bottom.set_xlabel("episode")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    fig.suptitle(run_title(run, "training"))
    return fit_texts(fig)


def makers(plan: ExplainPlan, files: Mapping[str, Path],
           outcome: str | None) -> dict[str, Callable[[], Figure]]:  # fmt: skip
    """name -> a function drawing that figure, for the figures the files allow."""
    from critic_landscape.files.io import open_file

    out: dict[str, Callable[[], Figure]] = {}
    if plan.adhdp:
        from critic_landscape.figures.training_run import plot_critic_loss, plot_episode_lengths

        out["training"] = lambda: plot_episode_lengths(open_file(plan.run, "run"), dpi=DPI)
        out["critic_loss"] = lambda: plot_critic_loss(open_file(plan.run, "run"), dpi=DPI)
    else:
        from critic_landscape.figures.offpolicy import evaluation_figure, training_figure

        run = open_file(plan.run, "offpolicy_run")
        if "control_period" in run.attrs and "config" in run.attrs:
            out["training"] = lambda: training_figure(open_file(plan.run, "offpolicy_run"), DPI)
            if "eval_state" in run:
                out["evaluation"] = lambda: evaluation_figure(open_file(plan.run, "offpolicy_run"), DPI)  # fmt: skip
        elif "episode_return" in run:
            out["training"] = lambda: _replay_training(
                open_file(plan.run, "offpolicy_run"), plan.system
            )
    from critic_landscape.figures.surfaces import plot_landscape_contour
    from critic_landscape.framework.figures import plot_actor_contour

    for batch in ("own", "probe"):
        for ep in plan.landmarks.values():
            name = f"landscape_{batch}_{ep}"
            if name in files and _defined(files[name]):
                out[name] = lambda p=files[name], e=ep: plot_landscape_contour(
                    open_file(p, "landscape"), _label(plan, e), dpi=DPI
                )
    if "td_spectrum" in files:
        from critic_landscape.td_spectrum.figures import SPECTRUM_REQUIRED, run_spectrum_figure

        ds = open_file(files["td_spectrum"], "td_spectrum")
        if all(v in ds for v in SPECTRUM_REQUIRED):
            out["td_spectrum"] = lambda: run_spectrum_figure(
                open_file(files["td_spectrum"], "td_spectrum"), DPI
            )
    truths = [files[f"truth_{b}"] for b in ("own", "probe", "onpolicy") if f"truth_{b}" in files]
    if truths:
        from critic_landscape.truth.figures import truth_run_figure

        held = set()
        for path in truths:
            held |= {int(e) for e in open_file(path, "truth")["episode"].values}
        panels = [e for e in plan.landmarks.values() if e in held]
        out["truth"] = lambda: truth_run_figure(truths, panels, dpi=DPI)
    if "closed_loop" in files and "truth_probe" in files and outcome and plan.seed is not None:
        from critic_landscape.truth.figures import truth_summary_figure

        out["closed_loop"] = lambda: truth_summary_figure(
            [files["truth_probe"]], [files["closed_loop"]], {plan.seed: outcome}, "probe", DPI
        )
    for ep in plan.landmarks.values():
        if f"actor_{ep}" in files:
            out[f"actor_{ep}"] = lambda p=files[f"actor_{ep}"], e=ep: plot_actor_contour(
                open_file(p, "actor_landscape"), _label(plan, e), dpi=DPI
            )
    return out


def _defined(path: Path) -> bool:
    """Whether a landscape file holds a loss grid (a comparable one may be undefined)."""
    import netCDF4

    with netCDF4.Dataset(path, "r") as nc:
        return "loss" in nc.variables and "undefined_reason" not in nc.ncattrs()


def draw_figures(plan: ExplainPlan, files: Mapping[str, Path], outcome: str | None,
                 drawn: Mapping[str, Path] | None = None) -> dict[str, bytes]:  # fmt: skip
    """name -> PNG bytes of every figure the files allow; ``drawn`` (name -> PNG) are embedded
    (:func:`shrunk_png`) instead of drawn again (the pipeline's own figures)."""
    drawn = drawn or {}
    out = {}
    for name, make in makers(plan, files, outcome).items():
        out[name] = shrunk_png(drawn[name]) if name in drawn else png_bytes(make())
    return out
