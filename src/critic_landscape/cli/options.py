"""The options several ``critic-landscape`` subcommands share: the loss grid's (resolution,
seed, td-form, margin, engine, with the package's defaults), the training settings' (--config,
--set) and the record files'; and the values an option takes."""

from __future__ import annotations

import argparse
from pathlib import Path

from critic_landscape.settings.grid_defaults import DEFAULT_MARGIN, DEFAULT_RESOLUTION


class Named(tuple):
    """The values an option takes, for ``choices=`` (listed in --help), that admits any value:
    the library refuses a wrong one by name with a CriticLandscapeError (exit 2, nothing
    written), whose message says more than argparse's "invalid choice"."""

    def __contains__(self, value: object) -> bool:
        return True


PROJECTION_CHOICES = Named(("pca", "random", "filter", "hessian"))
ACTOR_PROJECTION_CHOICES = Named(("pca", "random", "filter"))
TD_FORM_CHOICES = Named(("auto", "si2001", "semi_gradient", "residual", "replay"))
ENGINE_CHOICES = Named(("auto", "numpy", "mlp", "torch"))
ENGINE_HELP = "auto (numpy, or the numba kernel for large grids), numpy, mlp (numba) or torch"


def add_grid_options(
    parser: argparse.ArgumentParser,
    *,
    seed_help: str = "seed of random/filter directions",
    td_form_help: str | None = None,
    engine_choices: tuple[str, ...] = ENGINE_CHOICES,
    engine_help: str = ENGINE_HELP,
) -> None:
    """Add --resolution, --seed, --td-form (when ``td_form_help`` is given), --margin and
    --engine to a subcommand, in that order, with the grid's defaults."""
    parser.add_argument(
        "--resolution",
        type=int,
        default=DEFAULT_RESOLUTION,
        help="grid nodes per axis (odd, >= 3)",
    )
    parser.add_argument("--seed", type=int, default=0, help=seed_help)
    if td_form_help is not None:
        parser.add_argument("--td-form", default="auto", choices=TD_FORM_CHOICES, help=td_form_help)
    parser.add_argument(
        "--margin",
        type=float,
        default=DEFAULT_MARGIN,
        help="grid margin beyond the path, as a fraction",
    )
    parser.add_argument("--engine", default="auto", choices=engine_choices, help=engine_help)


def add_settings_options(
    parser: argparse.ArgumentParser,
    config_help: str = "config.yaml whose 'systems' entries define the systems",
    set_help: str = "override one setting (repeatable)",
) -> None:
    """Add --config and --set (training settings from a config file and key=value pairs)."""
    parser.add_argument("--config", help=config_help)
    parser.add_argument("--set", action="append", metavar="KEY=VALUE", help=set_help)


def add_records_option(
    parser: argparse.ArgumentParser, help: str = "record files adding episodes"
) -> None:
    """Add --records: record files whose episodes join the run file's."""
    parser.add_argument("--records", nargs="*", type=Path, default=[], help=help)


def load_config(path: str | None) -> dict | None:
    """The config.yaml at ``path`` (the --config option), or None."""
    from critic_landscape.settings.adhdp import load_yaml

    return load_yaml(path) if path else None
