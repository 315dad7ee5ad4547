"""A scene: a plant on its ground, at a place, on a day, over some hours.

The scene holds what every visibility method shares: the sun of each hour,
the calibrated sky of each hour (see docs/sky.md), the ground mesh, and the
orientation tables built for it (cached, one per set of polar-plane
parameters). It does no lighting itself; :func:`polarplane.illuminate` does.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .dome import DEFAULT_DOME_LEVEL
from .errors import ParameterError
from .ground import Ground
from .orientation import DEFAULT_SLICES, DEFAULT_STACKS, OrientationTable, horizontal_illuminance
from .plant import Plant
from .sky import CalibratedSky, PreethamSky, calibrate, clearsky_illuminance
from .sun import Site, Sun, sun_position

__all__ = ["Scene"]


def _hours(solar_times: ArrayLike) -> NDArray[np.float64]:
    t = np.atleast_1d(np.asarray(solar_times, dtype=np.float64))
    if t.ndim != 1 or len(t) == 0:
        raise ParameterError(f"solar_times: must be a non-empty list of hours, got {solar_times!r}")
    if not np.all(np.isfinite(t)) or t.min() < 0.0 or t.max() > 24.0:
        raise ParameterError(f"solar_times: must lie in [0, 24] h, got {t.tolist()}")
    return t


class Scene:
    """A plant on a ground at a site, lit over a list of solar hours.

    Parameters
    ----------
    site : Site
        Latitude and longitude [deg], elevation [m].
    plant : Plant
        The leaves and branches [m], z up, standing on z = 0.
    day_of_year : int
        Day [1, 366].
    solar_times : sequence of float
        Local apparent solar times [h], e.g. ``range(6, 20)``.
    turbidity : float
        Preetham turbidity T [-], in [1.7, 10].
    ground_albedo : float
        Reflectance of the ground [-], in [0, 1]; the ground is Lambertian.
    sky_calibration : "clearsky", "none" or (dhi_lux, dni_lux)
        How the sky is scaled (docs/sky.md): to pvlib's clear-sky model
        (default), not at all, or to one user pair for every hour; a list of
        pairs gives one per hour.
    ground : Ground, optional
        The ground mesh; default a square of 4 crown widths (at least 10 m) at
        0.5 m resolution, seeded, perturbed as in the paper.
    leaf_reflectance : (3,) float
        Linear sRGB reflectance of leaves [-] for rendering (both faces).
    """

    def __init__(
        self,
        site: Site,
        plant: Plant,
        day_of_year: int = 175,
        solar_times: Sequence[float] | ArrayLike = tuple(range(6, 20)),
        turbidity: float = 3.0,
        ground_albedo: float = 0.2,
        sky_calibration: Any = "clearsky",
        ground: Ground | None = None,
        leaf_reflectance: Sequence[float] = (0.08, 0.20, 0.05),
    ) -> None:
        if not isinstance(site, Site):
            raise ParameterError(f"site: must be a polarplane.Site, got {type(site).__name__}")
        if not isinstance(plant, Plant):
            raise ParameterError(f"plant: must be a polarplane.Plant, got {type(plant).__name__}")
        if isinstance(day_of_year, bool) or not 1 <= int(day_of_year) <= 366:
            raise ParameterError(f"day_of_year: must lie in [1, 366], got {day_of_year}")
        if not 1.7 <= float(turbidity) <= 10.0:
            raise ParameterError(f"turbidity: must lie in [1.7, 10], got {turbidity}")
        if not 0.0 <= float(ground_albedo) <= 1.0:
            raise ParameterError(f"ground_albedo: must lie in [0, 1], got {ground_albedo}")
        refl = np.asarray(leaf_reflectance, dtype=np.float64)
        if refl.shape != (3,) or refl.min() < 0.0 or refl.max() > 1.0:
            raise ParameterError(
                f"leaf_reflectance: must be three values in [0, 1], got {leaf_reflectance!r}"
            )
        self.site = site
        self.plant = plant
        self.day_of_year = int(day_of_year)
        self.solar_times = _hours(solar_times)
        self.turbidity = float(turbidity)
        self.ground_albedo = float(ground_albedo)
        self.sky_calibration = sky_calibration
        self.leaf_reflectance = refl
        if ground is None:
            lo, hi = plant.crown_bounds() if len(plant) else (np.zeros(3), np.zeros(3))
            width = float(max(hi[0] - lo[0], hi[1] - lo[1], 0.0))
            extent = max(10.0, 4.0 * width)
            ground = Ground(extent=extent, resolution=0.5, perturbation=0.1, seed=1)
        elif not isinstance(ground, Ground):
            kind = type(ground).__name__
            raise ParameterError(f"ground: must be a polarplane.Ground, got {kind}")
        self.ground = ground
        self._tables: dict[tuple[int, ...], OrientationTable] = {}

    @property
    def hours(self) -> int:
        """Number of hours H."""
        return len(self.solar_times)

    @cached_property
    def _sun_hours(self) -> Sun:
        """The suns of all hours as one vectorised Sun (pvlib SPA, one call)."""
        return sun_position(self.site, self.day_of_year, self.solar_times)

    @cached_property
    def suns(self) -> list[Sun]:
        """The sun of each hour (pvlib SPA)."""
        return list(self._sun_hours)

    @cached_property
    def sun_directions(self) -> NDArray[np.float64]:
        """(H, 3) unit vectors towards the sun (x east, y north, z up)."""
        return np.array([np.asarray(s.direction, dtype=np.float64) for s in self.suns])

    def _targets(self) -> list[Any]:
        cal = self.sky_calibration
        if isinstance(cal, str) or cal is None:
            return [cal or "none"] * self.hours
        pairs = list(cal)
        if len(pairs) == 2 and all(np.ndim(p) == 0 for p in pairs):
            return [tuple(float(x) for x in pairs)] * self.hours
        if len(pairs) != self.hours:
            raise ParameterError(
                f"sky_calibration: needs one (dhi_lux, dni_lux) pair per hour "
                f"({self.hours}), got {len(pairs)}"
            )
        return [tuple(float(x) for x in p) for p in pairs]

    @cached_property
    def skies(self) -> list[CalibratedSky]:
        """The calibrated sky of each hour (dark for a sun below the horizon)."""
        targets = self._targets()
        # The clear-sky targets of all hours from one vectorised pvlib call
        # (one call per hour cost 10 ms each); the same values, elementwise.
        clear: list[tuple[float, float] | None] = [None] * self.hours
        if "clearsky" in targets:
            dhi, dni = clearsky_illuminance(self.site, self._sun_hours, self.turbidity)
            pairs = zip(np.atleast_1d(dhi), np.atleast_1d(dni), strict=True)
            clear = [(float(a), float(b)) for a, b in pairs]
        return [
            calibrate(PreethamSky(sun, self.turbidity), self.site, target, clearsky_targets=c)
            for sun, target, c in zip(self.suns, targets, clear, strict=True)
        ]

    @cached_property
    def sun_normal_xyz(self) -> NDArray[np.float64]:
        """(H, 3) XYZ illuminance of the direct beam on a surface facing the sun [lux]."""
        return np.array(
            [
                np.asarray(s.sun_normal_xyz, dtype=np.float64) if sd[2] > 0 else np.zeros(3)
                for s, sd in zip(self.skies, self.sun_directions, strict=True)
            ]
        )

    @cached_property
    def open_ground_xyz(self) -> NDArray[np.float64]:
        """(H, 3) XYZ illuminance on the open horizontal ground, sky plus sun [lux]."""
        return np.array([horizontal_illuminance(s) for s in self.skies])

    @cached_property
    def diffuse_horizontal_xyz(self) -> NDArray[np.float64]:
        """(H, 3) XYZ illuminance of the open sky on a horizontal surface [lux]."""
        beam = self.sun_normal_xyz * np.maximum(self.sun_directions[:, 2:3], 0.0)
        return self.open_ground_xyz - beam

    def table(
        self,
        rings: int = 32,
        sectors: int = 64,
        stacks: int = DEFAULT_STACKS,
        slices: int = DEFAULT_SLICES,
        dome_level: int = DEFAULT_DOME_LEVEL,
    ) -> OrientationTable:
        """The orientation table of this scene's skies (built once per parameters)."""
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

    def __repr__(self) -> str:
        t = self.solar_times
        return (
            f"Scene(site=({self.site.latitude:g}, {self.site.longitude:g}), "
            f"day_of_year={self.day_of_year}, solar_times={t.min():g}..{t.max():g} h "
            f"({self.hours}), leaves={len(self.plant)}, turbidity={self.turbidity:g}, "
            f"ground_albedo={self.ground_albedo:g}, sky_calibration={self.sky_calibration!r})"
        )
