"""``polarplane demo``: the default scene's job, written under ``--out``.

For now (issue 2) the job is the sky of the default scene: Valencia
(39.28583 N, 0.26917 W), day 175, solar hours 6 to 19, turbidity T = 3,
calibrated to pvlib's clear sky; later issues add the plant and its light.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..sun import Site
from .sky import parse_hours, run_sky_job

__all__ = ["DEFAULT_SCENE", "add_parser", "run"]

#: The paper's default scene (Valencia, summer).
DEFAULT_SCENE = {
    "latitude": 39.28583,
    "longitude": -0.26917,
    "day_of_year": 175,
    "hours": "6-19",
    "turbidity": 3.0,
    "calibration": "clearsky",
}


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
        Site(float(scene["latitude"]), float(scene["longitude"])),  # type: ignore[arg-type]
        int(scene["day_of_year"]),  # type: ignore[call-overload]
        parse_hours(str(scene["hours"])),
        float(scene["turbidity"]),  # type: ignore[arg-type]
        str(scene["calibration"]),
        args.size,
        Path(args.out) / "sky",
        command=" ".join(["polarplane", *sys.argv[1:]]),
    )
    return 0
