"""The ``critic-landscape`` subcommands for a user's own agent (docs/own_agent.md): ``plot`` any
landscape file, ``from-sb3`` checkpoints, and which subcommand takes which run file.

Kept apart from :mod:`critic_landscape.cli.main` so that the pipeline's subcommands stay as they
are; :func:`add_user_commands` adds these to its parser.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from critic_landscape import CriticLandscapeError

# Which subcommand reads which file (docs/own_agent.md section 5; --help's epilog).
SUPPORT_TABLE = """\
which subcommand takes which file:
  subcommand        ADHDP run (train)   off-policy run (SB3, from-sb3, loop)   landscape file
  evaluate          yes                 yes (pipeline runs; --env-id ID: any)   -
  landscape         yes                 yes (--head q1/q2/mean)                 -
  actor-landscape   yes                 yes (the algorithm's actor loss)        -
  indices           -                   -                                       yes (critic, actor)
  plot              -                   -                                       yes (critic, actor)
  curvature         yes (dense)         yes (--method lanczos)                  yes (dense up to
                                                                                P = 4096, else lanczos)
  evolution         yes                 no: needs every episode's recorded steps
  trajectory        yes                 no: needs per-step TD errors, a replay run has none
  state-td          yes                 no: needs per-step states in time order
  td-spectrum       yes                 yes (Arnoldi over the twin heads)       -
  closed-loop       yes                 no: rolls out ADHDP's actor layout      -
  truth             yes                 yes, the project's own systems only (replay batch)
  probe             makes a system's probe batch (for landscape --probe, td-spectrum --probe)
  from-sb3          makes an off-policy run from SB3 checkpoint zips
  explain           yes                 yes (no probe, truth or closed loop)    -
"""

# The subcommands an off-policy run file cannot feed, and why (refused by name).
OFFPOLICY_REFUSED = {
    "evolution": "an evolution replays ADHDP's recorded steps of every episode; use landscape --episode N for each episode with a replay batch",
    "trajectory": "the time-Bellman-weights trajectory needs per-step TD errors and critic updates, which a replay-batch run does not record",
    "state-td": "the state-TD map needs every step's state in time order; an off-policy run holds replay batches only",
}


def refuse_offpolicy(path: str | Path, command: str) -> None:
    """Raise, naming the reason, if ``path`` is an off-policy run file and ``command`` cannot
    read one."""
    from critic_landscape.files.ncfile import file_kind

    if command in OFFPOLICY_REFUSED and file_kind(path, "run file") == "offpolicy_run":
        raise CriticLandscapeError(
            f"{path} is an off-policy run file: {command} takes ADHDP run files only ({OFFPOLICY_REFUSED[command]})"
        )


def cmd_plot(args: argparse.Namespace) -> int:
    from critic_landscape.figures.landscape_file import plot_landscape_file

    written = plot_landscape_file(
        args.landscape, args.out, interactive=args.interactive, scale=args.scale,
        formats=tuple(args.format), dpi=args.dpi,
    )  # fmt: skip
    print(json.dumps({"written": [str(p) for p in written]}))
    return 0


def cmd_from_sb3(args: argparse.Namespace) -> int:
    from critic_landscape.files.offpolicy_run import write_offpolicy_run
    from critic_landscape.sb3.checkpoints import run_from_checkpoints

    if args.out.suffix != ".nc":
        raise CriticLandscapeError(f"--out must end in .nc, got {args.out}")
    ds = run_from_checkpoints(
        args.checkpoints, args.replay_buffer, args.snapshot_episodes, args.replay_batch, args.seed
    )
    write_offpolicy_run(ds, args.out)
    print(json.dumps({"out": str(args.out), "checkpoints": int(ds.sizes["episode"]),
                      "algorithm": ds.attrs["algorithm"],
                      "batches": json.loads(ds.attrs["recorded_episodes"])}))  # fmt: skip
    return 0


def add_user_commands(sub: argparse._SubParsersAction) -> None:
    """Add ``plot`` and ``from-sb3`` to the ``critic-landscape`` subparsers."""
    from critic_landscape.figures.landscape_file import PLOT_FORMATS, PLOT_SCALES

    pl = sub.add_parser(
        "plot",
        help="contour with path and 3-D surface (optionally an offline interactive page) of any landscape file",
    )
    pl.add_argument("landscape", type=Path, help="a landscape or actor landscape file (.nc)")
    pl.add_argument("--out", required=True, type=Path, help="folder for contour.png, surface.png (and surface.html)")  # fmt: skip
    pl.add_argument("--interactive", action="store_true", help="also write surface.html, an offline plotly page (about 5 MB)")  # fmt: skip
    pl.add_argument("--scale", default="linear", choices=PLOT_SCALES, help="loss axis: linear or log10")  # fmt: skip
    pl.add_argument("--format", nargs="+", default=["png"], choices=PLOT_FORMATS, help="figure formats (png, pdf, svg)")  # fmt: skip
    pl.add_argument("--dpi", type=int, default=150, help="raster resolution [dots per inch]")
    pl.set_defaults(func=cmd_plot)

    fs = sub.add_parser(
        "from-sb3",
        help="an off-policy run file from stable-baselines3 CheckpointCallback zips (one per episode row)",
        description="Weights come from the zips' torch state dicts (torch.load weights_only=True); "
        "a replay buffer pickle is unpickled, which runs code: give only trusted files.",
    )
    fs.add_argument("checkpoints", nargs="+", type=Path, help="checkpoint zips, or folders of them")
    fs.add_argument("--replay-buffer", type=Path, default=None, help="a saved replay buffer (.pkl, unpickled: trusted files only) to sample the batches from")  # fmt: skip
    fs.add_argument("--out", required=True, type=Path, help="off-policy run file to write (.nc)")
    fs.add_argument("--snapshot-episodes", nargs="*", type=int, default=[], help="checkpoints (1-based) to sample batches of, besides the final and middle ones")  # fmt: skip
    fs.add_argument("--replay-batch", type=int, default=4096, help="samples per batch")
    fs.add_argument("--seed", type=int, default=0, help="batch of checkpoint e drawn with seed + e, as CriticRecorder does")  # fmt: skip
    fs.set_defaults(func=cmd_from_sb3)
