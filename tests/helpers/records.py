"""Records and tables of the table, statistics and separation tests: evaluation and indices
records of known costs (COSTS), and tables of planted relations."""

from __future__ import annotations

import json

import numpy as np

import critic_landscape.analysis.representatives as Rep

COSTS = {
    "cartpole": [0.004, 0.001, 0.002, 0.9, 0.003],  # median 0.003 -> seed 4
    "spacecraft": [0.30, 0.10, 0.20, 0.15],  # lower median 0.15 -> seed 3
}


def evaluations() -> list[dict]:
    out = []
    for system, costs in COSTS.items():
        for seed, c in enumerate(costs):
            out.append(
                {
                    "system": system,
                    "seed": seed,
                    "normalized_cost": c,
                    "mean_cost": c / 2,
                    "failed": c > 0.5 or system == "spacecraft",
                    "steps": 100,
                    "horizon": 100,
                    "diverged": False,
                }
            )
    return out


def indices(projections=("pca", "random"), episodes=("final", "mid")) -> list[dict]:
    out = []
    for system, costs in COSTS.items():
        for seed in range(len(costs)):
            for projection in projections:
                for episode in episodes:
                    base = 10.0 * (system == "cartpole") + seed
                    out.append(
                        {
                            "system": system,
                            "seed": seed,
                            "projection": projection,
                            "episode": episode,
                            "reference_episode": 100 if episode == "final" else 50,
                            "sharpness": base + 0.1,
                            "basin_area": base + 0.2,
                            "basin_area_connected": base + 0.3,
                            "log_kappa": float("nan")
                            if (system, seed) == ("cartpole", 0)
                            else base + 0.4,
                            "hessian_eigenvalues": [base + 2.0, -1.0],
                            "epsilon": 0.1,
                            "rho": 0.25,
                            "explained_variance_ratio": [0.7, 0.2] if projection == "pca" else None,
                            "td_form": "si2001",
                        }
                    )
    return out


def write_representatives(tmp_path, ev_paths) -> list:
    """One representative file per system of COSTS from the evaluation JSON files ev_paths."""
    reps = []
    for system in COSTS:
        path = tmp_path / "rep" / f"{system}.json"
        Rep.write_representative(
            [p for p, r in zip(ev_paths, evaluations(), strict=True) if r["system"] == system], path
        )
        reps.append(path)
    return reps


def write_records(tmp_path, records, kind):
    paths = []
    for i, rec in enumerate(records):
        path = tmp_path / kind / f"{i}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(rec))
        paths.append(path)
    return paths


def synthetic_table(n_seeds=8, seed=1):
    """Two systems x seeds x 2 projections x 2 episodes. Sharpness falls monotonically with
    the normalized cost in every projection and episode (exactly, without noise); the other
    indices are independent noise. One cart-pole cost is exactly 0, one log kappa is NaN."""
    rng = np.random.default_rng(seed)
    rows = []
    for system, base in (("cartpole", 1e-3), ("spacecraft", 0.15)):
        for s in range(n_seeds):
            cost = 0.0 if (system == "cartpole" and s == 0) else base * np.exp(rng.normal(0, 0.8))
            diverged = int(system == "spacecraft" and s % 2 == 0)
            for projection in ("pca", "random"):
                for episode in ("final", "mid"):
                    rows.append(
                        {
                            "system": system,
                            "seed": s,
                            "projection": projection,
                            "episode": episode,
                            "sharpness": 8.0 / (1.0 + 30.0 * cost),
                            "basin_area": rng.uniform(0, 20),
                            "basin_area_connected": rng.uniform(0, 5),
                            "log_kappa": np.nan if s == 3 else rng.gamma(2.0, 1.0),
                            "normalized_cost": cost,
                            "mean_cost": 2.0 * cost,
                            "diverged": diverged,
                            "success": 1 - diverged,
                            "converged": 1 - diverged,
                        }
                    )
    return rows


def separation_table(n_seeds=10, seed=2):
    """Three systems x seeds x 2 projections x 2 episodes.

    ``cartpole``: seeds 0-4 converge; sharpness separates them perfectly (converged higher),
    basin_area is pure noise, log_kappa is NaN for seed 9. ``cartpole_literal``: seeds 0-3
    converge, every index is noise. ``spacecraft``: every run fails.
    """
    rng = np.random.default_rng(seed)
    rows = []
    for system, n_conv in (("cartpole", 5), ("cartpole_literal", 4), ("spacecraft", 0)):
        for s in range(n_seeds):
            conv = int(s < n_conv)
            for projection in ("pca", "random"):
                for episode in ("final", "mid"):
                    separates = system == "cartpole"
                    rows.append(
                        {
                            "system": system,
                            "seed": s,
                            "projection": projection,
                            "episode": episode,
                            "sharpness": (10.0 + s if conv else s) if separates else rng.normal(),
                            "basin_area": rng.uniform(0, 1),
                            "basin_area_connected": rng.uniform(0, 1),
                            "log_kappa": np.nan if s == 9 else rng.gamma(2.0),
                            "normalized_cost": 0.0 if conv else 0.5,
                            "mean_cost": 0.0 if conv else 0.4,
                            "diverged": 0,
                            "success": conv,
                            "converged": conv,
                        }
                    )
    return rows
