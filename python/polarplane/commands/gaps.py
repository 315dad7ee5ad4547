"""``polarplane gaps``: a virtual hemispherical photograph of a plant's gaps.

    polarplane gaps --preset paper --at 1,0,0.05
    polarplane gaps --preset paper --orchard 3x3 --at 2.5,0,1 --at 0,2.5,1 -o alley.csv

From each ``--at`` point (default: on the ground under the crown, a quarter
of the crown's width east of its centre, 5 cm up; for an orchard, of the
whole block's) looks out over the hemisphere round ``--normal`` (default
straight up) through the sector centres of the polar plane, with the exact
``polar_plane`` rays (leaves and, unless ``--no-branches``, branches
occlude; pp.gap_fraction). Prints each point's sky view factor (the open
sky above the horizon) and its gap fraction in bands of 15 deg from the
normal (zenith bands when looking up; each ring weighted by the solid angle
it shares with the band), writes one row per point and ring (.csv, .csv.gz
or .parquet: the point, its normal, the ring's centre angle from the normal
[deg] and its gap fraction [-]) and, beside it, the photographs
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

from ..errors import ParameterError
from ..gaps import GapFraction, gap_fraction
from ..illuminate import DEFAULT_RINGS, DEFAULT_SECTORS, table_extension
from ..plant import Plant
from .light import add_plant_options, check_plant_options, plant_from_options, table_kind

__all__ = [
    "BANDS_DEG",
    "DEFAULT_HEIGHT",
    "MAX_PHOTOS",
    "add_parser",
    "band_gaps",
    "draw_photos",
    "photo_path",
    "run",
]

#: Zenith bands of the printed table [deg].
BANDS_DEG = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0)
#: Points drawn in the photograph file at most (the table has them all).
MAX_PHOTOS = 6
#: Height of the default point above the ground [m].
DEFAULT_HEIGHT = 0.05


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
    p.add_argument(
        "--rings", type=int, default=DEFAULT_RINGS, help=f"rings n (default {DEFAULT_RINGS})"
    )
    p.add_argument(
        "--sectors",
        type=int,
        default=DEFAULT_SECTORS,
        help=f"sectors per ring m (default {DEFAULT_SECTORS})",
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
    (clear of a trunk at the centre), 0.05 m up [m]."""
    lo, hi = plant.crown_bounds()
    c = plant.center
    return np.array([c[0] + 0.25 * (hi[0] - lo[0]), c[1], DEFAULT_HEIGHT])


def band_gaps(gaps: GapFraction) -> NDArray[np.float64]:
    """(P, bands) gap fraction [-] in each band of :data:`BANDS_DEG` (angles from
    the normal), each ring weighted by the solid angle it shares with the
    band (a ring wider than a band counts in every band it reaches)."""
    n = len(gaps.angle_deg)
    edges = np.degrees(np.arcsin(np.sqrt(np.arange(n + 1) / n)))
    out = np.empty((gaps.open.shape[0], len(BANDS_DEG) - 1))
    for b, (lo, hi) in enumerate(pairwise(BANDS_DEG)):
        a = np.radians(np.clip(edges[:-1], lo, hi))
        z = np.radians(np.clip(edges[1:], lo, hi))
        w = np.cos(a) - np.cos(z)  # each ring's solid angle inside the band / 2 pi [sr]
        out[:, b] = gaps.gap @ w / w.sum()
    return out


def _direction_name(v: NDArray[np.float64]) -> str:
    """A world direction as compass azimuth and elevation, or up / down."""
    elevation = np.degrees(np.arcsin(np.clip(v[2], -1.0, 1.0)))
    if abs(elevation) > 85.0:
        return "up" if elevation > 0 else "down"
    azimuth = np.degrees(np.arctan2(v[0], v[1])) % 360.0
    return f"az {round(azimuth) % 360}°, el {round(elevation)}°"


def draw_photos(gaps: GapFraction, points: NDArray[np.float64], path: Path) -> Path:
    """The first :data:`MAX_PHOTOS` points' polar planes as fisheye pictures
    (PNG), seen from behind the plane, looking along the normal: plant black,
    open sky white, open directions below the horizon grey. For an upward
    normal north is at the top and east on the left, as a camera on the
    ground sees the sky; otherwise the plane's local axes are labelled with
    their world directions (compass azimuth and elevation)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    from .. import _core

    shown = min(len(points), MAX_PHOTOS)
    fig, axes = plt.subplots(
        1,
        shown,
        figsize=(max(3.4 * shown, 5.0), 4.1),
        subplot_kw={"projection": "polar"},
        squeeze=False,
    )
    _, n, m = gaps.open.shape
    radius = np.sqrt(np.arange(n + 1) / n)
    # Sector j's edges, from local +x counter-clockwise seen from the front,
    # placed so that looking along the normal +x is on the left and +y at the
    # top (for an upward normal: east left, north up).
    theta = np.radians(90.0 - np.arange(m + 1) * 360.0 / m)
    colours = ListedColormap(["black", "0.62", "white"])
    t, b = _core.tangent_frames(np.ascontiguousarray(gaps.normals[:shown]))
    for ax, i in zip(axes[0], range(shown), strict=True):
        ax.set_theta_zero_location("N")
        ax.set_theta_direction(1)
        seen = np.where(gaps.open[i], np.where(gaps.above_horizon[i], 2, 1), 0)
        ax.pcolormesh(theta, radius, seen, cmap=colours, vmin=-0.5, vmax=2.5, shading="flat")
        ax.set_ylim(0, 1)
        ax.set_yticks([np.sin(np.radians(a)) for a in (30, 60)])
        ax.set_yticklabels(["30°", "60°"], fontsize=7, color="tab:red")
        ax.set_xticks(np.radians([0, 90, 180, 270]))
        if np.allclose(gaps.normals[i], (0.0, 0.0, 1.0)):
            ax.set_xticklabels(["N", "E", "S", "W"], fontsize=8)
        else:
            axes_world = (b[i], t[i], -b[i], -t[i])  # at the top, left, bottom, right
            ax.set_xticklabels([_direction_name(v) for v in axes_world], fontsize=6)
        ax.grid(color="tab:red", alpha=0.4, lw=0.5)
        x, y, z = points[i]
        nx, ny, nz = gaps.normals[i]
        ax.set_title(
            f"({x:.2f}, {y:.2f}, {z:.2f}) m, looking along ({nx:.2f}, {ny:.2f}, {nz:.2f})\n"
            f"sky view factor {gaps.sky_view_factor[i]:.3f}",
            fontsize=7,
        )
    fig.suptitle("plant black, open sky white, open below the horizon grey", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _table(gaps: GapFraction, points: NDArray[np.float64]) -> Any:
    import pandas as pd

    p, n = gaps.gap.shape
    i = np.repeat(np.arange(p), n)
    return pd.DataFrame(
        {
            "point": i,
            "x_m": points[i, 0],
            "y_m": points[i, 1],
            "z_m": points[i, 2],
            "normal_x": gaps.normals[i, 0],
            "normal_y": gaps.normals[i, 1],
            "normal_z": gaps.normals[i, 2],
            "ring": np.tile(np.arange(n), p),
            "angle_deg": np.tile(gaps.angle_deg, p),
            "gap_fraction": gaps.gap.ravel(),
        }
    )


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
    normal = _triple("--normal", args.normal)
    if np.linalg.norm(normal) < 1e-12:
        raise ParameterError(f"--normal: must not be zero, got {args.normal!r}")
    given = [_triple("--at", a) for a in args.at or []]
    t0 = time.perf_counter()
    with console.status("growing the plant"):
        plant = plant_from_options(args, block)
    points = np.array(given) if given else _default_point(plant)[None, :]
    lowest = float(plant.leaf_vertices[..., 2].min()) if len(plant) else 0.0
    if not given and lowest < DEFAULT_HEIGHT:
        warnings.warn(
            f"--at: the default point at z = {DEFAULT_HEIGHT} m is above the plant's lowest "
            f"leaf (z = {lowest:.3g} m), so it may stand inside the crown; give --at",
            stacklevel=1,
        )
    with console.status(f"gaps seen from {len(points)} point(s)"):
        gaps = gap_fraction(
            plant,
            points,
            normal,
            rings=args.rings,
            sectors=args.sectors,
            branches=not args.no_branches,
        )
    args.output.parent.mkdir(parents=True, exist_ok=True)
    df = _table(gaps, points)
    if kind == "parquet":
        df.to_parquet(args.output, index=False)
    else:
        df.to_csv(args.output, index=False)
    up = np.allclose(gaps.normals, (0.0, 0.0, 1.0))
    bands_of = "zenith band" if up else "band of angle from the normal"
    table = Table(
        title=f"gap fraction [-] by {bands_of} \\[deg] ({len(plant)} leaves, "
        f"{args.rings} x {args.sectors} plane)",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        collapse_padding=True,
    )
    for name in (r"x \[m]", r"y \[m]", r"z \[m]", "sky view"):
        table.add_column(name, justify="right")
    bands = band_gaps(gaps)
    for lo, hi in pairwise(BANDS_DEG):
        table.add_column(f"{lo:g}-{hi:g}", justify="right")
    for i, (x, y, z) in enumerate(points):
        cells = [f"{g:.3f}" for g in bands[i]]
        xyz = (f"{v:.3g}" for v in (x, y, z))
        table.add_row(*xyz, f"{gaps.sky_view_factor[i]:.3f}", *cells)
    console.print(table)
    console.print(f"wrote {args.output}", highlight=False)
    if not args.no_photo:
        photo = draw_photos(gaps, points, photo_path(args.output))
        extra = f" (the first {MAX_PHOTOS} points)" if len(points) > MAX_PHOTOS else ""
        console.print(f"wrote {photo}{extra}", highlight=False)
    console.print(f"{time.perf_counter() - t0:.1f} s", highlight=False)
    return 0
