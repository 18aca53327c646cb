"""The package's two tanh evaluation orders (critic_landscape.numerics) against each other and
against np.tanh: how many values differ between them, by how many ulp, and each one's error.

    python benchmarks/tanh_forms.py

Each form is compiled as its caller compiles it (the tests' helpers: tests/helpers/
kernel_networks.py). Inputs: [-50, 50] in steps of 1e-4, 10^6 uniform on [-50, 50] and 10^6
normal(0, 3) values (seed 0).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from helpers.kernel_networks import tanh_of_scaled_array, tanh_throughput_array  # noqa: E402


def main() -> int:
    rng = np.random.default_rng(0)
    x = np.concatenate(
        [np.linspace(-50, 50, 1_000_001), rng.uniform(-50, 50, 10**6), rng.normal(0, 3, 10**6)]
    )
    ref = np.tanh(x)
    kernel, engine = np.empty_like(x), np.empty_like(x)
    tanh_of_scaled_array(x, 2.0, kernel)
    tanh_throughput_array(x, engine)
    ulp = np.spacing(np.abs(ref).clip(np.finfo(float).tiny))
    differ = kernel != engine
    print(f"{x.size} inputs: the two forms differ at {differ.sum()} ({differ.mean():.1%}),")
    print(f"  by at most {np.max(np.abs(kernel - engine) / ulp):.0f} ulp")
    for name, y in (("tanh_of_scaled", kernel), ("tanh_throughput", engine)):
        err = np.abs(y - ref)
        rel = (err[ref != 0] / np.abs(ref[ref != 0])).max()
        print(
            f"{name}: max abs {err.max():.3g}, max rel {rel:.3g}, max {np.max(err / ulp):.0f} ulp"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
