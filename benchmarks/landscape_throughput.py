"""Landscape throughput: our engines vs loss-landscapes vs the tanh floor.

The targets are those of docs/design.md section 8.

Workload: the spacecraft critic (9 -> 10 -> 1, bipolar hidden layer, biases), a 1000-step
reference batch, a 51 x 51 grid on one random orthonormal plane. Timed in one process:

* ``mlp``: our fast path (numba kernel), after a warm-up call;
* ``mlp residual``: the same for td_form ``residual`` (the live Bellman residual, J on both the
  input and the previous input, so ~2x the tanh of the frozen forms), interleaved with ``mlp``;
* ``torch``: our generic engine (vmap over functional_call);
* ``loss-landscapes``: ``loss_landscapes.planar_interpolation`` (one torch model evaluation per
  grid point) on the same plane and batch;
* floor: grid points x hidden units x samples tanh evaluations by ``numpy.tanh`` on an
  in-cache (hidden x samples) array, repeated once per grid point.

Each time is the best of repeats interleaved with its comparator (fast path with the floor,
generic path with loss-landscapes), so that load from other jobs on the shared machine hits
both sides of a ratio alike.

Prints the times, the ratios and a JSON line; exits 1 if the fast path is slower than
loss-landscapes or more than 2x the floor, or its residual form more than 3x its frozen form. The
loss values of the engines are compared too (the residual form: fast vs generic torch).

    python benchmarks/landscape_throughput.py [--samples 1000] [--resolution 51]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
import torch

from critic_landscape.adhdp.networks import MLPSpec, load_vector, torch_module
from critic_landscape.landscape import grid_loss, reference_batch, symmetric_axis
from critic_landscape.landscape.projection import random_plane


def best_of(fn, repeats: int) -> float:
    """Minimum wall time [s] of ``repeats`` calls (the machine is shared: the minimum is the
    least disturbed run)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def workload(n_samples: int, seed: int = 0):
    spec = MLPSpec(9, 10, 1, bias=True, activation="bipolar")
    rng = np.random.default_rng(seed)
    # torch nn.Linear default init scale, as the spacecraft critic starts from.
    center = rng.uniform(-1 / 3, 1 / 3, spec.n_params)
    t = np.arange(n_samples) * 0.01
    state = (
        0.1
        * np.exp(-t[:, None] / 20)
        * np.cos(rng.uniform(0.5, 3, 6) * t[:, None] + rng.uniform(0, 6, 6))
    )
    action = np.tanh(state @ rng.normal(size=(6, 3)))
    x = np.hstack([state, action])
    xp = np.vstack([x[:1], x[:-1]])
    reward = 0.01 * np.sum(state**2, axis=1)
    failed = np.zeros(n_samples)
    batch = reference_batch(spec, center, x, xp, reward, failed, gamma=0.95)
    residual = reference_batch(spec, center, x, xp, reward, failed, 0.95, td_form="residual")
    return spec, random_plane(center, seed=0), batch, residual


def loss_landscapes_grid(spec, plane, batch, alpha, beta):
    """planar_interpolation on our grid; returns (values on our nodes (Na-1, Nb-1), time [s]).

    Its convention (loss_landscapes/main.py): with ``steps`` = n and dir = (end - start) / n,
    row i is start + i dir_one (i = 0..n-1); even rows hold start + (j + 1) dir_two, odd rows
    start + j dir_two (j = 0..n-1), an artefact of its in-place zig-zag walk. We start at the
    grid corner and step by one grid spacing, so row i is our alpha node i and column j our
    beta node j + 1 (even rows) or j (odd rows).
    """
    import loss_landscapes
    from loss_landscapes.metrics.metric import Metric

    n = alpha.size - 1
    da, db = alpha[1] - alpha[0], beta[1] - beta[0]
    start = plane.points(alpha[0], beta[0])
    x = torch.as_tensor(batch.prediction_input)
    y = torch.as_tensor(batch.target)
    scale = batch.prediction_scale

    class CriticMatchLoss(Metric):
        def __call__(self, model_wrapper) -> float:
            with torch.no_grad():
                j = model_wrapper.forward(x).reshape(-1)
                return float(torch.mean(0.5 * (scale * j - y) ** 2))

    def model(w):
        return load_vector(torch_module(spec, torch.float64), w)

    m0 = model(start)
    m1 = model(start + n * da * plane.directions[0])
    m2 = model(start + n * db * plane.directions[1])
    t0 = time.perf_counter()
    values = loss_landscapes.planar_interpolation(m0, m1, m2, CriticMatchLoss(), steps=n)
    elapsed = time.perf_counter() - t0
    return np.asarray(values), elapsed


def tanh_floor_fn(n_points: int, hidden: int, n_samples: int):
    """A call doing n_points x hidden x n_samples numpy tanh evaluations on an in-cache
    (hidden, n_samples) array, one np.tanh per grid point."""
    rng = np.random.default_rng(1)
    q = rng.normal(size=(hidden, n_samples))
    out = np.empty_like(q)

    def run():
        for _ in range(n_points):
            np.tanh(q, out=out)

    run()
    return run


def interleaved_best(fns: dict, repeats: int) -> dict:
    """Best time [s] of each function, calling them in turn ``repeats`` times, so that load from
    other jobs on the shared machine hits all of them alike."""
    best = {k: float("inf") for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            best[k] = min(best[k], best_of(fn, 1))
    return best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--resolution", type=int, default=51)
    ap.add_argument("--repeats", type=int, default=15)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)  # one core per job, as the pipeline runs landscapes (threads: 1)

    spec, plane, batch, residual = workload(args.samples)
    alpha = symmetric_axis(1.0, args.resolution)
    beta = symmetric_axis(1.0, args.resolution)
    G = alpha.size * beta.size

    ours = grid_loss(
        spec, plane, alpha, beta, batch, engine="mlp"
    )  # warm-up (numba compile / cache load)
    generic = grid_loss(spec, plane, alpha, beta, batch, engine="torch")
    ours_res = grid_loss(spec, plane, alpha, beta, residual, engine="mlp")  # warm-up, 2nd kernel
    generic_res = grid_loss(spec, plane, alpha, beta, residual, engine="torch")
    floor = tanh_floor_fn(G, spec.n_hidden, args.samples)
    best = interleaved_best(
        {
            "mlp": lambda: grid_loss(spec, plane, alpha, beta, batch, engine="mlp"),
            "residual": lambda: grid_loss(spec, plane, alpha, beta, residual, engine="mlp"),
            "floor": floor,
        },
        args.repeats,
    )
    t_mlp, t_res, t_floor = best["mlp"], best["residual"], best["floor"]
    ll_values, _ = loss_landscapes_grid(spec, plane, batch, alpha, beta)
    slow = interleaved_best(
        {
            "torch": lambda: grid_loss(spec, plane, alpha, beta, batch, engine="torch"),
            "ll": lambda: loss_landscapes_grid(spec, plane, batch, alpha, beta),
        },
        3,
    )
    t_torch, t_ll = slow["torch"], slow["ll"]
    # loss_landscapes_grid's own timer excludes building its three models; the difference is
    # ~1 ms, so timing the whole call is fair to it within the noise.

    # The three engines on the same nodes (see loss_landscapes_grid for the index shift).
    n = alpha.size - 1
    ll_on_ours = np.array([ours[i, 1 : n + 1] if i % 2 == 0 else ours[i, 0:n] for i in range(n)])
    agree_ll = float(np.max(np.abs(ll_values - ll_on_ours) / np.abs(ll_on_ours)))
    agree_torch = float(np.max(np.abs(generic - ours) / np.abs(ours)))
    agree_res = float(np.max(np.abs(generic_res - ours_res) / np.abs(ours_res)))

    tanh_count = G * spec.n_hidden * args.samples
    print(
        f"grid {alpha.size} x {beta.size} = {G} points, critic 9->10->1 ({spec.n_params} weights), {args.samples} samples"
    )
    print(f"tanh evaluations: {tanh_count:.3e}")
    print(
        f"  ours, fast MLP path      {t_mlp * 1e3:9.2f} ms  ({t_mlp / tanh_count * 1e9:.2f} ns per tanh)"
    )
    print(
        f"  ours, fast path, residual {t_res * 1e3:8.2f} ms  ({t_res / (2 * tanh_count) * 1e9:.2f} ns per tanh, 2x the tanh)"
    )
    print(f"  ours, generic torch path {t_torch * 1e3:9.2f} ms")
    print(f"  loss-landscapes          {t_ll * 1e3:9.2f} ms  ({n} x {n} points of its grid)")
    print(
        f"  numpy tanh floor         {t_floor * 1e3:9.2f} ms  ({t_floor / tanh_count * 1e9:.2f} ns per tanh)"
    )
    ll_per_point = t_ll / (n * n)
    speedup = ll_per_point * G / t_mlp
    floor_ratio = t_mlp / t_floor
    print(f"loss-landscapes time / ours (per grid point): {speedup:.1f}x")
    print(f"ours / tanh floor: {floor_ratio:.2f}")
    print(f"generic torch path / fast path: {t_torch / t_mlp:.1f}x")
    res_ratio = t_res / t_mlp
    print(f"fast path, residual form / frozen (si2001) form: {res_ratio:.2f}x")
    print(
        f"loss-landscapes time / generic torch path (per grid point): {ll_per_point * G / t_torch:.2f}x"
    )
    print(
        f"max relative difference: fast vs torch {agree_torch:.1e} (residual {agree_res:.1e}), fast vs loss-landscapes {agree_ll:.1e}"
    )
    summary = {
        "grid_points": G,
        "samples": args.samples,
        "hidden": spec.n_hidden,
        "t_fast_ms": round(t_mlp * 1e3, 3),
        "t_fast_residual_ms": round(t_res * 1e3, 3),
        "residual_ratio_to_frozen": round(res_ratio, 3),
        "t_torch_ms": round(t_torch * 1e3, 3),
        "t_loss_landscapes_ms_per_grid": round(ll_per_point * G * 1e3, 3),
        "t_floor_ms": round(t_floor * 1e3, 3),
        "speedup_vs_loss_landscapes": round(speedup, 2),
        "generic_speedup_vs_loss_landscapes": round(ll_per_point * G / t_torch, 2),
        "ratio_to_floor": round(floor_ratio, 3),
        "max_rel_diff_torch": agree_torch,
        "max_rel_diff_loss_landscapes": agree_ll,
        "max_rel_diff_torch_residual": agree_res,
    }
    print(json.dumps(summary))
    ok = (
        speedup >= 1.0
        and floor_ratio <= 2.0
        and res_ratio <= 3.0
        and agree_torch < 1e-12
        and agree_res < 1e-12
        and agree_ll < 1e-10
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
