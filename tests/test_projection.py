"""Planes through critic weight space: PCA, random, filter-normalized, Hessian, projection."""

import numpy as np
import pytest
import torch
from sklearn.decomposition import PCA

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.landscape.projection import (
    Plane,
    directions_plane,
    filter_plane,
    hessian_plane,
    param_shapes,
    pca_plane,
    project,
    random_plane,
)

SPEC = MLPSpec(9, 10, 1, bias=True)


def trajectory(E=25, P=SPEC.n_params, seed=0):
    rng = np.random.default_rng(seed)
    s = np.linspace(0, 1, E)[:, None]
    return rng.normal(size=P) + s * rng.normal(size=P) + np.sin(3 * s) * rng.normal(size=P) * 0.3


def test_random_plane_orthonormal_and_seeded():
    c = np.arange(SPEC.n_params, dtype=float)
    p = random_plane(c, seed=3)
    assert np.allclose(np.linalg.norm(p.directions, axis=1), 1.0, rtol=0, atol=1e-15)
    assert abs(p.directions[0] @ p.directions[1]) < 1e-15
    assert p.orthonormal and p.kind == "random" and p.seed == 3
    assert np.array_equal(p.directions, random_plane(c + 1, seed=3).directions)
    assert not np.allclose(p.directions, random_plane(c, seed=4).directions)
    np.testing.assert_array_equal(p.center, c)


def test_pca_plane_matches_sklearn_up_to_documented_sign():
    W = trajectory()
    p = pca_plane(W, W[-1])
    ref = PCA(2).fit(W)
    for k in range(2):
        d = p.directions[k]
        # the sign rule: the largest-|entry| of each axis is positive
        assert d[np.argmax(np.abs(d))] > 0
        assert np.allclose(np.abs(d @ ref.components_[k]), 1.0, atol=1e-10)
    np.testing.assert_allclose(
        p.explained_variance_ratio, ref.explained_variance_ratio_, rtol=1e-10
    )
    assert p.orthonormal and p.kind == "pca"
    # the axes depend on the trajectory only: a snapshot centre keeps them
    np.testing.assert_array_equal(pca_plane(W, W[5]).directions, p.directions)
    # the sign does not depend on the input's sign either (no flips between calls)
    np.testing.assert_array_equal(pca_plane(W.copy(), W[-1]).directions, p.directions)


def test_pca_ignores_nonfinite_rows_and_refuses_degenerate_trajectories():
    W = trajectory()
    W_nan = np.vstack([W, np.full((2, W.shape[1]), np.nan)])
    np.testing.assert_allclose(pca_plane(W_nan, W[-1]).directions, pca_plane(W, W[-1]).directions)
    with pytest.raises(CriticLandscapeError, match="at least 2"):
        pca_plane(W[:1], W[0])
    with pytest.raises(CriticLandscapeError, match="never changed"):
        pca_plane(np.repeat(W[:1], 5, axis=0), W[0])
    with pytest.raises(CriticLandscapeError, match="shape"):
        pca_plane(W[:, :-1], W[-1])


def test_filter_plane_rows_scaled_to_centre_rows_biases_zeroed():
    rng = np.random.default_rng(0)
    c = rng.normal(size=SPEC.n_params)
    p = filter_plane(c, SPEC, seed=1)
    off = SPEC.offsets()
    for k in range(2):
        d = p.directions[k]
        for block, (n_rows, n_cols) in (("W1", (10, 9)), ("W2", (1, 10))):
            rows_d = d[slice(*off[block])].reshape(n_rows, n_cols)
            rows_c = c[slice(*off[block])].reshape(n_rows, n_cols)
            np.testing.assert_allclose(
                np.linalg.norm(rows_d, axis=1), np.linalg.norm(rows_c, axis=1), rtol=1e-13
            )
        assert np.all(d[slice(*off["b1"])] == 0) and np.all(d[slice(*off["b2"])] == 0)
    assert p.kind == "filter" and not p.orthonormal


def test_filter_plane_element_bias_rule_equals_loss_landscapes_filter_normalize():
    from loss_landscapes.model_interface.model_parameters import ModelParameters

    from critic_landscape.adhdp.networks import load_vector, torch_module

    rng = np.random.default_rng(0)
    c = rng.normal(size=SPEC.n_params)
    p = filter_plane(c, SPEC, seed=5, bias="element")
    raw = np.random.default_rng(5).standard_normal((2, SPEC.n_params))  # the plane's raw draw

    def params(w):
        return ModelParameters(
            [t.detach().clone() for t in load_vector(torch_module(SPEC), w).parameters()]
        )

    centre = params(c)
    for k in range(2):
        d = params(raw[k])
        d.filter_normalize_(centre)
        np.testing.assert_allclose(p.directions[k], d.as_numpy(), rtol=1e-13)


def test_filter_plane_from_a_torch_module():
    module = torch.nn.Sequential(
        torch.nn.Linear(3, 4), torch.nn.Tanh(), torch.nn.Linear(4, 2), torch.nn.Linear(2, 1)
    )
    shapes = param_shapes(module)
    assert shapes == [(4, 3), (4,), (2, 4), (2,), (1, 2), (1,)]
    c = np.random.default_rng(0).normal(size=sum(int(np.prod(s)) for s in shapes))
    p = filter_plane(c, module, seed=0)
    np.testing.assert_allclose(
        np.linalg.norm(p.directions[0][:12].reshape(4, 3), axis=1),
        np.linalg.norm(c[:12].reshape(4, 3), axis=1),
    )
    with pytest.raises(CriticLandscapeError, match="hold"):
        filter_plane(c[:-1], module)
    with pytest.raises(CriticLandscapeError, match="bias rule"):
        filter_plane(c, module, bias="keep")


def test_project_recovers_plane_coordinates_and_offplane_distance():
    rng = np.random.default_rng(1)
    c = rng.normal(size=40)
    for plane in (random_plane(c, 0), filter_plane(c, [(8, 5)], seed=2)):
        a, b = rng.normal(size=7), rng.normal(size=7)
        on = plane.points(a, b)
        pa, pb, off = project(plane, on)
        np.testing.assert_allclose(pa, a, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(pb, b, rtol=1e-12, atol=1e-13)
        assert np.all(off < 1e-12)
        # add a component orthogonal to both directions: coordinates unchanged, distance = its norm
        q, _ = np.linalg.qr(np.column_stack([plane.directions.T, rng.normal(size=40)]))
        normal = q[:, 2] * 0.7
        pa2, pb2, off2 = project(plane, on + normal)
        np.testing.assert_allclose(pa2, a, atol=1e-12)
        np.testing.assert_allclose(pb2, b, atol=1e-12)
        np.testing.assert_allclose(off2, 0.7, rtol=1e-12)
    # a single vector works too, and a non-finite one gives NaN
    pa, pb, off = project(random_plane(c, 0), c)
    assert pa == 0 and pb == 0 and off == 0
    assert np.isnan(project(random_plane(c, 0), np.full(40, np.nan))[0])


def test_directions_plane_and_validation():
    c = np.zeros(5)
    d = np.array([[1.0, 1, 0, 0, 0], [1.0, 0, 0, 0, 0]])
    p = directions_plane(c, d, orthonormalize=True)
    assert p.orthonormal
    np.testing.assert_allclose(p.directions[0], d[0] / np.sqrt(2))
    assert directions_plane(c, d).kind == "custom" and not directions_plane(c, d).orthonormal
    with pytest.raises(CriticLandscapeError, match="linearly dependent"):
        directions_plane(c, np.array([[1.0, 2, 0, 0, 0], [2.0, 4, 0, 0, 0]]))
    with pytest.raises(CriticLandscapeError, match="shape"):
        directions_plane(c, np.ones((3, 5)))
    with pytest.raises(CriticLandscapeError, match="finite"):
        Plane(center=np.array([np.nan, 0, 0, 0, 0]), directions=d)
    moved = p.recentered(np.ones(5))
    np.testing.assert_array_equal(moved.directions, p.directions)
    np.testing.assert_array_equal(moved.center, np.ones(5))


def test_hessian_plane_takes_largest_magnitude_eigenvectors():
    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    lam = np.array([0.1, -5.0, 0.3, 2.0, 0.0, 1.0])
    H = q @ np.diag(lam) @ q.T
    p = hessian_plane(np.zeros(6), H)
    assert p.info["hessian_top_eigenvalues"] == pytest.approx([-5.0, 2.0])
    for k, ev in enumerate((-5.0, 2.0)):
        np.testing.assert_allclose(H @ p.directions[k], ev * p.directions[k], atol=1e-12)
    assert p.orthonormal
