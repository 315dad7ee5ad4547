"""The polar plane against analytic form factors (issue 3)."""

import numpy as np
import pytest

import polarplane as pp
from polarplane import _core

SQUARE_EXACT = 0.5541264  # coaxial square, half-width 1, unit height


def _square(cx=0.0, cy=0.0, h=1.0, half=1.0):
    return np.array(
        [
            [cx - half, cy - half, h],
            [cx + half, cy - half, h],
            [cx + half, cy + half, h],
            [cx - half, cy + half, h],
        ]
    )


def _disk(r, k=4096):
    a = np.linspace(0.0, 2 * np.pi, k, endpoint=False)
    return np.stack([r * np.cos(a), r * np.sin(a), np.ones(k)], axis=1)


def _disk_ff(r):
    return r**2 / (1 + r**2)


def test_rings_have_equal_form_factor():
    plane = pp.PolarPlane(32, 64)
    assert np.isinf(plane.ring_radii[-1])
    outer = np.append(_disk_ff(plane.ring_radii[:-1]), 1.0)
    assert np.allclose(np.diff(np.concatenate([[0.0], outer])), 1 / 32, atol=1e-14)
    inner = np.concatenate([[0.0], outer[:-1]])
    assert np.allclose(_disk_ff(plane.center_radii) - inner, 0.5 / 32, atol=1e-14)


def test_sector_directions_and_sector_of():
    plane = pp.PolarPlane(8, 12)
    d = plane.sector_directions
    assert d.shape == (96, 3)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
    ring, sector = plane.sector_of(d)
    assert np.array_equal(ring * 12 + sector, np.arange(96))
    # Angle convention: sector 0 starts at local +x and grows towards +y.
    ring, sector = plane.sector_of([[1.0, 0.01, 1.0], [0.01, 1.0, 1.0], [1.0, 0.0, -1.0]])
    assert sector.tolist() == [0, 2, -1] and ring[2] == -1


def test_whole_plane_sums_to_one():
    plane = pp.PolarPlane(32, 64)
    big = _square(half=1e6)
    assert plane.form_factor(big) == 1.0
    assert pp.polygon_form_factor(big) == pytest.approx(1.0, abs=1e-6)


def test_coaxial_square():
    assert pp.polygon_form_factor(_square()) == pytest.approx(SQUARE_EXACT, abs=1e-7)
    assert pp.PolarPlane(256, 512).form_factor(_square()) == pytest.approx(SQUARE_EXACT, abs=2e-3)


@pytest.mark.parametrize("scale", [1e-200, 1e-90, 1e-3, 1e3, 1e90, 1e200])
def test_the_length_unit_does_not_matter(scale):
    # Corner formula for a parallel rectangle a x b at height c over one corner,
    # X = a/c, Y = b/c: 1/(2 pi) (X/sqrt(1+X^2) atan(Y/sqrt(1+X^2)) + (X <-> Y)).
    x, y = 2.0, 0.5
    exact = (
        x / np.sqrt(1 + x * x) * np.arctan(y / np.sqrt(1 + x * x))
        + y / np.sqrt(1 + y * y) * np.arctan(x / np.sqrt(1 + y * y))
    ) / (2 * np.pi)
    rect = np.array([[0, 0, 1], [x, 0, 1], [x, y, 1], [0, y, 1]], dtype=float)
    plane = pp.PolarPlane(64, 128)
    assert pp.polygon_form_factor(rect * scale) == pytest.approx(exact, abs=1e-12)
    assert plane.form_factor(rect * scale) == plane.form_factor(rect)
    assert plane.form_factor(rect) == pytest.approx(exact, abs=2e-3)


@pytest.mark.parametrize("r", [0.3, 1.0, 2.5])
def test_disk(r):
    assert pp.polygon_form_factor(_disk(r)) == pytest.approx(_disk_ff(r), rel=1e-5)
    assert abs(pp.PolarPlane(64, 128).form_factor(_disk(r)) - _disk_ff(r)) <= 1 / 64


def test_reversed_order_same_value():
    rng = np.random.default_rng(4)
    plane = pp.PolarPlane(32, 64)
    for _ in range(20):
        q = _square(*rng.uniform(-1, 1, 2), rng.uniform(0.2, 2), rng.uniform(0.1, 1))
        assert pp.polygon_form_factor(q) == pytest.approx(pp.polygon_form_factor(q[::-1]))
        assert plane.form_factor(q) == plane.form_factor(q[::-1])


def test_crossing_the_tangent_plane_against_monte_carlo():
    # A wall from below the tangent plane to above it; rays with cosine
    # weighting that hit the (unclipped) wall y = 1, |x| <= 1, -1 <= z <= 1.
    wall = np.array([[-1.0, 1.0, -1.0], [1.0, 1.0, -1.0], [1.0, 1.0, 1.0], [-1.0, 1.0, 1.0]])
    rng = np.random.default_rng(8)
    n = 400_000
    r = np.sqrt(rng.random(n))
    a = 2 * np.pi * rng.random(n)
    d = np.stack([r * np.cos(a), r * np.sin(a), np.sqrt(1 - r**2)], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = 1.0 / d[:, 1]
        hit = (d[:, 1] > 0) & (np.abs(d[:, 0] * t) <= 1) & (np.abs(d[:, 2] * t) <= 1)
    mc = hit.mean()
    exact = pp.polygon_form_factor(wall)
    assert exact == pytest.approx(mc, abs=4 * np.sqrt(mc * (1 - mc) / n))
    assert pp.PolarPlane(128, 256).form_factor(wall) == pytest.approx(exact, abs=5e-3)


def test_wrap_around_and_centre():
    plane = pp.PolarPlane(128, 256)
    for poly in (_square(2.0, 0.0, 1.0, 0.5), _square(0.2, 0.1, 1.0, 0.4)):
        assert plane.form_factor(poly) == pytest.approx(pp.polygon_form_factor(poly), abs=3e-3)


def test_cover_marks_and_counts():
    plane = pp.PolarPlane(16, 32)
    mask = np.zeros(16 * 32, dtype=bool)
    first = plane.cover(_square(0.5, 0.0, 1.0, 0.5), mask)
    assert first == mask.sum() > 0
    assert plane.cover(_square(0.5, 0.0, 1.0, 0.5), mask) == 0
    assert first / mask.size == plane.form_factor(_square(0.5, 0.0, 1.0, 0.5))


def test_error_shrinks_as_plane_refines():
    rng = np.random.default_rng(12)
    polys = [
        _square(*rng.uniform(-1.5, 1.5, 2), rng.uniform(0.5, 1.5), rng.uniform(0.1, 0.5))
        for _ in range(40)
    ]
    exact = np.array([pp.polygon_form_factor(p) for p in polys])
    errs = []
    for n, m in [(8, 16), (32, 64), (128, 256)]:
        plane = pp.PolarPlane(n, m)
        errs.append(np.mean(np.abs([plane.form_factor(p) for p in polys] - exact)))
    assert errs[0] > 2 * errs[1] > 4 * errs[2]


@pytest.mark.parametrize(
    ("rings", "sectors", "name"),
    [
        (0, 64, "rings"),
        (32, 0, "sectors"),
        (5000, 4, "rings"),
        (4096, 4096, "rings"),
        (2.0, 4, "rings"),
    ],
)
def test_bad_plane(rings, sectors, name):
    with pytest.raises(pp.ParameterError, match=name):
        pp.PolarPlane(rings, sectors)


@pytest.mark.parametrize(
    "polygon", [np.zeros((2, 3)), np.zeros((4, 2)), [[0, 0, 1], [1, 0, 1], [np.inf, 1, 1]]]
)
def test_bad_polygon(polygon):
    with pytest.raises(pp.ParameterError, match="polygon"):
        pp.polygon_form_factor(polygon)
    with pytest.raises(pp.ParameterError, match="polygon"):
        pp.PolarPlane(4, 4).form_factor(polygon)


@pytest.mark.parametrize(
    "normal", [(np.nan, 0.0, 1.0), (np.inf, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 2.0)]
)
def test_tangent_frames_refuse_what_is_not_a_unit_normal(normal):
    # The frame of (nan, 0, 1) came back NaN, of (inf, 0, 0) inf and NaN, and
    # of (0, 0, 0) or (0, 0, 2) the frame of +z, not orthonormal to them.
    normals = np.array([[0.0, 0.0, 1.0], normal])
    with pytest.raises(pp.ParameterError, match=r"^normals: row 1 is .* a finite unit vector"):
        _core.tangent_frames(normals)


def test_tangent_frames_take_rounded_unit_normals():
    # A normal rounded to float32 is still a unit normal: its frame is
    # orthonormal and right-handed about it (t x b = n).
    n = np.array([[1.0, 2.0, 3.0]], np.float32) / np.float32(np.sqrt(14.0))
    n = n.astype(np.float64)
    t, b = _core.tangent_frames(n)
    np.testing.assert_allclose([t @ t.T, b @ b.T, t @ b.T], [[[1]], [[1]], [[0]]], atol=1e-6)
    np.testing.assert_allclose(np.cross(t, b), n, atol=1e-6)


def _cosine_rays(n, seed):
    """n cosine-weighted unit directions about +z: the share of them that
    hit a surface is its form factor from the origin."""
    rng = np.random.default_rng(seed)
    r, a = np.sqrt(rng.random(n)), 2 * np.pi * rng.random(n)
    return np.stack([r * np.cos(a), r * np.sin(a), np.sqrt(1 - r**2)], axis=1)


def _hits_triangle(d, a, b, c):
    """Which rays from the origin along d (N, 3) cross triangle abc (Moller-Trumbore)."""
    e1, e2 = b - a, c - a
    p = np.cross(d, e2)
    det = p @ e1
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (p @ -a) / det  # origin - a = -a
        q = np.cross(-a, e1)
        v = (d @ q) / det
        t = (q @ e2) / det
    return (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)


def test_a_polygon_that_is_not_flat_is_refused():
    # A unit-height square of half-width 1 whose corners go up and down by
    # 0.5 in turn (a saddle: its best-fit plane z = 1 by symmetry, its size
    # sqrt(4) = 2, each vertex 25 % of it off) was taken silently: which
    # surface's form factor that is, is a guess.
    bent = _square()
    bent[:, 2] += [0.5, -0.5, 0.5, -0.5]
    want = r"^polygon: is not flat: vertex 0 lies 5\.000e-1 from its best-fit plane, more than 1 "
    with pytest.raises(pp.ParameterError, match=want + r"% of its size \(2\.000e0"):
        pp.polygon_form_factor(bent)
    with pytest.raises(pp.ParameterError, match=want):
        pp.PolarPlane(8, 16).form_factor(bent)
    with pytest.raises(pp.ParameterError, match=want):
        pp.PolarPlane(8, 16).cover(bent, np.zeros(8 * 16, bool))
    # The same in any length unit.
    with pytest.raises(pp.ParameterError, match=r"lies 5\.000e-201 from its best-fit plane"):
        pp.polygon_form_factor(bent * 1e-200)


def test_a_slightly_warped_polygon_gives_the_form_factor_of_the_surface_it_bounds():
    # The saddle's corners 0.018 up and down: 0.9 % of the size 2 off the
    # plane, under the 1 % limit. Lambert's value depends on the edges only,
    # so both triangulations give it, and so do rays against one of them.
    quad = _square()
    quad[:, 2] += [0.018, -0.018, 0.018, -0.018]
    a, b, c, d = quad
    value = pp.polygon_form_factor(quad)
    assert value == pytest.approx(
        pp.polygon_form_factor([a, b, c]) + pp.polygon_form_factor([a, c, d]), abs=1e-12
    )
    assert value == pytest.approx(
        pp.polygon_form_factor([a, b, d]) + pp.polygon_form_factor([b, c, d]), abs=1e-12
    )
    n = 400_000
    rays = _cosine_rays(n, 3)
    mc = (_hits_triangle(rays, a, b, c) | _hits_triangle(rays, a, c, d)).mean()
    assert value == pytest.approx(mc, abs=4 * np.sqrt(mc * (1 - mc) / n))


def test_flat_polygons_rounded_to_float32_are_taken():
    # A 5 cm square 10 m away, turned at random and rounded to float32: its
    # vertices lie up to 1e-6 m off its plane, far under 1 % of 5 cm.
    rng = np.random.default_rng(5)
    for _ in range(20):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        sq = _square(0.0, 0.0, 0.0, 0.025) @ q.T + rng.uniform(-7.0, 7.0, 3) + (0.0, 0.0, 8.0)
        rounded = sq.astype(np.float32).astype(np.float64)
        assert pp.polygon_form_factor(rounded) == pytest.approx(
            pp.polygon_form_factor(sq), rel=1e-4, abs=1e-12
        )
