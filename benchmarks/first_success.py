"""The prospective test's early episodes from measured first successes (docs/statistics.md).

Reads run files (e.g. ``results/runs/cartpole/seed*.nc`` of the default config, or runs made
by ``critic-landscape train --system cartpole --seed N --out DIR/seedN.nc``), prints each run's
first balancing episode, the distribution's quantiles, the early episodes
``critic_landscape.diagnosis.prospective.choose_early_episodes`` takes from it and the runs
that end before each of them (their early landscape is undefined):

    python benchmarks/first_success.py results/runs/cartpole/seed*.nc results/runs/cartpole_literal/seed*.nc
"""

from __future__ import annotations

import argparse
import json

from critic_landscape.diagnosis.prospective import (
    choose_early_episodes,
    run_first_success,
    undefined_early,
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="run files (.nc)")
    args = parser.parse_args()
    runs = [run_first_success(p) for p in args.runs]
    for r in runs:
        print(
            f"{r['system']:>18} seed {r['seed']:>3}: first success {r['first_success']}, "
            f"{r['successes']} balancing episodes of {r['episodes_run']} run, final success "
            f"{r['success']}, diverged {r['diverged']}, stop_at_success {r['stop_at_success']}"
        )
    for system in sorted({r["system"] for r in runs}) + ["all"]:
        sub = [r for r in runs if system in ("all", r["system"])]
        choice = choose_early_episodes(r["first_success"] for r in sub)
        undefined = undefined_early(sub, choice["episodes"])
        print(f"{system}: {json.dumps(choice)}")
        print(f"{system}: runs ending before each early episode: {json.dumps(undefined)}")


if __name__ == "__main__":
    main()
