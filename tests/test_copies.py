"""Pickles and copies of plants, grounds and scenes: the same geometry bit for
bit, the same light bit for bit, read-only arrays kept read-only, caches left
out (a process pool sends each worker its scene by pickling it)."""

import copy
import pickle

import numpy as np
import pytest

import polarplane as pp

COPIES = {
    "pickle": lambda x: pickle.loads(pickle.dumps(x)),
    "deepcopy": copy.deepcopy,
    "copy": copy.copy,
}


def arrays(plant):
    """Every array the plant exposes, by name (its clusters' too)."""
    out = {k: v for k, v in vars(plant).items() if isinstance(v, np.ndarray)}
    for f in ("bbox_min", "bbox_max", "sizes", "branch"):
        out[f"clusters.{f}"] = getattr(plant.clusters, f)
    return out


def assert_same_plant(a, b):
    got, want = arrays(b), arrays(a)
    assert sorted(got) == sorted(want) and len(want) == 19
    for name, w in want.items():
        g = got[name]
        assert (g.dtype, g.shape) == (w.dtype, w.shape), name
        assert g.tobytes() == w.tobytes(), name
        assert not g.flags.writeable, name
    assert (b.source, b.seed, b.trees, type(b)) == (a.source, a.seed, a.trees, type(a))


def thin_and_leafy_block():
    """Two trees whose level of detail rebuilt from its arrays (by
    Plant.from_leaves) is another plant: the first, leafless, loses its only
    branch, and the second keeps its tree number 1."""
    square = np.array([[[0, 0, 1], [0.1, 0, 1], [0.1, 0.1, 1], [0, 0.1, 1]]], float)
    stem = {"base": [[0, 0, 0]], "top": [[0, 0, 1]]}
    thin = pp.Plant.from_leaves(np.zeros((0, 4, 3)), branches={**stem, "base_radius": [0.001]})
    leafy = pp.Plant.from_leaves(square, branches={**stem, "base_radius": [1.0]}, leaf_branch=[0])
    block = pp.Plant.combine([thin, leafy], [[0, 0, 0], [5, 0, 0]]).level(5)
    assert block.trees == 2 and block.leaf_tree.tolist() == [1] and len(block.branch_ids) == 0
    return block


@pytest.mark.parametrize("how", sorted(COPIES))
def test_a_copied_plant_has_every_array_bit_for_bit(how):
    for plant in (pp.tree("paper", level=5), pp.tree("big", seed=3, level=6)):
        plant.seed = 11  # a name set after making travels too
        assert_same_plant(plant, COPIES[how](plant))
    block = thin_and_leafy_block()
    assert_same_plant(block, COPIES[how](block))


def test_a_copied_plant_keeps_its_geometry_fixed():
    plant = copy.deepcopy(pp.tree("shrub", level=5))
    with pytest.raises(AttributeError, match="fixed"):
        plant.leaf_areas = np.zeros(len(plant))
    with pytest.raises(ValueError, match="read-only"):
        plant.leaf_vertices[0, 0, 0] = 1.0
    plant.source = "renamed"  # still free


class Labelled(pp.Plant):
    """A plant subclass with an attribute of its own."""

    def __init__(self, core, grower):
        self.grower = grower
        super().__init__(core, source="labelled")


def test_a_subclass_and_its_own_attributes_survive_a_pickle():
    base = pp.tree("paper", level=6)
    plant = Labelled(base._core, grower={"name": "orchard 4"})
    back = pickle.loads(pickle.dumps(plant))
    assert isinstance(back, Labelled) and back.grower == {"name": "orchard 4"}
    assert_same_plant(plant, back)
    with pytest.raises(AttributeError, match="fixed"):
        back.leaf_normals = None


def test_the_light_of_a_copied_scene_is_bit_for_bit_the_originals():
    plant = pp.tree("paper", level=5)
    site = pp.Site(39.47, -0.38)
    scene = pp.Scene(site, plant, solar_times=[9.0, 13.0], ground=pp.Ground(8.0, 1.0))
    kw = {"rings": 16, "sectors": 32, "stacks": 4, "slices": 12, "dome_level": 2}
    lit = pp.illuminate(scene, **kw)
    # The masks kept on the plant (and their threading.Lock) are left out.
    assert "_mask_lock" in vars(plant) and "_mask_cache" in vars(plant)
    copies = {
        "scene pickled after lighting": pickle.loads(pickle.dumps(scene)),
        "scene deep-copied": copy.deepcopy(scene),
        "plant pickled": pp.Scene(
            site,
            pickle.loads(pickle.dumps(plant)),
            solar_times=[9.0, 13.0],
            ground=pp.Ground(8.0, 1.0),
        ),
    }
    fields = [k for k, v in vars(lit).items() if isinstance(v, np.ndarray)]
    assert "front_xyz" in fields and "ground_sky_xyz" in fields
    for what, other in copies.items():
        assert not {"_mask_cache", "_mask_lock", "_light_unkept"} & set(vars(other.plant)), what
        again = pp.illuminate(other, **kw)
        for f in fields:
            assert getattr(again, f).tobytes() == getattr(lit, f).tobytes(), (what, f)


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_a_copied_scene_keeps_its_arrays_read_only(how):
    scene = pp.Scene(
        pp.Site(39.47, -0.38),
        pp.tree("paper", level=6),
        solar_times=[8.0, 12.0],
        sky_calibration=[(20000.0, 60000.0), (25000.0, 80000.0)],
    )
    assert scene.sun_directions.shape == (2, 3)  # a cached array, made again in the copy
    other = COPIES[how](scene)
    for name in ("solar_times", "sky_calibration", "sun_directions"):
        a = getattr(other, name)
        assert a.tobytes() == getattr(scene, name).tobytes()
        with pytest.raises(ValueError, match="read-only"):
            a.flat[0] = 0
    with pytest.raises(AttributeError, match="fixed"):
        other.turbidity = 2.0


def assert_same_table(a, b, what):
    """Every value a table gives, bit for bit (its key too)."""
    assert b.key == a.key, what
    assert b.dome.level == a.dome.level and not b.dome.vertices.flags.writeable, what
    normals = np.array([[0.3, -0.2, 0.9], [1.0, 0.0, 0.0], [0.1, 0.5, -0.8]])
    for name, get in {
        "illuminance_xyz": lambda t: t.illuminance_xyz,
        "direct": lambda t: t.interpolate_plane(normals, xyz=True),
        "neighbours": lambda t: t.interpolate_plane(normals, "neighbours", xyz=True),
        **{f"sector {i}": (lambda t, i=i: t.sector_luminance(i)) for i in (0, 7, 24, 29)},
    }.items():
        want, got = get(a), get(b)
        assert (got.shape, got.tobytes()) == (want.shape, want.tobytes()), (what, name)


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_a_copied_orientation_table_gives_the_originals_values(how, tmp_path):
    scene = pp.Scene(pp.Site(39.47, -0.38), pp.tree("paper", level=5), solar_times=[9.0, 13.0])
    built = scene.table(8, 16, stacks=2, slices=6, dome_level=2)
    built.save(tmp_path / "t.bin")
    loaded = pp.OrientationTable.load(tmp_path / "t.bin", expect=built)
    rng = np.random.default_rng(5)
    vertices = built.dome.vertices.shape[0]
    other = built.with_sky(rng.uniform(0, 9e3, (3, vertices, 3)), rng.uniform(0, 9e4, 3), 0.35)
    assert other.hours == 3 and other.key["sky_hash"] != built.key["sky_hash"]
    for what, table in {"built": built, "loaded": loaded, "with_sky": other}.items():
        assert_same_table(table, COPIES[how](table), what)
    dome = COPIES[how](pp.SkyDome(3))
    assert dome.level == 3 and dome.triangles().tobytes() == pp.SkyDome(3).triangles().tobytes()
    assert dome.vertices.tobytes() == pp.SkyDome(3).vertices.tobytes()


def test_a_scene_pickled_after_its_table_was_built_lights_the_same():
    scene = pp.Scene(pp.Site(39.47, -0.38), pp.tree("paper", level=5), solar_times=[9.0, 13.0])
    table = scene.table(8, 16, stacks=3, slices=12, dome_level=2)
    kw = {"rings": 8, "sectors": 16, "stacks": 3, "slices": 12, "dome_level": 2}
    lit = pp.illuminate(scene, **kw)
    other = pickle.loads(pickle.dumps(scene))
    assert_same_table(table, other.table(8, 16, stacks=3, slices=12, dome_level=2), "scene")
    again = pp.illuminate(other, **kw)
    for f, v in vars(lit).items():
        if isinstance(v, np.ndarray):
            assert getattr(again, f).tobytes() == v.tobytes(), f
