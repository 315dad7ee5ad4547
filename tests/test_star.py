"""Silhouette to total area ratio (Illumination.star) against independent values."""

from __future__ import annotations

import numpy as np
import pytest

import polarplane as pp
from polarplane.errors import ParameterError

SITE = pp.Site(39.28583, -0.26917)


def test_a_lone_flat_leaf_gives_the_cosine_of_the_sun():
    square = np.array([[[-0.5, -0.5, 2.0], [0.5, -0.5, 2.0], [0.5, 0.5, 2.0], [-0.5, 0.5, 2.0]]])
    for leaf in (square, square[:, ::-1]):  # facing up, then facing down (its back is lit)
        plant = pp.Plant.from_leaves(leaf)
        light = pp.illuminate(pp.Scene(SITE, plant, 175, [8, 12, 20]), rings=8, sectors=16)
        z = pp.Scene(SITE, plant, 175, [8, 12, 20]).sun_directions[:, 2]
        assert np.allclose(light.star()[0], np.maximum(z, 0.0), atol=1e-12)


def test_star_is_the_silhouette_by_monte_carlo():
    # The leaves' shadow on a plane across the sun, by rays from that plane:
    # an estimate that shares nothing with the shadow rays from the leaves.
    plant = pp.tree("paper", seed=1).level(3)
    scene = pp.Scene(SITE, plant, 175, [8, 12, 17])
    light = pp.illuminate(scene, rings=8, sectors=16, branches=False, sun_points=8, ground=False)
    star = light.star()[0]
    assert np.allclose(star, light.star(per_tree=False))
    rays = pp.RayScene(polygons=np.ascontiguousarray(plant.leaf_vertices))
    rng = np.random.default_rng(3)
    corners = plant.leaf_vertices.reshape(-1, 3)
    for h, s in enumerate(scene.sun_directions):
        a = np.cross(s, [0.0, 0.0, 1.0])
        a /= np.linalg.norm(a)
        b = np.cross(s, a)
        pu, pv = corners @ a, corners @ b
        n = 200_000
        u, w = rng.uniform(pu.min(), pu.max(), n), rng.uniform(pv.min(), pv.max(), n)
        origins = u[:, None] * a + w[:, None] * b + 100.0 * s
        hit = rays.occluded(origins, np.broadcast_to(-s, origins.shape))
        silhouette = hit.mean() * np.ptp(pu) * np.ptp(pv)
        ref = silhouette / plant.leaf_areas.sum()
        noise = ref * np.sqrt((1 - hit.mean()) / hit.sum())
        # The shadow rays sample each leaf at 8 x 8 points: a little of the
        # gap is theirs, the rest the estimate's own noise.
        assert abs(star[h] - ref) < 4 * noise + 0.01 * ref, (h, star[h], ref, noise)


def test_neighbours_lower_each_trees_star():
    block = pp.orchard(rows=1, columns=3, spacing=4.0, level=3, turn=False)
    light = pp.illuminate(pp.Scene(SITE, block, 175, [8, 12]), rings=8, sectors=16, ground=False)
    star = light.star()
    assert star.shape == (3, 2)
    middle = np.flatnonzero(block.leaf_tree == 1)
    alone = pp.Plant.from_leaves(block.leaf_vertices[middle])
    solo = pp.illuminate(pp.Scene(SITE, alone, 175, [8, 12]), rings=8, sectors=16, ground=False)
    # In the morning (sun low in the east) the neighbour to the east shades it.
    assert star[1, 0] < solo.star()[0, 0] - 0.01
    assert np.all(star[1] <= solo.star()[0] + 1e-12)


def test_star_refuses_a_result_without_back_faces():
    plant = pp.tree("paper", seed=1).level(3)
    light = pp.illuminate(
        pp.Scene(SITE, plant, 175, [12]), rings=8, sectors=16, back_faces=False, ground=False
    )
    with pytest.raises(ParameterError, match="back_faces"):
        light.star()
