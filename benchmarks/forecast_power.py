"""The landmark study's power (docs/forecast_protocol.md section 9): the smallest AUROC gain over
the baseline that each configuration's held-out seeds detect with 80 % power.

    python benchmarks/forecast_power.py [--reps 400]
    python benchmarks/forecast_power.py --at-risk results/forecast/baseline.csv [--landmarks 1 3]

The first form prints one row per configuration's planned seeds x baseline AUROC (before the
study). The second, after it, one row per configuration and landmark of the study's baseline
table: the power at that landmark's at-risk counts (training and held-out runs, the rarer
outcome's share among the held-out) and at its measured baseline AUROC. Both print the CPU
seconds each row took.
"""

from __future__ import annotations

import argparse
import time

import pandas as pd

from critic_landscape.forecast.power import Design, detectable_gain

#: configuration -> its seeds and the rarer outcome's share seen so far (protocol section 2)
DESIGNS = {
    "C1, C2 (cart-pole)": Design(n_train=100, n_heldout=200, minority=0.4),
    "C3-C5 (literal spacecraft)": Design(n_train=60, n_heldout=150, minority=0.3),
    "C6 (SAC)": Design(n_train=30, n_heldout=80, minority=0.3),
}


def timed_gain(design: Design, auroc: float, reps: int) -> tuple[dict[str, float], float]:
    """:func:`detectable_gain` of ``design`` at a baseline AUROC, and the CPU seconds it took."""
    start = time.process_time()
    out = detectable_gain(design, auroc, reps=reps)
    return out, time.process_time() - start


def planned(reps: int) -> None:
    print(
        "| seeds | training | held-out | rarer share | baseline AUROC | detectable gain | full AUROC | power | CPU s |"
    )
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for name, design in DESIGNS.items():
        for auroc in (0.6, 0.75, 0.9):
            row, cpu = timed_gain(design, auroc, reps)
            print(
                f"| {name} | {design.n_train} | {design.n_heldout} | {design.minority:.2f} | "
                f"{row['baseline_auroc']:.3f} | {row['gain']:.3f} | {row['full_auroc']:.3f} | "
                f"{row['power']:.2f} | {cpu:.0f} |",
                flush=True,
            )


def at_risk(path: str, landmarks: list[int] | None, reps: int) -> None:
    table = pd.read_csv(path)
    table = table[table["status"] == "tested"]
    if landmarks:
        table = table[table["landmark"].isin(landmarks)]
    print(
        "| configuration | k | at risk: training / held-out (failed) | rarer share | baseline AUROC | detectable gain | full AUROC | power | CPU s |"
    )
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for row in table.itertuples():
        failed = row.n_held_out_failed / row.n_held_out
        design = Design(int(row.n_train), int(row.n_held_out), min(failed, 1 - failed))
        # the model's baseline is the binormal score's AUROC: below 0.5 it has no slope to fit
        auroc = max(float(row.baseline_auroc), 0.51)
        out, cpu = timed_gain(design, auroc, reps)
        print(
            f"| {row.configuration} | {row.landmark} | {row.n_train} / {row.n_held_out} "
            f"({row.n_held_out_failed}) | {design.minority:.3f} | {out['baseline_auroc']:.3f} | "
            f"{out['gain']:.3f} | {out['full_auroc']:.3f} | {out['power']:.2f} | {cpu:.0f} |",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=400)
    parser.add_argument("--at-risk", help="the study's results/forecast/baseline.csv")
    parser.add_argument("--landmarks", type=int, nargs="*", help="only these landmarks")
    args = parser.parse_args()
    if args.at_risk:
        at_risk(args.at_risk, args.landmarks, args.reps)
    else:
        planned(args.reps)


if __name__ == "__main__":
    main()
