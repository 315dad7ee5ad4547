"""``polarplane polar-plane``: one orientation's polar plane, and the table's illuminance map.

Builds the orientation table (paper §2.3) for a place, day and hours, then
draws (1) the polar plane of one orientation at one hour like the paper's
Fig. 1: its rings and sectors, each coloured by the sky (or ground) luminance
its centre projects onto, and (2) for chosen hours, a map of the unoccluded
illuminance of every orientation, theta (from the zenith) by phi (from east
towards north). The normal of orientation (theta, phi) is
(sin theta cos phi, sin theta sin phi, cos theta), x east, y north, z up.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from .. import __version__
from ..dome import DEFAULT_DOME_LEVEL, SkyDome
from ..errors import ParameterError
from ..orientation import DEFAULT_SLICES, DEFAULT_STACKS, OrientationTable
from ..polar_plane import PolarPlane
from . import command_line
from .sky import add_hours_option, add_year_option, parse_hours

__all__ = ["PARAMETER_OPTIONS", "add_parser", "run"]

#: The library's parameters named as this command's options in its errors.
PARAMETER_OPTIONS = {"level": "--dome-level"}

_DEFAULTS = {"lat": 39.28583, "lon": -0.26917, "day": 175, "turbidity": 3.0}


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``polarplane polar-plane``."""
    p = subparsers.add_parser(
        "polar-plane",
        help="draw one orientation's polar plane and the unoccluded illuminance map",
        description=__doc__.split("\n\n")[1] if __doc__ else None,
    )
    p.add_argument(
        "--lat",
        type=float,
        default=_DEFAULTS["lat"],
        help="latitude [deg], north positive (default Valencia 39.28583)",
    )
    p.add_argument(
        "--lon",
        type=float,
        default=_DEFAULTS["lon"],
        help="longitude [deg], east positive (default -0.26917)",
    )
    p.add_argument(
        "--day",
        type=int,
        default=_DEFAULTS["day"],
        help="day of the year [1-365, 366 in a leap year] (default 175)",
    )
    add_year_option(p)
    add_hours_option(p, "solar hours of the table")
    p.add_argument(
        "--hour",
        type=float,
        default=None,
        help="solar hour [h] of the drawn polar plane (one of --hours; default 12, "
        "or the hour of --hours nearest it)",
    )
    p.add_argument(
        "--map-hours",
        default=None,
        help="solar hours [h] of the illuminance maps (among --hours; default those of "
        "8,12,16 in --hours, else its first, middle and last)",
    )
    p.add_argument(
        "--turbidity",
        type=float,
        default=_DEFAULTS["turbidity"],
        help="Preetham turbidity T [-], 1.7 to 10 (default 3)",
    )
    p.add_argument(
        "--calibration",
        default="clearsky",
        choices=["clearsky", "none"],
        help="scale the sky to pvlib's clear-sky illuminances, or keep the "
        "model's own [-] (default clearsky)",
    )
    p.add_argument("--albedo", type=float, default=0.2, help="ground albedo [-] (default 0.2)")
    p.add_argument(
        "--stacks",
        type=int,
        default=DEFAULT_STACKS,
        help=f"theta steps per 90 deg [-] (default {DEFAULT_STACKS})",
    )
    p.add_argument(
        "--slices",
        type=int,
        default=DEFAULT_SLICES,
        help=f"phi steps per 360 deg [-] (default {DEFAULT_SLICES})",
    )
    p.add_argument(
        "--rings", type=int, default=32, help="rings n of the polar plane [-] (default 32)"
    )
    p.add_argument("--sectors", type=int, default=64, help="sectors m per ring [-] (default 64)")
    p.add_argument(
        "--dome-level",
        type=int,
        default=DEFAULT_DOME_LEVEL,
        help=f"sky dome subdivision level [-] (default {DEFAULT_DOME_LEVEL})",
    )
    p.add_argument(
        "--theta-deg",
        type=float,
        default=40.0,
        help="drawn orientation: angle of the normal from the zenith [deg] "
        "(snapped to the grid; default 40)",
    )
    p.add_argument(
        "--phi-deg",
        type=float,
        default=270.0,
        help="drawn orientation: azimuth of the normal from east towards north "
        "[deg] (snapped to the grid; default 270 = facing south)",
    )
    p.add_argument(
        "-o",
        "--out",
        type=Path,
        default=Path("out/polar-plane"),
        help="output folder (default out/polar-plane)",
    )
    p.set_defaults(run=run)


def _skies(args: argparse.Namespace, hours: list[float]) -> list:
    from ..sky import PreethamSky, calibrate
    from ..sun import sun_position
    from .sky import site_from_options

    site = site_from_options(args.lat, args.lon)
    return [
        calibrate(PreethamSky(sun, args.turbidity), site, args.calibration)
        for sun in sun_position(site, args.day, hours, year=args.year)
    ]


def _among(hour: float, hours: list[float]) -> bool:
    """Whether ``hour`` [h] is one of ``hours`` (to 1e-9 h)."""
    return any(abs(hour - x) < 1e-9 for x in hours)


def run(args: argparse.Namespace) -> int:
    """Build the table, write the two figures and a JSON record into ``args.out``."""
    import matplotlib

    matplotlib.use("Agg")
    from rich.progress import Progress

    from .sky import check_day, check_turbidity, check_year, site_from_options

    # Refused here, before any work, naming the option and the value.
    site_from_options(args.lat, args.lon)
    check_day(args.day, year=check_year(args.year))
    check_turbidity(args.turbidity)
    hours = parse_hours(args.hours)
    # The table's options too, before the skies of every hour are made.
    OrientationTable._albedo(args.albedo)
    OrientationTable._grid(args.stacks, args.slices)
    PolarPlane(args.rings, args.sectors)
    dome = SkyDome(args.dome_level)
    if not (np.isfinite(args.theta_deg) and 0.0 <= args.theta_deg <= 180.0):
        raise ParameterError(f"--theta-deg: must lie in [0, 180], got {args.theta_deg}")
    if not np.isfinite(args.phi_deg):
        raise ParameterError(f"--phi-deg: must be a finite angle [deg], got {args.phi_deg}")
    # Defaults follow --hours; hours given must be among them.
    if args.hour is None:
        args.hour = min(hours, key=lambda x: (abs(x - 12.0), x))
    elif not _among(args.hour, hours):
        raise ParameterError(f"--hour: {args.hour} is not one of --hours {hours}")
    if args.map_hours is None:
        map_hours = [h for h in (8.0, 12.0, 16.0) if _among(h, hours)]
        if not map_hours:
            map_hours = [hours[i] for i in sorted({0, len(hours) // 2, len(hours) - 1})]
    else:
        map_hours = parse_hours(args.map_hours, "map_hours")
        for h in map_hours:
            if not _among(h, hours):
                raise ParameterError(f"--map-hours: {h} is not one of --hours {hours}")
    out = Path(args.out)
    with Progress(transient=True) as progress:
        task = progress.add_task("skies", total=len(hours) + 3)
        skies = []
        for h in hours:
            skies.extend(_skies(args, [h]))
            progress.advance(task)
        from .sky import site_from_options, warn_if_dark

        warn_if_dark([s.sun for s in skies], site_from_options(args.lat, args.lon), args.day, hours)
        progress.update(task, description="orientation table")
        table = OrientationTable.from_skies(
            skies,
            dome=dome,
            albedo=args.albedo,
            rings=args.rings,
            sectors=args.sectors,
            stacks=args.stacks,
            slices=args.slices,
        )
        progress.advance(task)
        i = int(np.floor(args.theta_deg / (90.0 / table.stacks) + 0.5))
        j = int(np.floor((args.phi_deg % 360.0) / (360.0 / table.slices) + 0.5)) % table.slices
        if not 0 <= i <= 2 * table.stacks:
            raise ParameterError(f"--theta-deg: must lie in [0, 180], got {args.theta_deg}")
        index = table.index(i, j)
        out.mkdir(parents=True, exist_ok=True)  # once the options proved good
        hour_index = next(k for k, x in enumerate(hours) if abs(x - args.hour) < 1e-9)
        progress.update(task, description="figures")
        plane_png = out / "polar_plane.png"
        _draw_plane(table, index, hour_index, args.hour, plane_png)
        progress.advance(task)
        map_png = out / "illuminance_map.png"
        _draw_maps(table, hours, map_hours, map_png)
        progress.advance(task)
    theta, phi = table.angles_deg[index]
    record = {
        "command": command_line(args),
        "version": __version__,
        "site": {"latitude_deg": args.lat, "longitude_deg": args.lon},
        "day_of_year": args.day,
        "year": args.year,
        "turbidity": args.turbidity,
        "calibration": args.calibration,
        "albedo": args.albedo,
        "table": table.key,
        "hours": hours,
        "hour": args.hour,
        "map_hours": map_hours,
        "orientation": {"index": index, "theta_deg": theta, "phi_deg": phi},
        "illuminance_lux": {
            str(h): float(table.illuminance[index, k]) for k, h in enumerate(hours)
        },
        "figures": [plane_png.name, map_png.name],
    }
    record_json = out / "polar_plane.json"
    record_json.write_text(json.dumps(record, indent=2))
    print(f"wrote {plane_png}, {map_png} and {record_json}")
    return 0


def _draw_plane(table: OrientationTable, index: int, h: int, hour: float, path: Path) -> None:
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm
    from matplotlib.patches import Wedge

    n, m = table.rings, table.sectors
    lum = table.sector_luminance(index)[:, h, 1].reshape(n, m)
    ground = (table.sector_samples(index)[0][:, 0] < 0).reshape(n, m)
    theta, phi = table.angles_deg[index]
    positive = lum[lum > 0]
    lo = max(positive.min(), positive.max() * 1e-3) if positive.size else 1.0
    norm = LogNorm(vmin=lo, vmax=max(lo * 10, lum.max()))
    cmap = plt.get_cmap("inferno")
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.6), layout="constrained")
    # Left: the plane at unit height, true radii, inner part; right: the whole
    # plane with radius sqrt(F) (each ring of form factor 1/n has equal area).
    inner_radius = 3.0
    table_radii = _ring_radii(n)
    outer_true = np.append(table_radii, np.inf)[1:]
    for ax, radial, title in (
        (
            axes[0],
            lambda k: (float(table_radii[k]), float(np.minimum(outer_true[k], 1e9))),
            f"on the plane z = 1 (true radii, |r| <= {inner_radius:g})",
        ),
        (
            axes[1],
            lambda k: (float(np.sqrt(k / n)), float(np.sqrt((k + 1) / n))),
            "whole plane, radius sqrt(form factor)",
        ),
    ):
        for k in range(n):
            r0, r1 = radial(k)
            if ax is axes[0] and r0 > inner_radius:
                continue
            r1 = min(r1, inner_radius * 1.02) if ax is axes[0] else r1
            for s in range(m):
                a0, a1 = 360.0 * s / m, 360.0 * (s + 1) / m
                colour = "#6b5a3a" if ground[k, s] else cmap(norm(max(lum[k, s], lo)))
                ax.add_patch(
                    Wedge(
                        (0, 0),
                        r1,
                        a0,
                        a1,
                        width=r1 - r0,
                        facecolor=colour,
                        edgecolor="white",
                        linewidth=0.15,
                    )
                )
        lim = inner_radius if ax is axes[0] else 1.0
        ax.set_xlim(-lim * 1.05, lim * 1.05)
        ax.set_ylim(-lim * 1.05, lim * 1.05)
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("local x = t (sector angle 0)")
        ax.set_ylabel("local y = b")
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=axes, shrink=0.8, label="luminance of the sector [cd/m^2] (brown: ground)")
    e = table.illuminance[index, h]
    fig.suptitle(
        f"Polar plane {n} x {m} of orientation theta = {theta:.0f} deg, phi = {phi:.0f} deg, "
        f"solar hour {hour:g}: unoccluded illuminance {e:,.0f} lux",
        fontsize=11,
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _ring_radii(n: int) -> np.ndarray:
    """Inner radius of each ring on the unit plane."""
    k = np.arange(n, dtype=float)
    return np.sqrt(k / (n - k))


def _draw_maps(
    table: OrientationTable, hours: list[float], map_hours: list[float], path: Path
) -> None:
    import matplotlib.pyplot as plt

    rows, cols = 2 * table.stacks + 1, table.slices
    fig, axes = plt.subplots(
        1, len(map_hours), figsize=(4.2 * len(map_hours) + 1, 4.2), squeeze=False
    )
    ks = [next(k for k, x in enumerate(hours) if abs(x - h) < 1e-9) for h in map_hours]
    vmax = float(table.illuminance[:, ks].max())
    dt, dp = 90.0 / table.stacks, 360.0 / table.slices
    for ax, k, h in zip(axes[0], ks, map_hours, strict=True):
        grid = table.illuminance[:, k].reshape(rows, cols)
        im = ax.imshow(
            grid / 1000.0,
            origin="upper",
            aspect="auto",
            cmap="viridis",
            vmin=0,
            vmax=vmax / 1000.0,
            extent=(-dp / 2, 360 - dp / 2, 180 + dt / 2, -dt / 2),
        )
        ax.set_title(f"solar hour {h:g}")
        ax.set_xticks([0, 90, 180, 270], ["0 E", "90 N", "180 W", "270 S"])
        ax.set_xlabel("phi of the normal [deg]")
        if ax is axes[0][0]:
            ax.set_ylabel("theta of the normal from the zenith [deg]")
        ax.axhline(90, color="white", lw=0.6, ls="--")
    fig.colorbar(im, ax=axes[0].tolist(), label="unoccluded illuminance [klx]")
    fig.suptitle(
        f"Orientation table {rows} x {cols} orientations, plane {table.rings} x {table.sectors}: "
        "sky + ground-reflected light, sun excluded",
        fontsize=10,
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)
