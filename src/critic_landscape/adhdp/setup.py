"""The ADHDP networks set up from settings: their shapes, initial weights and the critic's
learning-rate growth.

The trainer (:mod:`critic_landscape.adhdp.training`) and the torch reference
(:mod:`critic_landscape.adhdp.reference`) both start from these, so that a seed gives both the
same networks and weights. No torch here: the train job must not import it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.envs.systems import ACTION_DIM, STATE_DIM


def critic_spec(settings: Mapping[str, Any]) -> MLPSpec:
    """Critic J(x, u): input [scaled state, actor output u], sigmoidal hidden, linear output."""
    model = settings["model"]
    return MLPSpec(
        n_in=STATE_DIM[model] + ACTION_DIM[model],
        n_hidden=int(settings["critic_hidden"]),
        n_out=1,
        bias=bool(settings["bias"]),
        activation=settings["activation"],
        output="linear",
    )


def actor_spec(settings: Mapping[str, Any]) -> MLPSpec:
    """Actor u(x): scaled state in, action in [-1, 1] out (output squashed like the hidden layer)."""
    model = settings["model"]
    return MLPSpec(
        n_in=STATE_DIM[model],
        n_hidden=int(settings["actor_hidden"]),
        n_out=ACTION_DIM[model],
        bias=bool(settings["bias"]),
        activation=settings["activation"],
        output=settings["activation"],
    )


def init_weights(
    spec: MLPSpec, settings: Mapping[str, Any], rng: np.random.Generator
) -> np.ndarray:
    """Initial flat weights (n_params,) drawn from ``rng`` in flat-layout order.

    ``uniform``: U(-init_range, init_range) for every weight. ``torch_default``: what
    ``nn.Linear`` does (kaiming_uniform with a = sqrt(5) for the matrix, and its bias rule),
    i.e. U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for both weights and biases of each layer, drawn
    here from the numpy generator so that a seed fixes it bit for bit.
    """
    if settings["init"] == "uniform":
        r = float(settings["init_range"])
        return rng.uniform(-r, r, size=spec.n_params)
    if settings["init"] != "torch_default":
        raise ValueError(f"unknown init {settings['init']!r}")
    fan_in = {"W1": spec.n_in, "b1": spec.n_in, "W2": spec.n_hidden, "b2": spec.n_hidden}
    w = np.empty(spec.n_params)
    for block, (a, b) in spec.offsets().items():
        bound = 1.0 / math.sqrt(fan_in[block])
        w[a:b] = rng.uniform(-bound, bound, size=b - a)
    return w


def critic_lr_factor(settings: Mapping[str, Any], episode: int) -> float:
    """Critic learning-rate multiplier in ``episode`` (1-based): growth^k, capped.

    k = (episode - 1) // critic_lr_growth_every, so episode 1 uses the base rate; the factor
    never exceeds critic_lr_cap (the spacecraft's "upper bound of 1.2" read as 1.2 x lr_critic).
    """
    k = (episode - 1) // int(settings["critic_lr_growth_every"])
    factor = float(settings["critic_lr_growth"]) ** k
    return min(factor, float(settings["critic_lr_cap"]))
