"""The package's arithmetic tanh (critic_landscape.numerics) against np.tanh, in both of its
evaluation orders, compiled as their callers compile them."""

import numpy as np
import pytest
from helpers.kernel_networks import tanh_of_scaled_array, tanh_throughput_array

# numerics' stated accuracy
MAX_ABS, MAX_REL = 2.3e-16, 6.4e-16


def _inputs() -> np.ndarray:
    rng = np.random.default_rng(0)
    tiny = np.logspace(-300, np.log10(50), 20001)
    return np.concatenate(
        [
            np.linspace(-50, 50, 1_000_001),
            rng.uniform(-50, 50, 200_000),
            rng.normal(0, 3, 200_000),
            tiny,
            -tiny,
            [0.0, -0.0, 18.99, 19.0, 20.0, 40.0, 1e300, -1e300, np.inf, -np.inf],
        ]
    )


def _forms(x: np.ndarray) -> dict[str, np.ndarray]:
    out = {}
    for name, call in [
        ("tanh_of_scaled, zs = 2", lambda o: tanh_of_scaled_array(x, 2.0, o)),
        ("tanh_of_scaled, zs = 1 at 2x", lambda o: tanh_of_scaled_array(2.0 * x, 1.0, o)),
        ("tanh_throughput", lambda o: tanh_throughput_array(x, o)),
    ]:
        out[name] = np.empty_like(x)
        call(out[name])
    return out


@pytest.fixture(scope="module")
def values():
    x = _inputs()
    return x, np.tanh(x), _forms(x)


@pytest.mark.parametrize(
    "form", ["tanh_of_scaled, zs = 2", "tanh_of_scaled, zs = 1 at 2x", "tanh_throughput"]
)
def test_tanh_is_within_its_stated_accuracy(values, form):
    x, ref, got = values
    y = got[form]
    err = np.abs(y - ref)
    assert err.max() <= MAX_ABS
    nonzero = ref != 0
    assert (err[nonzero] / np.abs(ref[nonzero])).max() <= MAX_REL
    assert np.all(np.abs(y) <= 1.0) and np.array_equal(np.sign(y), np.sign(ref))
    assert np.array_equal(np.signbit(y), np.signbit(ref))  # -0.0 stays -0.0
    # past the clamp, exactly +-1 (np.tanh is 1.0 there too: from |x| = 18.9903)
    far = np.abs(x) >= 20.0
    np.testing.assert_array_equal(y[far], np.sign(x[far]))
    np.testing.assert_array_equal(ref[far], np.sign(x[far]))


def test_the_bipolar_sigmoid_is_tanh_of_half_its_argument(values):
    _, _, got = values
    assert np.array_equal(got["tanh_of_scaled, zs = 2"], got["tanh_of_scaled, zs = 1 at 2x"])


def test_a_nan_gives_nan():
    out = np.empty(1)
    tanh_of_scaled_array(np.array([np.nan]), 2.0, out)
    assert np.isnan(out[0])
