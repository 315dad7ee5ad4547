"""The sky dome: the paper's triangulated hemisphere (Vicent et al. §2.1).

Level 0 is the upper half of an octahedron (the zenith and four horizon
points, four triangles); each level splits every triangle in four at its edge
midpoints pushed to the unit sphere, keeping the hierarchy. A direction is
located by descending from the level-0 triangles to the finest level, and a
value there is the barycentric interpolation of its triangle's vertex values.

The dome never knows the sky model: it holds vertex positions, and an hour's
sky is an ``(V, 3)`` array of XYZ values at its vertices, computed by any sky
model and passed in. See ``docs/sky-dome.md`` for the accuracy by level.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property, lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from .errors import ParameterError
from .sky.many import skies_xyz

__all__ = ["DEFAULT_DOME_LEVEL", "MAX_DOME_LEVEL", "SkyDome"]

#: The finest level a dome may have (4 * 4**9 triangles).
MAX_DOME_LEVEL = 9

#: The default level, chosen from the interpolation error against the exact
#: Preetham model in docs/sky-dome.md.
DEFAULT_DOME_LEVEL = 5


def as_directions(directions: ArrayLike, name: str = "directions") -> NDArray[np.float64]:
    """``directions`` as a C-contiguous ``(N, 3)`` float array (one (3,) vector is accepted)."""
    arr = np.asarray(directions, dtype=np.float64)
    if arr.ndim == 1 and arr.shape == (3,):
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ParameterError(f"{name}: must have shape (N, 3), got {arr.shape}")
    finite = np.isfinite(arr).all(axis=1)
    if not finite.all():
        i = int(np.argmin(finite))
        raise ParameterError(f"{name}: row {i} is not finite: {arr[i].tolist()}")
    return np.ascontiguousarray(arr)


class SkyDome:
    """The hierarchical triangulation of the upper hemisphere.

    Parameters
    ----------
    level:
        The finest subdivision level, 0 to 9. Level ``l`` has ``4 * 4**l``
        triangles and ``2 * 4**l + 2**(l + 1) + 1`` vertices.

    Notes
    -----
    Directions below the horizon (z < 0) are clamped to the horizon point of
    the same azimuth (straight down goes to +x) and flagged by
    :meth:`locate_full`; the dome holds no values below the horizon.
    """

    def __init__(self, level: int = DEFAULT_DOME_LEVEL) -> None:
        self._core = _core.SkyDome(_checked_level(level))
        self._vertices = self._core.vertices()
        self._vertices.setflags(write=False)

    @classmethod
    def shared(cls, level: int = DEFAULT_DOME_LEVEL) -> SkyDome:
        """The dome of ``level``, built once per process and shared (a dome
        never changes once built): what orientation tables built from a level
        use. A level-5 dome takes 6-10 ms to build."""
        return _shared_dome(_checked_level(level))

    @property
    def level(self) -> int:
        """The finest level."""
        return self._core.level

    @property
    def vertices(self) -> NDArray[np.float64]:
        """Vertex positions, (V, 3) unit vectors [-] (x east, y north, z up), all levels.

        Level ``l`` uses the first :meth:`vertex_count` ``(l)`` of them.
        """
        return self._vertices

    def vertex_count(self, level: int | None = None) -> int:
        """Number of vertices used by ``level`` (default: the finest)."""
        return self._core.vertex_count(self.level if level is None else self._level(level))

    def triangles(self, level: int | None = None) -> NDArray[np.uint32]:
        """Triangles of ``level`` (default: the finest) as (T, 3) vertex indices.

        Counter-clockwise seen from outside; triangle ``t`` of level ``l`` has
        children ``4t .. 4t+3`` in level ``l + 1``.
        """
        return self._core.triangles(self.level if level is None else self._level(level))

    def _level(self, level: int) -> int:
        if not 0 <= int(level) <= self.level:
            raise ParameterError(f"level: must lie in [0, {self.level}], got {level}")
        return int(level)

    def locate(self, directions: ArrayLike) -> tuple[NDArray[np.uint32], NDArray[np.float64]]:
        """The finest-level triangle of each direction and its barycentric weights.

        Parameters
        ----------
        directions:
            (N, 3) direction vectors [-] of any finite non-zero length (each
            is normalised first, so 1e-300 or 1e300 long is as good as unit).

        Returns
        -------
        (triangles (N,), weights (N, 3)); the weights sum to 1 and belong to
        the vertices ``self.triangles()[triangles]``.
        """
        tri, _, weights, _ = self._core.locate(as_directions(directions))
        return tri, weights

    def locate_full(
        self, directions: ArrayLike
    ) -> tuple[NDArray[np.uint32], NDArray[np.uint32], NDArray[np.float64], NDArray[np.bool_]]:
        """As :meth:`locate`, plus vertex indices (N, 3) and the below-horizon flag (N,).

        Returns (triangles, vertices, weights, below_horizon).
        """
        return self._core.locate(as_directions(directions))

    def sample(self, sky: Any) -> NDArray[np.float64]:
        """The sky's CIE XYZ at every vertex, (V, 3) [cd/m^2], ready for :meth:`interpolate`.

        ``sky`` is any sky model with ``xyz(directions)`` (e.g. :class:`PreethamSky`).
        Sky models return 0 at and below the horizon, so the horizon vertices
        (z = 0) are evaluated at the limit from above (z = 1e-9); otherwise the
        lowest row of triangles would fade to black.
        """
        return np.ascontiguousarray(np.asarray(sky.xyz(self._sample_directions), dtype=np.float64))

    def sample_many(self, skies: Sequence[Any]) -> NDArray[np.float64]:
        """:meth:`sample` of every sky, (H, V, 3) [cd/m^2]: equal to stacking
        ``sample(sky)`` up to rounding, and faster for Preetham skies of one
        turbidity (the hours of a day), which are evaluated together
        (:func:`polarplane.sky.many.skies_xyz`)."""
        if len(skies) == 0:
            raise ParameterError("skies: needs at least one sky")
        return np.ascontiguousarray(skies_xyz(skies, self._sample_directions), dtype=np.float64)

    @cached_property
    def _sample_directions(self) -> NDArray[np.float64]:
        """The vertices, those on the horizon raised to z = 1e-9 (see :meth:`sample`)."""
        d = self._vertices.copy()
        d[d[:, 2] <= 0.0, 2] = 1e-9
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        d.setflags(write=False)
        return d

    def interpolate(self, directions: ArrayLike, values: ArrayLike) -> NDArray[np.float64]:
        """Barycentric interpolation of per-vertex values at ``directions``.

        Parameters
        ----------
        directions:
            (N, 3) direction vectors [-] of any finite non-zero length, as
            :meth:`locate` takes them.
        values:
            (V, 3) values at every vertex, e.g. CIE XYZ luminance [cd/m^2].

        Returns
        -------
        (N, 3) interpolated values, in the unit of ``values``.
        """
        vals = as_directions(values, "values")
        if vals.shape[0] != self._vertices.shape[0]:
            raise ParameterError(
                f"values: must have one row per vertex ({self._vertices.shape[0]}), "
                f"got {vals.shape[0]}"
            )
        return self._core.interpolate(as_directions(directions), vals)

    def __reduce__(self) -> tuple[type[SkyDome], tuple[int]]:
        """Pickling and ``copy.deepcopy``: the dome of the same level, built
        again (the same vertices and triangles bit for bit, its arrays
        read-only as a new dome's)."""
        return (type(self), (self.level,))

    def __repr__(self) -> str:
        return f"SkyDome(level={self.level})"


def _checked_level(level: object) -> int:
    """``level`` as an int in [0, MAX_DOME_LEVEL], or ParameterError."""
    if isinstance(level, bool) or not isinstance(level, int | np.integer):
        raise ParameterError(f"level: must be an integer, got {level!r}")
    if not 0 <= int(level) <= MAX_DOME_LEVEL:
        raise ParameterError(f"level: must lie in [0, {MAX_DOME_LEVEL}], got {level}")
    return int(level)


@lru_cache(maxsize=MAX_DOME_LEVEL + 1)
def _shared_dome(level: int) -> SkyDome:
    return SkyDome(level)
