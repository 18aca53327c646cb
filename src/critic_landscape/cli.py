"""The ``critic-landscape`` command: the pipeline's functions for people without Snakemake.

Each subcommand validates its arguments before any work and writes its output atomically, so a
refused or failed command leaves no output file behind.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from critic_landscape import CriticLandscapeError, __version__


def _load_config(path: str | None) -> dict | None:
    from critic_landscape.config import load_yaml

    return load_yaml(path) if path else None


def cmd_train(args: argparse.Namespace) -> int:
    from critic_landscape.agents.training import train, write_run
    from critic_landscape.config import is_offpolicy, parse_set, resolve_settings

    if args.seed < 0:
        raise CriticLandscapeError(f"--seed must be a non-negative integer, got {args.seed}")
    settings = resolve_settings(args.system, _load_config(args.config), parse_set(args.set or []))
    if is_offpolicy(settings):
        from critic_landscape.sb3.recorder import write_offpolicy_run
        from critic_landscape.sb3.training import train_offpolicy

        ds = train_offpolicy(settings, seed=args.seed, system=args.system)
        write_offpolicy_run(ds, args.out)
        print(json.dumps(offpolicy_summary(ds, args.system, args.seed, args.out)))
        return 0
    ds = train(settings, seed=args.seed, system=args.system, progress=not args.quiet)
    write_run(ds, args.out)
    summary = {
        "system": args.system,
        "seed": args.seed,
        "episodes_run": int(ds.attrs["episodes_run"]),
        "diverged": bool(ds.attrs["diverged"]),
        "final_episode_length": int(ds["episode_length"].values[-1]),
        "out": str(args.out),
    }
    print(json.dumps(summary))
    return 0


def offpolicy_summary(ds, system: str, seed: int, out: Path) -> dict:
    """The one-line JSON summary of an off-policy training run."""
    return {
        "system": system,
        "seed": seed,
        "algorithm": ds.attrs["algorithm"],
        "episodes_run": int(ds.attrs["episodes_run"]),
        "timesteps": int(ds.attrs["total_timesteps"]),
        "eval_failed": bool(ds.attrs["eval_failed"]),
        "eval_converged": bool(ds.attrs["eval_converged"]),
        "eval_normalized_cost": float(ds.attrs["eval_normalized_cost"]),
        "out": str(out),
    }


def cmd_pd(args: argparse.Namespace) -> int:
    from critic_landscape.config import parse_set, resolve_settings
    from critic_landscape.envs.baseline import pd_run, write_pd

    settings = resolve_settings(args.system, _load_config(args.config), parse_set(args.set or []))
    ds = pd_run(settings, duration=args.duration)
    write_pd(ds, args.out)
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from critic_landscape.ncfile import file_kind

    if file_kind(args.run, "run file") == "offpolicy_run":
        from critic_landscape.sb3.training import evaluate_offpolicy_run_file

        print(json.dumps(evaluate_offpolicy_run_file(args.run, horizon=args.horizon)))
        return 0
    from critic_landscape.agents.evaluation import evaluate_run_file

    print(json.dumps(evaluate_run_file(args.run, horizon=args.horizon)))
    return 0


def cmd_probe(args: argparse.Namespace) -> int:
    from critic_landscape.config import parse_set, resolve_settings
    from critic_landscape.envs.probe import probe_data, probe_overrides, probe_settings, write_probe

    config = _load_config(args.config)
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


def cmd_landscape(args: argparse.Namespace) -> int:
    from critic_landscape.landscape.dataset import write_landscape
    from critic_landscape.landscape.runs import landscape_data_from_run_file

    if args.probe is not None or args.matched_steps is not None or args.scale != "path":
        return comparable_landscape_command(args)
    ds = landscape_data_from_run_file(
        args.run,
        projection=args.projection,
        episode=args.episode,
        resolution=args.resolution,
        seed=args.seed,
        td_form=args.td_form,
        margin=args.margin,
        engine=args.engine,
        head=args.head,
        records=args.records,
    )
    write_landscape(ds, args.out)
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


def cmd_actor_landscape(args: argparse.Namespace) -> int:
    from critic_landscape.landscape.actor import (
        actor_landscape_data_from_run_file,
        write_actor_landscape,
    )

    ds = actor_landscape_data_from_run_file(
        args.run,
        projection=args.projection,
        episode=args.episode,
        resolution=args.resolution,
        seed=args.seed,
        margin=args.margin,
        engine=args.engine,
        records=args.records,
        u_c=args.u_c,
        probe=args.probe,
    )
    write_actor_landscape(ds, args.out)
    return 0


def cmd_indices(args: argparse.Namespace) -> int:
    from critic_landscape.landscape.indices import indices_from_file

    result = indices_from_file(
        args.landscape,
        epsilon=args.epsilon,
        rho=args.rho,
        fit_radius=args.fit_radius,
        epsilon_rel=args.epsilon_rel,
        fit_radius_rel=args.fit_radius_rel,
    )
    if args.out:
        from critic_landscape.io import write_json

        write_json(result, args.out)
    # indices_from_file maps NaN/inf to None: the output is strict JSON.
    print(json.dumps(result, indent=2, allow_nan=False))
    return 0


def evolution_files(
    run_path: str | Path,
    out: str | Path,
    gif: str | Path | None = None,
    **kwargs: Any,
) -> dict[str, Any]:
    """Build an evolution, write it to ``out`` (NetCDF) and optionally animate it to ``gif``.

    kwargs go to :func:`critic_landscape.landscape.evolution.evolution_from_run_file`; the GIF
    is :func:`critic_landscape.figures.evolution.animate`'s. Everything is validated (including
    the GIF suffix) before any output is written; a refusal leaves no file. Returns a JSON-ready
    summary.
    """
    from critic_landscape.figures.evolution import animate, check_gif_path
    from critic_landscape.landscape.evolution import evolution_from_run_file, write_evolution

    if gif is not None:
        check_gif_path(gif)
    evo = evolution_from_run_file(run_path, **kwargs)
    write_evolution(evo, out)
    if gif is not None:
        animate(evo, gif)
    return {
        "out": str(out),
        "gif": None if gif is None else str(gif),
        "snapshots": [int(e) for e in evo["snapshot_episode"].values],
        "projection": evo.attrs["projection"],
        "half_extent_alpha": float(evo.attrs["half_extent_alpha"]),
        "half_extent_beta": float(evo.attrs["half_extent_beta"]),
    }


def cmd_evolution(args: argparse.Namespace) -> int:
    summary = evolution_files(
        args.run,
        args.out,
        args.gif,
        projection=args.projection,
        every=args.every,
        resolution=args.resolution,
        seed=args.seed,
        td_form=args.td_form,
        margin=args.margin,
        engine=args.engine,
    )
    print(json.dumps(summary))
    return 0


def cmd_curvature(args: argparse.Namespace) -> int:
    from critic_landscape.landscape.curvature import curvature_report, write_curvature

    if args.out.suffix.lower() not in (".json", ".nc"):
        raise CriticLandscapeError(f"--out must end in .json or .nc, got {args.out}")
    projections = [p.strip() for p in args.projections.split(",") if p.strip()]
    report = curvature_report(
        args.run,
        projections=projections,
        episode=args.episode,
        seed=args.seed,
        td_form=args.td_form,
    )
    write_curvature(report, args.out)
    keys = ("captured_fraction", "subspace_overlap")
    print(
        json.dumps({name: {k: plane[k] for k in keys} for name, plane in report["planes"].items()})
    )
    return 0


def cmd_trajectory(args: argparse.Namespace) -> int:
    from critic_landscape.landscape.trajectory import (
        trajectory_data_from_run_file,
        write_trajectory,
    )

    ds = trajectory_data_from_run_file(
        args.run,
        episode=args.episode,
        projection=args.projection,
        seed=args.seed,
        records=args.records,
    )
    write_trajectory(ds, args.out)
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
    from critic_landscape.landscape.state_td import state_td_data_from_run_file, write_state_td

    ds = state_td_data_from_run_file(
        args.run,
        episode=args.episode,
        td_form=args.td_form,
        bins=args.bins,
        records=args.records,
    )
    write_state_td(ds, args.out)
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


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="critic-landscape", description=__doc__)
    p.add_argument("--version", action="version", version=f"critic-landscape {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    t = sub.add_parser(
        "train",
        help="train ADHDP online (or an off-policy system with stable-baselines3) and record the run to NetCDF",
    )
    t.add_argument(
        "--system", required=True, help="system name (cartpole, spacecraft, or one in --config)"
    )
    t.add_argument("--seed", type=int, required=True, help="random seed (non-negative integer)")
    t.add_argument("--out", required=True, type=Path, help="run file to write (.nc)")
    t.add_argument("--config", help="config.yaml whose 'systems' entries define the systems")
    t.add_argument(
        "--set", action="append", metavar="KEY=VALUE", help="override one setting (repeatable)"
    )
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.set_defaults(func=cmd_train)

    d = sub.add_parser("pd", help="run the spacecraft PD baseline and write its trajectory")
    d.add_argument("--out", required=True, type=Path)
    d.add_argument(
        "--system", default="spacecraft", help="a spacecraft-model system (default: spacecraft)"
    )
    d.add_argument("--duration", type=float, default=100.0, help="simulated time [s]")
    d.add_argument("--config")
    d.add_argument("--set", action="append", metavar="KEY=VALUE")
    d.set_defaults(func=cmd_pd)

    e = sub.add_parser(
        "evaluate", help="roll out a run's final policy; print normalized cost as JSON"
    )
    e.add_argument("--run", required=True, type=Path)
    e.add_argument(
        "--horizon",
        type=int,
        default=None,
        help="rollout steps H (default: the run's eval_horizon)",
    )
    e.set_defaults(func=cmd_evaluate)

    lnd = sub.add_parser("landscape", help="critic match loss over a plane in critic weight space")
    lnd.add_argument("--run", required=True, type=Path)
    lnd.add_argument("--projection", required=True, help="pca, random, filter or hessian")
    lnd.add_argument("--episode", default="final", help="final, mid or a recorded episode number")
    lnd.add_argument("--out", required=True, type=Path)
    lnd.add_argument("--resolution", type=int, default=51, help="grid nodes per axis (odd, >= 3)")
    lnd.add_argument("--seed", type=int, default=0, help="seed of random/filter directions")
    lnd.add_argument(
        "--td-form",
        default="auto",
        help="auto (default: the frozen-target form of the run's critic_update), si2001, "
        "semi_gradient or residual (the live Bellman residual); off-policy runs: replay",
    )
    lnd.add_argument(
        "--margin", type=float, default=0.25, help="grid margin beyond the path, as a fraction"
    )
    lnd.add_argument(
        "--engine",
        default="auto",
        help="auto (numpy, or the numba kernel for large grids), numpy, mlp (numba) or torch",
    )
    lnd.add_argument(
        "--head",
        default=None,
        help="off-policy runs: q1, q2, .. (one Q head, on its own trajectory's plane) or mean "
        "(default: the mean of the heads' losses on the joint plane)",
    )
    lnd.add_argument(
        "--probe",
        type=Path,
        default=None,
        help="probe file of the run's system (critic-landscape probe): the loss on its "
        "transitions, targets from the run's centre critic in its TD form",
    )
    lnd.add_argument(
        "--matched-steps",
        type=int,
        default=None,
        metavar="K",
        help="matched batch: the reference episode's last K steps (K >= 2; a shorter episode "
        "gives an undefined landscape file)",
    )
    lnd.add_argument(
        "--scale",
        default="path",
        choices=["path", "shared"],
        help="grid extent: path (covers the optimization path) or shared (half-extent = "
        "--shared-extent x |w_centre| on both axes; needs --probe or --matched-steps)",
    )
    lnd.add_argument(
        "--shared-extent",
        type=float,
        default=0.25,
        help="half-extent of the shared scale in units of the centre's norm (0.25)",
    )
    lnd.add_argument(
        "--records", nargs="*", type=Path, default=[], help="record files with more episodes"
    )
    lnd.set_defaults(func=cmd_landscape)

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
    pro.add_argument("--rollouts", dest="probe_rollouts", type=int, default=None)
    pro.add_argument(
        "--steps", dest="probe_steps", type=int, default=None, help="most steps per rollout"
    )
    pro.add_argument("--seed", dest="probe_seed", type=int, default=None)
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
    cov.add_argument("--probe", required=True, type=Path)
    cov.add_argument("--runs", nargs="+", type=Path, default=[], help="run files of the system")
    cov.add_argument("--out", required=True, type=Path, help="figure to write (.png or .pdf)")
    cov.add_argument("--dpi", type=int, default=150)
    cov.set_defaults(func=cmd_probe_coverage)

    act = sub.add_parser(
        "actor-landscape",
        help="actor loss under the frozen critic over a plane in actor weight space",
    )
    act.add_argument("--run", required=True, type=Path)
    act.add_argument("--projection", required=True, help="pca, random or filter")
    act.add_argument(
        "--episode",
        default="final",
        help="final, mid or a recorded episode number: the frozen critic, the actor inputs "
        "and the plane's centre",
    )
    act.add_argument("--out", required=True, type=Path)
    act.add_argument(
        "--records", nargs="*", type=Path, default=[], help="record files with more episodes"
    )
    act.add_argument("--resolution", type=int, default=51, help="grid nodes per axis (odd, >= 3)")
    act.add_argument("--seed", type=int, default=0, help="seed of random/filter directions")
    act.add_argument(
        "--margin", type=float, default=0.25, help="grid margin beyond the path, as a fraction"
    )
    act.add_argument(
        "--engine", default="auto", help="auto (numpy for MLPSpec networks), numpy or torch"
    )
    act.add_argument(
        "--u-c", type=float, default=0.0, help="desired objective U_c of the actor loss (0)"
    )
    act.add_argument(
        "--probe",
        type=Path,
        default=None,
        help="probe file of the run's system: its states replace the episode's",
    )
    act.set_defaults(func=cmd_actor_landscape)

    ind = sub.add_parser(
        "indices", help="sharpness, basin area, anisotropy of a loss(alpha, beta) surface"
    )
    ind.add_argument("landscape", type=Path)
    ind.add_argument(
        "--epsilon", type=float, default=None, help="sharpness radius (default: relative)"
    )
    ind.add_argument(
        "--rho", type=float, default=None, help="basin threshold on the IQR-normalized loss"
    )
    ind.add_argument(
        "--fit-radius", type=float, default=None, help="quadratic fit radius (default: relative)"
    )
    ind.add_argument(
        "--epsilon-rel",
        type=float,
        default=0.1,
        help="default epsilon as a fraction of the smaller grid half-extent (0.1)",
    )
    ind.add_argument(
        "--fit-radius-rel",
        type=float,
        default=0.2,
        help="default fit radius as a fraction of the smaller grid half-extent (0.2)",
    )
    ind.add_argument("--out", type=Path, default=None, help="also write the JSON to this file")
    ind.set_defaults(func=cmd_indices)
    ev = sub.add_parser(
        "evolution",
        help="landscape snapshots of recorded episodes on one fixed plane; optional GIF",
    )
    ev.add_argument("--run", required=True, type=Path)
    ev.add_argument("--out", required=True, type=Path, help="evolution file to write (.nc)")
    ev.add_argument("--gif", type=Path, default=None, help="also write an animated GIF")
    ev.add_argument("--projection", default="pca", help="pca or random")
    ev.add_argument("--every", type=int, default=1, help="stride over the recorded episodes")
    ev.add_argument("--resolution", type=int, default=51)
    ev.add_argument("--seed", type=int, default=0)
    ev.add_argument("--td-form", default="auto", help="as for landscape")
    ev.add_argument("--margin", type=float, default=0.25)
    ev.add_argument("--engine", default="auto")
    ev.set_defaults(func=cmd_evolution)

    cu = sub.add_parser(
        "curvature", help="full-space Hessian of the critic match loss and each plane's share"
    )
    cu.add_argument("--run", required=True, type=Path, help="run or landscape file")
    cu.add_argument("--out", required=True, type=Path, help=".json or .nc")
    cu.add_argument("--projections", default="pca,random,hessian")
    cu.add_argument("--episode", default=None, help="final (default for runs), mid or a number")
    cu.add_argument("--seed", type=int, default=0)
    cu.add_argument(
        "--td-form",
        default="auto",
        help="as for landscape; for a landscape file, auto means the file's own form",
    )
    cu.set_defaults(func=cmd_curvature)

    tr = sub.add_parser(
        "trajectory",
        help="TD error, critic updates and actor weights (on the actor plane) over training time",
    )
    tr.add_argument("--run", required=True, type=Path)
    tr.add_argument("--out", required=True, type=Path, help="trajectory file to write (.nc)")
    tr.add_argument("--episode", default="final", help="final, mid or a recorded episode number")
    tr.add_argument("--projection", default="pca", help="actor plane: pca, random or filter")
    tr.add_argument(
        "--records", nargs="*", type=Path, default=[], help="record files adding episodes"
    )
    tr.add_argument("--seed", type=int, default=0, help="seed of random/filter directions")
    tr.set_defaults(func=cmd_trajectory)

    st = sub.add_parser(
        "state-td", help="TD error and critic-update shares binned over pairs of state components"
    )
    st.add_argument("--run", required=True, type=Path)
    st.add_argument("--out", required=True, type=Path, help="state-TD file to write (.nc)")
    st.add_argument(
        "--episode", default="final", help="the frozen critic's episode: final, mid or a number"
    )
    st.add_argument(
        "--records", nargs="*", type=Path, default=[], help="record files adding episodes"
    )
    st.add_argument("--bins", type=int, default=25, help="bins per state axis (>= 2)")
    st.add_argument("--td-form", default="auto", help="as for landscape")
    st.set_defaults(func=cmd_state_td)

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
    ts.add_argument("--form", default=None, help="the run's critic update (default: the run's own)")
    ts.add_argument(
        "--records", nargs="*", type=Path, default=[], help="record files adding episodes"
    )
    ts.set_defaults(func=cmd_td_spectrum)
    return p


def main(argv: list[str] | None = None) -> int:
    # Each command is single-threaded by design (two pipeline jobs share two cores);
    # torch's own thread pool would only oversubscribe them.
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except CriticLandscapeError as exc:
        print(f"critic-landscape {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
