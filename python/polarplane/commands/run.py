"""``polarplane run SCENE.toml``: light, render and report the scene a TOML file describes.

The file gives the site, day and hours, the sky and its calibration, the
plant (preset, grammar or mesh), the ground, the polar plane, the method, the
camera and the outputs; every field with its unit is in docs/scenes.md, and
examples/demo.toml is the demo's scene. Outputs go under the file's
``[output] folder`` (or ``--out``); ``--small`` runs the same scene at CI
size (3 hours, small images, a coarser plant and polar plane).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .._checks import writable
from ..scene_file import SceneSpec, load_scene_file
from . import command_line

__all__ = ["add_common_options", "add_parser", "run", "run_spec"]


def add_common_options(p: argparse.ArgumentParser) -> None:
    """The options ``run`` and ``demo`` share."""
    p.add_argument(
        "-o",
        "--out",
        type=Path,
        default=None,
        help="output folder (default: the scene's [output] folder)",
    )
    p.add_argument(
        "--small",
        action="store_true",
        help="reduced size for CI: hours 7, 12, 18; 160 x 120 px at 1 sample per pixel; "
        "plant level of detail 2; a 12 x 24 polar plane; 1 m ground cells",
    )
    p.add_argument("--quiet", action="store_true", help="no progress display")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``polarplane run``."""
    p = subparsers.add_parser(
        "run",
        help="run a TOML scene file (lighting, frames, figures, tables, glTF, report)",
        description=__doc__.split("\n\n")[1] if __doc__ else None,
    )
    p.add_argument("scene", type=Path, help="the scene file (TOML; see docs/scenes.md)")
    add_common_options(p)
    p.set_defaults(run=run)


def run_spec(spec: SceneSpec, args: argparse.Namespace) -> int:
    """Run ``spec`` with the shared options; prints where the report is."""
    from rich.console import Console

    from ..report import run_scene

    if args.small:
        spec = spec.reduced()
    if args.out is None:  # a given --out is checked in cli.py, with the others
        writable("--out", Path(spec.output.folder), folder=True)
    result = run_scene(spec, args.out, command=command_line(args), quiet=args.quiet)
    console = Console(stderr=True, quiet=args.quiet)
    stale = f", removed {len(result.removed)} of the previous run's" if result.removed else ""
    from rich.markup import escape

    if not args.quiet:
        _print_methods(result)
    console.print(
        f"wrote {len(result.files)} files to {escape(str(result.folder))}{stale} in "
        f"{result.seconds['total']:.1f} s; open {escape(str(result.folder / 'index.html'))}"
    )
    return 0


def _print_methods(result: Any) -> None:
    """Each method's illumination time and, against the scene's reference,
    its errors of the front faces' total illuminance (as the report's table)."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from ..report import percent

    ref = result.spec.reference
    compared = bool(result.errors) and len(result.lights) > 1
    title = f"methods: time, and error of the front faces' total against {ref}"
    table = Table(title=escape(title if compared else "illumination time"))
    cols = ["method", "time [s]"] + (["RMSE", "bias"] if compared else [])
    for col in cols:
        table.add_column(escape(col), justify="right")

    for m in result.lights:
        row = [m, f"{result.seconds.get('illuminate_' + m, float('nan')):.2f}"]
        if compared and m == ref:
            row += ["(reference)", ""]
        elif compared:
            err = result.errors.get(m, {})
            row += [percent(err.get("total_rel_rmse")), percent(err.get("total_rel_bias"), True)]
        table.add_row(*row)
    Console().print(table)


def run(args: argparse.Namespace) -> int:
    """Run ``polarplane run``."""
    return run_spec(load_scene_file(args.scene), args)
