"""Property and invariant checks on random inputs (seeded numpy generators,
so every run draws the same cases).

The occlusion masks are checked against this file's own brute-force ray
casting through the same sector centres: its own sector directions (rings of
equal form factor, centres on the half-form-factor circles), its own tangent
frame (Duff et al. 2017), its own ray-polygon intersection (the ray's
crossing of the polygon's plane, then the crossing point against the edges)
and, for branches, the six-sided prism the masks stand for a truncated cone
by (docs/visibility.md), built here from the cone's numbers, and a ray-cone
test (the distance to the axis minus the radius along the ray, a convex
function minimised by golden sections).

Ties excepted: a sector centre's ray within 1e-9 rad of the plane through
the receiver and one of an occluder's edges (the ray grazes the edge's
projection, where rounding decides), and every ray of a receiver lying in an
occluder's plane (within 1e-12 of its size: a leaf touching the receiver's
leaf in its own plane), are not compared. Each test also checks that the
ties are few and the rays really hit, so that it can fail.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest

import polarplane as pp
from polarplane import _core
from polarplane.illuminate import branch_cones

NONE = np.iinfo(np.uint32).max
RINGS, SECTORS = 12, 80  # 80 sectors: two mask words per ring, the second partly used
TIE = 1e-9  # [rad]


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def frame(n):
    """The tangent frame (t, b) of unit normals n (R, 3) (Duff et al. 2017)."""
    sign = np.copysign(1.0, n[:, 2])
    a = -1.0 / (sign + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    t = np.stack([1 + sign * n[:, 0] ** 2 * a, sign * b, -sign * n[:, 0]], 1)
    return t, np.stack([b, sign + n[:, 1] ** 2 * a, -n[:, 1]], 1)


def local_directions(rings, sectors):
    """(n m, 3) sector centres, ring-major: ring k's at form factor (k + 1/2)/n
    of the disc (r^2/(1 + r^2)), sector j's at angle (j + 1/2) 2 pi / m."""
    f = (np.arange(rings) + 0.5) / rings
    r = np.sqrt(f / (1 - f))[:, None]
    a = 2 * np.pi * (np.arange(sectors) + 0.5) / sectors
    x, y = r * np.cos(a), r * np.sin(a)
    return unit(np.stack([x, y, np.ones_like(x)], -1)).reshape(-1, 3)


def world_directions(normals, rings=RINGS, sectors=SECTORS):
    t, b = frame(normals)
    d = local_directions(rings, sectors)
    return (
        d[None, :, :1] * t[:, None]
        + d[None, :, 1:2] * b[:, None]
        + d[None, :, 2:] * normals[:, None]
    )


def quad(rng, centre, size, normal=None):
    """A random convex quad: four points on an ellipse at spread angles."""
    n = unit(rng.normal(size=3) if normal is None else np.asarray(normal, float))
    u = unit(np.cross(n, rng.normal(size=3)))
    v = np.cross(n, u)
    ang = np.arange(4) * np.pi / 2 + rng.uniform(-0.6, 0.6, 4) + rng.uniform(0, 2 * np.pi)
    ax, ay = size * rng.uniform(0.3, 1, 2)
    return centre + ax * np.cos(ang)[:, None] * u + ay * np.sin(ang)[:, None] * v


def normal_of(q):
    return unit(np.cross(q[..., 2, :] - q[..., 0, :], q[..., 3, :] - q[..., 1, :]))


def prism_faces(cone, segments=6):
    """The convex prism of a branch cone (B, 9 as branch_cones gives them):
    ``segments`` lateral quads and the two caps (those of radius > 0)."""
    base, axis, length, r0, r1 = cone[:3], unit(cone[3:6]), cone[6], cone[7], cone[8]
    u, v = (w[0] for w in frame(axis[None]))
    a = 2 * np.pi * np.arange(segments) / segments
    spokes = np.cos(a)[:, None] * u + np.sin(a)[:, None] * v
    lo, up = base + spokes * r0, base + axis * length + spokes * r1
    k = (np.arange(segments) + 1) % segments
    faces = [np.array([lo[s], lo[k[s]], up[k[s]], up[s]]) for s in range(segments)]
    faces = [f for f in faces if np.linalg.norm(np.cross(f[2] - f[0], f[3] - f[1])) > 0]
    return faces + ([lo[::-1]] if r0 > 0 else []) + ([up] if r1 > 0 else [])


def inside_prism(p, cone):
    """Whether p lies inside the cone's prism, deeper than 1e-9 of its size."""
    mid = cone[:3] + unit(cone[3:6]) * cone[6] / 2
    for f in prism_faces(cone):
        n = unit(
            np.cross(f[2] - f[0], f[3] - f[1])
            if len(f) == 4
            else np.cross(f[1] - f[0], f[2] - f[0])
        )
        n = n if n @ (f.mean(0) - mid) > 0 else -n
        if n @ (p - f[0]) > -1e-9 * max(cone[6:9]):
            return False
    return True


def rays_vs_polygons(points, dirs, polys, owner, skip):
    """hit, tie (R, S): whether each receiver's rays meet a convex polygon of
    ``polys`` (list of (K, 3)) not owned by the receiver's ``skip``."""
    hit = np.zeros(dirs.shape[:2], bool)
    tie = np.zeros(dirs.shape[:2], bool)
    for i, v in enumerate(polys):
        n = np.zeros(3)
        for k in range(len(v)):
            n += np.cross(v[k], v[(k + 1) % len(v)])
        n = unit(n)
        size = np.linalg.norm(v - v.mean(0), axis=1).max()
        for r in np.flatnonzero(owner[i] != skip):
            p, d = points[r], dirs[r]
            h = (v[0] - p) @ n
            with np.errstate(divide="ignore", invalid="ignore"):
                t = h / (d @ n)
            x = p + t[:, None] * d
            inside = (t > 0) & np.isfinite(t)
            for k in range(len(v)):
                a, b = v[k], v[(k + 1) % len(v)]
                inside &= np.cross(b - a, x - a) @ n >= 0
                c = np.cross(a - p, b - p)
                if np.linalg.norm(c) > 0:
                    tie[r] |= np.abs(d @ unit(c)) < TIE
            hit[r] |= inside
            if abs(h) <= 1e-12 * size:
                tie[r] = True
    return hit, tie


def reference(points, normals, skip, polys, cones):
    """Brute-force masks (R, n m) and ties of leaves ``polys`` and branch ``cones``."""
    dirs = world_directions(normals)
    faces, owner = list(polys), list(range(len(polys)))
    for j, c in enumerate(cones):
        f = prism_faces(c)
        faces += f
        owner += [len(polys) + j] * len(f)
    hit, tie = rays_vs_polygons(points, dirs, faces, np.array(owner), skip.astype(np.int64))
    for r, p in enumerate(points):
        if any(inside_prism(p, c) for c in cones):
            hit[r], tie[r] = True, False
    return hit, tie


def core_masks(points, normals, skip, polys, cones, rings=RINGS, sectors=SECTORS):
    """The core's masks as booleans (R, n m)."""
    polys = np.ascontiguousarray(np.asarray(polys, float).reshape(-1, 4, 3))
    cones = np.ascontiguousarray(np.asarray(cones, float).reshape(-1, 9))
    occ = _core.OcclusionScene(polys, cones, len(polys))
    m, _ = occ.masks(
        np.ascontiguousarray(points, dtype=float),
        np.ascontiguousarray(normals, dtype=float),
        np.asarray(skip, np.uint32),
        rings,
        sectors,
    )
    words = -(-sectors // 64)
    bits = np.unpackbits(m.view(np.uint8), bitorder="little").reshape(len(m), rings, 64 * words)
    return bits[:, :, :sectors].reshape(len(m), -1).astype(bool)


# --- random scenes: each gives leaf quads (L, 4, 3) and branch cones (B, 9)


def scene_random(rng, s):
    n = rng.integers(3, 12)
    polys = [quad(rng, rng.uniform(-3, 3, 3) * s, s * rng.uniform(0.2, 1.5)) for _ in range(n)]
    return np.array(polys), np.zeros((0, 9))


def scene_touching(rng, s):
    """Pairs sharing an edge, folded about it (coplanar, nearly, square, any),
    and quads sharing only a vertex."""
    out = []
    for _ in range(rng.integers(2, 5)):
        a = quad(rng, rng.uniform(-2, 2, 3) * s, s)
        e0, ax = a[1], unit(a[2] - a[1])
        fold = rng.choice([np.pi, np.pi - 1e-7, np.pi / 2, rng.uniform(0.2, 2 * np.pi - 0.2)])

        def turned(x, e0=e0, ax=ax, fold=fold):
            x = x - e0
            c, s_ = np.cos(fold), np.sin(fold)
            return e0 + x * c + np.cross(ax, x) * s_ + ax * (ax @ x) * (1 - c)

        out += [a, np.array([a[2], a[1], turned(a[0]), turned(a[3])])]
        if rng.random() < 0.5:
            c = quad(rng, a[0], 0.5 * s)
            out.append(c - c[0] + a[0])
    return np.array(out), np.zeros((0, 9))


def scene_coincident(rng, s):
    """Copies of a leaf moved 0 to 1e-3 of its size off its plane, or jittered."""
    out = []
    for _ in range(rng.integers(1, 4)):
        a = quad(rng, rng.uniform(-2, 2, 3) * s, s)
        out.append(a)
        for d in rng.choice([0.0, 1e-12, 1e-9, 1e-6, 1e-3, -1e-9], 2, replace=False):
            jitter = rng.normal(size=3) * rng.choice([0, 1e-9, 1e-4])
            out.append(a + (d * normal_of(a) + jitter) * s)
    return np.array(out), np.zeros((0, 9))


def scene_tangent(rng, s):
    """A small leaf at the origin; the others cut its tangent plane."""
    r = quad(rng, np.zeros(3), 0.1 * s)
    n = normal_of(r)
    out = [r]
    for _ in range(rng.integers(2, 8)):
        c = unit(rng.normal(size=3)) * rng.uniform(0.2, 2) * s
        c += n * (rng.uniform(-0.3, 0.3) * s - c @ n)
        out.append(quad(rng, c, rng.uniform(0.2, 1.0) * s))
    return np.array(out), np.zeros((0, 9))


def scene_near_far(rng, s):
    """A leaf at the origin and occluders 1e-6 to 1e4 of the scale from it,
    of about their distance in size (so they hide sky at every distance)."""
    out = [quad(rng, np.zeros(3), 0.01 * s)]
    n = normal_of(out[0])
    for d in (1e-6, 1e-4, 1e-2, 1e2, 1e4):
        c = (n + unit(rng.normal(size=3)) * rng.uniform(0, 2)) * d * s
        out.append(quad(rng, c, d * s * rng.uniform(0.3, 3)))
    return np.array(out), np.zeros((0, 9))


def scene_branches(rng, s):
    polys, _ = scene_random(rng, s)
    cones = [
        np.r_[
            rng.uniform(-3, 3, 3) * s,
            unit(rng.normal(size=3)),
            s * rng.uniform(0.5, 3),
            s * rng.uniform(0, 0.4, 2),
        ]
        for _ in range(rng.integers(1, 5))
    ]
    return polys, np.array(cones)


SCENES = {
    "random": scene_random,
    "touching": scene_touching,
    "coincident": scene_coincident,
    "tangent": scene_tangent,
    "near_far": scene_near_far,
    "branches": scene_branches,
}


def receivers(rng, polys, s, extra=4):
    """Both faces of every leaf (skipping the leaf) and ``extra`` random points
    with random normals (skipping nothing)."""
    c, n, ids = polys.mean(1), normal_of(polys), np.arange(len(polys))
    points = np.r_[c, c, rng.uniform(-3, 3, (extra, 3)) * s]
    normals = np.r_[n, -n, unit(rng.normal(size=(extra, 3)))]
    return points, normals, np.r_[ids, ids, np.full(extra, NONE)].astype(np.uint32)


@pytest.mark.parametrize(
    ("kind", "scale"),
    [(k, s) for k in sorted(SCENES) for s in (1e-6, 1e-3, 1.0, 1e3, 1e6)],
)
def test_masks_equal_brute_force_rays_on_random_scenes(kind, scale):
    compared = hits = seen = 0
    for seed in range(5):
        rng = np.random.default_rng([seed, sorted(SCENES).index(kind), round(np.log10(scale)) + 6])
        polys, cones = SCENES[kind](rng, scale)
        points, normals, skip = receivers(rng, polys, scale)
        got = core_masks(points, normals, skip, polys, cones)
        want, tie = reference(points, normals, skip, polys, cones)
        bad = (got != want) & ~tie
        assert not bad.any(), (
            f"seed {seed}: {bad.sum()} sectors differ, receivers {np.flatnonzero(bad.any(1))}"
        )
        seen += tie.size
        compared += (~tie).sum()
        hits += (want & ~tie).sum()
    # Ties are rare except where leaves lie in a receiver's plane.
    assert compared > (0.6 if kind in ("touching", "coincident") else 0.99) * seen
    assert hits > 0.01 * compared, "the scenes hide too little to test anything"


def test_sector_directions_and_frame_are_this_files():
    # The reference's own sector centres and frame are the core's.
    np.testing.assert_allclose(
        local_directions(RINGS, SECTORS),
        pp.PolarPlane(RINGS, SECTORS).sector_directions,
        atol=1e-14,
    )
    n = unit(np.random.default_rng(0).normal(size=(50, 3)))
    n[0], n[1] = (0, 0, 1), (0, 0, -1)
    for got, want in zip(_core.tangent_frames(n), frame(n), strict=True):
        np.testing.assert_allclose(got, want, atol=1e-15)


@pytest.mark.parametrize("kind", sorted(SCENES))
def test_masks_do_not_change_when_the_scene_is_scaled(kind):
    # Scaling a scene by a power of two scales every coordinate exactly, so
    # the rays through the sector centres meet the same occluders: the masks
    # must be the same bit for bit from 1e-9 to 1e9 times the size. A clip
    # height of 1e-9 m in the core broke this (near_far's leaves a few nm
    # from a receiver lost what they hid at small scales, and its occluders
    # 1e4 m wide across the tangent plane hid sectors no ray meets at large
    # ones); the clip is now a pyramid through the receiver, with no length.
    for seed in range(4):
        rng = np.random.default_rng([seed, sorted(SCENES).index(kind), 7])
        polys, cones = SCENES[kind](rng, 1.0)
        points, normals, skip = receivers(rng, polys, 1.0)
        want = core_masks(points, normals, skip, polys, cones)
        for k in (-30, -10, -5, 5, 10, 30):
            f = 2.0**k
            scaled = cones.copy()
            scaled[:, [0, 1, 2, 6, 7, 8]] *= f
            got = core_masks(points * f, normals, skip, polys * f, scaled)
            differ = np.flatnonzero((got != want).any(1))
            assert not differ.size, f"seed {seed}, scale 2^{k}: receivers {differ} differ"


def test_a_lone_cones_mask_stays_inside_the_cone_and_covers_its_prism():
    # The masks stand for a branch by its inscribed prism: every sector a
    # lone branch hides is one whose ray meets the true truncated cone, and
    # every ray meeting the prism is hidden (ties and grazing rays aside).
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(6):
        s = 10.0 ** rng.uniform(-3, 3)
        cone = np.r_[
            rng.uniform(-1, 1, 3) * s,
            unit(rng.normal(size=3)),
            s * rng.uniform(0.5, 3),
            s * rng.uniform(0.02, 0.4, 2),
        ]
        points = rng.uniform(-2, 2, (6, 3)) * s
        normals = unit(rng.normal(size=(6, 3)))
        skip = np.full(6, NONE, np.uint32)
        got = core_masks(points, normals, skip, np.zeros((0, 4, 3)), cone[None])
        prism, tie = reference(points, normals, skip, np.zeros((0, 4, 3)), cone[None])
        assert not (got != prism)[~tie].any()
        gap = cone_gap(points, world_directions(normals), cone)
        firm = gap > 1e-7 * cone[7:9].max()  # the ray misses the cone by more than rounding
        assert not (got & firm).any()
        checked += got.sum()
        # The prism is the cone's up to 1 - cos 30 deg of its width.
        assert (prism & (gap > 0)).sum() <= 0.2 * max(prism.sum(), 1) or not prism.any()
    assert checked > 100


def cone_gap(points, dirs, cone, iters=80):
    """(R, S): the least, over each ray's points between the cone's end planes,
    of the distance to its axis minus its radius there [m] (< 0: the ray
    passes through the cone). Convex along the ray, so golden sections find it."""
    base, w, length, r0, r1 = cone[:3], unit(cone[3:6]), cone[6], cone[7], cone[8]
    q0 = points - base  # (R, 3)
    h0, dw = q0 @ w, dirs @ w  # (R,), (R, S)
    with np.errstate(divide="ignore", invalid="ignore"):
        ta, tb = -h0[:, None] / dw, (length - h0[:, None]) / dw
    inside0 = ((h0 >= 0) & (h0 <= length))[:, None]
    far = 1e3 * (np.linalg.norm(q0, axis=1)[:, None] + length)
    lo = np.where(dw != 0, np.minimum(ta, tb), np.where(inside0, 0.0, np.inf))
    hi = np.where(dw != 0, np.maximum(ta, tb), np.where(inside0, far, -np.inf))
    lo, hi = np.maximum(lo, 0.0), np.minimum(hi, far)
    ok = hi > lo
    a, b = np.where(ok, lo, 0.0), np.where(ok, hi, 0.0)

    def f(t):
        q = q0[:, None] + t[..., None] * dirs
        h = q @ w
        return np.linalg.norm(q - h[..., None] * w, axis=-1) - (r0 + (r1 - r0) * h / length)

    g = (np.sqrt(5) - 1) / 2
    lo_, hi_ = a.copy(), b.copy()
    for _ in range(iters):
        c1, c2 = b - g * (b - a), a + g * (b - a)
        left = f(c1) < f(c2)
        a, b = np.where(left, a, c1), np.where(left, c2, b)
    best = np.minimum(f(0.5 * (a + b)), np.minimum(f(lo_), f(hi_)))
    return np.where(ok, best, np.inf)


def test_branches_false_ignores_the_branches_masks_of_a_preset_twig():
    # branches=False: the leaves alone hide sky, as the paper had it; with
    # branches the masks hide at least as much (never less), and both equal
    # the brute-force rays on a part of the shrub.
    plant = pp.tree("shrub", seed=2)
    rng = np.random.default_rng(3)
    sel = rng.choice(len(plant), 20, replace=False)
    polys = plant.leaf_vertices[sel]
    cones = branch_cones(plant)
    near = np.linalg.norm(cones[:, :3] - polys.mean(axis=(0, 1)), axis=1).argsort()[:12]
    cones = cones[near]
    points, normals, skip = (
        plant.leaf_centers[sel],
        plant.leaf_normals[sel],
        np.arange(20, dtype=np.uint32),
    )
    bare = core_masks(points, normals, skip, polys, np.zeros((0, 9)))
    wood = core_masks(points, normals, skip, polys, cones)
    assert not (bare & ~wood).any()
    for c, got in ((np.zeros((0, 9)), bare), (cones, wood)):
        want, tie = reference(points, normals, skip, polys, c)
        assert not ((got != want) & ~tie).any()
    assert (wood & ~bare).sum() > 0  # the branches really hide something


# --- the light: ranges, monotonicity, order and position


SITE = pp.Site(39.3, -0.27)
FAST = {"rings": 16, "sectors": 32, "stacks": 3, "slices": 12, "dome_level": 2, "ground": False}


def assert_finite_non_negative(light):
    for name in ("sky_illuminance", "sun_illuminance", "ground_illuminance"):
        for face in ("", "back_"):
            a = np.asarray(getattr(light, face + name))
            assert np.all(np.isfinite(a) & (a >= 0)), face + name


def lit(polys, **kw):
    scene = pp.Scene(
        SITE, pp.Plant.from_leaves(polys), day_of_year=175, solar_times=[7.0, 12.0, 17.5]
    )
    return pp.illuminate(scene, "polar_plane", **{**FAST, **kw})


@pytest.mark.parametrize("seed", range(3))
def test_light_ranges_order_monotonicity_and_translation(seed):
    rng = np.random.default_rng([seed, 99])
    s = 10.0 ** rng.uniform(-2, 1)
    n = int(rng.integers(4, 9))
    polys = np.array(
        [
            quad(rng, (0, 0, 2 * s) + rng.uniform(-1, 1, 3) * s, s * rng.uniform(0.3, 0.9))
            for _ in range(n)
        ]
    )
    light = lit(polys)
    assert_finite_non_negative(light)
    svf = light.sky_view_factor
    assert np.all((svf >= 0) & (svf <= 1))
    # Never above the same leaf with nothing around it (occlusion=False: as
    # the lone leaf, checked for one).
    open_ = lit(polys, occlusion=False)
    np.testing.assert_allclose(
        lit(polys[:1]).sky_illuminance[0], open_.sky_illuminance[0], rtol=1e-12
    )
    assert np.all(light.sky_illuminance <= open_.sky_illuminance * (1 + 1e-12))
    assert np.all(svf <= open_.sky_view_factor + 1e-15)
    # Another leaf never brightens the others' sky.
    more = lit(np.r_[polys, quad(rng, (0, 0, 2 * s), 0.7 * s, (0, 0, 1))[None]])
    assert np.all(more.sky_illuminance[:n] <= light.sky_illuminance * (1 + 1e-12))
    assert np.all(more.sky_view_factor[:n] <= svf + 1e-15)
    assert np.all(more.sun_illuminance[:n] <= light.sun_illuminance * (1 + 1e-12) + 1e-9)
    # The leaves' order does not matter.
    perm = rng.permutation(n)
    again = lit(polys[perm])
    for name in ("sky_illuminance", "sun_illuminance", "sky_view_factor", "back_sky_illuminance"):
        np.testing.assert_allclose(
            getattr(again, name), getattr(light, name)[perm], rtol=1e-12, atol=1e-9
        )
    # Moving the plant (no ground mesh) changes only rounding.
    moved = lit(polys + np.array([rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(0, 5)]))
    for name in ("sky_illuminance", "sun_illuminance", "sky_view_factor"):
        np.testing.assert_allclose(getattr(moved, name), getattr(light, name), rtol=1e-9, atol=1e-6)


# --- the sun and the sky at the ends of their ranges


def test_sun_positions_at_the_ends_of_the_ranges():
    # Latitudes +-90, the polar circles, the date line; days 1, 365 and 366
    # of a leap year; hours 0 and 24: finite positions in range, the sun on
    # the meridian at 0, 12 and 24 h of apparent solar time, and at noon
    # (away from the horizon's refraction) the zenith |latitude -
    # declination| of the Astronomical Almanac's low-precision formula for
    # the sun, independent of pvlib's SPA.
    rng = np.random.default_rng(4)
    lats = np.r_[-90, -66.56, 0, 66.56, 90, rng.uniform(-90, 90, 5)]
    lons = np.r_[-180, 180, rng.uniform(-180, 180, 3)]
    hours = [0.0, 6.0, 12.0, 18.0, 24.0]
    for k, lat in enumerate(lats):
        lon = lons[k % len(lons)]
        for day, year in ((1, 2025), (365, 2025), (366, 2024), (int(rng.integers(2, 365)), 2025)):
            sun = pp.sun_position(pp.Site(lat, lon), day, hours, year=year)
            z, az = np.asarray(sun.zenith_deg), np.asarray(sun.azimuth_deg)
            assert np.all(np.isfinite(z) & (z >= 0) & (z <= 180))
            assert np.all(np.isfinite(az) & (az >= 0) & (az <= 360))
            np.testing.assert_allclose(np.linalg.norm(sun.direction, axis=1), 1.0, rtol=1e-12)
            if abs(lat) < 89.9:  # on the meridian: no east-west component (rad)
                assert np.abs(sun.direction[[0, 2, 4], 0]).max() < 1e-4
            # The Astronomical Almanac's low-precision sun (0.01 deg, 1950-2050).
            n = (sun.times_utc[2] - pd.Timestamp("2000-01-01 12:00", tz="UTC")) / pd.Timedelta(
                days=1
            )
            g = np.radians(357.528 + 0.9856003 * n)
            ecl = np.radians(280.460 + 0.9856474 * n + 1.915 * np.sin(g) + 0.020 * np.sin(2 * g))
            decl = np.degrees(np.arcsin(np.sin(np.radians(23.439 - 4e-7 * n)) * np.sin(ecl)))
            if abs(lat - decl) < 70:  # refraction lifts it by at most 0.05 deg there
                assert z[2] == pytest.approx(abs(lat - decl) - 0.025, abs=0.04), (lat, day)


@pytest.mark.parametrize("turbidity", [1.7, 3.0, 10.0])
def test_sky_is_finite_and_dark_below_the_horizon_at_every_sun(turbidity):
    rng = np.random.default_rng(5)
    d = unit(rng.normal(size=(400, 3)))
    d = np.r_[d, [[0, 0, 1.0], [1, 0, 0], [0, -1, 0], [0, 0, -1]]]
    for zen in (0.0, 1e-9, 45.0, 89.999, 90.0, 90.001, 120.0, 180.0):
        sky = pp.PreethamSky(pp.Sun(zen, float(rng.uniform(0, 360))), turbidity=turbidity)
        lum, e = sky.luminance(d), sky.sun_normal_illuminance
        assert np.all(np.isfinite(lum) & (lum >= 0)) and np.isfinite(e) and e >= 0
        assert np.all(lum[d[:, 2] < 0] == 0)
        if zen >= 90:  # night: no sky, no sun (not NaN)
            assert not lum.any() and e == 0
        else:
            xy = sky.chromaticity(d[d[:, 2] > 0])
            assert np.all(np.isfinite(xy) & (xy > 0) & (xy < 1))


@pytest.mark.parametrize(
    ("lat", "day", "year"),
    [(90.0, 80, 2025), (-90.0, 172, 2025), (66.56, 172, 2025), (0.0, 366, 2024)],
)
def test_scenes_at_polar_days_nights_and_the_horizon_light_finitely(lat, day, year):
    # The polar equinox (the sun along the horizon all day), the polar night,
    # midnight sun, a leap day: with the clear-sky calibration, finite and
    # non-negative light, zero where the sun is down.
    q = np.array([[[0, 0, 1.0], [0.1, 0, 1], [0.1, 0.1, 1], [0, 0.1, 1]]])
    plant = pp.Plant.from_leaves(np.r_[q, q[:, ::-1] + (0.02, 0.03, 0.1)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the polar night's "sun below the horizon" warning
        scene = pp.Scene(pp.Site(lat, 10.0), plant, day, [0.0, 6.0, 12.0, 24.0], year=year)
        light = pp.illuminate(scene, "polar_plane", **{**FAST, "ground": True})
    assert_finite_non_negative(light)
    down = scene.sun_directions[:, 2] <= 0
    assert not light.sun_illuminance[:, down].any()
    np.testing.assert_array_equal(
        light.sky_illuminance[:, down & (scene.sun_directions[:, 2] < -0.2)], 0
    )


# --- plants from random grammars


GRAMMAR = (
    "depth: {depth}\nangle: {angle}\nleaf: {length}, {width}\naxiom: A({l})\n"
    "A(l) -> F(l) [&(rand({a0}, {a1})) L A(l*{r})] /({div}) [^(rand(0, {a1})) L A(l*{r})] "
    "!({w}) A(l*{r2})\n"
)


def test_random_grammars_and_seeds_make_valid_deterministic_plants():
    rng = np.random.default_rng(6)
    texts = [pp.plant.preset_text(n) for n in ("paper", "shrub")]
    texts += [
        GRAMMAR.format(
            depth=int(rng.integers(1, 6)),
            angle=rng.uniform(0, 180),
            length=rng.uniform(1e-4, 1),
            width=rng.uniform(1e-4, 1),
            l=10.0 ** rng.uniform(-3, 1),
            a0=rng.uniform(-90, 0),
            a1=rng.uniform(0, 180),
            r=rng.uniform(0.1, 0.99),
            r2=rng.uniform(0.1, 0.99),
            div=rng.uniform(0, 360),
            w=rng.uniform(0, 0.1),
        )
        for _ in range(12)
    ]
    for text in texts:
        for seed in (0, 2**64 - 1, int(rng.integers(0, 2**63))):
            a = pp.Plant.from_lsystem(text, seed=seed)
            b = pp.Plant.from_lsystem(text, seed=seed)
            np.testing.assert_array_equal(a.leaf_vertices, b.leaf_vertices)
            np.testing.assert_array_equal(a.branch_transforms, b.branch_transforms)
            v, n = a.leaf_vertices, a.leaf_normals
            assert (
                len(a) > 0 and np.all(np.isfinite(v)) and np.all(np.isfinite(a.branch_transforms))
            )
            np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, rtol=1e-9)
            twice = np.linalg.norm(np.cross(v[:, 2] - v[:, 0], v[:, 3] - v[:, 1]), axis=1)
            assert twice.min() > 0  # no degenerate leaf
            np.testing.assert_allclose(
                unit(np.cross(v[:, 2] - v[:, 0], v[:, 3] - v[:, 1])), n, atol=1e-9
            )
            flat = np.abs(np.einsum("lk,lvk->lv", n, v - v[:, :1])).max()
            assert flat <= 1e-9 * (1 + np.abs(v).max())  # planar
            assert np.all(a.branch_base_radii >= 0) and np.all(a.branch_lengths >= 0)


def test_visibility_1_never_exceeds_one():
    # V1 = floor + (1 - floor) exp(-k path), the path inside the crown towards
    # the sun over its radius: 0 for a leaf outside its crown on the sun's
    # side, so V1 = 1 there (to rounding), and never above 1 anywhere. The path's
    # formula -r cos psi + sqrt(1 - r^2 sin^2 psi) rounded to -1e-14 at r = 1,
    # and 7 % of such leaves got V1 up to 1 + 2.5e-12 (a sunlit fraction and
    # a direct sun above the open leaf's).
    rng = np.random.default_rng(8)
    sun = unit(np.array([0.3, 0.5, 0.8]))
    d = unit(rng.normal(size=(5000, 3)))
    d[d @ sun < 0] *= -1  # the crown's sunward half
    centre, radius = np.array([1.0, 2.0, 3.0]), 3.0
    outside = np.ascontiguousarray(centre + d * radius * rng.uniform(1.0, 2.0, (5000, 1)))
    everywhere = np.ascontiguousarray(
        centre + unit(rng.normal(size=(5000, 3))) * rng.uniform(0, 6, (5000, 1))
    )
    one = np.zeros(5000, np.int64)
    crowns = (centre[None], np.array([radius]))
    v = _core.visibility_1(outside, one, *crowns, tuple(sun), 0.0, 80.0)
    assert v.max() <= 1.0 and v.min() > 1.0 - 1e-10  # 1, to the path's rounding
    for floor in rng.uniform(0, 1, 5):
        v = _core.visibility_1(everywhere, one, *crowns, tuple(sun), floor, 86.5)
        assert v.max() <= 1.0 and v.min() >= floor * (1 - 1e-15)


def test_a_clipped_prism_face_covers_only_what_it_hides():
    # The big tree's (seed 1) back face of leaf 62075 and the twig prism
    # (cone 12517) that crosses its tangent plane 0.24 m away, at 64 x 128:
    # the prism hides 6 sector centres. With a tangent-plane clip at 1e-9 of
    # the polygon's reach (tried once in place of the fixed 1e-9 m one) the
    # clipped faces' far vertices projected to about 3e9 and their arcs
    # covered all 128 sectors of ring 52; the pyramid clip keeps them within
    # 1024 of the centre.
    point = np.array([-1.9676560240300174, 2.871512410795489, 6.719897673616866])
    normal = np.array([0.18155864694543908, 0.22687208990764235, 0.9568518759663274])
    own = np.array(
        [
            [-1.882757951599085, 2.892639098064637, 6.698779425996767],
            [-1.9537636621860188, 2.824251810609252, 6.728467268264926],
            [-2.0525540964609497, 2.8503857235263403, 6.741015921236964],
            [-1.981548385874016, 2.9187730109817256, 6.711328078968804],
        ]
    )
    base = [-1.7022194639910417, 2.7293715930534486, 6.845584469279553]
    axis = [-0.6463219367408597, -0.2571196237512501, -0.7184409879520793]
    size = [0.16096069340465646, 0.0031128880624384874, 0.0031128880624384874]
    cone = np.array([*base, *axis, *size])  # length, base and top radii [m]
    got = core_masks(point[None], normal[None], [0], own[None], cone[None], 64, 128)[0]
    faces = prism_faces(cone)
    dirs = world_directions(normal[None], 64, 128)
    want, tie = rays_vs_polygons(point[None], dirs, faces, np.ones(len(faces), int), np.array([0]))
    assert not tie.any() and want.sum() == 6
    np.testing.assert_array_equal(got, want[0])
