"""``polarplane light``: light every leaf of a tree over a day and write the table.

    polarplane light --preset paper --method polar_plane --hours 6-19 -o leaves.parquet
    polarplane light --preset paper --hours 7,12,18 --compare
    polarplane light --preset paper --orchard 3x3 --spacing 5 --level 1 -o orchard.parquet
    polarplane light --preset paper --hours 6-19/0.5 --daily daily.csv
    polarplane light --preset paper --days 80-262/7 --hours 5-20/0.5 --daily season.csv

Builds the scene (site, day of --year, hours, Preetham sky calibrated to
pvlib's clear sky), lights both faces of every leaf with the chosen
visibility method and writes one row per leaf and hour (.parquet, or .csv,
compressed as .csv.gz and the like): the leaf's position, normal, area and
sky view factor, and its sky, sun and ground-reflected illuminance [lux] on
each face and PAR [umol m^-2 s^-1]; ``--daily`` also one row per leaf over
the day (daily light integrals [mol m^-2 d^-1], hours of direct sun), and
``--ground-daily`` one row per vertex of the ground mesh round the plant
(the light under it: its DLI, that as a share of open ground's, hours of
sun, sky view factor).
Prints a summary: mean illuminance per hour (both faces summed) and the
leaves' silhouette to total area ratio
(STAR: their sunlit area projected towards the sun over their area), the
leaves' daily light integral (both faces, leaf-area weighted, against open
ground's) [mol m^-2 d^-1], mean sky view factor and the time taken.

``--orchard ROWSxCOLUMNS`` lights a block of such trees (seeds seed, seed +
1, ..., each turned at random, or with ``--identical`` one plant unturned,
``--spacing`` metres apart, rows towards ``--row-azimuth``; pp.orchard), so
every leaf is shaded by the neighbouring trees too; the table's ``tree``
column tells them apart and the summary gives each tree's figures and where
its crown stands. ``--level`` thins the plant (each tree) first.

The ground is a perturbed square mesh round the origin, by default 4 crown
widths at 0.5 m cells (for an orchard, its trees and 1.5 crown widths
round them); its vertices are receivers too, lit for ``--ground-daily``
and seen by the leaves above them, so a wide ground costs time:
``--ground-extent`` and ``--ground-resolution`` [m] choose it.

``--days`` lights the plant on several days of the year instead of one (a
season: a range 80-262/7 every 7 days, or a list 172,355), each day its own
sun and calibrated sky over the same solar hours, the occlusion masks
computed on the first day and reused (they do not depend on the sky); the
tables gain a ``day_of_year`` column (one row per leaf and day in
``--daily``, per leaf, day and hour in ``-o``), and the summary gives each
day's daily light integral of the leaves against open ground's. Without
``-o`` or ``--daily`` it writes ``daily.parquet`` (``leaves.parquet`` for a
single hour, which integrates to no day).

``--compare`` runs every method and prints their times and their per-leaf
error of front sky illuminance against ``raycast`` (the reference), over the
leaves whose centre is outside every branch (as docs/accuracy.md; every leaf
with ``--no-branches``). Each method pays for its own masks; a table asked
for as well (``-o``, ``--daily``, ``--ground-daily``) is then lit with the
ground, taking the comparison's ``polar_plane`` masks for its leaves.
"""

from __future__ import annotations

import argparse
import time
import warnings
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import days_in_year, number, parse_days, writable
from .._csv import write_csv
from .._progress import progress_calls
from ..errors import ParameterError
from ..illuminate import (
    DEFAULT_MASK_SAMPLES,
    DEFAULT_RINGS,
    DEFAULT_SECTORS,
    MAX_MASK_SAMPLES,
    MAX_RAYCAST_STRATA,
    MAX_SUN_DISC,
    METHODS,
    Illumination,
    illuminate,
    leaves_inside_branches,
    relative_errors,
    table_extension,
)
from ..mesh_io import FORMATS
from ..plant import MAX_ORCHARD_TREES, Plant, presets
from ..scene import DEFAULT_GROUND_RESOLUTION, Scene, default_ground
from .sky import (
    add_hours_option,
    add_year_option,
    check_day,
    check_turbidity,
    check_year,
    parse_hours,
    site_from_options,
)

__all__ = [
    "PARAMETER_OPTIONS",
    "add_parser",
    "add_plane_options",
    "add_plant_options",
    "check_plant_options",
    "compare_methods",
    "plant_from_options",
    "run",
    "table_kind",
    "text_bar",
]

#: The library's parameter names that errors may start with, as this
#: command's options (the others share their option's name).
PARAMETER_OPTIONS = {
    "ground_albedo": "--albedo",
    "solar_times": "--hours",
    "extent": "--ground-extent",
    "resolution": "--ground-resolution",
}
#: The day of the year lit without ``--day`` or ``--days`` (24 June in 2025).
DEFAULT_DAY = 175


def table_kind(path: Path) -> str | None:
    """By ``path``'s extension: "parquet", "csv" (which may be compressed,
    ``.csv.gz`` and pandas' others) or None for any other."""
    ext, compressed = table_extension(path)
    if ext == ".parquet" and not compressed:
        return "parquet"
    return "csv" if ext == ".csv" else None


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``polarplane light``."""
    p = subparsers.add_parser(
        "light",
        help="light every leaf of a tree over a day with a visibility method; write the table",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_plant_options(p)
    p.add_argument(
        "--method",
        choices=METHODS,
        default="polar_plane",
        help="visibility method (default polar_plane; docs/visibility.md)",
    )
    p.add_argument(
        "--lat", type=float, default=39.28583, help="latitude [deg] (default 39.28583, Valencia)"
    )
    p.add_argument(
        "--lon",
        type=float,
        default=-0.26917,
        help="longitude [deg], east positive (default -0.26917, Valencia)",
    )
    p.add_argument(
        "--elevation",
        type=float,
        default=0.0,
        help="site elevation [m] (default 0): pvlib's clear sky that calibrates the sky",
    )
    when = p.add_mutually_exclusive_group()
    when.add_argument(
        "--day",
        type=int,
        default=None,
        help=f"day of the year [1-365, 366 in a leap year] (default {DEFAULT_DAY})",
    )
    when.add_argument(
        "--days",
        default=None,
        help="several days of the year, a season: a range 80-264 (every day), 80-262/7 "
        "(a step in days), a list 172,355, or both; masks computed once; tables per leaf "
        "and day (default daily.parquet)",
    )
    add_year_option(p)
    add_hours_option(p)
    p.add_argument(
        "--turbidity", type=float, default=3.0, help="Preetham turbidity T [-] (default 3)"
    )
    p.add_argument("--albedo", type=float, default=0.2, help="ground reflectance [-] (default 0.2)")
    p.add_argument(
        "--ground-extent",
        type=float,
        metavar="M",
        help="side of the square ground mesh round the origin [m] (default: 4 crown widths, "
        "at least 10 m, wide enough to hold every leaf with a crown's width to spare; an "
        "orchard's trees and 1.5 crown widths round them)",
    )
    p.add_argument(
        "--ground-resolution",
        type=float,
        metavar="M",
        default=DEFAULT_GROUND_RESOLUTION,
        help=f"side of a ground cell [m] (default {DEFAULT_GROUND_RESOLUTION:g}); the ground's "
        "vertices are receivers too, so a wide ground costs time",
    )
    p.add_argument(
        "--calibration",
        choices=("clearsky", "none"),
        default="clearsky",
        help="scale the sky to pvlib's clear sky (default) or keep the model's values",
    )
    add_plane_options(p)
    p.add_argument(
        "--mask-samples",
        type=int,
        default=DEFAULT_MASK_SAMPLES,
        help=f"polar_plane occlusion rays per sector along each axis, 1 to {MAX_MASK_SAMPLES} "
        f"(default {DEFAULT_MASK_SAMPLES}; 1 is the paper's one ray per sector, k gives "
        "k x k sub-sector rays)",
    )
    p.add_argument(
        "--sun-disc",
        type=int,
        default=1,
        metavar="K",
        help=f"shadow rays towards K points of the sun's 16' disc, limb-darkened, so "
        f"penumbras get their share, 1 to {MAX_SUN_DISC} (default 1: a point sun, as "
        "the paper; K times the shadow rays)",
    )
    p.add_argument(
        "--raycast-samples",
        default="128x256",
        help="strata per leaf of the raycast reference, THETAxPHI (default 128x256: "
        "0.4 %% mean noise per leaf; 64x128 is 4x cheaper at 1 %%)",
    )
    p.add_argument(
        "--compare",
        action="store_true",
        help="run every method; print times and errors against raycast",
    )
    p.add_argument(
        "-o",
        "--output",
        type=Path,
        default=None,
        help="table to write, .parquet or .csv (.csv.gz and other compressions too); "
        "missing folders are made "
        "(default leaves.parquet; none with --compare)",
    )
    p.add_argument(
        "--daily",
        type=Path,
        default=None,
        help="also write one row per leaf over the day (daily light integrals [mol m^-2 d^-1], "
        "hours of direct sun [h], sky view factors): .parquet, .csv or .csv.gz",
    )
    p.add_argument(
        "--ground-daily",
        type=Path,
        default=None,
        help="also write one row per ground vertex over the day, the light under and round "
        "the plant: DLI [mol m^-2 d^-1], its share of open ground's, hours of direct sun [h], "
        "sky view factor (per day with --days): .parquet, .csv or .csv.gz",
    )
    p.set_defaults(run=run)
    return p


def add_plant_options(p: argparse.ArgumentParser) -> None:
    """The plant's options, shared by ``light`` and ``gaps``: its source
    (``--preset``, ``--mesh``, ``--grammar``), ``--seed``, an ``--orchard``
    block of it, ``--level`` and ``--no-branches``; read back by
    :func:`plant_from_options`."""
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--preset", default="paper", help=f"preset tree: {', '.join(presets())} (default paper)"
    )
    src.add_argument("--mesh", type=Path, help="a plant mesh (.obj .ply .glb, metres, z up)")
    src.add_argument("--grammar", type=Path, help="an L-system file (.lsys, docs/lsystem.md)")
    p.add_argument("--seed", type=int, default=1, help="L-system seed (default 1)")
    p.add_argument(
        "--orchard",
        default=None,
        metavar="ROWSxCOLUMNS",
        help="a block of ROWS x COLUMNS such trees (e.g. 3x3), each shading the others",
    )
    p.add_argument(
        "--spacing",
        default=None,
        metavar="U[,V]",
        help="--orchard: distance between trees [m] within a row and between rows (default 5)",
    )
    p.add_argument(
        "--row-azimuth",
        type=float,
        default=None,
        help="--orchard: compass direction of the rows [deg from north] (default 90, east-west)",
    )
    p.add_argument(
        "--identical",
        action="store_true",
        help="--orchard: every tree the same plant (--seed), unturned, so trees differ only "
        "by where they stand (default: tree t grown from seed + t and turned at random)",
    )
    p.add_argument(
        "--level",
        type=int,
        default=0,
        help="level of detail of the plant (each tree of an orchard), 0 to 16 (default 0)",
    )
    p.add_argument(
        "--no-branches", action="store_true", help="branches do not occlude (as in the paper)"
    )


def add_plane_options(p: argparse.ArgumentParser) -> None:
    """``--rings`` and ``--sectors``, the polar plane of ``light`` and ``gaps``."""
    p.add_argument(
        "--rings",
        type=int,
        default=DEFAULT_RINGS,
        help=f"polar-plane rings n (default {DEFAULT_RINGS})",
    )
    p.add_argument(
        "--sectors",
        type=int,
        default=DEFAULT_SECTORS,
        help=f"sectors per ring m (default {DEFAULT_SECTORS})",
    )


def check_plant_options(args: argparse.Namespace) -> tuple[int, int, tuple[float, ...]] | None:
    """:func:`add_plant_options`' options checked before any work (ParameterError
    naming the option for a bad value or a missing file); returns the
    ``--orchard`` block for :func:`plant_from_options` (None without)."""
    block = _orchard_size(args)
    for option, path in (("--grammar", args.grammar), ("--mesh", args.mesh)):
        if path is not None and not Path(path).is_file():
            raise ParameterError(f"{option}: cannot read {str(path)!r}: no such file")
    if args.mesh is not None and Path(args.mesh).suffix.lower() not in FORMATS:
        raise ParameterError(
            f"--mesh: {str(args.mesh)!r} is not one of {', '.join(FORMATS)} (by its extension)"
        )
    return block


def text_bar(done: float, width: int = 30) -> str:
    """A text progress bar of ``width`` cells, ``done`` in [0, 1] of them full."""
    full = round(max(0.0, min(1.0, done)) * width)
    return "━" * full + "─" * (width - full)


def _pair(option: str, value: str, form: str) -> tuple[int, int]:
    """Two whole numbers written ``AxB`` (``form`` names them, e.g. ``ROWSxCOLUMNS
    such as 3x3``), or ParameterError naming ``option``."""
    try:
        a, b = (int(x) for x in str(value).lower().split("x"))
    except ValueError:
        raise ParameterError(f"{option}: must be {form}, got {value!r}") from None
    return a, b


def _orchard_size(args: argparse.Namespace) -> tuple[int, int, tuple[float, ...]] | None:
    """``--orchard`` and ``--spacing`` parsed: rows, columns, spacing [m]; None without."""
    if isinstance(args.level, bool) or not 0 <= args.level <= 16:
        raise ParameterError(f"--level: must be a whole number in [0, 16], got {args.level}")
    if args.orchard is None:
        for name, value in (("--spacing", args.spacing), ("--row-azimuth", args.row_azimuth)):
            if value is not None:
                raise ParameterError(f"{name}: only with --orchard, got {value}")
        if args.identical:
            raise ParameterError("--identical: only with --orchard")
        return None
    rows, columns = _pair("--orchard", args.orchard, "ROWSxCOLUMNS such as 3x3")
    try:
        spacing = tuple(float(x) for x in str(args.spacing or "5").split(","))
    except ValueError:
        spacing = ()
    if len(spacing) not in (1, 2) or not all(np.isfinite(x) and x > 0 for x in spacing):
        raise ParameterError(
            f"--spacing: must be U or U,V in metres > 0 (within a row, between rows), "
            f"got {args.spacing!r}"
        )
    if rows < 1 or columns < 1 or rows * columns > MAX_ORCHARD_TREES:
        raise ParameterError(
            f"--orchard: rows and columns >= 1, at most {MAX_ORCHARD_TREES} trees, "
            f"got {args.orchard}"
        )
    return rows, columns, spacing


def plant_from_options(
    args: argparse.Namespace, block: tuple[int, int, tuple[float, ...]] | None
) -> Plant:
    """The plant the options name, as a scene file's ``[plant]`` would build it;
    ``block`` from :func:`check_plant_options`."""
    from ..report import plant_of
    from ..scene_file import PlantSpec

    given = args.mesh is not None or args.grammar is not None
    spec = PlantSpec(
        preset=None if given else args.preset,
        grammar=None if args.grammar is None else Path(args.grammar),
        mesh=None if args.mesh is None else Path(args.mesh),
        seed=args.seed,
        level=args.level,
    )
    if block is not None:
        rows, columns, spacing = block
        azimuth = 90.0 if args.row_azimuth is None else args.row_azimuth
        spec = replace(
            spec,
            orchard=(rows, columns),
            spacing=(spacing[0], spacing[-1]),
            row_azimuth=azimuth,
            identical=args.identical,
        )
    with warnings.catch_warnings():
        if args.no_branches:  # the wood a loaded file loses would not occlude anyway
            warnings.filterwarnings("ignore", message=r".*'branches' object is not read")
        plant: Plant = plant_of(spec)
    return plant


def compare_methods(
    scene: Scene, say: Any = None, keep_masks: bool = False, **kw: Any
) -> dict[str, dict[str, float]]:
    """Every method on ``scene``: seconds and errors of the front sky
    illuminance against raycast, over the leaves whose centre is outside
    every branch (``leaves_inside_branches``; their count is ``"left_out"``;
    all leaves with ``branches=False``, the wood not occluding).
    ``say(message)`` hears each method's stages, prefixed with the method,
    and, if it has a parameter ``done``, their shares as ``illuminate``'s
    ``progress`` does. Each method pays for its own masks; with
    ``keep_masks`` polar_plane's are also kept on the plant for a later call
    with the same settings (``light --compare -o``, which lights the chosen
    method with the ground afterwards; masks the plant held already would
    then be reused, so its time would not compare)."""
    out: dict[str, dict[str, float]] = {}
    lights: dict[str, Illumination] = {}
    shares = say is not None and progress_calls(say)[1] is not None
    for m in ("raycast", *[x for x in METHODS if x != "raycast"]):

        def stage(msg: str, m: str = m) -> None:
            say(f"method {m}: {msg}")

        def stage_share(msg: str, done: float | None = None, m: str = m) -> None:
            say(f"method {m}: {msg}", done=done)

        if say:
            say(f"method {m}")
        t0 = time.perf_counter()
        # Each method pays for its own masks, so the times compare.
        progress = (stage_share if shares else stage) if say else None
        kept = keep_masks and m == "polar_plane"
        lights[m] = illuminate(scene, m, ground=False, reuse_masks=kept, progress=progress, **kw)
        out[m] = {"seconds": time.perf_counter() - t0}
    # A leaf inside a branch has its reference inside the wood, unless the wood
    # does not occlude (branches=False): then every leaf counts.
    if kw.get("branches", True):
        keep = ~leaves_inside_branches(scene.plant)
    else:
        keep = np.ones(len(scene.plant), dtype=bool)
    ref = lights["raycast"].sky_illuminance[keep]
    for m, light in lights.items():
        out[m].update(relative_errors(light.sky_illuminance[keep], ref))
        out[m]["left_out"] = float(np.count_nonzero(~keep))
    return out


def run(args: argparse.Namespace) -> int:
    """Run ``polarplane light``."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    console = Console()
    n_theta, n_phi = _pair("--raycast-samples", args.raycast_samples, "THETAxPHI such as 128x256")
    if not (1 <= n_theta <= MAX_RAYCAST_STRATA and 1 <= n_phi <= MAX_RAYCAST_STRATA):
        raise ParameterError(
            f"--raycast-samples: each must be in [1, {MAX_RAYCAST_STRATA}], "
            f"got {args.raycast_samples}"
        )
    # Refused here, before any work, naming the option and the value.
    site = site_from_options(args.lat, args.lon, args.elevation)
    year = check_year(args.year)
    days: list[int] | None = None
    if args.days is not None:
        if args.compare:
            raise ParameterError("--days: --compare compares the methods on one day; give --day")
        days = parse_days(args.days, days_in_year(year))
        day = days[0]
    else:
        day = check_day(DEFAULT_DAY if args.day is None else args.day, year=year)
    check_turbidity(args.turbidity)
    hours = parse_hours(args.hours)
    block = check_plant_options(args)
    number("--ground-resolution", args.ground_resolution, 0.0, unit="m", above=True)
    if args.ground_extent is not None:
        number("--ground-extent", args.ground_extent, 0.0, unit="m", above=True)
    out = None
    if days is not None and args.output is None and args.daily is None and not args.ground_daily:
        if len(hours) >= 2:
            args.daily = writable("--daily", Path("daily.parquet"))
        else:  # one hour integrates to no day: the hourly table, per day
            args.output = writable("--output", Path("leaves.parquet"))
    if args.output is not None or not (args.compare or days is not None):
        # (A given -o is checked with the other commands' outputs, in cli.py.)
        out = args.output or writable("--output", Path("leaves.parquet"))
        if table_kind(out) is None:
            raise ParameterError(
                f"--output: must end in .parquet, .csv or .csv.gz, got {str(out)!r}"
            )
    # The day's tables: a table's name, two hours or more, a file of their own.
    taken = [(out, "-o")]
    for option, path in (("--daily", args.daily), ("--ground-daily", args.ground_daily)):
        if path is None:
            continue
        if table_kind(path) is None:
            raise ParameterError(
                f"{option}: must end in .parquet, .csv or .csv.gz, got {str(path)!r}"
            )
        if len(hours) < 2:
            raise ParameterError(f"{option}: needs two hours or more to integrate, got {hours}")
        for other, name in taken:
            if other is not None and path.resolve() == other.resolve():
                raise ParameterError(
                    f"{option}: {str(path)!r} is the {name} table too; name another"
                )
        taken.append((path, option))
    t0 = time.perf_counter()
    with console.status("growing the plant") as status:
        plant = plant_from_options(args, block)
        if len(plant) == 0:
            raise ParameterError(
                f"the plant has no leaves to light ({len(plant.branch_ids)} branch segment(s), "
                "no leaf modules); its branches' shade on the ground is in the library: "
                "pp.illuminate(scene).ground_dataframe()"
            )

        def scene_on(d: int, ground: Any = None) -> Scene:
            """The options' scene on day ``d`` (on ``ground``, default its own)."""
            return Scene(
                site,
                plant,
                d,
                hours,
                year=args.year,
                turbidity=args.turbidity,
                ground_albedo=args.albedo,
                sky_calibration=args.calibration,
                ground=ground,
            )

        # The ground of the options (the scene's default without them).
        ground = default_ground(plant, args.ground_resolution, args.ground_extent)
        scene = scene_on(day, ground)
        status.update("sky of each hour")
        t_sky = time.perf_counter()
        _ = scene.skies, scene.open_ground_xyz
        # The plant and the skies (the first use of the sun imports pvlib).
        setup = {"plant": t_sky - t0, "skies": time.perf_counter() - t_sky}

        log = Console(stderr=True)

        def say(msg: str, done: float | None = None) -> None:
            # The spinner (with a bar through the long stages) shows only in a
            # terminal; elsewhere (a log, a pipe) each stage is a line on
            # stderr, so a long run is never silent.
            if done is not None:
                status.update(f"{msg} {text_bar(done)} {100 * done:3.0f} %")
                return
            status.update(msg)
            if not console.is_terminal:
                log.print(f"{time.perf_counter() - t0:7.1f} s  {msg}", highlight=False)

        kw = {
            "rings": args.rings,
            "sectors": args.sectors,
            "mask_samples": args.mask_samples,
            "branches": not args.no_branches,
            "raycast_samples": (n_theta, n_phi),
            "sun_disc": args.sun_disc,
        }
        if args.compare:
            # The plant is new: its polar_plane masks are this run's, kept
            # for the tables lit after the comparison.
            later = out is not None or args.daily is not None or args.ground_daily is not None
            keep = later and args.method == "polar_plane"
            result = compare_methods(scene, say=say, keep_masks=keep, **kw)
            table = Table(
                title=f"{len(plant)} leaves, {len(hours)} hours: per-leaf error of the front "
                "sky illuminance against raycast"
            )
            for col in ("method", "time [s]", "mean |err|", "p95 |err|", "bias"):
                table.add_column(escape(col), justify="right")
            for m, r in result.items():
                table.add_row(
                    m,
                    f"{r['seconds']:.2f}",
                    f"{100 * r['mean']:.2f} %",
                    f"{100 * r['p95']:.2f} %",
                    f"{100 * r['bias']:+.2f} %",
                )
            console.print(table)
            left_out = int(next(iter(result.values()))["left_out"])
            if left_out:
                console.print(
                    f"({left_out} leaves with their centre inside a branch left out: "
                    "their reference is inside the wood)"
                )
            if out is None and args.daily is None and args.ground_daily is None:
                return 0
        if days is not None:
            return _season(console, scene, scene_on, days, args, kw, say, (out, t0, setup))
        light = illuminate(scene, args.method, progress=say, **kw)
    t_out = time.perf_counter()
    wrote = []
    for path, kind in ((out, "leaves"), (args.daily, "daily"), (args.ground_daily, "ground_daily")):
        if path is not None:
            (light.to_parquet if table_kind(path) == "parquet" else light.to_csv)(path, kind)
            wrote.append(str(path))
    stages = {**setup, **light.seconds, "export": time.perf_counter() - t_out}
    table = Table(
        title=f"{args.method}: {len(plant)} leaves, mean over leaves of both faces summed "
        "(a leaf's front is only its vertex order); STAR of all leaves (area weighted)"
    )
    cols = ("solar time [h]", "sky [lux]", "sun [lux]", "ground [lux]", "PAR [umol/m2/s]", "STAR")
    for col in cols:
        table.add_column(escape(col), justify="right")
    par = light.par_umol("total").mean(axis=0)
    star = light.star(per_tree=False)
    sky = (light.sky_illuminance + light.back_sky_illuminance).mean(axis=0)
    sun = (light.sun_illuminance + light.back_sun_illuminance).mean(axis=0)
    ground = (light.ground_illuminance + light.back_ground_illuminance).mean(axis=0)
    for h, t in enumerate(scene.solar_times):
        table.add_row(
            f"{t:g}",
            f"{sky[h]:.0f}",
            f"{sun[h]:.0f}",
            f"{ground[h]:.0f}",
            f"{par[h]:.0f}",
            f"{star[h]:.3f}",
        )
    console.print(table)
    if scene.hours >= 2:
        # Area-weighted, as a canopy's interception is.
        area = plant.leaf_areas
        dli = light.daily_integral("total", "par")
        console.print(
            f"daily light integral, both faces, leaf-area weighted: "
            f"{float(np.average(dli, weights=area)):.1f} mol m^-2 d^-1 over "
            f"{scene.solar_times[0]:g}-{scene.solar_times[-1]:g} h "
            f"(open ground {light.open_daily_integral('par'):.1f})"
        )
    if args.ground_daily is not None:
        # Not the vertices that see no sky, inside the trunk's cone (the wood
        # covers their hemisphere: docs/illumination.md), as the demo's map.
        day = light.ground_daily_dataframe()
        seen = day["sky_view_factor"].to_numpy() > 0
        share = day["open_share"].to_numpy()[seen]
        wood = int(np.count_nonzero(~seen))
        left = f" ({wood} seeing no sky, as under the trunk, left out)" if wood else ""
        if len(share):
            console.print(
                f"ground: {len(share)} vertices get {np.min(share):.2f} to "
                f"{np.max(share):.2f} of open ground's daily light; "
                f"{int(np.sum(share < 0.5))} under half{left}"
            )
        else:
            console.print(f"ground: no vertex sees the sky{left}")
    if plant.trees > 1:
        _print_trees(console, light)
    console.print(
        f"mean sky view factor {light.sky_view_factor.mean():.3f} (front faces), "
        f"{light.back_sky_view_factor.mean():.3f} (back faces); "
        f"{time.perf_counter() - t0:.2f} s in all "
        f"({', '.join(f'{k} {v:.2f} s' for k, v in stages.items())}); "
        f"wrote {escape(' and '.join(wrote))}"
    )
    return 0


def _season(
    console: Any,
    first: Scene,
    scene_on: Callable[[int, Any], Scene],
    days: list[int],
    args: argparse.Namespace,
    kw: dict[str, Any],
    say: Any,
    run_state: tuple[Path | None, float, dict[str, float]],
) -> int:
    """``polarplane light --days``: ``first`` (the scene of ``days[0]``) and
    ``scene_on(day, first.ground)`` on each later day, lit with the masks of
    the first (the same ground, so the ground's masks too); the
    tables with a ``day_of_year`` column; a summary row per day."""
    import pandas as pd
    from rich.markup import escape
    from rich.table import Table

    out, t0, setup = run_state
    plant = first.plant
    area = plant.leaf_areas
    hourly: list[Any] = []
    daily: list[Any] = []
    ground_daily: list[Any] = []
    rows: list[tuple[int, str, float, float, float]] = []
    seconds: dict[str, float] = dict(setup)
    for i, day in enumerate(days):
        scene = first if i == 0 else scene_on(day, first.ground)

        def stage(msg: str, done: float | None = None, day: int = day, i: int = i) -> None:
            say(f"day {day} ({i + 1} of {len(days)}): {msg}", done=done)

        light = illuminate(scene, args.method, progress=stage, **kw)
        for k, v in light.seconds.items():
            seconds[k] = seconds.get(k, 0.0) + v
        t_tables = time.perf_counter()
        if out is not None:
            df = light.to_dataframe()
            df.insert(0, "day_of_year", day)
            hourly.append(df)
        # The day's table (two hours or more; --daily needs them): written and summed.
        day_table = light.daily_dataframe() if first.hours >= 2 else None
        date = pd.Timestamp(year=first.year, month=1, day=1) + pd.Timedelta(days=day - 1)
        if day_table is not None:
            dli = float(np.average(light.daily_integral("total", "par"), weights=area))
            sun = float(np.average(day_table["sun_h"], weights=area))
            rows.append((day, date.strftime("%d %b"), dli, light.open_daily_integral("par"), sun))
            if args.daily is not None:
                day_table.insert(0, "day_of_year", day)
                daily.append(day_table)
            if args.ground_daily is not None:
                ground_table = light.ground_daily_dataframe()
                ground_table.insert(0, "day_of_year", day)
                ground_daily.append(ground_table)
        else:
            rows.append((day, date.strftime("%d %b"), np.nan, np.nan, np.nan))
        seconds["tables"] = seconds.get("tables", 0.0) + time.perf_counter() - t_tables
    t_out = time.perf_counter()
    wrote = []
    for path, frames in ((out, hourly), (args.daily, daily), (args.ground_daily, ground_daily)):
        if path is None:
            continue
        table = pd.concat(frames, ignore_index=True)
        table.attrs = {**frames[0].attrs, "day_of_year": days}
        path.parent.mkdir(parents=True, exist_ok=True)
        if table_kind(path) == "parquet":
            table.to_parquet(path, index=False)
        else:
            write_csv(table, path)  # and its attrs beside it, <path>.json
        wrote.append(str(path))
    seconds["export"] = time.perf_counter() - t_out
    summary = Table(
        title=f"{args.method}: {len(plant)} leaves, {len(days)} days of {first.year}, "
        f"{first.solar_times[0]:g}-{first.solar_times[-1]:g} h; daily light integral of both "
        "faces and hours of direct sun (front or back), leaf-area weighted"
    )
    cols = ("day", "date", "leaves DLI [mol/m2/d]", "open ground", "ratio", "sun [h]")
    for col in cols:
        summary.add_column(escape(col), justify="right")
    for day, date_text, dli, open_dli, sun in rows:
        ratio = dli / open_dli if open_dli > 0 else np.nan
        summary.add_row(
            str(day), date_text, f"{dli:.1f}", f"{open_dli:.1f}", f"{ratio:.3f}", f"{sun:.1f}"
        )
    console.print(summary)
    once = ", masks computed once" if args.method == "polar_plane" else ""
    console.print(
        f"{time.perf_counter() - t0:.2f} s in all{once} "
        f"({', '.join(f'{k} {v:.2f} s' for k, v in seconds.items())}); "
        f"wrote {escape(' and '.join(wrote))}"
    )
    return 0


def _print_trees(console: Any, light: Illumination) -> None:
    """Per tree of an orchard (``Illumination.tree_dataframe``): leaves, front
    sky view factor and daily light integral of both faces, leaf-area weighted."""
    from rich.markup import escape
    from rich.table import Table

    trees = light.tree_dataframe()
    table = Table(
        title="per tree (tree = row x columns + column; x, y: its crown's centre, x east, "
        "y north), leaf-area weighted: front sky view factor, daily light integral of both "
        "faces, PAR incident on the tree's leaves (PAR in)"
    )
    cols = ("tree", "x [m]", "y [m]", "leaves", "SVF [-]", "DLI [mol/m2/d]", "PAR in [mol/d]")
    for col in cols:
        table.add_column(escape(col), justify="right")

    def shown(x: float, fmt: str) -> str:
        return "-" if np.isnan(x) else format(x, fmt)

    for r in trees.itertuples():
        table.add_row(
            str(r.tree),
            shown(r.x_m, ".1f"),
            shown(r.y_m, ".1f"),
            str(r.leaves),
            shown(r.front_sky_view_factor, ".3f"),
            shown(r.dli_mol_m2_d, ".1f"),
            shown(r.intercepted_mol_d, ".1f"),
        )
    console.print(table)
