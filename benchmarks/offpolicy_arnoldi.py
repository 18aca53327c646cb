"""How Arnoldi finds the rightmost eigenvalues of an SB3 critic's TD Jacobian: asked directly
(ARPACK's tolerance relative to |lambda|) against the rightmost of A + rho I to a tolerance
relative to rho (what td_spectrum.offpolicy does), on one episode of an off-policy run file.
Prints, per way, whether it converged, the Jacobian-vector products, the CPU seconds and the
relative abscissa found.

    python benchmarks/offpolicy_arnoldi.py RUN.nc --episode 500

RUN.nc: an off-policy run file with a replay batch at the episode (for example a
`config/offpolicy.yaml` spacecraft_sac run of benchmarks/td_spectrum_validation.py). Every call
has td_spectrum.offpolicy's bound of ARNOLDI_MAXITER restarts.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run")
    ap.add_argument("--episode", default="final")
    args = ap.parse_args()

    import torch

    from critic_landscape.files.ncfile import read_file
    from critic_landscape.landscape.offpolicy import offpolicy_episode
    from critic_landscape.td_spectrum.offpolicy import (
        ARNOLDI_K,
        RIGHTMOST_TOL,
        arnoldi_extremes,
        episode_field,
    )

    torch.set_num_threads(1)
    ds = read_file(args.run, "offpolicy_run")
    ep = offpolicy_episode(ds, args.episode, args.run)
    field, w = episode_field(ds, ep, args.run)
    wt = torch.as_tensor(np.asarray(w, np.float64))
    P = wt.numel()
    count = [0]

    def matvec(v: np.ndarray) -> np.ndarray:
        count[0] += 1
        return field.jvp(wt, torch.as_tensor(np.asarray(v, np.float64).reshape(-1))).numpy()

    matvec(np.ones(P))  # the first product traces torch.func's graph
    v0 = np.random.default_rng(0).standard_normal(P)

    def timed(mv, which: str, tol: float) -> tuple[np.ndarray, dict]:
        count[0] = 0
        t0 = time.process_time()
        lam = arnoldi_extremes(mv, P, ARNOLDI_K, which, tol, v0)
        cpu = round(time.process_time() - t0, 1)
        return lam, {"converged": lam.size == ARNOLDI_K, "products": count[0], "cpu_s": cpu,
                     "found": int(lam.size)}  # fmt: skip

    largest, lm = timed(matvec, "LM", 0.0)
    rho = float(np.max(np.abs(largest)))
    direct, lr = timed(matvec, "LR", 0.0)
    shifted, sh = timed(lambda v: matvec(v) + rho * np.asarray(v).reshape(-1), "LR", RIGHTMOST_TOL)
    if direct.size:
        lr["relative_abscissa"] = float(np.max(direct.real) / rho)
    sh["relative_abscissa"] = float(np.max(shifted.real - rho) / rho)
    report = {"weights": P, "samples": int(field.x.shape[0]), "episode": ep,
              "spectral_radius": rho, "largest_magnitude": lm,
              "rightmost_of_A_tol_relative_to_lambda": lr,
              "rightmost_of_A_plus_rho_I_tol_1e-3_rho": sh}  # fmt: skip
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
