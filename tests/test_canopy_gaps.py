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
docs/visibility.md, "A random canopy"). Nothing here comes from the masks'
own code: the geometry is drawn in numpy and the reference is the formula.
"""

from __future__ import annotations

import numpy as np
import pytest

import polarplane as pp

WIDTH = 12.0  # [m] the slab's side
DEPTH = 1.0  # [m] its thickness
BASE = 0.2  # [m] its lowest leaf centres above the points
SIDE = 0.05  # [m] the leaves' side
LAI = 1.5  # one-sided leaf area per ground area [-]
SPREAD = 2.5  # [m] the points' grid reaches +-SPREAD in x and y


def g_function(kind: str, theta: np.ndarray) -> np.ndarray:
    """Ross's G(theta) [-]: the mean projection of unit leaf area on a plane
    across direction theta, for each leaf angle distribution."""
    if kind == "spherical":
        return np.full_like(theta, 0.5)
    if kind == "horizontal":
        return np.cos(theta)
    return 2.0 / np.pi * np.sin(theta)


def canopy(kind: str, seed: int) -> pp.Plant:
    """A slab of LAI x WIDTH^2 / SIDE^2 square leaves, centres uniform in it."""
    rng = np.random.default_rng(seed)
    n = round(LAI * WIDTH**2 / SIDE**2)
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
    h = SIDE / 2
    quads = np.stack(
        [c - h * u - h * v, c + h * u - h * v, c + h * u + h * v, c - h * u + h * v], 1
    )
    return pp.Plant.from_leaves(quads)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["spherical", "horizontal", "vertical"])
def test_gap_fraction_under_a_random_canopy_follows_beers_law(kind):
    g = np.linspace(-SPREAD, SPREAD, 5)
    points = np.array([(x, y, 0.0) for x in g for y in g])
    gaps = np.concatenate(
        [pp.gap_fraction(canopy(kind, seed), points, rings=32, sectors=64).gap for seed in range(4)]
    )
    theta = np.radians(
        pp.gap_fraction(canopy(kind, 0), points[:1], rings=32, sectors=64).zenith_deg
    )
    # Rings whose rays cross the whole depth before leaving the slab's side.
    inside = SPREAD + DEPTH * np.tan(theta) < WIDTH / 2 - SIDE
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


def test_gap_fraction_refuses_bad_input():
    plant = pp.tree("paper").level(3)
    with pytest.raises(pp.ParameterError, match="points"):
        pp.gap_fraction(plant, [[0.0, 0.0]])
    with pytest.raises(pp.ParameterError, match="normals"):
        pp.gap_fraction(plant, [[0.0, 0.0, 0.0]] * 2, [[0.0, 0.0, 1.0]] * 3)
    with pytest.raises(pp.ParameterError, match="normals"):
        pp.gap_fraction(plant, [0.0, 0.0, 0.0], (0.0, 0.0, 0.0))
    with pytest.raises(pp.ParameterError, match="rings"):
        pp.gap_fraction(plant, [0.0, 0.0, 0.0], rings=0)
    with pytest.raises(pp.ParameterError, match="plant"):
        pp.gap_fraction("paper", [0.0, 0.0, 0.0])
