"""Subcommands of the ``polarplane`` command line, one module each (see ``polarplane.cli``)."""

from __future__ import annotations

import argparse
import shlex
import sys

__all__ = ["command_line"]


def command_line(args: argparse.Namespace) -> str:
    """The command that ran, quoted for a shell so that it runs again: the
    arguments :func:`polarplane.cli.main` was given (``args.argv``; the
    process's own when it has none)."""
    argv = getattr(args, "argv", None)
    return shlex.join(["polarplane", *(sys.argv[1:] if argv is None else argv)])
