"""``polarplane sky``: the sky of a place and day, hour by hour (paper §2.1).

For each hour it writes a fisheye image of the sky in true colour (sRGB, one
exposure for the whole day, so dawn is darker than noon) and a false-colour
luminance image with a scale bar [cd/m^2]; for the day, a plot of the zenith
luminance, the diffuse horizontal and the direct normal illuminance (the
model's own values and the calibrated ones), a CSV table of the same and a
JSON file saying what made them.

The fisheye is equidistant (radius proportional to the zenith angle; the rim is
the horizon) and seen from below, looking up: north at the top, east on the
LEFT, south at the bottom, west on the right.
"""

from __future__ import annotations

import argparse
import csv
import json
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from .. import __version__
from .._checks import check_hour_labels, days_in_year, hour_label, parse_hours
from ..colour import xyz_to_srgb
from ..errors import ParameterError
from ..sky import CalibratedSky, PreethamSky, calibrate, diffuse_horizontal_illuminance
from ..sun import DEFAULT_YEAR, MAX_YEAR, MIN_YEAR, Site, Sun, sun_position
from . import command_line

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = [
    "SkyDay",
    "add_hours_option",
    "add_parser",
    "add_year_option",
    "check_day",
    "check_turbidity",
    "check_year",
    "compute_sky_day",
    "day_exposure",
    "fisheye_directions",
    "fisheye_position",
    "parse_hours",
    "render_true_colour",
    "run",
    "run_sky_job",
    "site_from_options",
    "warn_if_dark",
    "write_sky_day",
]

_OPTIONS = {"latitude": "--lat", "longitude": "--lon", "elevation": "--elevation"}


def site_from_options(lat: float, lon: float, elevation: float = 0.0) -> Site:
    """The Site of the command-line options; a bad value raises ParameterError
    naming the option (``--lat``, ``--lon``, ``--elevation``) and the value."""
    try:
        return Site(lat, lon, elevation)
    except ParameterError as err:
        field, _, rest = str(err).partition(":")
        raise ParameterError(f"{_OPTIONS.get(field, field)}:{rest}") from None


def check_day(day: int, option: str = "--day", year: int | None = None) -> int:
    """The day of the year, in [1, 365] or [1, 366] in a leap ``year`` (None:
    the common year 2025, for commands without a ``--year``), or
    ParameterError naming ``option``."""
    if year is None:
        if not 1 <= int(day) <= 365:
            raise ParameterError(
                f"{option}: day of the year = {day} is outside [1, 365] (the common year 2025)"
            )
        return int(day)
    last = days_in_year(int(year))
    if not 1 <= int(day) <= last:
        leap = f"; {year} is not a leap year (--year)" if last == 365 and int(day) == 366 else ""
        raise ParameterError(f"{option}: day of the year = {day} is outside [1, {last}]{leap}")
    return int(day)


def add_hours_option(p: argparse.ArgumentParser, what: str = "local apparent solar times") -> None:
    """``--hours``: ``what`` they are [h], as :func:`parse_hours` reads them."""
    p.add_argument(
        "--hours",
        default="6-19",
        help=f"{what} [h]: a range 6-19 (every hour), 6-19/0.5 (a step [h]), "
        "a list 7,12,18, or both; sorted, repeats dropped (default 6-19)",
    )


def add_year_option(p: argparse.ArgumentParser) -> None:
    """``--year``: the calendar year of ``--day``."""
    p.add_argument(
        "--year",
        type=int,
        default=DEFAULT_YEAR,
        help=f"calendar year of the day (the sun's ephemeris; default {DEFAULT_YEAR})",
    )


def check_year(year: int, option: str = "--year") -> int:
    """The calendar year in the ephemeris' range, or ParameterError naming ``option``."""
    if not MIN_YEAR <= int(year) <= MAX_YEAR:
        raise ParameterError(f"{option}: {year} is outside [{MIN_YEAR}, {MAX_YEAR}]")
    return int(year)


def check_turbidity(turbidity: float, option: str = "--turbidity") -> float:
    """The Preetham turbidity, or ParameterError naming ``option`` and the range."""
    from ..sky.preetham import checked_turbidity

    return checked_turbidity(float(turbidity), str(turbidity), prefix=f"{option}: ")


def fisheye_directions(size: int) -> tuple[np.ndarray, np.ndarray]:
    """Directions of an equidistant fisheye image seen from below.

    Returns (directions (size, size, 3), inside (size, size) bool). North is at
    the top of the image, east on the left; the rim is the horizon.
    """
    c = (np.arange(size) + 0.5) / size * 2.0 - 1.0
    u, v = np.meshgrid(c, -c)  # u to the image's right, v up
    r = np.hypot(u, v)
    inside = r <= 1.0
    theta = np.minimum(r, 1.0) * (np.pi / 2.0)
    azimuth = np.arctan2(-u, v)  # east (azimuth 90) on the left
    st = np.sin(theta)
    d = np.stack([st * np.sin(azimuth), st * np.cos(azimuth), np.cos(theta)], axis=-1)
    return d, inside


def fisheye_position(zenith_deg: float, azimuth_deg: float) -> tuple[float, float]:
    """Image coordinates (u right, v up, in [-1, 1]) of a direction on the fisheye."""
    r = float(zenith_deg) / 90.0
    a = np.radians(float(azimuth_deg))
    return -r * float(np.sin(a)), r * float(np.cos(a))


@dataclass
class SkyDay:
    """Skies of one day at the requested hours, and a fine time series for plots."""

    site: Site
    day_of_year: int
    turbidity: float
    calibration: str
    hours: list[float]
    skies: list[CalibratedSky]
    series_hours: np.ndarray
    series: dict[str, np.ndarray]
    year: int = DEFAULT_YEAR


def _calibrated(sky: PreethamSky, site: Site, calibration: str) -> CalibratedSky:
    return calibrate(sky, site, calibration, n=48)


def warn_if_dark(suns: list[Sun] | Sun, site: Site, day_of_year: int, hours: list[float]) -> None:
    """A UserWarning when the sun is below the horizon at every one of ``hours``
    (a polar night): the commands' skies are then dark, every value 0."""
    if not any(bool(s.is_up) for s in suns):
        warnings.warn(
            f"the sun is below the horizon at every solar time given "
            f"({', '.join(f'{t:g}' for t in hours)} h) at latitude {site.latitude:g} "
            f"on day {day_of_year}: the sky is dark, every luminance and illuminance is 0",
            UserWarning,
            stacklevel=3,
        )


def compute_sky_day(
    site: Site,
    day_of_year: int,
    hours: list[float],
    turbidity: float,
    calibration: str,
    progress: Callable[[], None] | None = None,
    year: int = DEFAULT_YEAR,
) -> SkyDay:
    """The calibrated skies at ``hours`` and the day's series (every 0.25 h):
    sun zenith [deg], zenith luminance [cd/m^2], diffuse horizontal and direct
    normal illuminance [lux], model and calibrated; ``year`` the calendar
    year of ``day_of_year`` (the sun's ephemeris). A UserWarning says so when
    the sun is below the horizon at every hour (a polar night): the skies are
    then dark, every value 0."""
    suns = sun_position(site, day_of_year, hours, year=year)
    warn_if_dark(suns, site, day_of_year, hours)
    skies = []
    for sun in suns:
        skies.append(_calibrated(PreethamSky(sun, turbidity), site, calibration))
        if progress is not None:
            progress()
    lo, hi = min(hours), max(hours)
    fine = np.unique(np.concatenate([np.arange(lo, hi + 1e-9, 0.25), np.asarray(hours)]))
    names = ["sun_zenith_deg"] + [
        f"{quantity}_{which}"
        for quantity in ("zenith_luminance", "dhi", "dni")
        for which in ("model", "calibrated")
    ]
    series = {name: np.zeros(fine.size) for name in names}
    clear = "clearsky" if calibration == "none" else calibration
    for i, sun in enumerate(sun_position(site, day_of_year, fine, year=year)):
        model = PreethamSky(sun, turbidity)
        cal = calibrate(model, site, clear, n=32)
        series["sun_zenith_deg"][i] = sun.zenith_deg
        series["zenith_luminance_model"][i] = model.zenith_luminance
        series["zenith_luminance_calibrated"][i] = cal.zenith_luminance
        series["dhi_model"][i] = cal.model_dhi_lux
        series["dhi_calibrated"][i] = diffuse_horizontal_illuminance(cal, n=32)
        series["dni_model"][i] = model.sun_normal_illuminance
        series["dni_calibrated"][i] = cal.sun_normal_illuminance
    return SkyDay(site, day_of_year, turbidity, calibration, list(hours), skies, fine, series, year)


def _label_compass(ax: Axes, colour: str) -> None:
    for text, (x, y) in (("N", (0, 1.08)), ("S", (0, -1.08)), ("E", (-1.08, 0)), ("W", (1.08, 0))):
        ax.text(x, y, text, ha="center", va="center", color=colour, fontsize=9)


def render_true_colour(ax: Axes, sky: CalibratedSky, size: int, exposure: float) -> None:
    """Draw the sky's fisheye in display sRGB on a matplotlib axis (extent [-1, 1]^2)."""
    d, inside = fisheye_directions(size)
    rgb = xyz_to_srgb(sky.xyz(d.reshape(-1, 3)).reshape(size, size, 3), exposure)
    rgba = np.concatenate([rgb, inside[..., None].astype(float)], axis=-1)  # clear outside
    ax.imshow(rgba, extent=(-1, 1, -1, 1), interpolation="nearest")
    if sky.sun.is_up:
        u, v = fisheye_position(float(sky.sun.zenith_deg), float(sky.sun.azimuth_deg))
        ax.plot(u, v, "o", color="white", markersize=6, markeredgecolor="#ffd27f")


def _decorate(ax: Axes, title: str) -> None:
    ax.set_xlim(-1.18, 1.18)
    ax.set_ylim(-1.18, 1.18)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(title, fontsize=9)
    _label_compass(ax, "black")


def day_exposure(day: SkyDay, size: int = 64) -> float:
    """One exposure [m^2/cd] for the whole day: the brightest hour's median sky
    luminance maps to 0.25 of sRGB white (linear)."""
    d, inside = fisheye_directions(size)
    dirs = d[inside]
    medians = [float(np.median(s.luminance(dirs))) for s in day.skies]
    top = max(medians) if medians else 0.0
    return 0.25 / top if top > 0 else 1.0


def write_sky_day(
    day: SkyDay, out: Path, size: int, command: str = "", progress: Callable[[], None] | None = None
) -> list[Path]:
    """Write the day's images, plot, CSV and JSON into ``out``; returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    check_hour_labels("hours", day.hours)  # each names its images
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    exposure = day_exposure(day)
    d, inside = fisheye_directions(size)
    lum = [s.luminance(d.reshape(-1, 3)).reshape(size, size) for s in day.skies]
    positive = np.concatenate([m[inside & (m > 0)] for m in lum] + [np.array([])])
    vmax = float(positive.max()) if positive.size else 1.0
    vmin = max(float(np.percentile(positive, 1)) if positive.size else 0.1, vmax * 1e-3)
    cal_label = {"clearsky": "calibrated to pvlib clear sky", "none": "model's own values"}.get(
        day.calibration, "calibrated to user values"
    )
    inch = max(size, 160) / 100.0
    for h, sky, m in zip(day.hours, day.skies, lum, strict=True):
        base = f"day{day.day_of_year:03d}_{hour_label(h)}"
        title = (
            f"solar time {h:05.2f} h, day {day.day_of_year}, T={day.turbidity:g}\n"
            f"sun zenith {float(sky.sun.zenith_deg):.1f} deg, azimuth "
            f"{float(sky.sun.azimuth_deg):.1f} deg; {cal_label}"
        )
        fig, ax = plt.subplots(figsize=(inch + 0.4, inch + 0.9), dpi=100)
        render_true_colour(ax, sky, size, exposure)
        _decorate(ax, title)
        fig.text(
            0.5,
            0.02,
            "looking up: north top, east LEFT; one exposure all day",
            ha="center",
            fontsize=7,
        )
        path = out / f"{base}_rgb.png"
        fig.savefig(path, bbox_inches="tight", pad_inches=0.05)
        plt.close(fig)
        written.append(path)

        fig, ax = plt.subplots(figsize=(inch + 1.6, inch + 0.9), dpi=100)
        shown = np.ma.masked_where(~inside | (m <= 0), m)
        im = ax.imshow(
            shown,
            extent=(-1, 1, -1, 1),
            norm=LogNorm(vmin=vmin, vmax=vmax),
            cmap="inferno",
            interpolation="nearest",
        )
        _decorate(ax, title)
        cb = fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
        cb.set_label("luminance [cd/m^2]", fontsize=8)
        if sky.sun.is_up:
            u, v = fisheye_position(float(sky.sun.zenith_deg), float(sky.sun.azimuth_deg))
            ax.plot(u, v, "+", color="cyan", markersize=8)
        fig.text(0.45, 0.02, "looking up: north top, east LEFT", ha="center", fontsize=7)
        path = out / f"{base}_luminance.png"
        fig.savefig(path, bbox_inches="tight", pad_inches=0.05)
        plt.close(fig)
        written.append(path)
        if progress is not None:
            progress()

    written.append(_plot_day(day, out, plt))
    written.append(_write_table(day, out))
    info = {
        "made_by": f"polarplane {__version__}",
        "command": command,
        "site": {
            "latitude_deg": day.site.latitude,
            "longitude_deg": day.site.longitude,
            "elevation_m": day.site.elevation,
        },
        "day_of_year": day.day_of_year,
        "year": day.year,
        "solar_hours": day.hours,
        "turbidity": day.turbidity,
        "sky_model": "Preetham, Shirley & Smits 1999",
        "calibration": day.calibration,
        "exposure_m2_per_cd": exposure,
        "fisheye": "equidistant, seen from below: north top, east left, rim = horizon",
        "image_size_px": size,
    }
    path = out / "sky_info.json"
    path.write_text(json.dumps(info, indent=2) + "\n")
    written.append(path)
    return written


def _plot_day(day: SkyDay, out: Path, plt: ModuleType) -> Path:
    t = day.series_hours
    s = day.series
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6.5), sharex=True, dpi=100)
    a1.plot(t, s["zenith_luminance_model"] / 1000, label="Preetham model", color="C0")
    a1.plot(
        t,
        s["zenith_luminance_calibrated"] / 1000,
        "--",
        label="calibrated (pvlib clear sky)",
        color="C0",
    )
    a1.set_ylabel("zenith luminance [kcd/m^2]")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    a2.plot(t, s["dhi_model"] / 1000, color="C1", label="diffuse horizontal, model")
    a2.plot(t, s["dhi_calibrated"] / 1000, "--", color="C1", label="diffuse horizontal, calibrated")
    a2.plot(t, s["dni_model"] / 1000, color="C2", label="direct normal, model")
    a2.plot(t, s["dni_calibrated"] / 1000, "--", color="C2", label="direct normal, calibrated")
    a2.set_ylabel("illuminance [klx]")
    a2.set_xlabel("local apparent solar time [h]")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3)
    fig.suptitle(
        f"Preetham sky at {_latlon(day.site)}, day {day.day_of_year}, T={day.turbidity:g}",
        fontsize=10,
    )
    fig.tight_layout()
    path = out / f"day{day.day_of_year:03d}_sky_over_day.png"
    fig.savefig(path, bbox_inches="tight", pad_inches=0.05)
    plt.close(fig)
    return path


def _latlon(site: Site) -> str:
    ns = "N" if site.latitude >= 0 else "S"
    ew = "E" if site.longitude >= 0 else "W"
    return f"{abs(site.latitude):.4f} {ns}, {abs(site.longitude):.4f} {ew}"


def _write_table(day: SkyDay, out: Path) -> Path:
    path = out / f"day{day.day_of_year:03d}_sky_hours.csv"
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(
            [
                "solar_time_h",
                "sun_zenith_deg",
                "sun_azimuth_deg",
                "zenith_luminance_model_cd_m2",
                "zenith_luminance_cd_m2",
                "dhi_model_lux",
                "dhi_target_lux",
                "dni_model_lux",
                "dni_lux",
                "sky_scale",
                "sun_scale",
                "sun_x",
                "sun_y",
            ]
        )
        for h, sky in zip(day.hours, day.skies, strict=True):
            x, y = sky.sun_chromaticity
            w.writerow(
                [
                    f"{h:g}",
                    f"{float(sky.sun.zenith_deg):.4f}",
                    f"{float(sky.sun.azimuth_deg):.4f}",
                    f"{sky.model.zenith_luminance:.1f}",
                    f"{sky.zenith_luminance:.1f}",
                    f"{sky.model_dhi_lux:.1f}",
                    f"{sky.target_dhi_lux:.1f}",
                    f"{sky.model.sun_normal_illuminance:.1f}",
                    f"{sky.sun_normal_illuminance:.1f}",
                    f"{sky.sky_scale:.5f}",
                    f"{sky.sun_scale:.5f}",
                    f"{x:.5f}",
                    f"{y:.5f}",
                ]
            )
    return path


def run_sky_job(
    site: Site,
    day_of_year: int,
    hours: list[float],
    turbidity: float,
    calibration: str,
    size: int,
    out: Path,
    command: str = "",
    quiet: bool = False,
    year: int = DEFAULT_YEAR,
) -> list[Path]:
    """Compute and write the sky of a day (of ``year``), with a rich progress
    bar (none when ``quiet``); returns the paths."""
    from rich.console import Console
    from rich.progress import Progress

    console = Console(stderr=True, quiet=quiet)
    with Progress(console=console, transient=False) as bar:
        task = bar.add_task("skies", total=len(hours))
        day = compute_sky_day(
            site,
            day_of_year,
            hours,
            turbidity,
            calibration,
            progress=lambda: bar.advance(task),
            year=year,
        )
        task2 = bar.add_task("images", total=len(hours))
        paths = write_sky_day(day, out, size, command, progress=lambda: bar.advance(task2))
    from rich.markup import escape

    console.print(f"wrote {len(paths)} files to {escape(str(out))}")
    return paths


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``polarplane sky``."""
    p = subparsers.add_parser(
        "sky",
        help="fisheye images of the sky and its illuminance over a day",
        description="\n\n".join(__doc__.split("\n\n")[1:3]) if __doc__ else None,
    )
    p.add_argument("--lat", type=float, required=True, help="latitude [deg], north positive")
    p.add_argument("--lon", type=float, required=True, help="longitude [deg], east positive")
    p.add_argument("--elevation", type=float, default=0.0, help="site elevation [m] (default 0)")
    p.add_argument(
        "--day", type=int, required=True, help="day of the year [1-365, 366 in a leap year]"
    )
    add_year_option(p)
    add_hours_option(p)
    p.add_argument(
        "--turbidity",
        type=float,
        default=3.0,
        help="Preetham atmospheric turbidity T [-], 1.7-10 (default 3)",
    )
    p.add_argument(
        "--calibration",
        choices=("clearsky", "none"),
        default="clearsky",
        help="scale sky and sun to pvlib's clear-sky diffuse horizontal and direct normal "
        "illuminance [lux] (clearsky, default) or keep the model's own values (none)",
    )
    p.add_argument("--size", type=int, default=320, help="fisheye diameter [px] (default 320)")
    p.add_argument(
        "-o",
        "--out",
        type=Path,
        default=Path("out/sky"),
        help="output folder (default out/sky)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run ``polarplane sky``."""
    if not 16 <= args.size <= 4096:
        raise ParameterError(f"--size = {args.size} px is outside [16, 4096] px")
    site = site_from_options(args.lat, args.lon, args.elevation)
    check_day(args.day, year=check_year(args.year))
    check_turbidity(args.turbidity)
    hours = parse_hours(args.hours)
    check_hour_labels("hours", hours)
    run_sky_job(
        site,
        args.day,
        hours,
        args.turbidity,
        args.calibration,
        args.size,
        args.out,
        command=command_line(args),
        year=args.year,
    )
    return 0
