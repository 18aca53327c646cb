"""The comparable landscape's bootstrap errors: numpy against the fused numba kernel, in one process.

    python benchmarks/bootstrap_errors.py [--resolution 31] [--samples 2180] [--repeats 5]

The bootstrap of a comparable landscape (comparable.uncertainty) reweights the per-sample
squared errors at every grid node. They were computed with the numpy engine after the grid's
loss (the numba kernel); now the kernel's per-sample variant makes them once and the loss is
their mean. This times, on a seeded probe-sized batch and the spacecraft and cart-pole critic
shapes (MLPSpec 9-10-1 bipolar with biases, 111 weights; 5-6-1 bipolar without, 36; si2001 and residual forms):

* before: ``plane_loss`` (mlp) of the grid + ``numpy_plane_squared_errors`` of the grid;
* after: ``mlp_plane_squared_errors`` of the grid (its mean is the loss);

each the best of ``--repeats`` after a warm-up call (numba's compiled code loaded), and prints
both, their ratio, and the largest difference between the two losses (relative).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.landscape.loss import plane_loss, reference_batch
from critic_landscape.landscape.mlp_engine import mlp_plane_squared_errors
from critic_landscape.landscape.mlp_numpy import numpy_plane_squared_errors
from critic_landscape.landscape.projection import random_plane

SHAPES = {
    "spacecraft 9-10-1": MLPSpec(9, 10, 1, bias=True, activation="bipolar"),
    "cart-pole 5-6-1": MLPSpec(5, 6, 1, bias=False, activation="bipolar"),
}


def best(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--resolution", type=int, default=31)
    ap.add_argument("--samples", type=int, default=2180)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    n, res = args.samples, args.resolution
    axis = np.linspace(-1.0, 1.0, res)
    aa, bb = (g.ravel() for g in np.meshgrid(axis, axis, indexing="ij"))
    print(f"{res} x {res} grid, {n} samples, best of {args.repeats}")
    print(
        "| critic | form | before (loss + numpy errors) | after (kernel errors) | ratio | max rel. diff |"
    )
    print("| --- | --- | ---: | ---: | ---: | ---: |")
    for name, spec in SHAPES.items():
        for form in ("si2001", "residual"):
            rng = np.random.default_rng(0)
            c = rng.normal(0, 0.5, spec.n_params)
            x = rng.normal(size=(n, spec.n_in))
            xp = np.vstack([x[:1], x[:-1]])
            batch = reference_batch(spec, c, x, xp, rng.random(n), np.zeros(n), 0.95, form)
            plane = random_plane(c, seed=1)

            case = (spec, plane, aa, bb, batch)

            def before(case=case):
                plane_loss(*case, "mlp")
                return numpy_plane_squared_errors(*case)

            def after(case=case):
                return mlp_plane_squared_errors(*case)

            t_before, t_after = best(before, args.repeats), best(after, args.repeats)
            loss_before = plane_loss(*case, "mlp")
            loss_after = after().mean(axis=1)
            diff = float(np.max(np.abs(loss_after - loss_before) / np.abs(loss_before)))
            print(
                f"| {name} | {form} | {t_before * 1e3:.1f} ms | {t_after * 1e3:.1f} ms "
                f"| {t_before / t_after:.2f}x | {diff:.1e} |"
            )


if __name__ == "__main__":
    main()
