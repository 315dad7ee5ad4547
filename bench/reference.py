"""The accuracy study's scene and its ray-cast reference, shared by bench/accuracy.py
and bench/fit_heuristics.py.

The reference is ``pp.illuminate(scene, method="raycast")``'s own integrator
(stratified cosine-weighted rays, the sky model itself evaluated on the
visible directions above the horizon), restricted to what the study compares:
the luminance Y of the front face's sky illuminance [lux]. It uses the same
ray scene, receivers, ignore ids and jitter keys as
``polarplane.illuminate._raycast_faces``, so for one seed it equals
``illuminate(..., method="raycast").sky_illuminance`` (checked by
:func:`check_against_illuminate`); evaluating Y alone and the front face alone
makes it about three times cheaper.

Results are cached per (preset, seed of the tree, samples, jitter seed) in
bench/results/reference_*.npz, so the noise study and the accuracy study share
the same casts and a rerun only computes what is missing.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

import polarplane as pp
from polarplane.illuminate import branch_cones
from polarplane.raycast import RayScene

RESULTS = Path(__file__).resolve().parent / "results"

#: Valencia (the paper's site), day 175, the three hours of the paper's Fig. 7.
SITE = dict(latitude=39.28583, longitude=-0.26917)
DAY = 175
HOURS = (7.0, 12.0, 18.0)


def scene(preset: str = "paper", seed: int = 1, hours: tuple[float, ...] = HOURS) -> pp.Scene:
    """The study's scene: ``pp.tree(preset, seed)`` at Valencia on day 175."""
    plant = pp.tree(preset, seed=seed)
    return pp.Scene(site=pp.Site(**SITE), plant=plant, day_of_year=DAY, solar_times=list(hours))


def ray_scene(sc: pp.Scene) -> RayScene:
    """Leaves and branches of the scene's plant, as ``illuminate`` builds them."""
    plant = sc.plant
    cones = branch_cones(plant)
    return RayScene(
        polygons=np.ascontiguousarray(plant.leaf_vertices, dtype=np.float64),
        cones=cones if len(cones) else None,
    )


def front_sky(
    sc: pp.Scene, samples: tuple[int, int], seed: int, rays: RayScene | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Ray-cast front-face sky illuminance Y (L, H) [lux] and sky view factor (L,) [-].

    ``samples`` = (n_theta, n_phi) strata per leaf; ``seed`` the jitter seed.
    """
    plant = sc.plant
    rays = rays or ray_scene(sc)
    points = np.ascontiguousarray(plant.leaf_centers, dtype=np.float64)
    normals = np.ascontiguousarray(plant.leaf_normals, dtype=np.float64)
    nl, nh = len(points), sc.hours
    n_theta, n_phi = (int(x) for x in samples)
    s = n_theta * n_phi
    sky = np.zeros((nl, nh))
    view = np.zeros(nl)
    ids = np.arange(nl)
    for sl, dirs, vis in rays.iter_hemisphere_visibility(
        points, normals, n_theta, n_phi, seed, ids, "leaf", chunk=256
    ):
        up = vis & (dirs[..., 2] > 0)
        view[sl] = up.sum(axis=1) / s
        rows = np.nonzero(up)[0]
        d = dirs[up].astype(np.float64)
        if len(d) == 0:
            continue
        for h, sk in enumerate(sc.skies):
            y = np.asarray(sk.luminance(d), dtype=np.float64)
            sky[sl, h] = np.pi / s * np.bincount(rows, y, minlength=sl.stop - sl.start)
    return sky, view


def cached_front_sky(
    preset: str,
    tree_seed: int,
    samples: tuple[int, int],
    seed: int,
    sc: pp.Scene | None = None,
    rays: RayScene | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """:func:`front_sky` through the cache; returns (sky, view, seconds it took)."""
    RESULTS.mkdir(exist_ok=True)
    path = RESULTS / f"reference_{preset}_{tree_seed}_{samples[0]}x{samples[1]}_s{seed}.npz"
    if path.exists():
        z = np.load(path)
        return z["sky"], z["view"], float(z["seconds"])
    sc = sc or scene(preset, tree_seed)
    t0 = time.perf_counter()
    sky, view = front_sky(sc, samples, seed, rays)
    dt = time.perf_counter() - t0
    np.savez(path, sky=sky, view=view, seconds=dt, hours=sc.solar_times)
    return sky, view, dt


def check_against_illuminate(sc: pp.Scene, samples: tuple[int, int] = (8, 16)) -> float:
    """Largest relative difference between :func:`front_sky` and
    ``illuminate(method="raycast").sky_illuminance`` at the same seed [-]."""
    mine, _ = front_sky(sc, samples, 3)
    theirs = pp.illuminate(sc, method="raycast", raycast_samples=samples, seed=3, ground=False)
    ref = theirs.sky_illuminance
    return float(np.max(np.abs(mine - ref) / np.maximum(np.abs(ref), 1e-9)))


#: ``illuminate``'s defaults for polar_plane (runs that only restate them share a cache entry).
PP_DEFAULTS: dict[str, object] = {
    "rings": 64,
    "sectors": 128,
    "mask_samples": 1,
    "stacks": pp.orientation.DEFAULT_STACKS,
    "slices": pp.orientation.DEFAULT_SLICES,
    "dome_level": pp.dome.DEFAULT_DOME_LEVEL,
    "own_plane": True,
    "branches": True,
}


def cached_polar_plane(
    preset: str, tree_seed: int = 1, **kwargs: object
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """``illuminate(scene, "polar_plane", ground=False, **kwargs)``'s front sky Y (L, H)
    [lux] and sky view factor (L,) through a cache; and the seconds the call took
    (on a fresh scene, so the orientation table's build is included)."""
    RESULTS.mkdir(exist_ok=True)
    kwargs = {k: v for k, v in kwargs.items() if PP_DEFAULTS.get(k, object()) != v}
    key = "_".join(f"{k}{v}" for k, v in sorted(kwargs.items())) or "defaults"
    path = RESULTS / f"polar_plane_{preset}_{tree_seed}_{key}.npz"
    if path.exists():
        z = np.load(path)
        return z["sky"], z["view"], float(z["seconds"])
    sc = scene(preset, tree_seed)
    _ = sc.skies  # the sky model is shared by every method: not part of one method's time
    t0 = time.perf_counter()
    light = pp.illuminate(sc, method="polar_plane", ground=False, **kwargs)  # type: ignore[arg-type]
    dt = time.perf_counter() - t0
    sky, view = light.sky_illuminance, light.sky_view_factor
    np.savez(path, sky=sky, view=view, seconds=dt)
    return sky, view, dt
