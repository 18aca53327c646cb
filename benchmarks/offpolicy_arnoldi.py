"""How Arnoldi finds the rightmost eigenvalues of an SB3 critic's TD Jacobian: asked directly
(ARPACK's tolerance relative to |lambda|) against the rightmost of A + rho I to a tolerance
relative to rho (what td_spectrum.offpolicy does), on one episode of an off-policy run file.
Prints, per way, whether it converged, the Jacobian-vector products, the CPU seconds and the
relative abscissa found.

    python benchmarks/offpolicy_arnoldi.py RUN.nc --episode 500 [--maxiter 300]

RUN.nc: an off-policy run file with a replay batch at the episode (for example a
`config/offpolicy.yaml` spacecraft_sac run of benchmarks/td_spectrum_validation.py).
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
    ap.add_argument("--maxiter", type=int, default=300, help="ARPACK restarts at most per call")
    args = ap.parse_args()

    import torch
    from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigs

    from critic_landscape.td_spectrum import offpolicy

    torch.set_num_threads(1)
    # the module's own field and weights for the episode, caught where it would take the spectrum
    caught: dict = {}

    def catch(field, w, k=offpolicy.ARNOLDI_K, seed=0):
        caught.update(field=field, w=w, k=k)
        raise StopIteration

    real = offpolicy.arnoldi_eigenvalues
    offpolicy.arnoldi_eigenvalues = catch
    try:
        offpolicy.offpolicy_td_spectrum_data(args.run, args.episode, None)
    except StopIteration:
        pass
    finally:
        offpolicy.arnoldi_eigenvalues = real
    field, k = caught["field"], caught["k"]
    wt = torch.as_tensor(np.asarray(caught["w"], np.float64))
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
        try:
            op = LinearOperator((P, P), matvec=mv, dtype=np.float64)
            lam = eigs(op, k, which=which, v0=v0, tol=tol, maxiter=args.maxiter,
                       return_eigenvectors=False)  # fmt: skip
            ok = True
        except ArpackNoConvergence as exc:
            lam, ok = np.asarray(exc.eigenvalues), False
        cpu = round(time.process_time() - t0, 1)
        return lam, {"converged": ok, "products": count[0], "cpu_s": cpu, "found": int(lam.size)}

    largest, lm = timed(matvec, "LM", 0.0)
    rho = float(np.max(np.abs(largest)))
    direct, lr = timed(matvec, "LR", 0.0)
    shifted, sh = timed(lambda v: matvec(v) + rho * np.asarray(v).reshape(-1), "LR", 1e-3)
    if direct.size:
        lr["relative_abscissa"] = float(np.max(direct.real) / rho)
    sh["relative_abscissa"] = float(np.max(shifted.real - rho) / rho)
    report = {"weights": P, "samples": int(field.x.shape[0]), "episode": args.episode,
              "spectral_radius": rho, "largest_magnitude": lm,
              "rightmost_of_A_tol_relative_to_lambda": lr,
              "rightmost_of_A_plus_rho_I_tol_1e-3_rho": sh}  # fmt: skip
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
