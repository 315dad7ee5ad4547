"""``polarplane demo``: the paper's experiment, written under ``--out`` (default out/).

Runs the embedded default scene (``polarplane/scenes/demo.toml``, shipped
as examples/demo.toml) exactly as ``polarplane run examples/demo.toml`` would:
the "paper" preset tree (seed 1) on a 20 m perturbed ground in Valencia
(39.28583 N, 0.26917 W) on day 175, solar hours 6 to 19, a clear Preetham sky
(T = 3) calibrated to pvlib's clear sky, lit with v1, v2, v3, polar_plane and
raycast; frames, the figures of the paper, plots, tables, glTF and
index.html. docs/scenes.md lists the outputs.
"""

from __future__ import annotations

import argparse

from ..scene_file import DEFAULT_SCENE_PATH, default_scene
from .run import add_common_options, run_spec

__all__ = ["DEFAULT_SCENE_PATH", "add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``polarplane demo``."""
    p = subparsers.add_parser(
        "demo",
        help="run the default scene (the paper's experiment: Valencia, day 175, 6-19 h) into out/",
        description=__doc__.split("\n\n")[1] if __doc__ else None,
    )
    add_common_options(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the embedded default scene."""
    return run_spec(default_scene(), args)
