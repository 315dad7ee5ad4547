"""Ray casting: analytic form factors, hand-computed hits, shadows, sector rays."""

from __future__ import annotations

import numpy as np
import pytest

import polarplane as pp
from polarplane.raycast import KINDS, RECEIVER_OFFSET, RayScene


def square(a: float, h: float, cx: float = 0.0, cy: float = 0.0) -> np.ndarray:
    """A horizontal square of half-width a [m] at height h, counter-clockwise from above."""
    return np.array(
        [[cx - a, cy - a, h], [cx + a, cy - a, h], [cx + a, cy + a, h], [cx - a, cy + a, h]]
    )


def coaxial_square_form_factor(a: float, h: float) -> float:
    """Differential area to a coaxial parallel square (4 corner rectangles, Howell B-3)."""
    x = a / h
    s = np.sqrt(1 + x * x)
    return 4 / np.pi * (x / s) * np.arctan(x / s)


def tangent_frame(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Duff et al. 2017, the frame every polar plane uses (geometry::tangent_frame)."""
    sign = np.copysign(1.0, n[2])
    a = -1.0 / (sign + n[2])
    b = n[0] * n[1] * a
    t = np.array([1 + sign * n[0] ** 2 * a, sign * b, -sign * n[0]])
    bb = np.array([b, sign + n[1] ** 2 * a, -n[1]])
    return t, bb


def test_analytic_reference_value():
    assert coaxial_square_form_factor(1.0, 1.0) == pytest.approx(0.5541264, abs=1e-7)


@pytest.mark.parametrize(("a", "h"), [(1.0, 1.0), (0.5, 1.5), (4.0, 1.0)])
def test_sky_view_factor_under_a_square_is_one_minus_form_factor(a, h):
    scene = RayScene(polygons=square(a, h)[None])
    r = 16  # same point, 16 independent jitters: their mean has a quarter of the noise
    svf = scene.sky_view_factor(np.zeros((r, 3)), np.tile([0.0, 0, 1], (r, 1)), seed=3)
    f = coaxial_square_form_factor(a, h)
    assert svf.mean() == pytest.approx(1 - f, abs=1.5e-3)
    assert np.all(np.abs(svf - (1 - f)) < 1e-2)


def test_receiver_beside_a_long_wall():
    # Wall x = d, height H, 2 km long: 2D strip form factor (1 - d / sqrt(d² + H²)) / 2.
    d, h, half = 1.0, 2.0, 1000.0
    wall = np.array([[d, -half, 0], [d, half, 0], [d, half, h], [d, -half, h]], float)
    scene = RayScene(polygons=wall[None], polygon_kind="ground")
    svf = scene.sky_view_factor(np.zeros((8, 3)), np.tile([0.0, 0, 1], (8, 1)), seed=1)
    f = 0.5 * (1 - d / np.hypot(d, h))
    assert svf.mean() == pytest.approx(1 - f, abs=1.5e-3)


def test_vertical_receiver_above_open_ground_sees_half_the_sky():
    g = 1e4
    ground = np.array([[-g, -g, 0], [g, -g, 0], [g, g, 0], [-g, g, 0]], float)
    scene = RayScene(polygons=ground[None], polygon_kind="ground")
    svf = scene.sky_view_factor([[0, 0, 1.0]] * 4, [[0, 1.0, 0]] * 4, n_theta=64, n_phi=64)
    assert svf.mean() == pytest.approx(0.5, abs=1.5e-3)


def test_sky_illuminance_integrates_cosine_weighted():
    scene = RayScene(polygons=square(1.0, 1.0, cx=50.0)[None])  # far away: open sky
    up = [[0.0, 0, 1]]
    # Uniform sky L: E = π L exactly (every sample visible).
    e = scene.sky_illuminance([[0.0, 0, 0]], up, lambda d: np.full(len(d), 1000.0))
    assert e[0] == pytest.approx(np.pi * 1000.0, rel=1e-12)
    # L = L0 cos θ: E = ∫ L0 cos² θ dω = 2π L0 / 3.
    e = scene.sky_illuminance([[0.0, 0, 0]], up, lambda d: 1000.0 * d[:, 2])
    assert e[0] == pytest.approx(2 * np.pi * 1000.0 / 3, rel=2e-3)
    # Under the unit square: π L (1 - F).
    occ = RayScene(polygons=square(1.0, 1.0)[None])
    e = occ.sky_illuminance(np.zeros((8, 3)), up * 8, lambda d: np.full(len(d), 1000.0))
    assert e.mean() == pytest.approx(np.pi * 1000.0 * (1 - 0.5541264), rel=4e-3)


def test_closest_hit_hand_computed():
    leaf = square(1.0, 2.0)
    ground = np.array([[[-5, -5, 0], [5, -5, 0], [0, 5, 0]]], float)
    cone = np.array([[3.0, 0, 0, 0, 0, 2, 1.0, 0.2, 0.1]])  # axis normalised to +z
    scene = RayScene(
        triangles=ground,
        triangle_kind="ground",
        triangle_ids=[4],
        polygons=leaf[None],
        polygon_ids=[7],
        cones=cone,
        cone_ids=[11],
        caps=True,
    )
    assert len(scene) == 4
    o = np.array([[0.5, 0.25, 5.0], [0.5, 0.25, 5.0], [0.0, 0.0, 0.5], [9.0, 9.0, 9.0]])
    d = np.array([[0, 0, -1.0], [0, 0, -1.0], [1.0, 0, 0], [0, 0, 1.0]])
    hits = scene.closest_hit(o, d, ignore_id=[-1, 7, -1, -1])
    np.testing.assert_allclose(hits.t[:3], [3.0, 5.0, 2.85], rtol=1e-12)
    assert hits.t[3] == np.inf and not hits.hit[3]
    assert list(hits.kind) == [KINDS["leaf"], KINDS["ground"], KINDS["branch"], -1]
    assert list(hits.id) == [7, 4, 11, -1]
    assert list(hits.is_cone) == [False, False, True, False]
    np.testing.assert_allclose(hits.point[0], [0.5, 0.25, 2.0], atol=1e-14)
    np.testing.assert_allclose(hits.normal[0], [0, 0, 1], atol=1e-14)
    # The branch side at height 0.5 m (radius 0.15 m); slope k = -0.1: normal ∝ (-1, 0, 0.1).
    np.testing.assert_allclose(hits.normal[2], np.array([-1, 0, 0.1]) / np.sqrt(1.01), atol=1e-12)
    assert hits.uv[2, 0] == pytest.approx(0.5)
    assert np.isnan(hits.point[3]).all()


def test_occluded_t_range_and_ignore():
    scene = RayScene(polygons=np.stack([square(0.5, 1.0), square(0.5, 2.0)]))
    o = np.zeros((4, 3))
    d = np.tile([0.0, 0, 1], (4, 1))
    occ = scene.occluded(o, d, t_max=np.array(0.0) + 1.5)
    assert occ.all()
    assert not scene.occluded(o[:1], d[:1], t_max=0.99)[0]
    assert scene.occluded(o[:1], d[:1], t_min=1.01)[0]
    assert not scene.occluded(o[:1], d[:1], t_min=2.01)[0]
    # From a point on leaf 0 upwards, skipping leaf 0, leaf 1 is hit; skipping leaf 1 too... no.
    p = [[0.0, 0.0, 1.0]]
    assert scene.occluded(p, [[0, 0, 1.0]], ignore_id=0)[0]
    assert not scene.occluded(p, [[0, 0, -1.0]], ignore_id=0)[0]


def test_sun_visibility_of_several_points_per_leaf_gives_the_lit_fraction():
    # A 1 m leaf at z = 1 with an occluder over its x < 0 half at z = 2; sun overhead.
    leaf = square(0.5, 1.0)
    occluder = np.array([[-0.6, -0.6, 2], [0, -0.6, 2], [0, 0.6, 2], [-0.6, 0.6, 2]], float)
    scene = RayScene(polygons=np.stack([leaf, occluder]))
    g = (np.arange(10) + 0.5) / 10 - 0.5
    x, y = np.meshgrid(g, g)
    pts = np.column_stack([x.ravel(), y.ravel(), np.ones(x.size)])
    vis = scene.sun_visibility(
        pts, [0, 0, 1.0], normals=np.tile([0, 0, 1.0], (100, 1)), ignore_id=0
    )
    assert vis.mean() == pytest.approx(0.5)
    assert np.all(vis == (pts[:, 0] > 0))
    # A sun at 45° from +x: the shadow shifts by 1 m along -x... the whole leaf is lit.
    vis = scene.sun_visibility(pts, [1.0, 0, 1.0], ignore_id=0)
    assert vis.all()
    # From below (a leaf lit on its back): the offset goes to the sun's side.
    vis = scene.sun_visibility(pts, [0, 0, -1.0], normals=np.tile([0, 0, 1.0], (100, 1)))
    assert vis.all()


def test_sunlit_fraction_of_a_half_shaded_leaf():
    leaf = square(0.5, 1.0)
    occluder = np.array([[-0.6, -0.6, 2], [0, -0.6, 2], [0, 0.6, 2], [-0.6, 0.6, 2]], float)
    other = square(0.5, 1.0, cx=3.0)  # an open leaf elsewhere
    scene = RayScene(polygons=np.stack([leaf, other, occluder]))
    frac = scene.sunlit_fraction(np.stack([leaf, other]), [0, 0, 1.0], grid=10)
    np.testing.assert_allclose(frac, [0.5, 1.0])
    # grid = 5: columns at x = -0.4, -0.2, 0, 0.2, 0.4; the column x = 0 lies on
    # the occluder's edge, which counts as hit (inclusive edges): 10 of 25 lit.
    frac = scene.sunlit_fraction(np.stack([leaf, other]), [0, 0, 1.0], grid=5)
    np.testing.assert_allclose(frac, [10 / 25, 1.0])
    # Low sun from +x (45°): the occluder's shadow falls beyond the leaf, at x < -1.
    frac = scene.sunlit_fraction(np.stack([leaf, other]), [1.0, 0, 1.0], grid=4)
    np.testing.assert_allclose(frac, [1.0, 1.0])


def test_chunked_calls_equal_one_call(monkeypatch):
    rng = np.random.default_rng(3)
    scene = RayScene(triangles=rng.uniform(-1, 1, (200, 3, 3)))
    o = rng.uniform(-2, 2, (1000, 3))
    d = rng.normal(size=(1000, 3))
    ig = rng.integers(-1, 200, 1000)
    whole = scene.occluded(o, d, ignore_id=ig, ignore_kind="leaf")
    hits = scene.closest_hit(o, d, ignore_id=ig)
    mask = scene.sector_occlusion(o[:50], d[:50], d[:40], ignore_id=ig[:50])
    monkeypatch.setattr(pp.raycast, "CHUNK_RAYS", 97)
    np.testing.assert_array_equal(scene.occluded(o, d, ignore_id=ig), whole)
    chunked = scene.closest_hit(o, d, ignore_id=ig)
    np.testing.assert_array_equal(chunked.t, hits.t)
    np.testing.assert_array_equal(chunked.id, hits.id)
    np.testing.assert_array_equal(
        scene.sector_occlusion(o[:50], d[:50], d[:40], ignore_id=ig[:50]), mask
    )
    assert 0.1 < whole.mean() < 0.9


def test_hemisphere_samples_past_the_limit_are_refused_and_chunked_within_it(monkeypatch):
    # 5 receivers x 4096 x 4096 strata is 1.3 GB of samples; 1024 receivers (the
    # default chunk) was 220 GB: the core aborted the process allocating them.
    scene = RayScene(polygons=square(1, 1)[None])
    p, up = np.zeros((5, 3)), np.tile([0.0, 0.0, 1.0], (5, 1))
    with pytest.raises(pp.LimitError, match=r"5 receivers \* 16777216 samples .* exceeds 67108864"):
        scene.hemisphere_visibility(p, up, 4096, 4096)
    whole, vis = scene.hemisphere_visibility(p, up, 2, 4, seed=7)
    monkeypatch.setattr(pp.raycast, "MAX_HEMISPHERE_SAMPLES", 16)
    parts = list(scene.iter_hemisphere_visibility(p, up, 2, 4, seed=7))
    assert [sl for sl, _, _ in parts] == [slice(0, 2), slice(2, 4), slice(4, 5)]
    np.testing.assert_array_equal(np.concatenate([d for _, d, _ in parts]), whole)
    np.testing.assert_array_equal(np.concatenate([v for _, _, v in parts]), vis)


def test_sector_occlusion_equals_casting_the_same_world_rays():
    rng = np.random.default_rng(5)
    centres = rng.uniform(-1, 1, (300, 3)) + np.array([0.0, 0.0, 2.0])
    normals = rng.normal(size=(300, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    quads = []
    for c, n in zip(centres, normals, strict=True):
        t, b = tangent_frame(n)
        quads.append(
            [
                c - 0.05 * t - 0.05 * b,
                c + 0.05 * t - 0.05 * b,
                c + 0.05 * t + 0.05 * b,
                c - 0.05 * t + 0.05 * b,
            ]
        )
    scene = RayScene(polygons=np.array(quads))
    # The sector centres of an 8-ring, 16-sector polar plane: sin²θ = (i + ½)/8.
    s2 = (np.arange(8) + 0.5) / 8
    phi = 2 * np.pi * (np.arange(16) + 0.5) / 16
    st, ph = np.meshgrid(np.sqrt(s2), phi, indexing="ij")
    local = np.column_stack(
        [(st * np.cos(ph)).ravel(), (st * np.sin(ph)).ravel(), np.sqrt(1 - st**2).ravel()]
    )
    receivers = np.arange(0, 300, 7)
    mask = scene.sector_occlusion(
        centres[receivers], normals[receivers], local, ignore_id=receivers
    )
    assert mask.shape == (len(receivers), 128) and 0.05 < mask.mean() < 0.95
    for k, r in enumerate(receivers):
        t, b = tangent_frame(normals[r])
        world = local @ np.array([t, b, normals[r]])
        o = np.tile(centres[r] + RECEIVER_OFFSET * normals[r], (len(local), 1))
        occ = scene.occluded(o, world, ignore_id=np.full(len(local), r))
        assert np.array_equal(mask[k], occ)
    per = scene.sector_occlusion(
        centres[receivers],
        normals[receivers],
        np.broadcast_to(local, (len(receivers), 128, 3)),
        ignore_id=receivers,
    )
    assert np.array_equal(per, mask)


def test_hemisphere_samples_are_keyed_and_chunking_does_not_matter():
    scene = RayScene(polygons=square(1.0, 1.0)[None], bvh="bvh2")
    pts = np.zeros((10, 3))
    nrm = np.tile([0.1, 0.0, 1.0], (10, 1))
    d, v = scene.hemisphere_visibility(pts, nrm, 8, 16, seed=9)
    assert d.shape == (10, 128, 3) and d.dtype == np.float32 and v.shape == (10, 128)
    chunks = list(scene.iter_hemisphere_visibility(pts, nrm, 8, 16, seed=9, chunk=3))
    assert len(chunks) == 4
    np.testing.assert_array_equal(np.concatenate([c[1] for c in chunks]), d)
    np.testing.assert_array_equal(np.concatenate([c[2] for c in chunks]), v)
    # Unit, in the front hemisphere; other seeds jitter differently.
    n = nrm[0] / np.linalg.norm(nrm[0])
    assert np.all(d @ n > -1e-6)
    np.testing.assert_allclose(np.linalg.norm(d, axis=2), 1, atol=1e-6)
    d2, _ = scene.hemisphere_visibility(pts, nrm, 8, 16, seed=10)
    assert not np.array_equal(d, d2)


def test_layouts_agree():
    rng = np.random.default_rng(2)
    tris = rng.uniform(-1, 1, (500, 3, 3))
    o = rng.uniform(-2, 2, (2000, 3))
    d = rng.normal(size=(2000, 3))
    a = RayScene(triangles=tris, bvh="cwbvh").closest_hit(o, d)
    b = RayScene(triangles=tris, bvh="bvh2").closest_hit(o, d)
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.id, b.id)


def test_bad_input_is_refused():
    with pytest.raises(pp.GeometryError, match="triangle 0: has zero area"):
        RayScene(triangles=[[[0, 0, 0], [1, 0, 0], [2, 0, 0]]])
    with pytest.raises(pp.GeometryError, match="polygon 1: has a non-finite"):
        RayScene(polygons=np.stack([square(1, 1), np.full((4, 3), np.nan)]))
    with pytest.raises(pp.GeometryError, match="cone 0"):
        RayScene(cones=[[0, 0, 0, 0, 0, 1, 1.0, 0.0, 0.0]])
    with pytest.raises(pp.ParameterError, match="triangles"):
        RayScene(triangles=np.zeros((2, 4, 3)))
    with pytest.raises(pp.ParameterError, match="bvh"):
        RayScene(bvh="kd")
    with pytest.raises(pp.ParameterError, match="triangle_kind"):
        RayScene(triangles=[[[0, 0, 0], [1, 0, 0], [0, 1, 0]]], triangle_kind="rock")
    scene = RayScene(polygons=square(1, 1)[None])
    with pytest.raises(pp.ParameterError, match="directions: entry 0"):
        scene.occluded([[0, 0, 0]], [[0, 0, 0]])
    with pytest.raises(pp.ParameterError, match="t_max"):
        scene.occluded([[0, 0, 0]], [[0, 0, 1]], t_min=1.0, t_max=0.5)
    with pytest.raises(pp.ParameterError, match="n_theta"):
        scene.hemisphere_visibility([[0, 0, 0]], [[0, 0, 1]], n_theta=0)
    with pytest.raises(pp.ParameterError, match="ignore_id"):
        scene.occluded([[0, 0, 0]], [[0, 0, 1]], ignore_id=[1, 2])
    with pytest.raises(pp.ParameterError, match="directions: must have 1 rows"):
        scene.occluded([[0, 0, 0]], [[0, 0, 1], [0, 0, 1]])
    with pytest.raises(pp.ParameterError, match="ignore_kind"):
        scene.occluded([[0, 0, 0]], [[0, 0, 1]], ignore_id=0, ignore_kind="rock")
    with pytest.raises(pp.ParameterError, match="leaves"):
        scene.sunlit_fraction(np.zeros((2, 3, 3)), [0, 0, 1])
    # An empty scene hides nothing.
    assert not RayScene().occluded([[0, 0, 0]], [[0, 0, 1]])[0]


@pytest.mark.parametrize("bvh", ["cwbvh", "bvh2"])
def test_geometry_past_the_f32_boxes_is_refused(bvh):
    # Coordinates past f32's range (a plant in the wrong units) made infinite
    # boxes, and the CWBVH build panicked on them (PanicException in Python).
    with pytest.raises(pp.GeometryError, match=r"cone 0: reaches 1e\+?39 m .*past 1e\+?30 m"):
        RayScene(cones=[[0, 0, 0, 0, 0, 1, 1e39, 0.1, 0.1]], bvh=bvh)
    with pytest.raises(pp.GeometryError, match="polygon 0: reaches"):
        RayScene(polygons=square(1, 1)[None] * 1e39, bvh=bvh)


def test_a_sky_radiance_that_is_not_a_luminance_is_refused():
    # An illuminance is the cosine-weighted integral of a luminance, which is
    # finite and >= 0 [cd/m^2] in every direction: a callable returning NaN,
    # negative values or the wrong shape gave NaN, negative lux, a silent
    # broadcast or a bare numpy TypeError. A valid one still integrates to
    # pi L exactly on an open receiver (uniform sky).
    scene = RayScene(polygons=square(1.0, 1.0, cx=50.0)[None])
    p, up = [[0.0, 0, 0]], [[0.0, 0, 1]]
    for bad, what in [
        (lambda d: np.full(len(d), np.nan), "finite"),
        (lambda d: -np.ones(len(d)), ">= 0"),
        (lambda d: d, r"\(16,\) luminances"),
        (lambda d: 1000.0, r"\(16,\) luminances"),
    ]:
        with pytest.raises(pp.ParameterError, match=f"radiance: .*{what}"):
            scene.sky_illuminance(p, up, bad, 4, 4)
    e = scene.sky_illuminance(p, up, lambda d: np.full(len(d), 1000.0), 4, 4)
    assert e[0] == pytest.approx(np.pi * 1000.0, rel=1e-12)


def test_jitter_keys_and_caps_are_checked():
    # Negative or fractional keys wrapped or truncated silently into other
    # receivers' streams; caps of the wrong length raised numpy's broadcast error.
    scene = RayScene(polygons=square(1, 1)[None])
    for keys in (np.array([-1]), np.array([1.5]), [2**64]):
        with pytest.raises(pp.ParameterError, match="keys"):
            scene.hemisphere_visibility([[0, 0, 0]], [[0, 0, 1]], 2, 2, keys=keys)
    d, v = scene.hemisphere_visibility([[0, 0, 0]], [[0, 0, 1]], 2, 2, keys=[2**64 - 1])
    assert d.shape == (1, 4, 3) and v.shape == (1, 4)
    cone = [0, 0, 0, 0, 0, 1, 1.0, 0.1, 0.1]
    with pytest.raises(pp.ParameterError, match="caps"):
        RayScene(cones=[cone, cone], caps=[True, False, True])
    with pytest.raises(pp.ParameterError, match="caps"):
        RayScene(cones=[cone], caps="yes")
