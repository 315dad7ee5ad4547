"""Per-leaf illumination of a scene with a visibility method (paper §3).

``illuminate(scene, method)`` lights both faces of every leaf, and every
ground vertex, for each hour of the scene:

* sky light through the receiver's polar plane, minus what the method says is
  hidden (``polar_plane``: the exact occlusion mask; ``v1``/``v2``/``v3``: the
  heuristic factor times the open value; ``raycast``: the reference,
  stratified ray casting of the sky model itself);
* light reflected by the open ground into the sectors below the horizon
  (luminance ``albedo * E_open / pi``), with the same occlusion;
* the direct sun by the cosine law, times the face's sunlit fraction from
  shadow rays (``sun_points**2`` rays per leaf; the heuristics use their
  factor instead of rays, as the paper's do).

The sky and ground parts are hour-independent "daylight coefficients" per
receiver (docs/illumination.md), so more hours cost only a product.
"""

from __future__ import annotations

import hashlib
import threading
import time
import warnings
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._checks import flag, number, whole
from ._csv import write_csv
from ._progress import counted, progress_calls
from .colour import illuminance_to_par_umol
from .dome import DEFAULT_DOME_LEVEL, MAX_DOME_LEVEL
from .errors import ParameterError
from .orientation import DEFAULT_SLICES, DEFAULT_STACKS
from .plant import Plant
from .polar_plane import MAX_CELLS, MAX_RINGS, PolarPlane
from .raycast import RayScene
from .scene import Scene

__all__ = [
    "FACES",
    "HEURISTIC_DEFAULTS",
    "METHODS",
    "Illumination",
    "branch_cones",
    "illuminate",
    "inside_branches",
    "inside_cones",
    "leaves_inside_branches",
    "relative_errors",
    "sun_disc_directions",
    "table_extension",
]

#: The visibility methods, by name.
METHODS = ("polar_plane", "raycast", "v1", "v2", "v3")

#: The leaf faces results are given for: of the normal ("front", "back"), by
#: which looks up or down per leaf ("upper", "lower"), or both ("total").
FACES = ("front", "back", "upper", "lower", "total")

#: Heuristic parameters fitted against ``polar_plane`` on the "paper" preset
#: (bench/fit_heuristics.py; docs/visibility.md gives the fit and the errors).
#: Loss: mean relative error of the front sky illuminance over leaves and the
#: hours 7, 12, 18 (Valencia, day 175); values rounded to 4 digits. v2's
#: dispersion sits at the fit's bound 1e4: the Poisson limit, V = exp(-S).
HEURISTIC_DEFAULTS: dict[str, dict[str, float]] = {
    "v1": {"floor": 0.6244, "extinction": 1.785},
    "v2": {"edge_on": 0.5249, "parallel": -0.4917, "dispersion": 1.0e4},
    "v3": {"edge_on": 0.6231, "parallel": 0.1981, "dispersion": 2.475, "sun_boost": 0.1562},
}

#: Offset of ground receivers above the mesh along their normal [m].
GROUND_OFFSET = 1e-4

#: ``illuminate``'s polar plane: 64 x 128 sectors, the finest that keeps
#: ``polar_plane`` inside issue 5's accuracy targets at about the cost of a
#: 32 x 64 plane with 2 x 2 mask samples (docs/accuracy.md).
DEFAULT_RINGS = 64
DEFAULT_SECTORS = 128
#: The most shadow-ray points per side of a leaf (``sun_points``), and the
#: most ray-cast strata along either axis (``raycast_samples``).
MAX_SUN_POINTS = 16
MAX_RAYCAST_STRATA = 4096
#: The most directions over the sun's disc per shadow-ray point (``sun_disc``).
MAX_SUN_DISC = 256
#: The most bytes of occlusion masks ``illuminate(..., reuse_masks=True)``
#: keeps on one plant (the paper tree's at the defaults take 3.3 MB per face).
MASK_CACHE_BYTES = 1 << 30
#: The most bytes of daylight coefficients kept with those masks on one plant
#: (so that another day costs their products only): the paper tree's at the
#: defaults take 120 MB (front, back and ground), a bigger plant's last faces
#: past it are lit from their masks again each day.
LIGHT_CACHE_BYTES = 1 << 29
#: The coarsest orientation table ``illuminate`` takes without a warning:
#: there the open sky it interpolates costs the sky light 0.2 % (mean, the
#: paper tree at level 3, against 18 x 72); at 1 x 1, 28 %.
MIN_STACKS = 3
MIN_SLICES = 12
#: ``polar_plane``'s default occlusion rays per sector along each axis.
DEFAULT_MASK_SAMPLES = 1
#: The largest ``mask_samples`` accepted (the core's).
MAX_MASK_SAMPLES: int = _core.MAX_MASK_SAMPLES
#: The most sector samples an orientation table holds (the core's): its
#: (2 stacks + 1) x slices orientations times the plane's sectors.
MAX_TABLE_SAMPLES: int = _core.MAX_TABLE_SAMPLES


def branch_cones(plant: Plant) -> NDArray[np.float64]:
    """(B, 9) truncated cones of the plant's branches: base centre (3) [m], unit
    axis (3), length [m], base radius [m], top radius [m]."""
    t = np.asarray(plant.branch_transforms, dtype=np.float64)
    if len(t) == 0:
        return np.zeros((0, 9))
    base = t[:, :3, 3]
    axis = t[:, :3, 2]
    axis = axis / np.linalg.norm(axis, axis=1)[:, None]
    return np.column_stack(
        [base, axis, plant.branch_lengths, plant.branch_base_radii, plant.branch_top_radii]
    )


def inside_branches(plant: Plant, points: Any) -> NDArray[np.bool_]:
    """(P,) whether each of ``points`` (P, 3) [m] lies inside one of the plant's
    branches: inside the six-sided prism that stands for its truncated cone
    in the masks and rays (docs/visibility.md), deeper than 1e-5 of its size
    (a point on the bark is outside), where a ray leaving the point starts
    in the wood and its mask is all occluded."""
    return _inside_prisms(branch_cones(plant), points)


def _inside_prisms(cones: NDArray[np.float64], points: Any) -> NDArray[np.bool_]:
    """(P,) whether each of ``points`` (P, 3) [m] lies inside the six-sided
    prism of one of ``cones`` (B, 9), by the core's hierarchy of the prisms."""
    c = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    if not len(cones) or not len(c):
        return np.zeros(len(c), bool)
    wood = _core.OcclusionScene(np.zeros((0, 3, 3)), np.ascontiguousarray(cones), 0)
    return np.asarray(wood.inside(c), dtype=np.bool_)


def inside_cones(cones: NDArray[np.float64], points: Any) -> NDArray[np.bool_]:
    """(P,) whether each of ``points`` (P, 3) [m] lies strictly inside one of
    the truncated ``cones`` (B, 9, as :func:`branch_cones` gives them): between
    its two end planes and nearer its axis than its radius there, the solid
    ``raycast``'s rays meet (the masks' prism is inscribed in it)."""
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    out = np.zeros(len(pts), bool)
    if not len(cones) or not len(pts):
        return out
    # Candidates: the points inside the prisms widened to contain their cones
    # (a hexagon of corner radius r / cos 30 deg = 1.155 r holds the circle of
    # radius r), found by the core's hierarchy; each then against every cone.
    wide = np.array(cones, dtype=np.float64)
    wide[:, 7:9] *= 1.2
    near = np.flatnonzero(_inside_prisms(wide, pts))
    base, axis, length = cones[:, :3], cones[:, 3:6], cones[:, 6]
    r0, r1 = cones[:, 7], cones[:, 8]
    for k in range(0, len(near), 32):
        idx = near[k : k + 32]
        d = pts[idx, None, :] - base[None]  # (p, B, 3)
        t = np.einsum("pbk,bk->pb", d, axis)
        f = t / length
        r = r0 + (r1 - r0) * f
        inside = (f > 0) & (f < 1) & (np.einsum("pbk,pbk->pb", d, d) - t * t < r * r)
        out[idx] = inside.any(axis=1)
    return out


def leaves_inside_branches(plant: Plant) -> NDArray[np.bool_]:
    """(L,) whether each leaf's centre lies inside a branch: inside its prism
    (as :func:`inside_branches` tests it, what the masks see) or inside its
    truncated cone (:func:`inside_cones`, what ``raycast``'s rays meet).

    Such a leaf (2 of the paper tree's 3268, 9 of the conifer's 8515) is not
    physical: ``raycast``'s rays start inside the wood, and ``polar_plane``
    sees it fully occluded, or (between the prism and the cone, 3 of the
    conifer's) sees sky the rays do not, so its relative errors are
    meaningless; comparisons leave them out (docs/accuracy.md)."""
    c, cones = plant.leaf_centers, branch_cones(plant)
    return _inside_prisms(cones, c) | inside_cones(cones, c)


def relative_errors(
    est: NDArray[np.float64], ref: NDArray[np.float64], open_: NDArray[np.float64] | None = None
) -> dict[str, float]:
    """Per-(leaf, hour) relative errors of ``est`` against ``ref`` (same shape) [-].

    Over the pairs where ``ref > 0``: ``mean``, ``median`` and ``p95`` of
    ``|est / ref - 1|``, its mean signed value ``bias``, the bias of the
    totals ``total_bias`` and the number of ``pairs`` (NaNs when there are
    none). With ``open_`` (the unoccluded values), also ``open_mean`` =
    mean ``|est - ref| / open_``: the error as a share of the open light,
    bounded where ``ref`` is tiny. Shapes must be equal (no broadcasting).
    """
    est, ref = np.asarray(est, dtype=np.float64), np.asarray(ref, dtype=np.float64)
    if est.shape != ref.shape or (open_ is not None and np.shape(open_) != ref.shape):
        got = f"est {est.shape}, ref {ref.shape}"
        got += "" if open_ is None else f", open_ {np.shape(open_)}"
        raise ParameterError(f"relative_errors: est, ref and open_ must have equal shapes, {got}")
    ok = ref > 0
    if not ok.any():
        nan = float("nan")
        out = {"mean": nan, "median": nan, "p95": nan, "bias": nan, "total_bias": nan}
        out["pairs"] = 0
    else:
        rel = (est[ok] - ref[ok]) / ref[ok]
        out = {
            "mean": float(np.mean(np.abs(rel))),
            "median": float(np.median(np.abs(rel))),
            "p95": float(np.percentile(np.abs(rel), 95)),
            "bias": float(np.mean(rel)),
            "total_bias": float(est[ok].sum() / ref[ok].sum() - 1.0),
            "pairs": int(ok.sum()),
        }
    if open_ is not None:
        o = open_ > 0
        out["open_mean"] = float(np.mean(np.abs(est[o] - ref[o]) / open_[o]))
    return out


@dataclass
class Illumination:
    """The light on every leaf face and ground vertex of a scene, per hour.

    L leaves, H hours, G ground vertices. Illuminances are in lux (Y of CIE
    XYZ); ``*_xyz`` arrays hold all three tristimulus values [lux]. A leaf's
    *front* is the side its normal points to (counter-clockwise vertices, the
    paper's face), not necessarily the upper one: ``Plant.leaf_normals[:, 2]``
    tells which face looks up, and :meth:`par_umol` and :meth:`daily_integral`
    take ``face="upper"`` or ``"lower"`` to choose it per leaf. Hours are
    columns in the order of ``scene.solar_times`` (increasing):
    :meth:`hour_index` finds one.

    Attributes
    ----------
    scene : Scene
        The scene lit.
    method : str
        The visibility method's name (one of :data:`METHODS`).
    sky_illuminance : (L, H) array [lux]
        Sky illuminance on the front face, occluded.
    sun_illuminance : (L, H) array [lux]
        Direct sun on the front face, with shadows.
    ground_illuminance : (L, H) array [lux]
        Light reflected by the ground onto the front face.
    back_sky_illuminance, back_sun_illuminance, back_ground_illuminance : (L, H) arrays [lux]
        The same three for the back face (0 when ``back_faces=False``).
    front_xyz : (L, H, 3) array [lux]
        Total CIE XYZ illuminance of the front face: sky, sun and ground.
    back_xyz : (L, H, 3) array [lux]
        Total CIE XYZ illuminance of the back face.
    sky_view_factor : (L,) array [-]
        Form factor from the front face to the sky no leaf or branch hides;
        for the heuristics, the open form factor times V averaged over the
        hours with the sun up (over all hours if it is never up), so for
        ``v1`` and ``v3`` it depends on the daylight hours asked for.
    back_sky_view_factor : (L,) array [-]
        The same for the back face.
    ground_sky_xyz : (G, H, 3) array [lux]
        Sky CIE XYZ illuminance on the ground vertices, occluded by the plant.
    ground_sun_illuminance : (G, H) array [lux]
        Direct sun on the ground vertices, with the plant's shadow.
    ground_sky_view_factor : (G,) array [-]
        Sky view factor of the ground vertices.
    sunlit_fraction : (L, H) array [-]
        Share of the front face the direct sun reaches: from the shadow rays
        (``sun_points``² per quad, so steps of 1/4 at the default 2), the
        heuristic's factor for ``v1``-``v3``; 0 when the sun is down or
        behind the face.
    back_sunlit_fraction : (L, H) array [-]
        The same for the back face.
    seconds : dict of str to float [s]
        Wall-clock seconds per stage: ``table``, ``bvh`` (``raycast`` only),
        ``shadow_scene`` (the sun's projected shadows), ``occluders``,
        ``ground``, ``masks``, ``light``, ``sun``, ``rays`` (``raycast``
        only), the heuristic (``v1``, ``v2``, ``v3``); a stage not run is
        absent.
    info : dict of str
        Method parameters and work counters.

    PAR (photosynthetically active radiation) is not stored but derived from
    the XYZ illuminances by the spectrum of each hour's sky and sun:

    par_umol(face) : (L, H) array [umol m^-2 s^-1]
        PAR photon flux density on a face (:meth:`par_umol`).
    daily_integral(face, "par") : (L,) array [mol m^-2 d^-1]
        The daily light integral (:meth:`daily_integral`; with ``"lux"``, the
        light exposure [lux h]).
    to_dataframe() columns
        ``front_par_umol_m2_s``, ``back_par_umol_m2_s`` and
        ``total_par_umol_m2_s`` [umol m^-2 s^-1]; :meth:`daily_dataframe`'s
        ``*_dli_mol_m2_d`` [mol m^-2 d^-1].
    """

    scene: Scene
    method: str
    sky_illuminance: NDArray[np.float64]
    sun_illuminance: NDArray[np.float64]
    ground_illuminance: NDArray[np.float64]
    back_sky_illuminance: NDArray[np.float64]
    back_sun_illuminance: NDArray[np.float64]
    back_ground_illuminance: NDArray[np.float64]
    front_xyz: NDArray[np.float64]
    back_xyz: NDArray[np.float64]
    sky_view_factor: NDArray[np.float64]
    back_sky_view_factor: NDArray[np.float64]
    ground_sky_xyz: NDArray[np.float64]
    ground_sun_illuminance: NDArray[np.float64]
    ground_sky_view_factor: NDArray[np.float64]
    sunlit_fraction: NDArray[np.float64]
    back_sunlit_fraction: NDArray[np.float64]
    seconds: dict[str, float] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    def __repr__(self) -> str:
        stages = ", ".join(f"{k} {v:.2f}" for k, v in self.seconds.items())
        t = self.scene.solar_times
        svf = float(np.mean(self.sky_view_factor)) if self.sky_view_factor.size else float("nan")
        return (
            f"Illumination(method={self.method!r}, leaves={self.sky_illuminance.shape[0]}, "
            f"hours={len(t)} ({t.min():g}..{t.max():g} h), "
            f"ground_vertices={self.ground_sky_view_factor.shape[0]}, "
            f"mean front sky view factor={svf:.3f}, "
            f"seconds={{{stages}}})"
        )

    # --- views ------------------------------------------------------------

    @property
    def hours(self) -> NDArray[np.float64]:
        """(H,) local apparent solar times [h]."""
        return self.scene.solar_times

    @property
    def sun_direction(self) -> NDArray[np.float64]:
        """(H, 3) unit vectors towards the sun."""
        return self.scene.sun_directions

    @property
    def sun_normal_illuminance(self) -> NDArray[np.float64]:
        """(H,) direct normal illuminance of the calibrated sun [lux]."""
        return self.scene.sun_normal_xyz[:, 1]

    @property
    def open_ground_illuminance(self) -> NDArray[np.float64]:
        """(H,) horizontal illuminance on open ground, sky plus sun [lux]."""
        return self.scene.open_ground_xyz[:, 1]

    @property
    def front_illuminance(self) -> NDArray[np.float64]:
        """(L, H) total on the front face: sky + sun + ground [lux]."""
        return self.sky_illuminance + self.sun_illuminance + self.ground_illuminance

    @property
    def back_illuminance(self) -> NDArray[np.float64]:
        """(L, H) total on the back face [lux]; NaN (unknown) when the back
        faces were not lit (``back_faces=False``: their components are 0)."""
        if not self.has_back_faces:
            return np.full(self.sky_illuminance.shape, np.nan)
        return self.back_sky_illuminance + self.back_sun_illuminance + self.back_ground_illuminance

    @property
    def total_illuminance(self) -> NDArray[np.float64]:
        """(L, H) both faces together [lux]: the light incident on the leaf's
        front and back faces per unit leaf area, summed (incident, not
        absorbed: no leaf absorptance or transmittance is applied); NaN
        without the back faces."""
        return self.front_illuminance + self.back_illuminance

    @property
    def ground_xyz(self) -> NDArray[np.float64]:
        """(G, H, 3) total XYZ on the ground vertices, sky plus sun [lux]."""
        return _sky_plus_sun(self.scene, self.ground_sky_xyz, self.ground_sun_illuminance)

    def hour_index(self, hour: float) -> int:
        """The column of solar time ``hour`` [h] in the (L, H) arrays; ParameterError
        if the scene has no such hour (within 1e-6 h)."""
        hour = number("hour", hour, unit="h")
        k = int(np.argmin(np.abs(self.hours - hour)))
        if abs(self.hours[k] - hour) > 1e-6:
            raise ParameterError(
                f"hour: {hour!r} h is not one of the scene's solar times {self.hours.tolist()}"
            )
        return k

    @property
    def has_back_faces(self) -> bool:
        """Whether the back faces were lit (``illuminate(..., back_faces=True)``,
        the default); without them their arrays are zero, and what needs them
        (faces "back", "upper", "lower", "total", :meth:`star`, rendering)
        refuses, or is NaN in the tables."""
        return bool(self.info.get("back_faces", True))

    def _faces(self, face: str) -> tuple[str, ...]:
        if face not in FACES:
            names = ", ".join(map(repr, FACES))
            raise ParameterError(f"face: must be one of {names}, got {face!r}")
        if face != "front" and not self.has_back_faces:
            raise ParameterError(
                f"face: {face!r} needs the back faces' light (the upper or lower face of a "
                "leaf is its back where it faces the other way), but this result was lit "
                "with back_faces=False; use face='front' or light with back_faces=True"
            )
        return ("front", "back") if face == "total" else (face,)

    def _per_face(self, face: str, front: NDArray[Any], back: NDArray[Any]) -> NDArray[Any]:
        """(L, H) ``front`` or ``back`` values of ``face`` (upper and lower picked per leaf)."""
        if face in ("front", "back"):
            return front if face == "front" else back
        up = self.scene.plant.leaf_normals[:, 2] >= 0.0
        if face == "lower":
            up = ~up
        return np.where(up.reshape((-1,) + (1,) * (front.ndim - 1)), front, back)

    def par_umol(self, face: str = "front") -> NDArray[np.float64]:
        """(L, H) PAR photon flux density on a face [umol m^-2 s^-1].

        ``face``: "front" or "back" (of the normal), "upper" or "lower" (the
        face looking up or down, chosen per leaf by its normal's z), or
        "total" (front plus back). Converted per hour with the spectra of the
        sky and the sun (:func:`polarplane.colour.illuminance_to_par_umol` of
        each XYZ).
        """
        if self._faces(face) == ("front", "back"):
            return self.par_umol("front") + self.par_umol("back")
        return _xyz_to_par(self._per_face(face, self.front_xyz, self.back_xyz))

    def daily_integral(self, face: str = "front", quantity: str = "lux") -> NDArray[np.float64]:
        """(L,) the light a face receives over the scene's hours, by the
        trapezoidal rule between its first and last hour.

        ``quantity="lux"``: light exposure [lux h]; ``"par"``: the daily light
        integral [mol m^-2 d^-1] (PAR photons, :meth:`par_umol` times 3600 s/h
        over 10^6 umol/mol). ``face`` as in :meth:`par_umol`. Light before
        the first and after the last hour is not counted: for a whole day give
        hours from sunrise to sunset, closely spaced
        (``scene.sun_directions[:, 2] > 0`` tells which hours have the sun
        up). On open ground in Valencia on day 175 the hourly 6 to 19 h give
        1.50 % less than the day's light: 1.16 % falls outside 6 to 19 h
        (sunrise 4.6 h, sunset 19.4 h) and 0.34 % is the trapezoidal rule's
        underestimate at hourly spacing. Needs two hours or more.
        """
        self._faces(face)
        if quantity == "par":
            return self._over_hours(self.par_umol(face), quantity)
        if face == "total":
            return self._over_hours(self.total_illuminance, quantity)
        return self._over_hours(
            self._per_face(face, self.front_illuminance, self.back_illuminance), quantity
        )

    def open_daily_integral(self, quantity: str = "lux") -> float:
        """The same integral for open horizontal ground (no plant): [lux h] or,
        with ``quantity="par"``, [mol m^-2 d^-1]; the reference a leaf's
        :meth:`daily_integral` is compared with."""
        if quantity == "par":
            open_ = _xyz_to_par(np.asarray(self.scene.open_ground_xyz, dtype=np.float64))
        else:
            open_ = self.open_ground_illuminance
        return float(self._over_hours(open_, quantity))

    def _over_hours(self, per_hour: NDArray[np.float64], quantity: str) -> NDArray[np.float64]:
        """Trapezoidal integral over the hours (last axis) of illuminance [lux]
        or, for "par", of PAR [umol m^-2 s^-1] (then in mol m^-2)."""
        if quantity not in ("lux", "par"):
            raise ParameterError(f"quantity: must be 'lux' or 'par', got {quantity!r}")
        if self.scene.hours < 2:
            raise ParameterError(
                "daily_integral: needs two solar times or more to integrate over, "
                f"the scene has {self.hours.tolist()} h"
            )
        # PAR: umol m^-2 s^-1 times 3600 s/h over 10^6 umol/mol.
        scale = 3600.0 / 1e6 if quantity == "par" else 1.0
        return np.asarray(np.trapezoid(per_hour * scale, self.hours, axis=-1), dtype=np.float64)

    def to_dataframe(self) -> Any:
        """One row per leaf and hour: the leaf's position [m], normal, area [m^2],
        cluster and tree (``Plant.leaf_tree``: 0 unless the plant is an
        :func:`~polarplane.orchard` or other combination). Columns: ``leaf``,
        ``solar_time_h`` [h], ``x_m y_m z_m`` [m], ``nx ny nz``, ``area_m2``
        [m^2], ``cluster``, ``tree``; per face (``front_``, ``back_``) its
        ``sky_view_factor`` and ``sunlit_fraction`` [-], ``sky_lux``,
        ``sun_lux``, ``ground_lux`` and their sum ``lux`` [lux], and
        ``par_umol_m2_s`` [umol m^-2 s^-1]; both faces summed, ``total_lux``
        and ``total_par_umol_m2_s``. ``attrs`` hold what made it (method and
        its settings: plane, ``occlusion``, ``branches``, ``sun_points``,
        ``sun_disc``, ``raycast``'s strata and seed, a heuristic's ``params``
        (numbers; an infinite dispersion as the text ``"inf"``, so the
        metadata is strict JSON), the table's grid and the ground mesh; site,
        year, day, solar times, sky, ground albedo, plant, version), which
        :meth:`to_parquet` keeps in the file. Lit with
        ``back_faces=False``, the ``back_`` and ``total_`` columns are NaN."""
        import pandas as pd

        nl, nh = self.sky_illuminance.shape
        leaf = np.repeat(np.arange(nl), nh)
        hour = np.tile(self.hours, nl)
        par = self.par_umol("front").ravel()
        back_par = (
            self.par_umol("back").ravel() if self.has_back_faces else np.full_like(par, np.nan)
        )
        cols = {
            "leaf": leaf,
            "solar_time_h": hour,
            **self._leaf_columns(leaf),
            "front_sky_view_factor": self.sky_view_factor[leaf],
            "back_sky_view_factor": self.back_sky_view_factor[leaf],
            "front_sunlit_fraction": self.sunlit_fraction.ravel(),
            "back_sunlit_fraction": self.back_sunlit_fraction.ravel(),
            "front_sky_lux": self.sky_illuminance.ravel(),
            "front_sun_lux": self.sun_illuminance.ravel(),
            "front_ground_lux": self.ground_illuminance.ravel(),
            "front_lux": self.front_illuminance.ravel(),
            "back_sky_lux": self.back_sky_illuminance.ravel(),
            "back_sun_lux": self.back_sun_illuminance.ravel(),
            "back_ground_lux": self.back_ground_illuminance.ravel(),
            "back_lux": self.back_illuminance.ravel(),
            "total_lux": self.total_illuminance.ravel(),
            "front_par_umol_m2_s": par,
            "back_par_umol_m2_s": back_par,
            "total_par_umol_m2_s": par + back_par,
        }
        df = pd.DataFrame(cols)
        if not self.has_back_faces:  # backs not lit: unknown, not dark
            unknown = [c for c in df.columns if c.startswith(("back_", "total_"))]
            df[unknown] = np.nan
        df.attrs.update(self._metadata())
        return df

    def daily_dataframe(self) -> Any:
        """One row per leaf, over the scene's solar times: ``leaf``, its
        position ``x_m y_m z_m`` [m], normal ``nx ny nz``, ``area_m2`` [m^2],
        ``cluster``, ``tree``, the faces' ``front_sky_view_factor`` and
        ``back_sky_view_factor`` [-], the daily light integrals of PAR
        ``front_dli_mol_m2_d``, ``back_dli_mol_m2_d`` and
        ``total_dli_mol_m2_d`` [mol m^-2 d^-1] (:meth:`daily_integral`:
        trapezoidal over the solar times only, not a whole day), the daily
        illuminance ``total_lux_h`` [lx h], and ``sun_h`` [h], the time in
        direct sun (the sunlit fraction of whichever face the sun reaches,
        integrated the same way). Integrals are NaN with fewer than two
        solar times, and those of back faces and totals when the result was
        lit with ``back_faces=False`` (as is the back sky view factor;
        ``sun_h`` then counts front faces only). ``attrs`` as
        :meth:`to_dataframe`'s."""
        import pandas as pd

        plant = self.scene.plant
        nl = len(plant)
        two = self.scene.hours >= 2

        backs = self.has_back_faces

        def daily(face: str, quantity: str) -> NDArray[np.float64]:
            if not two or (face != "front" and not backs):  # no backs lit: NaN, not 0
                return np.full(nl, np.nan)
            return self.daily_integral(face, quantity)

        sunlit = np.maximum(self.sunlit_fraction, self.back_sunlit_fraction)
        sun_h = np.trapezoid(sunlit, self.hours, axis=-1) if two else np.full(nl, np.nan)
        df = pd.DataFrame(
            {
                "leaf": np.arange(nl),
                **self._leaf_columns(np.arange(nl)),
                "front_sky_view_factor": self.sky_view_factor,
                "back_sky_view_factor": self.back_sky_view_factor if backs else np.full(nl, np.nan),
                "front_dli_mol_m2_d": daily("front", "par"),
                "back_dli_mol_m2_d": daily("back", "par"),
                "total_dli_mol_m2_d": daily("total", "par"),
                "total_lux_h": daily("total", "lux"),
                "sun_h": np.asarray(sun_h, dtype=np.float64),
            }
        )
        df.attrs.update(self._metadata())
        return df

    def _leaf_columns(self, leaf: NDArray[np.int64]) -> dict[str, Any]:
        """The tables' columns of leaves ``leaf`` (indices, repeats allowed):
        centre [m], normal, area [m^2], cluster and tree."""
        plant = self.scene.plant
        c, n = plant.leaf_centers[leaf], plant.leaf_normals[leaf]
        return {
            "x_m": c[:, 0],
            "y_m": c[:, 1],
            "z_m": c[:, 2],
            "nx": n[:, 0],
            "ny": n[:, 1],
            "nz": n[:, 2],
            "area_m2": plant.leaf_areas[leaf],
            "cluster": plant.leaf_cluster[leaf],
            "tree": plant.leaf_tree[leaf],
        }

    def _metadata(self) -> dict[str, Any]:
        """What made the result, for the files' metadata: the method and its
        settings (plane, mask samples, the orientation table's stacks and
        slices and the dome's level, whether leaves and branches occluded,
        shadow-ray points and sun-disc points; ``raycast``'s strata and seed,
        a heuristic's parameters), the scene's site, day, hours, sky, ground
        and plant."""
        sc = self.scene
        cal = sc.sky_calibration
        out = {
            "method": self.method,
            "latitude_deg": float(sc.site.latitude),
            "longitude_deg": float(sc.site.longitude),
            "elevation_m": float(sc.site.elevation),
            "year": int(sc.year),
            "day_of_year": int(sc.day_of_year),
            "solar_times_h": [float(h) for h in self.hours],
            "turbidity": float(sc.turbidity),
            "sky_calibration": cal
            if isinstance(cal, str) or cal is None
            else np.asarray(cal, dtype=np.float64).tolist(),
            "ground_albedo": float(sc.ground_albedo),
            "plant": str(sc.plant.source),
            "plant_seed": sc.plant.seed,
            "leaves": len(sc.plant),
            "trees": int(sc.plant.trees),
            "polarplane": _core.__version__,
        }
        keys = (
            "rings",
            "sectors",
            "mask_samples",
            "own_plane",
            "ground",
            "back_faces",
            "occlusion",
            "branches",
            "sun_points",
            "sun_disc",
            "seed",
            "stacks",
            "slices",
            "dome_level",
        )
        for key in keys:
            if key in self.info:
                value = self.info[key]
                out[key] = bool(value) if isinstance(value, bool) else int(value)
        if "raycast_samples" in self.info:
            out["raycast_samples"] = [int(k) for k in self.info["raycast_samples"]]
        if self.info.get("params"):  # a heuristic's parameters
            # The dispersion's inf (the Poisson limit) as the text "inf", which
            # float() reads back: JSON has no infinity, and the token Python's
            # json writes for it, Infinity, strict parsers refuse.
            out["params"] = {
                k: float(v) if np.isfinite(v) else str(float(v))
                for k, v in self.info["params"].items()
            }
        g = sc.ground
        out["ground_mesh"] = {
            "extent_m": float(g.extent),
            "cells": int(g.cells),
            "perturbation_m": float(g.perturbation),
            "height_jitter_m": float(g.height_jitter),
            "seed": int(g.seed),
        }
        return out

    def star(self, per_tree: bool = True) -> NDArray[np.float64]:
        """(T, H) silhouette to total area ratio of each tree's leaves per hour [-];
        ``per_tree=False``: (H,) of all the plant's leaves together.

        STAR (Oker-Blom and Smolander 1988; Sinoquet et al. 1998): the area
        of the tree's leaves' shadow cast on a plane perpendicular to the sun
        over their total one-sided area, i.e. the sunlit leaf area projected
        on that plane: ``sum(area * (f_front * max(cos, 0) + f_back *
        max(-cos, 0))) / sum(area)`` with ``cos = normal . sun`` and the
        faces' sunlit fractions (:attr:`sunlit_fraction`; shadows of branches
        included when they occlude, of other trees in an orchard too). 0 with
        the sun down; a lone flat leaf gives cos(zenith) for a horizontal one,
        a spherical crown of leaves of random normals about 0.5 times its
        self-shading. Needs the back faces lit (``illuminate(...,
        back_faces=True)``, the default; else ParameterError). T as
        :attr:`Plant.trees`.
        """
        per_tree = flag("per_tree", per_tree)
        if not self.has_back_faces:
            raise ParameterError(
                "star: needs both faces' sunlit fractions (a leaf may turn its back to "
                "the sun); this result was lit with back_faces=False"
            )
        plant = self.scene.plant
        cos = np.asarray(plant.leaf_normals) @ np.asarray(self.scene.sun_directions).T
        lit = self.sunlit_fraction * np.maximum(cos, 0.0)
        lit += self.back_sunlit_fraction * np.maximum(-cos, 0.0)
        projected = np.asarray(plant.leaf_areas)[:, None] * lit
        if not per_tree:
            total = float(plant.leaf_areas.sum())
            return projected.sum(axis=0) / total if total > 0 else np.zeros(self.scene.hours)
        out = np.zeros((plant.trees, self.scene.hours))
        for t in range(plant.trees):
            own = plant.leaf_tree == t
            total = float(plant.leaf_areas[own].sum())
            if total > 0:
                out[t] = projected[own].sum(axis=0) / total
        return out

    def tree_dataframe(self) -> Any:
        """One row per tree of the plant (``Plant.leaf_tree``; one row for a plant
        on its own): ``tree``, ``leaves``, ``leaf_area_m2`` [m^2], where the
        crown stands, ``x_m`` and ``y_m`` [m] (x east, y north: the
        leaf-area-weighted centre of its leaves; for a tree without leaves,
        the base of its trunk), the front
        faces' ``front_sky_view_factor`` [-] and both faces' daily light
        integral ``dli_mol_m2_d`` [mol m^-2 d^-1], each a leaf-area-weighted
        mean over the tree's leaves, the PAR incident on the tree's leaves
        ``intercepted_mol_d`` [mol d^-1] (both faces: the sum of area times
        integral), and ``open_dli_mol_m2_d``, open ground's integral for
        comparison. All three integrate over the scene's solar times only,
        by the trapezoidal rule from the first to the last
        (:meth:`daily_integral`), not over a whole day: light before the first
        and after the last solar time is not counted. They are NaN with fewer
        than two solar times, and the two of both faces without the back
        faces (``back_faces=False``); ``attrs`` as :meth:`to_dataframe`'s."""
        import pandas as pd

        plant = self.scene.plant
        area = np.asarray(plant.leaf_areas, dtype=np.float64)
        both = self.scene.hours >= 2 and self.has_back_faces
        dli = self.daily_integral("total", "par") if both else np.full(len(plant), np.nan)
        two = self.scene.hours >= 2
        open_dli = self.open_daily_integral("par") if two else float("nan")
        centers, nan = np.asarray(plant.leaf_centers, dtype=np.float64), float("nan")
        bases = np.asarray(plant.branch_transforms, dtype=np.float64)[:, :3, 3]
        rows = []
        for t in range(plant.trees):
            own = plant.leaf_tree == t
            a = area[own]
            weighted = a.sum() > 0
            wood = plant.branch_tree == t
            if weighted:
                x, y = np.average(centers[own, :2], axis=0, weights=a)
            elif wood.any():  # a leafless tree: where its trunk stands
                roots = wood & (plant.branch_parents < 0)
                x, y = bases[roots if roots.any() else wood, :2].mean(axis=0)
            else:
                x = y = nan
            rows.append(
                {
                    "tree": t,
                    "leaves": int(own.sum()),
                    "leaf_area_m2": float(a.sum()),
                    "x_m": float(x),
                    "y_m": float(y),
                    "front_sky_view_factor": float(np.average(self.sky_view_factor[own], weights=a))
                    if weighted
                    else nan,
                    "dli_mol_m2_d": float(np.average(dli[own], weights=a)) if weighted else nan,
                    "intercepted_mol_d": float(np.sum(a * dli[own])),
                    "open_dli_mol_m2_d": open_dli,
                }
            )
        df = pd.DataFrame(rows)
        df.attrs.update(self._metadata())
        return df

    def ground_dataframe(self) -> Any:
        """One row per ground vertex and hour: the vertex's position [m], its
        sky view factor [-], sky, sun and total illuminance [lux] and PAR
        [umol m^-2 s^-1], the plant's occlusion and shadow included: the data
        of the tree's shadow. ParameterError if the ground was not lit
        (``illuminate(..., ground=False)``)."""
        import pandas as pd

        self._check_ground()
        p = self.scene.ground.vertices
        ng, nh = self.ground_sun_illuminance.shape
        g = np.repeat(np.arange(ng), nh)
        total = self.ground_xyz
        df = pd.DataFrame(
            {
                "vertex": g,
                "solar_time_h": np.tile(self.hours, ng),
                "x_m": p[g, 0],
                "y_m": p[g, 1],
                "z_m": p[g, 2],
                "sky_view_factor": self.ground_sky_view_factor[g],
                "sky_lux": self.ground_sky_xyz[..., 1].ravel(),
                "sun_lux": self.ground_sun_illuminance.ravel(),
                "total_lux": total[..., 1].ravel(),
                "par_umol_m2_s": _xyz_to_par(total).ravel(),
            }
        )
        df.attrs.update(self._metadata())
        return df

    def ground_sunlit_fraction(self) -> NDArray[np.float64]:
        """(G, H) the share of the sun each ground vertex sees past the plant
        [-] (0 or 1 with a point sun; between in penumbras with
        ``sun_disc``), 0 where the sun is down or behind the vertex's slope."""
        s = self.scene.sun_directions
        cos = np.maximum(self.scene.ground.normals @ s.T, 0.0)
        direct = self.sun_normal_illuminance[None, :] * cos
        with np.errstate(invalid="ignore", divide="ignore"):
            f = np.where(direct > 0, self.ground_sun_illuminance / direct, 0.0)
        return np.asarray(np.clip(f, 0.0, 1.0), dtype=np.float64)

    def ground_daily_dataframe(self) -> Any:
        """One row per ground vertex over the scene's solar times: the light
        under and around the plant over the day (an understory's or an
        intercrop's). Columns: ``vertex``, its position ``x_m y_m z_m`` [m],
        ``sky_view_factor`` [-], the daily light integral of PAR
        ``dli_mol_m2_d`` [mol m^-2 d^-1] and the daily illuminance
        ``lux_h`` [lx h] (trapezoidal over the solar times, as
        :meth:`daily_integral`), ``open_share`` [-], the vertex's DLI over
        open horizontal ground's (:meth:`open_daily_integral`; a vertex on a
        slope facing the sun may pass 1), and ``sun_h`` [h], the time in
        direct sun (:meth:`ground_sunlit_fraction` integrated the same way).
        Integrals are NaN with fewer than two solar times. ParameterError if
        the ground was not lit. ``attrs`` as :meth:`to_dataframe`'s."""
        import pandas as pd

        self._check_ground()
        p = self.scene.ground.vertices
        ng = len(p)
        if self.scene.hours >= 2:
            dli = self._over_hours(_xyz_to_par(self.ground_xyz), "par")
            lux_h = self._over_hours(self.ground_xyz[..., 1], "lux")
            sun_h = np.trapezoid(self.ground_sunlit_fraction(), self.hours, axis=-1)
            open_dli = self.open_daily_integral("par")
            share = dli / open_dli if open_dli > 0 else np.full(ng, np.nan)
        else:
            dli = lux_h = sun_h = share = np.full(ng, np.nan)
        df = pd.DataFrame(
            {
                "vertex": np.arange(ng),
                "x_m": p[:, 0],
                "y_m": p[:, 1],
                "z_m": p[:, 2],
                "sky_view_factor": self.ground_sky_view_factor,
                "dli_mol_m2_d": dli,
                "lux_h": lux_h,
                "open_share": share,
                "sun_h": np.asarray(sun_h, dtype=np.float64),
            }
        )
        df.attrs.update(self._metadata())
        return df

    def _check_ground(self) -> None:
        """ParameterError if the ground was not lit."""
        if not self.info.get("ground", True):
            raise ParameterError(
                "ground: this result was computed with ground=False; "
                "call illuminate(scene, ..., ground=True) for the ground's light"
            )

    def to_csv(self, path: str | Path, table: str = "leaves") -> Path:
        """Writes :meth:`to_dataframe` (``table="leaves"``, one row per leaf
        and hour), :meth:`daily_dataframe` (``"daily"``, one row per leaf),
        :meth:`ground_dataframe` (``"ground"``, one row per ground vertex and
        hour) or :meth:`ground_daily_dataframe` (``"ground_daily"``, one row
        per ground vertex) as CSV (missing folders are created; ``.csv.gz``
        and other compressed names as pandas infers them); returns the path.
        What made it (the method, site, day and sky: ``DataFrame.attrs``, as
        :meth:`to_parquet` keeps them) goes to a JSON file beside it,
        ``<path>.json`` (``leaves.csv.json``), so the CSV stays the plain
        table ``pandas.read_csv`` reads; read both back with ``df =
        pandas.read_csv(path); df.attrs = json.loads(Path(f"{path}.json")
        .read_text())``. A Parquet name (``.parquet``, ``.pq``) is refused: it
        would hold CSV text."""
        make = self._table(table)
        p = _table_path(path, "CSV", "to_parquet", (".parquet", ".pq"))
        return write_csv(make(), p)

    def to_parquet(self, path: str | Path, table: str = "leaves") -> Path:
        """Writes the table ``table`` names (as in :meth:`to_csv`) as Parquet
        (pyarrow; missing folders are created), its ``attrs`` (what made it:
        :meth:`to_dataframe`) in the file's metadata, which
        ``pandas.read_parquet`` restores; returns the path. A text table's
        name (``.csv``, ``.tsv``, ``.txt``) is refused: it would hold binary
        Parquet; so is a compression's suffix
        (``.parquet.gz``): Parquet compresses inside the file, and the name
        would promise a gzip file."""
        make = self._table(table)
        if table_extension(path) == (".parquet", True):
            raise ParameterError(
                f"path: {str(path)!r} ends in a compression's suffix, but Parquet compresses "
                "inside the file (snappy): name it .parquet"
            )
        p = _table_path(path, "Parquet", "to_csv", (".csv", ".tsv", ".txt"))
        make().to_parquet(p, index=False)
        return p

    def _table(self, table: str) -> Callable[[], Any]:
        """What makes the DataFrame ``table`` names: "leaves" or "daily"."""
        if table == "leaves":
            return self.to_dataframe
        if table == "daily":
            return self.daily_dataframe
        if table == "ground":
            return self.ground_dataframe
        if table == "ground_daily":
            return self.ground_daily_dataframe
        raise ParameterError(
            f"table: must be 'leaves', 'daily', 'ground' or 'ground_daily', got {table!r}"
        )

    def summary(self) -> dict[str, Any]:
        """Mean sky view factor, mean front illuminance per hour [lux], time [s]
        (the means NaN for a plant without leaves)."""
        leaves = int(self.sky_illuminance.shape[0])
        nan = float("nan")
        return {
            "method": self.method,
            "leaves": leaves,
            "mean_sky_view_factor": float(self.sky_view_factor.mean()) if leaves else nan,
            "mean_front_lux": self.front_illuminance.mean(axis=0).tolist()
            if leaves
            else [nan] * self.scene.hours,
            "seconds": float(sum(self.seconds.values())),
        }


#: The compressions pandas infers from a file name's last suffix.
COMPRESSIONS = (".gz", ".bz2", ".zip", ".xz", ".zst", ".tar")


def table_extension(path: str | Path) -> tuple[str, bool]:
    """The table format's extension of ``path``, lower case, under a
    compression's (:data:`COMPRESSIONS`), and whether there is one:
    ``"x.CSV.gz"`` gives ``(".csv", True)``."""
    p = Path(path)
    if p.suffix.lower() in COMPRESSIONS:
        return Path(p.stem).suffix.lower(), True
    return p.suffix.lower(), False


def _table_path(path: str | Path, kind: str, other: str, refused: tuple[str, ...]) -> Path:
    """``path`` with its folders made, unless its extension (under a
    compression's, :data:`COMPRESSIONS`) names another format than ``kind``
    (one of ``refused``, which ``other`` writes)."""
    p = Path(path)
    fmt, compressed = table_extension(p)
    ext = "".join(p.suffixes[-2:]).lower() if compressed else fmt
    if fmt in refused:
        raise ParameterError(
            f"path: {str(p)!r} names a {ext} file, but this writes {kind}; "
            f"use {other}, or a name that ends in {'.csv' if kind == 'CSV' else '.parquet'}"
        )
    p.parent.mkdir(parents=True, exist_ok=True)
    return p


#: Chromaticity grids of the PAR-per-lux table: x in [0.20, 0.52], y in
#: [0.20, 0.46], step 0.004 (daylight, sunlit and skylit, lies well inside).
_PAR_X = np.linspace(0.20, 0.52, 81)
_PAR_Y = np.linspace(0.20, 0.46, 66)


@lru_cache(maxsize=1)
def _par_table() -> NDArray[np.float64]:
    xx, yy = np.meshgrid(_PAR_X, _PAR_Y, indexing="ij")
    xy = np.stack([xx.ravel(), yy.ravel()], axis=1)
    r = illuminance_to_par_umol(np.ones(len(xy)), xy)
    return np.asarray(r, dtype=np.float64).reshape(len(_PAR_X), len(_PAR_Y))


def _xyz_to_par(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """PAR photon flux density [umol m^-2 s^-1] of daylight XYZ (..., 3) [lux]."""
    total = x.sum(axis=-1)
    lit = total > 0
    xy = np.empty((*x.shape[:-1], 2))
    xy[...] = (0.3127, 0.3290)  # D65 where there is no light (the PAR is 0 there)
    xy[lit] = x[lit][:, :2] / total[lit][:, None]
    return np.asarray(x[..., 1] * _par_per_lux(xy), dtype=np.float64)


def _par_per_lux(xy: NDArray[np.float64]) -> NDArray[np.float64]:
    """PAR per lux [umol m^-2 s^-1 lx^-1] of daylight of chromaticity ``xy`` (..., 2).

    The ratio depends on chromaticity alone, smoothly: bilinear interpolation
    in a table of :func:`illuminance_to_par_umol`: at most 0.010 % from the
    direct conversion, measured along the CIE daylight locus (4000 to 25 000 K)
    and on a lit tree's leaves; tests/test_illuminate.py asserts 0.1 %.
    Chromaticities outside the grid are clamped to it.
    """
    t = _par_table()
    gx, gy = _PAR_X, _PAR_Y
    u = np.clip((xy[..., 0] - gx[0]) / (gx[1] - gx[0]), 0, len(gx) - 1 - 1e-9)
    v = np.clip((xy[..., 1] - gy[0]) / (gy[1] - gy[0]), 0, len(gy) - 1 - 1e-9)
    i, j = u.astype(int), v.astype(int)
    fu, fv = u - i, v - j
    return (
        t[i, j] * (1 - fu) * (1 - fv)
        + t[i + 1, j] * fu * (1 - fv)
        + t[i, j + 1] * (1 - fu) * fv
        + t[i + 1, j + 1] * fu * fv
    )


@contextmanager
def _timed(seconds: dict[str, float], name: str) -> Iterator[None]:
    t0 = time.perf_counter()
    try:
        yield
    finally:
        seconds[name] = seconds.get(name, 0.0) + time.perf_counter() - t0


def _sky_plus_sun(
    scene: Scene, sky_xyz: NDArray[np.float64], sun_lux: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(R, H, 3) XYZ [lux]: ``sky_xyz`` (R, H, 3) plus the sun's ``sun_lux`` (R, H)
    in the colour of the hour's direct beam."""
    beam = scene.sun_normal_xyz
    per_lux = beam / np.maximum(beam[:, 1:2], 1e-300)
    return sky_xyz + sun_lux[:, :, None] * per_lux[None]


def _y(xyz: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.ascontiguousarray(xyz[..., 1])


def _sun_parts(
    scene: Scene,
    cos: NDArray[np.float64],
    lit_front: NDArray[np.float64],
    lit_back: NDArray[np.float64] | None,
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Front and back sun XYZ (L, H, 3) from the cosines ``n . s`` (L, H) and
    each face's sunlit fraction (L, H); no back (None) without ``lit_back``.
    Few temporaries: at 100k leaves each (L, H, 3) array is 34 MB, and fresh
    memory is slow to touch."""
    e = scene.sun_normal_xyz  # (H, 3)
    f = np.maximum(cos, 0.0)
    f *= lit_front
    front = f[:, :, None] * e[None]
    if lit_back is None:
        return front, None
    b = np.maximum(-cos, 0.0)
    b *= lit_back
    return front, b[:, :, None] * e[None]


def _sun_up(scene: Scene) -> NDArray[np.bool_]:
    """(H,) whether the hour has a direct sun: above the horizon and bright."""
    return (scene.sun_directions[:, 2] > 0.0) & (scene.sun_normal_xyz[:, 1] > 0.0)


def sun_disc_directions(
    suns: ArrayLike, samples: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Directions over the sun's disc and their weights, for shadow rays.

    ``suns`` (H, 3): directions towards the sun's centre. ``samples`` = K:
    1 gives the centres themselves (a point sun, weight 1); more give K
    directions of equal area on the disc of angular radius
    ``_core.SUN_ANGULAR_RADIUS`` (16', 4.654 mrad) round each centre, in a
    sunflower (Vogel) pattern: the k-th at ``r_k = R sqrt((k + 1/2) / K)``
    from the centre, turned by the golden angle, weighted by the limb-darkened
    radiance of that point of the disc, ``(2 + 3 mu) / 5`` with ``mu =
    sqrt(1 - (r / R)^2)`` (Eddington's approximation; the disc's edge is 40 %
    of its centre). Returns the directions (K, H, 3), unit, and the weights
    (K,), summing to 1.
    """
    s = np.asarray(suns, dtype=np.float64).reshape(-1, 3)
    k = whole("sun_disc", samples, 1, MAX_SUN_DISC)
    s = s / np.maximum(np.linalg.norm(s, axis=1, keepdims=True), 1e-300)
    if k == 1:
        return s[None].copy(), np.ones(1)
    t, b = _core.tangent_frames(np.ascontiguousarray(s))  # (H, 3) each, across s
    i = np.arange(k)
    rho = np.sqrt((i + 0.5) / k)  # [-] of the disc's radius
    phi = i * np.pi * (3.0 - np.sqrt(5.0))
    w = (2.0 + 3.0 * np.sqrt(1.0 - rho**2)) / 5.0
    off = np.tan(_core.SUN_ANGULAR_RADIUS * rho)
    d = (
        s[None]
        + (off * np.cos(phi))[:, None, None] * t[None]
        + (off * np.sin(phi))[:, None, None] * b[None]
    )
    return d / np.linalg.norm(d, axis=2, keepdims=True), w / w.sum()


def _over_disc(
    fraction: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    suns: NDArray[np.float64],
    disc: int,
) -> NDArray[np.float64]:
    """``fraction(suns')`` (a (R, H) visible share for the H directions
    ``suns'``) averaged over ``disc`` directions of the sun's disc with their
    limb-darkened weights (:func:`sun_disc_directions`)."""
    dirs, w = sun_disc_directions(suns, disc)
    out = np.asarray(fraction(np.ascontiguousarray(dirs[0]))) * w[0]
    for d, wk in zip(dirs[1:], w[1:], strict=True):
        out += np.asarray(fraction(np.ascontiguousarray(d))) * wk
    return out


def _sunlit(
    shadows: _core.SunShadows,
    plant: Plant,
    scene: Scene,
    sun_points: int,
    progress: Callable[[str], None],
    cos: NDArray[np.float64],
    back_faces: bool = True,
    sun_disc: int = 1,
) -> NDArray[np.float64]:
    """(L, H) sunlit fraction of each leaf from shadow rays (0 at night).

    Rays are cast only where the fraction is used: for faces the sun lights
    (the front when ``cos = n . s > 0``, the back when ``n . s < 0`` and
    ``back_faces``); elsewhere the fraction is left at 0. Quads cast
    ``sun_points**2`` rays from their :meth:`RayScene.leaf_sun_samples`, other
    polygons one from the centre, each towards ``sun_disc`` points of the
    sun's disc (:func:`sun_disc_directions`; 1: its centre); each direction's
    hours in one call of the parallel projection (docs/illumination.md), each
    ray exactly the ray caster's.
    """
    need = cos != 0.0 if back_faces else cos > 0.0
    cast = np.ascontiguousarray(need & _sun_up(scene)[None, :])
    suns = np.ascontiguousarray(scene.sun_directions, dtype=np.float64)
    progress("shadow rays")
    if plant.leaf_vertices.shape[1] == 4:
        pts, nrm, ids = RayScene.leaf_sun_samples(plant.leaf_vertices, sun_points)
        k = sun_points**2
    else:
        pts = np.ascontiguousarray(plant.leaf_centers, dtype=np.float64)
        nrm = np.ascontiguousarray(plant.leaf_normals, dtype=np.float64)
        ids, k = np.arange(len(pts), dtype=np.int64), 1
    return _over_disc(
        lambda d: shadows.sunlit_fraction(pts, d, cast, k, nrm, ids, 0), suns, sun_disc
    )


def _ground_sun(
    shadows: _core.SunShadows | None,
    scene: Scene,
    points: NDArray[np.float64],
    normals: NDArray[np.float64],
    sun_disc: int = 1,
) -> NDArray[np.float64]:
    """(G, H) direct sun on the ground vertices with the plant's shadow [lux]
    (no shadow without ``shadows``; a shadow ray towards each of ``sun_disc``
    points of the sun's disc)."""
    out = np.zeros((len(points), scene.hours))
    up = _sun_up(scene)
    if shadows is not None and up.any():
        cast = np.ascontiguousarray(np.broadcast_to(up[None, :], out.shape))
        suns = np.ascontiguousarray(scene.sun_directions, dtype=np.float64)
        vis = _over_disc(
            lambda d: shadows.sunlit_fraction(points, d, cast, 1, normals), suns, sun_disc
        )
    else:
        vis = np.ones(out.shape)
    for h in np.flatnonzero(up):
        cos = np.maximum(normals @ scene.sun_directions[h], 0.0)
        out[:, h] = scene.sun_normal_xyz[h, 1] * cos * vis[:, h]
    return out


def _check_method(method: str) -> str:
    if method not in METHODS:
        raise ParameterError(f"method: must be one of {', '.join(METHODS)}; got {method!r}")
    return method


def _params(method: str, given: Mapping[str, float] | None) -> dict[str, float]:
    if given is not None and not isinstance(given, Mapping):
        raise ParameterError(
            f"params: must be a mapping of parameter names to numbers (or None), "
            f"got {type(given).__name__}"
        )
    if method not in HEURISTIC_DEFAULTS:
        if given:
            raise ParameterError(f"params: method {method!r} takes none, got {sorted(given)}")
        return {}
    p = dict(HEURISTIC_DEFAULTS[method])
    for k, v in (given or {}).items():
        if k not in p:
            raise ParameterError(f"params: {method} takes {sorted(p)}, got {k!r}")
        # Finite here, but for the dispersion (inf: the Poisson limit), whose
        # non-finite values the core refuses or takes; it checks each range.
        odd = k == "dispersion" and isinstance(v, float | np.floating) and not np.isfinite(v)
        p[k] = float(v) if odd else number(f"params[{k!r}]", v)
    _check_ranges(method, p)
    return p


def _check_ranges(method: str, p: dict[str, float]) -> None:
    """The core's range checks of a heuristic's parameters, on one leaf, before
    any work; its errors named as the ``params`` entries they are about."""
    one, up, area = np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), np.ones(1)
    try:
        if method == "v1":
            crown = (np.zeros(1, dtype=np.int64), one, np.ones(1))
            _core.visibility_1(one, *crown, (0.0, 0.0, 1.0), p["floor"], p["extinction"])
        elif method == "v2":
            _core.visibility_2(one, up, area, p["edge_on"], p["parallel"], p["dispersion"])
        else:
            pair = (p["edge_on"], p["parallel"], p["dispersion"], p["sun_boost"])
            _core.visibility_3(one, up, area, up, *pair)
    except ParameterError as err:
        name, _, why = str(err).partition(":")
        if name in p:
            raise ParameterError(f"params[{name!r}]:{why}") from None
        raise


def illuminate(
    scene: Scene,
    method: str = "polar_plane",
    *,
    rings: int = DEFAULT_RINGS,
    sectors: int = DEFAULT_SECTORS,
    mask_samples: int = DEFAULT_MASK_SAMPLES,
    stacks: int = DEFAULT_STACKS,
    slices: int = DEFAULT_SLICES,
    dome_level: int = DEFAULT_DOME_LEVEL,
    occlusion: bool = True,
    branches: bool = True,
    own_plane: bool = True,
    sun_points: int = 2,
    sun_disc: int = 1,
    ground: bool = True,
    back_faces: bool = True,
    raycast_samples: tuple[int, int] = (128, 256),
    seed: int = 0,
    params: Mapping[str, float] | None = None,
    progress: Callable[[str], None] | None = None,
    reuse_masks: bool = True,
) -> Illumination:
    """Light every leaf (both faces) and ground vertex of ``scene`` for each hour.

    Parameters
    ----------
    scene : Scene
    method : "polar_plane", "raycast", "v1", "v2" or "v3"
        The visibility method (docs/visibility.md).
    rings, sectors : int
        The polar plane n x m of every receiver (also the table's); default
        64 x 128 (docs/accuracy.md: 0.95 % mean per-leaf error of the sky
        illuminance on the paper preset, against 2.0 % at the paper's 32 x 64).
        The table holds every sector of each of its (2 stacks + 1) x slices
        orientations, at most :data:`MAX_TABLE_SAMPLES` in all: rings x
        sectors up to 49056 at the default 9 x 36 table (ParameterError past it).
    mask_samples : int
        ``polar_plane``'s occlusion rays per sector along each axis, 1 to 4:
        the masks test the centres of the (k n) x (k m) sub-sectors (rings
        and sectors of equal form factor nest), and a sector's visible share
        is the fraction of its k² sub-sectors left open, at the luminance of
        its centre. 1 (default) is the paper's one ray per sector. At 32 x 64,
        k = 2 takes the error from 2.0 % to 1.4 % for about 1.8 times the
        mask cost; a 64 x 128 plane at k = 1 tests the same rays and, with
        each ray's own luminance, does better (0.95 %) for the same cost, so
        it is the default (docs/accuracy.md). The ground vertices' masks use
        it too.
    stacks, slices, dome_level : int
        The orientation table's grid and the sky dome's level.
    occlusion : bool
        False lights every leaf as if nothing hid its sky (open leaves).
    branches : bool
        Whether branches (truncated cones) occlude, as well as leaves (the paper
        ignored them). The heuristics' factor counts leaves only: for ``v1``,
        ``v2``, ``v3`` branches hide only the ground's sky and sun (and so the
        light the ground reflects onto the leaves).
    own_plane : bool
        True (default): each receiver's sector centres are located in the dome
        directly; False: the paper's bilinear blend of the four neighbouring
        table orientations' planes.
    sun_points : int
        ``sun_points**2`` shadow rays per leaf (quads), so partly lit leaves
        get fractions; 1 is the centre alone.
    sun_disc : int
        Shadow rays from each of those points towards this many points of the
        sun's disc (16' in radius, limb-darkened; :func:`sun_disc_directions`),
        so a leaf or ground vertex in a penumbra gets the share of the disc it
        sees: 1 (default) is the paper's point sun at the disc's centre. On the
        paper tree (14 hours) 16 change 5.1 % of the sunlit front faces'
        fractions by more than 0.1 (mean change 0.014) and the crown's direct
        sun by 0.03 % (docs/illumination.md); the shadow rays cost that many
        times more.
    ground : bool
        Also light the ground mesh's vertices (for the tree's shadow).
    back_faces : bool
        Also light the back faces (False: their arrays are zero; the paper
        computed the front faces only).
    raycast_samples : (int, int)
        Strata in ``sin^2 theta`` and ``phi`` per receiver for ``raycast``.
        The default 128 x 256 keeps the reference's own per-leaf noise at
        0.42 % mean (1.3 % p95) on the paper preset, where 64 x 128 gives
        1.0 % (docs/accuracy.md); it costs about 4x the rays of 64 x 128.
    seed : int
        Seed of the ray caster's stratified jitter.
    params : mapping, optional
        ``v1``, ``v2``, ``v3`` only: parameters by name overriding
        :data:`HEURISTIC_DEFAULTS` (those not given keep their defaults; all
        dimensionless): ``v1`` ``floor`` in [0, 1] and ``extinction`` >= 0;
        ``v2`` and ``v3`` ``edge_on`` >= 0, ``parallel`` with ``edge_on +
        parallel`` >= 0 and ``dispersion`` > 0 (``inf``: the Poisson limit);
        ``v3`` also ``sun_boost`` >= 0 (docs/visibility.md, "The heuristics").
    progress : callable, optional
        Called with a short message at each stage; if it has a parameter
        named ``done``, it is also called during the long stages with the
        stage's message and ``done``, the share of it done in [0, 1]: about
        ten times a second through the occlusion masks (the leaves' and the
        ground's), after every 256 receivers of the ray casting.
    reuse_masks : bool
        True (default): the occlusion masks (which depend on the plant, the
        plane, ``mask_samples``, ``branches`` and the ground mesh, not on the
        sky, the day or the hours) are kept on the plant and reused when the
        same plant is lit again with those settings: a season of days costs
        the masks once (up to :data:`MASK_CACHE_BYTES` per plant, never
        evicted: past it, new masks are not kept and ``info
        ["masks_not_kept"]`` says so; the ``masks`` stage is absent from
        ``seconds`` when the leaves' masks were reused, ``info
        ["masks_reused"]`` names the reused ones, and ``info["mask_work"]``
        counts only the masks computed by this call). With them their daylight
        coefficients are kept (up to :data:`LIGHT_CACHE_BYTES` per plant), so
        that another day of the same table geometry (plane, ``stacks``,
        ``slices``, ``dome_level``), ``own_plane`` and ground costs only their
        products with the day's sky (``info["light_reused"]`` names the faces;
        the light is that of a fresh call to the bit; a face so lit needs no
        masks, so they are not made again when they were not kept). Past
        that cap a face's coefficients are not kept (``info
        ["light_not_kept"]``), and a face that did not fit is lit from its
        masks on later days without being gathered into the room left again.
        False computes them afresh and keeps nothing (the benchmarks do, to
        time them). The masks stay alive with the plant: about 1 KiB per leaf
        and face at 64 x 128, and the coefficients up to about 16 KiB with
        the ground grid (fewer where more of the sky is hidden).

    Returns
    -------
    Illumination
        Per leaf face (and ground vertex) and hour: sky, sun and
        ground-reflected illuminance [lux], XYZ [lux], sky view factors and
        sunlit fractions [-], and the seconds [s] of each stage.

    Raises
    ------
    ParameterError
        ``scene`` not a :class:`Scene`, an unknown ``method``, or a setting
        of the wrong type or outside its range (the message names it), among
        them a plane too fine for the table (rings x sectors past
        :data:`MAX_TABLE_SAMPLES`) and ``params`` a method does not take.
        A table coarser than 3 x 12 and the heuristics on several trees warn
        (UserWarning) and go on; Ctrl-C stops the long stages with
        KeyboardInterrupt.
    """
    _check_method(method)
    if not isinstance(scene, Scene):
        raise ParameterError(f"scene: must be a polarplane.Scene, got {type(scene).__name__}")
    sun_points = whole("sun_points", sun_points, 1, MAX_SUN_POINTS)
    sun_disc = whole("sun_disc", sun_disc, 1, MAX_SUN_DISC)
    seed = whole("seed", seed, 0, 2**64 - 1)
    raycast_samples = _checked_strata(raycast_samples)
    PolarPlane(rings, sectors)  # checks rings and sectors before the skies are computed
    whole("dome_level", dome_level, 0, MAX_DOME_LEVEL)
    flags = {
        "occlusion": occlusion,
        "branches": branches,
        "own_plane": own_plane,
        "ground": ground,
        "back_faces": back_faces,
        "reuse_masks": reuse_masks,
    }
    for name, value in flags.items():
        flag(name, value)
    if progress is not None and not callable(progress):
        raise ParameterError(
            f"progress: must be a function taking a message (or None), got {progress!r}"
        )
    ks = _checked_mask_samples(method, rings, sectors, mask_samples)
    hp = _params(method, params)
    stacks, slices = whole("stacks", stacks, 1), whole("slices", slices, 1)
    if stacks < MIN_STACKS or slices < MIN_SLICES:
        warnings.warn(
            f"stacks, slices: a {stacks} x {slices} orientation table interpolates the open "
            "sky coarsely (the sky light's mean error on the paper tree: 0.2 % at 3 x 12, "
            f"2 % at 2 x 4, 28 % at 1 x 1; docs/accuracy.md); use at least {MIN_STACKS} x "
            f"{MIN_SLICES} (default {DEFAULT_STACKS} x {DEFAULT_SLICES})",
            stacklevel=2,
        )
    orientations = (2 * stacks + 1) * slices  # zenith to nadir rows, by slices
    if orientations * rings * sectors > MAX_TABLE_SAMPLES:
        raise ParameterError(
            f"rings: rings * sectors = {rings} * {sectors} at each of the orientation table's "
            f"{orientations} orientations ({stacks} stacks x {slices} slices) make "
            f"{orientations * rings * sectors} sector samples, more than {MAX_TABLE_SAMPLES}: "
            f"take at most {MAX_TABLE_SAMPLES // orientations} sectors in all (rings * "
            "sectors), or fewer stacks and slices"
        )
    if method in ("v1", "v2", "v3") and scene.plant.trees > 1:
        warnings.warn(
            f"{method}: the heuristics were fitted on one tree; this plant is "
            f"{scene.plant.trees} trees, each crown a ball on the sun's path (v1) or every "
            "leaf a lone occluder (v2, v3), and their errors are larger than on one tree "
            "(docs/visibility.md, 'Orchards'). polar_plane and raycast see each tree's "
            "neighbours exactly",
            stacklevel=2,
        )
    say, tick = progress_calls(progress)
    plant = scene.plant
    nl, nh = len(plant), scene.hours
    sec: dict[str, float] = {}
    info: dict[str, Any] = {
        "rings": rings,
        "sectors": sectors,
        "params": hp,
        "ground": bool(ground),
        "back_faces": bool(back_faces),
        "occlusion": bool(occlusion),
        "branches": bool(branches),
        "sun_points": sun_points,
        "stacks": int(stacks),
        "slices": int(slices),
        "dome_level": int(dome_level),
    }
    if method == "polar_plane":
        info["mask_samples"] = ks
        info["own_plane"] = bool(own_plane)
    if method == "raycast":
        info["raycast_samples"], info["seed"] = raycast_samples, seed
    if method in ("polar_plane", "raycast") or ground:
        info["sun_disc"] = sun_disc

    with _timed(sec, "table"):
        say("orientation table")
        table = scene.table(rings, sectors, stacks, slices, dome_level)
    leaves = _Leaves.of(plant, branches)
    # Anything to hide the sky: leaves, or a leafless plant's branches.
    solid = bool(nl or len(leaves.cones))
    # The BVH only for the ray-cast sky; shadows of the sun need none. Without
    # occlusion the rays see nothing (every leaf as if alone), as the masks do.
    rays: RayScene | None = None
    if solid and method == "raycast":
        with _timed(sec, "bvh"):
            if occlusion:
                rays = RayScene(polygons=leaves.polygons, cones=leaves.some_cones)
            else:
                rays = RayScene(polygons=np.zeros((0, 3, 3)))
    shadows: _core.SunShadows | None = None
    if solid and occlusion and (method in ("polar_plane", "raycast") or ground):
        with _timed(sec, "shadow_scene"):
            shadows = _core.SunShadows(polygons=leaves.polygons, cones=leaves.some_cones)

    # The ground's vertices: sky through the plant, and the sun with its shadow.
    g = scene.ground
    gp = np.ascontiguousarray(g.vertices + GROUND_OFFSET * g.normals)
    gn = np.ascontiguousarray(g.normals)

    # The masks this call needs: the ground's, and the leaves' for polar_plane.
    wanted = []
    if occlusion and solid:
        if ground:
            wanted.append("ground")
        if method == "polar_plane":
            wanted += ["front", "back"] if back_faces else ["front"]
    setting = (rings, sectors, ks, bool(branches))
    # The ground grid the leaves see (origin x, y, cell, cells), its
    # luminance aside: with the table and own_plane what the light stage's
    # daylight coefficients depend on besides the masks.
    half = 0.5 * g.extent
    grid = (-half, -half, g.extent / g.cells, int(g.cells)) if ground else None
    store = _MaskStore(
        plant, leaves, wanted, setting, (gp, gn), reuse_masks, sec, info, tick,
        (table, bool(own_plane), grid),
    )  # fmt: skip

    ground_grid = None
    if ground:
        with _timed(sec, "ground"):
            say("ground")
            skip = np.full(len(gp), np.iinfo(np.uint32).max, np.uint32)
            gm = store.masks("ground", gp, gn, skip, ("ground", 0, len(gp)))
            gs, _, gv, _ = store.light("ground", gm, gn)
            gsun = _ground_sun(shadows, scene, gp, gn, sun_disc)
        # What the ground reflects: its own luminance, shadow included, where a
        # leaf's below-horizon sector rays meet it (the open ground's beyond it).
        lum = scene.ground_albedo * _sky_plus_sun(scene, gs, gsun) / np.pi
        assert grid is not None
        ground_grid = (*grid, np.ascontiguousarray(lum))
    else:
        gs, gv, gsun = np.zeros((len(gp), nh, 3)), np.zeros(len(gp)), np.zeros((len(gp), nh))

    def light_of(kind: str, nrm: NDArray[np.float64], masks: Any) -> _Face:
        """Face ``kind``'s sky and ground-reflected light through its masks (None: open)."""
        sky, grd, view, _ = store.light(kind, masks, nrm, leaves.centers, ground_grid)
        return _Face(sky, grd, view)

    back: _Face | None = None  # lit only with back_faces
    # The receivers of a leaf stage, front and back faces as one.
    faces = nl * (2 if back_faces else 1)
    both = " (front and back)" if back_faces else ""
    factor = None  # the heuristics' visibility factor (L, H)
    if method == "polar_plane":
        computed = store.computes_leaves()
        # A stage only when the leaves' masks are computed here.
        with _timed(sec, "masks") if computed else nullcontext():
            stage = "occlusion masks" + both
            if computed:
                say(stage)
            c, n, ids = leaves.centers, leaves.normals, leaves.ids
            fm = store.masks("front", c, n, ids, (stage, 0, faces))
            bm = store.masks("back", c, -n, ids, (stage, nl, faces))
        with _timed(sec, "light"):
            front = light_of("front", leaves.normals, fm)
            back = light_of("back", -leaves.normals, bm) if back_faces else None
    elif method == "raycast":
        stage = "ray casting the sky" + both
        say(stage)

        def cast(sign: float, before: int) -> _Face:
            """A face's light from the sky model on rays; ``before``: the
            stage's receivers done before it, for the progress share."""
            if rays is None:  # no leaves and no branches
                return _Face.dark(nl, nh)
            done = None
            if tick is not None and faces:
                t = tick
                done = lambda k: t(stage, (before + k) / faces)  # noqa: E731
            return _Face(
                *_raycast_faces(
                    rays,
                    scene,
                    leaves.centers,
                    sign * leaves.normals,
                    raycast_samples,
                    seed,
                    ground_grid,
                    done,
                )
            )

        with _timed(sec, "rays"):
            front = cast(1.0, 0)
            back = cast(-1.0, nl) if back_faces else None
    else:
        say(f"heuristic {method}")
        with _timed(sec, "light"):
            front = light_of("front", leaves.normals, None)
            back = light_of("back", -leaves.normals, None) if back_faces else None
        with _timed(sec, method):
            factor = _heuristic(method, plant, scene, hp) if occlusion else np.ones((nl, nh))
        front = front.hidden_by(factor, scene)
        back = back.hidden_by(factor, scene) if back is not None else None

    cos = leaves.normals @ scene.sun_directions.T  # (L, H): n . s per leaf and hour
    if factor is not None:
        sunlit_front = factor  # the heuristics' factor stands in for shadow rays too
    else:
        with _timed(sec, "sun"):
            if shadows is not None:
                sunlit_front = _sunlit(
                    shadows, plant, scene, sun_points, say, cos, back_faces, sun_disc
                )
            else:
                sunlit_front = np.ones((nl, nh))
    return _assembled(
        scene,
        method,
        front,
        back,
        cos,
        sunlit_front,
        (gs, gsun, gv),
        sec,
        info,
    )


def _checked_strata(raycast_samples: Any) -> tuple[int, int]:
    """``raycast_samples`` as two whole numbers of strata, or a ParameterError."""
    try:
        n_theta, n_phi = raycast_samples
    except (TypeError, ValueError):
        raise ParameterError(
            f"raycast_samples: must be two whole numbers (strata in sin^2 theta and phi), "
            f"got {raycast_samples!r}"
        ) from None
    return (
        whole("raycast_samples[0]", n_theta, 1, MAX_RAYCAST_STRATA),
        whole("raycast_samples[1]", n_phi, 1, MAX_RAYCAST_STRATA),
    )


def _checked_mask_samples(method: str, rings: int, sectors: int, mask_samples: Any) -> int:
    """``mask_samples`` checked, and for ``polar_plane`` its sub-sectors' plane too."""
    ks = whole("mask_samples", mask_samples, 1, MAX_MASK_SAMPLES)
    if method == "polar_plane" and ks > 1:
        try:
            PolarPlane(ks * rings, ks * sectors)  # the sub-sectors' plane the masks use
        except ParameterError:
            raise ParameterError(
                f"mask_samples: {ks} x {ks} sub-sectors of the {rings} x {sectors} plane make a "
                f"{ks * rings} x {ks * sectors} plane, more than the masks take (rings and "
                f"sectors at most {MAX_RINGS}, {MAX_CELLS} cells): lower it or the plane"
            ) from None
    return ks


@dataclass(frozen=True)
class _Leaves:
    """The plant's leaves as the core takes them (contiguous float64; ids to
    skip a receiver's own leaf), and the branches' cones (none without
    ``branches``)."""

    normals: NDArray[np.float64]
    centers: NDArray[np.float64]
    polygons: NDArray[np.float64]
    ids: NDArray[np.uint32]
    cones: NDArray[np.float64]

    @classmethod
    def of(cls, plant: Plant, branches: bool) -> _Leaves:
        return cls(
            normals=np.ascontiguousarray(plant.leaf_normals, dtype=np.float64),
            centers=np.ascontiguousarray(plant.leaf_centers, dtype=np.float64),
            polygons=np.ascontiguousarray(plant.leaf_vertices, dtype=np.float64),
            ids=np.arange(len(plant), dtype=np.uint32),
            cones=branch_cones(plant) if branches else np.zeros((0, 9)),
        )

    @property
    def some_cones(self) -> NDArray[np.float64] | None:
        """The cones, or None when there are none (as the ray scenes take them)."""
        return self.cones if len(self.cones) else None


class _MaskStore:
    """The occlusion masks one call of :func:`illuminate` needs (``wanted``:
    any of "ground", "front", "back"), reused from the plant where an earlier
    call left them, else computed (and kept, with ``reuse``). They are keyed
    by all they depend on: the plane, ``mask_samples`` and ``branches``
    (``setting``), and the ground mesh for the ground's; never the sky, the
    day or the hours. ``info`` gets the work counters (``mask_work``) and
    what was reused or not kept; ``tick`` the stages' progress. With the
    masks it keeps their daylight coefficients on ``light``'s table geometry,
    own planes and ground grid; a face whose coefficients are kept needs no
    masks."""

    def __init__(
        self,
        plant: Plant,
        leaves: _Leaves,
        wanted: list[str],
        setting: tuple[int, int, int, bool],
        ground: tuple[NDArray[np.float64], NDArray[np.float64]],
        reuse: bool,
        seconds: dict[str, float],
        info: dict[str, Any],
        tick: Callable[[str, float], Any] | None,
        light: tuple[Any, bool, tuple[float, float, float, int] | None],
    ) -> None:
        rings, sectors, ks, _ = setting
        self.table, self.own_plane, grid = light
        self.ks = ks
        self.wanted, self.reuse, self.info, self.tick = wanted, reuse, info, tick
        self.plane = (ks * rings, ks * sectors)  # the (sub-)sectors the masks test
        self.keys: dict[str, tuple[Any, ...]] = {w: (w, *setting) for w in ("front", "back")}
        # The ground's receivers are its mesh's vertices: its masks and light
        # are keyed by the mesh (with or without masks).
        mesh = hashlib.sha1(ground[0].tobytes() + ground[1].tobytes()).hexdigest()
        self.keys["ground"] = ("ground", *setting, mesh)
        if reuse:
            self.cache: dict[Any, Any] = plant.__dict__.setdefault("_mask_cache", {})
            self.lock = plant.__dict__.setdefault("_mask_lock", threading.Lock())
            # Faces whose coefficients did not fit: the most room they were
            # tried in [bytes] (nothing is evicted, so the room only shrinks).
            self.unkept: dict[Any, int] = plant.__dict__.setdefault("_light_unkept", {})
        else:
            self.cache, self.lock, self.unkept = {}, threading.Lock(), {}
        # The daylight coefficients' keys: all they depend on (the ground's
        # receivers see no ground grid).
        shape = tuple((k, v) for k, v in self.table.key.items() if k not in ("hours", "sky_hash"))

        def light_key(w: str) -> tuple[Any, ...]:
            seen = None if w == "ground" else grid
            return ("coefficients", self.keys[w], w not in wanted, self.own_plane, ks, shape, seen)

        self.light_keys = {w: light_key(w) for w in ("ground", "front", "back")}
        with self.lock:
            self.reusable = {
                w: self.cache[self.keys[w]] for w in wanted if self.keys[w] in self.cache
            }
            # Faces lit from kept coefficients (never evicted): no masks.
            self.lit = {w for w in wanted if self.light_keys[w] in self.cache}
        self.occ = None
        if any(w not in self.reusable and w not in self.lit for w in wanted):
            with _timed(seconds, "occluders"):
                self.occ = _core.OcclusionScene(leaves.polygons, leaves.cones, len(leaves.ids))

    def light(
        self,
        kind: str,
        masks: Any,
        normals: NDArray[np.float64],
        points: NDArray[np.float64] | None = None,
        grid: tuple[float, float, float, int, NDArray[np.float64]] | None = None,
    ) -> Any:
        """``_core.face_light`` of ``kind``'s receivers through ``masks`` (None:
        open, or not made as the coefficients are kept) on the table's day,
        from their daylight coefficients: kept on the plant with the masks
        and reused on another day of the same table geometry, own planes and
        ground grid (``info["light_reused"]``), so that a day then costs the
        coefficients' products only."""
        table, own_plane, ks = self.table, self.own_plane, self.ks
        lum = None if grid is None else grid[4]
        if not self.reuse:
            return _core.face_light(
                table._core, normals, masks, own_plane, points, grid, mask_samples=ks
            )
        key = self.light_keys[kind]
        assert key[-1] == (None if grid is None else grid[:4]), (key, grid)
        with self.lock:
            kept = self.cache.get(key)
            room = max(LIGHT_CACHE_BYTES - self._held(coefficients=True), 0)
            # A face that did not fit in this much room before does not now:
            # it is lit without gathering up to the room again (and dropping it).
            if room <= self.unkept.get(key, -1):
                room = 0
        if kept is not None:
            self.info.setdefault("light_reused", []).append(kind)
            return kept.light(table._core, lum)
        assert masks is not None or kind not in self.wanted, kind  # skipped only if kept
        light, kept = _core.face_light_kept(
            table._core, normals, masks, own_plane, points, grid, mask_samples=ks, budget=room
        )
        with self.lock:
            if key in self.cache:  # kept by another thread meanwhile
                return light
            # Checked again: another thread may have kept others meanwhile.
            if kept is not None and (
                self._held(coefficients=True) + kept.nbytes <= LIGHT_CACHE_BYTES
            ):
                self.cache[key] = kept
            else:
                self.unkept[key] = max(room, self.unkept.get(key, 0))
                self.info.setdefault("light_not_kept", []).append(kind)
        return light

    def _held(self, coefficients: bool) -> int:
        """Bytes kept on the plant (under the lock) of daylight coefficients,
        or of masks: each has its own cap."""
        return sum(
            v.nbytes for k, v in self.cache.items() if (k[0] == "coefficients") == coefficients
        )

    def computes_leaves(self) -> bool:
        """Whether some of the leaves' masks are wanted, not reused and not
        needed by kept coefficients: computed here."""
        return any(
            w != "ground" and w not in self.reusable and w not in self.lit for w in self.wanted
        )

    def masks(
        self,
        kind: str,
        points: NDArray[np.float64],
        normals: NDArray[np.float64],
        skip: NDArray[np.uint32],
        share: tuple[str, int, int],
    ) -> Any:
        """``kind``'s masks, reused or computed (None if not wanted); ``share``
        = (the stage's message, receivers of the stage before these,
        receivers in it); None too, rather than computed, when the face is
        lit from kept coefficients, which need none."""
        if kind not in self.wanted:
            return None
        if kind in self.reusable:
            self.info.setdefault("masks_reused", []).append(kind)
            return self.reusable[kind]
        if kind in self.lit:
            return None
        occ = self.occ
        assert occ is not None
        m, stats = counted(
            lambda counter: occ.masks(points, normals, skip, *self.plane, counter),
            self.tick,
            *share,
        )
        self.info.setdefault("mask_work", []).append(stats)
        if self.reuse:
            with self.lock:
                if self._held(coefficients=False) + m.nbytes <= MASK_CACHE_BYTES:
                    m.flags.writeable = False
                    self.cache[self.keys[kind]] = m
                else:
                    self.info.setdefault("masks_not_kept", []).append(kind)
        return m


class _Face(NamedTuple):
    """One face's light from the sky and the ground, per receiver."""

    sky: NDArray[np.float64]  # (R, H, 3) XYZ [lux]
    ground: NDArray[np.float64]  # (R, H, 3) XYZ [lux], reflected by the ground
    view: NDArray[np.float64]  # (R,) sky view factor [-]

    @staticmethod
    def dark(receivers: int, hours: int) -> _Face:
        """No light (a face not lit)."""
        return _Face(
            np.zeros((receivers, hours, 3)), np.zeros((receivers, hours, 3)), np.zeros(receivers)
        )

    def hidden_by(self, factor: NDArray[np.float64], scene: Scene) -> _Face:
        """The heuristics' face: the open face's light times their factor V
        (R, H). A view factor cannot depend on the hours chosen: it is the
        open one times V averaged over the hours with the sun up (v1 and v3
        follow the sun), over all hours if none."""
        up = scene.sun_directions[:, 2] > 0.0
        day = factor[:, up].mean(axis=1) if up.any() else factor.mean(axis=1)
        per_hour = factor[:, :, None]
        return _Face(self.sky * per_hour, self.ground * per_hour, self.view * day)


def _assembled(
    scene: Scene,
    method: str,
    front: _Face,
    back: _Face | None,
    cos: NDArray[np.float64],
    sunlit_front: NDArray[np.float64],
    ground: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    seconds: dict[str, float],
    info: dict[str, Any],
) -> Illumination:
    """The result: each face's sky and ground light with the sun added where
    it reaches the face (``cos = n . s`` (L, H), the share sunlit), totals in
    XYZ; ``back`` None when the back faces were not lit; ``ground`` = the
    ground's sky XYZ, sun and view factor."""
    # Which face the sun reaches: the front where n . s > 0, the back where < 0.
    up_h = _sun_up(scene)[None, :]
    lit_front = np.where((cos > 0.0) & up_h, sunlit_front, 0.0)
    lit_back = np.where((cos < 0.0) & up_h & (back is not None), sunlit_front, 0.0)
    sun_f, sun_b = _sun_parts(scene, cos, lit_front, None if back is None else lit_back)
    nl, nh = cos.shape
    ys = [_y(front.sky), _y(sun_f), _y(front.ground)]
    # Totals in place (the components' Y are copies already).
    total_front = np.asarray(front.sky)
    total_front += front.ground
    total_front += sun_f
    if back is not None and sun_b is not None:
        ys += [_y(back.sky), _y(sun_b), _y(back.ground)]
        total_back = np.asarray(back.sky)
        total_back += back.ground
        total_back += sun_b
        back_view = back.view
    else:
        ys += [np.zeros((nl, nh)) for _ in range(3)]
        total_back = np.zeros((nl, nh, 3))
        back_view = np.zeros(nl)
    gs, gsun, gv = ground
    return Illumination(
        scene=scene,
        method=method,
        sky_illuminance=ys[0],
        sun_illuminance=ys[1],
        ground_illuminance=ys[2],
        back_sky_illuminance=ys[3],
        back_sun_illuminance=ys[4],
        back_ground_illuminance=ys[5],
        front_xyz=total_front,
        back_xyz=total_back,
        sky_view_factor=np.asarray(front.view),
        back_sky_view_factor=np.asarray(back_view),
        ground_sky_xyz=gs,
        ground_sun_illuminance=gsun,
        ground_sky_view_factor=np.asarray(gv),
        sunlit_fraction=lit_front,
        back_sunlit_fraction=lit_back,
        seconds=seconds,
        info=info,
    )


def _heuristic(method: str, plant: Plant, scene: Scene, p: dict[str, float]) -> NDArray[np.float64]:
    """(L, H) visibility factor of a heuristic."""
    c = np.ascontiguousarray(plant.leaf_centers, dtype=np.float64)
    n = np.ascontiguousarray(plant.leaf_normals, dtype=np.float64)
    a = np.ascontiguousarray(plant.leaf_areas, dtype=np.float64)
    nh = scene.hours
    if method == "v1":
        of, centres, radii = _crowns(plant)
        cols = [
            _core.visibility_1(c, of, centres, radii, tuple(s), p["floor"], p["extinction"])
            for s in scene.sun_directions
        ]
        return np.stack(cols, axis=1) if cols else np.ones((len(c), nh))
    if method == "v2":
        v = _core.visibility_2(c, n, a, p["edge_on"], p["parallel"], p["dispersion"])
        return np.repeat(np.asarray(v)[:, None], nh, axis=1)
    # A sun below the horizon lights no circumsolar sky: no boost (the core's zero vector).
    up = scene.sun_directions[:, 2:3] > 0.0
    suns = np.ascontiguousarray(np.where(up, scene.sun_directions, 0.0))
    return np.asarray(
        _core.visibility_3(
            c, n, a, suns, p["edge_on"], p["parallel"], p["dispersion"], p["sun_boost"]
        )
    )


def _crowns(plant: Plant) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """Visibility_1's crowns, one per tree (:attr:`Plant.leaf_tree`): each leaf's
    crown (L,), the crowns' centres (T, 3) [m] (the mean of their leaf centres)
    and radii (T,) [m] (the largest distance of a leaf centre from it; 0 for a
    tree of one leaf, or none)."""
    c = np.asarray(plant.leaf_centers, dtype=np.float64)
    of = np.ascontiguousarray(plant.leaf_tree, dtype=np.int64)
    trees = max(plant.trees, 1)  # a leafless tree: radius 0, no crown to cross
    count = np.bincount(of, minlength=trees).astype(np.float64)
    sums = [np.bincount(of, c[:, k], minlength=trees).astype(np.float64) for k in range(3)]
    centres = np.stack(sums, axis=1) / np.maximum(count, 1.0)[:, None]
    radii = np.zeros(trees)
    if len(of):
        np.maximum.at(radii, of, np.linalg.norm(c - centres[of], axis=1))
    return of, np.ascontiguousarray(centres), radii


def _ground_rays(
    points: NDArray[np.float64],
    dirs: NDArray[np.float32],
    down: NDArray[np.bool_],
    grid: tuple[float, float, float, int, NDArray[np.float64]],
    open_lum: NDArray[np.float64],
    samples: int,
) -> NDArray[np.float64]:
    """(R, H, 3) ground-reflected XYZ: pi / S times the sum over each receiver's
    visible downward rays of the ground luminance where the ray meets z = 0
    (bilinear in the grid's (G, H, 3) vertex luminance; ``open_lum`` (H, 3) off the grid)."""
    x0, y0, cell, cells, lum = grid
    rows, cols = np.nonzero(down)
    out = np.zeros((len(points), lum.shape[1], 3))
    if len(rows) == 0:
        return out
    p = points[rows]
    d = dirs[rows, cols].astype(np.float64)
    above = p[:, 2] > 0
    k = np.where(above, p[:, 2] / np.maximum(-d[:, 2], 1e-300), 0.0)
    u = (p[:, 0] + k * d[:, 0] - x0) / cell
    v = (p[:, 1] + k * d[:, 1] - y0) / cell
    inside = above & (u >= 0) & (v >= 0) & (u < cells) & (v < cells)
    flat = lum.reshape(lum.shape[0], -1)  # (G, H * 3)
    vals = np.broadcast_to(open_lum.reshape(1, -1), (len(rows), flat.shape[1])).copy()
    if inside.any():
        ui, vi = u[inside], v[inside]
        i, j = ui.astype(np.int64), vi.astype(np.int64)
        fu, fv = (ui - i)[:, None], (vi - j)[:, None]
        g = j * (cells + 1) + i
        vals[inside] = (
            flat[g] * (1 - fu) * (1 - fv)
            + flat[g + 1] * fu * (1 - fv)
            + flat[g + cells + 1] * (1 - fu) * fv
            + flat[g + cells + 2] * fu * fv
        )
    for c in range(flat.shape[1]):
        out.reshape(len(points), -1)[:, c] = np.bincount(rows, vals[:, c], minlength=len(points))
    return out * (np.pi / samples)


def _raycast_faces(
    rays: RayScene,
    scene: Scene,
    points: NDArray[np.float64],
    normals: NDArray[np.float64],
    samples: tuple[int, int],
    seed: int,
    ground_grid: tuple[float, float, float, int, NDArray[np.float64]] | None = None,
    done: Callable[[int], None] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The reference: sky XYZ (R, H, 3) from the sky model itself on visible
    stratified cosine-weighted rays; ground-reflected XYZ (R, H, 3) from
    visible rays below the horizon, each seeing the ground's luminance where
    it meets z = 0 (``ground_grid`` as for ``_core.face_light``; the open
    ground beyond it, or everywhere without a grid); sky view factor (R,).
    ``done`` is told the receivers finished after each chunk."""
    nr, nh = len(points), scene.hours
    sky = np.zeros((nr, nh, 3))
    grd = np.zeros((nr, nh, 3))
    view = np.zeros(nr)
    ground_lum = scene.ground_albedo * scene.open_ground_xyz / np.pi  # (H, 3)
    n_theta, n_phi = (int(x) for x in samples)
    s = n_theta * n_phi
    ids = np.arange(nr)
    for sl, dirs, vis in rays.iter_hemisphere_visibility(
        points, normals, n_theta, n_phi, seed, ids, "leaf", chunk=256
    ):
        if done is not None and sl.start:
            done(sl.start)
        up = vis & (dirs[..., 2] > 0)
        down = vis & (dirs[..., 2] <= 0)
        view[sl] = up.sum(axis=1) / s
        grd[sl] = (down.sum(axis=1) / s)[:, None, None] * np.pi * ground_lum[None]
        if ground_grid is not None:
            grd[sl] = _ground_rays(points[sl], dirs, down, ground_grid, ground_lum, s)
        rows = np.nonzero(up)[0]
        d = dirs[up].astype(np.float64)
        if len(d) == 0:
            continue
        for h, sk in enumerate(scene.skies):
            xyz = np.asarray(sk.xyz(d), dtype=np.float64)
            for k in range(3):
                sums = np.bincount(rows, xyz[:, k], minlength=sl.stop - sl.start)
                sky[sl, h, k] = np.pi / s * sums
    if done is not None:
        done(nr)
    return sky, grd, view
