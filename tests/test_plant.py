"""Plants: the turtle's geometry, presets, determinism, clusters, levels of detail, the CLI."""

import hashlib
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import polarplane as pp
from polarplane.cli import main

S3 = np.sqrt(3.0) / 2.0


def tops(plant):
    return plant.branch_tops()


def digest(plant):
    h = hashlib.sha256()
    for name in (
        "leaf_vertices",
        "leaf_normals",
        "leaf_centers",
        "leaf_areas",
        "leaf_branch",
        "leaf_cluster",
        "branch_ids",
        "branch_parents",
        "branch_lengths",
        "branch_base_radii",
        "branch_top_radii",
        "branch_transforms",
        "branch_bears_leaves",
    ):
        h.update(np.ascontiguousarray(getattr(plant, name)).tobytes())
    return h.hexdigest()


# --- the turtle, checked against positions computed by hand ---


def test_f_plus_f_at_90_degrees():
    # F: (0,0,0) -> (0,0,1); + turns the heading +z towards L = -x; F: -> (-1,0,1).
    p = pp.Plant.from_lsystem("angle: 90\naxiom: F + F\n")
    assert np.allclose(p.branch_transforms[:, :3, 3], [[0, 0, 0], [0, 0, 1]], atol=1e-12)
    assert np.allclose(tops(p), [[0, 0, 1], [-1, 0, 1]], atol=1e-12)
    assert list(p.branch_parents) == [-1, 0]
    assert np.allclose(p.branch_lengths, 1.0)


def test_a_segment_of_no_or_negative_length_draws_nothing_and_does_not_move():
    p = pp.Plant.from_lsystem("axiom: F(0) F(-1) F(2)\n")
    assert len(p.branch_ids) == 1
    np.testing.assert_array_equal(p.branch_tops(), [[0.0, 0.0, 2.0]])


def test_a_branching_string_by_hand():
    # F(2) [ -(60) F ] &(90) F(0.5): the bracket returns to (0,0,2); - turns towards +x;
    # & pitches the heading from +z to +y.
    p = pp.Plant.from_lsystem("axiom: F(2) [ -(60) F ] &(90) F(0.5)\n")
    expected = [[0, 0, 2], [S3, 0, 2.5], [0, 0.5, 2]]
    assert np.allclose(tops(p), expected, atol=1e-12)
    assert list(p.branch_parents) == [-1, 0, 0]


def test_leaf_geometry_area_and_normal():
    # After &(90) the heading is +y and the up vector +z: a rhombus of 0.4 x 0.2 facing the sky.
    p = pp.Plant.from_lsystem("axiom: F [ &(90) L(0.4, 0.2) ] [ ^(90) L(0.4, 0.2) ]\n")
    assert p.leaf_vertices.shape == (2, 4, 3)
    assert np.allclose(p.leaf_vertices[0], [[0, 0, 1], [0.1, 0.2, 1], [0, 0.4, 1], [-0.1, 0.2, 1]])
    assert np.allclose(p.leaf_areas, 0.04)
    assert np.allclose(p.leaf_normals, [[0, 0, 1], [0, 0, -1]], atol=1e-12)
    assert np.allclose(p.leaf_centers, [[0, 0.2, 1], [0, -0.2, 1]], atol=1e-12)
    assert list(p.leaf_branch) == [0, 0]
    assert p.branch_bears_leaves.tolist() == [True]


def test_leaf_records_agree_with_their_vertices():
    # Independent check: areas and normals from the vertices with numpy (fan cross products).
    p = pp.tree("shrub", seed=2)
    v = p.leaf_vertices
    vector_area = 0.5 * (
        np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        + np.cross(v[:, 2] - v[:, 0], v[:, 3] - v[:, 0])
    )
    area = np.linalg.norm(vector_area, axis=1)
    assert np.allclose(p.leaf_areas, area, rtol=1e-12)
    assert np.allclose(p.leaf_normals, vector_area / area[:, None], atol=1e-12)
    assert np.allclose(p.leaf_centers, v.mean(axis=1), atol=1e-12)  # rhombi: centroid = mean


def test_branch_transforms_are_rigid_and_cones_taper():
    p = pp.tree("paper", seed=3)
    r = p.branch_transforms[:, :3, :3]
    eye = np.broadcast_to(np.eye(3), r.shape)
    assert np.allclose(np.einsum("bji,bjk->bik", r, r), eye, atol=1e-9)
    assert np.allclose(np.linalg.det(r), 1.0)
    assert np.all(p.branch_transforms[:, 3] == [0, 0, 0, 1])
    assert np.all(p.branch_top_radii <= p.branch_base_radii + 1e-15)
    assert np.all(p.branch_base_radii > 0) and np.all(p.branch_lengths > 0)
    # The trunk starts at the origin and grows up.
    assert np.allclose(p.branch_transforms[0, :3, 3], 0.0)
    assert np.allclose(p.branch_transforms[0, :3, 2], [0, 0, 1])


def test_branch_mesh_lies_on_the_cones():
    p = pp.Plant.from_lsystem("angle: 30\naxiom: !(0.2) F(2) !(0.1) & F\n")
    vertices, triangles = p.branch_mesh(segments=12)
    assert vertices.shape == (2 * 2 * 12, 3) and triangles.shape == (2 * 2 * 12, 3)
    # Distance of the first cone's base ring from the z axis is its base radius.
    assert np.allclose(np.hypot(vertices[:12, 0], vertices[:12, 1]), 0.2)
    assert np.allclose(vertices[:12, 2], 0.0)
    assert np.allclose(np.hypot(vertices[12:24, 0], vertices[12:24, 1]), 0.1)
    # Faces point outwards: the normal of each side face points away from the axis.
    t = vertices[triangles[:24]]
    n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    radial = t.mean(axis=1) * [1, 1, 0]
    assert np.all(np.einsum("ij,ij->i", n, radial) > 0)


# --- presets ---


def test_presets_and_unknown_names():
    assert pp.presets() == ["big", "conifer", "paper", "shrub"]
    with pytest.raises(pp.ParameterError, match="big, conifer, paper, shrub"):
        pp.tree("oak")


@pytest.mark.parametrize(
    ("name", "leaves", "height"),
    [
        ("paper", (2500, 4000), (5.0, 9.0)),
        ("conifer", (3000, 12000), (7.0, 12.0)),
        ("shrub", (1500, 6000), (0.8, 2.5)),
    ],
)
def test_presets_have_their_size(name, leaves, height):
    s = pp.tree(name, seed=1).stats()
    assert leaves[0] <= s.leaves <= leaves[1]
    assert height[0] <= s.height_m <= height[1]
    assert s.crown_min[2] >= 0.0
    # Roughly centred on the trunk.
    centre = 0.5 * (s.crown_min + s.crown_max)
    assert np.hypot(centre[0], centre[1]) < 0.25 * (s.crown_max[0] - s.crown_min[0])


def test_paper_tree_has_a_trunk_and_a_raised_crown():
    p = pp.tree("paper", seed=1)
    s = p.stats()
    assert s.crown_min[2] > 1.5  # no leaves on the lower trunk
    assert s.crown_max[0] - s.crown_min[0] > 4.0  # a broad crown
    assert np.allclose(p.center, 0.5 * (s.crown_min + s.crown_max))


def test_the_shrub_has_seven_stems_leaning_out_5_to_35_degrees():
    # As its preset and docs/lsystem.md say: counted from the branches that
    # grow from nothing, their lean from the branch axes.
    for seed in range(1, 6):
        p = pp.tree("shrub", seed=seed)
        roots = p.branch_parents == -1
        assert roots.sum() == 7
        lean = np.degrees(np.arccos(p.branch_transforms[roots, 2, 2]))
        assert np.all((lean >= 5.0) & (lean <= 35.0)), lean


@pytest.mark.slow
def test_big_preset_has_about_100000_leaves():
    s = pp.tree("big", seed=1).stats()
    assert 80_000 <= s.leaves <= 130_000


# --- determinism ---


def test_same_seed_gives_the_same_tree_bit_for_bit():
    a = pp.tree("paper", seed=5)
    b = pp.tree("paper", seed=5)
    assert digest(a) == digest(b)
    assert digest(a) != digest(pp.tree("paper", seed=6))


def test_trees_do_not_depend_on_the_thread_count():
    here_dir = os.path.dirname(__file__)
    code = (
        f"import sys; sys.path.insert(0, {here_dir!r}); import polarplane as pp;"
        "from test_plant import digest; print(digest(pp.tree('paper', seed=5)))"
    )
    here = digest(pp.tree("paper", seed=5))
    for threads in ("1", "2"):
        env = dict(os.environ, RAYON_NUM_THREADS=threads)
        out = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        )
        assert out.stdout.strip() == here


def test_seed_is_checked():
    with pytest.raises(pp.ParameterError, match="seed"):
        pp.tree("paper", seed=-1)
    with pytest.raises(pp.ParameterError, match="seed"):
        pp.tree("paper", seed=1.5)
    # A whole float is a seed, as everywhere else in the API (illuminate's).
    np.testing.assert_array_equal(
        pp.tree("shrub", seed=2.0).leaf_vertices, pp.tree("shrub", seed=2).leaf_vertices
    )


# --- clusters and levels of detail ---


def test_clusters_group_leaves_by_branch_with_bounding_boxes():
    p = pp.tree("paper", seed=2)
    c = p.clusters
    assert c.sizes.sum() == len(p)
    assert np.array_equal(np.bincount(p.leaf_cluster, minlength=len(c)), c.sizes)
    for k in range(len(c)):
        members = p.leaf_cluster == k
        assert np.all(p.leaf_branch[members] == c.branch[k])
        pts = p.leaf_vertices[members].reshape(-1, 3)
        assert np.allclose(pts.min(axis=0), c.bbox_min[k]) and np.allclose(
            pts.max(axis=0), c.bbox_max[k]
        )
    assert set(np.unique(p.leaf_branch)) == set(p.branch_ids[p.branch_bears_leaves])


@pytest.mark.parametrize("name", ["paper", "conifer", "shrub"])
def test_levels_of_detail_conserve_leaf_area(name):
    p = pp.tree(name, seed=1)
    area = p.leaf_areas.sum()
    previous = p
    for k in range(1, 5):
        q = p.level(k)
        # Area from the new vertices (independent of the stored areas).
        v = q.leaf_vertices
        direct = (
            0.5
            * np.linalg.norm(
                np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
                + np.cross(v[:, 2] - v[:, 0], v[:, 3] - v[:, 0]),
                axis=1,
            ).sum()
        )
        assert direct == pytest.approx(area, rel=1e-10)
        assert q.leaf_areas.sum() == pytest.approx(area, rel=1e-10)
        assert len(q) < len(previous)
        assert len(q.branch_ids) <= len(previous.branch_ids)
        assert set(q.branch_ids) <= set(p.branch_ids)
        # A leaf whose whole axis was dropped has no branch (-1), e.g. on the shrub's stems.
        assert set(np.unique(q.leaf_branch)) - {-1} <= set(q.branch_ids)
        previous = q
    assert len(p.level(1)) <= 0.75 * len(p)
    assert len(p.level(3).branch_ids) < len(p.branch_ids)
    # Leaf normals are kept: the kept leaves are original leaves, scaled.
    q = p.level(2)
    assert np.all((q.leaf_normals @ p.leaf_normals.T).max(axis=1) > 1.0 - 1e-12)
    with pytest.raises(pp.ParameterError, match="level"):
        p.level(-1)


@pytest.mark.parametrize("bad", ["a", None, float("nan"), float("inf"), [1], 2.5, True, 17])
def test_a_level_that_is_not_a_whole_number_in_range_is_refused_by_name(bad):
    # Plant.level, tree and orchard refuse it naming `level` and its range,
    # not with int()'s bare ValueError or TypeError, nor by growing level 0.
    want = r"level: must be a whole number in \[0, 16\]"
    p = pp.Plant.from_lsystem("axiom: F L\n")
    with pytest.raises(pp.ParameterError, match=want):
        p.level(bad)
    with pytest.raises(pp.ParameterError, match=want):
        pp.tree("shrub", seed=1, level=bad)
    with pytest.raises(pp.ParameterError, match=want):
        pp.orchard("shrub", rows=1, columns=2, spacing=3.0, level=bad)
    # A whole number given as a float is a level.
    assert len(p.level(1.0)) == 1


def test_a_level_drops_what_a_thin_branch_carries_whatever_the_order_of_the_branches():
    # A measured tree's records need not list parents first: here the limb
    # (id 12, r 5 cm) stands on the twig (id 10, r 1 cm) on the trunk (id 11,
    # r 10 cm), listed limb, twig, trunk. Level 1 drops branches thinner than
    # twice the thinnest (2 cm): the twig, and so the limb it carries.
    quad = np.array([[[0, 0, 2.0], [0.1, 0, 2.0], [0.1, 0.1, 2.0], [0, 0.1, 2.0]]])
    wood = {
        "base": [[0, 0, 1.5], [0, 0, 1.0], [0, 0, 0.0]],
        "top": [[0, 0, 2.0], [0, 0, 1.5], [0, 0, 1.0]],
        "base_radius": [0.05, 0.01, 0.1],
        "id": [12, 10, 11],
        "parent": [10, 11, -1],
    }
    q = pp.Plant.from_leaves(quad, branches=wood, leaf_branch=[12]).level(1)
    assert list(q.branch_ids) == [11] and list(q.branch_parents) == [-1]
    assert list(q.leaf_branch) == [11]
    assert set(q.branch_parents) - {-1} <= set(q.branch_ids)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        # A negative width mirrors the rhombus (its normal would be -U), a
        # negative length turns it back over its branch.
        ("axiom: F [ & L(0.4, -0.2) ]\n", r"module 3: a leaf's length and width must be >= 0 m"),
        ("axiom: F L(-0.1, 0.05)\n", r"L\(-0.1, 0.05\)"),
        # Branches past the limit given wood has (Plant.from_leaves).
        ("axiom: F(2e6)\n", r"module 0: a branch of length 2000000 m .* past 1e6 m"),
        ("axiom: !(1e7) F\n", r"module 1: .*radius 10000000 m.* past 1e6 m"),
        ("axiom: f(3e6) F L\n", r"module 1: .* from \(0, 0, 3000000\) reaches past 1e6 m"),
        ("axiom: F [ F !(2e6) ] F\n", r"branch 1: its top radius 2000000 m passes 1e6 m"),
    ],
)
def test_the_turtle_refuses_mirrored_leaves_and_branches_past_1e6_m(text, match):
    with pytest.raises(pp.ParameterError, match=match):
        pp.Plant.from_lsystem(text)


def test_a_plant_moved_past_1e6_m_is_refused():
    # Its branches would be past the limit that given and grown branches
    # have; they were kept, and the saved plant loaded back without its wood.
    p = pp.tree("paper", seed=1, level=3)
    with pytest.raises(pp.ParameterError, match=r"offsets: part 0: .* past 1e6 m"):
        p.placed((2e6, 0.0))
    with pytest.raises(pp.ParameterError, match=r"offsets: part 1: "):
        pp.Plant.combine([p, p], [(0, 0, 0), (0, -1e6, 0)])
    far = p.placed((1e5, 0.0))  # 100 km is fine
    np.testing.assert_allclose(far.branch_tops() - p.branch_tops(), [[1e5, 0, 0]] * 14, atol=1e-9)


def test_a_branch_of_no_radius_does_not_stop_the_levels_thinning_the_wood():
    # The paper tree with its petioles drawn as segments of radius 0: the
    # threshold, 2^k times the thinnest radius, was 0, so every level kept
    # all 2173 branches. The thinnest nonzero radius is the twigs', as in the
    # paper tree itself, so the levels keep the same wood as its own levels.
    from polarplane.plant import preset_text

    text = preset_text("paper").replace("T -> [", "T -> !(0) F(0.02) [")
    p, paper = pp.Plant.from_lsystem(text, seed=1), pp.tree("paper", seed=1)
    assert len(p.branch_ids) > len(paper.branch_ids)
    for k in (1, 2, 3):
        assert len(p.level(k).branch_ids) == len(paper.level(k).branch_ids)
    # By hand: radii 0.1 (trunk, two segments), 0 and 0.05 (two side shoots):
    # level 1 keeps what is at least 2 x 0.05 m thick, the trunk.
    q = pp.Plant.from_lsystem(
        "radius: 0.1\naxiom: F [ &(40) !(0) F L ] [ ^(40) !(0.05) F L ] F L\n"
    ).level(1)
    np.testing.assert_array_equal(q.branch_base_radii, [0.1, 0.1])


def test_from_leaves_and_its_errors():
    quads = np.array(
        [
            [[0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]],
            [[0, 0, 2], [0, 1, 2], [1, 1, 2], [1, 0, 2]],
        ],
        float,
    )
    p = pp.Plant.from_leaves(quads, clusters=[5, 9])
    assert np.allclose(p.leaf_normals, [[0, 0, 1], [0, 0, -1]])
    assert np.allclose(p.leaf_areas, 1.0)
    assert list(p.leaf_cluster) == [0, 1] and list(p.leaf_branch) == [-1, -1]
    assert len(p.branch_ids) == 0
    assert p.level(1).leaf_areas.sum() == pytest.approx(2.0)
    bad = quads.copy()
    bad[1, 2, 0] = np.nan
    with pytest.raises(pp.GeometryError, match="leaf 1: vertex 2 is not finite"):
        pp.Plant.from_leaves(bad)
    flat = quads.copy()
    flat[0] = [0, 0, 0]
    with pytest.raises(pp.GeometryError, match="leaf 0: has zero area"):
        pp.Plant.from_leaves(flat)
    with pytest.raises(pp.ParameterError, match="shape"):
        pp.Plant.from_leaves(quads[:, :, :2])
    with pytest.raises(pp.ParameterError, match="clusters"):
        pp.Plant.from_leaves(quads, clusters=[1])
    triangles = pp.Plant.from_leaves(quads[:, :3])
    assert np.allclose(triangles.leaf_areas, 0.5)


def test_from_leaves_with_branches():
    # A measured tree's cylinders (a quantitative structure model): caps'
    # centres and radii, parents by id; leaves on them by id.
    base = np.array([[0, 0, 0], [0, 0, 2.0], [0, 0, 2.0]])
    top = np.array([[0, 0, 2.0], [1.0, 0, 3.0], [0, -0.6, 2.8]])
    quads = np.array([[[1, 0, 3], [1.1, 0, 3], [1.1, 0.1, 3], [1, 0.1, 3]]], float)
    wood = {
        "base": base,
        "top": top,
        "base_radius": [0.2, 0.1, 0.1],
        "top_radius": [0.1, 0.05, 0.0],
    }
    wood["id"], wood["parent"] = [10, 11, 12], [-1, 10, 10]
    p = pp.Plant.from_leaves(quads, branches=wood, leaf_branch=[11])
    # Independent of the code: each cone's axis, length and top.
    axis = top - base
    length = np.linalg.norm(axis, axis=1)
    np.testing.assert_allclose(p.branch_lengths, length, rtol=1e-15)
    np.testing.assert_allclose(p.branch_transforms[:, :3, 2], axis / length[:, None], atol=1e-15)
    np.testing.assert_allclose(p.branch_tops(), top, atol=1e-15)
    np.testing.assert_array_equal(p.branch_transforms[:, :3, 3], base)
    for m in p.branch_transforms:  # a rotation and a translation
        np.testing.assert_allclose(m[:3, :3].T @ m[:3, :3], np.eye(3), atol=1e-15)
        assert np.linalg.det(m[:3, :3]) == pytest.approx(1.0)
        np.testing.assert_array_equal(m[3], [0, 0, 0, 1])
    assert list(p.branch_parents) == [-1, 10, 10] and list(p.leaf_branch) == [11]
    assert list(p.branch_bears_leaves) == [False, True, False]
    assert list(p.branch_top_radii) == [0.1, 0.05, 0.0]
    # Levels of detail follow the wood: level 1 drops the branches thinner than
    # twice the thinnest (0.2 m), and the leaf moves to the trunk that bore its own.
    assert list(p.level(1).leaf_branch) == [10]
    # Defaults: ids 0, 1, ...; no parents; cylinders; one tree.
    q = pp.Plant.from_leaves(quads, branches={"base": base, "top": top, "base_radius": [0.1] * 3})
    assert list(q.branch_ids) == [0, 1, 2] and (q.branch_parents == -1).all()
    assert np.array_equal(q.branch_top_radii, q.branch_base_radii) and q.trees == 1
    # Refused, each naming what is wrong.
    cases = [
        ({**wood, "colour": [1, 2, 3]}, None, pp.ParameterError, "unknown field"),
        ({"base": base, "top": top}, None, pp.ParameterError, "base_radius"),
        (
            {**wood, "transform": np.zeros((3, 4, 4))},
            None,
            pp.ParameterError,
            "or 'base' and 'top'",
        ),
        ({**wood, "top": top[:2]}, None, pp.ParameterError, "3 bases but 2 tops"),
        ({**wood, "top": base}, None, pp.GeometryError, "branch 0: its top is its base"),
        (
            {**wood, "base_radius": [0.2, -0.1, 0.1]},
            None,
            pp.GeometryError,
            "branch 1: has base radius -0.1",
        ),
        ({**wood, "parent": [-1, 99, 10]}, None, pp.GeometryError, "branch 1: has parent id 99"),
        ({**wood, "parent": [12, 10, 11]}, None, pp.GeometryError, "loops back"),
        ({**wood, "id": [1, 1, 2]}, None, pp.GeometryError, "id 1, which an earlier branch"),
        ({**wood, "id": [1.5, 2, 3]}, None, pp.ParameterError, "'id' must be integers"),
        (wood, [99], pp.ParameterError, "leaf 0 is borne by branch id 99"),
        (None, [11], pp.ParameterError, "leaf_branch: needs branches"),
        ("wood", None, pp.ParameterError, "must be a mapping"),
        (
            {**wood, "top": [[0, 0, np.nan], *top[1:]]},
            None,
            pp.GeometryError,
            "branch 0: its base or top is not finite",
        ),
        (
            {**wood, "top": [[0, 0, 1e300], *top[1:]]},
            None,
            pp.GeometryError,
            "branch 0: its length is too large",
        ),
        (
            {**wood, "base_radius": ["a", "b", "c"]},
            None,
            pp.ParameterError,
            "'base_radius' must be numbers",
        ),
    ]
    with pytest.raises(pp.ParameterError, match="'tree' too when the leaves' trees"):
        pp.Plant.from_leaves(quads, trees=[5], branches=wood)
    for branches, bearers, error, message in cases:
        with pytest.raises(error, match=message):
            pp.Plant.from_leaves(quads, branches=branches, leaf_branch=bearers)
    # A leafless plant: wood only.
    bare = pp.Plant.from_leaves(np.zeros((0, 4, 3)), branches=wood)
    assert len(bare) == 0 and len(bare.branch_ids) == 3


def test_a_plant_rebuilt_from_its_arrays_is_the_plant():
    # The arrays a plant exposes make it again (the record a saved plant
    # carries), levels of detail included.
    tree = pp.tree("shrub", seed=3)
    bare = pp.Plant.from_lsystem("axiom: !(0.1) F(2)\n")
    for plant in (
        tree,
        pp.Plant.combine([tree, bare, tree], offsets=[(0, 0, 0), (3, 0, 0), (6, 0, 0)]),
    ):
        wood = {
            "transform": plant.branch_transforms,
            "length": plant.branch_lengths,
            "base_radius": plant.branch_base_radii,
            "top_radius": plant.branch_top_radii,
            "id": plant.branch_ids,
            "parent": plant.branch_parents,
            "tree": plant.branch_tree,
            "bears_leaves": plant.branch_bears_leaves,
        }
        again = pp.Plant.from_leaves(
            plant.leaf_vertices,
            plant.leaf_cluster,
            trees=plant.leaf_tree,
            branches=wood,
            leaf_branch=plant.leaf_branch,
        )
        for k in (0, 2):
            a, b = again.level(k), plant.level(k)
            np.testing.assert_allclose(a.leaf_vertices, b.leaf_vertices, atol=1e-12)
            for name in (
                "leaf_branch",
                "leaf_cluster",
                "leaf_tree",
                "branch_ids",
                "branch_transforms",
            ):
                assert np.array_equal(getattr(a, name), getattr(b, name)), name
            assert a.trees == b.trees


def test_arrays_are_read_only():
    p = pp.tree("shrub")
    with pytest.raises(ValueError, match="read-only"):
        p.leaf_vertices[0, 0, 0] = 1.0


# --- the command line ---


@pytest.mark.slow
def test_tree_command_prints_statistics_and_writes_mesh_and_preview(tmp_path, capsys):
    out = tmp_path / "t.obj"
    assert main(["tree", "--preset", "shrub", "--seed", "2", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "leaves" in text and "leaf area [m^2]" in text and "crown bounding box [m]" in text
    assert str(len(pp.tree("shrub", seed=2))) in text
    assert out.is_file() and out.with_suffix(".png").is_file()
    assert out.with_suffix(".png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "leaves only" not in text
    # A .ply holds the leaves alone, and the command says so.
    ply = tmp_path / "t.ply"
    assert main(["tree", "--preset", "shrub", "--no-preview", "-o", str(ply)]) == 0
    assert "leaves only: .ply holds no branches" in capsys.readouterr().out.replace("\n", " ")


def test_tree_command_with_a_grammar_and_a_level(tmp_path, capsys):
    grammar = tmp_path / "g.lsys"
    grammar.write_text("depth: 4\nangle: 30\naxiom: A\nA -> F [+A L] [-A L]\n")
    out = tmp_path / "g.ply"
    assert (
        main(["tree", "--grammar", str(grammar), "--level", "1", "-o", str(out), "--no-preview"])
        == 0
    )
    assert out.is_file() and not out.with_suffix(".png").exists()
    grammar.write_text("axiom: F(\n")
    assert main(["tree", "--grammar", str(grammar), "-o", str(out)]) == 2
    assert "line 1, column 10" in capsys.readouterr().err


def test_tree_command_refuses_bad_options_before_growing(tmp_path, capsys):
    # Each message names the option and the value, and nothing is written.
    assert main(["tree", "--grammar", str(tmp_path / "missing.lsys"), "-o", "t.obj"]) == 2
    err = capsys.readouterr().err
    assert "--grammar" in err and "missing.lsys" in err and "Traceback" not in err
    out = tmp_path / "t.stl"
    assert main(["tree", "-o", str(out)]) == 2
    captured = capsys.readouterr()
    assert "--output" in captured.err and "'.stl'" in captured.err
    assert "leaves" not in captured.out and not out.exists()
    assert main(["tree", "--level", "-1", "-o", str(tmp_path / "t.obj")]) == 2
    assert "--level" in capsys.readouterr().err
    assert main(["tree", "--preset", "oak", "-o", str(tmp_path / "t.obj")]) == 2
    assert "'oak'" in capsys.readouterr().err


def test_tree_command_names_the_grammar_file_in_parse_errors(tmp_path, capsys):
    grammar = tmp_path / "bad.lsys"
    grammar.write_text("axiom: F\nA -> F(\n")
    assert main(["tree", "--grammar", str(grammar), "-o", str(tmp_path / "t.obj")]) == 2
    err = capsys.readouterr().err
    assert "bad.lsys: line 2, column" in err


def test_a_grammar_file_that_is_not_utf8_text_is_refused_by_name(tmp_path, capsys):
    # tree, light and run raised a UnicodeDecodeError traceback (exit 1).
    grammar = tmp_path / "latin1.lsys"
    grammar.write_bytes("# árbol\naxiom: F\n".encode("latin-1"))
    out = str(tmp_path / "t.obj")
    assert main(["tree", "--grammar", str(grammar), "-o", out, "--no-preview"]) == 2
    assert "--grammar: " in capsys.readouterr().err
    with pytest.raises(pp.ParameterError, match=r"latin1.lsys' is not UTF-8 text \(byte 0xe1"):
        pp.plant.read_grammar(grammar)
    from polarplane.report import plant_of
    from polarplane.scene_file import PlantSpec

    with pytest.raises(pp.ParameterError, match=r"grammar: .* is not UTF-8 text"):
        plant_of(PlantSpec(preset=None, grammar=grammar))


def test_tree_command_creates_folders_and_reports_an_unwritable_output(tmp_path, capsys):
    # Missing folders are created, as `light -o` and every other writer does.
    out = tmp_path / "no" / "such" / "folder" / "t.obj"
    assert main(["tree", "--preset", "shrub", "-o", str(out), "--no-preview"]) == 0
    assert out.is_file()
    # Under a file no folder can be: refused before the tree is grown.
    (tmp_path / "a_file").write_text("")
    out = tmp_path / "a_file" / "t.obj"
    assert main(["tree", "--preset", "shrub", "-o", str(out), "--no-preview"]) == 2
    err = capsys.readouterr().err
    assert "--output:" in err and "cannot be written" in err and "t.obj" in err


def test_a_leaf_of_no_length_or_width_draws_nothing():
    # docs/lsystem.md: each of l, w >= 0, and one of 0 makes no leaf (as F(0)
    # makes no segment): a leaf growing from size 0 at t = 0, then 0.1 x 0.05 m
    # at t = 1 (area 0.1 * 0.05 / 2).
    p = pp.Plant.from_lsystem("depth: 2\naxiom: A(0)\nA(t) -> F L(0.1 * t, 0.05) A(t + 1)\n")
    assert len(p) == 1 and len(p.branch_ids) == 2
    assert p.leaf_areas.tolist() == pytest.approx([0.0025], rel=1e-12)
    assert list(p.leaf_branch) == [1]
    # Written as the constant 0 with no production to grow it, an L could
    # never draw: refused where it stands (it drew nothing, silently).
    for text, column in (("axiom: F L(0.1, 0)\n", 10), ("axiom: F [L(0)]\n", 11)):
        with pytest.raises(pp.LSystemSyntaxError, match=rf"^line 1, column {column}: this L has"):
            pp.Plant.from_lsystem(text)
    grows = pp.Plant.from_lsystem("depth: 1\naxiom: F L(0, 0.05)\nL(l, w) -> L(l + 0.1, w)\n")
    assert grows.leaf_areas.tolist() == pytest.approx([0.0025], rel=1e-12)


def test_tropism_brings_the_heading_nearer_its_direction_and_no_further():
    # ABOP eq. 2.4: each F turns the heading by e |H x T| towards T, so its
    # angle from T goes theta -> theta - e sin theta. At e = 1, the largest
    # accepted, a horizontal branch (theta = 90 deg) comes down monotonically.
    p = pp.Plant.from_lsystem("tropism: 0, 0, -1, 1\naxiom: &(90) F F F F\n")
    h = p.branch_transforms[:, :3, 2]
    got = np.arctan2(np.hypot(h[:, 0], h[:, 1]), -h[:, 2])  # from T = -z
    theta, expected = np.pi / 2, []
    for _ in range(4):
        expected.append(theta)
        theta -= np.sin(theta)
    np.testing.assert_allclose(got, expected, atol=1e-12)
    assert np.all(np.diff(got) < 0) and np.all(got >= 0)
    # Past 1 the heading would pass T and zig-zag across it: refused where it stands.
    for e, column in (("1.5", 20), ("-0.1", 20)):
        with pytest.raises(
            pp.LSystemSyntaxError,
            match=rf"line 1, column {column}: the tropism elasticity must lie in \[0, 1\], "
            rf"got {e}",
        ):
            pp.Plant.from_lsystem(f"tropism: 0, 0, -1, {e}\naxiom: F\n")


def test_a_grammar_saved_with_a_byte_order_mark_grows(tmp_path, capsys):
    # Notepad's "UTF-8 with BOM": U+FEFF before the first directive. The
    # grammar F [&(90) L(0.4, 0.2)] grows one segment and one 0.04 m^2 leaf.
    grammar = tmp_path / "bom.lsys"
    grammar.write_text("axiom: F [&(90) L(0.4, 0.2)]\n", encoding="utf-8-sig")
    assert grammar.read_bytes()[:3] == b"\xef\xbb\xbf"
    out = tmp_path / "bom.obj"
    assert main(["tree", "--grammar", str(grammar), "-o", str(out), "--no-preview"]) == 0
    p = pp.Plant.load(out)
    assert len(p) == 1 and len(p.branch_ids) == 1
    assert p.leaf_areas[0] == pytest.approx(0.04, rel=1e-12)


def test_a_plants_geometry_cannot_be_replaced_once_it_is_made():
    # Its occlusion masks and daylight coefficients are kept on it, keyed by
    # the lighting settings, not by the geometry: new leaves set on it were
    # lit through the masks of the old ones.
    plant = pp.tree("paper", seed=1).level(4)
    for name in ("leaf_vertices", "leaf_normals", "leaf_centers", "leaf_areas", "leaf_tree"):
        with pytest.raises(AttributeError, match=f"{name}: a Plant's inputs are fixed"):
            setattr(plant, name, getattr(plant, name).copy())
    for name in ("branch_transforms", "branch_base_radii", "clusters", "_core"):
        with pytest.raises(AttributeError, match=f"{name}: a Plant's inputs are fixed"):
            setattr(plant, name, getattr(plant, name))
    plant.source, plant.seed = "renamed", 7  # what made it, for the tables: free
    assert (plant.source, plant.seed) == ("renamed", 7)


def test_a_subclass_keeps_its_own_attributes_free():
    # Only the geometry is fixed: the names were taken from what the
    # instance held at the end of Plant.__init__, so an attribute a subclass
    # set before calling it was fixed too.
    class Tagged(pp.Plant):
        def __init__(self, core, source="", seed=None):
            self.tag = "untagged"
            super().__init__(core, source, seed)

    plant = Tagged.from_leaves(np.array([[[0, 0, 1], [0.1, 0, 1], [0.1, 0.1, 1], [0, 0.1, 1.0]]]))
    plant.tag = "mine"
    assert plant.tag == "mine"
    with pytest.raises(AttributeError, match="leaf_vertices: a Tagged's inputs are fixed"):
        plant.leaf_vertices = plant.leaf_vertices


def test_a_geometry_name_a_subclass_set_first_is_fixed_too():
    # The fixed names were what Plant.__init__ added to the instance, so one
    # a subclass had set before calling it (a placeholder leaf_areas) was
    # left out of them, and settable after: new areas over the old leaves.
    class Prefilled(pp.Plant):
        def __init__(self, core, source="", seed=None):
            self.leaf_areas = None
            self.clusters = None
            self.tag = "untagged"
            super().__init__(core, source, seed)

    square = np.array([[[0, 0, 1], [0.1, 0, 1], [0.1, 0.1, 1], [0, 0.1, 1.0]]])
    plant = Prefilled.from_leaves(square)
    assert plant.leaf_areas.tolist() == [pytest.approx(0.01, rel=1e-12)]
    for name in ("leaf_areas", "clusters"):
        with pytest.raises(AttributeError, match=f"{name}: a Prefilled's inputs are fixed"):
            setattr(plant, name, getattr(plant, name))
        with pytest.raises(AttributeError, match=f"{name}: a Prefilled's inputs are fixed"):
            delattr(plant, name)
    plant.tag = "mine"  # its own attribute stays free


@pytest.mark.parametrize("size", [1e100, 1e30, 1e-5, 1e-100, 1e300, 1e-300])
def test_a_leaf_of_any_size_gets_its_own_area_or_a_true_error(size):
    # A right triangle with legs `size` [m]: area size^2 / 2. The cross
    # products' squares overflowed for a 1e100 m one (refused as too large
    # to represent, though 5e199 m^2 is a float) and underflowed for a
    # 1e-100 m one (refused as of "zero area").
    tri = np.array([[[0.0, 0.0, 0.0], [size, 0.0, 0.0], [0.0, size, 0.0]]]) + 0.0
    area = size * size / 2.0
    if 1e-12 < area < np.inf:
        plant = pp.Plant.from_leaves(tri)
        assert plant.leaf_areas[0] == pytest.approx(area, rel=1e-14)
        np.testing.assert_array_equal(plant.leaf_normals[0], [0.0, 0.0, 1.0])
        return
    if area == np.inf:  # 1e300 m: 5e599 m^2, past every float
        want = r"^leaf 0: has an area of 5\.000e599 m\^2, too large to represent"
    elif area > 0:  # 1e-100 m: 5e-201 m^2, a float under the least leaf area
        with pytest.raises(pp.GeometryError, match=r"^leaf 0: has nearly zero area") as err:
            pp.Plant.from_leaves(tri)
        named = re.search(r"nearly zero area: (\S+) m\^2, at most the 1e-12", str(err.value))
        assert named and float(named[1]) == pytest.approx(area, rel=1e-14)
        return
    else:  # 1e-300 m: 5e-601 m^2, under every float, yet not zero
        want = r"^leaf 0: has nearly zero area: 5\.000e-601 m\^2, too small to represent"
    with pytest.raises(pp.GeometryError, match=want):
        pp.Plant.from_leaves(tri)
