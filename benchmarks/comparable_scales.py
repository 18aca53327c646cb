"""The numbers behind the comparable landscapes' defaults (docs/landscape.md, "Comparable
landscapes"): the reference episodes' lengths of failed runs (matched_steps) and the path-based
grid half-extents relative to the centre's norm (shared_extent).

    python benchmarks/comparable_scales.py RUN.nc [RUN.nc ...] [--projections pca,random]

For every run file: its final and mid episodes' recorded lengths and whether the run's final
episode ran max_steps (success); for the path-scale landscapes of those episodes, the grid
half-extents divided by |w_centre|. Prints one line per run and a summary per system.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict

import numpy as np

from critic_landscape.files.ncfile import values_in
from critic_landscape.files.runs import episode_weights, read_run, resolve_episode
from critic_landscape.landscape.grid import grid_half_extents
from critic_landscape.landscape.projection import project
from critic_landscape.landscape.run_landscape import make_plane


def run_numbers(path: str, projections: list[str]) -> dict:
    """Episode lengths and path half-extents / |w_centre| of a run's final and mid episodes."""
    ds = read_run(path)
    config = json.loads(ds.attrs["config"])
    out = {
        "system": ds.attrs["system"],
        "seed": int(ds.attrs["seed"]),
        "success": int(ds.attrs.get("success", 0)),
        "max_steps": int(config["max_steps"]),
    }
    for label in ("final", "mid"):
        ep = resolve_episode(ds, label)
        n = int((values_in(ds, "record_episode") == ep).sum())
        out[f"{label}_length"] = n
        spec, weights, center = episode_weights(ds, "critic", ep)
        norm = float(np.linalg.norm(center))
        for projection in projections:
            plane = make_plane(projection, spec, center, weights, None, 0)
            pa, pb, _ = project(plane, weights)
            ha, hb = grid_half_extents(pa, pb, 0.25, 0.1 * norm)
            out[f"{label}_{projection}_extent"] = (ha / norm, hb / norm)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--projections", default="pca,random")
    args = parser.parse_args()
    projections = args.projections.split(",")
    by_system = defaultdict(list)
    for path in args.runs:
        row = run_numbers(path, projections)
        by_system[row["system"]].append(row)
        print(json.dumps(row))
    for system, rows in by_system.items():
        failed = [r for r in rows if r["final_length"] < r["max_steps"]]
        for label in ("final", "mid"):
            short = sorted(
                r[f"{label}_length"] for r in rows if r[f"{label}_length"] < r["max_steps"]
            )
            print(f"{system} {label}: lengths of the episodes shorter than max_steps {short}")
        for projection in projections:
            ext = np.array([r[f"final_{projection}_extent"] for r in rows])
            print(
                f"{system} final {projection}: path half-extent / |w_centre| "
                f"min {ext.min():.3g} median {np.median(ext):.3g} max {ext.max():.3g}"
            )
        print(f"{system}: {len(failed)} of {len(rows)} runs' final episodes shorter than max_steps")


if __name__ == "__main__":
    main()
