"""The seeded spread of initial states of the closed-loop study, and what counts as holding.

Start 0 is the evaluation's own start (:func:`critic_landscape.envs.systems.initial_state`:
zero for the cart-pole, ``initial_state`` for the spacecraft); the others are drawn as the probe
batch draws its starts (:mod:`critic_landscape.comparable.probe`): uniform in +- ``spread`` x
the state range, the cart-pole's range its ``input_scale`` (12 deg, 120 deg/s, 2.4 m, 1.5 m/s),
the spacecraft's its angle limit and a tenth of its rate limit. The spacecraft's spread is
0.1 (attitudes up to 0.1 rad, rates up to 0.01 rad/s): the box that holds the nominal start
(0.08, -0.06, 0.05 rad), the region the actor was trained from.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from critic_landscape.envs.systems import initial_state
from critic_landscape.files.contracts import ATTITUDE_TOLERANCE
from critic_landscape.settings.checks import finite_real, whole_number

# Per model: starts (the nominal one included), spread (fraction of the state range) and seed.
CLOSED_LOOP_DEFAULTS: dict[str, dict[str, Any]] = {
    "cartpole": {"starts": 100, "spread": 0.25, "seed": 0},
    "spacecraft": {"starts": 100, "spread": 0.1, "seed": 0},
}
# A spacecraft start is brought to the target when every |theta_i| ends within this [rad]
# (the off-policy evaluation's convergence test) and no limit was crossed on the way.
TARGET_TOLERANCE = ATTITUDE_TOLERANCE


def state_range(settings: Mapping[str, Any]) -> np.ndarray:
    """Half-widths (state_dim,) of the box the starts are drawn from, before ``spread``."""
    if settings["model"] == "cartpole":
        return np.asarray(settings["input_scale"], dtype=np.float64)
    lim_t, lim_w = float(settings["theta_limit"]), float(settings["omega_limit"])
    return np.array([lim_t] * 3 + [lim_w / 10.0] * 3)


def initial_states(
    settings: Mapping[str, Any], starts: int, spread: float, seed: int
) -> np.ndarray:
    """(starts, state_dim) initial states: the nominal start, then starts - 1 seeded draws
    uniform in +- spread x :func:`state_range`."""
    whole_number(starts, "--starts", 1)
    whole_number(seed, "--seed", 0)
    finite_real(spread, "--spread", above=0, maximum=1, what="a number in (0, 1]")
    rng = np.random.default_rng(int(seed))
    half = state_range(settings)
    drawn = spread * half * rng.uniform(-1.0, 1.0, size=(int(starts) - 1, half.size))
    return np.vstack([initial_state(settings)[None, :], drawn])
