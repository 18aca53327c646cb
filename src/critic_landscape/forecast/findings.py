"""The landmark study's findings: sentences made from its numbers, each with its interval and
the seeds it used (docs/forecast_protocol.md section 10). Nothing here is typed by hand: the
README quotes these sentences."""

from __future__ import annotations

import numpy as np
import pandas as pd

from critic_landscape.files.markdown import format_number, interval
from critic_landscape.forecast.attribution import CLASSES
from critic_landscape.forecast.multiplicity import ADDS
from critic_landscape.forecast.schema import CANDIDATE, PRIMARY
from critic_landscape.forecast.tables import seed_ranges

FINDINGS_COLUMNS = [
    "configuration",
    "landmark",
    "candidate",
    "gain",
    "gain_low",
    "gain_high",
    "label",
    "primary",
    "n_held_out",
    "seeds",
    "p_adjusted",
    "lr_p",
    "baseline_auroc",
    "penalised",
    "sentence",
]


def _where(config: str, configurations: dict[str, str]) -> str:
    description = configurations.get(config)
    return f"{config} ({description})" if description else config


def row_sentence(row: dict, configurations: dict[str, str], seeds: str) -> str:
    """The sentence of one labelled test row (``forecast.multiplicity.label_tests``)."""
    where = f"In {_where(row['configuration'], configurations)} at episode {row['landmark']}"
    what = CANDIDATE[row["candidate"]].description
    if row["status"] != "tested":
        reason = {
            "not measured": "was not measured",
            "undefined": f"is undefined for {row['n_undefined']} of the "
            f"{row['n_train'] + row['n_held_out']} runs at risk, more than a fifth: not tested",
            "one outcome": "was not tested: the runs at risk hold one outcome only",
            "too few runs": "was not tested: fewer than 5 runs of an outcome at risk in the "
            "training or the held-out seeds",
            "redundant": "was not tested: on the training runs it is fixed by the baseline",
        }[row["status"]]
        return f"{where}, {what} {reason} (held-out seeds {seeds})."
    gain = f"{format_number(row['gain'])} AUROC {interval(row['gain_low'], row['gain_high'])}"
    used = f"held-out seeds {seeds}, {int(row['n_held_out_tested'])} at risk"
    tests = []
    if row["primary"]:
        tests.append(f"Holm-adjusted p {format_number(row['p_adjusted'], '.3g')}")
    else:
        tests.append(f"BH-adjusted p {format_number(row['p_adjusted'], '.3g')}")
    if row["penalised"]:
        tests.append("penalised fits, the training runs separate: no likelihood-ratio test")
    else:
        tests.append(f"likelihood-ratio p {format_number(row['lr_p'], '.3g')}")
    endpoint = "Primary endpoint. " if row["primary"] else ""
    return (
        f"{endpoint}{where}, {what} adds {gain} over the baseline ({used}; "
        f"{'; '.join(tests)}): {row['label']}."
    )


def baseline_sentence(rows: pd.DataFrame, configurations: dict[str, str], seeds: str) -> str:
    """How well the baseline alone does at each landmark of one configuration
    (``forecast.landmark.baseline_table`` rows)."""
    parts = []
    for r in rows.to_dict("records"):
        if r["status"] == "tested":
            value = f"{format_number(r['baseline_auroc'])} {interval(r['baseline_low'], r['baseline_high'])}"
        elif r["status"] == "too few runs":
            value = "not computed (fewer than 5 runs of an outcome at risk)"
        else:
            value = "not computed (one outcome at risk)"
        failed = int(r["n_held_out_failed"])
        counts = f"{r['n_held_out']} at risk, {failed} of them failing"
        parts.append(f"{value} at episode {r['landmark']} ({counts})")
    config = rows["configuration"].iloc[0]
    return (
        f"In {_where(config, configurations)}, what the user already sees (the baseline) has a "
        f"held-out AUROC of {'; '.join(parts)} (held-out seeds {seeds})."
    )


def attribution_sentence(rows: pd.DataFrame, configurations: dict[str, str]) -> str:
    """The attribution counts of one configuration, failed beside converged runs."""

    def counts(outcome: str) -> str:
        items = []
        for r in rows.to_dict("records"):
            when = ""
            if not np.isnan(r[f"{outcome}_first_median"]):
                when = f" (first at episode {format_number(r[f'{outcome}_first_median'], 'g')})"
            items.append(f"{r[f'{outcome}_n']} {r['class']}{when}")
        return ", ".join(items)

    config = rows["configuration"].iloc[0]
    failed, converged = rows["failed_n"].sum(), rows["converged_n"].sum()
    return (
        f"In {_where(config, configurations)}, of the {failed} failed held-out runs: "
        f"{counts('failed')}; the same rules on the {converged} converged held-out runs: "
        f"{counts('converged')} (classes in the order {', '.join(CLASSES)})."
    )


def findings_table(
    tests: pd.DataFrame, held_out_seeds: dict[str, str], configurations: dict[str, str]
) -> pd.DataFrame:
    """Every labelled test row with its sentence (columns :data:`FINDINGS_COLUMNS`);
    ``held_out_seeds`` maps each configuration to its held-out seeds as text."""
    rows = []
    for r in tests.to_dict("records"):
        seeds = held_out_seeds.get(r["configuration"], "none")
        tested = r["status"] == "tested"
        rows.append(
            r
            | {
                "n_held_out": int(r["n_held_out_tested"] if tested else r["n_held_out"]),
                "seeds": seeds,
                "sentence": row_sentence(r, configurations, seeds),
            }
        )
    return pd.DataFrame(rows).reindex(columns=FINDINGS_COLUMNS)


def findings_markdown(
    findings: pd.DataFrame,
    baseline: pd.DataFrame,
    attribution: pd.DataFrame,
    held_out_seeds: dict[str, str],
    configurations: dict[str, str],
    not_studied: dict[str, str] | None = None,
) -> str:
    """findings.md: per configuration its primary endpoint, the baseline, the secondary rows
    that add, the labels' counts and the attribution; then each configuration of
    ``not_studied`` (id -> the reason) in one sentence."""
    lines = [
        "# The landmark study: findings",
        "",
        "Generated by `critic_landscape.forecast.report.write_study` from the features table "
        "(docs/forecast_protocol.md). Every test's sentence is in findings.csv.",
    ]
    for config, rows in findings.groupby("configuration", sort=True):
        lines += ["", f"## {_where(config, configurations)}", ""]
        lines += [f"- {s}" for s in rows.loc[rows["primary"], "sentence"]]
        if config in PRIMARY and not rows["primary"].any():
            candidate, k = PRIMARY[config]
            lines.append(
                f"- The primary endpoint, {CANDIDATE[candidate].description} at episode {k}, "
                "is not in the features table: that landmark has no rows."
            )
        lines.append(
            f"- {baseline_sentence(baseline[baseline['configuration'] == config], configurations, held_out_seeds.get(config, 'none'))}"
        )
        secondary = rows[~rows["primary"]]
        adds = secondary[secondary["label"] == ADDS]
        lines += [f"- {s}" for s in adds["sentence"]]
        counts = secondary["label"].value_counts()
        summary = ", ".join(f"{n} {label}" for label, n in counts.items())
        lines.append(f"- The {len(secondary)} secondary rows of {config}: {summary}.")
        mine = attribution[attribution["configuration"] == config]
        if len(mine):
            lines.append(f"- {attribution_sentence(mine, configurations)}")
    for config, reason in sorted((not_studied or {}).items()):
        lines += ["", f"## {_where(config, configurations)}", "", f"- Not studied: {reason}."]
    return "\n".join(lines) + "\n"


def seeds_by_configuration(features: pd.DataFrame) -> dict[str, str]:
    """Each configuration's held-out seeds as ranges ("100-299")."""
    held = features[features["split"] == "held_out"]
    return {
        str(c): seed_ranges(part["seed"]) for c, part in held.groupby("configuration", sort=True)
    }
