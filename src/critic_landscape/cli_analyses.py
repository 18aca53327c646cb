"""The ``critic-landscape`` subcommands beyond the paper's method: the probe batch of a system
(``probe``, ``probe-coverage``; docs/landscape.md section 7) and the stability spectrum of a
run's critic update (``td-spectrum``; docs/td_spectrum.md).

Kept apart from :mod:`critic_landscape.cli` so that each file reads in one sitting;
:func:`add_analysis_commands` adds these to its parser.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from critic_landscape import CriticLandscapeError


def load_config(path: str | None) -> dict | None:
    """The YAML config at ``path``, or None."""
    from critic_landscape.config import load_yaml

    return load_yaml(path) if path else None


def cmd_probe(args: argparse.Namespace) -> int:
    from critic_landscape.config import parse_set, resolve_settings
    from critic_landscape.envs.probe import probe_data, probe_overrides, probe_settings, write_probe

    config = load_config(args.config)
    settings = resolve_settings(args.system, config, parse_set(args.set or []))
    overrides = probe_overrides(config, settings["model"])
    for key in ("rollouts", "steps", "seed", "spread", "noise", "bias", "stride"):
        if getattr(args, f"probe_{key}") is not None:
            overrides[key] = getattr(args, f"probe_{key}")
    probe = probe_settings(settings["model"], overrides)  # refused by name before any work
    ds = probe_data(settings, probe, args.system)
    write_probe(ds, args.out)
    print(json.dumps({"system": args.system, "n_samples": ds.attrs["n_samples"],
                      "n_failures": ds.attrs["n_failures"], "out": str(args.out)}))  # fmt: skip
    return 0


def cmd_probe_coverage(args: argparse.Namespace) -> int:
    from critic_landscape.figures.probe import probe_coverage_figure

    probe_coverage_figure(args.probe, args.runs, [args.out], dpi=args.dpi)
    return 0


def cmd_td_spectrum(args: argparse.Namespace) -> int:
    from critic_landscape.landscape.td_spectrum import (
        td_spectrum_data_from_run_file,
        write_td_spectrum,
    )

    ds = td_spectrum_data_from_run_file(
        args.run, episode=args.episode, probe=args.probe, form=args.form, records=args.records
    )
    write_td_spectrum(ds, args.out)
    abscissa = ds["spectral_abscissa"]
    print(
        json.dumps(
            {
                "out": str(args.out),
                "form": ds.attrs["form"],
                "batch": ds.attrs["batch"],
                "episodes": int(abscissa.size),
                "final_spectral_abscissa": float(abscissa[-1]),
                "final_step_spectral_radius": float(ds["step_spectral_radius"][-1]),
            }
        )
    )
    return 0


def comparable_landscape_command(args: argparse.Namespace) -> int:
    """``landscape`` with --probe, --matched-steps or --scale shared: a comparable landscape."""
    from critic_landscape.landscape.comparable import (
        check_matched_steps,
        comparable_landscape_data,
        write_comparable,
    )

    if args.probe is not None and args.matched_steps is not None:
        raise CriticLandscapeError("give --probe or --matched-steps, not both")
    if args.matched_steps is not None:
        check_matched_steps(args.matched_steps)
    if args.head is not None:
        raise CriticLandscapeError(
            "--head is for off-policy runs; comparable landscapes are ADHDP's"
        )
    batch = "probe" if args.probe is not None else "matched" if args.matched_steps else None
    if batch is None:
        raise CriticLandscapeError(
            "--scale shared needs a comparable batch: --probe PROBE or --matched-steps K"
        )
    ds = comparable_landscape_data(
        args.run,
        projection=args.projection,
        episode=args.episode,
        batch=batch,
        probe=args.probe,
        matched_steps=args.matched_steps,
        scale=args.scale,
        shared_extent=args.shared_extent,
        resolution=args.resolution,
        seed=args.seed,
        td_form=args.td_form,
        margin=args.margin,
        engine=args.engine,
        records=tuple(args.records),
    )
    write_comparable(ds, args.out)
    if "undefined_reason" in ds.attrs:
        print(json.dumps({"undefined_reason": ds.attrs["undefined_reason"], "out": str(args.out)}))
    return 0


def add_analysis_commands(sub: argparse._SubParsersAction) -> None:
    """Add ``probe``, ``probe-coverage`` and ``td-spectrum`` to the subcommands ``sub``."""
    pro = sub.add_parser(
        "probe",
        help="the probe batch of a system: seeded rollouts of a fixed behaviour (docs/landscape.md)",
    )
    pro.add_argument("--system", required=True, help="system name (config's systems, or a model)")
    pro.add_argument("--out", required=True, type=Path, help="probe file to write (.nc)")
    pro.add_argument("--config", help="config.yaml: its systems and its probe section")
    pro.add_argument(
        "--set", action="append", metavar="KEY=VALUE", help="override a system setting"
    )
    pro.add_argument(
        "--rollouts",
        dest="probe_rollouts",
        type=int,
        default=None,
        help="rollouts of the behaviour",
    )
    pro.add_argument(
        "--steps", dest="probe_steps", type=int, default=None, help="most steps per rollout"
    )
    pro.add_argument(
        "--seed", dest="probe_seed", type=int, default=None, help="seed of the states and actions"
    )
    pro.add_argument("--spread", dest="probe_spread", type=float, default=None,
                     help="initial states within +- spread x the state range")  # fmt: skip
    pro.add_argument(
        "--noise", dest="probe_noise", type=float, default=None, help="spacecraft torque noise"
    )
    pro.add_argument(
        "--bias", dest="probe_bias", type=float, default=None, help="spacecraft torque offsets"
    )
    pro.add_argument(
        "--stride", dest="probe_stride", type=int, default=None, help="keep every k-th step"
    )
    pro.set_defaults(func=cmd_probe)

    cov = sub.add_parser(
        "probe-coverage", help="figure of a probe's states over the states trained runs visit"
    )
    cov.add_argument("--probe", required=True, type=Path, help="probe file (.nc)")
    cov.add_argument("--runs", nargs="+", type=Path, default=[], help="run files of the system")
    cov.add_argument("--out", required=True, type=Path, help="figure to write (.png or .pdf)")
    cov.add_argument("--dpi", type=int, default=150, help="figure resolution [dots per inch]")
    cov.set_defaults(func=cmd_probe_coverage)

    ts = sub.add_parser(
        "td-spectrum",
        help="eigenvalues of the Jacobian of the critic's own expected update at episode ends",
    )
    ts.add_argument("--run", required=True, type=Path, help="ADHDP or off-policy run file")
    ts.add_argument("--out", required=True, type=Path, help="TD spectrum file to write (.nc)")
    ts.add_argument(
        "--episode",
        default="final",
        help="final, mid, a number, all (every episode end) or recorded (each on its own steps)",
    )
    ts.add_argument(
        "--probe", type=Path, default=None, help="probe file: its batch at every episode end"
    )
    ts.add_argument(
        "--form",
        default=None,
        help="the run's critic update (default: the run's own)",
    )
    ts.add_argument(
        "--records", nargs="*", type=Path, default=[], help="record files adding episodes"
    )
    ts.set_defaults(func=cmd_td_spectrum)
