"""The ``critic-landscape`` command: :func:`main` parses and dispatches every subcommand."""

from critic_landscape.cli.main import main

__all__ = ["main"]
