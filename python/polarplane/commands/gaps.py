"""``polarplane gaps``: a virtual hemispherical photograph of a plant's gaps.

    polarplane gaps --preset paper --at 1,0,0.05
    polarplane gaps --preset paper --orchard 3x3 --at 2.5,0,1 --at 0,2.5,1 -o alley.csv

From each ``--at`` point (default: on the ground under the crown, a quarter
of the crown's width east of its centre, 5 cm up; for an orchard, of the
whole block's) looks out over the hemisphere round ``--normal`` (default
straight up) through the sector centres of the polar plane, with the exact
``polar_plane`` rays (leaves and, unless ``--no-branches``, branches
occlude; pp.gap_fraction). Prints each point's sky view factor (the open
sky above the horizon), its effective leaf area index [m2 m-2] when looking
up (Miller's integral over the rings whose centre lies below
--lai-max-angle, default 75 deg, as the LAI-2000: GapFraction.effective_lai;
for a lone plant the LAI of the view, the sky past the crown counting as
gap; --view-cap AZ,WIDTH reads it through a view cap, the azimuths within
WIDTH/2 of the compass azimuth AZ only) and its gap fraction in bands of
15 deg from the normal (zenith bands
when looking up; each ring weighted by the solid angle it shares with the
band); with two points or more looking up, the effective LAI pooled over
them (the log of their mean gaps), Lang & Xiang's clumping index between
them (GapFraction.clumping_index) and the LAI corrected by it; writes
one row per point and ring (.csv, .csv.gz or .parquet: the
point, its normal, the ring's centre angle from the normal [deg], its gap
fraction [-] and the point's effective LAI, repeated on its rows and empty
when not looking up; a Parquet file's metadata name the plant, the plane,
branches and the version) and, beside it, the photographs
(``gaps.png`` for ``gaps.csv``, the first six points): the polar plane of
each point seen looking along the normal, plant black, open sky white and
open directions below the horizon grey; looking up, north is at the top and
east on the left (the plane's projection: the distance from the centre is
the sine of the angle from the normal); otherwise the plane's axes are
labelled with their compass azimuth and elevation.
"""

from __future__ import annotations

import argparse
import warnings
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._csv import write_csv
from ..errors import ParameterError
from ..gaps import (
    BANDS_DEG,
    LAI_MAX_ANGLE_DEG,
    MAX_PHOTOS,
    UP_TOLERANCE_DEG,
    gap_fraction,
    lai_weights,
    looks_up,
    view_cap_sectors,
)
from ..illuminate import inside_branches, table_extension
from ..plant import Plant
from ..polar_plane import PolarPlane
from .light import (
    add_plane_options,
    add_plant_options,
    check_plant_options,
    plant_from_options,
    table_kind,
    text_bar,
)

__all__ = [
    "DEFAULT_HEIGHT",
    "PARAMETER_OPTIONS",
    "add_parser",
    "photo_path",
    "run",
]

#: Height of the default point above the ground [m].
DEFAULT_HEIGHT = 0.05
#: The library's parameters named as this command's options in its errors.
PARAMETER_OPTIONS = {"max_angle_deg": "--lai-max-angle"}


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``polarplane gaps``."""
    p = subparsers.add_parser(
        "gaps",
        help="gap fractions through a plant seen from points: a virtual hemispherical photograph",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_plant_options(p)
    p.add_argument(
        "--at",
        action="append",
        metavar="X,Y,Z",
        help="a point to look from [m] (repeat for several; write --at=-1,0,0.05 when X is "
        "negative; default: on the ground under the crown, a quarter of its width east of "
        "its centre, 0.05 m up)",
    )
    p.add_argument(
        "--normal",
        default="0,0,1",
        metavar="X,Y,Z",
        help="the direction the points look towards (default 0,0,1: the zenith; "
        "--normal=-1,0,0 when X is negative)",
    )
    add_plane_options(p)
    p.add_argument(
        "--lai-max-angle",
        type=float,
        default=LAI_MAX_ANGLE_DEG,
        metavar="DEG",
        help="the effective LAI from the rings whose centre lies below this zenith angle "
        f"[deg], in (0, 90] (default {LAI_MAX_ANGLE_DEG:g}, as the LAI-2000)",
    )
    p.add_argument(
        "--view-cap",
        default=None,
        metavar="AZ,WIDTH",
        help="the effective LAI through a view cap, as the LAI-2000/2200's: only the "
        "azimuths within WIDTH/2 of the compass azimuth AZ [deg, clockwise from north], "
        "e.g. 270,90 (the table's gap fractions keep the whole view)",
    )
    p.add_argument(
        "-o",
        "--output",
        type=Path,
        default=Path("gaps.csv"),
        help="table to write, .csv, .csv.gz or .parquet; missing folders are made "
        "(default gaps.csv)",
    )
    p.add_argument("--no-photo", action="store_true", help="do not write the photographs (.png)")
    p.set_defaults(run=run)
    return p


def _triple(option: str, text: str) -> NDArray[np.float64]:
    """``X,Y,Z`` as three finite numbers, or ParameterError naming ``option``."""
    try:
        v = np.array([float(x) for x in str(text).split(",")])
    except ValueError:
        v = np.zeros(0)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise ParameterError(f"{option}: must be three numbers X,Y,Z, got {text!r}")
    return v


def _default_point(plant: Plant) -> NDArray[np.float64]:
    """On the ground under the crown, a quarter of its width east of its centre
    (clear of a trunk at the centre), 0.05 m up [m]; if that is inside a
    branch (a leafless plant's crown is its wood's axes, so a quarter of its
    width may be inside the trunk), 5 cm east of the first point east of it
    in steps of 5 cm that is not."""
    lo, hi = plant.crown_bounds()
    c = plant.center
    point = np.array([c[0] + 0.25 * (hi[0] - lo[0]), c[1], DEFAULT_HEIGHT])
    # The point and the next 200 east of it, tested at once.
    east = point + np.outer(0.05 * np.arange(201), [1.0, 0.0, 0.0])
    wood = inside_branches(plant, east)
    if wood[0]:
        if wood.all():  # 10 m of wood: the last tried, as far as the search goes
            point[0] = east[-1, 0]
        else:
            point[0] = east[int(np.argmin(wood)), 0] + 0.05  # clear of the bark, not on it
    return point


def photo_path(output: Path) -> Path:
    """The photographs' file beside the table ``output``: its name without the
    table's extension (and compression suffix), in any case, plus ``.png``."""
    _, compressed = table_extension(output)
    name = output.name
    for _ in range(2 if compressed else 1):
        name = name[: len(name) - len(Path(name).suffix)]
    return output.with_name(name + ".png")


def run(args: argparse.Namespace) -> int:
    """Run ``polarplane gaps``."""
    import time

    from rich import box
    from rich.console import Console
    from rich.table import Table

    console = Console()
    block = check_plant_options(args)
    kind = table_kind(args.output)
    if kind is None:
        raise ParameterError(
            f"--output: must end in .csv, .csv.gz or .parquet, got {str(args.output)!r}"
        )
    PolarPlane(args.rings, args.sectors)  # the plane refused before any work
    lai_weights(args.rings, args.lai_max_angle)  # and the LAI's rings
    cap = None
    if args.view_cap is not None:
        try:
            az, width = (float(x) for x in str(args.view_cap).split(","))
        except ValueError:
            raise ParameterError(
                f"--view-cap: must be AZ,WIDTH in degrees such as 270,90, got {args.view_cap!r}"
            ) from None
        cap = (az, width)
        view_cap_sectors(args.sectors, cap)  # refused before any work
    normal = _triple("--normal", args.normal)
    if np.linalg.norm(normal) < 1e-12:
        raise ParameterError(f"--normal: must not be zero, got {args.normal!r}")
    if cap is not None and not looks_up(normal)[0]:
        raise ParameterError(
            f"--view-cap: a view cap reads the effective LAI, which needs the points looking "
            f"up (--normal within {UP_TOLERANCE_DEG:g} deg of 0,0,1), got --normal {args.normal}"
        )
    given = [_triple("--at", a) for a in args.at or []]
    t0 = time.perf_counter()
    with console.status("growing the plant"):
        plant = plant_from_options(args, block)
    points = np.array(given) if given else _default_point(plant)[None, :]
    lowest = float(plant.crown_bounds()[0][2])  # the lowest leaf's, when it has leaves
    if not given and len(plant) and lowest < DEFAULT_HEIGHT:
        warnings.warn(
            f"--at: the default point at z = {DEFAULT_HEIGHT} m is above the plant's lowest "
            f"leaf (z = {lowest:.3g} m), so it may stand inside the crown; give --at",
            stacklevel=1,
        )
    with console.status("gaps") as status:

        def say(msg: str, done: float | None = None) -> None:
            status.update(msg if done is None else f"{msg} {text_bar(done)} {100 * done:3.0f} %")

        gaps = gap_fraction(
            plant,
            points,
            normal,
            rings=args.rings,
            sectors=args.sectors,
            branches=not args.no_branches,
            progress=say,
        )
    up = bool(gaps.looking_up.all())  # one --normal for all points
    df = gaps.to_dataframe(args.lai_max_angle, view_cap=cap)
    lai = df["effective_lai"].to_numpy()[:: len(gaps.angle_deg)]  # one per point
    args.output.parent.mkdir(parents=True, exist_ok=True)
    if kind == "parquet":
        df.to_parquet(args.output, index=False)
    else:
        write_csv(df, args.output)  # and its attrs beside it, <output>.json
    bands_of = "zenith band" if up else "band of angle from the normal"
    through = "" if cap is None else f", view cap {cap[1]:g}° wide at azimuth {cap[0]:g}°"
    lai_note = (
        f"; effective LAI \\[m² m⁻²] from the rings below {args.lai_max_angle:g}°{through}"
        if up
        else ""
    )
    table = Table(
        title=f"gap fraction [-] by {bands_of} \\[deg] ({len(plant)} leaves, "
        f"{args.rings} x {args.sectors} plane{lai_note})",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        collapse_padding=True,
    )
    columns = [r"x \[m]", r"y \[m]", r"z \[m]", "sky view"]
    if up:
        columns.append("eff. LAI")
    for name in columns:
        table.add_column(name, justify="right")
    bands = gaps.bands(BANDS_DEG)
    for lo, hi in pairwise(BANDS_DEG):
        table.add_column(f"{lo:g}-{hi:g}", justify="right")
    for i, (x, y, z) in enumerate(points):
        cells = [f"{g:.3f}" for g in bands[i]]
        xyz = (f"{v:.3g}" for v in (x, y, z))
        lai_cell = [f"{lai[i]:.3f}"] if up else []
        table.add_row(*xyz, f"{gaps.sky_view_factor[i]:.3f}", *lai_cell, *cells)
    console.print(table)
    if up and len(points) >= 2:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            pooled = gaps.effective_lai(args.lai_max_angle, pooled=True, view_cap=cap)
            omega = gaps.clumping_index(args.lai_max_angle, view_cap=cap)
        bound = " (some rings shut: bounds)" if caught else ""
        clumping = (
            f"clumping index {omega:.3f} (Lang & Xiang), LAI corrected {pooled / omega:.3f}"
            if omega > 0
            else "no foliage in view to clump"
        )
        console.print(
            f"pooled over the {len(points)} points: effective LAI {pooled:.3f} m² m⁻², "
            f"{clumping}{bound}",
            highlight=False,
            soft_wrap=True,
        )
    console.print(f"wrote {args.output}", highlight=False)
    if not args.no_photo:
        photo = gaps.save_photos(photo_path(args.output), MAX_PHOTOS)
        extra = f" (the first {MAX_PHOTOS} points)" if len(points) > MAX_PHOTOS else ""
        console.print(f"wrote {photo}{extra}", highlight=False)
    console.print(f"{time.perf_counter() - t0:.1f} s", highlight=False)
    return 0
