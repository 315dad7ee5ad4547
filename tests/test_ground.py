"""The ground: a perturbed quad mesh on z = 0 (paper §4)."""

import copy
import pickle

import numpy as np
import pytest

import polarplane as pp


def test_same_seed_same_mesh_other_seed_other_mesh():
    a = pp.Ground(extent=10.0, resolution=0.5, perturbation=0.1, height_jitter=0.02, seed=3)
    b = pp.Ground(extent=10.0, resolution=0.5, perturbation=0.1, height_jitter=0.02, seed=3)
    c = pp.Ground(extent=10.0, resolution=0.5, perturbation=0.1, height_jitter=0.02, seed=4)
    assert a.vertices.tobytes() == b.vertices.tobytes()
    assert not np.array_equal(a.vertices, c.vertices)
    assert np.array_equal(a.quads, c.quads)


def test_extent_counts_and_boundary():
    g = pp.Ground(extent=8.0, resolution=0.5, perturbation=0.2, seed=1)
    assert g.cells == 16
    assert g.vertices.shape == (17 * 17, 3) and g.quads.shape == (256, 4)
    assert g.triangles.shape == (512, 3)
    assert np.allclose(g.vertices[:, :2].min(axis=0), -4.0)
    assert np.allclose(g.vertices[:, :2].max(axis=0), 4.0)
    assert np.all(g.vertices[:, 2] == 0.0)  # exactly on z = 0 without height jitter
    # The boundary stays on the square; the quads tile it: total area = extent^2.
    assert g.area == pytest.approx(64.0, rel=1e-12)
    tri = g.vertices[g.triangles]
    tri_area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    assert tri_area.sum() == pytest.approx(64.0, rel=1e-12)


def test_vertices_move_within_the_perturbation():
    g = pp.Ground(extent=6.0, resolution=1.0, perturbation=0.3, height_jitter=0.05, seed=2)
    t = np.linspace(-3.0, 3.0, 7)
    x, y = np.meshgrid(t, t, indexing="xy")
    grid = np.stack([x.ravel(), y.ravel()], axis=1)
    moves = g.vertices[:, :2] - grid
    assert np.abs(moves).max() <= 0.3
    assert np.abs(moves).max() > 0.15  # they do move
    assert np.abs(g.vertices[:, 2]).max() <= 0.05
    interior = np.abs(moves).sum(axis=1) > 0
    assert interior.sum() == 25


def test_quads_face_up_and_normals_are_unit():
    g = pp.Ground(extent=5.0, resolution=0.25, perturbation=0.12, height_jitter=0.03, seed=5)
    assert np.all(g.quad_normals[:, 2] > 0.5)
    assert np.allclose(np.linalg.norm(g.normals, axis=1), 1.0)
    assert np.all(g.normals[:, 2] > 0.9)  # averaged over neighbours: close to +z
    flat = pp.Ground(extent=5.0, resolution=0.25, perturbation=0.1, seed=5)
    assert np.allclose(flat.normals, [0, 0, 1]) and np.allclose(flat.quad_normals, [0, 0, 1])
    # Counter-clockwise seen from above: the signed area of every triangle is positive.
    tri = g.vertices[g.triangles]
    signed = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])[:, 2]
    assert np.all(signed > 0)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"extent": 0.0}, "extent"),
        ({"resolution": -1.0}, "resolution"),
        ({"perturbation": 0.3, "resolution": 0.5}, "perturbation"),
        ({"height_jitter": -0.1}, "height_jitter"),
        ({"seed": -2}, "seed"),
        ({"extent": 1000.0, "resolution": 0.01}, "resolution"),
    ],
)
def test_bad_parameters_are_refused(kwargs, name):
    with pytest.raises(pp.ParameterError, match=name):
        pp.Ground(**kwargs)


def test_a_grounds_inputs_cannot_change_once_it_is_made():
    # Its mesh is made from them once: a new extent or seed set afterwards
    # left the old vertices under it, and the light of the leaves read the
    # ground's grid from the new extent and cells while its masks kept the
    # old mesh (and the tables' metadata named the new values).
    g = pp.Ground(extent=4.0, resolution=1.0, seed=2)
    for name, value in [
        ("extent", 8.0),
        ("resolution", 0.5),
        ("cells", 8),
        ("perturbation", 0.0),
        ("height_jitter", 0.1),
        ("seed", 3),
        ("vertices", np.zeros((25, 3))),
        ("quads", g.quads[:1]),
        ("normals", g.normals),
    ]:
        with pytest.raises(AttributeError, match=f"{name}: a Ground's inputs are fixed"):
            setattr(g, name, value)
    assert g.extent == 4.0 and g.cells == 4 and g.seed == 2


def test_a_fixed_input_cannot_be_deleted_either():
    # Setting one raised AttributeError, but del took it away, leaving a
    # Ground, Scene or Plant without it (repr and lighting then failed).
    g = pp.Ground(extent=4.0, resolution=1.0)
    quad = np.array([[[0, 0, 1], [0.1, 0, 1], [0.1, 0.1, 1], [0, 0.1, 1.0]]])
    plant = pp.Plant.from_leaves(quad)
    scene = pp.Scene(pp.Site(45.0, 5.0), plant, 172, [12.0], ground=g)
    fixed_inputs = [(g, "extent"), (g, "vertices"), (scene, "turbidity"), (plant, "leaf_areas")]
    for value, name in fixed_inputs:
        fixed = f"{name}: a {type(value).__name__}'s inputs are fixed"
        with pytest.raises(AttributeError, match=fixed):
            delattr(value, name)
    assert g.extent == 4.0 and scene.turbidity == 3.0 and len(plant.leaf_areas) == 1
    del plant.source  # what made it stays free


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_a_copied_ground_keeps_its_mesh_read_only(how):
    # numpy's pickles and deep copies of a read-only array are writeable, so
    # a copy's mesh could be edited under the masks and light kept for it.
    ground = pp.Ground(extent=4.0, resolution=1.0, height_jitter=0.05, seed=2)
    other = pickle.loads(pickle.dumps(ground)) if how == "pickle" else copy.deepcopy(ground)
    names = ["vertices", "quads", "triangles", "normals", "quad_normals", "quad_areas"]
    for name in names:
        a = getattr(other, name)
        assert a.tobytes() == getattr(ground, name).tobytes()
        with pytest.raises(ValueError, match="read-only"):
            getattr(ground, name).flat[0] = 0
        with pytest.raises(ValueError, match="read-only"):
            a.flat[0] = 0
    with pytest.raises(AttributeError, match="fixed"):
        other.extent = 3.0
