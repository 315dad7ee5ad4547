"""Scene files: a whole run (site, day, sky, plant, ground, method, camera, outputs) in TOML.

``polarplane run scene.toml`` reads one with :func:`load_scene_file` and runs
it with :func:`polarplane.report.run_scene`; ``polarplane demo`` runs the
embedded default scene (:data:`DEFAULT_SCENE_PATH`, shipped as
``examples/demo.toml``). docs/scenes.md documents every field with its unit.

Every field is checked here, before anything is computed: an unknown
section or key, a value of the wrong type or out of range raises
:class:`~polarplane.errors.ParameterError` with the file, the field
(``[section] key``), the value and what is allowed. Paths in ``[plant]`` are
relative to the scene file's folder; ``[output] folder`` to the working
directory.
"""

from __future__ import annotations

import math
import sys
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from ._checks import days_in_year
from .errors import ParameterError
from .illuminate import (
    DEFAULT_MASK_SAMPLES,
    DEFAULT_RINGS,
    DEFAULT_SECTORS,
    MAX_MASK_SAMPLES,
    MAX_RAYCAST_STRATA,
    MAX_SUN_DISC,
    METHODS,
)
from .polar_plane import MAX_RINGS, MAX_SECTORS
from .sky.calibration import MAX_TARGET_LUX
from .sun import DEFAULT_YEAR, MAX_YEAR, MIN_YEAR

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "DEFAULT_COMPARE",
    "DEFAULT_SCENE_PATH",
    "METHODS",
    "CameraSpec",
    "GroundSpec",
    "OutputSpec",
    "PlantSpec",
    "SceneSpec",
    "SkySpec",
    "default_scene",
    "load_scene_file",
    "parse_scene",
]

#: The demo's scene (the paper's experiment), shipped inside the package.
DEFAULT_SCENE_PATH = Path(__file__).resolve().parent / "scenes" / "demo.toml"

#: The most points ``[output] gaps`` takes (8 kB each at 64 x 128).
MAX_GAP_POINTS = 10_000

#: The methods a scene compares by default, in the paper's order (its Figs. 2
#: to 6: the three heuristics, then the exact method), then the reference.
DEFAULT_COMPARE = ("v1", "v2", "v3", "polar_plane", "raycast")


@dataclass(frozen=True)
class SkySpec:
    """``[sky]``: the sky model and its absolute level."""

    model: str = "preetham"
    turbidity: float = 3.0  # Preetham T [-], 1.7 to 10
    #: "clearsky" (pvlib's clear sky), "none" (the model's own values), or
    #: (diffuse horizontal, direct normal) illuminance [lux].
    calibration: str | tuple[float, float] = "clearsky"


@dataclass(frozen=True)
class PlantSpec:
    """``[plant]``: exactly one of a preset, a grammar file or a mesh file."""

    preset: str | None = "paper"
    grammar: Path | None = None
    mesh: Path | None = None
    seed: int = 1
    level: int = 0  # level of detail, 0 = the full plant
    #: (rows, columns) of an orchard block of such plants (pp.orchard), or None.
    orchard: tuple[int, int] | None = None
    #: Distance between the block's trees within a row and between rows [m].
    spacing: tuple[float, float] = (5.0, 5.0)
    #: Compass direction of the rows [deg from north]: 90 is east-west.
    row_azimuth: float = 90.0
    #: Every tree of the block the same plant (``seed``), unturned, so that
    #: trees differ only by where they stand; else each its own seed and turn.
    identical: bool = False

    @property
    def label(self) -> str:
        """What the plant is, for captions."""
        if self.preset is not None:
            what = f"preset {self.preset!r}, seed {self.seed}"
        elif self.grammar is not None:
            what = f"grammar {self.grammar.name}, seed {self.seed}"
        else:
            what = f"mesh {self.mesh.name if self.mesh else ''}"
        if self.orchard is None:
            return what
        (rows, columns), (sx, sy) = self.orchard, self.spacing
        same = ", identical trees" if self.identical else ""
        return (
            f"orchard of {rows} x {columns} ({what}{same}), {sx:g} m x {sy:g} m apart, "
            f"rows towards {self.row_azimuth:g} deg"
        )


@dataclass(frozen=True)
class GroundSpec:
    """``[ground]``: the perturbed quad mesh (:class:`polarplane.Ground`) and its reflectance."""

    extent: float = 20.0  # [m]
    resolution: float = 0.5  # [m]
    perturbation: float = 0.1  # [m]
    height_jitter: float = 0.0  # [m]
    seed: int = 1
    albedo: float = 0.2  # [-]


@dataclass(frozen=True)
class CameraSpec:
    """``[camera]``: None position/target frame the plant automatically (see docs/scenes.md)."""

    position: tuple[float, float, float] | None = None  # [m]
    target: tuple[float, float, float] | None = None  # [m]
    fov_deg: float = 40.0  # vertical [deg]
    width: int = 1024  # [px]
    height: int = 768  # [px]
    spp: int = 4  # samples per pixel
    seed: int = 0


@dataclass(frozen=True)
class OutputSpec:
    """``[output]``: what to write, and where."""

    folder: Path = Path("out")
    frames: bool = True  # one PNG per hour
    methods: bool = True  # noon lit with each method (Figs. 2-6)
    strip: tuple[float, ...] = (7.0, 12.0, 18.0)  # the side-by-side hours (Fig. 7) [h]
    animation: bool = True  # GIF of the day
    plots: bool = True
    table: tuple[str, ...] = ("parquet", "csv")
    gltf: bool = True
    sky: bool = True  # the sky job (fisheyes, day plot) into <folder>/sky
    sky_size: int = 320  # fisheye diameter [px]
    report: bool = True  # index.html
    #: Points [m] to look up from for gap fractions (gaps.csv, gaps.png); none by default.
    gaps: tuple[tuple[float, float, float], ...] = ()


@dataclass(frozen=True)
class SceneSpec:
    """A whole run, as read from a scene file. Units as in docs/scenes.md."""

    latitude: float = 39.28583  # [deg] north
    longitude: float = -0.26917  # [deg] east
    elevation: float = 0.0  # [m]
    day_of_year: int = 175
    year: int = DEFAULT_YEAR  # calendar year of day_of_year
    solar_times: tuple[float, ...] = tuple(float(h) for h in range(6, 20))  # [h]
    sky: SkySpec = field(default_factory=SkySpec)
    plant: PlantSpec = field(default_factory=PlantSpec)
    ground: GroundSpec = field(default_factory=GroundSpec)
    rings: int = DEFAULT_RINGS
    sectors: int = DEFAULT_SECTORS
    #: ``polar_plane``'s occlusion rays per sector along each axis.
    mask_samples: int = DEFAULT_MASK_SAMPLES
    method: str = "polar_plane"
    compare: tuple[str, ...] = DEFAULT_COMPARE
    reference: str = "raycast"
    #: Strata in sin^2(theta) and phi per receiver of the ``raycast`` method.
    raycast_samples: tuple[int, int] = (128, 256)
    #: Points of the sun's disc per shadow ray (1: a point sun).
    sun_disc: int = 1
    camera: CameraSpec = field(default_factory=CameraSpec)
    output: OutputSpec = field(default_factory=OutputSpec)
    source: str = "<defaults>"

    def to_dict(self) -> dict[str, Any]:
        """The parameters as plain values (for the report and the outputs' metadata)."""

        def plain(v: Any) -> Any:
            if isinstance(v, Path):
                return str(v)
            if isinstance(v, dict):
                return {k: plain(x) for k, x in v.items()}
            if isinstance(v, list | tuple):
                return [plain(x) for x in v]
            return v

        return plain(asdict(self))

    def reduced(self) -> SceneSpec:
        """The same scene at CI size: 3 hours (7, 12, 18), 160 x 120 px at 1 sample per
        pixel, a 12 x 24 polar plane, 8 x 16 ray-cast strata, level of detail 2, ground
        cells of at least 1 m, 64 px skies; the strip keeps those of its hours (all
        three if it had hours but none of these)."""
        return replace(
            self,
            solar_times=(7.0, 12.0, 18.0),
            rings=12,
            sectors=24,
            raycast_samples=(8, 16),
            plant=replace(self.plant, level=max(self.plant.level, 2)),
            ground=replace(self.ground, resolution=max(self.ground.resolution, 1.0)),
            camera=replace(self.camera, width=160, height=120, spp=1),
            output=replace(
                self.output,
                sky_size=64,
                strip=tuple(h for h in self.output.strip if h in (7.0, 12.0, 18.0))
                or (OutputSpec.strip if self.output.strip else ()),
            ),
        )


def default_strip(solar_times: tuple[float, ...]) -> tuple[float, ...]:
    """The strip's hours when the file names none: those of 7, 12 and 18 h
    among ``solar_times``; if none is, the first, middle and last hours."""
    keep = tuple(h for h in OutputSpec.strip if h in solar_times)
    if keep or not solar_times:
        return keep
    picks = sorted({0, len(solar_times) // 2, len(solar_times) - 1})
    return tuple(solar_times[i] for i in picks)


# --- reading ---------------------------------------------------------------------------


def _is_triple(v: Any) -> bool:
    """Whether ``v`` is a list of three finite numbers (not booleans)."""
    return (
        isinstance(v, list)
        and len(v) == 3
        and all(
            isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in v
        )
    )


class _Fields:
    """The keys of one table, consumed one by one; leftovers are unknown keys."""

    def __init__(self, source: str, section: str, table: Any) -> None:
        self.source, self.section = source, section
        if not isinstance(table, dict):
            self.fail("", table, "a table ([section] or {key = value})")
        self.table: dict[str, Any] = dict(table)

    def where(self, key: str) -> str:
        return f"[{self.section}] {key}" if key else f"[{self.section}]"

    def fail(self, key: str, value: Any, allowed: str, default: bool = False) -> Any:
        given = " (the default)" if default else ""
        raise ParameterError(
            f"{self.source}: {self.where(key)} = {value!r}{given}: must be {allowed}"
        )

    def has(self, key: str) -> bool:
        return key in self.table

    def number(
        self, key: str, default: float, lo: float = -math.inf, hi: float = math.inf, unit: str = ""
    ) -> float:
        rng = f"a number in [{lo:g}, {hi:g}]{' ' + unit if unit else ''}"
        if key not in self.table:
            # A range that depends on another field may leave the default out.
            if not lo <= default <= hi:
                self.fail(key, default, rng + "; give one", default=True)
            return default
        v = self.table.pop(key)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            self.fail(key, v, rng)
        if not lo <= v <= hi:
            self.fail(key, v, rng)
        return float(v)

    def integer(self, key: str, default: int, lo: int, hi: int, unit: str = "") -> int:
        if key not in self.table:
            return default
        v = self.table.pop(key)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            self.fail(key, v, f"a whole number in [{lo}, {hi}]{' ' + unit if unit else ''}")
        return int(v)

    def boolean(self, key: str, default: bool) -> bool:
        if key not in self.table:
            return default
        v = self.table.pop(key)
        if not isinstance(v, bool):
            self.fail(key, v, "true or false")
        return bool(v)

    def choice(self, key: str, default: str | None, allowed: tuple[str, ...]) -> str | None:
        if key not in self.table:
            return default
        v = self.table.pop(key)
        if v not in allowed:
            self.fail(key, v, "one of " + ", ".join(repr(a) for a in allowed))
        return str(v)

    def string(self, key: str) -> str | None:
        if key not in self.table:
            return None
        v = self.table.pop(key)
        if not isinstance(v, str) or not v:
            self.fail(key, v, "a non-empty string")
        return str(v)

    def vector(self, key: str, unit: str) -> tuple[float, float, float] | None:
        if key not in self.table:
            return None
        v = self.table.pop(key)
        if not _is_triple(v):
            self.fail(key, v, f"a list of 3 finite numbers [x, y, z] {unit}")
        return (float(v[0]), float(v[1]), float(v[2]))

    def vectors(self, key: str, unit: str, most: int) -> tuple[tuple[float, float, float], ...]:
        """A list of at most ``most`` [x, y, z] (empty when the key is absent)."""
        if key not in self.table:
            return ()
        v = self.table.pop(key)
        if not (isinstance(v, list) and len(v) <= most and all(_is_triple(p) for p in v)):
            self.fail(key, v, f"a list of at most {most} points [[x, y, z], ...] {unit}")
        return tuple((float(p[0]), float(p[1]), float(p[2])) for p in v)

    def done(self, allowed: tuple[str, ...]) -> None:
        for key, value in self.table.items():
            self.fail(key, value, "absent: unknown key; allowed keys are " + ", ".join(allowed))


def _solar_times(f: _Fields) -> tuple[float, ...]:
    default = SceneSpec.solar_times
    if not f.has("solar_times"):
        return default
    v = f.table.pop("solar_times")
    allowed = (
        'a list of hours in [0, 24] [h] (local apparent solar time) or a range like "6-19" '
        '(every hour) or "6-19/0.5" (every half hour)'
    )
    if isinstance(v, str):
        from ._checks import parse_hours

        try:
            hours = parse_hours(v)
        except ParameterError as err:  # its own reason: what to give instead
            reason = str(err).removeprefix("hours: ")
            raise ParameterError(
                f"{f.source}: {f.where('solar_times')} = {v!r}: {reason}"
            ) from None
    elif isinstance(v, list) and v:
        if not all(isinstance(x, int | float) and not isinstance(x, bool) for x in v):
            f.fail("solar_times", v, allowed)
        hours = [float(x) for x in v]
    else:
        return f.fail("solar_times", v, allowed)  # type: ignore[no-any-return]
    if not all(0.0 <= h <= 24.0 for h in hours):
        f.fail("solar_times", v, allowed)
    if len(set(hours)) != len(hours) or sorted(hours) != hours:
        f.fail("solar_times", v, "increasing, without repeats")
    from ._checks import check_hour_labels

    try:  # each hour names its frame and its glTF attributes
        check_hour_labels("solar_times", hours)
    except ParameterError as err:
        reason = str(err).removeprefix("solar_times: ")
        raise ParameterError(f"{f.source}: {f.where('solar_times')} = {v!r}: {reason}") from None
    return tuple(hours)


def _sky(source: str, table: Any) -> SkySpec:
    f = _Fields(source, "sky", table)
    model = f.choice("model", "preetham", ("preetham",))
    turbidity = f.number("turbidity", 3.0, 1.7, 10.0, "(Preetham T)")
    calibration: str | tuple[float, float] = "clearsky"
    if f.has("calibration"):
        v = f.table.pop("calibration")
        if isinstance(v, str) and v in ("clearsky", "none"):
            calibration = v
        elif isinstance(v, dict):
            c = _Fields(source, "sky.calibration", v)
            dhi = c.number("diffuse_horizontal_lux", math.nan, 0.0, MAX_TARGET_LUX, "[lux]")
            dni = c.number("direct_normal_lux", math.nan, 0.0, MAX_TARGET_LUX, "[lux]")
            if math.isnan(dhi) or math.isnan(dni):
                f.fail(
                    "calibration", v, "a table with diffuse_horizontal_lux and direct_normal_lux"
                )
            c.done(("diffuse_horizontal_lux", "direct_normal_lux"))
            calibration = (dhi, dni)
        else:
            f.fail(
                "calibration",
                v,
                "'clearsky', 'none' or {diffuse_horizontal_lux = ..., direct_normal_lux = ...}",
            )
    f.done(("model", "turbidity", "calibration"))
    return SkySpec(model=str(model), turbidity=turbidity, calibration=calibration)


def _plant(source: str, table: Any, base: Path) -> PlantSpec:
    from .plant import presets

    f = _Fields(source, "plant", table)
    given = [k for k in ("preset", "grammar", "mesh") if f.has(k)]
    if len(given) > 1:
        f.fail(given[1], f.table[given[1]], f"absent when {given[0]} is given (choose one)")
    names = tuple(presets())
    preset = f.choice("preset", None, names)
    grammar = f.string("grammar")
    mesh = f.string("mesh")
    if not given:
        preset = "paper"
    for key, path in (("grammar", grammar), ("mesh", mesh)):
        if path is not None and not (base / path).is_file():
            f.fail(key, path, f"an existing file (relative to {base})")
    if mesh is not None and Path(mesh).suffix.lower() not in (".obj", ".ply", ".glb"):
        f.fail("mesh", mesh, "a .obj, .ply or .glb file")
    seed = f.integer("seed", 1, 0, 2**63 - 1)
    level = f.integer("level", 0, 0, 16)
    orchard, spacing = _orchard(f)
    row_azimuth = f.number("row_azimuth", 90.0, -360.0, 360.0, "[deg]")
    if orchard is None and row_azimuth != 90.0:
        f.fail("row_azimuth", row_azimuth, "absent without orchard")
    identical = f.boolean("identical", False)
    if orchard is None and identical:
        f.fail("identical", identical, "absent without orchard")
    keys = (
        "preset",
        "grammar",
        "mesh",
        "seed",
        "level",
        "orchard",
        "spacing",
        "row_azimuth",
        "identical",
    )
    f.done(keys)
    return PlantSpec(
        preset=preset,
        grammar=None if grammar is None else base / grammar,
        mesh=None if mesh is None else base / mesh,
        seed=seed,
        level=level,
        orchard=orchard,
        spacing=spacing,
        row_azimuth=row_azimuth,
        identical=identical,
    )


def _orchard(f: _Fields) -> tuple[tuple[int, int] | None, tuple[float, float]]:
    """``orchard = [rows, columns]`` and ``spacing = u`` or ``[u, v]`` [m] (within a row,
    between rows) of ``[plant]``."""
    from .plant import MAX_ORCHARD_TREES

    block = None
    if f.has("orchard"):
        v = f.table.pop("orchard")
        ok = (
            isinstance(v, list)
            and len(v) == 2
            and all(isinstance(x, int) and not isinstance(x, bool) and x >= 1 for x in v)
            and v[0] * v[1] <= MAX_ORCHARD_TREES
        )
        if not ok:
            f.fail(
                "orchard",
                v,
                f"[rows, columns], whole numbers >= 1, at most {MAX_ORCHARD_TREES} trees",
            )
        block = (int(v[0]), int(v[1]))
    spacing = (5.0, 5.0)
    if f.has("spacing"):
        v = f.table.pop("spacing")
        vals = v if isinstance(v, list) else [v]
        ok = len(vals) in (1, 2) and all(
            isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) and x > 0
            for x in vals
        )
        if not ok or block is None:
            f.fail(
                "spacing",
                v,
                "a distance > 0 or [u, v] [m] (within a row, between rows), with orchard",
            )
        spacing = (float(vals[0]), float(vals[-1]))
    return block, spacing


def _ground(source: str, table: Any) -> GroundSpec:
    f = _Fields(source, "ground", table)
    extent = f.number("extent", 20.0, 1e-3, 1e4, "[m]")
    resolution = f.number("resolution", 0.5, 1e-3, extent, "[m] (at most extent)")
    cell = extent / max(1, round(extent / resolution))
    g = GroundSpec(
        extent=extent,
        resolution=resolution,
        perturbation=f.number("perturbation", 0.1, 0.0, 0.499 * cell, "[m] (under half a cell)"),
        height_jitter=f.number("height_jitter", 0.0, 0.0, 10.0, "[m]"),
        seed=f.integer("seed", 1, 0, 2**63 - 1),
        albedo=f.number("albedo", 0.2, 0.0, 1.0, "[-]"),
    )
    if extent / resolution > 4096:
        f.fail("resolution", resolution, f"at least extent / 4096 = {extent / 4096:g} m")
    f.done(("extent", "resolution", "perturbation", "height_jitter", "seed", "albedo"))
    return g


def _methods(f: _Fields, key: str, default: tuple[str, ...]) -> tuple[str, ...]:
    if not f.has(key):
        return default
    v = f.table.pop(key)
    if not (isinstance(v, list) and v and all(m in METHODS for m in v) and len(set(v)) == len(v)):
        f.fail(key, v, "a list of distinct methods from " + ", ".join(repr(m) for m in METHODS))
    return tuple(v)


def _camera(source: str, table: Any) -> CameraSpec:
    f = _Fields(source, "camera", table)
    position = f.vector("position", "[m]")
    target = f.vector("target", "[m]")
    cam = CameraSpec(
        position=position,
        target=target,
        fov_deg=f.number("fov_deg", 40.0, 1.0, 170.0, "[deg]"),
        width=f.integer("width", 1024, 16, 8192, "[px]"),
        height=f.integer("height", 768, 16, 8192, "[px]"),
        spp=f.integer("spp", 4, 1, 256, "samples per pixel"),
        seed=f.integer("seed", 0, 0, 2**63 - 1),
    )
    from .render import MAX_IMAGE_PIXELS

    if cam.width * cam.height > MAX_IMAGE_PIXELS:
        raise ParameterError(
            f"{source}: [camera] width x height = {cam.width} x {cam.height} = "
            f"{cam.width * cam.height / 1e6:.0f} Mpx: must be at most "
            f"{MAX_IMAGE_PIXELS / 1e6:.0f} Mpx (the renderer's cap)"
        )
    if position is not None and target is not None and position == target:
        f.fail("target", target, "different from position")
    if position is not None and not position[2] > 0.0:
        # The renderer's ground plane z = 0 would hide everything from it.
        f.fail("position", list(position), "above the ground: z > 0 [m]")
    f.done(("position", "target", "fov_deg", "width", "height", "spp", "seed"))
    return cam


def _output(source: str, table: Any) -> OutputSpec:
    f = _Fields(source, "output", table)
    folder = f.string("folder")
    table_formats: tuple[str, ...] = OutputSpec.table
    if f.has("table"):
        v = f.table.pop("table")
        if not (isinstance(v, list) and all(x in ("parquet", "csv") for x in v)):
            f.fail("table", v, "a list of formats from 'parquet', 'csv' (empty: no table)")
        table_formats = tuple(v)
    strip: tuple[float, ...] = OutputSpec.strip
    if f.has("strip"):
        v = f.table.pop("strip")
        ok = isinstance(v, list) and all(
            isinstance(x, int | float) and not isinstance(x, bool) for x in v
        )
        if not ok:
            f.fail("strip", v, "a list of solar times [h] among the scene's solar_times")
        strip = tuple(float(x) for x in v)
    out = OutputSpec(
        folder=Path(folder) if folder is not None else Path("out"),
        frames=f.boolean("frames", True),
        methods=f.boolean("methods", True),
        strip=strip,
        animation=f.boolean("animation", True),
        plots=f.boolean("plots", True),
        table=table_formats,
        gltf=f.boolean("gltf", True),
        sky=f.boolean("sky", True),
        sky_size=f.integer("sky_size", 320, 16, 4096, "[px]"),
        report=f.boolean("report", True),
        gaps=f.vectors("gaps", "[m]", MAX_GAP_POINTS),
    )
    f.done(
        (
            "folder",
            "frames",
            "methods",
            "strip",
            "animation",
            "plots",
            "table",
            "gltf",
            "sky",
            "sky_size",
            "report",
            "gaps",
        )
    )
    return out


SECTIONS = (
    "site",
    "time",
    "sky",
    "plant",
    "ground",
    "polar_plane",
    "illumination",
    "camera",
    "output",
)


def parse_scene(
    data: dict[str, Any], source: str = "<scene>", base: Path | None = None
) -> SceneSpec:
    """A :class:`SceneSpec` from the parsed TOML ``data`` (``source`` names it in errors;
    ``base`` is the folder that relative plant paths start from, default the cwd)."""
    base = Path.cwd() if base is None else base
    top = _Fields(source, "", data)
    for key, value in top.table.items():
        if key not in SECTIONS:
            raise ParameterError(
                f"{source}: [{key}] = {value!r}: unknown section; allowed sections are "
                + ", ".join(f"[{s}]" for s in SECTIONS)
            )

    def section(name: str) -> Any:
        return top.table.get(name, {})

    site = _Fields(source, "site", section("site"))
    latitude = site.number("latitude", 39.28583, -90.0, 90.0, "[deg] (north positive)")
    longitude = site.number("longitude", -0.26917, -180.0, 180.0, "[deg] (east positive)")
    elevation = site.number("elevation", 0.0, -500.0, 9000.0, "[m]")
    site.done(("latitude", "longitude", "elevation"))

    time = _Fields(source, "time", section("time"))
    year = time.integer("year", DEFAULT_YEAR, MIN_YEAR, MAX_YEAR)
    day = time.integer("day_of_year", 175, 1, days_in_year(year))
    hours = _solar_times(time)
    time.done(("day_of_year", "year", "solar_times"))

    pp_ = _Fields(source, "polar_plane", section("polar_plane"))
    # The library's ranges (its cap on rings x sectors is refused by it, in full).
    rings = pp_.integer("rings", DEFAULT_RINGS, 1, MAX_RINGS)
    sectors = pp_.integer("sectors", DEFAULT_SECTORS, 1, MAX_SECTORS)
    mask_samples = pp_.integer("mask_samples", DEFAULT_MASK_SAMPLES, 1, MAX_MASK_SAMPLES)
    pp_.done(("rings", "sectors", "mask_samples"))

    ill = _Fields(source, "illumination", section("illumination"))
    method = ill.choice("method", "polar_plane", METHODS)
    compare = _methods(ill, "compare", DEFAULT_COMPARE)
    reference = ill.choice("reference", "raycast", METHODS)
    samples: tuple[int, int] = SceneSpec.raycast_samples
    if ill.has("raycast_samples"):
        v = ill.table.pop("raycast_samples")
        ok = (
            isinstance(v, list)
            and len(v) == 2
            and all(
                isinstance(x, int) and not isinstance(x, bool) and 1 <= x <= MAX_RAYCAST_STRATA
                for x in v
            )
        )
        if not ok:
            ill.fail(
                "raycast_samples",
                v,
                f"two whole numbers [n_theta, n_phi] in [1, {MAX_RAYCAST_STRATA}]",
            )
        samples = (int(v[0]), int(v[1]))
    sun_disc = ill.integer("sun_disc", 1, 1, MAX_SUN_DISC)
    ill.done(("method", "compare", "reference", "raycast_samples", "sun_disc"))

    given_output = set(section("output"))
    spec = SceneSpec(
        latitude=latitude,
        longitude=longitude,
        elevation=elevation,
        day_of_year=day,
        year=year,
        solar_times=hours,
        sky=_sky(source, section("sky")),
        plant=_plant(source, section("plant"), base),
        ground=_ground(source, section("ground")),
        rings=rings,
        sectors=sectors,
        mask_samples=mask_samples,
        method=str(method),
        compare=compare,
        reference=str(reference),
        raycast_samples=samples,
        sun_disc=sun_disc,
        camera=_camera(source, section("camera")),
        output=_output(source, section("output")),
        source=source,
    )
    if not isinstance(spec.sky.calibration, str):
        # The sky job (polarplane sky) calibrates to pvlib's clear sky or not at all.
        if "sky" not in given_output:
            spec = replace(spec, output=replace(spec.output, sky=False))
        elif spec.output.sky:
            raise ParameterError(
                f"{source}: [output] sky = true: must be false or absent when [sky] "
                "calibration is a table (the sky job's fisheyes take 'clearsky' or 'none')"
            )
    if "strip" not in given_output:
        # The default strip keeps those of its hours the scene has.
        spec = replace(spec, output=replace(spec.output, strip=default_strip(spec.solar_times)))
    missing = [h for h in spec.output.strip if h not in spec.solar_times]
    if missing:
        raise ParameterError(
            f"{source}: [output] strip = {list(spec.output.strip)!r}: must be solar times of "
            f"the scene ([time] solar_times = {list(spec.solar_times)!r}); {missing} are not"
        )
    return spec


def load_scene_file(path: str | Path) -> SceneSpec:
    """Reads and checks the scene file ``path`` (TOML); see docs/scenes.md."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as err:
        raise ParameterError(f"scene file {str(p)!r}: cannot read it ({err.strerror})") from err
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ParameterError(f"{p}: not valid TOML: {err}") from err
    return parse_scene(data, source=str(p), base=p.resolve().parent)


def default_scene() -> SceneSpec:
    """The demo's scene: the paper's experiment (docs/scenes.md)."""
    return load_scene_file(DEFAULT_SCENE_PATH)
