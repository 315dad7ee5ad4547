"""The lit scene's glTF (polarplane.export): both faces of every leaf, each with its own light."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
import trimesh

import polarplane as pp
from polarplane.export import save_lit_glb, surface_colours
from polarplane.render import LEAF_ALBEDO

SITE = pp.Site(39.28583, -0.26917)


@pytest.fixture(scope="module")
def scene() -> pp.Scene:
    return pp.Scene(SITE, pp.tree("paper", seed=1).level(3), 175, [7, 12])


def _materials(path) -> dict[str, bool]:
    """Each mesh's name and whether its material is double-sided."""
    raw = path.read_bytes()
    doc = json.loads(raw[20 : 20 + struct.unpack("<I", raw[12:16])[0]])
    return {
        m["name"]: doc["materials"][m["primitives"][0]["material"]]["doubleSided"]
        for m in doc["meshes"]
    }


def test_backs_carry_the_back_faces_light(scene, tmp_path):
    light = pp.illuminate(scene, "polar_plane", rings=8, sectors=16)
    path = save_lit_glb(tmp_path / "t.glb", light, 1e-4)
    geo = trimesh.load(path).geometry
    fronts, backs = geo["leaves"], geo["leaf_backs"]
    n = len(scene.plant)
    # The same corners, wound the other way: each triangle faces away from its front twin.
    assert np.array_equal(backs.vertices, fronts.vertices)
    assert np.allclose(backs.face_normals, -fronts.face_normals, atol=1e-5)
    # Fronts face the leaves' front normals (Y-up: ours (x, y, z) is glTF's (x, z, -y)).
    normals = np.asarray(scene.plant.leaf_normals)
    y_up = np.stack([normals[:, 0], normals[:, 2], -normals[:, 1]], axis=1)
    assert np.all(np.sum(fronts.face_normals[::2] * y_up, axis=1) > 0.999)
    for h, label in enumerate(("0700", "1200")):
        lux_f = fronts.vertex_attributes[f"_LUX_{label}"].reshape(n, 4)
        lux_b = backs.vertex_attributes[f"_LUX_{label}"].reshape(n, 4)
        assert np.allclose(lux_f[:, 0], light.front_illuminance[:, h], rtol=1e-6)
        assert np.allclose(lux_b[:, 0], light.back_illuminance[:, h], rtol=1e-6)
        colour = surface_colours(light.back_xyz[:, h], LEAF_ALBEDO, 1e-4)
        got = backs.vertex_attributes[f"_COLOR_{label}"].reshape(n, 4, 4)[:, 0]
        assert np.allclose(got, colour, atol=1e-6)
    # The backs differ from the fronts (a leaf lit from above is darker below).
    assert not np.allclose(lux_f, lux_b)
    # Single-sided leaves, so a viewer shows each side its own colour.
    assert _materials(path) == {
        "leaves": False,
        "leaf_backs": False,
        "branches": True,
        "ground": True,
    }
    raw = path.read_bytes()
    doc = json.loads(raw[20 : 20 + struct.unpack("<I", raw[12:16])[0]])
    assert "KHR_materials_unlit" in doc["extensionsUsed"]
    assert all("KHR_materials_unlit" in m["extensions"] for m in doc["materials"])
    # Loaded back as a plant: the leaves once, not their backs, with the wood.
    back = pp.Plant.load(path)
    assert len(back) == n
    plant = scene.plant
    assert np.array_equal(back.branch_transforms, plant.branch_transforms)
    assert np.array_equal(back.branch_parents, plant.branch_parents)
    assert np.array_equal(back.leaf_branch, plant.leaf_branch)


def test_without_backs_the_leaves_stay_double_sided(scene, tmp_path):
    light = pp.illuminate(scene, "polar_plane", rings=8, sectors=16, back_faces=False)
    path = save_lit_glb(tmp_path / "t.glb", light, 1e-4)
    assert "leaf_backs" not in trimesh.load(path).geometry
    assert _materials(path) == {"leaves": True, "branches": True, "ground": True}


def test_the_lit_leaves_load_back_leaf_for_leaf(tmp_path):
    # The leaves mesh says which triangles make which leaf: two halves of a
    # square stay two leaves and a pentagon (the triangles padded to its 5
    # vertices) one, in the plant's order, as float32 stores them.
    a = np.linspace(0, 2 * np.pi, 5, endpoint=False)
    five = np.stack([0.05 * np.cos(a), 0.05 * np.sin(a), np.ones(5)], axis=1)
    halves = np.array([[[0, 0, 1], [1, 0, 1], [1, 1, 1]], [[0, 0, 1], [1, 1, 1], [0, 1, 1]]], float)
    halves = np.concatenate([halves, np.repeat(halves[:, -1:], 2, axis=1)], axis=1)
    plant = pp.Plant.from_leaves(np.stack([halves[0], five + np.array([2.0, 0, 0]), halves[1]]))
    light = pp.illuminate(pp.Scene(SITE, plant, 175, [12]), "polar_plane", rings=8, sectors=16)
    back = pp.Plant.load(save_lit_glb(tmp_path / "t.glb", light, 1e-4))
    expected = plant.leaf_vertices.astype(np.float32).astype(np.float64)
    assert np.array_equal(back.leaf_vertices, expected)


def test_the_ground_has_the_scenes_albedo(tmp_path):
    """The ground's colours reflect as the illumination's ground did: undoing the filmic
    curve, the luminance factor (0.2126 R + 0.7152 G + 0.0722 B) of every ground vertex's
    colour is the scene's ground_albedo (it was GROUND_ALBEDO's 0.198 whatever the scene)."""
    from polarplane.render import filmic

    plant = pp.tree("paper", seed=1).level(3)
    scene = pp.Scene(SITE, plant, 175, [12], ground_albedo=0.6)
    light = pp.illuminate(scene, "v1", rings=8, sectors=16)
    k = 2e-5  # exposed values well below the curve's shoulder
    ground = trimesh.load(save_lit_glb(tmp_path / "t.glb", light, k)).geometry["ground"]
    shown = ground.vertex_attributes["_COLOR_1200"][:, :3].astype(float)
    x = np.linspace(0.0, 8.0, 200001)
    linear = np.interp(shown, filmic(x), x)  # the curve's inverse
    e = light.ground_sky_xyz[:, 0, 1] + light.ground_sun_illuminance[:, 0]  # Y [lux]
    lit = e > 1000.0  # not the vertex inside the trunk
    factor = linear[lit] @ [0.2126, 0.7152, 0.0722] / (k * e[lit] / np.pi)
    # A brown soil's luminance factor depends a little on the light's colour: measured
    # 0.606 in the (warm) sun, 0.578 in the shade's blue skylight.
    sunlit = light.ground_sun_illuminance[lit, 0] > 0.5 * e[lit]
    np.testing.assert_allclose(factor[sunlit], 0.6, rtol=0.02)
    np.testing.assert_allclose(factor[~sunlit], 0.6, rtol=0.05)


def test_hours_a_minute_apart_are_refused(tmp_path):
    # Their per-hour attributes would take one name (_COLOR_1200) and overwrite.
    plant = pp.tree("paper", seed=1).level(4)
    light = pp.illuminate(pp.Scene(SITE, plant, 175, [12.0, 12.001]), rings=8, sectors=16)
    with pytest.raises(pp.ParameterError, match=r"12 h and 12\.001 h round to the same minute"):
        save_lit_glb(tmp_path / "t.glb", light, 1e-4)


def test_a_lit_blocks_file_loads_back_with_its_clusters_trees_and_wood(tmp_path):
    block = pp.orchard(rows=1, columns=2, spacing=6.0, level=4)
    scene = pp.Scene(SITE, block, 175, [12], ground=pp.Ground(extent=16.0, resolution=1.0))
    light = pp.illuminate(scene, rings=8, sectors=16)
    back = pp.Plant.load(save_lit_glb(tmp_path / "t.glb", light, 1e-4))
    assert back.trees == 2
    for name in ("leaf_cluster", "leaf_tree", "leaf_branch", "branch_tree", "branch_transforms"):
        assert np.array_equal(getattr(back, name), getattr(block, name)), name
    assert len(back.clusters) == len(block.clusters)


def _strict_doc(path) -> dict:
    """The .glb's JSON chunk read by a strict parser: NaN, Infinity and
    -Infinity (which Python's json writes and glTF's parsers refuse) raise."""

    def refuse(token):
        raise ValueError(f"not JSON: {token}")

    raw = path.read_bytes()
    text = raw[20 : 20 + struct.unpack("<I", raw[12:16])[0]].decode()
    return json.loads(text, parse_constant=refuse)


def test_the_files_json_is_strict_and_a_non_finite_exposure_is_refused(scene, tmp_path):
    light = pp.illuminate(scene, "polar_plane", rings=8, sectors=16)
    meta = {"gain": float("inf"), "offset": [1.5, float("nan")], "depth": np.float64(-np.inf)}
    path = save_lit_glb(tmp_path / "t.glb", light, 1e-4, metadata=meta)
    extras = _strict_doc(path)["scenes"][0]["extras"]["polarplane"]
    assert (extras["gain"], extras["offset"], extras["depth"]) == (None, [1.5, None], None)
    assert extras["exposure_m2_per_cd"] == 1e-4
    for exposure in (float("nan"), float("inf"), -1e-4):
        with pytest.raises(pp.ParameterError, match=r"exposure: must be .* \[m\^2/cd\]"):
            save_lit_glb(tmp_path / "u.glb", light, exposure)
