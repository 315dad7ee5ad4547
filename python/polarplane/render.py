"""The renderer: a ray-cast camera image of a lit plant on its ground, and its tone mapping.

The renderer lights nothing itself beyond what a frame needs on top of the
illumination pipeline's output (docs/render.md has the formulas):

- :class:`RenderGeometry` holds the leaves, branches (truncated cones) and
  ground mesh once, in a :class:`~polarplane.raycast.RayScene` (the BVH of the
  ray-casting core), to render every hour of a day;
- :class:`RenderLight` holds one hour's PRECOMPUTED illumination: per-leaf
  front and back illuminance, per-ground-vertex sky illuminance, the open-sky
  illuminance, the sun (direction and beam) and a :class:`SkyTable` of the sky
  model's radiance;
- :func:`render` casts ``spp`` stratified rays per pixel through a
  :class:`Camera` in the Rust core (parallel, GIL released) and returns linear
  CIE XYZ (or linear sRGB) radiance [cd/m^2] per pixel;
- :func:`exposure_for`, :func:`tone_map` and :func:`save_png` turn frames into
  display sRGB with ONE exposure for all the hours of a day (so dawn is darker
  than noon) and write them through Pillow.

Shading (Lambertian, ``L = rho E / pi``): a leaf shows the face the camera
sees (front when ``dot(ray, normal) < 0``); a branch gets
``E_sky (1 + n_z) / 2 + rho_g E_open (1 - n_z) / 2 + E_sun max(0, n.s) V_sun``
with a shadow ray (``E_open`` the open ground's sky and sun, ``rho_g`` its
mean albedo: the light the ground reflects up); the ground
its vertices' sky illuminance interpolated barycentrically plus
``E_sun max(0, n.s) V_sun`` with one shadow ray per sample, so the tree's
shadow is crisp; beyond the ground mesh the plane z = 0 continues as open
ground; rays that miss everything see the sky table (and the sun's disc).

Colour: inputs are CIE XYZ (Y in [lux] or [cd/m^2]); albedos are linear sRGB
reflectances. The core multiplies channel by channel, so every XYZ input is
converted to linear sRGB (IEC 61966-2-1 matrix, :mod:`polarplane.colour`)
before the core sees it; a grey albedo rho gives exactly ``Y = rho E_Y / pi``.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core, colour
from ._checks import number, whole
from .errors import ParameterError
from .raycast import RayScene
from .sky.base import SkyModel

__all__ = [
    "BARK_ALBEDO",
    "GROUND_ALBEDO",
    "LEAF_ALBEDO",
    "Camera",
    "RenderGeometry",
    "RenderLight",
    "Rendering",
    "SkyTable",
    "branch_cones",
    "exposure_for",
    "filmic",
    "ground_colour",
    "ground_outside_wood",
    "open_sky_xyz",
    "render",
    "render_hours",
    "save_png",
    "save_srgb_png",
    "srgb_icc_profile",
    "tone_map",
]

#: Default leaf reflectance, linear sRGB [-]: a mid green (luminance factor
#: 0.16), the default of ``Scene.leaf_reflectance`` too.
LEAF_ALBEDO = (0.08, 0.20, 0.05)
#: Default bark reflectance, linear sRGB [-]: a grey brown (luminance factor 0.12).
BARK_ALBEDO = (0.17, 0.11, 0.07)
#: Default ground reflectance, linear sRGB [-]: dry soil (luminance factor 0.198).
GROUND_ALBEDO = (0.25, 0.19, 0.13)

#: Angular radius of the sun's disc [deg] (16 arc minutes), drawn when ``sun_disc``.
SUN_ANGULAR_RADIUS_DEG = float(np.degrees(_core.SUN_ANGULAR_RADIUS))

#: The largest image side accepted [px].
MAX_IMAGE_SIDE = 16384
#: The most pixels a frame may have [px]: 8K UHD fits (33 Mpx); rendering
#: holds about 66 bytes per pixel and hour (measured), 2.6 GB at this cap.
MAX_IMAGE_PIXELS = 40_000_000

#: Camera samples (width x height x spp) one call may trace: about 1.7 h at
#: :data:`RENDER_SAMPLES_PER_SECOND`. A scene file's largest camera (40 Mpx
#: at 256 samples, 1.0e10) fits; 40 Mpx at 4096 samples, 16 h, does not.
MAX_CAMERA_SAMPLES = 2**34
#: Camera samples traced per second, measured (docs/render.md, Cost: the
#: paper tree at 1024 x 768 and 4 samples per pixel); the time estimates of
#: refused renders use it.
RENDER_SAMPLES_PER_SECOND = 2.8e6
#: Each further hour of :func:`render_hours` costs about this share of the
#: first (docs/render.md, Cost: 14 hours in 6.5 s against 1.13 s for one).
RENDER_HOUR_SHARE = 0.36
#: Bytes rendering holds per pixel and hour (measured, as :class:`Camera` has it).
RENDER_BYTES_PER_PIXEL_HOUR = 66
#: The most memory the frames of one call may hold [bytes]: the report's
#: batches of 6 hours at the 40 Mpx cap fit (15.8 GB).
MAX_RENDER_BYTES = 16e9

#: Kind codes of :attr:`Rendering.kind`.
PIXEL_KINDS = {"sky": -1, "leaf": 0, "branch": 1, "ground": 2, "ground_plane": 3}

# XYZ -> linear sRGB as a right-multiplied matrix, and its inverse.
_XYZ_TO_RGB_T = colour.xyz_to_linear_srgb(np.eye(3))
_RGB_TO_XYZ_T = np.linalg.inv(_XYZ_TO_RGB_T)
#: Luminance factor of each linear sRGB channel [-]: IEC 61966-2-1's Y row, whose
#: sum (white) is 1. The inverse of the standard's four-decimal XYZ -> RGB matrix
#: gives white 0.99996.
_SRGB_LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


def _to_rgb(xyz: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.ascontiguousarray(xyz @ _XYZ_TO_RGB_T)


def ground_colour(albedo: float) -> NDArray[np.float64]:
    """The linear sRGB reflectance (3,) [-] of a ground of luminance factor ``albedo``
    (the illumination's ``Scene.ground_albedo``), in the colour of :data:`GROUND_ALBEDO`.

    Its luminance factor (IEC 61966-2-1's Y of the colour, 0.2126 R + 0.7152 G +
    0.0722 B) is ``albedo`` to rounding: GROUND_ALBEDO scaled,
    and above the brightest soil of that colour (red at 1, luminance factor 0.79) mixed
    towards white, which ``albedo = 1`` reaches (fresh snow is white, not orange).
    """
    a = number("albedo", albedo, 0.0, 1.0, "[-]")
    base = np.asarray(GROUND_ALBEDO, dtype=np.float64)
    y = _SRGB_LUMINANCE
    full = base / base.max()  # the brightest colour of that hue
    y_full = float(full @ y)
    if a <= y_full:
        return base * (a / float(base @ y))
    t = (a - y_full) / (1.0 - y_full)
    return np.clip(full + t * (1.0 - full), 0.0, 1.0)


#: What a :class:`Camera` takes as a point or direction: three numbers, as a
#: sequence or an array.
Vector3 = Sequence[float] | NDArray[Any]


def _vec(name: str, a: ArrayLike, unit: str) -> NDArray[np.float64]:
    v = np.asarray(a, dtype=np.float64)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ParameterError(f"{name}: must be 3 finite numbers {unit}, got {a!r}")
    return v


def _rows(name: str, a: ArrayLike, n: int | None, unit: str) -> NDArray[np.float64]:
    v = np.ascontiguousarray(a, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 3 or (n is not None and v.shape[0] != n):
        want = f"({n}, 3)" if n is not None else "(N, 3)"
        raise ParameterError(f"{name}: must have shape {want} {unit}, got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ParameterError(f"{name}: must be finite {unit}")
    return v


def _light_values(name: str, a: ArrayLike, unit: str) -> NDArray[np.float64]:
    """``a`` as a float array of CIE XYZ light values in ``unit``, or ParameterError
    naming ``name`` and its first entry (row of three channels) that is negative or
    not finite: X, Y and Z of any light are >= 0, and a NaN or a negative value
    would render as a black or nonsensical patch without a word."""
    try:
        v = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}: must be CIE XYZ values {unit}, got {a!r}") from None
    good = np.isfinite(v) & (v >= 0.0)
    if not good.all():
        first = tuple(int(i) for i in np.argwhere(~good)[0])
        # The row of three channels holding it (the whole vector for a (3,) value).
        row = first[:-1] if v.ndim > 1 else ()
        where = "got" if not row else f"row {row[0]} is" if len(row) == 1 else f"entry {row} is"
        raise ParameterError(
            f"{name}: must be finite and >= 0 {unit} (CIE XYZ); {where} "
            f"[{', '.join(f'{x:g}' for x in np.ravel(v[row]))}]"
        )
    return v


def _albedo(name: str, a: ArrayLike, n: int) -> NDArray[np.float64]:
    try:
        v = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}: must be linear sRGB reflectances [-], got {a!r}") from None
    if v.shape == (3,):
        v = v[None, :]
    if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] not in (1, n):
        raise ParameterError(f"{name}: must be (3,) or ({n}, 3) linear sRGB [-], got {v.shape}")
    if not np.all(np.isfinite(v)) or v.min() < 0 or v.max() > 1:
        raise ParameterError(f"{name}: reflectances must lie in [0, 1], got {a!r}")
    return np.ascontiguousarray(v)


@dataclass(frozen=True)
class Camera:
    """A pinhole perspective camera.

    Parameters
    ----------
    position, target:
        (3,) [m]: where the camera is and the point at the image centre.
    up:
        (3,) world direction that appears upwards in the image (default +z).

        Each of the three is any 3 finite numbers: a tuple, a list or an array;
        the camera keeps them as a tuple of floats (so cameras compare and hash).
    fov_deg:
        Vertical field of view [deg], in [0.001, 179].
    width, height:
        Image size [px].

    Notes
    -----
    Image point ``(x, y)`` [px] (from the top-left corner, y down) maps to the
    ray ``f + (2x/W - 1) tan(fov/2) (W/H) r + (1 - 2y/H) tan(fov/2) u`` with
    ``f`` towards the target, ``r = f x up`` and ``u = r x f`` (normalised).
    """

    position: Vector3
    target: Vector3
    up: Vector3 = (0.0, 0.0, 1.0)
    fov_deg: float = 50.0
    width: int = 1024
    height: int = 768

    def __post_init__(self) -> None:
        # Checked when built, not at the first render: sizes here, then the
        # core's checks (vectors, fov, a target apart from the position, an
        # up not along the view) through one ray.
        w, h = (whole(name, getattr(self, name), 1, MAX_IMAGE_SIDE) for name in ("width", "height"))
        if w * h > MAX_IMAGE_PIXELS:
            mpx = w * h / 1e6
            raise ParameterError(
                f"width x height: {self.width} x {self.height} = {mpx:.0f} Mpx is more than "
                f"{MAX_IMAGE_PIXELS / 1e6:.0f} Mpx (rendering holds about "
                f"{RENDER_BYTES_PER_PIXEL_HOUR} bytes per pixel and hour: "
                f"{RENDER_BYTES_PER_PIXEL_HOUR * mpx / 1e3:.1f} GB per hour here); render tiles "
                "or a smaller frame"
            )
        number("fov_deg", self.fov_deg, unit="deg")
        for name, unit in (("position", "[m]"), ("target", "[m]"), ("up", "[-]")):
            v = _vec(name, getattr(self, name), unit)
            object.__setattr__(self, name, (float(v[0]), float(v[1]), float(v[2])))
        self.directions([[0.5, 0.5]])

    def _args(
        self,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float, int, int]:
        # position, target and up were checked and made floats when built.
        return (
            np.array(self.position, dtype=np.float64),
            np.array(self.target, dtype=np.float64),
            np.array(self.up, dtype=np.float64),
            float(self.fov_deg),
            int(self.width),
            int(self.height),
        )

    def directions(self, xy: ArrayLike) -> NDArray[np.float64]:
        """Unit world directions (N, 3) of the rays through image points ``xy`` (N, 2) [px]."""
        p = np.ascontiguousarray(np.atleast_2d(np.asarray(xy, dtype=np.float64)))
        if p.ndim != 2 or p.shape[1] != 2:
            raise ParameterError(f"xy: must have shape (N, 2) [px], got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ParameterError("xy: must be finite image points [px]")
        return _core.camera_directions(*self._args(), p)

    def pixel_directions(self) -> NDArray[np.float64]:
        """Directions (H, W, 3) of the rays through the pixel centres."""
        j, i = np.meshgrid(np.arange(self.width) + 0.5, np.arange(self.height) + 0.5)
        return self.directions(np.stack([j.ravel(), i.ravel()], axis=1)).reshape(
            self.height, self.width, 3
        )


def _grid_directions(n_elevation: int, n_azimuth: int) -> NDArray[np.float64]:
    el = np.radians((np.arange(n_elevation) + 0.5) * 90.0 / n_elevation)
    az = np.radians((np.arange(n_azimuth) + 0.5) * 360.0 / n_azimuth)
    e, a = np.meshgrid(el, az, indexing="ij")
    return np.stack([np.sin(a) * np.cos(e), np.cos(a) * np.cos(e), np.sin(e)], axis=-1)


@dataclass(frozen=True)
class SkyTable:
    """The sky's CIE XYZ radiance [cd/m^2] on a latitude-longitude grid, for sky pixels.

    ``xyz[i, j]`` is the radiance towards elevation ``(i + 0.5) 90 / E`` [deg]
    and azimuth ``(j + 0.5) 360 / A`` [deg] (from north, clockwise). The core
    interpolates it bilinearly, wrapping in azimuth and clamping in elevation
    (below the horizon: the horizon row). The core never sees the sky model:
    Python evaluates the model here, once per hour. Every value must be finite
    and >= 0 (ParameterError naming the first entry that is not).
    """

    xyz: NDArray[np.float64]

    def __post_init__(self) -> None:
        v = np.ascontiguousarray(self.xyz, dtype=np.float64)
        if v.ndim != 3 or v.shape[2] != 3 or v.shape[0] < 1 or v.shape[1] < 1:
            raise ParameterError(f"xyz: must have shape (E, A, 3) [cd/m^2], got {v.shape}")
        object.__setattr__(self, "xyz", _light_values("xyz", v, "[cd/m^2]"))

    @staticmethod
    def directions(n_elevation: int = 128, n_azimuth: int = 512) -> NDArray[np.float64]:
        """Unit directions (E, A, 3) of the table's entries."""
        n_elevation = whole("n_elevation", n_elevation, 1, 8192)
        n_azimuth = whole("n_azimuth", n_azimuth, 1, 8192)
        return _grid_directions(n_elevation, n_azimuth)

    @classmethod
    def from_sky(cls, sky: SkyModel, n_elevation: int = 128, n_azimuth: int = 512) -> SkyTable:
        """The table of a sky model (calibrated or not): ``sky.xyz`` at every entry."""
        d = cls.directions(n_elevation, n_azimuth)
        return cls(np.asarray(sky.xyz(d.reshape(-1, 3)), dtype=np.float64).reshape(d.shape))


def branch_cones(
    base: ArrayLike,
    axis: ArrayLike,
    length: ArrayLike,
    base_radius: ArrayLike,
    top_radius: ArrayLike,
) -> NDArray[np.float64]:
    """Branches as the (C, 9) cone rows of :class:`RenderGeometry`: base centre (C, 3) [m],
    axis direction (C, 3), length (C,) [m], base and top radius (C,) [m]."""
    b, a = np.asarray(base, dtype=float), np.asarray(axis, dtype=float)
    n = len(b)
    cols = [np.asarray(x, dtype=float).reshape(n, 1) for x in (length, base_radius, top_radius)]
    return np.concatenate([b.reshape(n, 3), a.reshape(n, 3), *cols], axis=1)


class RenderGeometry:
    """What the camera sees, built once for all the hours: leaves, branches and ground.

    Parameters
    ----------
    leaves:
        (L, K, 3) leaf polygons [m], planar and convex, counter-clockwise from
        the front; leaf ``i`` takes row ``i`` of the illumination arrays.
    leaf_normals:
        (L, 3) front normals deciding which face the camera sees (default:
        from the vertex order).
    branches:
        (C, 9) truncated cones (see :func:`branch_cones`), or None.
    ground_vertices, ground_triangles:
        (V, 3) [m] and (T, 3) vertex indices (counter-clockwise from above),
        or None for no ground mesh.
    caps:
        Whether the branch cones are closed by discs (default True).
    """

    def __init__(
        self,
        leaves: ArrayLike | None = None,
        leaf_normals: ArrayLike | None = None,
        branches: ArrayLike | None = None,
        ground_vertices: ArrayLike | None = None,
        ground_triangles: ArrayLike | None = None,
        caps: bool = True,
    ) -> None:
        poly = None if leaves is None else np.ascontiguousarray(leaves, dtype=np.float64)
        if poly is not None and (poly.ndim != 3 or poly.shape[1] < 3 or poly.shape[2] != 3):
            raise ParameterError(f"leaves: must have shape (L, K, 3) [m], got {poly.shape}")
        self.n_leaves = 0 if poly is None else len(poly)
        #: (L, K, 3) leaf polygons [m].
        self.leaves = np.zeros((0, 3, 3)) if poly is None else poly
        self.leaf_normals = (
            None if leaf_normals is None else _rows("leaf_normals", leaf_normals, self.n_leaves, "")
        )
        if (ground_vertices is None) != (ground_triangles is None):
            raise ParameterError("ground_vertices, ground_triangles: give both or neither")
        if ground_vertices is not None:
            self.ground_vertices = _rows("ground_vertices", ground_vertices, None, "[m]")
            tri = np.asarray(ground_triangles)
            if tri.ndim != 2 or tri.shape[1] != 3 or not np.issubdtype(tri.dtype, np.integer):
                raise ParameterError(f"ground_triangles: must be (T, 3) integers, got {tri.shape}")
            if tri.size and (tri.min() < 0 or tri.max() >= len(self.ground_vertices)):
                raise ParameterError(
                    f"ground_triangles: indices must lie in [0, {len(self.ground_vertices)})"
                )
            self.ground_triangles = np.ascontiguousarray(tri, dtype=np.int64)
        else:
            self.ground_vertices = np.zeros((0, 3))
            self.ground_triangles = np.zeros((0, 3), dtype=np.int64)
        ground = self.ground_vertices[self.ground_triangles] if len(self.ground_triangles) else None
        self.scene = RayScene(
            triangles=ground,
            triangle_kind="ground",
            polygons=poly if self.n_leaves else None,
            cones=branches,
            caps=caps,
        )

    @property
    def n_ground_vertices(self) -> int:
        """Number of ground vertices V (rows of :attr:`RenderLight.ground_sky_xyz`)."""
        return len(self.ground_vertices)

    @classmethod
    def from_plant(cls, plant: Any, ground: Any = None) -> RenderGeometry:
        """The geometry of a :class:`polarplane.Plant` and, optionally, a :class:`Ground`."""
        m = np.asarray(plant.branch_transforms)
        cones = None
        if len(m):
            cones = branch_cones(
                m[:, :3, 3],
                m[:, :3, 2],
                plant.branch_lengths,
                plant.branch_base_radii,
                plant.branch_top_radii,
            )
        return cls(
            leaves=plant.leaf_vertices if len(plant.leaf_vertices) else None,
            leaf_normals=plant.leaf_normals if len(plant.leaf_vertices) else None,
            branches=cones,
            ground_vertices=None if ground is None else ground.vertices,
            ground_triangles=None if ground is None else ground.triangles,
        )


@dataclass(frozen=True)
class RenderLight:
    """One hour's illumination, computed beforehand by the illumination pipeline.

    Attributes
    ----------
    leaf_front_xyz, leaf_back_xyz:
        (L, 3) CIE XYZ illuminance [lux] on each leaf's front and back face
        (sky, sun with shadows, ground-reflected: whatever the pipeline counts).
    ground_sky_xyz:
        (V, 3) XYZ sky illuminance [lux] at each ground vertex, with the tree's
        occlusion (the sun is added per pixel, with a shadow ray).
    sky_illuminance_xyz:
        (3,) XYZ illuminance [lux] of the open sky on a horizontal plane (the
        branches' ambient term, and the open ground beyond the mesh).
    sun_direction:
        (3,) towards the sun; at or below the horizon there is no sunlight.
    sun_normal_xyz:
        (3,) XYZ direct beam illuminance [lux] on a plane facing the sun.
    sky:
        The sky's radiance table (:meth:`SkyTable.from_sky`).
    leaf_reflectance:
        (3,) linear sRGB reflectance of the leaves [-] that :func:`render`
        uses when not given one: the scene's (``Scene.leaf_reflectance``) for
        :meth:`from_illumination`; None: :data:`LEAF_ALBEDO`.
    ground_reflectance:
        (3,) linear sRGB reflectance of the ground [-] that :func:`render`
        uses when not given one: :func:`ground_colour` of the scene's
        ``Scene.ground_albedo`` for :meth:`from_illumination` (the images'
        ground reflects what the illumination's did); None: :data:`GROUND_ALBEDO`.

    Every illuminance must be finite and >= 0 (X, Y and Z of any light are):
    ParameterError naming the array and its first row that is not.
    """

    leaf_front_xyz: NDArray[np.float64]
    leaf_back_xyz: NDArray[np.float64]
    ground_sky_xyz: NDArray[np.float64]
    sky_illuminance_xyz: NDArray[np.float64]
    sun_direction: NDArray[np.float64]
    sun_normal_xyz: NDArray[np.float64]
    sky: SkyTable
    leaf_reflectance: NDArray[np.float64] | None = None
    ground_reflectance: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        # The values are checked when built (their shapes, which depend on the
        # geometry, when rendered).
        for name in (
            "leaf_front_xyz",
            "leaf_back_xyz",
            "ground_sky_xyz",
            "sky_illuminance_xyz",
            "sun_normal_xyz",
        ):
            object.__setattr__(self, name, _light_values(name, getattr(self, name), "[lux]"))

    @classmethod
    def from_sky(
        cls,
        sky: SkyModel,
        leaf_front_xyz: ArrayLike,
        leaf_back_xyz: ArrayLike,
        ground_sky_xyz: ArrayLike,
        sun_normal_illuminance: float | None = None,
        n_elevation: int = 128,
        n_azimuth: int = 512,
    ) -> RenderLight:
        """One hour's light from its sky model and the precomputed receiver values.

        ``leaf_front_xyz``, ``leaf_back_xyz`` (L, 3) and ``ground_sky_xyz``
        (V, 3) are XYZ illuminances [lux]. The sky table, the open horizontal
        sky illuminance (:func:`open_sky_xyz`), the sun's direction and its
        beam (XYZ of the sky's sun chromaticity; luminance
        ``sun_normal_illuminance`` [lux], default the sky's own) come from
        ``sky``; a sun at or below the horizon gives no beam.
        """
        s = np.asarray(sky.sun.direction, dtype=np.float64).reshape(3)
        given = sun_normal_illuminance
        e_sun = number(
            "sun_normal_illuminance",
            sky.sun_normal_illuminance if given is None else given,
            0.0,
            unit="lux",
        )
        sun_xyz = (
            colour.xyY_to_xyz(np.asarray(sky.sun_chromaticity), e_sun)
            if s[2] > 0 and e_sun > 0
            else np.zeros(3)
        )
        return cls(
            leaf_front_xyz=np.asarray(leaf_front_xyz, dtype=np.float64),
            leaf_back_xyz=np.asarray(leaf_back_xyz, dtype=np.float64),
            ground_sky_xyz=np.asarray(ground_sky_xyz, dtype=np.float64),
            sky_illuminance_xyz=open_sky_xyz(sky),
            sun_direction=s,
            sun_normal_xyz=np.asarray(sun_xyz, dtype=np.float64),
            sky=SkyTable.from_sky(sky, n_elevation, n_azimuth),
        )

    @classmethod
    def from_illumination(
        cls, light: Any, hour_index: int, n_elevation: int = 128, n_azimuth: int = 512
    ) -> RenderLight:
        """Hour ``hour_index`` of a :class:`polarplane.Illumination` (``pp.illuminate``).

        Leaves take ``light.front_xyz`` / ``light.back_xyz`` (L, H, 3) [lux]
        (sky, sun with shadows and ground-reflected light on each face); the
        ground vertices ``light.ground_sky_xyz`` (G, H, 3) [lux] (the sky with
        the tree's occlusion; the renderer adds the sun per pixel with a
        shadow ray); the sky table and sun from ``light.scene.skies[h]`` with
        the beam ``light.sun_normal_illuminance[h]`` [lux]; the leaves'
        reflectance for rendering from ``light.scene.leaf_reflectance``, the
        ground's from ``light.scene.ground_albedo`` (:func:`ground_colour`).
        ParameterError for a light without back faces (``back_faces=False``).
        """
        if not getattr(light, "info", {}).get("back_faces", True):
            raise ParameterError(
                "light: was lit with back_faces=False, so its leaves' back faces have no "
                "light, and the camera sees many of them (they would render black): light "
                "with back_faces=True (the default) to render"
            )
        hours = len(light.scene.skies)
        h = whole("hour_index", hour_index, -hours, hours - 1) % hours
        lit = cls.from_sky(
            light.scene.skies[h],
            np.asarray(light.front_xyz)[:, h],
            np.asarray(light.back_xyz)[:, h],
            ground_outside_wood(light.scene, np.asarray(light.ground_sky_xyz)[:, h]),
            sun_normal_illuminance=float(np.asarray(light.sun_normal_illuminance)[h]),
            n_elevation=n_elevation,
            n_azimuth=n_azimuth,
        )
        leaves = getattr(light.scene, "leaf_reflectance", None)  # None: LEAF_ALBEDO
        ground = getattr(light.scene, "ground_albedo", None)  # None: GROUND_ALBEDO
        return dataclasses.replace(
            lit,
            leaf_reflectance=None if leaves is None else np.asarray(leaves, dtype=np.float64),
            ground_reflectance=None if ground is None else ground_colour(ground),
        )


def ground_outside_wood(scene: Any, values: Any) -> NDArray[np.float64]:
    """``values`` (G, ...) of ``scene``'s ground vertices for display, those
    under the wood (inside a branch's prism, as the masks test them: a trunk
    standing on the vertex) replaced by the mean of their nearest neighbours
    outside it. No ground is seen there (the trunk covers it) and such a
    vertex's light is 0 (every ray starts in the wood), which interpolated
    over the cells around it darkened the visible ground near the trunk
    (skylight up to 40 % low within half a metre of the paper tree's). The
    illumination's own values are left as they are."""
    from .illuminate import GROUND_OFFSET, inside_branches

    v = np.array(values, dtype=np.float64)
    g, plant = getattr(scene, "ground", None), getattr(scene, "plant", None)
    if g is None or plant is None or not len(plant.branch_ids) or len(v) != len(g.vertices):
        return v
    under = inside_branches(plant, g.vertices + GROUND_OFFSET * g.normals)
    if not under.any() or under.all():
        return v
    n = g.cells + 1
    grid = v.reshape(n, n, -1)
    known = ~under.reshape(n, n)
    while not known.all():
        # Each unknown vertex next to known ones takes their mean (8 neighbours).
        total = np.zeros_like(grid)
        count = np.zeros((n, n))
        pad_v = np.pad(grid * known[..., None], ((1, 1), (1, 1), (0, 0)))
        pad_k = np.pad(known, 1)
        for dj in (-1, 0, 1):
            for di in (-1, 0, 1):
                if dj or di:
                    total += pad_v[1 + dj : n + 1 + dj, 1 + di : n + 1 + di]
                    count += pad_k[1 + dj : n + 1 + dj, 1 + di : n + 1 + di]
        fill = ~known & (count > 0)
        grid[fill] = total[fill] / count[fill][:, None]
        known = known | fill
    return grid.reshape(v.shape)


def open_sky_xyz(sky: SkyModel, rings: int = 64, sectors: int = 128) -> NDArray[np.float64]:
    """XYZ illuminance [lux] of the whole sky (no sun) on an open horizontal plane:
    ``pi * mean(L)`` over the sector centres of an upward ``rings x sectors``
    polar plane (rings of equal form factor, so the mean is the cosine-weighted
    integral ``int L cos(theta) d omega / pi``)."""
    from .polar_plane import PolarPlane

    directions = PolarPlane(rings, sectors).sector_directions
    return np.pi * np.asarray(sky.xyz(directions), dtype=np.float64).mean(axis=0)


@dataclass(frozen=True)
class Rendering:
    """A rendered frame."""

    #: (H, W, 3) float32 linear radiance [cd/m^2]: CIE XYZ or linear sRGB (see :attr:`space`).
    image: NDArray[np.float32]
    #: (H, W) int8 what most of each pixel's samples hit (:data:`PIXEL_KINDS`).
    kind: NDArray[np.int8]
    #: ``"xyz"`` or ``"rgb"`` (linear sRGB).
    space: str
    #: Wall-clock time of the core's render [s] (from render_hours: the batch's time / its frames).
    seconds: float = field(default=0.0)

    @property
    def luminance(self) -> NDArray[np.float64]:
        """(H, W) luminance Y [cd/m^2]."""
        img = self.image.astype(np.float64)
        return img[..., 1] if self.space == "xyz" else (img @ _RGB_TO_XYZ_T)[..., 1]

    @property
    def xyz(self) -> NDArray[np.float64]:
        """(H, W, 3) CIE XYZ [cd/m^2]."""
        img = self.image.astype(np.float64)
        return img if self.space == "xyz" else img @ _RGB_TO_XYZ_T


def render(
    geometry: RenderGeometry,
    light: RenderLight,
    camera: Camera,
    spp: int = 4,
    seed: int = 0,
    leaf_albedo: ArrayLike | None = None,
    bark_albedo: ArrayLike = BARK_ALBEDO,
    ground_albedo: ArrayLike | None = None,
    output: str = "xyz",
    sun_disc: bool = True,
    ground_plane: bool = True,
    jitter: bool = True,
) -> Rendering:
    """Renders one frame of ``geometry`` lit by ``light``, seen by ``camera``.

    Parameters
    ----------
    spp:
        Samples per pixel, in [1, 4096]: an n x n jittered grid when spp = n^2,
        else N-rooks (one per row and column of an spp x spp grid).
    seed:
        Seed of the jitter; pixel p uses the stream keyed by (seed, p), so the
        image does not depend on the number of threads.
    leaf_albedo, ground_albedo:
        Linear sRGB reflectance [-]: (3,) for all, or (L, 3) per leaf / (V, 3)
        per ground vertex (interpolated). None (default): the light's
        ``leaf_reflectance`` / ``ground_reflectance`` (the scene's), else
        :data:`LEAF_ALBEDO` / :data:`GROUND_ALBEDO`.
    bark_albedo:
        (3,) linear sRGB reflectance of the branches [-].
    output:
        ``"xyz"`` (CIE XYZ [cd/m^2]) or ``"rgb"`` (linear sRGB, same scale).
    sun_disc:
        Draw the sun's disc (radiance ``E_sun / Omega_sun``) where rays reach it.
    ground_plane:
        Rays going down that miss the scene hit the plane z = 0, lit as open
        ground (``sky_illuminance_xyz`` + sun with shadow ray).
    jitter:
        Random sample positions in their strata (False: strata centres; with
        spp = 1 the pixel centres, for tests).

    Raises
    ------
    ParameterError
        For ``spp`` outside [1, 4096], width x height x spp past
        :data:`MAX_CAMERA_SAMPLES` (2^34, about 1.7 h of tracing), frames
        (:func:`render_hours`: one per hour) past :data:`MAX_RENDER_BYTES`
        (16 GB at 66 bytes per pixel and hour), both refused before any work
        with their estimated time and memory, an ``output`` other than "xyz" or
        "rgb", reflectances outside [0, 1] [-] or of the wrong shape, or
        lights whose scenes' reflectances differ when none is given.
    """
    return render_hours(
        geometry,
        [light],
        camera,
        spp=spp,
        seed=seed,
        leaf_albedo=leaf_albedo,
        bark_albedo=bark_albedo,
        ground_albedo=ground_albedo,
        output=output,
        sun_disc=sun_disc,
        ground_plane=ground_plane,
        jitter=jitter,
    )[0]


def _lights_albedo(given: ArrayLike | None, lights: Sequence[RenderLight], what: str) -> ArrayLike:
    """The leaves' (``what = "leaf"``) or the ground's reflectance: ``given``, else
    the lights' ``<what>_reflectance`` (their scene's), else :data:`LEAF_ALBEDO` /
    :data:`GROUND_ALBEDO`; ParameterError if the lights differ (one batch of
    hours renders each surface in one colour)."""
    if given is not None:
        return given
    chosen = {
        None if (v := getattr(light, f"{what}_reflectance")) is None else tuple(np.asarray(v))
        for light in lights
    }
    if len(chosen) > 1:
        raise ParameterError(
            f"lights: their {what}_reflectance differ; render them apart, or pass {what}_albedo"
        )
    one = chosen.pop()
    if one is None:
        return LEAF_ALBEDO if what == "leaf" else GROUND_ALBEDO
    return one


def _duration(seconds: float) -> str:
    """``seconds`` as a rounded time for a message: "40 s", "25 min", "16 h"."""
    if seconds < 120.0:
        return f"{seconds:.0f} s"
    if seconds < 7200.0:
        return f"{seconds / 60.0:.0f} min"
    return f"{seconds / 3600.0:.0f} h"


def _check_render_size(camera: Camera, spp: int, hours: int) -> None:
    """ParameterError before any work for a render past :data:`MAX_CAMERA_SAMPLES`
    or :data:`MAX_RENDER_BYTES`, giving its estimated time and memory."""
    w, h = int(camera.width), int(camera.height)
    samples = w * h * spp
    seconds = samples / RENDER_SAMPLES_PER_SECOND * (1.0 + RENDER_HOUR_SHARE * (hours - 1))
    gb = RENDER_BYTES_PER_PIXEL_HOUR * w * h * hours / 1e9
    cost = (
        f"about {_duration(seconds)} at the {RENDER_SAMPLES_PER_SECOND / 1e6:.1f} M samples/s "
        f"measured (docs/render.md), and {gb:.1f} GB for {hours} hour(s)' frames"
    )
    if samples > MAX_CAMERA_SAMPLES:
        raise ParameterError(
            f"width x height x spp: {w} x {h} x {spp} = {samples:.3g} camera samples is more "
            f"than the {MAX_CAMERA_SAMPLES:.3g} one render may trace ({cost}); lower spp or "
            "the image size, or render tiles"
        )
    if gb * 1e9 > MAX_RENDER_BYTES:
        raise ParameterError(
            f"lights: {hours} hours of {w} x {h} px frames would hold more than the "
            f"{MAX_RENDER_BYTES / 1e9:.0f} GB one call may ({cost}); render the hours in "
            "smaller batches"
        )


def render_hours(
    geometry: RenderGeometry,
    lights: Sequence[RenderLight],
    camera: Camera,
    spp: int = 4,
    seed: int = 0,
    leaf_albedo: ArrayLike | None = None,
    bark_albedo: ArrayLike = BARK_ALBEDO,
    ground_albedo: ArrayLike | None = None,
    output: str = "xyz",
    sun_disc: bool = True,
    ground_plane: bool = True,
    jitter: bool = True,
) -> list[Rendering]:
    """One frame per hour's light in ``lights``, seen by ``camera`` with the same samples.

    Equal, frame by frame and bit for bit, to :func:`render` of each light
    (same arguments), but each camera ray is traced once for all the hours:
    where it hits does not depend on the hour, only its shading (the sun's
    shadow ray, the sky) does. The sky tables of all hours must have the same
    grid. Each frame's :attr:`Rendering.seconds` is the batch's time divided
    by the number of hours.
    """
    if output not in ("xyz", "rgb"):
        raise ParameterError(f"output: must be 'xyz' or 'rgb', got {output!r}")
    spp = whole("spp", spp, 1, 4096)
    seed = whole("seed", seed, 0, 2**64 - 1)
    if len(lights) == 0:
        raise ParameterError("lights: needs at least one RenderLight")
    _check_render_size(camera, spp, len(lights))
    if ground_plane and float(camera.position[2]) <= 0.0:
        raise ParameterError(
            f"camera: position z = {float(camera.position[2]):g} m is not above the ground "
            "(z = 0), which hides everything from it; raise the camera, or pass "
            "ground_plane=False to look through the ground"
        )
    n, v = geometry.n_leaves, geometry.n_ground_vertices
    grids = {light.sky.xyz.shape for light in lights}
    if len(grids) != 1:
        raise ParameterError(f"lights: the sky tables must share one grid, got {sorted(grids)}")
    front, back, ground_sky, ambient, sun_e, sun_d, sky = ([] for _ in range(7))
    for light in lights:
        front.append(_rows("leaf_front_xyz", light.leaf_front_xyz, n, "[lux]"))
        back.append(_rows("leaf_back_xyz", light.leaf_back_xyz, n, "[lux]"))
        ground_sky.append(_rows("ground_sky_xyz", light.ground_sky_xyz, v, "[lux]"))
        ambient.append(_vec("sky_illuminance_xyz", light.sky_illuminance_xyz, "[lux]"))
        sun_e.append(_vec("sun_normal_xyz", light.sun_normal_xyz, "[lux]"))
        d = _vec("sun_direction", light.sun_direction, "[-]")
        if not np.any(d):
            raise ParameterError("sun_direction: must be a non-zero vector")
        sun_d.append(d)
        sky.append(light.sky.xyz)
    t0 = time.perf_counter()
    images, kinds = _core.render_frames(
        geometry.scene._scene,
        geometry.ground_triangles,
        v,
        _to_rgb(np.stack(front)),
        _to_rgb(np.stack(back)),
        geometry.leaf_normals,
        _to_rgb(np.stack(ground_sky)),
        _to_rgb(np.stack(ambient)),
        np.ascontiguousarray(np.stack(sun_d)),
        _to_rgb(np.stack(sun_e)),
        _to_rgb(np.stack(sky)),
        bool(sun_disc),
        bool(ground_plane),
        _albedo("leaf_albedo", _lights_albedo(leaf_albedo, lights, "leaf"), n),
        _albedo("bark_albedo", bark_albedo, 1)[0],
        _albedo("ground_albedo", _lights_albedo(ground_albedo, lights, "ground"), v),
        *camera._args(),
        spp,
        seed,
        bool(jitter),
    )
    seconds = (time.perf_counter() - t0) / len(lights)
    out = []
    for image, kind in zip(images, kinds, strict=True):
        if output == "xyz":
            image = (image.astype(np.float64) @ _RGB_TO_XYZ_T).astype(np.float32)
        out.append(Rendering(image=image, kind=kind, space=output, seconds=seconds))
    return out


def filmic(x: ArrayLike) -> NDArray[np.float64]:
    """The filmic tone curve of Narkowicz's fit to the ACES reference rendering transform,
    ``f(x) = x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14)`` clipped to [0, 1] (x >= 0
    exposed linear value, f linear display value): a toe, near-linear mid-tones
    (f(0.18) = 0.27) and a soft shoulder (f(1) = 0.80, f(4) = 0.97)."""
    x = np.maximum(np.asarray(x, dtype=np.float64), 0.0)
    return np.clip(x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0)


def exposure_for(
    frame: Rendering | ArrayLike, percentile: float = 90.0, white: float = 1.0
) -> float:
    """One exposure [m^2/cd] for all the frames of a day, chosen on its brightest (noon) frame.

    The ``percentile`` of the frame's pixel luminance Y [cd/m^2] is mapped to
    the exposed value ``white`` (``white = 1`` shows as 80 % linear, 91 %
    sRGB after :func:`filmic`): ``exposure = white / Y_p``. ``frame`` is a
    :class:`Rendering`, an (H, W) luminance array [cd/m^2] or, as
    :func:`tone_map` takes, an (H, W, 3) CIE XYZ array [cd/m^2] (its Y).
    ParameterError when ``Y_p`` is not above 0, or ``white / Y_p`` is not a
    finite number (a subnormal ``Y_p``).
    """
    if isinstance(frame, Rendering):
        lum = frame.luminance
    else:
        lum = np.asarray(frame, dtype=np.float64)
        if lum.ndim == 3 and lum.shape[2] == 3:
            lum = lum[..., 1]
        elif lum.ndim != 2:
            raise ParameterError(
                "frame: must be a Rendering, (H, W) luminance or (H, W, 3) XYZ [cd/m^2], "
                f"got shape {lum.shape}"
            )
    percentile = number("percentile", percentile, 0.0, 100.0, above=True)
    white = number("white", white, 0.0, above=True)
    y = float(np.percentile(lum, percentile))
    if not (np.isfinite(y) and y > 0):
        raise ParameterError(f"frame: its {percentile} % luminance is {y} cd/m^2; need > 0")
    exposure = white / y
    if not np.isfinite(exposure):  # a subnormal Y, or a white near the float range
        raise ParameterError(
            f"white / Y = {white} / {y} cd/m^2 overflows: the exposure must be a finite m^2/cd"
        )
    return exposure


def tone_map(frame: Rendering | ArrayLike, exposure: float) -> NDArray[np.uint8]:
    """Display sRGB (H, W, 3) uint8 of a frame: ``XYZ * exposure`` -> linear sRGB ->
    :func:`filmic` per channel -> sRGB transfer function (IEC 61966-2-1) -> 8 bits.

    ``frame`` is a :class:`Rendering` or (H, W, 3) CIE XYZ [cd/m^2];
    ``exposure`` [m^2/cd] from :func:`exposure_for` (the same for every hour).
    """
    exposure = number("exposure", exposure, 0.0, unit="m^2/cd", above=True)
    xyz = frame.xyz if isinstance(frame, Rendering) else np.asarray(frame, dtype=np.float64)
    if xyz.ndim != 3 or xyz.shape[2] != 3:
        raise ParameterError(f"frame: must have shape (H, W, 3) XYZ [cd/m^2], got {xyz.shape}")
    if not np.all(np.isfinite(xyz)):
        raise ParameterError("frame: must be finite XYZ [cd/m^2] (it has NaN or infinite pixels)")
    rgb = filmic(colour.xyz_to_linear_srgb(xyz * exposure))
    return np.round(colour.linear_srgb_to_srgb(rgb) * 255.0).astype(np.uint8)


#: The creation date and time (year, month, day, hour, minute, second) the
#: sRGB profile's header holds (ICC.1, bytes 24 to 35): fixed, where LittleCMS
#: stamps the current second, which gave the same image other bytes on every run.
ICC_PROFILE_DATE = (2000, 1, 1, 0, 0, 0)


@functools.cache
def srgb_icc_profile() -> bytes | None:
    """The bytes of an sRGB ICC profile (LittleCMS's, through Pillow's
    ImageCms; 588 bytes) that the PNGs carry, so colour-managed viewers show
    them as the sRGB they are, dated :data:`ICC_PROFILE_DATE` so that they are
    the same bytes on every run; None where Pillow was built without it."""
    try:
        from PIL import ImageCms

        raw = bytearray(ImageCms.ImageCmsProfile(ImageCms.createProfile("sRGB")).tobytes())
    except (ImportError, OSError, ValueError):  # pragma: no cover - Pillow without LittleCMS
        return None
    # The date is free to set while the profile carries no ID (bytes 84 to 99,
    # an MD5 over the header's date among the rest; LittleCMS writes zeros).
    if len(raw) >= 128 and not any(raw[84:100]):
        raw[24:36] = b"".join(v.to_bytes(2, "big") for v in ICC_PROFILE_DATE)
    return bytes(raw)


def save_srgb_png(image: Any, path: str | Path, text: dict[str, str] | None = None) -> Path:
    """Writes a PIL image of display-sRGB values as PNG with the sRGB profile
    (:func:`srgb_icc_profile`) and ``text`` as its text chunks (keyword ->
    value: what made it, e.g. ``Software``, ``Comment``); missing folders are
    created; returns the path."""
    from PIL.PngImagePlugin import PngInfo

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    profile = srgb_icc_profile()
    info = PngInfo()
    for key, value in (text or {}).items():
        info.add_itxt(key, value)
    image.save(p, pnginfo=info, **({"icc_profile": profile} if profile else {}))
    return p


def save_png(path: str | Path, image: ArrayLike, text: dict[str, str] | None = None) -> Path:
    """Writes an (H, W, 3) uint8 display-sRGB image as PNG through Pillow, with
    an sRGB ICC profile (:func:`srgb_icc_profile`) and ``text`` as its text
    chunks (:func:`save_srgb_png`); returns the path."""
    from PIL import Image

    a = np.asarray(image)
    if a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
        raise ParameterError(f"image: must be (H, W, 3) uint8, got {a.shape} {a.dtype}")
    return save_srgb_png(Image.fromarray(a), path, text)
