"""Oracles of the landscape tests: the critic's loss and value through the torch twin,
independent of the engines under test."""

from __future__ import annotations

import numpy as np
import torch

from critic_landscape.adhdp.networks import MLPSpec, load_vector, torch_module


def direct_loss(
    spec: MLPSpec, w: np.ndarray, x_pred: np.ndarray, target: np.ndarray, scale: float
) -> float:
    """Critic match loss of one weight vector through the torch twin, independent of the engines."""
    net = load_vector(torch_module(spec, torch.float64), np.asarray(w, dtype=np.float64))
    with torch.no_grad():
        j = net(torch.as_tensor(x_pred, dtype=torch.float64)).reshape(-1).numpy()
    return float(np.mean(0.5 * (scale * j - target) ** 2))


def direct_value(spec: MLPSpec, w: np.ndarray, x: np.ndarray) -> np.ndarray:
    """J (N,) through the torch twin."""
    net = load_vector(torch_module(spec, torch.float64), np.asarray(w, dtype=np.float64))
    with torch.no_grad():
        return net(torch.as_tensor(x, dtype=torch.float64)).reshape(-1).numpy()


def direct_residual_loss(
    spec: MLPSpec,
    w: np.ndarray,
    x: np.ndarray,
    x_prev: np.ndarray,
    reward: np.ndarray,
    gamma: float,
) -> float:
    """mean_t 1/2 (gamma J_w(x_t) - J_w(x_prev_t) + r_t)^2, both J from w, through the torch twin."""
    e = gamma * direct_value(spec, w, x) - direct_value(spec, w, x_prev) + reward
    return float(np.mean(0.5 * e**2))
