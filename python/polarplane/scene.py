"""A scene: a plant on its ground, at a place, on a day, over some hours.

The scene holds what every visibility method shares: the sun of each hour,
the calibrated sky of each hour (see docs/sky.md), the ground mesh, and the
orientation tables built for it (cached, one per set of polar-plane
parameters). It does no lighting itself; :func:`polarplane.illuminate` does.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import FixedInputs, days_in_year, number, parse_hours, whole
from .dome import DEFAULT_DOME_LEVEL
from .errors import ParameterError
from .ground import MAX_CELLS_PER_SIDE, Ground
from .orientation import DEFAULT_SLICES, DEFAULT_STACKS, OrientationTable, horizontal_illuminance
from .plant import Plant, _frozen
from .render import LEAF_ALBEDO
from .sky import CalibratedSky, PreethamSky, calibrate, clearsky_illuminance
from .sky.calibration import MAX_TARGET_LUX, unmet_targets
from .sun import DEFAULT_YEAR, MAX_YEAR, MIN_YEAR, Site, Sun, apparent_solar_time, sun_position

__all__ = ["Scene", "default_ground"]

#: The default ground's cell size [m].
DEFAULT_GROUND_RESOLUTION = 0.5

#: How far below the ground (z = 0) a leaf vertex may lie before Scene warns [m].
BELOW_GROUND_TOLERANCE = 1e-3

#: A Scene's inputs, fixed once it is made: its suns, skies and tables are
#: computed from them once and cached (``leaf_reflectance``, for rendering
#: only, may still be set).
FIXED_INPUTS = frozenset(
    (
        "site",
        "plant",
        "day_of_year",
        "year",
        "solar_times",
        "turbidity",
        "ground_albedo",
        "sky_calibration",
        "ground",
    )
)


def _hours(solar_times: ArrayLike | str) -> NDArray[np.float64]:
    if isinstance(solar_times, str):  # "6-19", "6-19/0.5", "7,12,18", as the CLI takes
        try:
            return _frozen(np.array(parse_hours(solar_times), dtype=np.float64))
        except ParameterError as err:
            raise ParameterError(f"solar_times: {str(err).removeprefix('hours: ')}") from None
    try:
        if any(isinstance(v, bool | np.bool_) for v in np.ravel(np.array(solar_times, object))):
            raise TypeError  # True is no hour (it would light 1:00)
        # A copy: the caller's own array may change later, the scene's hours not.
        t = np.atleast_1d(np.array(solar_times, dtype=np.float64))
    except (TypeError, ValueError):
        raise ParameterError(
            f"solar_times: must be a list of hours [h] or a text like '6-19', got {solar_times!r}"
        ) from None
    if t.ndim != 1 or len(t) == 0:
        raise ParameterError(f"solar_times: must be a non-empty list of hours, got {solar_times!r}")
    if not np.all(np.isfinite(t)) or t.min() < 0.0 or t.max() > 24.0:
        raise ParameterError(f"solar_times: must lie in [0, 24] h, got {t.tolist()}")
    _check_increasing("solar_times", "hour", t)
    return _frozen(t)


def _check_increasing(name: str, each: str, hours: NDArray[np.float64]) -> None:
    """ParameterError unless the solar times ``hours`` [h] increase: the
    results' hour columns, and their integrals over the day, follow them."""
    if np.any(np.diff(hours) <= 0.0):
        raise ParameterError(
            f"{name}: must increase, each {each} once (sort them); their solar times are "
            f"{np.round(hours, 3).tolist()} h"
        )


def default_ground(
    plant: Plant, resolution: float = DEFAULT_GROUND_RESOLUTION, extent: float | None = None
) -> Ground:
    """The ground a :class:`Scene` gets when given none: a square mesh of
    ``resolution`` [m] cells (perturbed by a fifth of that, seed 1)
    centred on the origin, ``extent`` [m] wide, by default 4 crown widths
    (at least 10 m), or wider to hold a crown standing off the origin with
    a crown's width of ground beyond its leaves (where that is not too many
    cells: the leaves past the edge are then warned of); for a block of
    trees (:attr:`Plant.trees` > 1), wide enough for its leaves and 1.5 of
    its widest tree's crown widths beyond them on every side. Refuses (naming
    the plant's width) a default of more than :data:`MAX_CELLS_PER_SIDE`
    cells per side, as a plant in millimetres would need."""
    res = number("resolution", resolution, 0.0, unit="m", above=True)
    if extent is None:
        lo, hi = plant.crown_bounds() if len(plant) else (np.zeros(3), np.zeros(3))
        width = float(max(hi[0] - lo[0], hi[1] - lo[1], 0.0))
        reach = float(np.abs(np.concatenate([lo[:2], hi[:2]])).max())
        if plant.trees > 1 and len(plant):
            # A block: the block's reach and one and a half of its widest
            # tree's crowns beyond it on each side, as a lone tree centred on
            # the origin gets (4 widths = 1 + 2 x 1.5), not 4 block widths
            # (a row of 30 trees 5 m apart got 600 m square, 1.44 M vertices).
            tree = plant.leaf_tree
            verts = plant.leaf_vertices
            width = max(
                float(np.ptp(verts[tree == t][..., :2].reshape(-1, 2), axis=0).max())
                for t in np.unique(tree)
            )
            extent = max(10.0, 2.0 * reach + 3.0 * width)
        else:
            extent = max(10.0, 4.0 * width)
            # Centred on the origin: wide enough for a crown that stands off
            # it too, with a crown's width of ground beyond its leaves.
            cover = 2.0 * (reach + width)
            if round(cover / res) <= MAX_CELLS_PER_SIDE:
                extent = max(extent, cover)
        cells = round(extent / res)
        if cells > MAX_CELLS_PER_SIDE and res != DEFAULT_GROUND_RESOLUTION:
            raise ParameterError(
                f"resolution: {res:g} m cells would make the default ground ({extent:g} m "
                f"wide) {cells} cells a side, more than {MAX_CELLS_PER_SIDE}; "
                "choose coarser cells or a narrower ground (ground=polarplane.Ground(extent=..., "
                "resolution=...), or light's --ground-extent)"
            )
        if cells > MAX_CELLS_PER_SIDE:  # at the default cells: a plant not in metres
            raise ParameterError(
                f"ground: the default ground (4 crown widths at {res:g} m cells) would be "
                f"{extent:g} m wide for this plant's crown of {width:g} m; are its "
                "coordinates in metres? Choose a ground: ground=polarplane.Ground(extent=..., "
                "resolution=...), or light's --ground-extent and --ground-resolution"
            )
    extent = number("extent", extent, 0.0, unit="m", above=True)
    # A fifth of the resolution (0.1 m at the default 0.5 m), or of the cell
    # where the extent rounds it to less than half that.
    cell = extent / max(1, round(extent / res))
    perturbation = 0.2 * res if 0.2 * res < 0.5 * cell else 0.2 * cell
    return Ground(extent=extent, resolution=res, perturbation=perturbation, seed=1)


class Scene(FixedInputs):
    """A plant on a ground at a site, lit over a list of solar hours.

    Parameters
    ----------
    site : Site
        Latitude and longitude [deg], elevation [m].
    plant : Plant
        The leaves and branches [m], z up, standing on z = 0 (a UserWarning
        names leaves more than ``BELOW_GROUND_TOLERANCE`` below it).
    day_of_year : int
        Whole day of the year [1, 365], or 366 in a leap ``year``.
    solar_times : sequence of float or str
        Local apparent solar times [h], increasing, e.g. ``range(6, 20)``; or
        a text as the command line takes: ``"6-19"`` (every whole hour),
        ``"6-19/0.5"`` (every half hour), ``"7,12,18"``.
    turbidity : float
        Preetham turbidity T [-], in [1.7, 10].
    ground_albedo : float
        Reflectance of the ground [-], in [0, 1]; the ground is Lambertian.
    sky_calibration : "clearsky", "none" or (dhi_lux, dni_lux)
        How the sky is scaled (docs/sky.md): to pvlib's clear-sky model
        (default), not at all, or to one user pair [lux], each in [0,
        200000], for every hour; a list of pairs gives one per hour.
    ground : Ground, optional
        The ground mesh; default a square centred on the origin of 4 crown
        widths (at least 10 m; wider for a crown off the origin, to a crown's
        width past its farthest leaf; for a block of trees its leaves and 1.5
        crown widths of its widest tree beyond them) at 0.5 m resolution,
        seeded, perturbed as in the paper (:func:`default_ground`).
    leaf_reflectance : (3,) float
        Linear sRGB reflectance of leaves [-] for rendering (both faces): what
        ``pp.render`` and ``render_hours`` use for a light made by
        ``RenderLight.from_illumination`` when given no ``leaf_albedo``, and
        the lit ``.glb``'s leaf colours; the default is ``LEAF_ALBEDO`` of
        ``polarplane.render`` (``from polarplane.render import LEAF_ALBEDO``).
    year : int
        Calendar year of ``day_of_year`` (the SPA's ephemeris and the year's
        length), in [1678, 2261]; default 2025.

    The inputs are fixed once the scene is made (:data:`FIXED_INPUTS`): its
    suns, skies and orientation tables are computed once and cached, so
    setting one raises AttributeError (make another Scene); ``solar_times``,
    a given ``sky_calibration`` and the cached per-hour arrays are read-only
    copies. ``leaf_reflectance`` (rendering only) may be set.

    Raises
    ------
    ParameterError
        ``site``, ``plant`` or ``ground`` not of their classes, or a value of
        the wrong type or outside its range (the message names it): among
        them solar times that are not increasing or lie outside [0, 24] h,
        and a ``sky_calibration`` that is not one of the forms above.
    """

    _fixed = FIXED_INPUTS
    # The orientation tables, as the other caches made again when next asked
    # for (a pickled or copied scene starts without them).
    _caches = frozenset(("_tables",))

    def __init__(
        self,
        site: Site,
        plant: Plant,
        day_of_year: int = 175,
        solar_times: Sequence[float] | ArrayLike | str = tuple(range(6, 20)),
        turbidity: float = 3.0,
        ground_albedo: float = 0.2,
        sky_calibration: Any = "clearsky",
        ground: Ground | None = None,
        leaf_reflectance: ArrayLike = LEAF_ALBEDO,
        year: int = DEFAULT_YEAR,
    ) -> None:
        if not isinstance(site, Site):
            raise ParameterError(f"site: must be a polarplane.Site, got {type(site).__name__}")
        if not isinstance(plant, Plant):
            raise ParameterError(f"plant: must be a polarplane.Plant, got {type(plant).__name__}")
        self.year = whole("year", year, MIN_YEAR, MAX_YEAR)
        last = days_in_year(self.year)
        if last == 365 and isinstance(day_of_year, int | float | np.number) and day_of_year == 366:
            raise ParameterError(
                f"day_of_year: 366 needs a leap year; year = {self.year} has 365 days"
            )
        self.day_of_year = whole("day_of_year", day_of_year, 1, last)
        self.turbidity = number("turbidity", turbidity, 1.7, 10.0, "[-]")
        self.ground_albedo = number("ground_albedo", ground_albedo, 0.0, 1.0, "[-]")
        try:
            refl = np.array(leaf_reflectance, dtype=np.float64)  # a copy: the caller's may change
        except (TypeError, ValueError):
            refl = np.full(1, np.nan)
        if refl.shape != (3,) or not np.all((refl >= 0.0) & (refl <= 1.0)):
            raise ParameterError(
                f"leaf_reflectance: must be three values in [0, 1], got {leaf_reflectance!r}"
            )
        self.site = site
        self.plant = plant
        lowest = float(plant.leaf_vertices[..., 2].min()) if len(plant) else 0.0
        if lowest < -BELOW_GROUND_TOLERANCE:
            warnings.warn(
                f"plant: its leaves reach z = {lowest:.3g} m, "
                "below the ground (z = 0); those leaves are lit as if there were no ground "
                "above them and cast no shadow on it. Move the plant so that it stands on "
                "z = 0 (a mesh centred on the origin is the usual cause)",
                UserWarning,
                stacklevel=2,
            )
        self.solar_times = _hours(solar_times)
        self.sky_calibration = sky_calibration
        self._targets()  # checked now, used when the skies are made
        if not (isinstance(sky_calibration, str) or sky_calibration is None):
            # A read-only copy of the checked pairs: the caller's list may change.
            self.sky_calibration = _frozen(np.array(sky_calibration, dtype=np.float64))
        self.leaf_reflectance = refl
        if ground is None:
            ground = default_ground(plant)
        elif not isinstance(ground, Ground):
            kind = type(ground).__name__
            raise ParameterError(f"ground: must be a polarplane.Ground, got {kind}")
        self.ground = ground
        if len(plant) and len(ground.vertices):
            # Past the mesh the ground is open ground (unshaded, seen by no one).
            reach = float(np.abs(plant.leaf_vertices[..., :2]).max())
            edge = float(np.abs(ground.vertices[:, :2]).max(axis=0).min())
            if reach > edge:
                warnings.warn(
                    f"ground: the plant's leaves reach {reach:.3g} m from the origin, past the "
                    f"ground mesh's edge at {edge:.3g} m; beyond it the leaves see open, "
                    "unshaded ground and the plant's shadow falls on nothing. A ground "
                    f"of extent at least {2 * reach:.3g} m covers them "
                    "(ground=polarplane.Ground(extent=...), or light's --ground-extent)",
                    UserWarning,
                    stacklevel=2,
                )
        self._tables: dict[tuple[int, ...], OrientationTable] = {}
        self._made()

    @classmethod
    def at_times(cls, site: Site, plant: Plant, times: Any, **kwargs: Any) -> Scene:
        """The scene lit at timezone-aware instants ``times`` (a weather file's,
        a sensor's) instead of a day and solar hours: each instant becomes its
        local apparent solar time (:func:`~polarplane.apparent_solar_time`), so
        the suns are those of :func:`~polarplane.sun_position_at` at the
        instants. A scene covers one apparent solar day: instants on different
        solar days raise ParameterError (in Valencia under summer time, solar
        midnight falls between civil 01:45 and 02:08, so a weather file's
        civil day needs its night readings up to 02:00 dropped, which from 8
        June to 4 September already belongs to the previous solar day: AST
        23:57 on 24 June). ``kwargs`` are
        :class:`Scene`'s other parameters (``sky_calibration`` may give one
        measured (dhi_lux, dni_lux) pair per instant)."""
        for key in ("day_of_year", "solar_times", "year"):
            if key in kwargs:
                raise ParameterError(f"{key}: is given by the times in Scene.at_times")
        years, days, hours = apparent_solar_time(site, times)
        found = sorted(set(zip(years.tolist(), days.tolist(), strict=True)))
        if len(found) != 1:
            raise ParameterError(
                "times: a Scene covers one apparent solar day (solar time 0 to 24 h), but "
                f"these instants fall on (year, day) {found}: drop the night instants of "
                "the neighbouring day, or group the instants by "
                "polarplane.apparent_solar_time and make one scene per day"
            )
        _check_increasing("times", "instant", hours)
        return cls(
            site,
            plant,
            day_of_year=int(days[0]),
            solar_times=hours,
            year=int(years[0]),
            **kwargs,
        )

    @property
    def hours(self) -> int:
        """Number of hours H."""
        return len(self.solar_times)

    @cached_property
    def _sun_hours(self) -> Sun:
        """The suns of all hours as one vectorised Sun (pvlib SPA, one call)."""
        return sun_position(self.site, self.day_of_year, self.solar_times, year=self.year)

    @cached_property
    def suns(self) -> list[Sun[float]]:
        """The sun of each hour (pvlib SPA)."""
        return list(self._sun_hours)

    @cached_property
    def sun_directions(self) -> NDArray[np.float64]:
        """(H, 3) unit vectors towards the sun (x east, y north, z up), read-only."""
        return _frozen(np.array([np.asarray(s.direction, dtype=np.float64) for s in self.suns]))

    def _targets(self) -> list[Any]:
        """The calibration target of every hour, checked: "clearsky", "none" or
        a (dhi_lux, dni_lux) pair of finite illuminances >= 0."""
        cal = self.sky_calibration
        if cal is None:
            return ["none"] * self.hours
        if isinstance(cal, str):
            if cal not in ("clearsky", "none"):
                raise ParameterError(
                    f"sky_calibration: must be 'clearsky', 'none', a (dhi_lux, dni_lux) "
                    f"pair or one pair per hour, got {cal!r}"
                )
            return [cal] * self.hours

        def pair(p: Any, name: str) -> tuple[float, float]:
            if np.ndim(p) != 1 or len(p) != 2:
                raise ParameterError(
                    f"{name}: must be a (dhi_lux, dni_lux) pair of illuminances, got {p!r}"
                )
            return (
                number(f"{name} dhi_lux", p[0], 0.0, MAX_TARGET_LUX, "lux"),
                number(f"{name} dni_lux", p[1], 0.0, MAX_TARGET_LUX, "lux"),
            )

        try:
            pairs = list(cal)
        except TypeError:
            raise ParameterError(
                f"sky_calibration: must be 'clearsky', 'none', a (dhi_lux, dni_lux) pair "
                f"or one pair per hour, got {cal!r}"
            ) from None
        if len(pairs) == 2 and all(np.ndim(p) == 0 for p in pairs):
            return [pair(pairs, "sky_calibration")] * self.hours
        if len(pairs) != self.hours:
            raise ParameterError(
                f"sky_calibration: needs one (dhi_lux, dni_lux) pair per hour "
                f"({self.hours}), got {len(pairs)}"
            )
        return [pair(p, f"sky_calibration[{i}]") for i, p in enumerate(pairs)]

    @cached_property
    def skies(self) -> list[CalibratedSky]:
        """The calibrated sky of each hour (dark for a sun below the horizon)."""
        targets = self._targets()
        if not np.any(self.sun_directions[:, 2] > 0):
            warnings.warn(
                f"the sun is below the horizon at every solar time given "
                f"({', '.join(f'{t:g}' for t in self.solar_times)} h) at latitude "
                f"{self.site.latitude:g} on day {self.day_of_year}: every illuminance is 0",
                stacklevel=3,
            )
        # The clear-sky targets of all hours from one vectorised pvlib call
        # (one call per hour cost 10 ms each); the same values, elementwise.
        clear: list[tuple[float, float] | None] = [None] * self.hours
        if "clearsky" in targets:
            dhi, dni = clearsky_illuminance(self.site, self._sun_hours, self.turbidity)
            pairs = zip(np.atleast_1d(dhi), np.atleast_1d(dni), strict=True)
            clear = [(float(a), float(b)) for a, b in pairs]
        skies = [
            calibrate(
                PreethamSky(sun, self.turbidity), self.site, target, clearsky_targets=c, warn=False
            )
            for sun, target, c in zip(self.suns, targets, clear, strict=True)
        ]
        # Measured light at dark hours (twilight): one warning for the scene.
        unmet = [
            f"{t:g} h (sun zenith {float(sky.sun.zenith_deg):.4g} deg: {', '.join(u)})"
            for t, sky, u in zip(self.solar_times, skies, map(unmet_targets, skies), strict=True)
            if u
        ]
        if unmet:
            warnings.warn(
                f"sky_calibration: the Preetham sky is dark (0 lux, the sun below the horizon) "
                f"at solar time {'; '.join(unmet)}: no scale meets those values, and that "
                "light stays 0",
                UserWarning,
                stacklevel=3,
            )
        return skies

    @cached_property
    def sun_normal_xyz(self) -> NDArray[np.float64]:
        """(H, 3) XYZ illuminance of the direct beam on a surface facing the sun
        [lux], read-only."""
        return _frozen(
            np.array(
                [
                    np.asarray(s.sun_normal_xyz, dtype=np.float64) if sd[2] > 0 else np.zeros(3)
                    for s, sd in zip(self.skies, self.sun_directions, strict=True)
                ]
            )
        )

    @cached_property
    def open_ground_xyz(self) -> NDArray[np.float64]:
        """(H, 3) XYZ illuminance on the open horizontal ground, sky plus sun
        [lux], read-only."""
        return _frozen(np.array([horizontal_illuminance(s) for s in self.skies]))

    @cached_property
    def diffuse_horizontal_xyz(self) -> NDArray[np.float64]:
        """(H, 3) XYZ illuminance of the open sky on a horizontal surface [lux], read-only."""
        beam = self.sun_normal_xyz * np.maximum(self.sun_directions[:, 2:3], 0.0)
        return _frozen(self.open_ground_xyz - beam)

    def table(
        self,
        rings: int = 32,
        sectors: int = 64,
        stacks: int = DEFAULT_STACKS,
        slices: int = DEFAULT_SLICES,
        dome_level: int = DEFAULT_DOME_LEVEL,
    ) -> OrientationTable:
        """The orientation table of this scene's skies (built once per parameters).

        ``rings`` x ``sectors`` default to the paper's 32 x 64 plane, as
        :class:`PolarPlane`'s do; ``illuminate`` builds its table at its own
        ``rings`` and ``sectors`` (64 x 128 by default), so ``scene.table(64, 128)``
        is the one a default ``illuminate(scene)`` used. ``stacks`` x ``slices``
        are the precomputed orientations (zenith bands x azimuths) and
        ``dome_level`` the sky dome's subdivision level; the ranges and errors
        are :meth:`OrientationTable.from_skies`'s.
        """
        key = (rings, sectors, stacks, slices, dome_level)
        if key not in self._tables:
            self._tables[key] = OrientationTable.from_skies(
                self.skies,
                dome=dome_level,
                albedo=self.ground_albedo,
                ground_illuminance=self.open_ground_xyz,
                rings=rings,
                sectors=sectors,
                stacks=stacks,
                slices=slices,
            )
        return self._tables[key]

    def __setstate__(self, state: dict[str, Any]) -> None:
        """The scene of a pickle or copy, its tables not yet made."""
        super().__setstate__(state)
        self._tables = {}

    def __repr__(self) -> str:
        t, cal = self.solar_times, self.sky_calibration
        cal = cal.tolist() if isinstance(cal, np.ndarray) else cal
        return (
            f"Scene(site=({self.site.latitude:g}, {self.site.longitude:g}), "
            f"day_of_year={self.day_of_year}, solar_times={t.min():g}..{t.max():g} h "
            f"({self.hours}), leaves={len(self.plant)}, turbidity={self.turbidity:g}, "
            f"ground_albedo={self.ground_albedo:g}, sky_calibration={cal!r})"
        )
