"""The landmark study's tables as Markdown: one configuration's tests and the attribution
(docs/forecast_protocol.md section 10). The CSV files are the frames themselves."""

from __future__ import annotations

import pandas as pd

from critic_landscape.files.markdown import format_number, interval, markdown_table
from critic_landscape.forecast.attribution import CLASSES


def seed_ranges(seeds) -> str:
    """Seeds as ranges: [100, 101, 102, 105] -> "100-102, 105"."""
    values = sorted({int(s) for s in seeds})
    parts, start = [], None
    for i, s in enumerate(values):
        start = s if start is None else start
        if i + 1 == len(values) or values[i + 1] != s + 1:
            parts.append(str(s) if s == start else f"{start}-{s}")
            start = None
    return ", ".join(parts)


def _p(value) -> str:
    return format_number(value, ".3g")


def tests_markdown(tests: pd.DataFrame, title: str, seeds: str) -> str:
    """One configuration's labelled tests (``forecast.multiplicity.label_tests``) as a page:
    one row per landmark x candidate."""
    header = [
        "k",
        "candidate",
        "gain [95 %]",
        "LR (p)",
        "adjusted p",
        "baseline AUROC [95 %]",
        "at risk: training (failed) / held-out (failed)",
        "label",
        "penalised",
    ]
    rows = []
    not_measured = tests.loc[tests["status"] == "not measured", "candidate"].unique()
    for r in tests[tests["status"] != "not measured"].itertuples():
        name = f"**{r.candidate}**" if r.primary else r.candidate
        tested = r.status == "tested"
        lr = f"{format_number(r.lr_statistic, '.2f')} ({_p(r.lr_p)})" if tested else ""
        rows.append(
            [
                r.landmark,
                name,
                f"{format_number(r.gain)} {interval(r.gain_low, r.gain_high)}" if tested else "",
                lr,
                _p(r.p_adjusted) if tested else "",
                f"{format_number(r.baseline_auroc)} {interval(r.baseline_low, r.baseline_high)}"
                if tested
                else "",
                f"{r.n_train} ({r.n_train_failed}) / {r.n_held_out} ({r.n_held_out_failed})",
                r.label,
                "yes" if r.penalised else "",
            ]
        )
    lines = [
        f"# {title}",
        "",
        f"Held-out seeds {seeds}. Gain: held-out AUROC of baseline + candidate minus the "
        "baseline's, with the 95 % percentile interval of 2,000 paired bootstrap resamples "
        "stratified by outcome; LR: the training runs' likelihood-ratio statistic (chi-squared, "
        "1 df); adjusted p: Holm (primary, in bold) or Benjamini-Hochberg (secondary) of the "
        "bootstrap-inversion p; penalised: the fits separated, the gain is from L2-penalised "
        "fits and the LR test is undefined (docs/forecast_protocol.md).",
        "",
        *markdown_table(header, rows, empty="no tests"),
    ]
    if len(not_measured):
        lines += ["", f"Not measured in this configuration: {', '.join(not_measured)}."]
    notes = tests.loc[tests["note"] != "", ["landmark", "candidate", "note"]]
    if len(notes):
        lines += ["", "Notes:", ""]
        lines += [f"- k = {r.landmark}, {r.candidate}: {r.note}" for r in notes.itertuples()]
    return "\n".join(lines) + "\n"


def _episode_range(median, low, high) -> str:
    if pd.isna(median):
        return ""
    # episodes are whole numbers; a median of an even count may end in .5
    return f"{format_number(median, 'g')} ({format_number(low, 'g')}-{format_number(high, 'g')})"


def attribution_markdown(table: pd.DataFrame) -> str:
    """The attribution table (``forecast.attribution.attribution_table``) as a page."""
    header = [
        "configuration",
        "class",
        "failed runs",
        "failed: first episode, median (range)",
        "converged runs",
        "converged: first episode, median (range)",
    ]
    rows = [
        [
            r["configuration"],
            r["class"],
            r["failed_n"],
            _episode_range(*(r[f"failed_first_{s}"] for s in ("median", "min", "max"))),
            r["converged_n"],
            _episode_range(*(r[f"converged_first_{s}"] for s in ("median", "min", "max"))),
        ]
        for r in table.to_dict("records")
    ]
    lines = [
        "# The landmark study: what went wrong first in each held-out run",
        "",
        "Each held-out run is put in the class of the first rule that holds at its earliest "
        f"landmark ({', '.join(CLASSES)}; docs/forecast_protocol.md section 8). The converged "
        "runs get the same rules: a class every run falls into tells nothing.",
        "",
        *markdown_table(header, rows, empty="no held-out runs"),
    ]
    missing = table.loc[table["not_measured"] != "", ["configuration", "not_measured"]]
    missing = missing.drop_duplicates()
    if len(missing):
        lines += ["", "Not measured (those rules cannot hold):", ""]
        lines += [f"- {r.configuration}: {r.not_measured}" for r in missing.itertuples()]
    return "\n".join(lines) + "\n"
