"""Self-contained plotly HTML of a landscape surface with its optimization path."""

import base64
import json
import re

import numpy as np
import plotly.io as pio
import pytest
import xarray as xr

from critic_landscape import CriticLandscapeError
from critic_landscape.figures.interactive import DIV_ID, surface_html
from critic_landscape.figures.labels import explained_variance

N_ALPHA, N_BETA, N_EPISODES = 21, 15, 37


def landscape(projection="pca", evr="[0.699, 0.257]"):
    """A synthetic landscape: an anisotropic bowl, loss(alpha, beta) = alpha^2 + 4 beta^2 + 1,
    with a spiral path into its centre. alpha and beta have different lengths, so a
    transposed surface would not fit the coordinates."""
    alpha = np.linspace(-2.0, 2.0, N_ALPHA)
    beta = np.linspace(-1.0, 1.0, N_BETA)
    loss = alpha[:, None] ** 2 + 4.0 * beta[None, :] ** 2 + 1.0
    t = np.linspace(0.0, 1.0, N_EPISODES)
    pa = 1.8 * (1 - t) * np.cos(6 * t)
    pb = 0.9 * (1 - t) * np.sin(6 * t)
    on_plane = pa**2 + 4 * pb**2 + 1.0
    attrs = {
        "projection": projection,
        "reference_episode": N_EPISODES,
        "system": "cartpole",
        "seed": 3,
    }
    if evr is not None:
        attrs["explained_variance_ratio"] = evr
    return xr.Dataset(
        {
            "loss": (("alpha", "beta"), loss),
            "path_alpha": ("episode", pa),
            "path_beta": ("episode", pb),
            "path_loss": ("episode", on_plane + 0.1),
            "path_loss_on_plane": ("episode", on_plane),
        },
        coords={"alpha": alpha, "beta": beta, "episode": np.arange(1, N_EPISODES + 1)},
        attrs=attrs,
    )


def _array(value):
    # plotly serializes numpy arrays as {"dtype", "bdata"} (base64) or as plain lists.
    if isinstance(value, dict) and "bdata" in value:
        arr = np.frombuffer(base64.b64decode(value["bdata"]), dtype=np.dtype(value["dtype"]))
        if "shape" not in value:
            return arr
        shape = value["shape"]
        shape = [int(n) for n in shape.split(",")] if isinstance(shape, str) else shape
        return arr.reshape(shape)
    return np.asarray(value, dtype=float)


def _embedded_data(html):
    # The traces are the first JSON value after the div id in Plotly.newPlot("<id>", [...]).
    match = re.search(r'Plotly\.newPlot\(\s*"' + DIV_ID + r'",\s*', html)
    assert match, "no Plotly.newPlot call for the figure div"
    data, _ = json.JSONDecoder().raw_decode(html, match.end())
    return data


def test_html_is_self_contained_and_carries_the_traces(tmp_path):
    ds = landscape()
    path = tmp_path / "sub" / "surface.html"
    fig = surface_html(ds, path)
    html = path.read_text(encoding="utf-8")
    # plotly.js embedded, nothing fetched at view time.
    assert re.search(r"plotly\.js v\d+\.\d+\.\d+", html)
    assert len(html) > 1_000_000
    assert not re.search(r"<script[^>]*\bsrc\s*=", html, flags=re.IGNORECASE)
    assert not re.search(r"<link[^>]*\bhref\s*=\s*[\"']https?:", html, flags=re.IGNORECASE)
    assert not list(tmp_path.joinpath("sub").glob(".*.tmp"))

    # The traces re-read from the written page: surface oriented z[beta][alpha], full path.
    data = _embedded_data(html)
    surface = next(t for t in data if t["type"] == "surface")
    z = _array(surface["z"])
    assert z.shape == (N_BETA, N_ALPHA)
    np.testing.assert_allclose(z, ds.loss.transpose("beta", "alpha").values)
    path_trace = next(t for t in data if t.get("name", "").startswith("optimization path"))
    assert path_trace["mode"] == "lines+markers"
    for axis, name in (("x", "path_alpha"), ("y", "path_beta"), ("z", "path_loss_on_plane")):
        np.testing.assert_allclose(_array(path_trace[axis]), ds[name].values)
    start = next(t for t in data if t.get("name", "").startswith("start"))
    end = next(t for t in data if t.get("name", "").startswith("end"))
    assert start["name"] == "start (episode 1)" and end["name"] == f"end (episode {N_EPISODES})"
    np.testing.assert_allclose(_array(end["x"]), [ds.path_alpha.values[-1]])

    # The returned figure round-trips through JSON with the same content.
    again = pio.from_json(fig.to_json())
    path_again = next(t for t in again.data if t.name.startswith("optimization path"))
    assert _array(path_again.x).shape == (N_EPISODES,)
    assert again.layout.scene.xaxis.title.text == "alpha: PC1 (69.9% of variance)"
    assert again.layout.scene.yaxis.title.text == "beta: PC2 (25.7% of variance)"
    assert again.data[0].colorbar.title.text == "critic match loss"
    assert "cartpole" in again.layout.title.text and "seed 3" in again.layout.title.text


@pytest.mark.parametrize("evr", ["[0.817, 0.084]", np.array([0.817, 0.084]), [0.817, 0.084, 0.05]])
def test_explained_variance_forms(tmp_path, evr):
    assert explained_variance(landscape(evr=evr))[:2] == pytest.approx([0.817, 0.084])
    fig = surface_html(landscape(evr=evr), tmp_path / "s.html", title="given")
    assert fig.layout.scene.xaxis.title.text == "alpha: PC1 (81.7% of variance)"
    assert fig.layout.title.text == "given"


def test_random_projection_axis_titles_and_transpose_independence(tmp_path):
    ds = landscape(projection="random", evr=None)
    fig = surface_html(ds, tmp_path / "r.html")
    assert fig.layout.scene.xaxis.title.text == "alpha (random direction 1)"
    assert "%" not in fig.layout.scene.yaxis.title.text
    # Storing loss as (beta, alpha) must not change the picture: dims are used by name.
    flipped = ds.assign(loss=ds.loss.transpose("beta", "alpha"))
    fig2 = surface_html(flipped, tmp_path / "r2.html")
    np.testing.assert_array_equal(np.asarray(fig2.data[0].z), np.asarray(fig.data[0].z))


def test_bad_landscape_is_a_user_error(tmp_path):
    with pytest.raises(CriticLandscapeError, match="path_loss_on_plane"):
        surface_html(landscape().drop_vars("path_loss_on_plane"), tmp_path / "x.html")
    assert not (tmp_path / "x.html").exists()


def test_landscape_read_back_from_netcdf(tmp_path):
    # As the landscape rule writes it: attrs pass through write_netcdf, netCDF returns a
    # numeric list attribute as an array.
    from critic_landscape.files.io import open_checked, write_netcdf

    nc = write_netcdf(
        landscape(evr=[0.817, 0.084]), tmp_path / "final.nc", "landscape", "test landscape"
    )
    ds = open_checked(nc, kind="landscape")
    assert isinstance(ds.attrs["explained_variance_ratio"], np.ndarray)
    fig = surface_html(ds, tmp_path / "final.html")
    assert fig.layout.scene.yaxis.title.text == "beta: PC2 (8.4% of variance)"
    assert (tmp_path / "final.html").stat().st_size > 1_000_000


def test_one_page_holds_every_surface_with_plotly_embedded_once(tmp_path):
    from critic_landscape.figures.interactive import DATA_ID, SELECT_ID, surfaces_html

    with_nan = landscape("random", evr=None)
    with_nan["loss"][0, 0] = np.nan  # a diverged surface: NaN must not break the JSON
    entries = [
        ("cartpole", "pca plane, final episode", landscape()),
        ("cartpole", "random plane, final episode", with_nan),
        ("spacecraft </script> <b>", "pca plane, mid episode", landscape()),
    ]
    path = tmp_path / "surfaces.html"
    figs = surfaces_html(entries, path)
    html = path.read_text()
    assert len(figs) == 3
    assert len(re.findall(r"\* plotly\.js v[0-9.]+\s*\n\* Copyright", html)) == 1
    assert not re.search(r"<script[^>]*\ssrc=", html), "the page loads a script"
    menu = re.search(rf'<select id="{SELECT_ID}">(.*?)</select>', html, re.S).group(1)
    assert menu.count("<optgroup") == 2 and menu.count("<option") == 3
    assert "&lt;/script&gt;" in menu  # names are escaped, not markup
    block = re.search(rf'<script type="application/json" id="{DATA_ID}">(.*?)</script>', html, re.S)
    surfaces = json.loads(block.group(1))  # ends at the real closing tag, so "</" was escaped
    assert [s["key"] for s in surfaces] == [f"{g}/{label}" for g, label, _ in entries]
    for surface, (_, _, ds) in zip(surfaces, entries, strict=True):
        z = _array(surface["data"][0]["z"])
        expected = ds["loss"].transpose("beta", "alpha").values
        np.testing.assert_array_equal(np.isnan(z), np.isnan(expected))
        np.testing.assert_allclose(z[~np.isnan(z)], expected[~np.isnan(expected)])
        assert surface["layout"]["title"]["text"].startswith("Critic match loss landscape")


def test_surfaces_page_refuses_no_surfaces_and_repeated_names(tmp_path):
    from critic_landscape.figures.interactive import surfaces_html

    with pytest.raises(CriticLandscapeError, match="at least one"):
        surfaces_html([], tmp_path / "x.html")
    with pytest.raises(CriticLandscapeError, match="repeat"):
        surfaces_html([("a", "b", landscape()), ("a", "b", landscape())], tmp_path / "x.html")
    assert not (tmp_path / "x.html").exists()
