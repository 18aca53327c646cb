"""A synthetic features table of the landmark study (critic_landscape.forecast.schema) whose
answers are known.

Each run has a latent baseline score b and an independent signal c; its outcome is
Bernoulli(sigmoid(-0.5 + 1.5 b + 1.5 c)). The baseline's mean length carries b (the
episode-k length repeats it at landmark 1, as a real table does). The candidates:

- ``td_feature_abscissa`` = c: adds to the baseline;
- ``truth_direction_agreement`` = b + noise: the baseline again, adds nothing;
- ``roa_share`` = the outcome itself: the largest gain (its fit separates);
- ``probe_random_sharpness``: pure noise;
- ``probe_random_basin``: c, undefined for 30 % of the runs (more than a fifth);
- ``probe_random_log_kappa``: c + noise, undefined for 10 % of the runs.

At landmark 3, a tenth of the converged runs have balanced and are left out.
"""

from __future__ import annotations

import numpy as np
import pandas as pd


def synthetic_features(
    configuration: str = "C1",
    n_train: int = 100,
    n_held_out: int = 200,
    landmarks: tuple[int, ...] = (1, 3),
    seed: int = 0,
    first_held_out: int = 100,
) -> pd.DataFrame:
    """The features table of one configuration: seeds 0..n_train-1 training, then held-out."""
    rng = np.random.default_rng(seed)
    n = n_train + n_held_out
    seeds = np.concatenate([np.arange(n_train), first_held_out + np.arange(n_held_out)])
    b, c = rng.standard_normal(n), rng.standard_normal(n)
    failed = (rng.random(n) < 1 / (1 + np.exp(-(-0.5 + 1.5 * b + 1.5 * c)))).astype(int)
    balanced = (failed == 0) & (rng.random(n) < 0.1)
    frames = []
    for k in landmarks:
        mean_length = b + 0.3 * rng.standard_normal(n)
        left_out = np.where(balanced & (k >= 3), "balanced", "")
        frames.append(
            pd.DataFrame(
                {
                    "configuration": configuration,
                    "seed": seeds,
                    "split": np.where(np.arange(n) < n_train, "training", "held_out"),
                    "failed": failed,
                    "landmark": k,
                    "at_risk": left_out == "",
                    "left_out": left_out,
                    "log_mean_length": mean_length,
                    "log_length": mean_length if k == 1 else b + 0.3 * rng.standard_normal(n),
                    "return_so_far": rng.standard_normal(n),
                    "log_critic_norm": rng.standard_normal(n),
                    "log_actor_norm": rng.standard_normal(n),
                    "td_feature_abscissa": c,
                    "truth_direction_agreement": b + 0.5 * rng.standard_normal(n),
                    "roa_share": failed.astype(float),
                    "probe_random_sharpness": rng.standard_normal(n),
                    "probe_random_basin": np.where(rng.random(n) < 0.3, np.nan, c),
                    "probe_random_log_kappa": np.where(
                        rng.random(n) < 0.1, np.nan, c + 0.5 * rng.standard_normal(n)
                    ),
                }
            )
        )
    return pd.concat(frames, ignore_index=True)
