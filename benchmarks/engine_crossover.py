"""Where the numba engine starts to pay: numpy vs numba loss grids, start-up included.

A landscape job runs in a fresh interpreter, so the numba engine costs its kernel time plus the
~0.8 s of importing numba and loading the compiled kernel from the cache; the numpy engine
costs only its (slower) arithmetic. This prints, per workload (grid points x samples x hidden
units x J terms), the two engines' times in one process (best of repeats, interleaved), the
numba start-up measured in fresh interpreters, the ratio numpy / (numba + start-up), and the
work above which numba wins: the basis of ``critic_landscape.landscape.loss.NUMBA_WORK``.

    python benchmarks/engine_crossover.py
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

import numpy as np

from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.landscape import NUMBA_WORK, grid_loss, reference_batch, symmetric_axis
from critic_landscape.landscape.projection import random_plane

START = """
import time; t0 = time.perf_counter()
import numpy as np
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.landscape import grid_loss, reference_batch, symmetric_axis
from critic_landscape.landscape.projection import random_plane
spec = MLPSpec(5, 6)
c = np.full(spec.n_params, 0.1)
x = np.ones((4, 5))
b = reference_batch(spec, c, x, x, np.zeros(4), np.zeros(4), 0.95)
a = symmetric_axis(1.0, 3)
grid_loss(spec, random_plane(c), a, a, b, engine="{engine}")
print(time.perf_counter() - t0)
"""


def fresh_seconds(engine: str, repeats: int = 5) -> float:
    """Median seconds, in a fresh interpreter, to import and compute a 3 x 3 grid."""
    times = [
        float(
            subprocess.run(
                [sys.executable, "-c", START.format(engine=engine)],
                check=True,
                capture_output=True,
                text=True,
            ).stdout
        )
        for _ in range(repeats)
    ]
    return statistics.median(times)


def timed(fn, repeats: int = 3) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    startup = fresh_seconds("mlp") - fresh_seconds("numpy")
    print(f"numba start-up (fresh interpreter, mlp minus numpy engine): {startup:.2f} s")
    rng = np.random.default_rng(0)
    print(f"{'spec':>10s} {'samples':>8s} {'work':>9s} {'numpy s':>8s} {'numba s':>8s} "
          f"{'numba+start s':>13s} {'numpy/(numba+start)':>20s}")  # fmt: skip
    rows = []
    for (n_in, hidden, bias), samples in [
        ((5, 6, False), 25),
        ((9, 10, True), 100),
        ((5, 6, False), 1000),
        ((9, 10, True), 1000),
        ((5, 6, False), 6000),
        ((9, 10, True), 6000),
        ((5, 6, False), 20000),
    ]:
        spec = MLPSpec(n_in, hidden, bias=bias)
        c = rng.uniform(-1 / 3, 1 / 3, spec.n_params)
        x = rng.normal(scale=0.3, size=(samples, n_in))
        batch = reference_batch(spec, c, x, x[::-1], rng.random(samples), np.zeros(samples), 0.95)
        plane, axis = random_plane(c, seed=0), symmetric_axis(1.0, 51)
        grid_loss(spec, plane, axis[:3], axis[:3], batch, engine="mlp")  # compile / load
        t_np = timed(lambda: grid_loss(spec, plane, axis, axis, batch, engine="numpy"))  # noqa: B023
        t_nb = timed(lambda: grid_loss(spec, plane, axis, axis, batch, engine="mlp"))  # noqa: B023
        work = 51 * 51 * samples * hidden
        rows.append((work, t_np, t_nb + startup))
        print(f"{n_in}-{hidden}-1 {samples:8d} {work:9.1e} {t_np:8.3f} {t_nb:8.3f} "
              f"{t_nb + startup:13.3f} {t_np / (t_nb + startup):20.2f}")  # fmt: skip
    # numpy's and numba's cost per unit of work, fitted over the larger workloads
    big = [r for r in rows if r[0] >= 1e7]
    per_np = statistics.median(r[1] / r[0] for r in big)
    per_nb = statistics.median((r[2] - startup) / r[0] for r in big)
    crossover = startup / (per_np - per_nb) if per_np > per_nb else float("inf")
    print(
        f"numpy {per_np * 1e9:.1f} ns, numba {per_nb * 1e9:.1f} ns per unit of work; "
        f"numba pays above {crossover:.1e} (NUMBA_WORK = {NUMBA_WORK:.1e})"
    )


if __name__ == "__main__":
    main()
