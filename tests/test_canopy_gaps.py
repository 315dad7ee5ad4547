"""pp.gap_fraction: the exact masks under random canopies against Beer's law.

A slab of square leaves with centres uniform in its volume (a Boolean model)
hides a ray from below with the probability given by Beer's law in its exact
form, for leaves of any size: the leaves that meet a line through the slab
are those whose centres lie in an oblique prism of cross-section a |n . d|
and length H / cos(theta), so their number is Poisson (to 1e-5 for a fixed
count) with mean G(theta) LAI / cos(theta), where G(theta) is the mean of
|n . d| over the leaves' normals. The gap fraction of the ring at zenith
theta is therefore exp(-G(theta) LAI / cos(theta)), with G = 1/2 for
normals spread evenly over the sphere, cos(theta) for horizontal leaves and
(2 / pi) sin(theta) for vertical ones of random azimuth (Ross 1981;
docs/gaps.md). Nothing here comes from the masks'
own code: the geometry is drawn in numpy and the reference is the formula.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import pytest

import polarplane as pp
from polarplane.gaps import lai_weights

WIDTH = 12.0  # [m] the slab's side
DEPTH = 1.0  # [m] its thickness
BASE = 0.2  # [m] its lowest leaf centres above the points
SIDE = 0.05  # [m] the leaves' side
LAI = 1.5  # one-sided leaf area per ground area [-]
SPREAD = 2.5  # [m] the points' grid reaches +-SPREAD in x and y
SITE = pp.Site(39.28583, -0.26917)
GRID = np.linspace(-SPREAD, SPREAD, 5)
POINTS = np.array([(x, y, 0.0) for x in GRID for y in GRID])  # 25 points 1.25 m apart
RINGS, SECTORS = 32, 64


def g_function(kind: str, theta: np.ndarray) -> np.ndarray:
    """Ross's G(theta) [-]: the mean projection of unit leaf area on a plane
    across direction theta, for each leaf angle distribution."""
    if kind == "spherical":
        return np.full_like(theta, 0.5)
    if kind == "horizontal":
        return np.cos(theta)
    return 2.0 / np.pi * np.sin(theta)


def canopy(kind: str, seed: int, side: float = SIDE) -> pp.Plant:
    """A slab of LAI x WIDTH^2 / side^2 square leaves, centres uniform in it."""
    rng = np.random.default_rng(seed)
    n = round(LAI * WIDTH**2 / side**2)
    c = np.column_stack(
        [
            rng.uniform(-WIDTH / 2, WIDTH / 2, n),
            rng.uniform(-WIDTH / 2, WIDTH / 2, n),
            rng.uniform(BASE, BASE + DEPTH, n),
        ]
    )
    if kind == "spherical":
        normal = rng.normal(size=(n, 3))
    elif kind == "horizontal":
        normal = np.tile([0.0, 0.0, 1.0], (n, 1))
    else:
        a = rng.uniform(0.0, 2.0 * np.pi, n)
        normal = np.column_stack([np.cos(a), np.sin(a), np.zeros(n)])
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    u = np.cross(normal, rng.normal(size=(n, 3)))  # a random axis in the leaf's plane
    u /= np.linalg.norm(u, axis=1)[:, None]
    v = np.cross(normal, u)
    h = side / 2
    quads = np.stack(
        [c - h * u - h * v, c + h * u - h * v, c + h * u + h * v, c - h * u + h * v], 1
    )
    return pp.Plant.from_leaves(quads)


@functools.cache
def slab_gaps(
    kind: str, seeds: int = 4, rings: int = RINGS, sectors: int = SECTORS
) -> pp.GapFraction:
    """The gaps under ``seeds`` canopies of ``kind`` (seeds 0, 1, ...) from
    the 25 POINTS each, as one GapFraction of 25 ``seeds`` points (computed
    once)."""
    found = [
        pp.gap_fraction(canopy(kind, seed), POINTS, rings=rings, sectors=sectors)
        for seed in range(seeds)
    ]
    return pp.GapFraction(
        angle_deg=found[0].angle_deg,
        open=np.concatenate([f.open for f in found]),
        above_horizon=np.concatenate([f.above_horizon for f in found]),
        normals=np.concatenate([f.normals for f in found]),
        points=np.concatenate([f.points for f in found]),
    )


def crosses_the_depth(theta: np.ndarray) -> np.ndarray:
    """Rings at zenith ``theta`` [rad] whose rays from every point cross the
    slab's whole depth before leaving its side (from the points up to the
    slab's top, BASE + DEPTH above them): to 70.8 deg."""
    return SPREAD + (BASE + DEPTH) * np.tan(theta) < WIDTH / 2 - SIDE


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["spherical", "horizontal", "vertical"])
def test_gap_fraction_under_a_random_canopy_follows_beers_law(kind):
    gaps = slab_gaps(kind).gap
    theta = np.radians(slab_gaps(kind).angle_deg)
    inside = crosses_the_depth(theta)
    assert inside.sum() >= 24  # zenith angles 0-70 deg
    want = np.exp(-g_function(kind, theta) * LAI / np.cos(theta))[inside]
    got = gaps.mean(axis=0)[inside]
    # 100 points 1.25 m apart: their rays meet different leaves, so the
    # spread of their ring means gives each ring's standard error.
    se = gaps.std(axis=0, ddof=1)[inside] / np.sqrt(len(gaps))
    z = (got - want) / se
    assert np.abs(z).max() < 4.0, f"rings off by {np.round(z, 1)} standard errors"
    # No bias over the rings together either (each point's mean error over
    # the rings, so the rings' correlation through shared leaves is kept).
    each = (gaps[:, inside] - want).mean(axis=1)
    assert abs(each.mean()) < 4.0 * each.std(ddof=1) / np.sqrt(len(each))
    np.testing.assert_allclose(got, want, rtol=0.08)


# The effective LAI from the rings below 70 deg: every ring whose centre lies
# below it crosses the slab's whole depth (crosses_the_depth reaches 70.8
# deg), while past it rays leave through the slab's side and see too little
# foliage; 28 of the 32 rings.
LAI_MAX_DEG = 70.0


def miller_weights(theta_deg: np.ndarray, max_deg: float) -> np.ndarray:
    """Each ring's solid angle / 2 pi, cos(lo) - cos(hi) of its edges (ring
    k spans sin^2 in [k/n, (k+1)/n)), for the rings centred below
    ``max_deg``, normalised to sum 1: Miller's (1967) integral
    LAI = 2 int K(theta) sin(theta) dtheta truncated."""
    n = len(theta_deg)
    cos_edges = np.sqrt(1.0 - np.arange(n + 1) / n)
    w = np.where(theta_deg < max_deg, cos_edges[:-1] - cos_edges[1:], 0.0)
    return w / w.sum()


def expected_lai(kind: str, theta_deg: np.ndarray, max_deg: float) -> float:
    """The effective LAI a random canopy of true LAI gives in expectation:
    with K(theta) = G(theta) LAI, 2 sum_k w_k G(theta_k) LAI (Ross's G)."""
    w = miller_weights(theta_deg, max_deg)
    return float(2.0 * (w * g_function(kind, np.radians(theta_deg))).sum() * LAI)


@pytest.mark.slow
def test_effective_lai_of_a_random_canopy_of_spherical_leaves_is_its_lai():
    gf = slab_gaps("spherical")
    used = gf.angle_deg < LAI_MAX_DEG
    assert used.sum() == 28 and crosses_the_depth(np.radians(gf.angle_deg[used])).all()
    each = gf.effective_lai(LAI_MAX_DEG)
    pooled = gf.effective_lai(LAI_MAX_DEG, pooled=True)
    assert each.shape == (100,) and isinstance(pooled, float)
    # The points' LAI spread by 0.067 (measured): their mean's standard
    # error, and (to first order in the gaps) the pooled value's.
    se = each.std(ddof=1) / np.sqrt(len(each))
    assert 0.003 < se < 0.015
    # Log of the mean over the 100 points: the true LAI (G = 1/2 at every
    # angle, so truncation costs nothing). Measured 1.4996, 0.05 s.e. off.
    assert abs(pooled - LAI) < 4.0 * se, (pooled, se)
    # A reference 3 % off fails (by 6-7 standard errors).
    for wrong in (0.97 * LAI, 1.03 * LAI):
        assert abs(pooled - wrong) > 4.0 * se
    # The mean of the points' own logs lies above: -ln of a ring's sampled
    # gap is biased up by var / (2 P^2) about Beer's P (Jensen; the rays of
    # one ring at one point meet few leaves near the zenith). Measured
    # 1.5310, the prediction from the rings' spread 1.5299, and 4.6
    # standard errors above the true LAI, so the bias is real.
    theta = np.radians(gf.angle_deg)
    beer = np.exp(-0.5 * LAI / np.cos(theta))
    w = miller_weights(gf.angle_deg, LAI_MAX_DEG)
    jensen = 2.0 * (w * np.cos(theta) * gf.gap.var(axis=0, ddof=1) / (2.0 * beer**2)).sum()
    assert jensen > 3.0 * se
    assert abs(each.mean() - (LAI + jensen)) < 4.0 * se, (each.mean(), LAI + jensen, se)
    # To 90 deg the rings past the slab's side see too little foliage
    # (1.347: the slab is finite).
    assert gf.effective_lai(90.0, pooled=True) < LAI - 4.0 * se


@pytest.mark.slow
def test_every_view_cap_of_a_random_canopy_reads_its_lai():
    # A random slab has no preferred azimuth: each quarter of the view (the
    # LAI-2200's 90 deg view cap) reads the true LAI, with the noise of a
    # quarter of the rays; a reference 10 % off fails.
    # Pooled (a point's 16 rays per ring in a quarter saturate near the
    # horizon); its standard error from ten groups of ten points.
    gf = slab_gaps("spherical")
    groups = np.arange(len(gf.points)) % 10
    for azimuth in (0.0, 90.0, 180.0, 270.0):
        cap = (azimuth, 90.0)
        pooled = gf.effective_lai(LAI_MAX_DEG, pooled=True, view_cap=cap)
        parts = [
            dataclasses.replace(
                gf,
                open=gf.open[groups == g],
                above_horizon=gf.above_horizon[groups == g],
                normals=gf.normals[groups == g],
                points=gf.points[groups == g],
            ).effective_lai(LAI_MAX_DEG, pooled=True, view_cap=cap)
            for g in range(10)
        ]
        se = np.std(parts, ddof=1) / np.sqrt(10)
        assert 0.005 < se < 0.05
        assert abs(pooled - LAI) < 4.0 * se, (azimuth, pooled, se)
        assert abs(pooled - 1.1 * LAI) > 4.0 * se
    # The whole circle is no cap at all.
    np.testing.assert_array_equal(
        gf.effective_lai(LAI_MAX_DEG, view_cap=(123.0, 360.0)), gf.effective_lai(LAI_MAX_DEG)
    )


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "bias"), [("horizontal", 0.354), ("vertical", -0.134)])
def test_effective_lai_of_flat_and_upright_leaves_carries_the_truncation_bias(kind, bias):
    # To 90 deg Miller's integral holds for any leaf angle distribution
    # (int G sin = 1/2); truncated at 70 deg horizontal leaves (G = cos)
    # read too much and vertical ones (G = 2/pi sin) too little, by the
    # bias 2 sum w_k G(theta_k) - 1 of the rings used: +35.4 % and -13.4 %
    # at 32 rings (+34.2 % and -12.9 % in the limit of fine rings).
    gf = slab_gaps(kind)
    want = expected_lai(kind, gf.angle_deg, LAI_MAX_DEG)
    assert want / LAI - 1 == pytest.approx(bias, abs=5e-4)
    pooled = gf.effective_lai(LAI_MAX_DEG, pooled=True)
    with pytest.warns(UserWarning, match="1 ring.* at 1 of 100 points"):  # one ray-poor ring
        each = gf.effective_lai(LAI_MAX_DEG)
    se = each.std(ddof=1) / np.sqrt(len(each))
    # Measured: 2.0314 against 2.0308 (horizontal), 1.2985 against 1.2984.
    assert abs(pooled - want) < 4.0 * se, (pooled, want, se)
    assert abs(pooled - LAI) > 10.0 * se  # the bias is seen, far past the noise
    # Rings weighted otherwise, e.g. each by its form factor 1/n (the sky
    # view factor's weights), would miss: 2.185 and 1.192.
    theta = np.radians(gf.angle_deg[gf.angle_deg < LAI_MAX_DEG])
    equal = 2.0 * g_function(kind, theta).mean() * LAI
    assert abs(pooled - equal) > 4.0 * se


def up_gaps(theta_deg: np.ndarray, open_: np.ndarray) -> pp.GapFraction:
    """A GapFraction of points at the origin looking up, its rays ``open_``
    (P, n, m) on rings centred at ``theta_deg``."""
    p = len(open_)
    up = np.tile([0.0, 0.0, 1.0], (p, 1))
    return pp.GapFraction(theta_deg, open_, np.ones_like(open_), up, np.zeros((p, 3)))


def test_effective_lai_inverts_beers_law_ring_by_ring():
    # Each ring's gap set to Beer's exp(-G LAI / cos), to 1/65536: the LAI
    # comes back as the rings' quadrature expects, for spherical leaves at
    # any truncation, and to 90 deg for horizontal ones too (0.7 % high at
    # 64 rings: the quadrature, not the physics). Vertical leaves shut the
    # rings near the horizon (gap 1e-7), so they stop at 75 deg.
    n, m = 64, 65536
    theta_deg = np.degrees(np.arcsin(np.sqrt((np.arange(n) + 0.5) / n)))
    theta = np.radians(theta_deg)
    for kind, angles in (
        ("spherical", (30.0, 75.0, 90.0)),
        ("horizontal", (30.0, 75.0, 90.0)),
        ("vertical", (30.0, 75.0)),
    ):
        share = np.exp(-g_function(kind, theta) * LAI / np.cos(theta))
        gf = up_gaps(theta_deg, (np.arange(m) < np.round(share * m)[:, None])[None])
        for a in angles:
            got = gf.effective_lai(a)[0]
            assert got == pytest.approx(expected_lai(kind, theta_deg, a), rel=1e-3), (kind, a)
            if kind == "spherical":
                assert got == pytest.approx(LAI, rel=1e-3)
        assert gf.effective_lai(angles[-1], pooled=True) == gf.effective_lai(angles[-1])[0]
    assert expected_lai("horizontal", theta_deg, 90.0) == pytest.approx(1.007 * LAI, abs=1e-3)
    np.testing.assert_allclose(lai_weights(n, 75.0), miller_weights(theta_deg, 75.0), atol=1e-15)


def test_effective_lai_refuses_what_it_cannot_read():
    n, m = 8, 16
    theta_deg = np.degrees(np.arcsin(np.sqrt((np.arange(n) + 0.5) / n)))
    wide_open = up_gaps(theta_deg, np.ones((1, n, m), bool))
    # Looking up only: within 1 deg of +z.
    for tilt, up in ((0.9, True), (1.1, False), (180.0, False)):
        a = np.radians(tilt)
        gf = pp.GapFraction(
            theta_deg, wide_open.open, wide_open.above_horizon,
            np.array([[np.sin(a), 0.0, np.cos(a)]]), np.zeros((1, 3)),
        )  # fmt: skip
        assert gf.looking_up[0] == up
        if up:
            assert gf.effective_lai()[0] == 0.0
        else:
            with pytest.raises(pp.ParameterError, match=r"looking up \(normal within 1 deg"):
                gf.effective_lai(pooled=True)
    for bad in (0.0, 90.5, -10.0, np.nan, "75", True, None):
        with pytest.raises(
            pp.ParameterError, match=r"max_angle_deg: must be a number in \(0, 90\]"
        ):
            wide_open.effective_lai(bad)
    assert wide_open.effective_lai(90.0)[0] == 0.0
    # A coarse plane: one ring, centred at 45 deg.
    one = up_gaps(np.array([45.0]), np.ones((1, 1, 4), bool))
    assert one.effective_lai(50.0)[0] == 0.0
    with pytest.raises(pp.ParameterError, match=r"no ring of a 1-ring plane .* below 40 deg"):
        one.effective_lai(40.0)
    # Saturation: no open ray in a ring used. Its gap is taken as half a
    # ray, 0.5 / m (of the 2 m rays of both points when pooled), with a warning.
    assert (theta_deg < 70).sum() == 7
    shut = np.ones((2, n, m), bool)
    shut[0, :7] = False  # point 0: the 7 rings below 70 deg all shut
    shut[1, :2] = False
    shut[1, 2:7, : m // 2] = False
    gf = up_gaps(theta_deg, shut)
    w = miller_weights(theta_deg, 70.0)
    cos = np.cos(np.radians(theta_deg))
    with pytest.warns(
        UserWarning,
        match=r"9 ring\(s\) below 70 deg at 2 of 2 points .* among their 16;.*lower bound",
    ):
        each = gf.effective_lai(70.0)
    k = 2 * w * cos
    want = [k.sum() * np.log(2 * m), k[:2].sum() * np.log(2 * m) + k[2:].sum() * np.log(2)]
    np.testing.assert_allclose(each, want)
    with pytest.warns(
        UserWarning, match="2 of 7 rings below 70 deg have no open ray among the 32 of all points"
    ):
        pooled = gf.effective_lai(70.0, pooled=True)
    gap = np.where(np.arange(n) < 2, 0.5 / (2 * m), np.where(np.arange(n) < 7, 0.25, 1.0))
    assert pooled == pytest.approx((k * -np.log(gap)).sum())


def test_effective_lai_under_an_opaque_roof_warns_it_is_a_lower_bound():
    # A 10 m square 1 m over the point hides every ray to 78.7 deg: the 15
    # rings below 75 deg of a 16-ring plane read half a ray of their 32.
    roof = np.array([[[-5.0, -5.0, 1.0], [5.0, -5.0, 1.0], [5.0, 5.0, 1.0], [-5.0, 5.0, 1.0]]])
    gf = pp.gap_fraction(pp.Plant.from_leaves(roof), [0.0, 0.0, 0.0], rings=16, sectors=32)
    assert not gf.open[0, gf.angle_deg < 78].any()
    with pytest.warns(
        UserWarning,
        match=r"15 ring\(s\) below 75 deg at 1 of 1 points .* among their 32;.*lower bound",
    ):
        lai = gf.effective_lai()
    cos = np.cos(np.radians(gf.angle_deg))
    assert lai[0] == pytest.approx(
        2 * np.log(64) * (miller_weights(gf.angle_deg, 75.0) * cos).sum()
    )


def beer_rings(lai: float, theta: np.ndarray, m: int) -> np.ndarray:
    """(n, m) open rays of rings at zenith ``theta`` [rad] under spherical
    leaves of ``lai``: Beer's gap exp(-LAI / (2 cos)), to 1/m, as one run."""
    share = np.exp(-0.5 * lai / np.cos(theta))
    return np.arange(m) < np.round(share * m)[:, None]


def test_clumping_index_of_two_patches_is_lang_and_xiangs():
    # Two views, one under spherical leaves of LAI 0.5, one under LAI 3 (Beer
    # gaps to 1/65536): the log of the mean gap over the mean of the logs,
    # ring by ring, and the effective LAI over the views' mean LAI overall.
    n, m = 64, 65536
    theta_deg = np.degrees(np.arcsin(np.sqrt((np.arange(n) + 0.5) / n)))
    theta = np.radians(theta_deg)
    ga, gb = (np.exp(-0.5 * lai / np.cos(theta)) for lai in (0.5, 3.0))
    two = up_gaps(theta_deg, np.stack([beer_rings(0.5, theta, m), beer_rings(3.0, theta, m)]))
    ring = two.clumping_index(45.0, by_ring=True)
    used = theta_deg < 45.0
    want = np.log((ga + gb) / 2) / ((np.log(ga) + np.log(gb)) / 2)
    np.testing.assert_allclose(ring[used], want[used], rtol=1e-4)
    assert np.isnan(ring[~used]).all()
    w = miller_weights(theta_deg, 45.0)
    effective = 2.0 * (-np.log((ga + gb) / 2) * np.cos(theta)) @ w
    omega = two.clumping_index(45.0)
    assert omega == pytest.approx(effective / 1.75, rel=1e-4)
    assert omega == pytest.approx(0.757, abs=1e-3)
    corrected = two.effective_lai(45.0, pooled=True) / omega
    assert corrected == pytest.approx(1.75, rel=1e-4)  # the two views' mean LAI
    # The same two halves in one view's azimuths: two segments find them,
    # one segment (the whole ring) cannot.
    halves = np.concatenate([beer_rings(0.5, theta, m // 2), beer_rings(3.0, theta, m // 2)], 1)
    one = up_gaps(theta_deg, halves[None])
    assert one.clumping_index(45.0, segments=2) == pytest.approx(omega, rel=1e-4)
    assert one.clumping_index(45.0) == 1.0
    # A view cap across sector 0 (east): its segments run round the cap from
    # its first sector, not in the sectors' order. The cap of 180 deg centred
    # on compass 45 deg holds sectors 7m/8 .. m-1 and 0 .. 3m/8-1; its first
    # quarter-ring segment (7m/8 .. m/8, across sector 0) gets LAI 0.5, its
    # second LAI 3: in the sectors' order each would hold some of both.
    capped = np.zeros((n, m), bool)
    capped[:, np.r_[7 * m // 8 : m, 0 : m // 8]] = beer_rings(0.5, theta, m // 4)
    capped[:, m // 8 : 3 * m // 8] = beer_rings(3.0, theta, m // 4)
    cap = up_gaps(theta_deg, capped[None]).clumping_index(45.0, segments=2, view_cap=(45.0, 180.0))
    assert cap == pytest.approx(omega, rel=1e-4)
    # Random foliage, the same gap in every segment: 1; no foliage: NaN.
    same = up_gaps(theta_deg, np.stack([np.tile(beer_rings(1.5, theta, m // 4), 4)] * 3))
    assert same.clumping_index(segments=4) == pytest.approx(1.0, abs=1e-12)
    assert np.isnan(up_gaps(theta_deg, np.ones((2, n, 16), bool)).clumping_index())


def test_clumping_index_refuses_what_it_cannot_read():
    n, m = 8, 16
    theta_deg = np.degrees(np.arcsin(np.sqrt((np.arange(n) + 0.5) / n)))
    gf = up_gaps(theta_deg, np.ones((2, n, m), bool))
    for bad in (3, 0, -2, 2.5, "4", True):
        with pytest.raises(pp.ParameterError, match=r"segments"):
            gf.clumping_index(segments=bad)
    with pytest.raises(pp.ParameterError, match=r"max_angle_deg"):
        gf.clumping_index(95.0)
    tilted = dataclasses.replace(gf, normals=np.tile([0.0, 0.1, 1.0], (2, 1)) / np.sqrt(1.01))
    with pytest.raises(pp.ParameterError, match=r"clumping index needs points looking up"):
        tilted.clumping_index()
    # A shut segment counts as half a ray, with a warning.
    shut = gf.open.copy()
    shut[0, :, : m // 2] = False
    with pytest.warns(UserWarning, match=r"7 of 28 segment rings below 70 deg .* among their 8"):
        omega = up_gaps(theta_deg, shut).clumping_index(70.0, segments=2)
    assert 0.0 < omega < 1.0
    # A view shut everywhere shows no clumping: 1 in every ring, not more.
    dark = up_gaps(theta_deg, np.zeros((3, n, m), bool))
    with pytest.warns(UserWarning, match=r"no open ray"):
        ring = dark.clumping_index(70.0, segments=2, by_ring=True)
    np.testing.assert_array_equal(ring[theta_deg < 70.0], 1.0)
    with pytest.warns(UserWarning, match=r"no open ray"):
        assert dark.clumping_index(70.0) == 1.0


def binomial_log_gap(gap: np.ndarray, rays: int) -> np.ndarray:
    """E[-ln max(k, 1/2) / rays] for k ~ Binomial(rays, gap): the contact of
    a ring sampled by ``rays`` independent rays (half a ray when none is
    open, as clumping_index takes it), per ring of Beer's ``gap``."""
    k = np.arange(rays + 1)
    comb = np.array([math.comb(rays, int(i)) for i in k], dtype=float)
    g = gap[:, None]
    pmf = comb * g**k * (1.0 - g) ** (rays - k)
    return (pmf * -np.log(np.maximum(k, 0.5) / rays)).sum(axis=1)


def patchy_canopy(seed: int, west: float, east: float) -> pp.Plant:
    """The slab of spherical leaves with LAI ``west`` for x < 0 and ``east`` for x > 0."""
    rng = np.random.default_rng(seed)
    parts = []
    for lai, x0 in ((west, -WIDTH / 2), (east, 0.0)):
        n = round(lai * WIDTH / 2 * WIDTH / SIDE**2)
        c = np.column_stack(
            [
                rng.uniform(x0, x0 + WIDTH / 2, n),
                rng.uniform(-WIDTH / 2, WIDTH / 2, n),
                rng.uniform(BASE, BASE + DEPTH, n),
            ]
        )
        normal = rng.normal(size=(n, 3))
        normal /= np.linalg.norm(normal, axis=1)[:, None]
        u = np.cross(normal, rng.normal(size=(n, 3)))
        u /= np.linalg.norm(u, axis=1)[:, None]
        v = np.cross(normal, u)
        h = SIDE / 2
        parts.append(
            np.stack(
                [c - h * u - h * v, c + h * u - h * v, c + h * u + h * v, c - h * u + h * v], 1
            )
        )
    return pp.Plant.from_leaves(np.concatenate(parts))


@pytest.mark.slow
def test_clumping_index_under_a_patchy_canopy_and_a_random_one():
    # Under a slab whose west half holds LAI 0.5 and east half LAI 3 (Beer
    # gaps known exactly in each), points 1.5-4.5 m either side of the seam
    # read each half alone to 45 deg (their rays cross at most 1.2 m sideways
    # through the slab). Lang & Xiang's index is then the two halves'
    # log-average, 0.757, less the bias of each view's few rays: the log of
    # a ring's gap sampled by its 64 rays, taken as binomial (their
    # correlation through shared leaves adds a little more).
    xs = (-4.5, -3.5, -2.5, -1.5, 1.5, 2.5, 3.5, 4.5)
    points = np.array([(x, y, 0.0) for x in xs for y in np.linspace(-2.5, 2.5, 5)])
    found = [
        pp.gap_fraction(patchy_canopy(seed, 0.5, 3.0), points, rings=RINGS, sectors=SECTORS)
        for seed in range(2)
    ]
    gf = pp.GapFraction(
        found[0].angle_deg,
        np.concatenate([f.open for f in found]),
        np.concatenate([f.above_horizon for f in found]),
        np.concatenate([f.normals for f in found]),
        np.concatenate([f.points for f in found]),
    )
    theta = np.radians(gf.angle_deg)
    ga, gb = (np.exp(-0.5 * lai / np.cos(theta)) for lai in (0.5, 3.0))
    w = miller_weights(gf.angle_deg, 45.0)
    cos = np.cos(theta)
    effective = 2.0 * (-np.log((ga + gb) / 2) * cos) @ w
    sampled = 2.0 * ((binomial_log_gap(ga, SECTORS) + binomial_log_gap(gb, SECTORS)) / 2 * cos) @ w
    assert effective / 1.75 == pytest.approx(0.757, abs=1e-3)
    want = effective / sampled
    assert want == pytest.approx(0.741, abs=5e-4)  # docs/gaps.md's figure
    omega = gf.clumping_index(45.0)
    assert omega == pytest.approx(want, abs=0.02), (omega, want)
    assert gf.effective_lai(45.0, pooled=True) == pytest.approx(effective, rel=0.03)
    # A random canopy (the spherical slab above, LAI 1.5) reads 1 less the
    # same sampling bias: 0.984 by the binomial, 0.979 measured.
    random = slab_gaps("spherical")
    g = np.exp(-0.5 * LAI / np.cos(np.radians(random.angle_deg)))
    w70 = miller_weights(random.angle_deg, LAI_MAX_DEG)
    c70 = np.cos(np.radians(random.angle_deg))
    expected = (-np.log(g) * c70 @ w70) / (binomial_log_gap(g, SECTORS) * c70 @ w70)
    assert expected == pytest.approx(0.984, abs=5e-4)  # docs/gaps.md's figure
    assert random.clumping_index(LAI_MAX_DEG) == pytest.approx(expected, abs=0.01)
    assert omega < random.clumping_index(LAI_MAX_DEG) - 0.2


def path_in_slab(points: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """(P, D) length [m] of each ray from ``points`` along ``directions``
    inside the box of the leaf centres: Beer's law's path through the slab,
    also for rays that leave it through a side."""
    lo = np.array([-WIDTH / 2, -WIDTH / 2, BASE])
    hi = np.array([WIDTH / 2, WIDTH / 2, BASE + DEPTH])
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (lo - points[:, None, :]) / directions[None, :, :]
        t1 = (hi - points[:, None, :]) / directions[None, :, :]
    parallel = np.isnan(t0)  # along a face of the box: never inside it
    enter = np.where(parallel, -np.inf, np.minimum(t0, t1)).max(axis=2)
    leave = np.where(parallel, np.inf, np.maximum(t0, t1)).min(axis=2)
    return np.maximum(leave - np.maximum(enter, 0.0), 0.0)


def cosine_grid(n: int, m: int) -> np.ndarray:
    """(n m, 3) unit directions of equal share of the cosine-weighted
    hemisphere round +z: cells uniform in sin^2(theta) and in phi, centres."""
    s2 = (np.arange(n) + 0.5) / n
    phi = (np.arange(m) + 0.5) * 2 * np.pi / m
    st, ct = np.sqrt(s2)[:, None], np.sqrt(1 - s2)[:, None]
    z = np.broadcast_to(ct, (n, m))
    return np.stack([st * np.cos(phi), st * np.sin(phi), z], axis=-1).reshape(-1, 3)


def leaf_sky_view_expected(centers: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(L,) expected front sky view factor [-] of leaves of the canopy itself:
    by Slivnyak's theorem the other leaves of a Poisson canopy seen from one
    of its leaves are the same Poisson canopy, so each direction above the
    horizon on the front side is open with Beer's probability along its path
    to the slab's top or side; integrated over a 48 x 96 cosine-weighted grid."""
    local = cosine_grid(48, 96)
    out = np.empty(len(centers))
    for i, (c, n) in enumerate(zip(centers, normals, strict=True)):
        a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        a /= np.linalg.norm(a)
        d = local @ np.array([a, np.cross(n, a), n])
        sky = d[d[:, 2] > 0]
        gap = np.exp(-0.5 * LAI / DEPTH * path_in_slab(c[None], sky)[0])
        out[i] = gap.sum() / len(local)
    return out


@pytest.mark.slow
def test_a_random_canopy_lit_whole_follows_beers_law():
    # The whole pipeline (masks, daylight coefficients, dome, calibrated sky;
    # shadow rays for the sun) under and inside spherical canopies of 10 cm
    # leaves, against Beer's law with each ray's path through the slab: the
    # sunlit share of the ground, its sky illuminance against the sky model
    # integrated over a fine grid with the probability of a gap, and the
    # leaves' own sky view factors, depth by depth.
    ground = pp.Ground(extent=10.0, resolution=0.2, perturbation=0.0)
    v = ground.vertices
    hours = [8.0, 12.0, 16.0]
    sun_share, sky_ratio, leaf_diff = [], [], []
    for seed in range(3):
        with pytest.warns(UserWarning, match="past the ground"):
            scene = pp.Scene(SITE, canopy("spherical", seed, 0.1), 175, hours, ground=ground)
        light = pp.illuminate(scene, rings=32, sectors=64, back_faces=False)
        cos = scene.sun_directions[:, 2]
        lit = light.ground_sun_illuminance / (light.sun_normal_illuminance * cos)
        assert np.isin(np.round(lit, 9), [0.0, 1.0]).all()  # one shadow ray per vertex
        sun_share.append(lit.mean(axis=0))
        sky_ratio.append(light.ground_sky_xyz[..., 1].mean(axis=0))
        plant = scene.plant
        some = np.random.default_rng(seed).choice(len(plant), 1500, replace=False)
        expected = leaf_sky_view_expected(plant.leaf_centers[some], plant.leaf_normals[some])
        leaf_diff.append(
            np.column_stack(
                [plant.leaf_centers[some, 2], light.sky_view_factor[some] - expected, expected]
            )
        )
    # The references, from the formulas alone.
    sun_want = [
        np.exp(-0.5 * LAI / DEPTH * path_in_slab(v, scene.sun_directions[h : h + 1])).mean()
        for h in range(len(hours))
    ]
    d = cosine_grid(96, 192)
    some = v[np.random.default_rng(0).choice(len(v), 400, replace=False)]
    gap = np.exp(-0.5 * LAI / DEPTH * path_in_slab(some, d)).mean(axis=0)
    sky_want = [np.pi / len(d) * (sky.luminance(d) * gap).sum() for sky in scene.skies]
    ratio = np.array(sky_ratio) / np.array(sky_want)
    # Measured: the three canopies' mean sunlit share within 0.010 of Beer's
    # law, sky illuminance 0.987-1.002 of the reference canopy by canopy (the
    # canopies' own spread).
    np.testing.assert_allclose(np.mean(sun_share, axis=0), sun_want, atol=0.025)
    assert np.abs(ratio.mean(axis=0) - 1).max() < 0.015, ratio
    assert np.abs(ratio - 1).max() < 0.03, ratio
    # The leaves: the mean difference from the expected view factor within
    # 4 of its standard errors, over all and in each fifth of the depth.
    z, diff, expected = np.concatenate(leaf_diff).T
    for part in [np.ones(len(z), bool)] + [
        (z >= BASE + k * DEPTH / 5) & (z < BASE + (k + 1) * DEPTH / 5) for k in range(5)
    ]:
        se = diff[part].std(ddof=1) / np.sqrt(part.sum())
        assert abs(diff[part].mean()) < 4 * se, (diff[part].mean(), se)
    assert 0.15 < expected.mean() < 0.35 and abs(diff.mean()) < 0.01 * expected.mean()


def test_gap_fraction_of_one_leaf_is_its_solid_angle_in_sectors():
    # One horizontal square 1 m above a point, seen straight up: its
    # sector-centre rays are the covered ones a numpy ray test finds.
    half = 0.3
    leaf = np.array(
        [[[-half, -half, 1.0], [half, -half, 1.0], [half, half, 1.0], [-half, half, 1.0]]]
    )
    plant = pp.Plant.from_leaves(leaf)
    gf = pp.gap_fraction(plant, [0.0, 0.0, 0.0], rings=16, sectors=32)
    d = pp.PolarPlane(16, 32).sector_directions.reshape(16, 32, 3)
    t = 1.0 / d[..., 2]
    hit = (np.abs(d[..., 0] * t) < half) & (np.abs(d[..., 1] * t) < half)
    np.testing.assert_array_equal(gf.open[0], ~hit)
    assert 0 < hit.sum() < hit.size
    np.testing.assert_allclose(gf.sky_view_factor, 1.0 - hit.mean())
    # Seen from a point looking down the leaf hides nothing.
    down = pp.gap_fraction(plant, [0.0, 0.0, 0.0], (0.0, 0.0, -1.0), rings=16, sectors=32)
    assert down.open.all()


def test_sky_view_factor_counts_the_sky_above_the_horizon_only():
    # Nothing in the way: looking up sees the whole sky, a vertical normal
    # half of it (as pp.illuminate's open vertical leaf), looking down none,
    # and a normal tilted by beta (1 + cos beta) / 2, to the plane's
    # quadrature; the rays below the horizon are open all the same.
    plant = pp.Plant.from_leaves([[[50, 50, 1], [51, 50, 1], [51, 51, 1], [50, 51, 1.0]]])
    tilted = np.array([1.0, 1.0, 1.0]) / np.sqrt(3)
    normals = [(0, 0, 1.0), (1.0, 0, 0), (0, 0, -1.0), tuple(tilted)]
    gf = pp.gap_fraction(plant, np.zeros((4, 3)), normals, rings=32, sectors=64)
    assert gf.open.all()
    np.testing.assert_allclose(gf.sky_view_factor[:3], [1.0, 0.5, 0.0])
    assert gf.sky_view_factor[3] == pytest.approx((1 + tilted[2]) / 2, abs=2e-3)
    np.testing.assert_allclose(gf.normals, [*normals[:3], tilted])
    # above_horizon is the sector centres' world height, through the core's
    # tangent frame: right-handed, +x east and +y north looking up.
    from polarplane import _core

    t, b = _core.tangent_frames(gf.normals)
    np.testing.assert_allclose(np.cross(t, b), gf.normals, atol=1e-12)
    np.testing.assert_allclose([t[0], b[0]], [[1, 0, 0], [0, 1, 0]], atol=1e-12)
    d = pp.PolarPlane(32, 64).sector_directions
    world = d @ np.array([t[3], b[3], gf.normals[3]])
    np.testing.assert_array_equal(gf.above_horizon[3].ravel(), world[:, 2] > 0)


def test_gap_fraction_refuses_bad_input():
    plant = pp.tree("paper").level(3)
    with pytest.raises(pp.ParameterError, match="points"):
        pp.gap_fraction(plant, [[0.0, 0.0]])
    with pytest.raises(pp.ParameterError, match="normals"):
        pp.gap_fraction(plant, [[0.0, 0.0, 0.0]] * 2, [[0.0, 0.0, 1.0]] * 3)
    with pytest.raises(pp.ParameterError, match="normals: must be finite and not zero"):
        pp.gap_fraction(plant, [0.0, 0.0, 0.0], (0.0, 0.0, 0.0))
    with pytest.raises(pp.ParameterError, match="normals: must be finite and not zero"):
        pp.gap_fraction(plant, [0.0, 0.0, 0.0], (0.0, 0.0, np.nan))
    with pytest.raises(pp.ParameterError, match="P >= 1"):
        pp.gap_fraction(plant, np.zeros((0, 3)))
    with pytest.raises(pp.ParameterError, match="points: must be finite"):
        pp.gap_fraction(plant, [0.0, np.inf, 0.0])
    with pytest.warns(UserWarning, match="inside a branch.*out of the wood"):
        gf = pp.gap_fraction(plant, [0.0, 0.0, 0.05], rings=4, sectors=8)
    assert not gf.open.any()
    with pytest.raises(pp.ParameterError, match="rings"):
        pp.gap_fraction(plant, [0.0, 0.0, 0.0], rings=0)
    with pytest.raises(pp.ParameterError, match="plant"):
        pp.gap_fraction("paper", [0.0, 0.0, 0.0])


def test_one_normal_as_a_row_is_every_point_s():
    """A (1, 3) normal is one direction for every point, as a (3,) one is (a
    reviewer's [(1, 0, 0)] for two points was refused): the same gaps as the
    same normal given per point, and a (2, 3) array for three points is still
    refused."""
    plant = pp.tree("paper", seed=1).level(3)
    pts = [[0.5, 0.0, 1.0], [-0.5, 0.3, 1.2]]
    row = pp.gap_fraction(plant, pts, [(1.0, 0.0, 1.0)], rings=8, sectors=16)
    each = pp.gap_fraction(plant, pts, [(1.0, 0.0, 1.0)] * 2, rings=8, sectors=16)
    np.testing.assert_array_equal(row.gap, each.gap)
    np.testing.assert_allclose(row.normals, [[2**-0.5, 0.0, 2**-0.5]] * 2, atol=1e-15)
    with pytest.raises(pp.ParameterError, match="one per point"):
        pp.gap_fraction(plant, [*pts, [0.0, 0.0, 1.0]], [(1, 0, 1)] * 2)


def test_normals_of_any_length_look_the_same_way():
    # A normal 1e-200 long was refused as zero (its squares underflowed) and
    # one 1e200 long as not finite (they overflowed): each is a direction.
    plant = pp.tree("paper").level(3)
    points = [[0.3, 0.2, 1.0], [0.5, -0.4, 2.0]]
    normals = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8]])
    want = pp.gap_fraction(plant, points, normals, rings=8, sectors=16)
    for scale in (1e-200, 1e200, 1e-13):
        got = pp.gap_fraction(plant, points, normals * scale, rings=8, sectors=16)
        np.testing.assert_array_equal(got.open, want.open)
        np.testing.assert_allclose(got.normals, normals, atol=1e-15)
