"""The ground: a quadrilateral mesh on z = 0 with randomly perturbed vertices.

The paper (§4): "The ground is a quadrilateral mesh defined on the XY plane.
The vertices have been randomly perturbed, so that we can simulate certain
reflection conditions that affect both its color and the shadow cast by the
tree." :class:`Ground` is that mesh: a square of side ``extent`` centred on the
origin (the tree's foot), cut into square cells of side ``resolution``, whose
interior vertices move in the plane by up to ``perturbation`` along x and y
and, optionally, by up to ``height_jitter`` along z. The in-plane moves vary
the cells' shapes and so how the shadow's edge falls on them; the height
jitter tilts the quads' normals, which varies the reflected light. Boundary
vertices stay on the square's edges (and at z = 0), so the extent is exact.

The perturbation is drawn with numpy's PCG64 generator seeded by ``seed``
(one sequential draw, no threads): the same seed gives the same mesh.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ._checks import FixedInputs, number, whole
from .errors import ParameterError

__all__ = ["Ground"]


#: The most cells a ground may have per side.
MAX_CELLS_PER_SIDE = 4096


def _positive(name: str, value: float, unit: str) -> float:
    v = number(name, value, unit=unit)
    if v <= 0:
        raise ParameterError(f"{name}: must be > 0 {unit}, got {value!r}")
    return v


class Ground(FixedInputs):
    """A perturbed quad mesh on z = 0, centred on the origin.

    Args:
        extent: side of the square [m], centred on (0, 0).
        resolution: side of a cell before perturbation [m]; the number of cells
            per side is ``round(extent / resolution)`` (at least 1).
        perturbation: largest in-plane move of an interior vertex along x and
            along y [m], in [0, cell / 2) so that quads stay simple, the cell
            being ``extent / cells`` (the resolution rounded to divide the extent).
        height_jitter: largest move along z of an interior vertex [m], >= 0
            (default 0: the ground is exactly the plane z = 0).
        seed: seed of the random moves.

    Attributes:
        vertices: (V, 3) vertex positions [m].
        quads: (Q, 4) vertex indices per cell, counter-clockwise seen from above.
        triangles: (2Q, 3) each quad split into two counter-clockwise
            triangles along an inner diagonal, (0, 2) where it is inside.
        normals: (V, 3) unit vertex normals (area-weighted mean of the
            adjacent triangles' normals).
        quad_normals: (Q, 3) unit normals of the quads (Newell's method).
        quad_areas: (Q,) areas [m^2].
        cells: cells per side.

    The mesh is made once from the inputs, which are fixed after: setting
    any of the parameters or arrays above raises AttributeError (make
    another Ground).

    Raises ParameterError for an extent or resolution that is not > 0 [m],
    more than 4096 cells per side, a perturbation outside [0, half a cell)
    or a height jitter < 0 [m], or a seed that is not a whole number >= 0.
    """

    _fixed = frozenset(
        (
            "extent",
            "resolution",
            "perturbation",
            "height_jitter",
            "seed",
            "cells",
            "vertices",
            "quads",
            "triangles",
            "normals",
            "quad_normals",
            "quad_areas",
        )
    )

    def __init__(
        self,
        extent: float = 20.0,
        resolution: float = 0.5,
        perturbation: float = 0.1,
        height_jitter: float = 0.0,
        seed: int = 1,
    ):
        self.extent = _positive("extent", extent, "m")
        self.resolution = _positive("resolution", resolution, "m")
        n = max(1, round(self.extent / self.resolution))
        if n > MAX_CELLS_PER_SIDE:
            raise ParameterError(
                f"resolution: gives {n} cells per side (extent / resolution); "
                f"at most {MAX_CELLS_PER_SIDE}"
            )
        cell = self.extent / n
        p = number("perturbation", perturbation, unit="m")
        if not 0.0 <= p < 0.5 * cell:
            raise ParameterError(
                f"perturbation: must lie in [0, {0.5 * cell:g}) m (half a cell), "
                f"got {perturbation!r}"
            )
        h = number("height_jitter", height_jitter, 0.0, unit="m")
        self.cells = n
        self.perturbation = p
        self.height_jitter = h
        self.seed = whole("seed", seed, 0)

        # The regular grid, then the random moves of interior vertices.
        t = np.linspace(-0.5 * self.extent, 0.5 * self.extent, n + 1)
        x, y = np.meshgrid(t, t, indexing="xy")  # row j = y index, column i = x index
        z = np.zeros_like(x)
        rng = np.random.default_rng(self.seed)
        moves = rng.uniform(-1.0, 1.0, size=(3, n + 1, n + 1))
        interior = np.zeros((n + 1, n + 1), bool)
        interior[1:-1, 1:-1] = True
        x = x + np.where(interior, p * moves[0], 0.0)
        y = y + np.where(interior, p * moves[1], 0.0)
        z = z + np.where(interior, h * moves[2], 0.0)
        self.vertices: NDArray[np.float64] = np.stack([x, y, z], axis=-1).reshape(-1, 3)

        # Cell (i, j) has corners (i, j), (i+1, j), (i+1, j+1), (i, j+1): counter-clockwise from +z.
        j, i = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        v00 = (j * (n + 1) + i).ravel()
        self.quads: NDArray[np.int64] = np.stack(
            [v00, v00 + 1, v00 + n + 2, v00 + n + 1], axis=1
        ).astype(np.int64)
        # Each quad splits along its (0, 2) diagonal unless that diagonal lies
        # outside it (a non-convex quad): then along (1, 3).
        q = self.quads
        xy = self.vertices[:, :2]

        def ccw(
            a: NDArray[np.int64], b: NDArray[np.int64], c: NDArray[np.int64]
        ) -> NDArray[np.bool_]:
            u, w = xy[b] - xy[a], xy[c] - xy[a]
            return u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0] > 0

        first = ccw(q[:, 0], q[:, 1], q[:, 2]) & ccw(q[:, 0], q[:, 2], q[:, 3])
        t1 = np.where(first[:, None], q[:, [0, 1, 2]], q[:, [0, 1, 3]])
        t2 = np.where(first[:, None], q[:, [0, 2, 3]], q[:, [1, 2, 3]])
        self.triangles: NDArray[np.int64] = np.stack([t1, t2], axis=1).reshape(-1, 3)

        corners = self.vertices[q]  # (Q, 4, 3)
        newell = 0.5 * np.cross(corners[:, 2] - corners[:, 0], corners[:, 3] - corners[:, 1])
        self.quad_areas: NDArray[np.float64] = np.linalg.norm(newell, axis=1)
        self.quad_normals: NDArray[np.float64] = newell / self.quad_areas[:, None]

        tri = self.vertices[self.triangles]
        area_vectors = 0.5 * np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normals = np.zeros_like(self.vertices)
        for c in range(3):
            np.add.at(normals, self.triangles[:, c], area_vectors)
        self.normals: NDArray[np.float64] = normals / np.linalg.norm(normals, axis=1)[:, None]
        for a in (
            self.vertices,
            self.quads,
            self.triangles,
            self.normals,
            self.quad_normals,
            self.quad_areas,
        ):
            a.flags.writeable = False
        self._made()

    @property
    def area(self) -> float:
        """Total area of the quads [m^2] (extent^2 when height_jitter is 0)."""
        return float(self.quad_areas.sum())

    def __repr__(self) -> str:
        return (
            f"Ground(extent={self.extent:g} m, resolution={self.resolution:g} m, "
            f"cells={self.cells}x{self.cells}, perturbation={self.perturbation:g} m, "
            f"height_jitter={self.height_jitter:g} m, seed={self.seed})"
        )
