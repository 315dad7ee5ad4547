"""The polar plane: form factors from rings and sectors of equal form factor (§2.2).

A plane at unit distance above a receiving point, parallel to it, is cut into
``n`` rings of equal form factor ``1/n`` (ring ``k``'s outer radius
``sqrt((k+1)/(n-k-1))``, 0-based, the last reaching to infinity) and ``m``
equal-angle sectors per ring, each of form factor ``1/(n m)``. A sector's
centre lies on its mid-angle ray at radius ``sqrt((k+1/2)/(n-k-1/2))``, the
circle that halves its form factor. A polygon's form factor is the number of
sector centres inside its central projection, times ``1/(n m)``.

All geometry is in the receiver's local frame: receiver at the origin, normal
+z, sector angles from local +x towards local +y (the ``t`` and ``b`` of the
core's tangent frame). See ``docs/polar-plane.md``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from .dome import as_directions
from .errors import ParameterError

__all__ = ["MAX_RINGS", "MAX_SECTORS", "PolarPlane", "polygon_form_factor"]

#: Largest number of rings, of sectors per ring, and of cells in all.
MAX_RINGS = 4096
MAX_SECTORS = 4096
MAX_CELLS = 1 << 22


def _as_polygon(polygon: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(polygon, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 3:
        raise ParameterError(f"polygon: must have shape (K, 3) with K >= 3, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError("polygon: must be finite")
    return np.ascontiguousarray(arr)


def _count(name: str, value: object, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ParameterError(f"{name}: must be an integer, got {value!r}")
    if not 1 <= int(value) <= hi:
        raise ParameterError(f"{name}: must lie in [1, {hi}], got {value}")
    return int(value)


class PolarPlane:
    """A polar plane of ``rings`` x ``sectors`` cells of equal form factor.

    Parameters
    ----------
    rings:
        Number of rings n [-], 1 to 4096.
    sectors:
        Number of sectors per ring m [-], 1 to 4096; n * m at most 2**22.

    Every cell's form factor is 1 / (n m) [-]; radii on the plane are at
    unit height above the receiver, so dimensionless [-].

    Raises
    ------
    ParameterError
        ``rings`` or ``sectors`` not an integer (``2.5``, ``True``) or out of
        range, or n * m above 2**22.
    """

    def __init__(self, rings: int = 32, sectors: int = 64) -> None:
        n = _count("rings", rings, MAX_RINGS)
        m = _count("sectors", sectors, MAX_SECTORS)
        if n * m > MAX_CELLS:
            raise ParameterError(
                f"rings: rings * sectors must be at most {MAX_CELLS}, got {n} * {m}"
            )
        self._core = _core.PolarPlane(n, m)

    @property
    def rings(self) -> int:
        """Number of rings n."""
        return self._core.rings

    @property
    def sectors(self) -> int:
        """Number of sectors per ring m."""
        return self._core.sectors

    @property
    def cell_form_factor(self) -> float:
        """Form factor of every cell, 1 / (n m) [-]."""
        return 1.0 / (self.rings * self.sectors)

    @property
    def ring_radii(self) -> NDArray[np.float64]:
        """Outer radius of each ring on the plane at unit height, (n,) [-]; the last is inf."""
        return self._core.ring_radii()

    @property
    def center_radii(self) -> NDArray[np.float64]:
        """Radius of each ring's centre circle on the plane at unit height, (n,) [-]."""
        return self._core.center_radii()

    @property
    def mid_angles_deg(self) -> NDArray[np.float64]:
        """Mid angle of each sector, (m,) [deg], from local +x towards +y."""
        m = self.sectors
        return (np.arange(m) + 0.5) * 360.0 / m

    @property
    def sector_directions(self) -> NDArray[np.float64]:
        """Unit direction of each sector centre in the local frame, (n*m, 3), ring-major."""
        return self._core.sector_directions()

    def sector_of(self, directions: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """The (ring, sector) each local direction passes through.

        Parameters
        ----------
        directions:
            (N, 3) direction vectors [-] in the local frame.

        Returns
        -------
        (ring (N,), sector (N,)), both -1 where the direction is not above the
        tangent plane (z <= 0). The flat cell index is ``ring * m + sector``.
        """
        return self._core.sector_of(as_directions(directions))

    def form_factor(self, polygon: ArrayLike) -> float:
        """The polar-plane form factor from the receiver to ``polygon`` [-].

        Parameters
        ----------
        polygon:
            (K, 3) vertices [m, any consistent unit] in the local frame
            (receiver at the origin, normal +z), in either order.

        Returns
        -------
        The number of sector centres inside the polygon's central projection
        (after clipping what lies behind the tangent plane), times 1/(n m) [-].

        Raises
        ------
        ParameterError
            ``polygon`` not of shape (K, 3) with K >= 3, not finite, or not
            flat (as :func:`polygon_form_factor`).
        """
        return self._core.form_factor(_as_polygon(polygon))

    def cover(self, polygon: ArrayLike, mask: NDArray[np.bool_]) -> int:
        """Marks in ``mask`` (n*m bools, ring-major, modified in place) the cells
        whose centres ``polygon`` covers; returns how many were newly marked."""
        if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.ndim != 1:
            raise ParameterError("mask: must be a 1-D numpy bool array")
        if mask.shape[0] != self.rings * self.sectors:
            raise ParameterError(
                f"mask: must have rings * sectors = {self.rings * self.sectors} entries, "
                f"got {mask.shape[0]}"
            )
        return self._core.cover(_as_polygon(polygon), mask)

    def __repr__(self) -> str:
        return f"PolarPlane(rings={self.rings}, sectors={self.sectors})"


def polygon_form_factor(polygon: ArrayLike) -> float:
    """The exact point-to-polygon form factor [-] (Lambert's formula).

    ``F = 1/(2 pi) |sum_i beta_i n . (r_i x r_(i+1)) / |r_i x r_(i+1)||``, with
    ``beta_i`` the angle between consecutive vertex vectors, after clipping
    what lies behind the receiver's tangent plane (as :meth:`PolarPlane.form_factor`).

    Parameters
    ----------
    polygon:
        (K, 3) vertices in the receiver's local frame (receiver at the origin,
        normal +z) [m, or any length unit: the form factor is scale-free],
        either order; a flat, simple polygon. Flat means no vertex farther
        from the best-fit plane (through the vertices' mean, normal to
        their vector area A) than 1 % of the size ``sqrt(|A|)``, the
        flatness a plant's given leaves must have; rounding stays far
        below. A polygon warped less than that gives the form factor of the
        surface its edges bound (Lambert's sum depends on the edges only:
        either triangulation of a warped quad gives the same), as long as
        the receiver sees none of it from behind.

    Returns
    -------
    The form factor F [-], in [0, 1] for a flat, simple polygon; 0 for one
    wholly behind the tangent plane.

    Raises
    ------
    ParameterError
        ``polygon`` not of shape (K, 3) with K >= 3, not finite, or not
        flat (naming the vertex, its distance from the plane and the
        polygon's size, in the polygon's length unit). Simplicity is not
        checked.
    """
    return _core.polygon_form_factor(_as_polygon(polygon))
