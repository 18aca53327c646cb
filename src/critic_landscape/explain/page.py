"""The page: one self-contained HTML file (inline style, figures embedded as base64 PNGs, no
script, nothing fetched), from the summary (:func:`explain.build.summary_of`) and the figures.

Every number cell carries its exact value in ``data-value`` beside the shown text, so that a
reader (tests/test_explain.py) checks the page against summary.json.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping
from typing import Any

from critic_landscape.explain.captions import fmt

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1180px; margin: 1.5em auto; padding: 0 1em;
       color: #222; line-height: 1.4; }
h1 { font-size: 1.5em; margin-bottom: 0.2em; } h2 { margin-top: 1.6em; border-bottom: 1px solid #ccc; }
.outcome { font-size: 1.1em; } .converged { color: #1a7f37; } .failed { color: #c2410c; }
table { border-collapse: collapse; font-size: 0.9em; width: 100%; }
th, td { border: 1px solid #ddd; padding: 0.25em 0.5em; vertical-align: top; }
th { background: #f4f4f4; text-align: left; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
td.section { color: #555; } td.study { color: #444; font-size: 0.95em; }
.figures { display: grid; grid-template-columns: repeat(auto-fill, minmax(520px, 1fr)); gap: 1em; }
figure { margin: 0; } figure.wide { grid-column: 1 / -1; } figure img { width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: 0.95em; color: #333; margin-top: 0.3em; }
.note { font-size: 0.85em; color: #555; } .absent li { margin: 0.2em 0; } footer { margin-top: 2em; color: #777; font-size: 0.85em; }
"""


# figures drawn wider than tall, across both columns
WIDE_FIGURES = ("truth",)
WIDE = ' class="wide"'


def _e(text: Any) -> str:
    return html.escape(str(text))


def _num(value: Any, **data: Any) -> str:
    attrs = " ".join(f'data-{k}="{_e(v)}"' for k, v in data.items())
    exact = "null" if value is None else repr(float(value))
    return f'<td class="num" {attrs} data-value="{exact}">{_e(fmt(value))}</td>'


def _study(found: Mapping[str, Any]) -> str:
    if not found["rows"]:
        return f'<td class="study">{_e(found["text"])}</td>'

    def gain(r: Mapping[str, Any]) -> str:  # a row the study did not test has no gain
        if r["gain"] is None:
            return ""
        return f"gain {_e(fmt(r['gain']))} [{_e(fmt(r['gain_low']))}, {_e(fmt(r['gain_high']))}], "

    parts = [
        f'<span data-landmark="{r["landmark"]}" data-gain="{r["gain"]}">episode {r["landmark"]}: '
        f"{gain(r)}{_e(r['label'])}</span>"
        for r in found["rows"]
    ]
    return f'<td class="study">{"<br>".join(parts)}</td>'


def verdict_table(summary: Mapping[str, Any]) -> str:
    marks = summary["landmarks"]
    head = "".join(
        f"<th>episode {ep}" + ("" if label == str(ep) else f" ({_e(label)})") + "</th>"
        for label, ep in marks.items()
    )
    rows = []
    for m in summary["measurements"]:
        cells = "".join(
            _num(m["values"].get(str(ep)), id=m["id"], episode=ep)
            if str(ep) in m["values"]
            else '<td class="num">–</td>'
            for ep in marks.values()
        )
        rows.append(
            f'<tr><td class="section">{_e(m["section"])}</td><td>{_e(m["label"])}</td>'
            f"{cells}{_study(m['finding'])}</tr>"
        )
    return (
        f"<table><thead><tr><th>analysis</th><th>measurement</th>{head}"
        "<th>what the within-configuration study found it to mean</th></tr></thead>"
        f"<tbody>{''.join(rows)}</tbody></table>"
    )


def page_html(summary: Mapping[str, Any], pngs: Mapping[str, bytes]) -> str:
    """The whole page."""
    run = summary["run"]
    verdict = (summary["outcome"] or {}).get("verdict")
    seed = "" if run["seed"] is None else f", seed {run['seed']}"
    title = f"{run['system']} {run['algorithm']}{seed}"
    absent = "".join(
        f"<li><b>{_e(a['section'])}</b>: {_e(a['why'])}</li>" for a in summary["absent"]
    )
    captions = {f["name"]: f["caption"] for f in summary["figures"]}
    figures = "".join(
        f'<figure id="{_e(name)}"{WIDE if name in WIDE_FIGURES else ""}><img alt="{_e(name)}" '
        f'src="data:image/png;base64,{base64.b64encode(data).decode()}">'
        f"<figcaption>{_e(captions[name])}</figcaption></figure>"
        for name, data in pngs.items()
    )
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{_e(title)}: explained</title><style>{STYLE}</style></head>
<body>
<h1>{_e(title)}</h1>
<p class="outcome {_e(verdict or "")}">Outcome: {_e(summary["outcome_text"])}.</p>
<p>Run file <code>{_e(run["file"])}</code>, {len(run["episodes"])} episodes; landmark episodes
{", ".join(f"{ep} ({_e(label)})" if label != str(ep) else str(ep) for label, ep in summary["landmarks"].items())}.</p>
<h2>Verdict</h2>
{verdict_table(summary)}
<p class="note">–: not measured at that episode (see the absent sections); n/a: measured but
undefined there (e.g. a correlation with a true Q that does not vary over the batch).</p>
<h2>Absent sections</h2>
<ul class="absent">{absent or "<li>none: every analysis applies to this run</li>"}</ul>
<h2>Figures</h2>
<div class="figures">{figures}</div>
<footer>Made by critic-landscape {_e(summary["critic_landscape_explain"])} <code>explain</code>
with the pipeline's defaults; the numbers are in summary.json beside this page.</footer>
</body></html>
"""
