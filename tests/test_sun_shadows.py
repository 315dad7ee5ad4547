"""Sun shadows by parallel projection (_core.SunShadows) against the ray caster.

The reference is :meth:`polarplane.raycast.RayScene.sun_visibility`: one BVH
shadow ray per point and hour. The projection must give the same answer for
every ray (it tests the same exact primitives), and illuminate's results must
equal those of the ray path it replaced.
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest

import polarplane as pp
from polarplane import _core
from polarplane.raycast import RayScene

il = importlib.import_module("polarplane.illuminate")
SITE = pp.Site(39.28583, -0.26917)


def random_scene(rng, leaves, half, cones):
    """Random square leaves (L, 4, 3) in a 2 x 2 x 2 m box and (C, 9) cones."""
    c = rng.uniform([-1, -1, 0.5], [1, 1, 2.5], (leaves, 3))
    n = rng.normal(size=(leaves, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    a = np.cross(n, rng.normal(size=(leaves, 3)))
    a /= np.linalg.norm(a, axis=1)[:, None]
    b = np.cross(n, a)
    quads = np.stack(
        [c - half * a - half * b, c + half * a - half * b, c + half * a + half * b,
         c - half * a + half * b], axis=1,
    )  # fmt: skip
    axis = rng.normal(size=(cones, 3)) + np.array([0.0, 0.0, 2.0])
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    cone = np.column_stack(
        [rng.uniform([-1, -1, 0], [1, 1, 1.5], (cones, 3)), axis,
         rng.uniform(0.2, 0.8, cones), np.full(cones, 0.05), rng.uniform(0, 0.04, cones)]
    )  # fmt: skip
    return quads, cone


def ray_path(rays, points, normals, ids, suns):
    """(N, H) visibility from one sun_visibility call per hour."""
    return np.stack([rays.sun_visibility(points, s, normals, ids) for s in suns], axis=1)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_projection_equals_shadow_rays_on_random_scenes(seed):
    rng = np.random.default_rng(seed)
    quads, cones = random_scene(rng, 800, 0.06, 15)
    pts, nrm, ids = RayScene.leaf_sun_samples(quads, 3)
    # Many suns, some grazing the horizon and some below it, and one in the
    # plane of leaf 0 (its triangles edge-on).
    suns = rng.normal(size=(30, 3))
    suns[:5, 2] = rng.uniform(1e-4, 1e-2, 5)
    e = quads[0, 1] - quads[0, 0]
    suns[5] = e
    suns /= np.linalg.norm(suns, axis=1)[:, None]
    rays = RayScene(polygons=quads, cones=cones)
    want = ray_path(rays, pts, nrm, ids, suns)
    shadows = _core.SunShadows(polygons=quads, cones=cones)
    cast = np.ones((len(pts), len(suns)), bool)
    got = shadows.sunlit_fraction(pts, suns, cast, 1, nrm, ids, 0)
    assert np.array_equal(got, want.astype(float))
    assert 0.1 < want.mean() < 0.9  # both answers occur plenty
    # Groups of 9 (a leaf's samples) give the mean; uncast entries stay 0.
    cast9 = rng.random((len(quads), len(suns))) < 0.7
    frac = shadows.sunlit_fraction(pts, suns, cast9, 9, nrm, ids, 0)
    mean9 = want.reshape(len(quads), 9, len(suns)).mean(axis=1)
    assert np.array_equal(frac, np.where(cast9, mean9, 0.0))


def test_own_leaf_is_skipped_and_others_shade():
    # Two stacked horizontal squares; each receiver skips its own leaf.
    sq = np.array([[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0]])
    up = np.array([0.0, 0.0, 1.0])
    quads = np.stack([sq + up, sq + 2 * up])
    sh = _core.SunShadows(polygons=quads)
    pts = np.array([[0, 0, 1.0], [0, 0, 2.0], [0.5, 0, 1.0]])
    nrm = np.array([[0, 0, 1.0], [0, 0, -1.0], [0, 0, 1.0]])
    ids = np.array([0, 1, -1])
    suns = np.array([[0, 0, 1.0], [1.0, 0, 0.2]])
    got = sh.sunlit_fraction(pts, suns, np.ones((3, 2), bool), 1, nrm, ids, 0)
    # Overhead: the lower leaf is shaded by the upper one; a low sun: all lit.
    assert np.array_equal(got, [[0, 1], [1, 1], [1, 1]])


def test_projection_equals_shadow_rays_on_the_paper_tree_with_branches():
    plant = pp.tree("paper", seed=1)
    scene = pp.Scene(SITE, plant, 175, list(range(6, 20)))
    quads = np.ascontiguousarray(plant.leaf_vertices)
    cones = il.branch_cones(plant)
    pts, nrm, ids = RayScene.leaf_sun_samples(quads, 2)
    suns = np.ascontiguousarray(scene.sun_directions)
    want = ray_path(RayScene(polygons=quads, cones=cones), pts, nrm, ids, suns)
    sh = _core.SunShadows(polygons=quads, cones=cones)
    got = sh.sunlit_fraction(pts, suns, np.ones(want.shape, bool), 1, nrm, ids, 0)
    assert np.array_equal(got, want.astype(float))
    assert 0.2 < want[:, suns[:, 2] > 0].mean() < 0.8


def _plant_rays(plant):
    """The BVH illuminate built before, of the leaves and branches."""
    cones = il.branch_cones(plant)
    return RayScene(polygons=plant.leaf_vertices, cones=cones if len(cones) else None)


def _old_sunlit(shadows, plant, scene, sun_points, progress, cos, back_faces=True, sun_disc=1):
    """The ray path illuminate used before: sun_visibility per hour, lit faces only."""
    assert sun_disc == 1  # a point sun
    rays = _plant_rays(plant)
    out = np.zeros((len(plant), scene.hours))
    need = cos != 0.0 if back_faces else cos > 0.0
    pts, nrm, ids = rays.leaf_sun_samples(plant.leaf_vertices, sun_points)
    k = int(sun_points) ** 2
    for h, s in enumerate(scene.sun_directions):
        if s[2] <= 0.0 or scene.sun_normal_xyz[h, 1] <= 0.0:
            continue
        sel = np.flatnonzero(need[:, h])
        rows = (sel[:, None] * k + np.arange(k)).ravel()
        vis = rays.sun_visibility(pts[rows], s, nrm[rows], ids[rows])
        out[sel, h] = vis.reshape(-1, k).mean(axis=1)
    return out


def _old_ground_sun(shadows, scene, points, normals, sun_disc=1):
    assert sun_disc == 1  # a point sun
    rays = _plant_rays(scene.plant)
    out = np.zeros((len(points), scene.hours))
    for h, s in enumerate(scene.sun_directions):
        e = scene.sun_normal_xyz[h, 1]
        if s[2] <= 0.0 or e <= 0.0:
            continue
        cos = np.maximum(normals @ s, 0.0)
        out[:, h] = e * cos * rays.sun_visibility(points, s, normals, None, "ground")
    return out


def test_illuminate_equals_the_ray_path_on_the_paper_tree(monkeypatch):
    plant = pp.tree("paper", seed=1)
    scene = pp.Scene(SITE, plant, 175, list(range(6, 20)))
    kw = {"rings": 16, "sectors": 32}
    new = pp.illuminate(scene, "polar_plane", **kw)
    assert "bvh" not in new.seconds  # no BVH for polar_plane
    monkeypatch.setattr(il, "_sunlit", _old_sunlit)
    monkeypatch.setattr(il, "_ground_sun", _old_ground_sun)
    old = pp.illuminate(scene, "polar_plane", **kw)
    for name in (
        "sun_illuminance", "back_sun_illuminance", "ground_sun_illuminance",
        "ground_illuminance", "back_ground_illuminance", "sky_illuminance",
        "front_xyz", "back_xyz",
    ):  # fmt: skip
        assert np.array_equal(getattr(new, name), getattr(old, name)), name
    assert 0 < (new.sun_illuminance > 0).mean() < 1
    assert (new.ground_sun_illuminance == 0).any()  # the tree's shadow


def test_bad_input_names_the_field():
    sh = _core.SunShadows(polygons=np.array([[[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]]]))
    p = np.zeros((4, 3))
    s = np.array([[0, 0, 1.0]])
    with pytest.raises(pp.errors.ParameterError, match="cast"):
        sh.sunlit_fraction(p, s, np.ones((3, 1), bool), 1)
    with pytest.raises(pp.errors.ParameterError, match="group"):
        sh.sunlit_fraction(p, s, np.ones((4, 1), bool), 0)
    with pytest.raises(pp.errors.ParameterError, match="suns"):
        sh.sunlit_fraction(p, np.zeros((1, 3)), np.ones((4, 1), bool), 1)


def _limb_darkened_share_beyond(a: float, radius: float, n: int = 4000) -> float:
    """The share of the sun's limb-darkened radiance ((2 + 3 mu) / 5, Eddington)
    from the part of its disc (angular radius ``radius``) on the open side of a
    straight edge at angle ``a`` from its centre (directions at offset alpha <
    a along the axis across the edge are open): a midpoint rule over chords of
    the disc perpendicular to that axis, each chord's radiance integrated in
    closed form, independent of the sampling that illuminate uses."""
    alpha = (np.arange(n) + 0.5) / n * 2 - 1  # [-1, 1] in disc radii
    h = np.sqrt(1 - alpha**2)  # half-chord, in disc radii
    # On a chord at alpha, mu = sqrt(h^2 - y^2); int_{-h}^{h} (2 + 3 mu) / 5 dy
    # = (4 h + 3 pi h^2 / 2) / 5.
    chord = (4 * h + 1.5 * np.pi * h**2) / 5
    return float(chord[alpha < a / radius].sum() / chord.sum())


def test_a_finite_sun_gives_a_penumbra_as_its_limb_darkened_disc_does():
    # A 2 m plate 10 m up the sun's noon ray, its edge over the origin; tiny
    # leaves facing the sun on a line across the edge's shadow. With the sun a
    # disc of 16' (penumbra 2 x 4.65 cm wide there) each leaf sees the share of
    # the disc beyond the edge; with the point sun 0 or 1.
    site = pp.Site(39.28583, -0.26917)
    square = 0.01 * np.array([[[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]])
    scene = pp.Scene(site, pp.Plant.from_leaves(square), 175, [12])
    s = scene.sun_directions[0]
    t, b = (np.asarray(v)[0] for v in _core.tangent_frames(s[None].copy()))
    d = 10.0
    plate = d * s + np.array([0 * t - b, 2 * t - b, 2 * t + b, 0 * t + b])
    xs = np.linspace(-0.07, 0.07, 15)
    e = 5e-4  # half the receivers' side [m]
    tiny = np.array([-e * t - e * b, e * t - e * b, e * t + e * b, -e * t + e * b])
    quads = [plate] + [x * t + tiny for x in xs]
    plant = pp.Plant.from_leaves(np.array(quads))
    assert np.allclose(plant.leaf_normals[1:], s) or np.allclose(plant.leaf_normals[1:], -s)
    scene = pp.Scene(site, plant, 175, [12])
    e_n = scene.sun_normal_xyz[0, 1]
    # Directions from the leaf at x t are open where their offset along t is
    # under -x / d (they pass the edge's open side).
    expected = np.array([_limb_darkened_share_beyond(-x / d, _core.SUN_ANGULAR_RADIUS) for x in xs])
    assert expected[0] == 1.0 and expected[-1] == 0.0 and abs(expected[7] - 0.5) < 1e-9
    kw = {"rings": 4, "sectors": 8, "ground": False, "back_faces": False, "sun_points": 1}
    got = {}
    for disc in (1, 64):
        light = pp.illuminate(scene, sun_disc=disc, **kw)
        got[disc] = light.sun_illuminance[1:, 0] / e_n / abs(plant.leaf_normals[1] @ s)
        assert light.info["sun_disc"] == disc
    assert np.abs(got[64] - expected).max() < 0.02, np.c_[xs, expected, got[64]]
    assert np.abs(got[1] - expected).max() > 0.3  # the point sun's hard edge
    assert set(np.round(got[1], 9)) <= {0.0, 1.0}


def test_sun_disc_directions_cover_the_disc_with_weights_of_its_radiance():
    from polarplane.illuminate import sun_disc_directions

    suns = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, -2.0, 0.1]])
    unit = suns / np.linalg.norm(suns, axis=1)[:, None]
    one, w1 = sun_disc_directions(suns, 1)
    assert np.array_equal(one[0], unit) and w1.tolist() == [1.0]
    dirs, w = sun_disc_directions(suns, 200)
    assert dirs.shape == (200, 3, 3) and abs(w.sum() - 1) < 1e-12
    angle = np.arccos(np.clip(np.einsum("khj,hj->kh", dirs, unit), -1, 1))
    r = _core.SUN_ANGULAR_RADIUS
    assert angle.max() < r and angle.min() < 0.1 * r
    # Equal areas: the share within half the radius is a quarter; the limb's
    # weight (2 + 3 mu) / 5 is 0.4 of the centre's.
    assert abs((angle < r / 2).mean() - 0.25) < 0.01
    assert abs(w.min() / w.max() - 0.4) < 0.05
    # Symmetric about the centre: the weighted mean direction is the centre's.
    mean = np.einsum("k,khj->hj", w, dirs)
    assert np.degrees(
        np.arccos(np.clip((mean / np.linalg.norm(mean, axis=1)[:, None] * unit).sum(1), -1, 1))
    ).max() < 0.02 * np.degrees(r)
    for bad in (0, -1, 257, 1.5, "4"):
        with pytest.raises(pp.ParameterError, match="sun_disc"):
            sun_disc_directions(suns, bad)
