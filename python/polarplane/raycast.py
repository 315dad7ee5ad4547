"""Ray casting against a plant's geometry: the reference integrator and the renderer's core.

A :class:`RayScene` holds leaves (quads or convex polygons, split into
triangles), branches (truncated cones) and ground triangles over a bounding
volume hierarchy (the ``obvhs`` crate's CWBVH; see ``docs/raycast.md``). Its
queries run in the Rust core, in parallel over rays, with the GIL released:

- :meth:`RayScene.occluded`: any-hit test per ray (shadow and visibility rays);
- :meth:`RayScene.closest_hit`: nearest hit per ray (the renderer);
- :meth:`RayScene.sun_visibility`: shadow rays towards the sun;
- :meth:`RayScene.sector_occlusion`: rays through given local directions of
  each receiver (the polar plane's sector centres), as an occlusion mask;
- :meth:`RayScene.hemisphere_visibility`: stratified cosine-weighted sample
  directions over each receiver's hemisphere and which of them see the sky,
  from which :meth:`RayScene.sky_view_factor` and
  :meth:`RayScene.sky_illuminance` integrate any sky model (a Python callable).

Units: lengths and positions [m]; directions are unit vectors in the world
frame (x east, y north, z up) unless named local. Every primitive carries a
kind (``"leaf"``, ``"branch"``, ``"ground"``) and an integer id (its leaf,
branch or ground-triangle index); a ray can skip the primitives of one id
(``ignore_id``), so a leaf's own rays never hit that leaf.

Precision: the BVH is f32 with padded boxes (it only culls); hit distances,
points and normals are computed in f64. Rays leaving a receiver start
:data:`RECEIVER_OFFSET` [m] along its normal.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._checks import whole
from .errors import ParameterError

#: The most shadow-ray points per side of a leaf in :meth:`RayScene.sunlit_fraction`
#: (65 536 per leaf; ``grid = 1e5`` ran out of memory instead).
MAX_SUN_GRID = 256

__all__ = [
    "CHUNK_RAYS",
    "KINDS",
    "MAX_HEMISPHERE_SAMPLES",
    "RECEIVER_OFFSET",
    "RayHits",
    "RayScene",
]

#: Distance [m] a ray leaving a receiver is moved along the receiver's normal.
RECEIVER_OFFSET: float = _core.RAY_RECEIVER_OFFSET

#: Rays per call into the core: long queries run in chunks of this many rays,
#: so Ctrl-C (KeyboardInterrupt) is honoured between chunks.
CHUNK_RAYS: int = 1 << 20

#: Most samples (receivers x strata) one :meth:`RayScene.hemisphere_visibility`
#: call returns (a LimitError past it; :meth:`RayScene.iter_hemisphere_visibility`
#: shrinks its chunks to stay within it).
MAX_HEMISPHERE_SAMPLES: int = _core.MAX_HEMISPHERE_SAMPLES

#: Primitive kinds and their codes in :attr:`RayHits.kind`.
KINDS: dict[str, int] = {"leaf": 0, "branch": 1, "ground": 2}


def _kind_codes(name: str, kind: str | ArrayLike, n: int) -> NDArray[np.uint8]:
    if isinstance(kind, str):
        if kind not in KINDS:
            raise ParameterError(f"{name}: must be one of {sorted(KINDS)}, got {kind!r}")
        return np.full(n, KINDS[kind], dtype=np.uint8)
    codes = np.asarray(kind)
    if codes.shape != (n,):
        raise ParameterError(f"{name}: must be a kind name or ({n},) codes, got {codes.shape}")
    return codes.astype(np.uint8)


def _ids(name: str, ids: ArrayLike | None, n: int) -> NDArray[np.int64] | None:
    if ids is None:
        return None
    a = np.asarray(ids)
    if a.shape != (n,) or not np.issubdtype(a.dtype, np.integer):
        raise ParameterError(f"{name}: must be ({n},) integers, got {a.shape} {a.dtype}")
    return a.astype(np.int64)


def _vec3(name: str, a: ArrayLike) -> NDArray[np.float64]:
    arr = np.ascontiguousarray(a, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ParameterError(f"{name}: must have shape (N, 3) [m], got {arr.shape}")
    return arr


def _rows(name: str, a: ArrayLike, n: int) -> NDArray[np.float64]:
    arr = _vec3(name, a)
    if len(arr) != n:
        raise ParameterError(
            f"{name}: must have {n} rows (one per ray or receiver), got {len(arr)}"
        )
    return arr


def _kind_code(kind: str) -> int:
    if kind not in KINDS:
        raise ParameterError(f"ignore_kind: must be one of {sorted(KINDS)}, got {kind!r}")
    return KINDS[kind]


def _luminance(
    radiance: Callable[[NDArray[np.float64]], ArrayLike], dirs: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``radiance(dirs)`` checked: (N,) finite luminances >= 0 [cd/m^2], else a ParameterError."""
    lum = np.asarray(radiance(dirs), dtype=np.float64)
    if lum.shape != (len(dirs),):
        raise ParameterError(
            f"radiance: must map ({len(dirs)}, 3) directions to ({len(dirs)},) luminances "
            f"[cd/m^2], got shape {lum.shape}"
        )
    bad = ~(np.isfinite(lum) & (lum >= 0.0))
    if bad.any():
        i = int(np.argmax(bad))
        raise ParameterError(
            f"radiance: luminances must be finite and >= 0 cd/m^2, got {lum[i]!r} "
            f"for direction {dirs[i].tolist()}"
        )
    return lum


def _keys(keys: ArrayLike | None, n: int) -> NDArray[np.uint64] | None:
    """Jitter keys as (n,) uint64, refusing negative or fractional ones (they wrapped)."""
    if keys is None:
        return None
    a = np.asarray(keys)
    if a.shape != (n,) or not (np.issubdtype(a.dtype, np.integer) or a.dtype == object):
        raise ParameterError(
            f"keys: must be ({n},) whole numbers in [0, 2^64), got {a.shape} {a.dtype}"
        )
    if a.dtype == object or np.issubdtype(a.dtype, np.signedinteger):
        for v in a.ravel():
            if not isinstance(v, int | np.integer) or not 0 <= int(v) < 2**64:
                raise ParameterError(f"keys: must be whole numbers in [0, 2^64), got {v!r}")
    return np.ascontiguousarray(a.astype(np.uint64))


def _chunks(n: int, size: int) -> list[slice]:
    return [slice(i, min(i + size, n)) for i in range(0, n, size)]


def _ignore(ignore_id: ArrayLike | None, n: int) -> NDArray[np.int64] | None:
    if ignore_id is None:
        return None
    a = np.asarray(ignore_id)
    if a.ndim == 0:
        a = np.full(n, int(a), dtype=np.int64)
    return _ids("ignore_id", a, n)


@dataclass(frozen=True)
class RayHits:
    """Nearest hits of N rays; misses have ``t = inf``, ``kind = id = -1``, NaN vectors."""

    #: Distance along each ray [m].
    t: NDArray[np.float64]
    #: Kind code of the hit primitive (see :data:`KINDS`), -1 for a miss.
    kind: NDArray[np.int8]
    #: User id of the hit primitive (leaf, branch or ground index), -1 for a miss.
    id: NDArray[np.int64]
    #: Index of the hit triangle (fan triangles of polygons counted after the
    #: plain triangles) or cone in its input list, -1 for a miss.
    source: NDArray[np.int64]
    #: Whether a cone (else a triangle) was hit.
    is_cone: NDArray[np.bool_]
    #: Triangles: barycentrics (u, v); cones: (height fraction, azimuth fraction).
    uv: NDArray[np.float64]
    #: Hit points [m], (N, 3).
    point: NDArray[np.float64]
    #: Unit geometric normals, (N, 3): a triangle's front normal (vertex
    #: order, not flipped towards the ray), a cone's outward normal.
    normal: NDArray[np.float64]

    @property
    def hit(self) -> NDArray[np.bool_]:
        """Whether each ray hit anything."""
        return np.isfinite(self.t)


class RayScene:
    """Triangles, convex polygons and truncated cones over a BVH, for ray casting.

    Parameters
    ----------
    triangles:
        (T, 3, 3) vertices [m], counter-clockwise seen from the front.
    triangle_ids, triangle_kind:
        (T,) user ids (default ``0..T-1``) and a kind name or (T,) kind codes
        (default ``"leaf"``; use ``"ground"`` for a ground mesh).
    polygons:
        (P, K, 3) planar convex polygons [m] (leaves: K = 4), each split into
        K - 2 triangles sharing its id.
    polygon_ids, polygon_kind:
        As for triangles (default ids ``0..P-1``, kind ``"leaf"``).
    cones:
        (C, 9) truncated cones (branches): base centre (3) [m], axis direction
        (3, normalised here), length [m], base radius [m], top radius [m].
        Equal radii make a cylinder, a top radius of 0 a cone. Kind ``"branch"``.
    cone_ids:
        (C,) user ids (default ``0..C-1``).
    caps:
        Whether the cones have end discs: a bool or (C,) bools (default False).
    bvh:
        ``"cwbvh"`` (default, the faster) or ``"bvh2"``.
    """

    def __init__(
        self,
        triangles: ArrayLike | None = None,
        triangle_ids: ArrayLike | None = None,
        triangle_kind: str | ArrayLike = "leaf",
        polygons: ArrayLike | None = None,
        polygon_ids: ArrayLike | None = None,
        polygon_kind: str | ArrayLike = "leaf",
        cones: ArrayLike | None = None,
        cone_ids: ArrayLike | None = None,
        caps: bool | ArrayLike = False,
        bvh: str = "cwbvh",
    ) -> None:
        tri = poly = cone = None
        tri_k = poly_k = None
        tri_id = poly_id = cone_id = cone_caps = None
        if triangles is not None:
            tri = np.ascontiguousarray(triangles, dtype=np.float64)
            if tri.ndim != 3 or tri.shape[1:] != (3, 3):
                raise ParameterError(f"triangles: must have shape (T, 3, 3) [m], got {tri.shape}")
            tri_k = _kind_codes("triangle_kind", triangle_kind, len(tri))
            tri_id = _ids("triangle_ids", triangle_ids, len(tri))
        if polygons is not None:
            poly = np.ascontiguousarray(polygons, dtype=np.float64)
            if poly.ndim != 3 or poly.shape[1] < 3 or poly.shape[2] != 3:
                raise ParameterError(
                    f"polygons: must have shape (P, K, 3) with K >= 3 [m], got {poly.shape}"
                )
            poly_k = _kind_codes("polygon_kind", polygon_kind, len(poly))
            poly_id = _ids("polygon_ids", polygon_ids, len(poly))
        if cones is not None:
            cone = np.ascontiguousarray(cones, dtype=np.float64)
            if cone.ndim != 2 or cone.shape[1] != 9:
                raise ParameterError(f"cones: must have shape (C, 9), got {cone.shape}")
            cone_id = _ids("cone_ids", cone_ids, len(cone))
            c = np.asarray(caps)
            if c.dtype != bool or c.shape not in ((), (len(cone),)):
                raise ParameterError(
                    f"caps: must be a bool or ({len(cone)},) bools, got {c.shape} {c.dtype}"
                )
            cone_caps = np.broadcast_to(c, (len(cone),)).copy()
        if bvh not in ("cwbvh", "bvh2"):
            raise ParameterError(f"bvh: must be 'cwbvh' or 'bvh2', got {bvh!r}")
        self._scene = _core.RayScene(
            triangles=tri,
            triangle_kinds=tri_k,
            triangle_ids=tri_id,
            polygons=poly,
            polygon_kinds=poly_k,
            polygon_ids=poly_id,
            cones=cone,
            cone_ids=cone_id,
            cone_caps=cone_caps,
            layout=bvh,
        )

    def __len__(self) -> int:
        """Number of primitives (a quad counts as two triangles)."""
        return len(self._scene)

    @property
    def build_seconds(self) -> float:
        """Wall-clock time the BVH build took [s]."""
        return self._scene.build_seconds

    def occluded(
        self,
        origins: ArrayLike,
        directions: ArrayLike,
        t_min: float = 0.0,
        t_max: float = np.inf,
        ignore_id: ArrayLike | None = None,
        ignore_kind: str = "leaf",
    ) -> NDArray[np.bool_]:
        """Whether anything lies on each ray ``origins + t directions``, ``t_min < t < t_max`` [m].

        Any-hit, stopping at the first hit. ``directions`` (N, 3) are
        normalised, so ``t`` is a distance [m]. ``ignore_id`` (an id or (N,)
        ids, -1 for none) names, with ``ignore_kind``, the object each ray skips.
        """
        o = _vec3("origins", origins)
        d = _rows("directions", directions, len(o))
        ig, k = _ignore(ignore_id, len(o)), _kind_code(ignore_kind)
        out = np.empty(len(o), dtype=bool)
        for sl in _chunks(len(o), CHUNK_RAYS):
            igc = None if ig is None else ig[sl]
            out[sl] = self._scene.occluded(o[sl], d[sl], float(t_min), float(t_max), igc, k)
        return out

    def closest_hit(
        self,
        origins: ArrayLike,
        directions: ArrayLike,
        t_min: float = 0.0,
        t_max: float = np.inf,
        ignore_id: ArrayLike | None = None,
        ignore_kind: str = "leaf",
    ) -> RayHits:
        """The nearest hit of each ray with ``t_min < t < t_max`` [m] (see :class:`RayHits`)."""
        o = _vec3("origins", origins)
        d = _rows("directions", directions, len(o))
        ig, k = _ignore(ignore_id, len(o)), _kind_code(ignore_kind)
        parts = [
            self._scene.closest_hit(
                o[sl], d[sl], float(t_min), float(t_max), None if ig is None else ig[sl], k
            )
            for sl in _chunks(len(o), CHUNK_RAYS)
        ] or [self._scene.closest_hit(o, d, float(t_min), float(t_max), None, k)]
        return RayHits(*(np.concatenate(field) for field in zip(*parts, strict=True)))

    def sun_visibility(
        self,
        points: ArrayLike,
        sun_direction: ArrayLike,
        normals: ArrayLike | None = None,
        ignore_id: ArrayLike | None = None,
        ignore_kind: str = "leaf",
    ) -> NDArray[np.bool_]:
        """Whether each point [m] sees the sun (``sun_direction``: (3,), towards the sun).

        With ``normals`` (N, 3) each shadow ray starts :data:`RECEIVER_OFFSET`
        along the normal on the sun's side (a leaf lit from behind too). For
        several points per leaf, repeat the leaf's id in ``ignore_id`` (or use
        :meth:`sunlit_fraction`); the mean of their visibility is the leaf's
        sunlit fraction.
        """
        p = _vec3("points", points)
        s = np.asarray(sun_direction, dtype=np.float64).reshape(-1)
        n = None if normals is None else _rows("normals", normals, len(p))
        ig, k = _ignore(ignore_id, len(p)), _kind_code(ignore_kind)
        out = np.empty(len(p), dtype=bool)
        for sl in _chunks(len(p), CHUNK_RAYS):
            nc = None if n is None else n[sl]
            out[sl] = self._scene.sun_visibility(p[sl], s, nc, None if ig is None else ig[sl], k)
        return out

    def sunlit_fraction(
        self,
        leaves: ArrayLike,
        sun_direction: ArrayLike,
        grid: int = 3,
        leaf_ids: ArrayLike | None = None,
    ) -> NDArray[np.float64]:
        """Sunlit fraction (L,) of each quad leaf, from ``grid × grid`` shadow rays.

        ``leaves`` (L, 4, 3) [m] are quads (counter-clockwise from the front);
        the points are the centres of the ``grid × grid`` cells of each
        bilinear patch, and each ray skips its own leaf (``leaf_ids``, default
        ``0..L-1``: the ids the scene was built with). ``grid = 1`` is the
        centre alone (0 or 1). Which face the sun lights is the caller's
        business (the cosine law); this counts unobstructed rays only.
        """
        pts, nrm, ids = self.leaf_sun_samples(leaves, grid, leaf_ids)
        k = int(grid) ** 2
        vis = self.sun_visibility(pts, sun_direction, nrm, ids)
        return vis.reshape(-1, k).mean(axis=1)

    @staticmethod
    def leaf_sun_samples(
        leaves: ArrayLike, grid: int = 3, leaf_ids: ArrayLike | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
        """The shadow-ray origins of :meth:`sunlit_fraction`, computed once for many suns.

        Returns points (L * grid², 3) [m] (the centres of the ``grid × grid``
        cells of each quad's bilinear patch, leaf-major), the unit leaf
        normals repeated per point, and the leaf id of each point.
        """
        q = np.ascontiguousarray(leaves, dtype=np.float64)
        if q.ndim != 3 or q.shape[1:] != (4, 3):
            raise ParameterError(f"leaves: must have shape (L, 4, 3) [m], got {q.shape}")
        grid = whole("grid", grid, 1, MAX_SUN_GRID)
        g = (np.arange(grid) + 0.5) / grid
        u, v = (a.ravel() for a in np.meshgrid(g, g, indexing="ij"))
        # Bilinear patch p(u, v) = (1-u)(1-v) p0 + u(1-v) p1 + u v p2 + (1-u) v p3.
        w = np.stack([(1 - u) * (1 - v), u * (1 - v), u * v, (1 - u) * v], axis=1)
        pts = np.matmul(w, q).reshape(-1, 3)  # (L, grid², 3); einsum took 5x longer
        nrm = np.cross(q[:, 2] - q[:, 0], q[:, 3] - q[:, 1])  # 2 x area along the normal
        length = np.linalg.norm(nrm, axis=1, keepdims=True)
        nrm = np.repeat(nrm / np.where(length > 0.0, length, 1.0), len(u), axis=0)
        ids = np.arange(len(q)) if leaf_ids is None else _ids("leaf_ids", leaf_ids, len(q))
        assert ids is not None
        return pts, nrm, np.repeat(ids, len(u))

    def sector_occlusion(
        self,
        points: ArrayLike,
        normals: ArrayLike,
        directions: ArrayLike,
        ignore_id: ArrayLike | None = None,
        ignore_kind: str = "leaf",
    ) -> NDArray[np.bool_]:
        """Occlusion mask (R, S) of local directions cast from each receiver.

        ``directions`` are (S, 3), shared by every receiver, or (R, S, 3), in
        the receiver's frame ``(t, b, n)`` with ``(t, b) =
        polarplane_core::geometry::tangent_frame(n)`` (the polar plane's sector
        frame: z along the normal). ``True`` where something hides the
        direction. ``points`` [m] and ``normals`` are (R, 3).
        """
        p = _vec3("points", points)
        n = _rows("normals", normals, len(p))
        d = np.ascontiguousarray(directions, dtype=np.float64)
        ig, k = _ignore(ignore_id, len(p)), _kind_code(ignore_kind)
        if d.ndim == 2:
            d = _vec3("directions", d)
        elif not (d.ndim == 3 and d.shape[0] == len(p) and d.shape[2] == 3):
            raise ParameterError(f"directions: must be (S, 3) or (R={len(p)}, S, 3), got {d.shape}")
        s = d.shape[-2]
        out = np.empty((len(p), s), dtype=bool)
        for sl in _chunks(len(p), max(CHUNK_RAYS // max(s, 1), 1)):
            igc = None if ig is None else ig[sl]
            if d.ndim == 2:
                out[sl] = self._scene.sector_occlusion(p[sl], n[sl], d, igc, k)
            else:
                out[sl] = self._scene.sector_occlusion_per_receiver(p[sl], n[sl], d[sl], igc, k)
        return out

    def hemisphere_visibility(
        self,
        points: ArrayLike,
        normals: ArrayLike,
        n_theta: int = 32,
        n_phi: int = 64,
        seed: int = 0,
        ignore_id: ArrayLike | None = None,
        ignore_kind: str = "leaf",
        keys: ArrayLike | None = None,
    ) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
        """Stratified cosine-weighted sample directions and their visibility.

        For each receiver (``points`` [m] and ``normals``, (R, 3)) one sample
        in each of ``n_theta × n_phi`` strata of equal cosine-weighted solid
        angle (``sin²θ`` and ``φ`` uniform), jittered by a random stream keyed
        by ``(seed, key)`` (``keys`` default ``0..R-1``), so results do not
        depend on threads or chunking. Returns ``directions`` (R, S, 3)
        float32 world unit vectors and ``visible`` (R, S) bool.
        Cosine-weighted means: ``∫ L cos θ dω ≈ π mean(L · visible)``.
        At most :data:`MAX_HEMISPHERE_SAMPLES` samples (R × S) in all.
        """
        p, n = _vec3("points", points), _vec3("normals", normals)
        k = _keys(keys, len(p))
        return self._scene.hemisphere_visibility(
            p,
            n,
            whole("n_theta", n_theta, 1),
            whole("n_phi", n_phi, 1),
            whole("seed", seed, 0, 2**64 - 1),
            k,
            _ignore(ignore_id, len(p)),
            _kind_code(ignore_kind),
        )

    def iter_hemisphere_visibility(
        self,
        points: ArrayLike,
        normals: ArrayLike,
        n_theta: int = 32,
        n_phi: int = 64,
        seed: int = 0,
        ignore_id: ArrayLike | None = None,
        ignore_kind: str = "leaf",
        chunk: int = 1024,
    ) -> Iterator[tuple[slice, NDArray[np.float32], NDArray[np.bool_]]]:
        """:meth:`hemisphere_visibility` in chunks of ``chunk`` receivers, to bound memory.

        Yields ``(receivers, directions, visible)`` with ``receivers`` the
        slice of receivers covered; keys are the global receiver indices, so
        the result equals one unchunked call. Chunks are smaller where
        ``chunk × n_theta × n_phi`` would pass :data:`MAX_HEMISPHERE_SAMPLES`.
        """
        p, n = _vec3("points", points), _vec3("normals", normals)
        ig = _ignore(ignore_id, len(p))
        strata = whole("n_theta", n_theta, 1) * whole("n_phi", n_phi, 1)
        chunk = min(whole("chunk", chunk, 1), max(MAX_HEMISPHERE_SAMPLES // strata, 1))
        for start in range(0, len(p), chunk):
            sl = slice(start, min(start + chunk, len(p)))
            keys = np.arange(sl.start, sl.stop, dtype=np.uint64)
            d, v = self.hemisphere_visibility(
                p[sl],
                n[sl],
                n_theta,
                n_phi,
                seed,
                None if ig is None else ig[sl],
                ignore_kind,
                keys,
            )
            yield sl, d, v

    def sky_view_factor(
        self,
        points: ArrayLike,
        normals: ArrayLike,
        n_theta: int = 32,
        n_phi: int = 64,
        seed: int = 0,
        ignore_id: ArrayLike | None = None,
        ignore_kind: str = "leaf",
    ) -> NDArray[np.float64]:
        """Form factor (R,) from each receiver's front face to what no primitive hides.

        The cosine-weighted fraction of visible samples: 1 for an open
        horizontal receiver, 1 - F under an occluder of form factor F. Its
        noise (1σ) at the default 32 × 64 samples is about 0.2 % of the
        open value for one occluder and 0.5 % for a leaf inside a crown;
        64 × 128 brings the latter to 0.2 % (docs/raycast.md).
        """
        out = np.empty(len(np.asarray(points)), dtype=np.float64)
        for sl, _, vis in self.iter_hemisphere_visibility(
            points, normals, n_theta, n_phi, seed, ignore_id, ignore_kind
        ):
            out[sl] = vis.mean(axis=1)
        return out

    def sky_illuminance(
        self,
        points: ArrayLike,
        normals: ArrayLike,
        radiance: Callable[[NDArray[np.float64]], ArrayLike],
        n_theta: int = 32,
        n_phi: int = 64,
        seed: int = 0,
        ignore_id: ArrayLike | None = None,
        ignore_kind: str = "leaf",
    ) -> NDArray[np.float64]:
        """Illuminance (R,) [lux] on each receiver from the unoccluded sky.

        ``radiance`` maps (N, 3) world unit directions to (N,) luminance
        [cd/m^2] (a sky model's ``luminance``; 0 below the horizon), finite
        and >= 0 (else a ParameterError naming ``radiance``). The
        stratified estimate ``E = ∫ L cos θ dω ≈ (π / S) Σ_visible L(ω_s)``
        evaluates the sky only on visible directions.
        """
        out = np.empty(len(np.asarray(points)), dtype=np.float64)
        for sl, dirs, vis in self.iter_hemisphere_visibility(
            points, normals, n_theta, n_phi, seed, ignore_id, ignore_kind
        ):
            r, s = vis.shape
            lum = np.zeros((r, s), dtype=np.float64)
            if vis.any():
                lum[vis] = _luminance(radiance, dirs[vis].astype(np.float64))
            out[sl] = np.pi * lum.mean(axis=1)
        return out
