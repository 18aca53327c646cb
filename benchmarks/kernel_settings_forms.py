"""The ADHDP kernel's settings as a slot vector (``cfg[C_GAMMA]``, what adhdp/kernels.py takes)
against named settings (``cfg.gamma``): a namedtuple, and a numpy record.

The named variants are made from kernels.py's own source by one substitution, every
``cfg[C_NAME]`` read becoming ``cfg.name``, and loaded as modules of their own; so the three
variants run the same algorithm, compiled in the same process, and must give bit-identical
weights (checked). Each variant trains the default cart-pole and spacecraft settings (the
spacecraft with critic_rescale_max = 1.5, as benchmarks/train_throughput.py, so that saturated
networks do not time an unrepresentative regime) episode after episode until a step budget is
spent, the variants interleaved, ``--reps`` times; steps per CPU second of this process
(``time.process_time``). Prints per system each variant's median rate and its ratio to the
slot vector's.

    python benchmarks/kernel_settings_forms.py [--steps 200000] [--reps 5]
                                               [--variants namedtuple record]

The first run compiles each variant for each network shape (tens of seconds each); the
variants' modules are kept in --build (default: a directory under the system's temp dir) so
that numba's cache serves later runs.
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import sys
import tempfile
import time
from collections import namedtuple
from pathlib import Path

import numpy as np

from critic_landscape.adhdp import kernels
from critic_landscape.adhdp.setup import actor_spec, critic_lr_factor, critic_spec, init_weights
from critic_landscape.adhdp.training import kernel_settings
from critic_landscape.envs.systems import (
    ACTION_DIM,
    STATE_DIM,
    initial_state,
    network_input_scale,
    system_params,
)
from critic_landscape.settings.adhdp import resolve_settings

SETTINGS = {"cartpole": {}, "spacecraft": {"critic_rescale_max": 1.5}}
SLOTS = [n for n in dir(kernels) if n.startswith("C_")]
FIELDS = sorted((getattr(kernels, n), n[2:].lower()) for n in SLOTS)
Named = namedtuple("Named", [f for _, f in FIELDS])


def named_source() -> str:
    """kernels.py with every cfg[C_NAME] read as cfg.name."""
    src = Path(kernels.__file__).read_text()
    out, n = re.subn(r"cfg\[C_([A-Z_]+)\]", lambda m: f"cfg.{m.group(1).lower()}", src)
    assert n > 30 and "cfg[" not in out, "a cfg read the substitution missed"
    return out


def load_module(name: str, source: str, build: Path):
    path = build / f"{name}.py"
    if not path.exists() or path.read_text() != source:
        path.write_text(source)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def as_namedtuple(vec: np.ndarray) -> Named:
    return Named(*(float(vec[i]) for i, _ in FIELDS))


def as_record(vec: np.ndarray) -> np.record:
    rec = np.zeros(1, dtype=[(f, np.float64) for _, f in FIELDS]).view(np.recarray)
    for i, f in FIELDS:
        rec[f][0] = vec[i]
    return rec[0]


def rate(module, cfg, st: dict, budget: int, seed: int = 0) -> tuple[float, np.ndarray]:
    """Steps per CPU second over whole episodes; returns it and the final critic weights."""
    rng = np.random.default_rng(seed)
    cs, acs = critic_spec(st), actor_spec(st)
    wc, wa = init_weights(cs, st, rng), init_weights(acs, st, rng)
    wt = wc.copy()
    trace = kernels.step_trace(
        st["max_steps"], STATE_DIM[st["model"]], ACTION_DIM[st["model"]], acs.n_params
    )
    p, scale = system_params(st), network_input_scale(st)
    s0 = initial_state(st).astype(np.float64)
    steps, ep = 0, 0
    t0 = time.process_time()
    while steps < budget:
        ep += 1
        n, _, status = module.run_episode(
            wc, wa, wt, cfg, p, scale, s0, critic_lr_factor(st, ep), steps, trace
        )
        steps += int(n)
        if status != kernels.OK:
            wc[:], wa[:] = init_weights(cs, st, rng), init_weights(acs, st, rng)
            wt[:] = wc
    return steps / (time.process_time() - t0), wc.copy()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=200_000)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument(
        "--variants", nargs="*", default=["namedtuple", "record"], choices=["namedtuple", "record"]
    )
    ap.add_argument("--build", type=Path, default=Path(tempfile.gettempdir()) / "kernel_forms")
    args = ap.parse_args(argv)
    args.build.mkdir(parents=True, exist_ok=True)
    named = load_module("kernels_named", named_source(), args.build)
    named_forms = {"namedtuple": as_namedtuple, "record": as_record}
    variants = {"slot vector": (kernels, lambda v: v)}
    variants |= {k: (named, named_forms[k]) for k in args.variants}
    ok = True
    rows = []
    for system, over in SETTINGS.items():
        st = resolve_settings(system, overrides=over)
        vec = kernel_settings(st)
        cfgs = {k: make(vec) for k, (_, make) in variants.items()}
        small = max(st["max_steps"], 2000)  # compile / load the caches outside the timing
        finals = {}
        for k, (m, _) in variants.items():
            t0 = time.perf_counter()
            finals[k] = rate(m, cfgs[k], st, small)[1]
            print(
                f"{system}, {k}: first call (compile or cache load) {time.perf_counter() - t0:.1f} s"
            )
        ok &= all(np.array_equal(w, finals["slot vector"]) for w in finals.values())
        rates = {k: [] for k in variants}
        for _ in range(args.reps):
            for k, (m, _) in variants.items():
                rates[k].append(rate(m, cfgs[k], st, args.steps)[0])
        base = np.median(rates["slot vector"])
        for k, r in rates.items():
            med = np.median(r)
            reps = ", ".join(f"{x:,.0f}" for x in r)
            rows.append(f"| {system} | {k} | {med:,.0f} | {med / base:.3f} | {reps} |")
    print("| system | settings | median steps/s | ratio to slot vector | reps |")
    print("| --- | --- | --- | --- | --- |")
    print("\n".join(rows))
    if not ok:
        print("the variants' weights differ", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
