"""``critic-landscape explain``: refusals before any work, the page's numbers against
summary.json, the findings lookup, the page rendered by headless Chromium, and (slow) the whole
command on an ADHDP and an off-policy run, the same numbers whatever --jobs is."""

from __future__ import annotations

import dataclasses
import json
from html.parser import HTMLParser
from pathlib import Path

import pytest
import yaml
from helpers.browser import render

from critic_landscape import CriticLandscapeError
from critic_landscape.cli.main import main
from critic_landscape.explain.analyses import run_analyses
from critic_landscape.explain.build import NOT_MADE, explain_run, summary_of, write_explanation
from critic_landscape.explain.findings import NOT_COVERED, NOT_TESTED
from critic_landscape.explain.page import verdict_table
from critic_landscape.explain.plan import PIPELINE_DEFAULTS, make_plan

ROOT = Path(__file__).resolve().parents[1]
# the analyses the fast set leaves out: the truth's rollouts and the TD spectrum take most of
# the command's time (the slow set runs them)
SLOW_ANALYSES = ("truth_", "td_spectrum")


class PageNumbers(HTMLParser):
    """The number cells (id, episode) -> (data-value, text), figure captions and image alts."""

    def __init__(self) -> None:
        super().__init__()
        self.cells: dict[tuple[str, str], list] = {}
        self.captions: list[str] = []
        self.images: list[dict] = []
        self._open: list | None = None
        self._caption: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "td" and "data-id" in a:
            self._open = [a["data-value"], ""]
            self.cells[(a["data-id"], a["data-episode"])] = self._open
        elif tag == "figcaption":
            self._caption = []
        elif tag == "img":
            self.images.append(a)

    def handle_endtag(self, tag):
        if tag == "td":
            self._open = None
        if tag == "figcaption" and self._caption is not None:
            self.captions.append("".join(self._caption))
            self._caption = None

    def handle_data(self, data):
        if self._open is not None:
            self._open[1] += data
        if self._caption is not None:
            self._caption.append(data)


def page_numbers(path: Path) -> PageNumbers:
    parser = PageNumbers()
    parser.feed(path.read_text())
    return parser


@pytest.fixture(scope="module")
def cheap_page(trained_cartpole_run, tmp_path_factory):
    """The page of the tiny cart-pole run with the fast analyses only: (folder, summary)."""
    out = tmp_path_factory.mktemp("explain")
    plan = make_plan(trained_cartpole_run)
    plan = dataclasses.replace(
        plan, analyses=[a for a in plan.analyses if not a.name.startswith(SLOW_ANALYSES)]
    )
    files = run_analyses(plan, out / "data", jobs=1, quiet=True)
    return out, write_explanation(plan, files, out)


def test_refuses_a_file_that_is_no_run(tmp_path, capsys):
    text = tmp_path / "notes.nc"
    text.write_text("not NetCDF")
    out = tmp_path / "page"
    assert main(["explain", "--run", str(text), "--out", str(out)]) == 2
    assert "is not a run file" in capsys.readouterr().err
    assert not out.exists()  # refused before any work
    from helpers.datasets import make_landscape, write

    landscape = tmp_path / "landscape.nc"
    write(make_landscape(), landscape, "landscape")
    with pytest.raises(CriticLandscapeError, match="landscape file, not a run file"):
        make_plan(landscape)


def test_refuses_an_episode_the_run_lacks(run_file, tmp_path, capsys):
    run = run_file(style="training")
    out = tmp_path / "page"
    assert main(["explain", "--run", str(run), "--out", str(out), "--episodes", "early,9999"]) == 2
    assert "has no episode 9999" in capsys.readouterr().err
    with pytest.raises(CriticLandscapeError, match="not early, mid, final or an episode number"):
        make_plan(run, "first")
    assert not out.exists()


def test_refuses_a_folder_that_holds_something_else(run_file, tmp_path, capsys):
    out = tmp_path / "page"
    out.mkdir()
    (out / "thesis.tex").write_text("mine")
    assert main(["explain", "--run", str(run_file()), "--out", str(out)]) == 2
    assert "holds something else (thesis.tex)" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["thesis.tex"]


def test_page_carries_the_summary_numbers(cheap_page):
    out, summary = cheap_page
    assert json.loads((out / "summary.json").read_text()) == json.loads(json.dumps(summary))
    page = page_numbers(out / "index.html")
    expected = {(m["id"], ep): v for m in summary["measurements"] for ep, v in m["values"].items()}
    assert expected and set(page.cells) == set(expected)
    for key, value in expected.items():
        shown_value, text = page.cells[key]
        assert (None if shown_value == "null" else float(shown_value)) == value, key
        assert text == ("n/a" if value is None else f"{value:.3g}"), key
    assert page.captions == [f["caption"] for f in summary["figures"]]
    assert len(page.images) == len(summary["figures"]) >= 8
    assert all(img["src"].startswith("data:image/png;base64,") for img in page.images)
    # every landmark's own-batch landscape either drawn or named absent with its reason
    absent = " ".join(a["section"] for a in summary["absent"])
    for ep in summary["landmarks"].values():
        assert f"landscape_own_{ep}" in summary["analyses"] or f"episode {ep}" in absent


# in the slow set: a fresh machine has no Chromium, and the README's test command must pass there
@pytest.mark.slow
def test_page_renders_in_chromium(cheap_page):
    out, summary = cheap_page
    dom, stderr = render(out / "index.html")
    assert 'data-checked="yes"' in dom, dom[-2000:]
    assert 'data-errors="[]"' in dom, dom[-2000:]
    page = PageNumbers()
    page.feed(dom)
    states = [img.get("data-state") for img in page.images]
    assert states == ["loaded"] * len(summary["figures"]), states
    assert "CONSOLE" not in stderr, stderr[-2000:]


@pytest.mark.slow
def test_render_check_sees_a_broken_image_and_an_error(tmp_path):
    """The check above is no formality: a missing image and a script error are caught."""
    page = tmp_path / "bad.html"
    page.write_text(
        '<!DOCTYPE html><html><head></head><body><img alt="x" src="missing.png">'
        "<script>console.error('boom'); undefinedFunction();</script></body></html>"
    )
    dom, stderr = render(page)
    parser = PageNumbers()
    parser.feed(dom)
    assert [img.get("data-state") for img in parser.images] == ["broken"]
    assert "boom" in dom and "undefinedFunction" in dom
    assert "CONSOLE" in stderr


def test_findings_are_read_not_typed(trained_cartpole_run, cheap_page, tmp_path):
    out, summary = cheap_page
    plan = make_plan(trained_cartpole_run)
    files = {k: out / v for k, v in summary["analyses"].items()}
    first = summary["measurements"][0]
    ep = next(e for e, v in first["values"].items() if v is not None)
    table = tmp_path / "findings.csv"
    table.write_text(
        "configuration,landmark,candidate,gain,gain_low,gain_high,label\n"
        f"cartpole,{ep},{first['id']},0.061,0.012,0.109,adds (FDR 0.10)\n"
    )
    found = summary_of(plan, files, table)
    rows = {m["id"]: m["finding"] for m in found["measurements"]}
    assert rows[first["id"]]["rows"] == [{"landmark": int(ep), "gain": 0.061, "gain_low": 0.012,
                                          "gain_high": 0.109, "label": "adds (FDR 0.10)"}]  # fmt: skip
    others = [f for i, f in rows.items() if i != first["id"]]
    assert others and all(f["text"] == NOT_TESTED for f in others)
    html = verdict_table(found)
    assert "gain 0.061 [0.012, 0.109], adds (FDR 0.10)" in html
    # without a table, or a table of other configurations: uncovered, said plainly
    assert all(m["finding"]["text"] == NOT_COVERED for m in summary["measurements"])
    table.write_text(
        "configuration,landmark,candidate,gain,gain_low,gain_high,label\n"
        "spacecraft,1,td_spectral_abscissa,0.2,0.1,0.3,adds (FDR 0.10)\n"
    )
    other = summary_of(plan, files, table)
    assert all(m["finding"]["text"] == NOT_COVERED for m in other["measurements"])
    assert verdict_table(other).count(NOT_COVERED) == len(other["measurements"])
    bad = tmp_path / "bad.csv"
    bad.write_text("configuration,gain\ncartpole,0.1\n")
    with pytest.raises(CriticLandscapeError, match="lacks the columns"):
        summary_of(plan, files, bad)


def test_defaults_are_the_pipelines():
    config = yaml.safe_load((ROOT / "config.yaml").read_text())
    assert PIPELINE_DEFAULTS == {
        "projection": config["tables"]["projection"],
        "early_episode": config["comparable"]["early_episodes"][0],
        "comparable_resolution": config["comparable"]["resolution"],
        "truth_probe_size": config["truth"]["probe_size"],
        "closed_loop_starts": config["truth"]["starts"],
    }


@pytest.mark.slow
def test_whole_command_same_numbers_whatever_jobs(trained_cartpole_run, tmp_path):
    one = explain_run(trained_cartpole_run, tmp_path / "one", jobs=1, quiet=True)
    two = explain_run(trained_cartpole_run, tmp_path / "two", jobs=2, quiet=True)
    assert one["measurements"] == two["measurements"]
    ids = {m["id"] for m in one["measurements"]}
    assert {"td_spectral_abscissa", "truth_probe_spearman", "truth_own_actor_agreement",
            "closed_loop_roa_share", "actor_sharpness"} <= ids  # fmt: skip
    assert {f["name"] for f in one["figures"]} >= {"td_spectrum", "truth", "closed_loop"}
    # a previous explanation's folder is taken again
    again = explain_run(trained_cartpole_run, tmp_path / "one", jobs=2, quiet=True)
    assert again["measurements"] == one["measurements"]


@pytest.mark.slow
def test_offpolicy_run_names_the_absent_sections(sac_spacecraft_300, tmp_path):
    run, _ = sac_spacecraft_300
    summary = explain_run(run, tmp_path / "page", jobs=2, episodes="final", quiet=True)
    absent = {a["section"]: a["why"] for a in summary["absent"]}
    assert {"probe landscapes", "the critic against the truth", "the closed loop"} <= set(absent)
    assert "landscape_own_sharpness" in {m["id"] for m in summary["measurements"]}
    text = (tmp_path / "page" / "index.html").read_text()
    for section, why in absent.items():
        assert section in text and why.replace("'", "&#x27;") in text


def test_pipeline_page_reads_the_workflows_files(trained_cartpole_run, cheap_page, tmp_path):
    """Rule explain's page: the files by the workflow's names (episodes as its wildcards spell
    them), a PNG it drew embedded rather than drawn again; the same numbers as the command's."""
    import base64

    from matplotlib.figure import Figure

    from critic_landscape.explain.build import pipeline_explanation
    from critic_landscape.explain.figures import shrunk_png

    out, summary = cheap_page
    token = {str(ep): label for label, ep in summary["landmarks"].items() if label in ("mid", "final")}  # fmt: skip
    files = {}
    for name, filename in summary["analyses"].items():
        stem, _, ep = name.rpartition("_")
        if stem in ("landscape_own", "landscape_probe", "actor"):
            name = f"{stem}_{token.get(ep, ep)}"
        files[name] = out / filename
    assert any(name.endswith("_final") for name in files)
    drawn = tmp_path / "episode_lengths.png"
    fig = Figure(figsize=(6.4, 4.8), dpi=150)
    fig.add_subplot().plot([0, 1], [1, 0])
    fig.savefig(drawn)
    episodes = ",".join(str(e) for e in summary["landmarks"].values())
    page = pipeline_explanation(trained_cartpole_run, files, {"training": drawn}, tmp_path / "page", episodes)  # fmt: skip
    assert page["measurements"] == summary["measurements"]
    # the analyses the cheap page left out are named absent, as a config without them would be
    left_out = {a.title for a in make_plan(trained_cartpole_run).analyses if a.name.startswith(SLOW_ANALYSES)}  # fmt: skip
    assert {a["section"] for a in page["absent"] if a["why"] == NOT_MADE} == left_out
    html = (tmp_path / "page" / "index.html").read_text()
    assert base64.b64encode(shrunk_png(drawn)).decode() in html
    assert len(shrunk_png(drawn)) < drawn.stat().st_size  # 960 px wide: halved


def test_the_study_s_own_rows_are_found_by_system_and_candidate(
    trained_cartpole_run, cheap_page, tmp_path
):
    """findings.csv as rule forecast writes it: the configuration named by its protocol id,
    the system beside it, the study's candidate names (forecast.schema)."""
    out, summary = cheap_page
    plan = make_plan(trained_cartpole_run)
    files = {k: out / v for k, v in summary["analyses"].items()}
    roa = next(m for m in summary["measurements"] if m["id"] == "closed_loop_roa_share")
    ep = next(e for e, v in roa["values"].items() if v is not None)
    table = tmp_path / "findings.csv"
    table.write_text(
        "configuration,system,landmark,candidate,gain,gain_low,gain_high,label\n"
        f"C1,cartpole,{ep},roa_share,0.02,-0.01,0.04,adds less than 0.05 (95 %)\n"
    )
    rows = {m["id"]: m["finding"] for m in summary_of(plan, files, table)["measurements"]}
    assert rows["closed_loop_roa_share"]["rows"][0]["gain"] == 0.02
    assert rows["closed_loop_roa_share"]["rows"][0]["label"].startswith("adds less")
