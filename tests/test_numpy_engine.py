"""The numpy engine and the closed-form plane Hessian against torch autograd, and engine choice."""

from __future__ import annotations

import numpy as np
import pytest

from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.landscape import (
    NUMBA_WORK,
    critic_match_loss,
    grid_work,
    mlp_plane_hessian,
    mlp_weight_loss,
    pick_engine,
    reference_batch,
)
from critic_landscape.landscape.projection import random_plane
from critic_landscape.landscape.torch_engine import TorchCritic, torch_plane_hessian

SPECS = [
    MLPSpec(9, 10, 1, bias=True, activation="bipolar"),
    MLPSpec(5, 6, 1, bias=False, activation="bipolar"),
    MLPSpec(4, 7, 1, bias=True, activation="tanh"),
    MLPSpec(4, 3, 1, bias=True, activation="tanh", output="bipolar"),
]


def batch_of(spec: MLPSpec, td_form: str, n: int = 173, seed: int = 0):
    rng = np.random.default_rng(seed)
    c = rng.normal(0, 0.6, spec.n_params)
    x = rng.normal(size=(n, spec.n_in))
    xp = np.vstack([x[:1], x[:-1]])
    failed = np.zeros(n)
    failed[-1] = 1
    return c, reference_batch(spec, c, x, xp, rng.random(n), failed, 0.95, td_form)


@pytest.mark.parametrize("spec", SPECS)
@pytest.mark.parametrize("td_form", ["si2001", "semi_gradient", "residual"])
def test_closed_form_plane_hessian_equals_torch_autograd(spec, td_form):
    c, batch = batch_of(spec, td_form)
    plane = random_plane(c, seed=4)
    H = mlp_plane_hessian(spec, plane, batch)
    ref = torch_plane_hessian(spec, plane, batch)
    assert H.shape == (2, 2) and np.array_equal(H, H.T)
    np.testing.assert_allclose(H, ref, rtol=1e-10, atol=1e-12 * np.max(np.abs(ref)))


@pytest.mark.parametrize("spec", SPECS)
@pytest.mark.parametrize("td_form", ["si2001", "residual"])
def test_weight_losses_equal_the_torch_engine(spec, td_form):
    c, batch = batch_of(spec, td_form, seed=1)
    rng = np.random.default_rng(2)
    weights = c + 0.3 * rng.normal(size=(37, spec.n_params))  # more than one chunk below
    numpy_loss = mlp_weight_loss(spec, weights, batch)
    torch_loss = TorchCritic(spec).losses(37, lambda g0, g1: weights[g0:g1], batch)
    np.testing.assert_allclose(numpy_loss, torch_loss, rtol=1e-12)
    # critic_match_loss takes the numpy path for an MLPSpec, any leading shape
    np.testing.assert_allclose(
        critic_match_loss(spec, weights.reshape(37, 1, -1), batch)[:, 0], torch_loss, rtol=1e-12
    )


def test_weight_loss_chunks_do_not_change_the_numbers(monkeypatch):
    import critic_landscape.landscape.mlp_numpy as mlp_numpy

    spec = SPECS[0]
    c, batch = batch_of(spec, "si2001")
    weights = c + 0.1 * np.random.default_rng(3).normal(size=(9, spec.n_params))
    whole = mlp_weight_loss(spec, weights, batch)
    monkeypatch.setattr(mlp_numpy, "CHUNK_FLOATS", spec.n_hidden * batch.n_samples * 2)
    np.testing.assert_allclose(mlp_weight_loss(spec, weights, batch), whole, rtol=1e-14)


def test_targets_come_from_numpy_and_match_torch():
    spec = SPECS[0]
    c, batch = batch_of(spec, "si2001")
    torch_values = TorchCritic(spec).values(c, batch.prev_critic_input)
    np.testing.assert_allclose(batch.target, torch_values - batch.reward, rtol=1e-13, atol=1e-15)


def test_auto_picks_numpy_for_small_grids_numba_for_large_and_torch_for_modules():
    import torch

    spec = SPECS[1]
    _, batch = batch_of(spec, "si2001", n=1000)
    small = grid_work(spec, 51 * 51, batch)
    assert small == 51 * 51 * 1000 * spec.n_hidden
    assert pick_engine(spec, "auto", small) == "numpy"
    assert pick_engine(spec, "auto", NUMBA_WORK * 1.01) == "mlp"
    assert pick_engine(spec, "numpy", NUMBA_WORK * 10) == "numpy"  # an explicit choice stands
    module = torch.nn.Sequential(torch.nn.Linear(5, 3), torch.nn.Tanh(), torch.nn.Linear(3, 1))
    assert grid_work(module, 10, batch) == 0.0
    assert pick_engine(module, "auto") == "torch"
    _, residual = batch_of(spec, "residual", n=1000)
    assert grid_work(spec, 10, residual) == 2 * grid_work(spec, 10, batch)  # two J terms


@pytest.mark.parametrize("spec", SPECS)
@pytest.mark.parametrize("td_form", ["si2001", "residual"])
def test_per_sample_errors_of_both_engines_average_to_the_torch_loss(spec, td_form):
    """The bootstrap's per-sample 1/2 e^2 (numba kernel and numpy) against torch's plane loss:
    their mean is the loss at every point, one input (si2001) or two (residual)."""
    from critic_landscape.landscape.loss import plane_loss, plane_squared_errors

    c, batch = batch_of(spec, td_form, n=301, seed=3)
    plane = random_plane(c, seed=5)
    rng = np.random.default_rng(6)
    A, B = rng.uniform(-1.5, 1.5, size=(2, 29))
    fused = plane_squared_errors(spec, plane, A, B, batch, "mlp")
    plain = plane_squared_errors(spec, plane, A, B, batch, "numpy")
    assert fused.shape == plain.shape == (29, 301) and np.all(fused >= 0)
    np.testing.assert_allclose(fused, plain, rtol=1e-10, atol=1e-14)
    torch_loss = plane_loss(spec, plane, A, B, batch, "torch")
    np.testing.assert_allclose(fused.mean(axis=1), torch_loss, rtol=1e-10)
