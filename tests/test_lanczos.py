"""Lanczos top-k Hessian eigenpairs from Hessian-vector products (landscape.lanczos): the dense
Hessian's eigenpairs and plane for small critics, PyHessian's power iteration on a 256 x 256
head, chunking that changes nothing, and bad input refused by name."""

import numpy as np
import pytest
import torch
from scipy.sparse.linalg import LinearOperator

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec, StackSpec, torch_module
from critic_landscape.curvature.lanczos import (
    HessianVectorProduct,
    fix_sign,
    hvp_operator,
    lanczos_hessian_plane,
    top_hessian_eigenpairs,
)
from critic_landscape.landscape.batch import ReferenceBatch
from critic_landscape.landscape.loss import full_hessian
from critic_landscape.landscape.projection import hessian_plane

# One-term (si2001: gamma J(x) - y) and two-term (residual: gamma J(x) - J(xprev) - y) losses.
FORMS = ("si2001", "residual")


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """One torch thread: on a shared 2-core machine two threads ran the 256 x 256 test 20x slower."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def relu_stack(sizes: tuple[int, ...]) -> torch.nn.Module:
    """A float64 ReLU layer stack (SB3's create_mlp shape), seeded."""
    torch.manual_seed(0)
    return torch_module(StackSpec(sizes, "relu"), torch.float64)


def small_module() -> torch.nn.Module:
    return relu_stack((4, 16, 16, 1))


def head_256() -> torch.nn.Module:
    """One head of SB3's SAC critic on the spacecraft (obs 6 + action 3)."""
    return relu_stack((9, 256, 256, 1))


# name: (critic factory, input width)
CRITICS = {
    "cartpole": (lambda: MLPSpec(n_in=5, n_hidden=6, bias=False), 5),  # P = 36
    "spacecraft": (lambda: MLPSpec(n_in=9, n_hidden=10, bias=True), 9),  # P = 111
    "module": (small_module, 4),  # P = 369
}


def n_params(critic) -> int:
    if isinstance(critic, MLPSpec):
        return critic.n_params
    return sum(p.numel() for p in critic.parameters())


def random_batch(n_in: int, n: int, td_form: str, seed: int) -> ReferenceBatch:
    """A batch with random inputs and targets (the loss only needs them fixed)."""
    rng = np.random.default_rng(seed)
    x = rng.normal(0.0, 0.5, (n, n_in))
    xp = rng.normal(0.0, 0.5, (n, n_in))
    return ReferenceBatch(
        critic_input=x,
        prev_critic_input=xp,
        reward=rng.random(n),
        failed=np.zeros(n, dtype=np.int8),
        target=rng.normal(size=n),
        gamma=0.95,
        td_form=td_form,
    )


@pytest.fixture(scope="module", params=[(c, f) for c in CRITICS for f in FORMS], ids=str)
def case(request):
    """(critic, centre, batch, dense eigenvalues sorted by decreasing |lambda|, their vectors)."""
    name, form = request.param
    make, n_in = CRITICS[name]
    critic = make()
    center = np.random.default_rng(1).normal(0.0, 0.5, n_params(critic))
    batch = random_batch(n_in, 64, form, seed=2)
    hessian = full_hessian(critic, center, batch)
    values, vectors = np.linalg.eigh(hessian)
    order = np.argsort(-np.abs(values), kind="stable")
    return critic, center, batch, hessian, values[order], vectors[:, order].T


def test_hvp_is_the_dense_hessian_times_v(case):
    critic, center, batch, hessian, _, _ = case
    op = hvp_operator(critic, center, batch)
    P = center.size
    assert isinstance(op, LinearOperator) and op.shape == (P, P) and op.dtype == np.float64
    V = np.random.default_rng(3).standard_normal((P, 3))
    for v in V.T:
        dense = hessian @ v
        assert np.max(np.abs(op @ v - dense)) <= 1e-10 * np.max(np.abs(dense))
    # A block of vectors (matmat) is the same products column by column.
    dense = hessian @ V
    assert np.max(np.abs(op @ V - dense)) <= 1e-10 * np.max(np.abs(dense))


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_top_k_are_the_dense_eigenpairs(case, k):
    critic, center, batch, _, lam, vec = case
    values, vectors, hvps = top_hessian_eigenpairs(critic, center, batch, k=k)
    assert values.shape == (k,) and vectors.shape == (k, center.size)
    assert isinstance(hvps, int) and hvps > 0
    scale = abs(lam[0])
    assert np.all(np.diff(np.abs(values)) <= 1e-12 * scale)  # decreasing |lambda|
    assert np.max(np.abs(np.abs(values) - np.abs(lam[:k]))) <= 1e-8 * scale
    # Signed values too, unless |lambda_k| ties with |lambda_k+1| (then either may come).
    if abs(lam[k - 1]) - abs(lam[k]) > 1e-6 * scale:
        assert np.max(np.abs(values - lam[:k])) <= 1e-8 * scale
    np.testing.assert_allclose(np.linalg.norm(vectors, axis=1), 1.0, rtol=0, atol=1e-12)
    for i in range(k):
        gap = np.min(np.abs(np.delete(lam, i) - lam[i])) / scale
        if gap > 1e-4:  # an eigenvector is defined (to 1e-8) only apart from its neighbours
            assert abs(vectors[i] @ vec[i]) > 1 - 1e-8
            # Signed as the planes are: the largest-|entry| component positive.
            assert vectors[i][np.argmax(np.abs(vectors[i]))] > 0
            np.testing.assert_allclose(vectors[i], fix_sign(vec[i]), rtol=0, atol=1e-6)


def test_deterministic_for_a_seed(case):
    critic, center, batch, _, _, _ = case
    a = top_hessian_eigenpairs(critic, center, batch, k=2, seed=5)
    b = top_hessian_eigenpairs(critic, center, batch, k=2, seed=5)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert a[2] == b[2]


def test_lanczos_plane_is_the_dense_hessian_plane(case):
    critic, center, batch, hessian, _, _ = case
    dense = hessian_plane(center, hessian)
    plane = lanczos_hessian_plane(critic, center, batch, seed=0)
    assert plane.kind == "hessian"
    assert np.max(np.abs(plane.directions - dense.directions)) <= 1e-8
    np.testing.assert_array_equal(plane.center, center)
    lam = np.array(dense.info["hessian_top_eigenvalues"])
    got = np.array(plane.info["hessian_top_eigenvalues"])
    assert np.max(np.abs(got - lam)) <= 1e-8 * abs(lam[0])
    assert plane.info["hessian_method"] == "lanczos"
    assert plane.info["hessian_hvps"] > 0


def test_chunks_over_samples_add_up_to_the_whole_batch():
    make, n_in = CRITICS["module"]
    critic = make()
    center = np.random.default_rng(1).normal(0.0, 0.5, n_params(critic))
    batch = random_batch(n_in, 100, "residual", seed=4)
    whole = HessianVectorProduct(critic, center, batch)
    # A budget of a few samples' activations: many uneven chunks.
    small = HessianVectorProduct(critic, center, batch, chunk_bytes=8 * 8 * 7 * 60)
    assert whole.samples == 100 and 1 < small.samples < 100 and 100 % small.samples != 0
    v = np.random.default_rng(5).standard_normal(center.size)
    hv = whole(v)
    assert np.max(np.abs(small(v) - hv)) <= 1e-12 * np.max(np.abs(hv))
    assert whole.calls == 1 and small.calls == 1


def test_a_large_replay_batch_is_chunked():
    """4096 samples through a 256 x 256 head: the double backward goes in bounded chunks."""
    critic = head_256()
    center = torch.nn.utils.parameters_to_vector(critic.parameters()).detach().numpy()
    batch = random_batch(9, 4096, "semi_gradient", seed=6)
    hvp = HessianVectorProduct(critic, center, batch)
    # Forward activations per sample: 9 inputs, 4 x 256 hidden, 1 output (float64).
    per_sample = 8 * (9 + 4 * 256 + 1)
    assert hvp.samples < 4096
    assert 8 * per_sample * hvp.samples <= 64 * 1024**2


# PyHessian's own loss.backward(create_graph=True) warns of the parameter-gradient cycle.
@pytest.mark.filterwarnings("ignore:Using backward\\(\\) with create_graph=True:UserWarning")
def test_top_eigenvalue_matches_pyhessian_power_iteration():
    """PyHessian (Yao et al. 2020) on a 256 x 256 head, 512 samples, random targets.

    Its power iteration stops when the Rayleigh quotient changes by < 1e-3 relative between
    iterations and returns the quotient compared last; the increments that remain shrink by
    r = (lambda_2 / lambda_1)^2 per step, so its error is at most 1e-3 / (1 - r) relative
    (the tolerance used). A Rayleigh quotient never exceeds lambda_max, so it is also one-sided.
    """
    from pyhessian import hessian

    model = head_256()
    rng = np.random.default_rng(0)
    n = 512
    x = rng.standard_normal((n, 9))
    y = rng.standard_normal(n)
    batch = ReferenceBatch(x, x, np.zeros(n), np.zeros(n, np.int8), y, 1.0, "semi_gradient")
    center = torch.nn.utils.parameters_to_vector(model.parameters()).detach().numpy().copy()
    values, vectors, _ = top_hessian_eigenpairs(model, center, batch, k=2)
    assert values[0] > 0  # largest-|lambda| is lambda_max: the one-sided bound applies

    torch.manual_seed(0)
    # PyHessian draws its start vector with torch.randn: float64 like the model.
    default = torch.get_default_dtype()
    torch.set_default_dtype(torch.float64)
    try:
        h = hessian(
            model,
            lambda out, t: 0.5 * ((out - t) ** 2).mean(),
            data=(torch.as_tensor(x), torch.as_tensor(y).reshape(-1, 1)),
            cuda=False,
        )
        (theirs,), (their_vector,) = h.eigenvalues(top_n=1)
    finally:
        torch.set_default_dtype(default)
    tol = 1e-3 / (1 - (values[1] / values[0]) ** 2)
    assert abs(theirs - values[0]) <= tol * abs(values[0])
    assert theirs <= values[0] * (1 + 1e-12)
    v = torch.cat([t.reshape(-1) for t in their_vector]).numpy()
    assert abs(v @ vectors[0]) / np.linalg.norm(v) > 0.999


def test_bad_input_refused_by_name():
    make, n_in = CRITICS["spacecraft"]
    spec = make()
    center = np.random.default_rng(1).normal(0.0, 0.5, spec.n_params)
    batch = random_batch(n_in, 20, "si2001", seed=2)
    for k in (0, -1, spec.n_params, spec.n_params + 1, 1.5, True):
        with pytest.raises(CriticLandscapeError, match="k must be"):
            top_hessian_eigenpairs(spec, center, batch, k=k)
    bad = center.copy()
    bad[3] = np.nan
    with pytest.raises(CriticLandscapeError, match="finite"):
        top_hessian_eigenpairs(spec, bad, batch)
    bad[3] = np.inf
    with pytest.raises(CriticLandscapeError, match="finite"):
        hvp_operator(spec, bad, batch)
    with pytest.raises(CriticLandscapeError, match="finite"):
        lanczos_hessian_plane(spec, bad, batch)
    with pytest.raises(CriticLandscapeError, match="parameters"):
        hvp_operator(spec, center[:-1], batch)
    with pytest.raises(CriticLandscapeError, match="vector of"):
        HessianVectorProduct(spec, center, batch)(np.ones(3))
