"""Plant meshes in and out: .obj, .ply, .glb round trips, up axes, clear errors."""

import warnings

import numpy as np
import pytest

import polarplane as pp

SITE = pp.Site(39.28583, -0.26917)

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
    back = pp.Plant.load(path)  # no warning: the branches' record is read, or .ply has none
    vertices, clusters = grouped(plant)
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
    if ext == ".ply":  # leaves only
        assert len(back.branch_ids) == 0 and (back.leaf_branch == -1).all()
    else:
        assert_same_branches(back, plant)


def assert_same_branches(back, plant):
    """Every branch record and each leaf's branch, exactly (the record holds doubles)."""
    for name in (
        "branch_ids",
        "branch_parents",
        "branch_lengths",
        "branch_base_radii",
        "branch_top_radii",
        "branch_transforms",
        "branch_bears_leaves",
        "branch_tree",
        "leaf_branch",
    ):
        assert np.array_equal(getattr(back, name), getattr(plant, name)), name
    assert back.trees == plant.trees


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


def _double_ply(path, triangle):
    """A binary .ply of one triangle (3, 3) with float64 coordinates."""
    import struct

    header = (
        "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\n"
        "property double y\nproperty double z\nelement face 1\n"
        "property list uchar int vertex_indices\nend_header\n"
    )
    body = np.asarray(triangle, "<f8").tobytes() + struct.pack("<Biii", 3, 0, 1, 2)
    path.write_bytes(header.encode() + body)
    return path


@pytest.mark.parametrize("size", [1e300, 1e100, 1e-100])
def test_a_float64_ply_face_of_any_size_is_judged_by_its_own_area(tmp_path, size):
    # A 1e300 m triangle in a float64 .ply was refused as of "zero area" (its
    # area and the threshold both overflowed, with RuntimeWarnings, which
    # pytest makes errors); so was a 1e-100 m one, whose 5e-201 m^2 underflowed.
    tri = [[0.0, 0.0, 0.0], [size, 0.0, 0.0], [0.0, size, 0.0]]
    path = _double_ply(tmp_path / "big.ply", tri)
    area = size * size / 2.0
    if size == 1e100:  # 5e199 m^2: a float, and the leaf's area
        assert pp.Plant.load(path).leaf_areas[0] == pytest.approx(area, rel=1e-14)
        return
    want = "too large to represent" if size > 1 else "zero area"
    with pytest.raises(pp.GeometryError, match=want):
        pp.Plant.load(path)
    if size > 1:
        with pytest.raises(pp.GeometryError, match=r"an area of 5\.000e599 m\^2"):
            pp.Plant.load(path)


def test_an_ascii_ply_loads(tmp_path):
    # trimesh reads an ASCII .ply's face properties as a dict of arrays, not
    # the binary one's structured array: loading one (as other tools write
    # them) raised AttributeError "'dict' object has no attribute 'dtype'".
    path = tmp_path / "ascii.ply"
    path.write_text(
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\n"
        "property double z\nelement face 2\nproperty list uchar int vertex_indices\n"
        "property int cluster\nend_header\n0 0 1\n2 0 1\n0 3 1\n0 0 2\n3 0 1 2 7\n3 0 3 1 9\n"
    )
    plant = pp.Plant.load(path)
    # A 2 x 3 right triangle (3 m^2) and a 2 x 1 one standing up (1 m^2),
    # each its own cluster, in the file's order.
    assert sorted(plant.leaf_areas.tolist()) == pytest.approx([1.0, 3.0], rel=1e-12)
    assert len(set(plant.leaf_cluster.tolist())) == 2


def test_an_obj_of_leaves_in_map_coordinates_loads_back(tmp_path):
    # A leaf of 1 dm^2 at UTM-like coordinates (720 km east, 4350 km north):
    # .obj keeps its float64 coordinates exactly, but loading refused it as
    # of "zero area", below 1e-14 of the largest coordinate squared (0.19 m^2).
    square = np.array([[0, 0, 1.0], [0.1, 0, 1.0], [0.1, 0.1, 1.0], [0, 0.1, 1.0]])
    leaves = square[None] + [7.2e5, 4.35e6, 0.0]
    path = pp.Plant.from_leaves(leaves).save(tmp_path / "utm.obj")
    back = pp.Plant.load(path)
    np.testing.assert_array_equal(back.leaf_vertices, leaves)
    assert back.leaf_areas == pytest.approx([0.01], rel=1e-6)


def test_a_glb_keeps_leaves_far_from_the_origin_and_a_ply_warns(tmp_path):
    # glTF positions are float32, which 100 km out keep a corner to 4 mm: the
    # paper tree's 0.17 x 0.09 m rhombi (0.00765 m^2 each, ABOP-style L(l, w)
    # of area l w / 2) came back 4 % off in area, or refused as "not flat";
    # a 1 dm^2 leaf at UTM-like coordinates as "zero area". About their
    # nodes' origin (in the nodes' exact translation) they keep their shape.
    tree = pp.tree("paper", seed=1).placed((1.0e5, 2.0e5, 0.0))
    back = pp.Plant.load(tree.save(tmp_path / "far.glb"))
    np.testing.assert_allclose(back.leaf_areas, 0.17 * 0.09 / 2, rtol=1e-4)
    assert np.abs(back.leaf_vertices - tree.leaf_vertices).max() < 1e-5
    assert np.abs(back.leaf_normals - tree.leaf_normals).max() < 1e-4
    assert len(back.branch_ids) == len(tree.branch_ids)
    square = np.array([[0, 0, 1.0], [0.1, 0, 1.0], [0.1, 0.1, 1.0], [0, 0.1, 1.0]])
    utm = pp.Plant.from_leaves(square[None] + [7.2e5, 4.35e6, 0.0])
    back = pp.Plant.load(utm.save(tmp_path / "utm.glb", up="z"))
    assert back.leaf_areas == pytest.approx([0.01], rel=1e-5)
    # Another reader places the leaves there too (the nodes' translation).
    import trimesh

    scene = trimesh.load(tmp_path / "utm.glb", force="scene")
    corners = scene.to_geometry().vertices
    assert np.abs(corners.mean(axis=0) - [7.2e5 + 0.05, 4.35e6 + 0.05, 1.0]).max() < 1e-6
    # .ply (trimesh writes float32 and no node) says so, naming the way out.
    with pytest.warns(UserWarning, match=r"float32 coordinates.*save as \.obj \(exact\) or \.glb"):
        tree.save(tmp_path / "far.ply")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pp.tree("paper", seed=1).save(tmp_path / "near.ply")


def test_obj_face_lines_may_end_in_a_comment_and_bad_indices_name_their_line(tmp_path):
    # "f 1 2 3 # ..." leaked numpy's ValueError ("invalid literal for int()"),
    # as did a face of plain indices that are not numbers.
    path = tmp_path / "commented.obj"
    path.write_text("v 0 0 1\nv 2 0 1\nv 0 2 1 # a corner\nf 1 2 3 # a leaf\n")
    p = pp.Plant.load(path)
    assert np.allclose(p.leaf_areas, [2.0]) and np.allclose(p.leaf_normals, [[0, 0, 1]])
    bad = tmp_path / "letters.obj"
    bad.write_text("v 0 0 1\nv 2 0 1\nv 0 2 1\nf 1 2 x\n")
    with pytest.raises(pp.GeometryError, match=r"line 4: a face index is not a whole number"):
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


def pentagon(centre):
    """A regular pentagon of radius 5 cm around ``centre``, facing up."""
    a = np.linspace(0, 2 * np.pi, 5, endpoint=False)
    return np.stack([0.05 * np.cos(a), 0.05 * np.sin(a), np.zeros(5)], axis=1) + centre


# Two coplanar triangles sharing an edge in opposite directions: a square's fan.
SQUARE_HALVES = np.array(
    [[[0, 0, 1], [1, 0, 1], [1, 1, 1]], [[0, 0, 1], [1, 1, 1], [0, 1, 1]]], float
)


def mixed_plant():
    """Pentagons, quads and triangles (padded to 5 vertices), the clusters interleaved."""
    quad = np.array([[0, 0, 2], [1, 0, 2], [1, 1, 2], [0, 1, 2]], float)
    tri = SQUARE_HALVES[1] + [0, 0, 2]
    leaves = [
        pentagon([0, 0, 1]),
        quad,
        tri,
        pentagon([1, 0, 3]),
        quad + np.array([3.0, 0, 0]),
        tri + 3,
    ]
    padded = [np.concatenate([v, np.repeat(v[-1:], 5 - len(v), axis=0)]) for v in leaves]
    return pp.Plant.from_leaves(np.stack(padded), clusters=[2, 0, 2, 1, 0, 1])


PLANTS = {
    "pentagon": lambda: pp.Plant.from_leaves(pentagon([0, 0, 1])[None]),
    "square halves": lambda: pp.Plant.from_leaves(SQUARE_HALVES),
    "quads": lambda: pp.Plant.from_leaves(
        [
            [[0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]],
            [[0, 0, 2], [1, 0, 2], [1, 1, 2], [0, 1, 2]],
        ],
        clusters=[0, 1],
    ),
    "mixed": mixed_plant,
    "paper tree": lambda: pp.tree("paper", seed=1).level(3),
    "orchard": lambda: pp.orchard(rows=1, columns=2, spacing=5.0, level=3),
}


@pytest.mark.parametrize("ext", [".obj", ".ply", ".glb"])
@pytest.mark.parametrize("name", list(PLANTS))
def test_a_saved_plant_loads_back_leaf_for_leaf(tmp_path, name, ext):
    # Each leaf comes back whole, in the plant's order, with its vertex order
    # and padding, cluster and tree, so per-leaf results join by index: .ply
    # and .glb say which triangles make which leaf (no pair of triangles is
    # taken for a quad, no pentagon split), .obj keeps polygons.
    plant = PLANTS[name]()
    back = pp.Plant.load(plant.save(tmp_path / f"p{ext}"))
    assert len(back) == len(plant)
    # .obj's coordinates are exact, .ply's and .glb's float32.
    stored = plant.leaf_vertices if ext == ".obj" else plant.leaf_vertices.astype(np.float32)
    assert np.array_equal(back.leaf_vertices, stored.astype(np.float64))
    assert np.array_equal(back.leaf_cluster, plant.leaf_cluster)
    assert np.array_equal(back.leaf_tree, plant.leaf_tree) and back.trees == plant.trees
    if ext == ".obj":
        # Exact coordinates, so the same leaf records to the bit (a level of
        # detail or an orchard carried its leaves' normals, areas and centres
        # turned or scaled, which the reloaded polygons gave again 1e-15 off).
        for field in ("leaf_normals", "leaf_areas", "leaf_centers"):
            assert np.array_equal(getattr(back, field), getattr(plant, field)), field


@pytest.mark.parametrize("ext", [".ply", ".glb"])
def test_another_tools_triangles_are_joined_in_pairs(tmp_path, ext):
    # A file without polarplane's leaf record (here written by trimesh itself):
    # each consecutive pair of triangles that makes a flat convex quad is one
    # leaf, a pentagon's fan a quad and a triangle.
    import trimesh

    tris = np.concatenate([SQUARE_HALVES, SQUARE_HALVES + np.array([0, 0, 1.0])])
    five = pentagon([3, 0, 1])
    fan = np.stack([five[[0, i, i + 1]] for i in range(1, 4)])
    tris = np.concatenate([tris, fan])
    mesh = trimesh.Trimesh(
        tris.reshape(-1, 3), np.arange(3 * len(tris)).reshape(-1, 3), process=False
    )
    path = tmp_path / f"other{ext}"
    (trimesh.Scene(mesh) if ext == ".glb" else mesh).export(path)
    back = pp.Plant.load(path, up="z")
    assert len(back) == 4
    assert np.allclose(back.leaf_areas[:2], 1.0)
    assert np.isclose(back.leaf_areas.sum(), 2 + pp.Plant.from_leaves(five[None]).leaf_areas[0])


def test_an_edited_glb_whose_record_no_longer_fits_is_warned_of(tmp_path):
    # A leaf record that does not describe the mesh (an editor kept the extras
    # but changed the triangles): the record is set aside, with a warning.
    import trimesh

    path = pp.Plant.from_leaves(SQUARE_HALVES).save(tmp_path / "p.glb")
    scene = trimesh.load(path, force="scene", process=False)
    mesh = next(iter(scene.geometry.values()))
    assert mesh.metadata["polarplane"] == {"leaves": [0, 1], "leaf_triangles": [1, 1]}
    mesh.metadata["polarplane"] = {"leaves": [0, 1, 2], "leaf_triangles": [1, 1, 1]}
    scene.export(path)
    with pytest.warns(UserWarning, match=r"'cluster_0': .* not add up to its 2 triangles"):
        back = pp.Plant.load(path)
    assert len(back) == 1 and np.isclose(back.leaf_areas[0], 1.0)
    # One leaf of two triangles, but they no longer start at the same corner.
    mesh.metadata["polarplane"] = {"leaves": [0], "leaf_triangles": [2]}
    mesh.faces = mesh.faces[:, [1, 2, 0]]
    scene.export(path)
    with pytest.warns(UserWarning, match="not the fans its leaf record describes"):
        back = pp.Plant.load(path)
    assert np.isclose(back.leaf_areas.sum(), 1.0)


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
    assert len(back) == 6  # the flat square's halves too: they were two leaves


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


BARE = "depth: 2\nangle: 30\nradius: 0.1\nradius_ratio: 0.8\naxiom: A\nA -> ! F [ & A ] [ ^ A ]\n"


@pytest.mark.parametrize("ext", [".obj", ".glb"])
def test_a_saved_plant_loads_back_with_its_wood(tmp_path, ext):
    # The branches come back from their record (beside the cone meshes, which
    # other tools show), so a reloaded plant is shaded by its wood as before,
    # and a leafless tree between two others keeps its place.
    tree = pp.tree("paper", seed=1).level(3)
    bare = pp.Plant.from_lsystem(BARE)
    block = pp.Plant.combine([tree, bare, tree], offsets=[(-4, 0, 0), (0, 0, 0), (4, 0, 0)])
    assert block.trees == 3 and 1 not in set(block.leaf_tree)
    for up in ("y", "z"):
        back = pp.Plant.load(block.save(tmp_path / f"b{up}{ext}", up=up), up=up)
        assert_same_branches(back, block)
        assert np.array_equal(back.leaf_tree, block.leaf_tree)
    # The same light: every mask the same (.obj's coordinates are exact;
    # .glb's leaves are float32, so its leaves' views agree to rounding).
    ground = pp.Ground(extent=20.0, resolution=1.0)
    lit = [
        pp.illuminate(pp.Scene(SITE, p, 175, [9.0, 12.0], ground=ground), rings=16, sectors=32)
        for p in (block, back)
    ]
    without_wood = pp.illuminate(
        pp.Scene(SITE, block, 175, [9.0, 12.0], ground=ground),
        rings=16,
        sectors=32,
        branches=False,
    )
    if ext == ".obj":
        np.testing.assert_array_equal(lit[1].sky_view_factor, lit[0].sky_view_factor)
        np.testing.assert_array_equal(lit[1].ground_sky_view_factor, lit[0].ground_sky_view_factor)
        # ... and the same light to the bit, sun and sky, front and back.
        np.testing.assert_array_equal(lit[1].front_xyz, lit[0].front_xyz)
        np.testing.assert_array_equal(lit[1].back_xyz, lit[0].back_xyz)
    else:
        np.testing.assert_allclose(lit[1].sky_view_factor, lit[0].sky_view_factor, atol=0.01)
    # ... and the wood does hide something there (the test could fail).
    assert (without_wood.ground_sky_view_factor > lit[0].ground_sky_view_factor + 1e-9).any()
    # A leafless plant on its own: its branches alone.
    alone = pp.Plant.load(bare.save(tmp_path / f"bare{ext}"))
    assert len(alone) == 0 and alone.trees == 1
    assert_same_branches(alone, bare)


def test_ply_holds_leaves_only(tmp_path):
    bare = pp.Plant.from_lsystem(BARE)
    with pytest.raises(pp.GeometryError, match=r"no leaves to write \(.ply holds leaves only\)"):
        bare.save(tmp_path / "bare.ply")
    tree = pp.tree("shrub", seed=1)
    block = pp.Plant.combine([tree, bare, tree], offsets=[(-4, 0, 0), (0, 0, 0), (4, 0, 0)])
    back = pp.Plant.load(block.save(tmp_path / "b.ply"))
    # The leafless tree's wood is not in the file, but its place is: the
    # third tree's leaves stay tree 2 (they were 1, of 2 trees, before).
    assert back.trees == 3 and len(back.branch_ids) == 0
    assert np.array_equal(back.leaf_tree, block.leaf_tree)
    assert np.array_equal(np.unique(back.leaf_tree), [0, 2])


@pytest.mark.parametrize("ext", [".obj", ".ply", ".glb"])
def test_a_block_keeps_its_empty_trees_through_a_file(tmp_path, ext):
    # Level 1 of bare | shrub | bare: BARE's branches are all thinner than
    # twice its thinnest (0.1 and 0.1 * 0.8^2 m), so the first and last
    # trees are left with nothing; the shrub keeps leaves (one per group at
    # least). Its leaves are tree 1 of 3, by the order combined; a file
    # gave them tree 0 of 1.
    bare = pp.Plant.from_lsystem(BARE)
    block = pp.Plant.combine(
        [bare, pp.tree("shrub", seed=1), bare], offsets=[(-4, 0), (0, 0), (4, 0)]
    )
    thin = block.level(1)
    assert len(thin) > 0 and (thin.branch_tree == 1).all() and thin.trees == 3
    back = pp.Plant.load(thin.save(tmp_path / f"b{ext}"))
    assert back.trees == 3
    assert len(back) == len(thin) and (back.leaf_tree == 1).all()
    if ext != ".ply":
        assert_same_branches(back, thin)


def test_another_tools_branches_object_is_warned_of(tmp_path):
    import trimesh

    leaves = trimesh.Trimesh(SQUARE_HALVES.reshape(-1, 3), np.arange(6).reshape(2, 3))
    wood = trimesh.creation.cylinder(radius=0.1, height=1.0)
    scene = trimesh.Scene()
    scene.add_geometry(leaves, geom_name="leaves", node_name="leaves")
    scene.add_geometry(wood, geom_name="branches", node_name="branches")
    scene.export(tmp_path / "other.glb")
    with pytest.warns(UserWarning, match="'branches' object is not read .it carries no branch"):
        plant = pp.Plant.load(tmp_path / "other.glb")
    assert len(plant) == 1 and len(plant.branch_ids) == 0


def test_an_edited_branch_record_is_warned_of_and_set_aside(tmp_path):
    plant = pp.tree("shrub", seed=2)
    text = plant.save(tmp_path / "s.obj").read_text()
    lines = text.splitlines(keepends=True)
    first = next(i for i, line in enumerate(lines) if line.startswith("#@branch "))
    # A line cut short: not read, with the reason.
    cut = "".join([*lines[:first], " ".join(lines[first].split()[:9]) + "\n", *lines[first + 1 :]])
    (tmp_path / "cut.obj").write_text(cut)
    with pytest.warns(UserWarning, match="does not hold 23 numbers"):
        back = pp.Plant.load(tmp_path / "cut.obj")
    assert len(back) == len(plant) and len(back.branch_ids) == 0
    # A parent that is not a branch: the leaves load, the wood is set aside.
    row = lines[first].split()
    row[2] = "99999"
    bad = "".join([*lines[:first], " ".join(row) + "\n", *lines[first + 1 :]])
    (tmp_path / "bad.obj").write_text(bad)
    with pytest.warns(UserWarning, match="branch record does not make branches.*parent id 99999"):
        back = pp.Plant.load(tmp_path / "bad.obj")
    assert len(back) == len(plant) and len(back.branch_ids) == 0


def test_an_edited_leaf_branch_record_is_warned_of(tmp_path):
    # The wood loads, but the leaves lose their branches (levels of detail
    # then group them by cluster): said, not silent.
    plant = pp.tree("paper", seed=1).level(2)
    text = plant.save(tmp_path / "p.obj").read_text()
    cut = [
        " ".join(line.split()[:-1]) if line.startswith("#@leaf_branch") else line
        for line in text.splitlines()
    ]
    (tmp_path / "cut.obj").write_text("\n".join(cut) + "\n")
    with pytest.warns(UserWarning, match="which branch bears each leaf is missing or does not fit"):
        back = pp.Plant.load(tmp_path / "cut.obj")
    assert len(back.branch_ids) == len(plant.branch_ids) and (back.leaf_branch == -1).all()


def test_a_glb_loads_with_the_up_axis_it_was_written_with(tmp_path):
    plant = pp.tree("shrub", seed=1).level(3)
    for up in ("y", "z"):
        back = pp.Plant.load(plant.save(tmp_path / f"{up}.glb", up=up))  # no up given
        np.testing.assert_allclose(back.leaf_vertices, plant.leaf_vertices, atol=ATOL)
        np.testing.assert_array_equal(back.branch_transforms, plant.branch_transforms)
    # An explicit up still wins (here the wrong one: turned).
    turned = pp.Plant.load(tmp_path / "z.glb", up="y")
    assert not np.allclose(turned.leaf_vertices, plant.leaf_vertices, atol=1e-3)


def test_a_file_claiming_a_billion_empty_trees_is_refused(tmp_path):
    # The tree count an .obj records was read as it stood: an edited
    # "#@trees 999999999" gave a plant of a billion trees, and per-tree arrays
    # (Visibility_1's crowns) would be allocated for every one.
    from polarplane.mesh_io import MAX_EMPTY_TREES, OBJ_TREES

    path = pp.orchard("paper", 1, 2).level(3).save(tmp_path / "a.obj")
    text = path.read_text()
    assert f"{OBJ_TREES} 2" in text
    path.write_text(text.replace(f"{OBJ_TREES} 2", f"{OBJ_TREES} {2 + MAX_EMPTY_TREES}"))
    assert pp.Plant.load(path).trees == 2 + MAX_EMPTY_TREES  # a level's empty trees: kept
    path.write_text(text.replace(f"{OBJ_TREES} 2", f"{OBJ_TREES} 999999999"))
    with pytest.raises(pp.GeometryError, match="records 999999999 trees, 999999997 of them"):
        pp.Plant.load(path)
