"""Where a run's positive TD-spectrum eigenvalues come from: A = A_feature + A_curvature per
episode (the ``td_spectrum`` file's split, docs/td_spectrum.md section 1), and the curvature
part's own two blocks (first layer, first layer x output) recomputed on the spectrum's batch.

    critic-landscape train --system cartpole --seed 0 --config config.yaml --out run.nc
    critic-landscape probe --system cartpole --config config.yaml --out probe.nc
    critic-landscape td-spectrum --run run.nc --episode all --probe probe.nc --out TD.nc
    python benchmarks/td_spectrum_split.py --run run.nc --spectrum TD.nc --probe probe.nc \\
        --episodes 1,25,50,75,100

Prints one markdown table row per episode: the abscissae (max Re lambda) of A, of its feature
and curvature parts and of the curvature part's blocks, each also over A's max |lambda|, and
the number of eigenvalues of A and of the curvature part whose real part is above FLAT times
A's max |lambda| (the positive ones that are not near-flat).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

# an eigenvalue whose real part is within this fraction of A's max |lambda| of 0 is near-flat
FLAT = 1e-3


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run", type=Path, required=True, help="the ADHDP run file")
    p.add_argument("--spectrum", type=Path, required=True, help="its td_spectrum file")
    p.add_argument("--probe", type=Path, default=None, help="the probe the spectrum used")
    p.add_argument("--episodes", default="1", help="comma-separated episode numbers")
    args = p.parse_args()

    from critic_landscape import CriticLandscapeError
    from critic_landscape.files.contracts import spec_from_attrs
    from critic_landscape.files.ncfile import read_nc, values_in
    from critic_landscape.files.runs import RUN_LANDSCAPE_VARIABLES, gamma_of, read_run
    from critic_landscape.td_spectrum.field import curvature_blocks, jacobian_terms
    from critic_landscape.td_spectrum.spectrum import probe_field_batch, recorded_field_batch

    td = read_nc(args.spectrum, kind="td_spectrum")
    ds = read_run(args.run, (), RUN_LANDSCAPE_VARIABLES)
    spec = spec_from_attrs(ds.attrs, "critic_spec", str(args.run))
    form = td.attrs["form"]
    if td.attrs["batch"].startswith("probe file"):
        if args.probe is None or args.probe.name not in td.attrs["batch"]:
            raise CriticLandscapeError(f"{args.spectrum} used {td.attrs['batch']}: give --probe")
        batch = probe_field_batch(args.probe, ds, spec, gamma_of(ds, str(args.run)))
    else:
        batch = recorded_field_batch(ds, int(td.attrs["batch_episode"]), spec)
    episodes = list(values_in(td, "episode"))
    run_eps = list(values_in(ds, "episode"))
    W = values_in(ds, "critic_weights", ("episode", ...)).astype(np.float64)

    print(f"{td.attrs['system']} seed {td.attrs['seed']}, form {form}, {td.attrs['batch']}")
    print(
        "| episode | abscissa A | feature | curvature | curv. first layer | curv. cross "
        f"| rel. A | rel. feature | rel. curvature | rel. cross | #Re>{FLAT:g}rho A "
        f"| #>{FLAT:g}rho curvature |"
    )
    print("|" + " --- |" * 12)
    for ep in (int(e) for e in args.episodes.split(",")):
        i = episodes.index(ep)
        radius = float(td["spectral_radius"][i])
        block, cross = curvature_blocks(
            spec, jacobian_terms(spec, W[run_eps.index(ep)], batch, form).curvature
        )
        top_block = float(np.linalg.eigvalsh(0.5 * (block + block.T)).max())
        top_cross = float(np.linalg.eigvalsh(0.5 * (cross + cross.T)).max())
        n_pos = int(np.sum(td["eigenvalue_real"][i] > FLAT * radius))
        n_pos_c = int(np.sum(td["curvature_eigenvalue"][i] > FLAT * radius))
        print(
            f"| {ep} | {td['spectral_abscissa'][i]:.3g} | {td['feature_spectral_abscissa'][i]:.3g} "
            f"| {td['curvature_spectral_abscissa'][i]:.3g} | {top_block:.3g} | {top_cross:.3g} "
            f"| {td['relative_abscissa'][i]:.3g} | {td['feature_relative_abscissa'][i]:.3g} "
            f"| {td['curvature_relative_abscissa'][i]:.3g} | {top_cross / radius:.3g} "
            f"| {n_pos} | {n_pos_c} |"
        )


if __name__ == "__main__":
    main()
