"""Training throughput: the numba ADHDP kernel against the plain torch-autograd ADHDP step.

Environment steps per second (each step: dynamics + K critic + K actor inner updates, K = 30),
for both systems and every critic update form (si2001, residual, td0, and the target-critic
and stabilizer options), on one core, in the same process and on the same settings and initial
weights. Both sides run whole episodes back to back (re-drawing the weights if a run diverges)
until a step budget is spent, so episode starts and failures are part of the cost.

The spacecraft uses ``critic_rescale_max = 1.5`` here: under the paper's settings its critic
diverges within a few hundred steps (docs/training.md), and saturated networks would time an
unrepresentative regime.

    python benchmarks/train_throughput.py [--kernel-steps 300000] [--torch-steps 400]
                                          [--only si2001 residual ...]

Rates are per CPU second of this process (``time.process_time``), so that other jobs sharing
the machine do not distort the ratio; both sides are single-threaded. Exits non-zero if the
ratio is below 1000 for any form.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from critic_landscape.adhdp import kernels  # noqa: E402
from critic_landscape.adhdp.reference import TorchADHDP  # noqa: E402
from critic_landscape.adhdp.setup import (  # noqa: E402
    actor_spec,
    critic_lr_factor,
    critic_spec,
    init_weights,
)
from critic_landscape.adhdp.training import kernel_settings  # noqa: E402
from critic_landscape.envs.systems import (  # noqa: E402
    ACTION_DIM,
    STATE_DIM,
    initial_state,
    network_input_scale,
    system_params,
)
from critic_landscape.settings.adhdp import resolve_settings  # noqa: E402

MIN_RATIO = 1000.0
SETTINGS = {
    "cartpole": {"critic_epochs": 30, "actor_epochs": 30},
    "spacecraft": {"critic_epochs": 30, "actor_epochs": 30, "critic_rescale_max": 1.5},
}
# Each update form, and the options on top of the form they apply to.
FORMS = {
    "si2001": {"critic_update": "si2001"},
    "residual": {"critic_update": "residual"},
    "td0": {"critic_update": "td0"},
    "si2001 + target tau": {"critic_update": "si2001", "target_critic_tau": 0.01},
    "td0 + target every": {"critic_update": "td0", "target_critic_every": 100},
    "si2001 + clip + decay": {
        "critic_update": "si2001",
        "critic_grad_clip": 1.0,
        "critic_weight_decay": 1e-3,
        "actor_grad_clip": 1.0,
        "actor_weight_decay": 1e-3,
    },
    "residual + clip + decay": {
        "critic_update": "residual",
        "critic_grad_clip": 1.0,
        "critic_weight_decay": 1e-3,
    },
}


def kernel_rate(st: dict, seed: int, budget: int) -> tuple[float, int]:
    """Steps per second of kernels.run_episode, called once per episode as training does."""
    rng = np.random.default_rng(seed)
    cs, acs = critic_spec(st), actor_spec(st)
    wc, wa = init_weights(cs, st, rng), init_weights(acs, st, rng)
    wt = wc.copy()
    sd, ad = STATE_DIM[st["model"]], ACTION_DIM[st["model"]]
    trace = kernels.step_trace(st["max_steps"], sd, ad, acs.n_params)
    cfg, p = kernel_settings(st), system_params(st)
    scale, s0 = network_input_scale(st), initial_state(st).astype(np.float64)

    def episode(ep: int, t_global: int) -> int:
        n, _, status = kernels.run_episode(
            wc, wa, wt, cfg, p, scale, s0, critic_lr_factor(st, ep), t_global, trace
        )
        if status != kernels.OK:
            wc[:], wa[:] = init_weights(cs, st, rng), init_weights(acs, st, rng)
            wt[:] = wc
        return int(n)

    episode(1, 0)  # compile / load the cache outside the timing
    steps, ep = 0, 1
    t0 = time.process_time()
    while steps < budget:
        ep += 1
        steps += episode(ep, steps)
    return steps / (time.process_time() - t0), steps


def torch_rate(st: dict, seed: int, budget: int) -> tuple[float, int]:
    """Steps per second of adhdp.reference.TorchADHDP, episode after episode."""
    rng = np.random.default_rng(seed)
    cs, acs = critic_spec(st), actor_spec(st)
    agent = TorchADHDP(st, init_weights(cs, st, rng), init_weights(acs, st, rng))
    agent.run_episode(max_steps=2)  # warm up
    steps, ep = 0, 0
    t0 = time.process_time()
    while steps < budget:
        ep += 1
        log = agent.run_episode(critic_lr_factor(st, ep), max_steps=budget - steps, t_global=steps)
        steps += log["length"]
    return steps / (time.process_time() - t0), steps


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--kernel-steps", type=int, default=300_000)
    ap.add_argument("--torch-steps", type=int, default=400)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", nargs="*", choices=sorted(FORMS), help="forms (default: all)")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    ok = True
    print("| system | form | K critic + actor | kernel steps/s | torch steps/s | ratio |")
    print("| --- | --- | --- | --- | --- | --- |")
    for system, base in SETTINGS.items():
        for form in args.only or FORMS:
            st = resolve_settings(system, overrides={**base, **FORMS[form]})
            k_rate, _ = kernel_rate(st, args.seed, args.kernel_steps)
            t_rate, _ = torch_rate(st, args.seed, args.torch_steps)
            ratio = k_rate / t_rate
            ok &= ratio >= MIN_RATIO
            K = f"{st['critic_epochs']} + {st['actor_epochs']}"
            print(
                f"| {system} | {form} | {K} | {k_rate:,.0f} | {t_rate:,.1f} | {ratio:,.0f}x |",
                flush=True,
            )
    if not ok:
        print(f"ratio below {MIN_RATIO:.0f}x", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
