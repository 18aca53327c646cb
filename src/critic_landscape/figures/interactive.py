"""Interactive 3-D view of a critic match loss landscape, as one self-contained HTML file.

:func:`surface_html` draws ``loss(alpha, beta)`` of a landscape file as a plotly surface with
the critic's optimization path on it, and writes an HTML page that embeds plotly.js itself:
it opens offline, with no script fetched from a CDN.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from critic_landscape import CriticLandscapeError
from critic_landscape.figures.labels import explained_variance
from critic_landscape.files.io import atomic_path

#: HTML element id of the figure's div (lets tests and scripts find the embedded data).
DIV_ID = "critic-landscape-surface"

_REQUIRED = ("loss", "path_alpha", "path_beta", "path_loss_on_plane")


def _axis_titles(ds: xr.Dataset) -> tuple[str, str]:
    # PCA axes carry the share of the trajectory variance their component explains.
    projection = str(ds.attrs.get("projection", "")).lower()
    evr = explained_variance(ds) if projection == "pca" else None
    if evr is not None and len(evr) >= 2:
        return (
            f"alpha: PC1 ({100 * evr[0]:.1f}% of variance)",
            f"beta: PC2 ({100 * evr[1]:.1f}% of variance)",
        )
    if projection:
        return f"alpha ({projection} direction 1)", f"beta ({projection} direction 2)"
    return "alpha", "beta"


def _check(ds: xr.Dataset) -> None:
    missing = [name for name in (*_REQUIRED, "alpha", "beta") if name not in ds.variables]
    if missing:
        raise CriticLandscapeError(f"landscape lacks variable(s) {', '.join(missing)}")
    if set(ds["loss"].dims) != {"alpha", "beta"}:
        raise CriticLandscapeError(
            f"landscape loss must have dims (alpha, beta), has {ds['loss'].dims}"
        )
    for name in _REQUIRED[1:]:
        if ds[name].dims != ("episode",):
            raise CriticLandscapeError(
                f"landscape {name} must have the single dim episode, has {ds[name].dims}"
            )


def surface_figure(landscape_ds: xr.Dataset, title: str | None = None) -> Any:
    """The plotly figure of :func:`surface_html` (a ``plotly.graph_objects.Figure``).

    Traces, in order: the surface ``loss(alpha, beta)`` (z[beta][alpha], as plotly wants
    rows along y), the path ``(path_alpha, path_beta, path_loss_on_plane)`` as a line with
    a marker per recorded episode, its start and end as larger markers, the centre (the
    reference episode's weights, alpha = beta = 0) and, hidden until toggled in the legend,
    ``path_loss`` (the loss of the recorded weights themselves, off the plane).
    """
    import plotly.graph_objects as go

    ds = landscape_ds
    _check(ds)
    alpha = ds["alpha"].to_numpy().astype(float)
    beta = ds["beta"].to_numpy().astype(float)
    z = ds["loss"].transpose("beta", "alpha").to_numpy().astype(float)  # z[j, i] = L(a_i, b_j)
    pa = ds["path_alpha"].to_numpy().astype(float)
    pb = ds["path_beta"].to_numpy().astype(float)
    pz = ds["path_loss_on_plane"].to_numpy().astype(float)
    episodes = ds["episode"].to_numpy() if "episode" in ds.coords else np.arange(1, pa.size + 1)
    if pa.size == 0:
        raise CriticLandscapeError("landscape has an empty optimization path")
    xt, yt = _axis_titles(ds)
    hover = "alpha %{x:.4g}<br>beta %{y:.4g}<br>loss %{z:.4g}"
    ep_hover = "episode %{text}<br>" + hover + "<extra></extra>"
    fig = go.Figure()
    fig.add_trace(
        go.Surface(
            x=alpha,
            y=beta,
            z=z,
            colorscale="Viridis",
            opacity=0.92,
            name="critic match loss",
            colorbar={"title": {"text": "critic match loss", "side": "right"}},
            hovertemplate=hover + "<extra></extra>",
            contours={"z": {"show": True, "usecolormap": True}},
        )
    )
    fig.add_trace(
        go.Scatter3d(
            x=pa,
            y=pb,
            z=pz,
            mode="lines+markers",
            name=f"optimization path ({pa.size} episodes, loss on plane)",
            line={"color": "crimson", "width": 5},
            marker={"size": 2.5, "color": "crimson"},
            text=[str(e) for e in episodes],
            hovertemplate=ep_hover,
        )
    )
    for idx, label, symbol, colour in ((0, "start", "diamond", "white"), (-1, "end", "x", "red")):
        fig.add_trace(
            go.Scatter3d(
                x=[pa[idx]],
                y=[pb[idx]],
                z=[pz[idx]],
                mode="markers+text",
                name=f"{label} (episode {episodes[idx]})",
                marker={
                    "size": 7,
                    "symbol": symbol,
                    "color": colour,
                    "line": {"color": "black", "width": 2},
                },
                text=[label],
                textposition="top center",
                hovertemplate=f"{label}, " + ep_hover.replace("%{text}", str(episodes[idx])),
            )
        )
    if 0.0 >= alpha.min() and 0.0 <= alpha.max() and 0.0 >= beta.min() and 0.0 <= beta.max():
        centre = ds["loss"].interp(alpha=0.0, beta=0.0).item()
        ref = ds.attrs.get("reference_episode", "?")
        fig.add_trace(
            go.Scatter3d(
                x=[0.0],
                y=[0.0],
                z=[centre],
                mode="markers",
                name=f"centre (reference episode {ref})",
                marker={"size": 5, "symbol": "circle", "color": "black"},
                hovertemplate="centre<br>" + hover + "<extra></extra>",
            )
        )
    if "path_loss" in ds.variables:
        fig.add_trace(
            go.Scatter3d(
                x=pa,
                y=pb,
                z=ds["path_loss"].to_numpy().astype(float),
                mode="lines",
                name="loss of the recorded weights (off the plane)",
                line={"color": "orange", "width": 3, "dash": "dash"},
                text=[str(e) for e in episodes],
                hovertemplate=ep_hover,
                visible="legendonly",
            )
        )
    if title is None:
        parts = [
            str(ds.attrs[k]) if k != "seed" else f"seed {ds.attrs[k]}"
            for k in ("system", "seed")
            if k in ds.attrs
        ]
        if ds.attrs.get("outcome"):
            parts.append(str(ds.attrs["outcome"]))
        if "projection" in ds.attrs:
            parts.append(f"{ds.attrs['projection']} plane")
        if "reference_episode" in ds.attrs:
            parts.append(f"reference episode {ds.attrs['reference_episode']}")
        title = "Critic match loss landscape" + (": " + ", ".join(parts) if parts else "")
    fig.update_layout(
        title={"text": title},
        scene={
            "xaxis": {"title": {"text": xt}},
            "yaxis": {"title": {"text": yt}},
            "zaxis": {"title": {"text": "critic match loss"}},
        },
        legend={"x": 0.0, "y": 1.0, "bgcolor": "rgba(255,255,255,0.7)"},
        margin={"l": 0, "r": 0, "t": 50, "b": 0},
    )
    return fig


def surface_html(landscape_ds: xr.Dataset, path: str | Path, title: str | None = None) -> Any:
    """Write the landscape as an interactive 3-D surface with its optimization path.

    landscape_ds: a landscape Dataset (see ``docs/architecture.md``): coords ``alpha``,
    ``beta``; ``loss(alpha, beta)``; ``path_alpha``, ``path_beta``, ``path_loss_on_plane``
    (and optionally ``path_loss``) over ``episode``; attrs ``projection``,
    ``reference_episode``, ``explained_variance_ratio`` (PCA: axis titles give the
    percentages), ``system``, ``seed``. path: the HTML file, written atomically; plotly.js is
    embedded (about 5 MB), so the page needs no network. The figure's div has id
    :data:`DIV_ID`. Returns the ``plotly.graph_objects.Figure``.
    """
    fig = surface_figure(landscape_ds, title)
    with atomic_path(path) as tmp:
        fig.write_html(
            tmp,
            include_plotlyjs=True,
            include_mathjax=False,
            full_html=True,
            div_id=DIV_ID,
            config={"displaylogo": False, "responsive": True},
        )
    return fig


#: HTML element id of the surface selector of :func:`surfaces_html`.
SELECT_ID = "critic-landscape-surface-choice"
#: HTML element id of the JSON block holding every figure of :func:`surfaces_html`.
DATA_ID = "critic-landscape-surfaces"

_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ font-family: sans-serif; margin: 0.6em 1em; }}
header {{ display: flex; flex-wrap: wrap; align-items: baseline; gap: 0.4em 1.2em; }}
h1 {{ font-size: 1.2em; margin: 0; }}
select {{ font-size: 1em; max-width: 100%; }}
#{div_id} {{ width: 100%; height: calc(100vh - 5em); min-height: 420px; }}
.note {{ color: #555; font-size: 0.85em; }}
</style>
<script type="text/javascript">{plotlyjs}</script>
</head>
<body>
<header>
<h1>{title}</h1>
<label>surface <select id="{select_id}">{options}</select></label>
<span class="note">{count} surfaces; drag to rotate, scroll to zoom, click a legend entry to
show or hide it. plotly.js {version} is embedded once: the page works offline.</span>
</header>
<div id="{div_id}"></div>
<script type="application/json" id="{data_id}">{figures}</script>
<script type="text/javascript">
(function () {{
  var figures = JSON.parse(document.getElementById("{data_id}").textContent);
  var choice = document.getElementById("{select_id}");
  var config = {{"displaylogo": false, "responsive": true}};
  function show(i) {{
    var fig = figures[i];
    Plotly.react("{div_id}", fig.data, fig.layout, config);
    choice.value = String(i);
    if (history.replaceState) {{ history.replaceState(null, "", "#" + fig.key); }}
  }}
  function fromHash() {{
    var key = decodeURIComponent(location.hash.slice(1));
    for (var i = 0; i < figures.length; i++) {{ if (figures[i].key === key) return i; }}
    return 0;
  }}
  choice.addEventListener("change", function () {{ show(Number(choice.value)); }});
  show(fromHash());
}})();
</script>
</body>
</html>
"""


def _escape(text: str) -> str:
    return (
        str(text)
        .replace("&", "&amp;")
        .replace("<", "&lt;")
        .replace(">", "&gt;")
        .replace('"', "&quot;")
    )


def surfaces_html(
    surfaces: Any,
    path: str | Path,
    title: str = "Critic match loss landscapes",
) -> list[Any]:
    """Write many landscapes as one interactive page, with plotly.js embedded once.

    surfaces: a sequence of ``(group, label, landscape_ds)``; a selector lists the labels
    under their groups (e.g. system, then "pca plane, final episode") and shows one surface
    at a time in one WebGL view (a page of many 3-D plots would exceed the browser's WebGL
    contexts). Each surface is :func:`surface_figure` of its landscape. The page's address
    fragment (``#group/label``) names the surface shown, so a link can open a given one.
    plotly.js (about 5 MB) is inlined once whatever the number of surfaces, so the page needs
    no network and a report that embeds it carries the library once. Written atomically.
    Returns the ``plotly.graph_objects.Figure`` of every surface.
    """
    import plotly.io as pio
    from plotly.offline import get_plotlyjs

    entries = list(surfaces)
    if not entries:
        raise CriticLandscapeError("surfaces_html needs at least one landscape")
    figs, records, options = [], [], []
    groups: dict[str, list[str]] = {}
    for i, entry in enumerate(entries):
        try:
            group, label, ds = entry
        except (TypeError, ValueError):
            raise CriticLandscapeError(
                f"surface {i}: expected (group, label, landscape), got {type(entry).__name__}"
            ) from None
        fig = surface_figure(ds)
        figs.append(fig)
        record = json.loads(pio.to_json(fig, validate=False))
        record["key"] = f"{group}/{label}"
        records.append(record)
        # a closed menu shows the option alone: name the group in it too
        text = _escape(f"{group}: {label}")
        groups.setdefault(str(group), []).append(f'<option value="{i}">{text}</option>')
    keys = [r["key"] for r in records]
    if len(set(keys)) != len(keys):
        raise CriticLandscapeError(f"surfaces_html: (group, label) pairs repeat: {keys}")
    for group, opts in groups.items():
        options.append(f'<optgroup label="{_escape(group)}">{"".join(opts)}</optgroup>')
    # "</" inside the JSON would end its <script> element early
    figures = json.dumps(records, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    plotlyjs = get_plotlyjs()
    version = re.search(r"plotly\.js v([0-9][0-9A-Za-z.+-]*)", plotlyjs[:200])
    page = _PAGE.format(
        title=_escape(title),
        plotlyjs=plotlyjs,
        version=version.group(1) if version else "",
        select_id=SELECT_ID,
        data_id=DATA_ID,
        div_id=DIV_ID,
        options="".join(options),
        count=len(records),
        figures=figures,
    )
    with atomic_path(path) as tmp:
        Path(tmp).write_text(page, encoding="utf-8")
    return figs
