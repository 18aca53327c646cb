"""The ``critic-landscape`` subcommands beyond the paper's method: the probe batch of a system
(``probe``, ``probe-coverage``; docs/landscape.md section 7), the stability spectrum of a
run's critic update (``td-spectrum``; docs/td_spectrum.md), whether a run's frozen actors hold
their plant (``closed-loop``; docs/closed_loop.md) and the framework's time-Bellman-weights
trajectory and state-TD map (``trajectory``, ``state-td``; docs/framework.md).

Kept apart from :mod:`critic_landscape.cli.main` so that each file reads in one sitting;
:func:`add_analysis_commands` and :func:`add_framework_commands` add these to its parser.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from critic_landscape import CriticLandscapeError
from critic_landscape.cli.options import (
    ACTOR_PROJECTION_CHOICES,
    TD_FORM_CHOICES,
    Named,
    add_records_option,
    add_settings_options,
    load_config,
)
from critic_landscape.cli.users import refuse_offpolicy


def cmd_probe(args: argparse.Namespace) -> int:
    from critic_landscape.comparable.probe import probe_data
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.settings.adhdp import parse_set, resolve_settings
    from critic_landscape.settings.probe import probe_overrides, probe_settings

    config = load_config(args.config)
    settings = resolve_settings(args.system, config, parse_set(args.set or []))
    overrides = probe_overrides(config, settings["model"])
    for key in ("rollouts", "steps", "seed", "spread", "noise", "bias", "stride"):
        if getattr(args, f"probe_{key}") is not None:
            overrides[key] = getattr(args, f"probe_{key}")
    probe = probe_settings(settings["model"], overrides)  # refused by name before any work
    ds = probe_data(settings, probe, args.system)
    write_file(ds, args.out, "probe")
    print(json.dumps({"system": args.system, "n_samples": ds.attrs["n_samples"],
                      "n_failures": ds.attrs["n_failures"], "out": str(args.out)}))  # fmt: skip
    return 0


def cmd_probe_coverage(args: argparse.Namespace) -> int:
    from critic_landscape.comparable.figures import probe_coverage_figure

    probe_coverage_figure(args.probe, args.runs, [args.out], dpi=args.dpi)
    return 0


def cmd_td_spectrum(args: argparse.Namespace) -> int:
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.td_spectrum.spectrum import td_spectrum_data_from_run_file

    ds = td_spectrum_data_from_run_file(
        args.run, episode=args.episode, probe=args.probe, form=args.form, records=args.records
    )
    write_file(ds, args.out, "td_spectrum")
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


def cmd_closed_loop(args: argparse.Namespace) -> int:
    import numpy as np

    from critic_landscape.closed_loop.closed_loop_file import closed_loop_data_from_run_file
    from critic_landscape.files.ncfile import write_file

    # "1,4,mid,final": several episode ends in one file
    episode = args.episode.split(",") if "," in args.episode else args.episode
    ds = closed_loop_data_from_run_file(
        args.run, episode=episode, horizon=args.horizon, starts=args.starts,
        spread=args.spread, seed=args.seed,
    )  # fmt: skip
    write_file(ds, args.out, "closed_loop")
    names = ("roa_share", "roa_low", "roa_high", "spectral_radius")
    # NaN (no fixed point, a relay loop) is printed as null: the output stays JSON
    last = {n: float(v) if np.isfinite(v := ds[n].values[-1]) else None for n in names}
    print(json.dumps({"out": str(args.out), "episodes": int(ds.sizes["episode"]),
                      "starts": int(ds.attrs["starts"]), "last_episode": int(ds["episode"][-1]),
                      **last}))  # fmt: skip
    return 0


def cmd_truth(args: argparse.Namespace) -> int:
    from critic_landscape.files.ncfile import file_kind, write_file

    # "1,4,mid,final": several episode ends in one file
    episode = args.episode.split(",") if "," in args.episode else args.episode
    if file_kind(args.run, "run file") == "offpolicy_run":
        return _offpolicy_truth(args, episode)
    from critic_landscape.truth.truth_file import truth_data_from_run_file

    if args.samples is not None:
        raise CriticLandscapeError("--samples is for off-policy runs (their replay batch)")
    ds = truth_data_from_run_file(
        args.run,
        episode=episode,
        batch=args.batch,
        probe=args.probe,
        pool_runs=args.pool_runs,
        records=args.records,
        tol=args.tol,
        step_limit=args.step_limit,
        h=args.h,
        pool_size=args.pool_size,
        pool_seed=args.pool_seed,
        probe_size=args.probe_size,
    )
    write_file(ds, args.out, "truth")
    summary = {
        "out": str(args.out),
        "batch": ds.attrs["batch"],
        "horizon": int(ds.attrs["horizon"]),
        "episodes": [int(e) for e in ds["episode"]],
        "n_samples": [int(n) for n in ds["n_samples"]],
        "pearson": [round(float(v), 4) for v in ds["pearson"]],
        "signal_agreement": [[round(float(a), 4) for a in row] for row in ds["signal_agreement"]],
    }
    print(json.dumps(summary))
    return 0


def _offpolicy_truth(args: argparse.Namespace, episode) -> int:
    """``truth`` of an off-policy run: each Q head on its snapshot's replay batch."""
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.truth.defaults import DEFAULT_OFFPOLICY_SAMPLES
    from critic_landscape.truth.offpolicy import offpolicy_truth_data

    adhdp_only = {"--batch probe/onpolicy": args.batch != "own", "--probe": args.probe,
                  "--pool-runs": args.pool_runs, "--probe-size": args.probe_size,
                  "--records": args.records}  # fmt: skip
    given = [name for name, value in adhdp_only.items() if value]
    if given:
        raise CriticLandscapeError(
            f"{args.run} is an off-policy run file: its truth is on the snapshot's replay batch, "
            f"so {', '.join(given)} do not apply"
        )
    samples = DEFAULT_OFFPOLICY_SAMPLES if args.samples is None else args.samples
    ds = offpolicy_truth_data(
        args.run, episode=episode, tol=args.tol, step_limit=args.step_limit, h=args.h,
        samples=samples, seed=args.pool_seed,
    )  # fmt: skip
    write_file(ds, args.out, "offpolicy_truth")
    print(json.dumps({
        "out": str(args.out), "batch": "replay", "horizon": int(ds.attrs["horizon"]),
        "episodes": [int(e) for e in ds["episode"]], "heads": [str(h) for h in ds["head"]],
        "n_samples": [int(n) for n in ds["n_samples"]],
        "pearson": [[round(float(v), 4) for v in row] for row in ds["pearson"]],
        "bias": [[round(float(v), 4) for v in row] for row in ds["bias"]],
    }))  # fmt: skip
    return 0


def comparable_landscape_command(args: argparse.Namespace) -> int:
    """``landscape`` with --probe, --matched-steps or --scale shared: a comparable landscape."""
    from critic_landscape.comparable.landscapes import (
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
    """Add ``probe``, ``probe-coverage``, ``td-spectrum`` and ``closed-loop`` to the
    subcommands ``sub``."""
    pro = sub.add_parser(
        "probe",
        help="the probe batch of a system: seeded rollouts of a fixed behaviour (docs/landscape.md)",
    )
    pro.add_argument("--system", required=True, help="system name (config's systems, or a model)")
    pro.add_argument("--out", required=True, type=Path, help="probe file to write (.nc)")
    add_settings_options(
        pro, "config.yaml: its systems and its probe section", "override a system setting"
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
    add_records_option(ts)
    ts.set_defaults(func=cmd_td_spectrum)

    cl = sub.add_parser(
        "closed-loop",
        help="whether an episode's frozen actor holds the plant: region of attraction, "
        "linearised loop, limit cycle (docs/closed_loop.md)",
    )
    cl.add_argument("--run", required=True, type=Path, help="ADHDP run file (.nc)")
    cl.add_argument("--out", required=True, type=Path, help="closed-loop file to write (.nc)")
    cl.add_argument(
        "--episode", default="final", help="final, mid, a number, a comma-separated list or all"
    )
    cl.add_argument(
        "--horizon",
        type=int,
        default=None,
        help="steps per start (default: the run's eval_horizon)",
    )
    cl.add_argument(
        "--starts", type=int, default=None, help="starts, the nominal one included (100)"
    )
    cl.add_argument(
        "--spread",
        type=float,
        default=None,
        help="starts within +- spread x the state range (cart-pole 0.25, spacecraft 0.1)",
    )
    cl.add_argument("--seed", type=int, default=None, help="seed of the starts (0)")
    cl.set_defaults(func=cmd_closed_loop)
    add_truth_command(sub)


def add_truth_command(sub: argparse._SubParsersAction) -> None:
    """Add ``truth`` (docs/truth.md) to the subcommands ``sub``."""
    from critic_landscape.truth.defaults import (
        DEFAULT_H,
        DEFAULT_POOL_SEED,
        DEFAULT_POOL_SIZE,
        DEFAULT_STEP_LIMIT,
        DEFAULT_TOL,
    )

    tr = sub.add_parser(
        "truth",
        help="the critic against the frozen actor's true action values and signals (rollouts)",
    )
    tr.add_argument(
        "--run", required=True, type=Path,
        help="ADHDP run file, or off-policy run file of the project's own systems (.nc)",
    )  # fmt: skip
    tr.add_argument("--out", required=True, type=Path, help="truth file to write (.nc)")
    tr.add_argument(
        "--episode",
        default="final",
        help="final, mid, an episode number, a comma-separated list of these (own batch: "
        "recorded episodes only) or all (every recorded one)",
    )
    tr.add_argument(
        "--batch", default="own", choices=Named(("own", "probe", "onpolicy")),
        help="own (the episode's recorded states), probe (--probe) or onpolicy (--pool-runs)",
    )  # fmt: skip
    tr.add_argument("--probe", type=Path, default=None, help="probe file of the run's system")
    tr.add_argument(
        "--pool-runs", nargs="*", type=Path, default=[],
        help="run files of the system's other seeds: the on-policy pool (leave-one-seed-out)",
    )  # fmt: skip
    tr.add_argument("--pool-size", type=int, default=DEFAULT_POOL_SIZE, help="most pool states")
    tr.add_argument(
        "--probe-size", type=int, default=None,
        help="most probe states, drawn by --pool-seed (default: all of them)",
    )  # fmt: skip
    tr.add_argument(
        "--pool-seed", type=int, default=DEFAULT_POOL_SEED, help="seed of the pool draw"
    )
    tr.add_argument(
        "--tol", type=float, default=DEFAULT_TOL, help="roll out until gamma^T < tol (or failure)"
    )
    tr.add_argument(
        "--step-limit", type=int, default=DEFAULT_STEP_LIMIT, help="most steps per rollout"
    )
    tr.add_argument(
        "--h", type=float, default=DEFAULT_H, help="central-difference step in actor-output units"
    )
    tr.add_argument(
        "--samples", type=int, default=None,
        help="off-policy runs: most replay-batch states, drawn by --pool-seed (default 256)",
    )  # fmt: skip
    add_records_option(tr)
    tr.set_defaults(func=cmd_truth)


def cmd_trajectory(args: argparse.Namespace) -> int:
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.framework.tbw_trajectory import trajectory_data_from_run_file

    refuse_offpolicy(args.run, "trajectory")

    ds = trajectory_data_from_run_file(
        args.run,
        episode=args.episode,
        projection=args.projection,
        seed=args.seed,
        records=args.records,
    )
    write_file(ds, args.out, "trajectory")
    print(
        json.dumps(
            {
                "out": str(args.out),
                "steps": int(ds.attrs["n_steps"]),
                "episodes": int(ds.sizes["episode"]),
                "reference_episode": int(ds.attrs["reference_episode"]),
            }
        )
    )
    return 0


def cmd_state_td(args: argparse.Namespace) -> int:
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.framework.state_td import state_td_data_from_run_file

    refuse_offpolicy(args.run, "state-td")

    ds = state_td_data_from_run_file(
        args.run,
        episode=args.episode,
        td_form=args.td_form,
        bins=args.bins,
        records=args.records,
    )
    write_file(ds, args.out, "state_td")
    print(
        json.dumps(
            {
                "out": str(args.out),
                "steps": int(ds.attrs["n_steps"]),
                "pairs": [str(p) for p in ds["pair"]],
                "td_form": ds.attrs["td_form"],
            }
        )
    )
    return 0


def add_framework_commands(sub: argparse._SubParsersAction) -> None:
    """Add ``trajectory`` and ``state-td`` (docs/framework.md) to the subcommands ``sub``."""
    tr = sub.add_parser(
        "trajectory",
        help="TD error, critic updates and actor weights (on the actor plane) over training time",
    )
    tr.add_argument(
        "--run", required=True, type=Path,
        help="ADHDP run file, or off-policy run file of the project's own systems (.nc)",
    )  # fmt: skip
    tr.add_argument("--out", required=True, type=Path, help="trajectory file to write (.nc)")
    tr.add_argument("--episode", default="final", help="final, mid or a recorded episode number")
    tr.add_argument(
        "--projection",
        default="pca",
        choices=ACTOR_PROJECTION_CHOICES,
        help="actor plane: pca, random or filter",
    )
    add_records_option(tr)
    tr.add_argument("--seed", type=int, default=0, help="seed of random/filter directions")
    tr.set_defaults(func=cmd_trajectory)

    st = sub.add_parser(
        "state-td", help="TD error and critic-update shares binned over pairs of state components"
    )
    st.add_argument("--run", required=True, type=Path, help="ADHDP run file (.nc)")
    st.add_argument("--out", required=True, type=Path, help="state-TD file to write (.nc)")
    st.add_argument(
        "--episode", default="final", help="the frozen critic's episode: final, mid or a number"
    )
    add_records_option(st)
    st.add_argument("--bins", type=int, default=25, help="bins per state axis (>= 2)")
    st.add_argument("--td-form", default="auto", choices=TD_FORM_CHOICES, help="as for landscape")
    st.set_defaults(func=cmd_state_td)
