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
from critic_landscape.cli.analyses import (
    add_analysis_commands,
    add_framework_commands,
    comparable_landscape_command,
)
from critic_landscape.cli.explain import add_explain_command
from critic_landscape.cli.options import (
    ACTOR_PROJECTION_CHOICES,
    PROJECTION_CHOICES,
    TD_FORM_CHOICES,
    Named,
    add_grid_options,
    add_records_option,
    add_settings_options,
    load_config,
)
from critic_landscape.cli.users import SUPPORT_TABLE, add_user_commands, refuse_offpolicy
from critic_landscape.settings.grid_defaults import DEFAULT_SHARED_EXTENT


def cmd_train(args: argparse.Namespace) -> int:
    from critic_landscape.adhdp.training import train, write_run
    from critic_landscape.settings.adhdp import is_offpolicy, parse_set, resolve_settings
    from critic_landscape.settings.checks import whole_number

    whole_number(args.seed, "--seed")
    settings = resolve_settings(args.system, load_config(args.config), parse_set(args.set or []))
    if is_offpolicy(settings):
        from critic_landscape.sb3.recorder import write_offpolicy_run
        from critic_landscape.sb3.training import train_offpolicy

        ds = train_offpolicy(settings, seed=args.seed, system=args.system, progress=not args.quiet)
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
    from critic_landscape.envs.baseline import pd_run
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.settings.adhdp import parse_set, resolve_settings

    settings = resolve_settings(args.system, load_config(args.config), parse_set(args.set or []))
    ds = pd_run(settings, duration=args.duration)
    write_file(ds, args.out, "pd")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from critic_landscape.files.ncfile import file_kind, header_attrs

    kind = file_kind(args.run, "run file")
    if args.env_id is not None or (
        kind == "offpolicy_run" and "config" not in header_attrs(args.run)
    ):
        if kind != "offpolicy_run":
            raise CriticLandscapeError(
                f"--env-id rolls out an off-policy run's actor; {args.run} is a {kind} file"
            )
        from critic_landscape.sb3.rollout import evaluate_on_env

        record = evaluate_on_env(args.run, args.env_id, args.episodes, args.eval_seed)
        print(json.dumps(record))
        return 0
    if kind == "offpolicy_run":
        from critic_landscape.sb3.training import evaluate_offpolicy_run_file

        print(json.dumps(evaluate_offpolicy_run_file(args.run, horizon=args.horizon)))
        return 0
    from critic_landscape.adhdp.evaluation import evaluate_run_file

    print(json.dumps(evaluate_run_file(args.run, horizon=args.horizon)))
    return 0


def cmd_landscape(args: argparse.Namespace) -> int:
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.landscape.run_landscape import landscape_data_from_run_file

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
    write_file(ds, args.out, "landscape")
    return 0


def cmd_actor_landscape(args: argparse.Namespace) -> int:
    from critic_landscape.files.ncfile import file_kind, write_file
    from critic_landscape.framework.actor_landscape import actor_landscape_data_from_run_file

    if file_kind(args.run, "run file") == "offpolicy_run":
        from critic_landscape.framework.offpolicy_actor import offpolicy_actor_landscape_data
        from critic_landscape.landscape.grid import check_grid_memory

        if args.records or args.u_c != 0.0 or args.engine not in ("auto", "torch"):
            raise CriticLandscapeError(
                f"{args.run} is an off-policy run: its actor loss is the algorithm's own "
                "(torch engine), with no --records or --u-c"
            )
        check_grid_memory(args.resolution)
        ds = offpolicy_actor_landscape_data(
            args.run, args.projection, args.episode, args.resolution, args.seed, args.margin
        )
        write_file(ds, args.out, "actor_landscape")
        return 0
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
    write_file(ds, args.out, "actor_landscape")
    return 0


def cmd_indices(args: argparse.Namespace) -> int:
    from critic_landscape.indices.index_file import indices_from_file

    result = indices_from_file(
        args.landscape,
        epsilon=args.epsilon,
        rho=args.rho,
        fit_radius=args.fit_radius,
        epsilon_rel=args.epsilon_rel,
        fit_radius_rel=args.fit_radius_rel,
    )
    if args.out:
        from critic_landscape.files.io import write_json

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
    refuse_offpolicy(args.run, "evolution")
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
    from critic_landscape.curvature.curvature_file import write_curvature
    from critic_landscape.curvature.hessian import curvature_report

    if args.out.suffix.lower() not in (".json", ".nc"):
        raise CriticLandscapeError(f"--out must end in .json or .nc, got {args.out}")
    if args.method == "lanczos":
        from critic_landscape.curvature.hessian import lanczos_report
        from critic_landscape.files.io import write_json

        if args.out.suffix.lower() != ".json":
            raise CriticLandscapeError(f"--method lanczos writes JSON: --out must end in .json, got {args.out}")  # fmt: skip
        report = lanczos_report(args.run, args.top_k, args.seed, args.episode, args.head, not args.quiet and not os.environ.get("CRITIC_LANDSCAPE_QUIET"))  # fmt: skip
        write_json(report, args.out)
        print(json.dumps({k: report[k] for k in ("eigenvalues", "hvps")}))
        return 0
    from critic_landscape.files.ncfile import file_kind

    if file_kind(args.run, "run or landscape file") == "offpolicy_run":
        raise CriticLandscapeError(
            f"{args.run} is an off-policy run: its Q heads are too large for the dense Hessian; "
            "use --method lanczos --top-k K (or a landscape file of it)"
        )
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


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="critic-landscape",
        description=__doc__,
        epilog=SUPPORT_TABLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action="version", version=f"critic-landscape {__version__}")
    p.add_argument(
        "--quiet",
        dest="quiet_all",
        action="store_true",
        help="no progress bars (long grids, Lanczos, training); logs that are no terminal get none anyway",
    )
    p.add_argument(
        "--threads",
        type=int,
        default=None,
        help="threads for torch and numpy's BLAS (default 1, or OMP_NUM_THREADS if set: two "
        "pipeline jobs share two cores)",
    )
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
    add_settings_options(t)
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.set_defaults(func=cmd_train)

    d = sub.add_parser("pd", help="run the spacecraft PD baseline and write its trajectory")
    d.add_argument("--out", required=True, type=Path, help="PD trajectory file to write (.nc)")
    d.add_argument(
        "--system", default="spacecraft", help="a spacecraft-model system (default: spacecraft)"
    )
    d.add_argument("--duration", type=float, default=100.0, help="simulated time [s]")
    add_settings_options(d)
    d.set_defaults(func=cmd_pd)

    e = sub.add_parser(
        "evaluate", help="roll out a run's final policy; print normalized cost as JSON"
    )
    e.add_argument("--run", required=True, type=Path, help="ADHDP or off-policy run file (.nc)")
    e.add_argument(
        "--horizon",
        type=int,
        default=None,
        help="rollout steps H (default: the run's eval_horizon)",
    )
    e.add_argument(
        "--env-id",
        default=None,
        help="off-policy runs: roll the recorded final actor out on this gymnasium env "
        "(default for runs recorded outside the pipeline: the run's env_id)",
    )
    e.add_argument("--episodes", type=int, default=10, help="with --env-id: rollout episodes (10)")
    e.add_argument(
        "--eval-seed", type=int, default=0, help="with --env-id: reset seed of the first episode"
    )
    e.set_defaults(func=cmd_evaluate)

    lnd = sub.add_parser("landscape", help="critic match loss over a plane in critic weight space")
    lnd.add_argument("--run", required=True, type=Path, help="ADHDP or off-policy run file (.nc)")
    lnd.add_argument(
        "--projection",
        required=True,
        choices=PROJECTION_CHOICES,
        help="pca, random, filter or hessian",
    )
    lnd.add_argument("--episode", default="final", help="final, mid or a recorded episode number")
    lnd.add_argument("--out", required=True, type=Path, help="landscape file to write (.nc)")
    add_grid_options(
        lnd,
        td_form_help="auto (default: the frozen-target form of the run's critic_update), "
        "si2001, semi_gradient or residual (the live Bellman residual); off-policy runs: replay",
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
        default=DEFAULT_SHARED_EXTENT,
        help=f"half-extent of the shared scale in units of the centre's norm ({DEFAULT_SHARED_EXTENT})",
    )
    add_records_option(lnd, "record files with more episodes")
    lnd.set_defaults(func=cmd_landscape)

    act = sub.add_parser(
        "actor-landscape",
        help="actor loss under the frozen critic over a plane in actor weight space",
    )
    act.add_argument("--run", required=True, type=Path, help="ADHDP or off-policy run file (.nc)")
    act.add_argument(
        "--projection",
        required=True,
        choices=ACTOR_PROJECTION_CHOICES,
        help="pca, random or filter",
    )
    act.add_argument(
        "--episode",
        default="final",
        help="final, mid or a recorded episode number: the frozen critic, the actor inputs "
        "and the plane's centre",
    )
    act.add_argument("--out", required=True, type=Path, help="actor landscape file to write (.nc)")
    add_records_option(act, "record files with more episodes")
    add_grid_options(
        act,
        engine_choices=Named(("auto", "numpy", "torch")),
        engine_help="auto (numpy for MLPSpec networks), numpy or torch",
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
    ind.add_argument("landscape", type=Path, help="landscape or actor landscape file (.nc)")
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
    ev.add_argument("--run", required=True, type=Path, help="ADHDP run file (.nc)")
    ev.add_argument("--out", required=True, type=Path, help="evolution file to write (.nc)")
    ev.add_argument("--gif", type=Path, default=None, help="also write an animated GIF")
    ev.add_argument(
        "--projection", default="pca", choices=Named(("pca", "random")), help="pca or random"
    )
    ev.add_argument("--every", type=int, default=1, help="stride over the recorded episodes")
    add_grid_options(
        ev,
        seed_help="seed of random directions",
        td_form_help="as for landscape",
        engine_help="as for landscape",
    )
    ev.set_defaults(func=cmd_evolution)

    cu = sub.add_parser(
        "curvature", help="full-space Hessian of the critic match loss and each plane's share"
    )
    cu.add_argument("--run", required=True, type=Path, help="run, off-policy run or landscape file")
    cu.add_argument("--out", required=True, type=Path, help=".json or .nc")
    cu.add_argument(
        "--projections",
        default="pca,random,hessian",
        help="comma-separated planes to assess (pca, random, filter, hessian)",
    )
    cu.add_argument("--episode", default=None, help="final (default for runs), mid or a number")
    cu.add_argument("--seed", type=int, default=0, help="seed of random/filter directions")
    cu.add_argument(
        "--method",
        default="dense",
        choices=("dense", "lanczos"),
        help="dense: the full P x P Hessian (refused above P = 4096: 2 x 8 P^2 bytes); "
        "lanczos: the top-k eigenvalues from Hessian-vector products, any size",
    )
    cu.add_argument(
        "--top-k", type=int, default=4, help="lanczos: eigenvalues of largest |lambda| (4)"
    )
    cu.add_argument(
        "--head",
        default=None,
        help="lanczos on an off-policy run file: q1, q2, .. or mean (default)",
    )
    cu.add_argument("--quiet", action="store_true", help="no progress bar")
    cu.add_argument(
        "--td-form",
        default="auto",
        choices=TD_FORM_CHOICES,
        help="as for landscape; for a landscape file, auto means the file's own form",
    )
    cu.set_defaults(func=cmd_curvature)

    add_framework_commands(sub)
    add_analysis_commands(sub)
    add_user_commands(sub)
    add_explain_command(sub)
    return p


#: the BLAS and OpenMP pools numpy, scipy and torch read their size from when first imported
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def limit_threads(argv: list[str] | None) -> int | None:
    """Set the thread pools' size before anything imports numpy (building the parser does):
    ``--threads N``, else OMP_NUM_THREADS if set, else 1. Returns N, or None without the flag."""
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--threads", type=int, default=None)
    known, _ = pre.parse_known_args(sys.argv[1:] if argv is None else argv)
    if known.threads is not None and known.threads >= 1:
        for name in THREAD_VARIABLES:
            os.environ[name] = str(known.threads)
    else:
        threads = os.environ.get("OMP_NUM_THREADS", "1")
        for name in THREAD_VARIABLES:
            os.environ.setdefault(name, threads)
    return known.threads


def main(argv: list[str] | None = None) -> int:
    # One thread by default (two pipeline jobs share two cores; torch's own pool would only
    # oversubscribe them); --threads N asks for more. Set before numpy or torch is imported.
    limit_threads(argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.threads is not None:
        if args.threads < 1:
            print(f"critic-landscape: error: --threads must be >= 1, got {args.threads}", file=sys.stderr)  # fmt: skip
            return 2
        if "torch" in sys.modules:
            sys.modules["torch"].set_num_threads(args.threads)
    if args.quiet_all:
        os.environ["CRITIC_LANDSCAPE_QUIET"] = "1"
        args.quiet = True
    try:
        return args.func(args)
    except CriticLandscapeError as exc:
        print(f"critic-landscape {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as exc:
        missing = str(exc.name).split(".")[0]
        if missing not in ("stable_baselines3", "gymnasium"):
            raise
        print(
            f"critic-landscape {args.command}: error: this needs {missing}, which the core "
            "install leaves out: pip install 'critic-landscape[sb3]'",
            file=sys.stderr,
        )
        return 2


if __name__ == "__main__":
    sys.exit(main())
