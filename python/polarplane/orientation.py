"""The orientation table: polar planes precomputed for a grid of normals (§2.3, §2.4).

Orientations ``(theta_i, phi_j)`` cover the whole sphere of normals:
``theta_i = i * 90 / stacks`` degrees for ``i = 0 .. 2 stacks`` (zenith to
nadir; the paper's step continued below the horizon, since leaves face
downwards too) and ``phi_j = 360 j / slices`` degrees (from east towards
north). The normal is ``(sin theta cos phi, sin theta sin phi, cos theta)``.

For each orientation and sector, the sector centre's world direction either
points above the horizon, and then the dome triangle it falls in and its
barycentric weights are stored (hour-independent "daylight coefficients"),
or below it, and then it sees the open ground of luminance
``albedo * E_h / pi`` with ``E_h`` the hour's horizontal illuminance on the
open ground (sky plus sun). An hour's sector luminances and the unoccluded
illuminance ``E = pi / (n m) * sum_s L_s`` are then only a product with that
hour's dome vertex values. The sun is not spread into sectors: it is a
separate directional source. See ``docs/orientation-table.md``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._checks import flag, number
from .dome import DEFAULT_DOME_LEVEL, SkyDome, as_directions
from .errors import ParameterError
from .polar_plane import PolarPlane, _count

__all__ = ["DEFAULT_SLICES", "DEFAULT_STACKS", "OrientationTable"]

#: Default theta steps per quarter turn (10 deg) and phi steps per turn (10 deg);
#: chosen from the interpolation error in docs/orientation-table.md.
DEFAULT_STACKS = 9
DEFAULT_SLICES = 36


def _vertex_xyz(values: ArrayLike, vertices: int) -> NDArray[np.float64]:
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim == 2:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (vertices, 3):
        raise ParameterError(
            f"vertex_xyz: must have shape (hours, {vertices}, 3), got {np.shape(values)}"
        )
    if not np.all(np.isfinite(arr)):
        raise ParameterError("vertex_xyz: must be finite")
    _non_negative("vertex_xyz", arr, "(hour, vertex, channel)", "cd/m^2")
    return np.ascontiguousarray(arr)


def _non_negative(name: str, arr: NDArray[np.float64], where: str, unit: str) -> None:
    """ParameterError naming the first negative entry of ``arr`` (by its
    ``where`` index): no light has a negative luminance, illuminance or
    tristimulus value, and a sign slip would pass into every sector."""
    if np.any(arr < 0.0):
        first = np.unravel_index(int(np.argmax(arr < 0.0)), arr.shape)
        at = ", ".join(str(int(i)) for i in first)
        raise ParameterError(
            f"{name}: must be >= 0 [{unit}], got {float(arr[first])!r} at {where} = ({at})"
        )


def _ground(values: ArrayLike, hours: int) -> NDArray[np.float64]:
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full((hours, 3), float(arr))
    elif arr.ndim == 1:
        arr = np.repeat(arr[:, None], 3, axis=1)
    if arr.shape != (hours, 3):
        raise ParameterError(
            f"ground_illuminance: must have shape ({hours}, 3) or ({hours},), "
            f"got {np.shape(values)}"
        )
    if not np.all(np.isfinite(arr)):
        raise ParameterError("ground_illuminance: must be finite")
    _non_negative("ground_illuminance", arr, "(hour, channel)", "lux")
    return np.ascontiguousarray(arr)


class OrientationTable:
    """Polar planes of a grid of orientations under a set of hourly skies.

    Parameters
    ----------
    dome:
        The :class:`SkyDome` whose vertices the sky values belong to (or its level).
    vertex_xyz:
        (hours, V, 3) CIE XYZ sky luminance at every dome vertex [cd/m^2],
        finite and >= 0.
    ground_illuminance:
        Horizontal illuminance on the open ground per hour, sky plus sun,
        (hours, 3) XYZ or (hours,) [lux], finite and >= 0; a (hours,) value
        Y is taken as XYZ = (Y, Y, Y).
    albedo:
        Ground reflectance [-], 0 to 1.
    rings, sectors:
        The polar plane (see :class:`PolarPlane`).
    stacks, slices:
        The orientation grid: theta steps of 90/stacks deg (1 to 180), phi
        steps of 360/slices deg (1 to 720).
    """

    def __init__(
        self,
        dome: SkyDome | int,
        vertex_xyz: ArrayLike,
        ground_illuminance: ArrayLike,
        albedo: float = 0.2,
        *,
        rings: int = 32,
        sectors: int = 64,
        stacks: int = DEFAULT_STACKS,
        slices: int = DEFAULT_SLICES,
    ) -> None:
        self.dome = dome if isinstance(dome, SkyDome) else SkyDome.shared(dome)
        PolarPlane(rings, sectors)  # validates rings and sectors with the Python messages
        stacks, slices = OrientationTable._grid(stacks, slices)
        values = _vertex_xyz(vertex_xyz, self.dome.vertices.shape[0])
        ground = _ground(ground_illuminance, values.shape[0])
        albedo = self._albedo(albedo)
        self._core = _core.OrientationTable(
            self.dome._core, rings, sectors, stacks, slices, values, ground, albedo
        )

    @classmethod
    def _wrap(cls, dome: SkyDome, core: Any) -> OrientationTable:
        """A table around an already built core table."""
        table = cls.__new__(cls)
        table.dome = dome
        table._core = core
        return table

    @staticmethod
    def _albedo(albedo: float) -> float:
        return number("albedo", albedo, 0.0, 1.0, "[-]")

    @staticmethod
    def _grid(stacks: int, slices: int) -> tuple[int, int]:
        """The orientation grid's ``stacks`` (1 to 180) and ``slices`` (1 to 720), checked."""
        return _count("stacks", stacks, 180), _count("slices", slices, 720)

    @classmethod
    def from_skies(
        cls,
        skies: Sequence[Any],
        *,
        dome: SkyDome | int = DEFAULT_DOME_LEVEL,
        albedo: float = 0.2,
        ground_illuminance: ArrayLike | None = None,
        rings: int = 32,
        sectors: int = 64,
        stacks: int = DEFAULT_STACKS,
        slices: int = DEFAULT_SLICES,
    ) -> OrientationTable:
        """A table from sky models (one per hour, e.g. :class:`PreethamSky`).

        Each sky is sampled at the dome's vertices (:meth:`SkyDome.sample_many`). Unless
        ``ground_illuminance`` [lux] is given, the open ground's horizontal
        illuminance is the sky's diffuse part (a 128 x 256 polar-plane
        quadrature of the model itself) plus the sun's beam,
        ``sky.sun_normal_xyz * max(0, sun z)``.
        """
        dome = dome if isinstance(dome, SkyDome) else SkyDome.shared(dome)
        if len(skies) == 0:
            raise ParameterError("skies: needs at least one sky")
        values = dome.sample_many(skies)
        if ground_illuminance is None:
            ground_illuminance = np.stack([horizontal_illuminance(s) for s in skies])
        return cls(
            dome,
            values,
            ground_illuminance,
            albedo,
            rings=rings,
            sectors=sectors,
            stacks=stacks,
            slices=slices,
        )

    def with_sky(
        self, vertex_xyz: ArrayLike, ground_illuminance: ArrayLike, albedo: float = 0.2
    ) -> OrientationTable:
        """The same geometry under other hours: costs only the hourly product."""
        values = _vertex_xyz(vertex_xyz, self.dome.vertices.shape[0])
        ground = _ground(ground_illuminance, values.shape[0])
        core = self._core.with_sky(values, ground, self._albedo(albedo))
        return OrientationTable._wrap(self.dome, core)

    # --- parameters --------------------------------------------------------

    @property
    def rings(self) -> int:
        """Rings n of every orientation's polar plane."""
        return self._core.rings

    @property
    def sectors(self) -> int:
        """Sectors m per ring."""
        return self._core.sectors

    @property
    def stacks(self) -> int:
        """Theta steps per quarter turn."""
        return self._core.stacks

    @property
    def slices(self) -> int:
        """Phi steps per turn."""
        return self._core.slices

    @property
    def hours(self) -> int:
        """Number of hours (skies)."""
        return self._core.hours

    @property
    def memory_bytes(self) -> int:
        """Memory held by the table [bytes]."""
        return self._core.memory_bytes

    @property
    def key(self) -> dict[str, int]:
        """What identifies the table: parameters and the hash of its sky inputs."""
        return {
            "rings": self.rings,
            "sectors": self.sectors,
            "stacks": self.stacks,
            "slices": self.slices,
            "dome_level": self._core.dome_level,
            "hours": self.hours,
            "sky_hash": self._core.sky_hash,
        }

    @staticmethod
    def key_for(
        dome: SkyDome | int,
        vertex_xyz: ArrayLike,
        ground_illuminance: ArrayLike,
        albedo: float = 0.2,
        *,
        rings: int = 32,
        sectors: int = 64,
        stacks: int = DEFAULT_STACKS,
        slices: int = DEFAULT_SLICES,
    ) -> dict[str, int]:
        """The :attr:`key` a table of these inputs would have, without building it:
        pass it to :meth:`load` as ``expect`` to refuse a file made for another sky."""
        dome = dome if isinstance(dome, SkyDome) else SkyDome.shared(dome)
        PolarPlane(rings, sectors)  # validates rings and sectors as the constructor does
        stacks, slices = OrientationTable._grid(stacks, slices)
        values = _vertex_xyz(vertex_xyz, dome.vertices.shape[0])
        ground = _ground(ground_illuminance, values.shape[0])
        albedo = OrientationTable._albedo(albedo)
        return {
            "rings": rings,
            "sectors": sectors,
            "stacks": stacks,
            "slices": slices,
            "dome_level": dome.level,
            "hours": values.shape[0],
            "sky_hash": _core.orientation_sky_hash(dome.level, values, ground, albedo),
        }

    def index(self, i: int, j: int) -> int:
        """Flat index of orientation (theta row i, phi column j)."""
        for name, value in (("i", i), ("j", j)):
            if isinstance(value, bool) or not isinstance(value, int | np.integer):
                raise ParameterError(f"(i, j): {name} must be an integer, got {value!r}")
        i, j = int(i), int(j)
        if not 0 <= i <= 2 * self.stacks or not 0 <= j < self.slices:
            raise ParameterError(
                f"(i, j): must lie in [0, {2 * self.stacks}] x [0, {self.slices - 1}], "
                f"got ({i}, {j})"
            )
        return i * self.slices + j

    # --- the table ---------------------------------------------------------

    @property
    def normals(self) -> NDArray[np.float64]:
        """Unit normal of every orientation, (O, 3), O = (2 stacks + 1) * slices."""
        return self._core.normals()

    @property
    def angles_deg(self) -> NDArray[np.float64]:
        """(theta, phi) of every orientation, (O, 2) [deg]: theta from the zenith,
        phi from east (+x) counter-clockwise towards north (+y), so the normal is
        (sin theta cos phi, sin theta sin phi, cos theta). Not the sun's azimuth
        convention (:attr:`Sun.azimuth_deg`: from north, clockwise)."""
        return np.degrees(self._core.angles())

    @property
    def illuminance(self) -> NDArray[np.float64]:
        """Unoccluded sky illuminance (with ground reflection) of every orientation
        and hour, (O, H) [lux] (the Y of :attr:`illuminance_xyz`)."""
        return self._core.illuminance()[:, :, 1]

    @property
    def illuminance_xyz(self) -> NDArray[np.float64]:
        """Unoccluded XYZ illuminance, (O, H, 3) [lux]."""
        return self._core.illuminance()

    def sector_luminance(self, index: int) -> NDArray[np.float64]:
        """XYZ luminance seen through each sector of orientation ``index`` per hour,
        (n*m, H, 3) [cd/m^2], ring-major."""
        return self._core.sector_luminance(self._orientation(index))

    def sector_samples(self, index: int) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """The hour-independent part of orientation ``index``: dome vertices
        (n*m, 3), -1 where the sector sees the ground, and their weights (n*m, 3)."""
        return self._core.samples(self._orientation(index))

    def _orientation(self, index: int) -> int:
        """``index`` as a flat orientation index, or ParameterError naming the range."""
        count = (2 * self.stacks + 1) * self.slices
        if isinstance(index, bool) or not isinstance(index, int | np.integer):
            raise ParameterError(f"index: must be an integer, got {index!r}")
        if not 0 <= int(index) < count:
            raise ParameterError(f"index: must lie in [0, {count - 1}], got {index}")
        return int(index)

    def interpolate_illuminance(self, normals: ArrayLike) -> NDArray[np.float64]:
        """Unoccluded illuminance of arbitrary normals (L, 3) [-] (any finite non-zero
        length), (L, H) [lux]: bilinear between the four neighbouring orientations
        (paper §2.4)."""
        return self._core.interpolate_illuminance(as_directions(normals, "normals"))[:, :, 1]

    def interpolate_plane(
        self, normals: ArrayLike, mode: str = "direct", xyz: bool = False
    ) -> NDArray[np.float64]:
        """Per-sector luminances of each normal's polar plane per hour,
        (L, n*m, H) [cd/m^2] (or (L, n*m, H, 3) XYZ with ``xyz=True``).

        ``mode="neighbours"`` is the paper's: each sector index blended from
        the four neighbouring orientations. ``mode="direct"`` (the default)
        locates the leaf's own sector centres in the dome, which is as cheap
        and avoids the tangent-frame flip across horizontal normals measured
        in docs/orientation-table.md.
        """
        if mode not in ("direct", "neighbours"):
            raise ParameterError(f"mode: must be 'direct' or 'neighbours', got {mode!r}")
        xyz = flag("xyz", xyz)
        out = self._core.interpolate_plane(as_directions(normals, "normals"), mode == "direct")
        return out if xyz else out[..., 1]

    def illuminance_through(
        self, normal: ArrayLike, mask: NDArray[np.bool_] | None = None
    ) -> NDArray[np.float64]:
        """Illuminance per hour (H,) [lux] on a leaf of ``normal`` (3,) [-] (any finite
        non-zero length) through the sectors of its own plane that ``mask`` (n*m bools,
        True = occluded; numbers or text are refused, not cast) leaves open."""
        if mask is not None:
            given = np.asarray(mask)
            if given.dtype != np.bool_:
                # A cast would read 0.3 (a visible fraction) or "False" as occluded.
                raise ParameterError(
                    f"mask: must be booleans (True = occluded), got dtype {given.dtype}"
                )
            mask = np.ascontiguousarray(given)
            if mask.shape != (self.rings * self.sectors,):
                raise ParameterError(
                    f"mask: must have shape ({self.rings * self.sectors},), got {mask.shape}"
                )
        return self._core.illuminance_through(as_directions(normal, "normal"), mask)[:, 1]

    # --- files -------------------------------------------------------------

    def save(self, path: str | os.PathLike[str]) -> None:
        """Writes the table: a header line with the parameters and the sky hash,
        then the sky inputs and illuminances."""
        self._core.save(os.fspath(path))

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        expect: OrientationTable | dict[str, int] | None = None,
    ) -> OrientationTable:
        """Reads a table written by :meth:`save`.

        With ``expect`` (a table or its :attr:`key`), a file built with other
        parameters or another sky raises ParameterError saying what differs.
        """
        key = expect.key if isinstance(expect, OrientationTable) else expect
        core = _core.OrientationTable.load(os.fspath(path), key)
        return cls._wrap(SkyDome.shared(core.dome_level), core)

    def __repr__(self) -> str:
        return (
            f"OrientationTable(rings={self.rings}, sectors={self.sectors}, "
            f"stacks={self.stacks}, slices={self.slices}, hours={self.hours})"
        )


@lru_cache(maxsize=4)
def _upward_centres(rings: int, sectors: int) -> NDArray[np.float64]:
    """The sector centres of an upward ``rings x sectors`` plane, built once
    per size (read-only)."""
    d = np.array(PolarPlane(rings, sectors).sector_directions, dtype=np.float64)
    d.flags.writeable = False
    return d


def horizontal_illuminance(sky: Any, rings: int = 128, sectors: int = 256) -> NDArray[np.float64]:
    """Horizontal XYZ illuminance on the open ground, sky plus sun [lux].

    The sky part is the polar-plane quadrature ``pi * mean(L)`` over the
    centres of a ``rings x sectors`` upward plane, of the model itself; the
    sun part is ``sky.sun_normal_xyz * max(0, sun z)``.
    """
    directions = _upward_centres(int(rings), int(sectors))
    diffuse = np.pi * np.asarray(sky.xyz(directions), dtype=float).mean(axis=0)
    sun_z = max(0.0, float(np.asarray(sky.sun.direction)[2]))
    return diffuse + np.asarray(sky.sun_normal_xyz, dtype=float) * sun_z
