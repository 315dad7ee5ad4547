"""``polarplane demo``: the default scene's job, written under ``--out``.

For now (issue 2) the job is the sky of the default scene: Valencia
(39.28583 N, 0.26917 W), day 175, solar hours 6 to 19, turbidity T = 3,
calibrated to pvlib's clear sky; later issues add the plant and its light.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

from ..sun import Site
from .sky import parse_hours, run_sky_job

__all__ = ["DEFAULT_SCENE", "DefaultScene", "add_parser", "run"]


@dataclass(frozen=True)
class DefaultScene:
    """The default scene of the project (Valencia in summer)."""

    latitude: float = 39.28583  # [deg] north
    longitude: float = -0.26917  # [deg] east (i.e. 0.26917 W)
    day_of_year: int = 175
    hours: str = "6-19"  # local apparent solar time [h]
    turbidity: float = 3.0  # Preetham T [-]
    calibration: str = "clearsky"


DEFAULT_SCENE = DefaultScene()


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``polarplane demo``."""
    p = subparsers.add_parser(
        "demo",
        help="run the default scene (Valencia, day 175, solar hours 6-19) into --out",
        description=__doc__.split("\n\n")[1] if __doc__ else None,
    )
    p.add_argument("--out", type=Path, default=Path("out"), help="output folder (default out)")
    p.add_argument("--size", type=int, default=320, help="fisheye diameter [px] (default 320)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the default scene's sky job into ``args.out / "sky"``."""
    scene = DEFAULT_SCENE
    run_sky_job(
        Site(scene.latitude, scene.longitude),
        scene.day_of_year,
        parse_hours(scene.hours),
        scene.turbidity,
        scene.calibration,
        args.size,
        Path(args.out) / "sky",
        command=" ".join(["polarplane", *sys.argv[1:]]),
    )
    return 0
