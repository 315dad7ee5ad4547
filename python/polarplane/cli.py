"""The ``polarplane`` command line.

Each subcommand lives in its own module under ``polarplane.commands`` with two
functions: ``add_parser(subparsers)`` that declares its options (every option's
help names its unit) and ``run(args)`` that does the work. This file only
collects them, so adding a command touches one new file and the list below.
"""

from __future__ import annotations

import argparse
import difflib
import importlib
import re
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from . import __version__
from ._checks import writable
from .errors import PolarPlaneError

#: The subcommand modules, in the order ``--help`` lists them.
COMMANDS: tuple[str, ...] = ("sky", "polar_plane", "tree", "light", "gaps", "run", "demo")


#: What argparse takes for a negative number rather than an option: -12,
#: -1.5, -1., -.5, and with an exponent -1e3, -1.5e-2, -2E+1. argparse's own
#: (``^-\d+$|^-\d*\.\d+$`` up to Python 3.12) has no exponent, so
#: ``--lat -3.5e1`` was taken for an unknown option ``-3.5e1`` and ``--lat``
#: left without its value.
NEGATIVE_NUMBER = re.compile(r"^-(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?$")


class _Parser(argparse.ArgumentParser):
    """argparse's parser, whose errors are one line (and a pointer to ``--help``)
    instead of the whole usage, with the nearest choice for a mistyped one, and
    which reads a negative number in scientific notation (``--lat -3.5e1``) as
    a value, as it reads ``-35``, and whose help shows the docstrings'
    ``literals`` without their backticks. Subcommand parsers are of this
    class too (``add_subparsers`` makes its parsers of the class of the
    parser it is called on), so every command shares all of it. It takes no
    abbreviated option: argparse's default reads ``--hour 12`` as ``--hours
    12``, so a script's meaning could change when an option is added; a
    prefix is refused, with the option it is nearest named."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)
        # argparse's private matcher (every Python from 3.10 reads it in
        # _parse_optional); no option of ours looks like a negative number,
        # so every argument it matches is a value.
        self._negative_number_matcher = NEGATIVE_NUMBER

    def format_help(self) -> str:
        # The commands' help is their module docstrings, written for the
        # docs with ``literals``; a terminal shows them plain.
        return super().format_help().replace("``", "")

    def error(self, message: str) -> NoReturn:
        bad = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if bad:
            # Quoted ('a', 'b') up to Python 3.11, bare (a, b) after.
            choices = [c.strip().strip("'\"") for c in bad.group(2).split(",")]
            message += _nearest(bad.group(1), {c: c for c in choices}, 0.6)
        self.exit(2, f"{self.prog}: error: {message}\n(see {self.prog} --help)\n")


def _nearest(word: str, names: dict[str, str], cutoff: float) -> str:
    """``"; did you mean 'x'?"`` for the value of the key of ``names`` nearest
    ``word`` (difflib, ratio at least ``cutoff``), else ``""``."""
    near = difflib.get_close_matches(word, list(names), n=1, cutoff=cutoff)
    return f"; did you mean '{names[near[0]]}'?" if near else ""


def _subparser(parser: argparse.ArgumentParser, command: str | None) -> argparse.ArgumentParser:
    """The parser of subcommand ``command`` (``parser`` itself if there is none)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and command in action.choices:
            return action.choices[command]  # type: ignore[no-any-return]
    return parser


def _as_option(parser: argparse.ArgumentParser, message: str, aliases: dict[str, str]) -> str:
    """``message`` with a leading library parameter name (``mask_samples: ...``)
    replaced by the command's option for it (``--mask-samples: ...``): the
    option whose destination has that name, or ``aliases`` (parameter -> option)."""
    head = re.match(r"([a-z][a-z_]*): ", message)
    if not head:
        return message
    options = {a.dest: max(a.option_strings, key=len) for a in parser._actions if a.option_strings}
    option = aliases.get(head.group(1)) or options.get(head.group(1))
    return f"{option}{message[len(head.group(1)) :]}" if option else message


def _unrecognized(
    parser: argparse.ArgumentParser, command: str | None, extra: list[str]
) -> NoReturn:
    """Exits naming the unknown arguments, from the subcommand's parser (so the
    message points to its ``--help``) and with its nearest option."""
    parser = _subparser(parser, command)
    message = f"unrecognized arguments: {' '.join(extra)}"
    # Compared without their dashes, which every option shares.
    flags = {s.lstrip("-"): s for a in parser._actions for s in a.option_strings}
    first = next((x.split("=")[0].lstrip("-") for x in extra if x.startswith("-")), None)
    if first:
        message += _nearest(first, flags, 0.7)
    parser.error(message)


#: The commands' output options (their ``dest``), files or folders.
OUTPUT_FILES = ("output", "daily", "ground_daily")
OUTPUT_FOLDERS = ("out",)


def _check_outputs(args: argparse.Namespace) -> None:
    """Refuses, before any work, an output option that cannot be written
    where it is named (:func:`polarplane._checks.writable`)."""
    for dest in (*OUTPUT_FILES, *OUTPUT_FOLDERS):
        path = getattr(args, dest, None)
        if isinstance(path, Path):
            writable(f"--{dest.replace('_', '-')}", path, folder=dest in OUTPUT_FOLDERS)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered."""
    parser = _Parser(
        prog="polarplane",
        description="Natural illumination of plants and trees with the polar-plane method.",
    )
    parser.add_argument("--version", action="version", version=f"polarplane {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        module = importlib.import_module(f"polarplane.commands.{name}")
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``polarplane`` script; returns the exit status."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # what made the outputs
    if extra:
        _unrecognized(parser, args.command, extra)
    if args.command is None:
        parser.print_help()
        return 2

    def show(message: Any, category: Any, *_: Any, **__: Any) -> None:
        # The library's warnings as one line each, as the errors are.
        print(f"polarplane {args.command}: warning: {message}", file=sys.stderr)

    try:
        _check_outputs(args)
        with warnings.catch_warnings():
            warnings.simplefilter("default")
            warnings.showwarning = show
            return int(args.run(args) or 0)
    except PolarPlaneError as err:
        # Named as the user wrote it: the option, not the library's parameter.
        module = importlib.import_module(f"polarplane.commands.{args.command.replace('-', '_')}")
        aliases = getattr(module, "PARAMETER_OPTIONS", {})
        message = _as_option(_subparser(parser, args.command), str(err), aliases)
        print(f"polarplane {args.command}: error: {message}", file=sys.stderr)
        return 2
    except OSError as err:  # a file that cannot be read or written
        print(f"polarplane {args.command}: error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
