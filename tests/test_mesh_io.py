"""Plant meshes in and out: .obj, .ply, .glb round trips, up axes, clear errors."""

import numpy as np
import pytest

import polarplane as pp

# float32 in .ply and .glb, 8 decimals in .obj: coordinates of a few metres to ~1e-6 m.
ATOL = 2e-6


def grouped(plant):
    """The plant's leaf vertices and clusters in the order a file returns them."""
    order = np.argsort(plant.leaf_cluster, kind="stable")
    return plant.leaf_vertices[order], plant.leaf_cluster[order]


def same_partition(a, b):
    """Do label arrays a and b split the leaves the same way?"""
    pairs = set(zip(a.tolist(), b.tolist(), strict=True))
    return len(pairs) == len(set(a.tolist())) == len(set(b.tolist()))


@pytest.mark.parametrize("ext", [".obj", ".ply", ".glb"])
def test_round_trip_keeps_leaves_and_clusters(tmp_path, ext):
    plant = pp.tree("shrub", seed=4)
    path = plant.save(tmp_path / f"shrub{ext}")
    if ext == ".ply":  # leaves only: nothing left out
        back = pp.Plant.load(path)
    else:
        # The branch cones are not read back, and loading says so.
        with pytest.warns(UserWarning, match="'branches' object is not read"):
            back = pp.Plant.load(path)
    vertices, clusters = grouped(plant)
    # Only the leaves come back (the branch cones are skipped), with their vertex order.
    assert back.leaf_vertices.shape == vertices.shape
    assert np.allclose(back.leaf_vertices, vertices, atol=ATOL)
    assert np.allclose(
        back.leaf_normals,
        plant.leaf_normals[np.argsort(plant.leaf_cluster, kind="stable")],
        atol=1e-4,
    )
    assert np.allclose(back.leaf_areas.sum(), plant.leaf_areas.sum(), rtol=1e-5)
    assert same_partition(back.leaf_cluster, clusters)
    assert len(back.clusters) == len(plant.clusters)


def test_triangle_leaves_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    tris = rng.uniform(-1, 1, size=(50, 3, 3))
    plant = pp.Plant.from_leaves(tris, clusters=np.repeat(np.arange(5), 10))
    for ext in (".obj", ".ply", ".glb"):
        back = pp.Plant.load(plant.save(tmp_path / "new" / f"t{ext}"))  # folder created
        assert back.leaf_vertices.shape == (50, 3, 3)
        assert np.allclose(back.leaf_vertices, tris, atol=ATOL)
        assert list(back.clusters.sizes) == [10] * 5


def test_branches_are_written_as_a_separate_object(tmp_path):
    import trimesh

    plant = pp.tree("shrub", seed=1)
    path = plant.save(tmp_path / "s.glb")
    scene = trimesh.load(path, force="scene")
    assert "branches" in scene.geometry
    cones = scene.geometry["branches"]
    assert len(cones.faces) == 2 * 8 * len(plant.branch_ids)
    assert len(scene.geometry) == len(plant.clusters) + 1
    made = scene.metadata["polarplane"]
    assert made["source"] == "shrub" and made["seed"] == 1 and made["version"] == pp.__version__
    assert made["up"] == "y"


def test_up_axis(tmp_path):
    quad = np.array([[[0, 0, 1], [1, 0, 1], [1, 2, 1], [0, 2, 1]]], float)
    plant = pp.Plant.from_leaves(quad)
    # .glb is Y-up by the glTF specification: written Y-up, read back Z-up by default.
    path = plant.save(tmp_path / "q.glb")
    assert np.allclose(pp.Plant.load(path).leaf_vertices, quad, atol=ATOL)
    # Read as if it were Z-up, the file's coordinates are (x, z, -y) of ours.
    raw = pp.Plant.load(path, up="z").leaf_vertices
    assert np.allclose(raw, quad[..., [0, 2, 1]] * [1, 1, -1], atol=ATOL)
    # An OBJ written Y-up round-trips when read Y-up.
    path = plant.save(tmp_path / "q.obj", up="y")
    assert np.allclose(pp.Plant.load(path, up="y").leaf_vertices, quad, atol=ATOL)
    with pytest.raises(pp.ParameterError, match="up"):
        pp.Plant.load(path, up="x")


def test_a_hand_written_obj_with_groups_and_quads(tmp_path):
    path = tmp_path / "hand.obj"
    path.write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\n"
        "o leafA\nf 1 2 3 4\no leafB\nf 5 6 7\n"
    )
    p = pp.Plant.load(path)
    assert len(p) == 2
    assert len(p.clusters) == 2
    # The quad comes back whole (area 1), the triangle as a quad repeating its last vertex.
    assert sorted(p.leaf_areas.round(12)) == [0.5, 1.0]
    assert np.allclose(p.leaf_normals, [0, 0, 1])


def test_files_without_faces_or_with_bad_faces_are_refused(tmp_path):
    empty = tmp_path / "empty.obj"
    empty.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    with pytest.raises(pp.GeometryError, match="no faces"):
        pp.Plant.load(empty)
    nan = tmp_path / "nan.obj"
    nan.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 0\nf 1 2 3\nf 1 2 4\n")
    with pytest.raises(pp.GeometryError, match=r"face 1 .* non-finite"):
        pp.Plant.load(nan)
    flat = tmp_path / "flat.obj"
    flat.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\n")
    with pytest.raises(pp.GeometryError, match=r"face 1 .* zero area"):
        pp.Plant.load(flat)
    with pytest.raises(pp.ParameterError, match="extension"):
        pp.Plant.load(tmp_path / "x.stl")
    with pytest.raises(pp.ParameterError, match="no such file"):
        pp.Plant.load(tmp_path / "missing.obj")


def test_obj_face_references_and_line_numbers(tmp_path):
    # v/vt/vn references, negative (relative) indices, a group before any object.
    path = tmp_path / "refs.obj"
    path.write_text(
        "# made by hand\nv 0 0 0\nv 2 0 0\nv 0 2 0\nvt 0 0\nvn 0 0 1\n"
        "g one\nf 1/1/1 2/1/1 3/1/1\n"
        "g two\nv 0 0 1\nv 1 0 1\nv 0 1 1\nf -3//1 -2//1 -1//1\n"
    )
    p = pp.Plant.load(path)
    assert np.allclose(p.leaf_areas, [2.0, 0.5])
    assert np.allclose(p.leaf_vertices[1], [[0, 0, 1], [1, 0, 1], [0, 1, 1]])
    assert len(p.clusters) == 2
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\no leaf\nf 1 2 9/1\n")
    with pytest.raises(pp.GeometryError, match="line 5: a face needs 3 or more defined vertices"):
        pp.Plant.load(bad)


def test_other_readers_read_our_obj(tmp_path):
    # trimesh, an independent reader, sees each quad leaf as two triangles, plus the cones.
    import trimesh

    plant = pp.tree("shrub", seed=1)
    path = plant.save(tmp_path / "s.obj")
    mesh = trimesh.load(path, force="mesh", process=False)
    assert len(mesh.faces) == 2 * len(plant) + 2 * 8 * len(plant.branch_ids)
    assert mesh.area == pytest.approx(
        plant.leaf_areas.sum() + trimesh.Trimesh(*plant.branch_mesh(8)).area, rel=1e-6
    )


@pytest.mark.parametrize("ext", [".ply", ".glb", ".obj"])
def test_triangles_that_make_no_leaf_as_a_quad_load_as_triangles(tmp_path, ext):
    # A dart (the pair's union is concave) and a bent card (not flat): valid
    # triangles, so they load back as the triangles they are, not as quads
    # the plant would refuse.
    dart = [[[0, 0, 1], [2, 0, 1], [0.5, 0.5, 1]], [[0, 0, 1], [0.5, 0.5, 1], [0, 2, 1]]]
    card = [[[5, 0, 1], [6, 0, 1], [6, 1, 1.5]], [[5, 0, 1], [6, 1, 1.5], [5, 1, 1]]]
    flat = [[[9, 0, 1], [10, 0, 1], [10, 1, 1]], [[9, 0, 1], [10, 1, 1], [9, 1, 1]]]
    plant = pp.Plant.from_leaves(np.array(dart + card + flat, float))
    back = pp.Plant.load(plant.save(tmp_path / f"t{ext}"))
    assert np.isclose(back.leaf_areas.sum(), plant.leaf_areas.sum(), rtol=1e-6)
    assert len(back) in (5, 6)  # the flat square may come back as one quad


def test_a_concave_leaf_in_a_file_names_the_file(tmp_path):
    path = tmp_path / "bad.obj"
    path.write_text("v 0 0 1\nv 2 0 1\nv 0 2 1\nv 0.5 0.5 1\nf 1 2 4 3\n")
    with pytest.raises(pp.GeometryError, match=r"bad\.obj: leaf 0: is not convex"):
        pp.Plant.load(path)


@pytest.mark.parametrize("name", ["ground", "leaf_backs"])
def test_an_obj_reads_a_lit_scenes_ground_and_backs_as_no_leaves(tmp_path, name):
    # The objects a lit scene's files hold besides the leaves are skipped in
    # .obj as in .ply and .glb; the indices after them still count their
    # vertices.
    path = tmp_path / "lit.obj"
    path.write_text(
        f"o {name}\nv -5 -5 0\nv 5 -5 0\nv 5 5 0\nv -5 5 0\nf 1 2 3 4\n"
        "o leaves\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\nf 5 6 7 8\n"
    )
    plant = pp.Plant.load(path)
    assert len(plant) == 1 and plant.leaf_areas.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(plant.leaf_centers, [[0.5, 0.5, 1.0]])
