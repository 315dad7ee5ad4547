"""The heuristics v1, v2, v3: their fitted parameters against ray casting on a tree
they were not fitted on, and the inputs each formula may (and may not) use."""

from __future__ import annotations

import numpy as np
import pytest

import polarplane as pp
from polarplane import _core
from polarplane.errors import ParameterError
from polarplane.illuminate import HEURISTIC_DEFAULTS, _heuristic

SITE = pp.Site(39.28583, -0.26917)


@pytest.fixture(scope="module")
def tree():
    """A small tree outside the fit set (paper preset, seed 2, level 2: ~500 leaves)."""
    plant = pp.tree("paper", seed=2).level(2)
    return pp.Scene(SITE, plant, 175, (7.0, 12.0, 18.0))


@pytest.fixture(scope="module")
def reference(tree):
    """Ray-cast front sky illuminance [lux] (16 x 32 strata: ~5 % noise per leaf,
    far below the errors compared here)."""
    light = pp.illuminate(tree, "raycast", raycast_samples=(16, 32), ground=False, seed=7)
    return light.sky_illuminance


def mean_relative_error(est, ref):
    ok = ref > 0
    return float(np.mean(np.abs(est[ok] / ref[ok] - 1)))


def test_fitted_heuristics_beat_no_occlusion(tree, reference):
    open_ = pp.illuminate(tree, "polar_plane", occlusion=False, ground=False).sky_illuminance
    e_open = mean_relative_error(open_, reference)
    assert e_open > 0.1  # the tree really hides sky: there is something to beat
    # Measured: open 0.20, v1 0.19, v2 0.12, v3 0.11 (polar_plane 0.04). v1, from the
    # sun's path through a ball-shaped crown, barely helps on so sparse a tree (on
    # level 3, 266 leaves, it is worse than open: docs/visibility.md); the pair
    # heuristics must clearly help.
    for m, factor in (("v1", 1.0), ("v2", 0.75), ("v3", 0.75)):
        est = pp.illuminate(tree, m, ground=False).sky_illuminance
        e = mean_relative_error(est, reference)
        assert e < factor * e_open, (m, e, e_open)


def test_exact_method_beats_every_heuristic(tree, reference):
    e_pp = mean_relative_error(
        pp.illuminate(tree, "polar_plane", ground=False).sky_illuminance, reference
    )
    for m in ("v1", "v2", "v3"):
        e = mean_relative_error(pp.illuminate(tree, m, ground=False).sky_illuminance, reference)
        assert e_pp < 0.5 * e, (m, e_pp, e)


def pair(j_center, j_normal, method="v2", **kw):
    """Visibility of leaf 0 (origin, facing +z) with one occluder j."""
    c = np.array([[0.0, 0.0, 0.0], j_center])
    n = np.array([[0.0, 0.0, 1.0], j_normal])
    n = n / np.linalg.norm(n, axis=1)[:, None]
    a = np.array([0.01, 0.01])
    p = dict(HEURISTIC_DEFAULTS[method])
    p.update(kw)
    if method == "v2":
        return _core.visibility_2(c, n, a, p["edge_on"], p["parallel"], p["dispersion"])[0]
    suns = np.array([[0.0, 0.0, 0.0]])  # night: no sun boost
    return _core.visibility_3(
        c, n, a, suns, p["edge_on"], p["parallel"], p["dispersion"], p["sun_boost"]
    )[0, 0]


def test_v2_sees_only_distance_and_the_normals_angle():
    # The same distance and |N_i . N_j|, another direction and another normal
    # azimuth: v2 cannot tell them apart, v3 (which also uses the angle between
    # N_i and j's position) must.
    t = np.radians(60.0)
    above = ([0.0, 0.0, 0.5], [np.sin(0.4), 0.0, np.cos(0.4)])
    aside = ([0.5 * np.sin(t), 0.0, 0.5 * np.cos(t)], [0.0, -np.sin(0.4), np.cos(0.4)])
    kw = {"edge_on": 1.0, "parallel": 0.5}
    assert pair(*above, **kw) == pytest.approx(pair(*aside, **kw), abs=1e-14)
    assert pair(*above, "v3", **kw) < pair(*aside, "v3", **kw)  # cos θ = 1 hides more
    # A leaf behind the tangent plane is not outside leaf i: no occlusion.
    assert pair([0.0, 0.3, -0.2], [0.0, 0.0, 1.0]) == 1.0
    # Nearer occluders hide more.
    assert pair([0.0, 0.0, 0.3], [0, 0, 1]) < pair([0.0, 0.0, 0.6], [0, 0, 1]) < 1.0


def test_v1_takes_strided_crown_arrays():
    # crown_of and crown_radii were read as contiguous slices: a strided view
    # raised numpy's "not contiguous" TypeError instead of giving the same
    # factors as a copy.
    centres = np.array([[0.0, 0.0, 1.0], [0.3, 0.0, 1.2], [3.0, 0.0, 1.0]])
    of, radii = np.array([0, 7, 0, 7, 1, 7]), np.array([0.5, 9.0, 0.4, 9.0])
    crowns = np.array([[0.1, 0.0, 1.1], [3.0, 0.0, 1.0]])
    args = ((0.3, 0.0, 1.0), 0.05, 2.0)
    strided = _core.visibility_1(centres, of[::2], crowns, radii[::2], *args)
    copied = _core.visibility_1(centres, of[::2].copy(), crowns, radii[::2].copy(), *args)
    np.testing.assert_array_equal(strided, copied)
    assert copied[0] < 1.0


def test_bad_heuristic_parameters_are_refused():
    leaves = np.array(
        [[[0, 0, z], [0.1, 0, z], [0.1, 0.1, z], [0, 0.1, z]] for z in (1.0, 1.5)], float
    )
    two = pp.Scene(SITE, pp.Plant.from_leaves(leaves), 175, (12.0,))
    for method, bad, name in [
        ("v2", {"edge_on": -0.1}, "edge_on"),
        ("v2", {"edge_on": 0.2, "parallel": -0.5}, "edge_on"),
        ("v3", {"dispersion": 0.0}, "dispersion"),
        ("v1", {"floor": 2.0}, "floor"),
        ("v3", {"sun_boost": -1.0}, "sun_boost"),
    ]:
        # Named as the params entry, and before any work (no stage reported).
        stages: list[str] = []
        with pytest.raises(ParameterError, match=rf"^params\['{name}'\]: "):
            pp.illuminate(two, method, ground=False, params=bad, progress=stages.append)
        assert stages == []


def test_own_plane_barely_depends_on_the_table_grid():
    # docs/illumination.md: with own_plane=True each summed sector centre is
    # located in the dome directly, and the table's stacks x slices enter only
    # through the open sky the complement interpolates bicubically (a smooth
    # integral: within 1e-4 between a 5 x 18 and a 9 x 36 grid); with
    # own_plane=False (the paper's blend of four table planes) they matter.
    leaves = np.array([quad_at((0, 0, 1.0), (0.3, 0.2, 1.0)), quad_at((0.05, 0, 1.3), (0, 0, 1))])
    s = pp.Scene(SITE, pp.Plant.from_leaves(leaves), 175, (9.0, 15.0))
    kw = {"rings": 8, "sectors": 16, "ground": False}
    own = [
        pp.illuminate(s, stacks=st, slices=sl, **kw).sky_illuminance
        for st, sl in ((5, 18), (9, 36))
    ]
    np.testing.assert_allclose(own[0], own[1], rtol=1e-4)
    blend = [
        pp.illuminate(s, stacks=st, slices=sl, own_plane=False, **kw).sky_illuminance
        for st, sl in ((5, 18), (9, 36))
    ]
    assert np.abs(blend[0] - blend[1]).max() > 1e-6 * np.abs(blend[1]).max()
    assert np.abs(blend[0] - blend[1]).max() > 10 * np.abs(own[0] - own[1]).max()


def quad_at(center, normal, half=0.05):
    """A square leaf [m] of half-width ``half`` facing ``normal``, counter-clockwise."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    a = np.cross(n, [0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    c = np.asarray(center, float)
    return np.array(
        [c - half * (a + b), c + half * (a - b), c + half * (a + b), c - half * (a - b)]
    )


def test_every_method_leaves_a_lone_leaf_its_whole_sky():
    # Nothing can hide a leaf's sky when it is the whole plant: each method
    # gives the open leaf (v1 once put it at the centre of a 1 m crown).
    quad = np.array(
        [[-0.05, -0.05, 2.0], [0.05, -0.05, 2.0], [0.05, 0.05, 2.0], [-0.05, 0.05, 2.0]]
    )
    scene = pp.Scene(SITE, pp.Plant.from_leaves(quad[None]), 175, (8.0, 12.0))
    open_ = pp.illuminate(scene, occlusion=False, ground=False, rings=16, sectors=32)
    for method in ("polar_plane", "v1", "v2", "v3"):
        light = pp.illuminate(scene, method, ground=False, rings=16, sectors=32)
        np.testing.assert_allclose(light.sky_view_factor, 1.0, err_msg=method)
        np.testing.assert_allclose(light.sky_illuminance, open_.sky_illuminance, err_msg=method)


def test_factors_are_the_documented_formulas():
    # docs/visibility.md, "The heuristics", written out again in numpy on a
    # small tree (paper preset, seed 2, level 3: 266 leaves, some pairs
    # nearer than the distance floor sqrt(Ā)).
    plant = pp.tree("paper", seed=2).level(3)
    scene = pp.Scene(SITE, plant, 175, (7.0, 12.0, 18.0))
    c, n, area = plant.leaf_centers, plant.leaf_normals, plant.leaf_areas
    suns = scene.sun_directions / np.linalg.norm(scene.sun_directions, axis=1)[:, None]
    d = c[None, :, :] - c[:, None, :]  # c_j - c_i, (i, j, 3)
    dist = np.linalg.norm(d, axis=2)
    along = np.einsum("ijk,ik->ij", d, n)
    outside = along > 0.0
    np.fill_diagonal(outside, False)
    assert np.any(outside & (dist**2 < area.mean()))  # the floor is exercised
    cos_n = np.abs(n @ n.T)
    floored = np.pi * np.maximum(dist**2, area.mean())
    cos_theta = np.where(outside, along / np.where(dist > 0.0, dist, 1.0), 0.0)

    def gap(s, k):
        return (1.0 + s / k) ** -k

    # v1: the path to the sun through the crown ball.
    p = HEURISTIC_DEFAULTS["v1"]
    rel = c - c.mean(axis=0)
    r_len = np.linalg.norm(rel, axis=1)
    r = r_len / r_len.max()
    cos_psi = (rel / r_len[:, None]) @ suns.T
    path = -r[:, None] * cos_psi + np.sqrt(1.0 - r[:, None] ** 2 * (1.0 - cos_psi**2))
    v1 = p["floor"] + (1.0 - p["floor"]) * np.exp(-p["extinction"] * path)
    # v2: per outside pair A_j (a + b |N_i . N_j|) / (π max(d^2, Ā)).
    p = HEURISTIC_DEFAULTS["v2"]
    o = np.where(outside, area[None, :] * (p["edge_on"] + p["parallel"] * cos_n) / floored, 0.0)
    v2 = np.repeat(gap(o.sum(axis=1), p["dispersion"])[:, None], 3, axis=1)
    # v3: the same with the receiver's cos θ_ij = (c_j - c_i) . N_i / d_ij, and
    # the sun boost.
    p = HEURISTIC_DEFAULTS["v3"]
    f = np.where(outside, area[None, :] * cos_theta * (p["edge_on"] + p["parallel"] * cos_n), 0.0)
    boost = 1.0 + p["sun_boost"] * np.maximum(n @ suns.T, 0.0)
    v3 = np.minimum(gap((f / floored).sum(axis=1), p["dispersion"])[:, None] * boost, 1.0)
    for method, want in (("v1", v1), ("v2", v2), ("v3", v3)):
        got = _heuristic(method, plant, scene, HEURISTIC_DEFAULTS[method])
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12, err_msg=method)


def test_v3_boosts_no_leaf_towards_a_sun_below_the_horizon():
    # At night there is no circumsolar sky to see: v3's factor is its gap
    # fraction alone, so with the sun down at every hour the view factor of
    # a leaf facing the sun under the northern horizon is that of sun_boost 0.
    leaves = np.array([quad_at((0, 0, 1.0), (0, 0.9, 0.1)), quad_at((0, 0.2, 1.1), (0, 0, 1))])
    night = pp.Scene(SITE, pp.Plant.from_leaves(leaves), 175, (0.0, 1.0))
    assert np.all(night.plant.leaf_normals[0] @ night.sun_directions.T > 0.3)
    kw = {"ground": False, "rings": 8, "sectors": 16}
    with pytest.warns(UserWarning, match="below the horizon"):  # once, with the skies
        boosted = pp.illuminate(night, "v3", **kw).sky_view_factor
    plain = pp.illuminate(night, "v3", params={"sun_boost": 0.0}, **kw).sky_view_factor
    open_ = pp.illuminate(night, "v3", occlusion=False, **kw).sky_view_factor
    assert plain[0] < open_[0]  # leaf 1 hides part of leaf 0's sky
    np.testing.assert_allclose(boosted, plain, rtol=1e-12)
