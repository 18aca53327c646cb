"""One sentence per figure, made from the run's numbers (the summary's measurements and
outcome): nothing in a caption is typed by hand."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from critic_landscape.explain.measures import BATCH_NAMES
from critic_landscape.files.markdown import format_number


def fmt(value: Any) -> str:
    """The page's one number format: three significant digits, ``n/a`` when undefined."""
    return format_number(value, ".3g")


def _value(rows: Mapping[str, dict], id_: str, ep: int) -> Any:
    row = rows.get(id_)
    return None if row is None else row["values"].get(str(ep))


def _episode(landmarks: Mapping[str, int], ep: int) -> str:
    label = {v: k for k, v in landmarks.items()}[ep]
    return f"episode {ep}" if label == str(ep) else f"episode {ep} ({label})"


def caption(name: str, summary: Mapping[str, Any]) -> str:
    """The caption of figure ``name`` from ``summary`` (:func:`explain.build.summary_of`)."""
    rows = {r["id"]: r for r in summary["measurements"]}
    marks = summary["landmarks"]
    run = summary["run"]
    if name == "training" and run.get("episode_returns"):
        returns, eps = run["episode_returns"], run["episodes"]
        best = max(
            range(len(returns)), key=lambda i: -float("inf") if returns[i] is None else returns[i]
        )
        return (
            f"Training over {len(returns)} episodes: the episode return was {fmt(returns[0])} in "
            f"episode {eps[0]} and {fmt(returns[-1])} in episode {eps[-1]}, at best "
            f"{fmt(returns[best])} (episode {eps[best]})."
        )
    if name == "training":
        lengths = run["episode_lengths"]
        longest = max(range(len(lengths)), key=lambda i: lengths[i])
        return (
            f"Training over {len(lengths)} episodes: the last ran {lengths[-1]} steps, the "
            f"longest {lengths[longest]} (episode {run['episodes'][longest]})."
        )
    if name == "critic_loss":
        return (
            f"The critic's loss at every step of training; the landmark episodes are "
            f"{', '.join(str(e) for e in marks.values())}."
        )
    if name == "evaluation":
        return f"The final policy's evaluation rollout: {summary['outcome_text']}."
    if name.startswith("landscape_"):
        _, batch, ep = name.split("_")
        ep = int(ep)
        values = [
            f"{label} {fmt(_value(rows, f'landscape_{batch}_{key}', ep))}"
            for key, label in (("sharpness", "sharpness"), ("basin_area_fraction", "basin fraction"), ("log_kappa", "log κ"))
        ]  # fmt: skip
        return (
            f"The critic's match loss on the PCA plane at {_episode(marks, ep)}, on the "
            f"{BATCH_NAMES[batch]}: {', '.join(values)}."
        )
    if name == "td_spectrum":
        row = rows.get("td_spectral_abscissa")
        first, last = list(marks.values())[0], list(marks.values())[-1]
        positive = summary["td_positive_episodes"]
        text = (
            f"The TD update's spectral abscissa was {fmt(_value(rows, 'td_spectral_abscissa', first))} "
            f"at episode {first} and {fmt(_value(rows, 'td_spectral_abscissa', last))} at episode {last}"
            if row is not None else "The TD update's spectrum over the episodes"
        )  # fmt: skip
        if positive is not None:
            text += f"; it was positive (the update unstable) at {positive[0]} of {positive[1]} episode ends"
        return text + "."
    if name == "truth":
        parts = []
        for batch in BATCH_NAMES:
            for ep in marks.values():
                v = _value(rows, f"truth_{batch}_spearman", ep)
                if (
                    f"truth_{batch}_spearman" in rows
                    and str(ep) in rows[f"truth_{batch}_spearman"]["values"]
                ):
                    parts.append(f"{fmt(v)} ({BATCH_NAMES[batch]}, episode {ep})")
        return (
            "The critic's J against the frozen actor's true Q; Spearman " + "; ".join(parts) + "."
        )
    if name == "closed_loop":
        parts = [
            f"{fmt(_value(rows, 'closed_loop_roa_share', ep))} at episode {ep}"
            for ep in marks.values()
        ]
        return "The share of the seeded starts the frozen actor holds: " + ", ".join(parts) + "."
    if name.startswith("actor_"):
        ep = int(name.split("_")[1])
        return (
            f"The actor's loss under the critic frozen at {_episode(marks, ep)} on the PCA plane: "
            f"sharpness {fmt(_value(rows, 'actor_sharpness', ep))}, basin fraction "
            f"{fmt(_value(rows, 'actor_basin_area_fraction', ep))}."
        )
    raise KeyError(name)
