"""The landmark study's power (docs/forecast_protocol.md section 9): the smallest AUROC gain over
the baseline that each configuration's held-out seeds detect with 80 % power.

    python benchmarks/forecast_power.py [--reps 400]

Prints one row per configuration's seeds x baseline AUROC, with the CPU seconds it took.
"""

from __future__ import annotations

import argparse
import time

from critic_landscape.forecast.power import Design, detectable_gain

#: configuration -> its seeds and the rarer outcome's share seen so far (protocol section 2)
DESIGNS = {
    "C1, C2 (cart-pole)": Design(n_train=100, n_heldout=200, minority=0.4),
    "C3-C5 (literal spacecraft)": Design(n_train=60, n_heldout=150, minority=0.3),
    "C6 (SAC)": Design(n_train=30, n_heldout=80, minority=0.3),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=400)
    args = parser.parse_args()
    print(
        "| seeds | training | held-out | rarer share | baseline AUROC | detectable gain | full AUROC | power | CPU s |"
    )
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for name, design in DESIGNS.items():
        for auroc in (0.6, 0.75, 0.9):
            start = time.process_time()
            row = detectable_gain(design, auroc, reps=args.reps)
            cpu = time.process_time() - start
            print(
                f"| {name} | {design.n_train} | {design.n_heldout} | {design.minority:.2f} | "
                f"{row['baseline_auroc']:.3f} | {row['gain']:.3f} | {row['full_auroc']:.3f} | "
                f"{row['power']:.2f} | {cpu:.0f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
