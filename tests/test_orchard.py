"""Several plants as one (Plant.combine, pp.orchard): placed exactly, and shading each other."""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pandas as pd
import pytest

import polarplane as pp
from polarplane import _core
from polarplane.cli import main
from polarplane.errors import ParameterError
from polarplane.illuminate import relative_errors
from polarplane.report import build_plant
from polarplane.scene_file import load_scene_file

SITE = pp.Site(39.28583, -0.26917)


def _turned(v: np.ndarray, degrees: float) -> np.ndarray:
    a = np.radians(degrees)
    r = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    return v @ r.T


def test_placed_turns_then_moves_everything():
    p = pp.tree("paper", seed=1).level(3)
    q = p.placed((3.0, -4.0, 0.5), rotation=30.0)
    move = np.array([3.0, -4.0, 0.5])
    assert np.allclose(q.leaf_vertices, _turned(p.leaf_vertices, 30.0) + move, atol=1e-12)
    assert np.allclose(q.leaf_centers, _turned(p.leaf_centers, 30.0) + move, atol=1e-12)
    assert np.allclose(q.leaf_normals, _turned(p.leaf_normals, 30.0), atol=1e-12)
    assert np.allclose(q.branch_tops(), _turned(p.branch_tops(), 30.0) + move, atol=1e-12)
    # Each record is the moved polygon's own (as from_leaves and a reloaded
    # .obj give it), so the area is kept to rounding, not carried over.
    np.testing.assert_allclose(q.leaf_areas, p.leaf_areas, rtol=1e-12)
    again = pp.Plant.from_leaves(q.leaf_vertices)
    for field in ("leaf_normals", "leaf_areas", "leaf_centers"):
        assert np.array_equal(getattr(again, field), getattr(q, field)), field
    assert q.trees == 1 and np.all(q.leaf_tree == 0)
    assert q.source == p.source


def test_combine_renumbers_and_checks_its_input():
    a, b = pp.tree("paper", seed=1).level(3), pp.tree("shrub", seed=2).level(2)
    c = pp.Plant.combine([a, b], [(0, 0), (6, 0)])
    assert len(c) == len(a) + len(b) and c.trees == 2
    assert np.array_equal(c.leaf_tree, np.repeat([0, 1], [len(a), len(b)]))
    assert len(set(c.branch_ids)) == len(c.branch_ids)
    assert len(c.clusters) == len(a.clusters) + len(b.clusters)
    # A leaf's branch is one of its own tree's branches.
    first_b = int(a.branch_ids.max()) + 1
    assert np.all(c.leaf_branch[len(a) :] >= first_b)
    assert np.all(c.leaf_branch[: len(a)] < first_b)
    # Combined again, the trees keep counting.
    assert pp.Plant.combine([c, a]).trees == 3
    for bad in (
        lambda: pp.Plant.combine([]),
        lambda: pp.Plant.combine([a, "tree"]),
        lambda: pp.Plant.combine([a, b], [(0, 0, 0)]),
        lambda: pp.Plant.combine([a, b], rotations=[0.0]),
        lambda: pp.Plant.combine([a, b], [(0, 0), (np.nan, 0)]),
    ):
        with pytest.raises(ParameterError):
            bad()


def test_orchard_layout_seeds_and_levels():
    o = pp.orchard("paper", rows=3, columns=3, spacing=(4.0, 6.0), seed=5, level=3, turn=False)
    assert o.trees == 9 and o.seed == 5
    for t in range(9):
        r, c = divmod(t, 3)
        lone = pp.tree("paper", seed=5 + t).level(3)
        own = o.leaf_tree == t
        want = lone.leaf_centers + np.array([(c - 1) * 4.0, (r - 1) * 6.0, 0.0])
        assert np.allclose(o.leaf_centers[own], want, atol=1e-12)
    # Turned trees: the same seeds give the same block, a new seed another.
    a, b = pp.orchard(rows=1, columns=2, level=3), pp.orchard(rows=1, columns=2, level=3)
    assert np.array_equal(a.leaf_vertices, b.leaf_vertices)
    assert not np.array_equal(
        a.leaf_vertices, pp.orchard(rows=1, columns=2, level=3, seed=9).leaf_vertices
    )
    # The middle of an odd block stands at the origin; its level of detail thins each tree.
    mid = pp.orchard(rows=3, columns=3, level=3, turn=False)
    lo, hi = (
        np.min(mid.leaf_vertices[mid.leaf_tree == 4], axis=(0, 1)),
        np.max(mid.leaf_vertices[mid.leaf_tree == 4], axis=(0, 1)),
    )
    assert lo[0] < 0 < hi[0] and lo[1] < 0 < hi[1]
    thin = pp.orchard(rows=2, columns=2, level=1).level(2)
    assert thin.trees == 4 and np.all(np.bincount(thin.leaf_tree) > 0)
    grown = pp.orchard(lambda s: pp.tree("shrub", s).level(2), rows=1, columns=2)
    assert grown.trees == 2 and grown.source.startswith("orchard of 1 x 2 shrub")
    for bad in (
        {"rows": 0},
        {"columns": 2.5},
        {"spacing": 0.0},
        {"spacing": (1.0, -1.0)},
        {"rows": 30, "columns": 30},
    ):
        with pytest.raises(ParameterError):
            pp.orchard(**{"level": 3, **bad})


def _masks(plant: pp.Plant, leaves: np.ndarray, owner: np.ndarray) -> np.ndarray:
    occ = _core.OcclusionScene(
        np.ascontiguousarray(plant.leaf_vertices), np.zeros((0, 9)), len(plant)
    )
    m, _ = occ.masks(
        np.ascontiguousarray(plant.leaf_centers[leaves]),
        np.ascontiguousarray(plant.leaf_normals[leaves]),
        owner.astype(np.uint32),
        16,
        32,
    )
    return np.asarray(m)


def _bits(mask: np.ndarray) -> int:
    return int(np.unpackbits(mask.view(np.uint8)).sum())


def test_neighbours_only_add_occlusion_and_the_middle_tree_sees_least_sky():
    o = pp.orchard(rows=3, columns=3, spacing=4.0, level=2)
    middle = np.flatnonzero(o.leaf_tree == 4)
    # The middle tree on its own: its leaves, placed where they stand in the block.
    lone = pp.Plant.from_leaves(o.leaf_vertices[middle])
    alone = _masks(lone, np.arange(len(middle)), np.arange(len(middle)))
    among = _masks(o, middle, middle)
    # Exact masks: every sector hidden by the tree itself is hidden in the block,
    # and the neighbours hide more.
    assert np.all(among & alone == alone)
    assert np.count_nonzero(among) > np.count_nonzero(alone)
    # And the light: the sky view factors through the whole pipeline.
    kw = {"rings": 16, "sectors": 32, "ground": False, "back_faces": False}
    solo = pp.illuminate(pp.Scene(SITE, lone, 175, [12]), **kw)
    block = pp.illuminate(pp.Scene(SITE, o, 175, [12]), **kw)
    svf_block = block.sky_view_factor[middle]
    assert np.all(svf_block <= solo.sky_view_factor + 1e-12)
    assert svf_block.mean() < solo.sky_view_factor.mean() - 0.02
    # Sectors the neighbours hide, per leaf of each tree: most for the middle
    # tree (8 neighbours), more for the edges' (5) than the corners' (3).
    extra = []
    for t in range(9):
        own = np.flatnonzero(o.leaf_tree == t)
        part = pp.Plant.from_leaves(o.leaf_vertices[own])
        solo_bits = _bits(_masks(part, np.arange(len(own)), np.arange(len(own))))
        extra.append((_bits(_masks(o, own, own)) - solo_bits) / len(own))
    assert extra[4] > max(extra[:4] + extra[5:])
    assert np.mean([extra[t] for t in (0, 2, 6, 8)]) < np.mean([extra[t] for t in (1, 3, 5, 7)])
    # The reference agrees on a block as on one tree (polar_plane at its defaults).
    small = pp.orchard(rows=3, columns=3, spacing=4.0, level=3)
    noon = pp.Scene(SITE, small, 175, [12])
    ref = pp.illuminate(noon, "raycast", raycast_samples=(64, 128), ground=False, back_faces=False)
    pol = pp.illuminate(noon, ground=False, back_faces=False)
    err = relative_errors(pol.sky_illuminance, ref.sky_illuminance)
    assert err["mean"] < 0.03 and err["pairs"] > 0.99 * len(small), err
    # The heuristics were fitted on one tree: they say so.
    with pytest.warns(UserWarning, match="this plant is 2 trees"):
        pp.illuminate(pp.Scene(SITE, pp.orchard(rows=1, columns=2, level=3), 175, [12]), "v1")
    df = block.to_dataframe()
    assert sorted(df["tree"].unique()) == list(range(9))


def test_v1_shades_each_tree_by_its_neighbours_as_the_exact_method_does():
    # An east-west row of three trees. The light each tree loses to its
    # neighbours (its leaves' sky and sun in the row over the same tree lit
    # alone) by polar_plane, and by v1, whose crowns are balls on the sun's
    # path: the west tree in the morning, the east one in the evening, and
    # little at noon. Taken as one crown the row gave the east tree 8.5 %
    # more light at 7 h than alone (the exact method: 2.1 % less).
    row = pp.orchard(rows=1, columns=3, level=3)
    kw = {"ground": False, "back_faces": False, "rings": 16, "sectors": 32}
    alone = [pp.Plant.from_leaves(row.leaf_vertices[row.leaf_tree == t]) for t in range(3)]

    def light(plant: pp.Plant, method: str, hour: int) -> float:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # v1 on several trees says so
            r = pp.illuminate(pp.Scene(SITE, plant, 175, [hour]), method, **kw)
        return (r.sky_illuminance + r.sun_illuminance)[:, 0] * plant.leaf_areas

    for hour in (7, 12, 17):
        lost = {}
        for method in ("polar_plane", "v1"):
            e = light(row, method, hour)
            lost[method] = np.array(
                [
                    1 - e[row.leaf_tree == t].sum() / light(alone[t], method, hour).sum()
                    for t in range(3)
                ]
            )
        exact, v1 = lost["polar_plane"], lost["v1"]
        assert np.abs(v1 - exact).max() < 0.06, (hour, exact, v1)
        assert np.all(v1 > -0.005), (hour, v1)  # no tree gains from its neighbours
        if hour != 12:
            shaded = 0 if hour == 7 else 2  # the tree on the side away from the sun
            assert exact[shaded] > 0.05 and v1[shaded] > 0.05, (hour, exact, v1)
            assert exact[2 - shaded] < 0.03 and v1[2 - shaded] < 0.03, (hour, exact, v1)


def test_light_command_lights_an_orchard(tmp_path, capsys):
    out = tmp_path / "o.csv"
    code = main(
        [
            "light",
            "--orchard",
            "1x2",
            "--spacing",
            "4,5",
            "--hours",
            "8,12",
            "--rings",
            "8",
            "--sectors",
            "16",
            "--mask-samples",
            "1",
            "-o",
            str(out),
        ]
    )
    assert code == 0
    table = pd.read_csv(out)
    assert sorted(table["tree"].unique()) == [0, 1]
    text = capsys.readouterr().out
    assert "per tree" in text
    # Units in the headers survive rich's markup.
    assert "sky [lux]" in text and "DLI [mol/m2/d]" in text and "x [m]" in text
    for bad in ("3", "2x", "0x3"):
        assert main(["light", "--orchard", bad, "-o", str(out)]) == 2
        assert "--orchard: " in capsys.readouterr().err
    assert main(["light", "--orchard", "2x2", "--spacing", "-1", "-o", str(out)]) == 2
    assert "--spacing: must be U or U,V in metres > 0 (within a row" in capsys.readouterr().err
    for lone in (["--spacing", "3"], ["--row-azimuth", "0"], ["--identical"]):
        assert main(["light", *lone, "-o", str(out)]) == 2
        assert "only with --orchard" in capsys.readouterr().err
    assert main(["light", "--level", "17", "-o", str(out)]) == 2
    assert "--level: " in capsys.readouterr().err
    # North-south rows of thinned trees; the heuristics' warning as one line.
    args = ["light", "--orchard", "1x2", "--row-azimuth", "0", "--level", "3", "--hours", "12"]
    small = ["--rings", "8", "--sectors", "16", "--method", "v1", "-o", str(out)]
    assert main(args + small) == 0
    table = pd.read_csv(out)
    assert table["leaf"].nunique() == len(pp.orchard(rows=1, columns=2, level=3))
    trunk = [table[table["tree"] == k][["x_m", "y_m"]].mean() for k in (0, 1)]
    assert abs(trunk[1]["y_m"] - trunk[0]["y_m"]) > 3.0 > abs(trunk[1]["x_m"] - trunk[0]["x_m"])
    assert "polarplane light: warning: v1: the heuristics were fitted on one tree" in (
        capsys.readouterr().err
    )
    # --identical: one plant, unturned, at every position; the trees differ by place only.
    same = ["light", "--orchard", "1x2", "--identical", "--level", "3", "--hours", "12"]
    assert main(same + small) == 0
    table = pd.read_csv(out)
    one = table[table["tree"] == 0].sort_values("leaf")
    two = table[table["tree"] == 1].sort_values("leaf")
    assert len(one) == len(two) == len(pp.tree("paper", seed=1, level=3))
    shift = two["x_m"].to_numpy() - one["x_m"].to_numpy()
    assert np.allclose(shift, 5.0) and np.allclose(two["z_m"].to_numpy(), one["z_m"].to_numpy())
    assert "x [m]" in capsys.readouterr().out
    # One plant for every position needs one seed, even the last one.
    top = ["--seed", str(2**64 - 1), "--orchard", "1x2", "--identical", "--level", "3"]
    assert main(["light", *top, "--hours", "12", *small]) == 0
    capsys.readouterr()
    # Each crown's centre, as the table's leaves give it (5 m apart along x).
    trees = pp.illuminate(
        pp.Scene(SITE, pp.orchard(pp.tree("paper", 1, 3), 1, 2, 5.0, turn=False), 175, [12]),
        rings=8,
        sectors=16,
    ).tree_dataframe()
    assert trees["x_m"].diff().iloc[1] == pytest.approx(5.0)
    assert trees["y_m"].iloc[0] == pytest.approx(trees["y_m"].iloc[1])


def test_scene_file_plants_an_orchard(tmp_path):
    scene = tmp_path / "orchard.toml"
    scene.write_text(
        """
[time]
solar_times = [9, 12]
[plant]
preset = "paper"
level = 3
orchard = [2, 2]
spacing = [4.0, 6.0]
[polar_plane]
rings = 8
sectors = 16
[illumination]
method = "polar_plane"
compare = ["polar_plane"]
reference = "polar_plane"
[camera]
width = 160
height = 100
spp = 1
[output]
folder = "result"
strip = []
animation = false
plots = false
table = ["csv"]
gltf = false
sky = false
"""
    )
    spec = load_scene_file(scene)
    assert spec.plant.orchard == (2, 2) and spec.plant.spacing == (4.0, 6.0)
    assert "orchard of 2 x 2" in spec.plant.label
    plant = build_plant(spec)
    assert plant.trees == 4
    lone = pp.tree("paper", seed=2).level(3)
    assert np.isclose(plant.leaf_areas[plant.leaf_tree == 1].sum(), lone.leaf_areas.sum())
    # identical = true: the seed's one tree at every position, unturned.
    twin = tmp_path / "identical.toml"
    twin.write_text(scene.read_text().replace("level = 3", "level = 3\nidentical = true"))
    same = load_scene_file(twin)
    assert "identical trees" in same.plant.label
    block = build_plant(same)
    one = pp.tree("paper", seed=1).level(3)
    for t in range(4):
        assert np.isclose(block.leaf_areas[block.leaf_tree == t].sum(), one.leaf_areas.sum())
    out = tmp_path / "result"
    assert main(["run", str(scene), "--quiet", "--out", str(out)]) == 0
    table = pd.read_csv(out / "leaves.csv")
    assert sorted(table["tree"].unique()) == [0, 1, 2, 3]
    page = (out / "index.html").read_text()
    assert "orchard of 2 x 2" in page
    # One method lit: no table of errors of polar_plane against itself.
    assert "Times and errors per method" not in page and "illumination [s]" in page
    # Four crowns in the noon frame: green pixels spread over the width.
    from PIL import Image

    img = np.asarray(Image.open(out / "frames" / "hour_1200.png").convert("RGB"), dtype=int)
    green = (img[..., 1] > img[..., 0] + 10) & (img[..., 1] > img[..., 2] + 10)
    cols = np.flatnonzero(green.any(axis=0))
    assert cols.size and cols.max() - cols.min() > 0.3 * img.shape[1]
    turned = tmp_path / "turned.toml"
    turned.write_text("[plant]\norchard = [1, 3]\nrow_azimuth = 0\n")
    assert load_scene_file(turned).plant.row_azimuth == 0.0
    assert "rows towards 0 deg" in load_scene_file(turned).plant.label
    for bad in (
        "orchard = [0, 2]",
        "orchard = 3",
        'orchard = [2, 2]\nspacing = "5"',
        "row_azimuth = 0",
    ):
        bad_file = tmp_path / "bad.toml"
        bad_file.write_text(f"[plant]\n{bad}\n")
        with pytest.raises(ParameterError, match=r"\[plant\] (orchard|spacing|row_azimuth)"):
            load_scene_file(bad_file)
    lonely = tmp_path / "lonely.toml"
    lonely.write_text("[plant]\nspacing = 4.0\n")
    with pytest.raises(ParameterError, match="with orchard"):
        load_scene_file(lonely)
    # Named as docs/scenes.md does: along the rows and across them, not x and y,
    # which they are only for the default east-west rows.
    bad_file.write_text("[plant]\norchard = [2, 2]\nrow_azimuth = 0\nspacing = [4, -1]\n")
    with pytest.raises(ParameterError, match=r"\[u, v\] \[m\] \(within a row, between rows\)"):
        load_scene_file(bad_file)


def test_the_orchard_example_parses():
    from pathlib import Path

    spec = load_scene_file(Path(__file__).resolve().parents[1] / "examples" / "orchard.toml")
    assert spec.plant.orchard == (3, 3) and spec.plant.spacing == (5.0, 5.0)
    assert spec.plant.level == 1


def test_levels_of_a_block_thin_each_tree_as_on_its_own():
    # Two presets of different thinnest branches: each keeps its own cut.
    a, b = pp.tree("paper", seed=1), pp.tree("shrub", seed=2)
    c = pp.Plant.combine([a, b], [(0, 0), (8, 0)])
    for k in (1, 2, 3):
        thin = c.level(k)
        for t, part in enumerate((a, b)):
            own = part.level(k)
            assert np.count_nonzero(thin.leaf_tree == t) == len(own)
            assert np.count_nonzero(thin.branch_tree == t) == len(own.branch_ids)
            assert np.isclose(thin.leaf_areas[thin.leaf_tree == t].sum(), own.leaf_areas.sum())
    block, direct = pp.orchard(rows=2, columns=2).level(2), pp.orchard(rows=2, columns=2, level=2)
    assert np.array_equal(block.leaf_tree, direct.leaf_tree)
    assert np.allclose(block.leaf_vertices, direct.leaf_vertices, atol=1e-9)


def test_a_leafless_tree_still_counts():
    t = pp.tree("paper", seed=1).level(3)
    bare = pp.Plant.from_lsystem(
        "depth: 3\nangle: 30\nradius: 0.1\nradius_ratio: 0.8\naxiom: A\nA -> ! F [ & A ] [ ^ A ]\n"
    )
    assert len(bare) == 0 and len(bare.branch_ids) > 0 and bare.trees == 1
    three = pp.Plant.combine([t, bare, t])
    assert three.trees == 3 and sorted(set(three.leaf_tree)) == [0, 2]
    assert set(three.branch_tree) == {0, 1, 2}
    # Combined in steps, the numbering is the same.
    steps = pp.Plant.combine([pp.Plant.combine([t, bare]), t])
    assert np.array_equal(steps.leaf_tree, three.leaf_tree) and steps.trees == 3


def test_a_level_keeps_every_tree_even_one_left_empty():
    # Two leafless one-branch trees (radius 1 mm and 1 m): each branch is its
    # tree's thinnest, so any level drops it (thinner than 2^k times
    # itself), and the block then holds nothing; it is still 2 trees.
    def rod(radius):
        one = {"base": [[0, 0, 0]], "top": [[0, 0, 1]], "base_radius": [radius]}
        return pp.Plant.from_leaves(np.zeros((0, 4, 3)), branches=one)

    block = pp.Plant.combine([rod(0.001), rod(1.0)], offsets=[(0, 0), (3, 0)])
    assert block.trees == 2 and np.array_equal(block.branch_tree, [0, 1])
    for k in (1, 12):
        thin = block.level(k)
        assert len(thin.branch_ids) == 0 and thin.trees == 2
        assert pickle.loads(pickle.dumps(thin)).trees == 2
    # A real block: each leaf a level keeps is one of the finest plant's,
    # scaled about its centre (so found there) and in the same tree.
    grove = pp.orchard("paper", rows=2, columns=2, spacing=5.0)
    finest = grove.leaf_centers
    for k in (1, 3, 6, 12):
        thin = grove.level(k)
        assert thin.trees == grove.trees == 4
        nearest = np.array([np.argmin(((finest - c) ** 2).sum(axis=1)) for c in thin.leaf_centers])
        assert np.allclose(finest[nearest], thin.leaf_centers, atol=1e-9)
        assert np.array_equal(thin.leaf_tree, grove.leaf_tree[nearest])


def test_empty_plants_are_not_combined_into_trees():
    # Two empty plants (no leaves, no branches) made a plant of trees == 1,
    # one tree out of nothing; an empty plant last was not counted, first it
    # was: (empty, t) made 2 trees, (t, empty) 1.
    empty = pp.Plant.from_lsystem("axiom: A\n")
    t = pp.tree("paper", seed=1).level(3)
    assert len(empty) == 0 and len(empty.branch_ids) == 0
    for parts, i in (([empty, empty], 0), ([t, empty], 1), ([empty, t], 0)):
        with pytest.raises(ParameterError, match=rf"^plants: plant {i} of 2 has no leaves and no"):
            pp.Plant.combine(parts)
    with pytest.raises(ParameterError, match=r"^preset: tree \(0, 0\) \(seed 1\).*no leaves"):
        pp.orchard(lambda seed: empty, 2, 2)
    # Alone it is itself: moved, still empty, one plant.
    moved = empty.placed((1.0, 2.0, 0.0), 30.0)
    assert len(moved) == 0 and len(moved.branch_ids) == 0 and moved.trees == 1


def test_rows_turn_to_their_azimuth():
    east = pp.orchard(rows=1, columns=3, spacing=(5.0, 7.0), level=3, turn=False)
    north = pp.orchard(rows=1, columns=3, spacing=(5.0, 7.0), level=3, turn=False, row_azimuth=0.0)
    # North-south rows: the block turned a quarter turn counter-clockwise (x -> y).
    assert np.allclose(north.leaf_centers, _turned(east.leaf_centers, 90.0), atol=1e-9)
    trunks = [north.leaf_centers[north.leaf_tree == k, :2].mean(axis=0) for k in range(3)]
    assert trunks[2][1] - trunks[0][1] > 9.0  # the row runs north
    for bad in (
        {"spacing": (1.0, 2.0, 3.0)},
        {"spacing": []},
        {"spacing": "wide"},
        {"row_azimuth": "north"},
        {"row_azimuth": np.nan},
    ):
        with pytest.raises(ParameterError):
            pp.orchard(**{"level": 3, **bad})
    t = pp.tree("paper", seed=1).level(3)
    for bad_call in (
        lambda: pp.Plant.combine([t, t], [(0, 0), (6, 0, 0)]),
        lambda: pp.Plant.combine([t, t], rotations=["x", "y"]),
        lambda: t.placed(rotation="a"),
    ):
        with pytest.raises(ParameterError):
            bad_call()


def test_a_ground_too_small_for_the_block_is_warned_of():
    block = pp.orchard(rows=3, columns=3, spacing=8.0, level=3)
    with pytest.warns(UserWarning, match="past the ground mesh's edge"):
        pp.Scene(SITE, block, 175, [12], ground=pp.Ground(extent=20.0, resolution=1.0))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pp.Scene(SITE, block, 175, [12])  # the default ground covers the block
        pp.Scene(SITE, block, 175, [12], ground=pp.Ground(extent=50.0, resolution=2.0))


def test_the_default_ground_covers_a_plant_off_the_origin():
    # A tree 20 m east of the origin: the default ground, centred on the
    # origin, was 4 crown widths (25 m) and stopped 10 m short of its leaves.
    tree = pp.tree("paper", seed=1, level=3).placed((20.0, 0.0))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ground = pp.Scene(SITE, tree, 175, [12]).ground
    lo, hi = tree.crown_bounds()
    edge = np.abs(ground.vertices[:, :2]).max(axis=0)
    assert np.all(edge >= np.abs([lo[:2], hi[:2]]).max(axis=0) + (hi - lo)[:2].max() - 1e-9)
    # A tree on the origin keeps its 4 crown widths.
    alone = pp.tree("paper", seed=1, level=3)
    lo, hi = alone.crown_bounds()
    assert pp.Scene(SITE, alone, 175, [12]).ground.extent == pytest.approx(
        4.0 * (hi - lo)[:2].max()
    )


def test_a_blocks_default_ground_is_its_trees_margin_round_it():
    # A block's default ground was 4 block widths square: a row of 30 trees
    # 5 m apart (151 m long) got 604 m at 0.5 m cells, 1.44 M vertices (36 s
    # of its ground masks and 4.1 GB at level 3). It is now the block with
    # the margin a lone tree gets, 1.5 of its widest crown on each side.
    row = pp.orchard(rows=1, columns=30, spacing=5.0, level=3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # it covers every leaf
        ground = pp.Scene(SITE, row, 175, [12]).ground
    tree = pp.tree("paper", seed=1, level=3)
    lo, hi = tree.crown_bounds()
    crown = (hi - lo)[:2].max()  # the trees are turned: widest of theirs
    blo, bhi = row.crown_bounds()
    assert bhi[0] - blo[0] > 29 * 5.0
    reach = np.abs([blo[:2], bhi[:2]]).max()
    assert 2 * reach + 3 * 0.9 * crown < ground.extent < 2 * reach + 3 * 1.5 * crown
    assert ground.extent < 0.3 * 4 * (bhi - blo)[:2].max()
    assert abs(ground.resolution - 0.5) < 1e-12 and ground.perturbation == 0.1


def test_tree_table_sums_each_trees_leaves():
    block = pp.orchard(rows=1, columns=2, spacing=4.0, level=3)
    light = pp.illuminate(pp.Scene(SITE, block, 175, [9, 12, 15]), rings=8, sectors=16)
    trees = light.tree_dataframe()
    assert list(trees["tree"]) == [0, 1]
    assert trees["leaves"].sum() == len(block)
    assert np.isclose(trees["leaf_area_m2"].sum(), block.leaf_areas.sum())
    dli = light.daily_integral("total", "par")
    for t in (0, 1):
        own = block.leaf_tree == t
        a = block.leaf_areas[own]
        row = trees.iloc[t]
        assert np.isclose(
            row["front_sky_view_factor"], np.sum(a * light.sky_view_factor[own]) / a.sum()
        )
        assert np.isclose(row["intercepted_mol_d"], np.sum(a * dli[own]))
        assert np.isclose(row["dli_mol_m2_d"], row["intercepted_mol_d"] / a.sum())
        # Shaded leaves: each tree's mean integral is below open ground's.
        assert 0 < row["dli_mol_m2_d"] < row["open_dli_mol_m2_d"]
    one = pp.illuminate(
        pp.Scene(SITE, pp.tree("paper", 1).level(3), 175, [12]), rings=8, sectors=16
    )
    single = one.tree_dataframe()
    assert len(single) == 1 and np.isnan(single["dli_mol_m2_d"][0])


@pytest.mark.parametrize("ext", [".obj", ".ply", ".glb"])
def test_a_saved_block_loads_back_with_its_trees(tmp_path, ext):
    block = pp.orchard(rows=1, columns=3, spacing=5.0, level=3)
    path = block.save(tmp_path / f"block{ext}")
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "(?s).*'branches' object is not read")
        back = pp.Plant.load(path)
    assert back.trees == 3 and len(back) == len(block)
    # Leaf for leaf, in the block's order (float32 in .ply and .glb).
    assert np.abs(back.leaf_vertices - block.leaf_vertices).max() < 1e-5
    assert np.array_equal(back.leaf_tree, block.leaf_tree)
    # Clusters stay within their trees and keep their leaves.
    assert np.array_equal(back.leaf_cluster, block.leaf_cluster)
    # The trees' light is told apart again.
    light = pp.illuminate(pp.Scene(SITE, back, 175, [12]), rings=8, sectors=16, back_faces=False)
    assert list(light.tree_dataframe()["tree"]) == [0, 1, 2]


def test_tree_labels_of_leaves(tmp_path):
    quad = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    leaves = np.stack([quad + np.array([3.0 * i, 0, 1]) for i in range(4)])
    p = pp.Plant.from_leaves(leaves, clusters=[5, 5, 6, 5], trees=[9, 2, 9, 2])
    assert list(p.leaf_tree) == [0, 1, 0, 1] and p.trees == 2
    # Cluster 5 is in both trees: a cluster in each.
    assert list(p.leaf_cluster) == [0, 1, 2, 1]
    with pytest.raises(ParameterError, match="trees: must be 4 integer labels"):
        pp.Plant.from_leaves(leaves, trees=[0, 1])
    with pytest.raises(ParameterError, match="trees: must be 4 integer labels"):
        pp.Plant.from_leaves(leaves, trees=[0.5, 1, 1, 1])
    # One tree: the file's names stay cluster_<i>; names without trees give none.
    one = pp.Plant.from_leaves(leaves, clusters=[0, 0, 1, 1])
    text = one.save(tmp_path / "one.obj").read_text()
    assert "o cluster_0" in text and "tree_" not in text
    mixed = tmp_path / "mixed.obj"
    mixed.write_text(text.replace("o cluster_0", "o tree_0_cluster_0"))
    loaded = pp.Plant.load(mixed)
    assert loaded.trees == 1 and len(np.unique(loaded.leaf_cluster)) == 2


def test_an_orchard_of_one_plant_and_refused_presets():
    plant = pp.tree("paper", seed=3, level=3)
    assert len(plant) == len(pp.tree("paper", seed=3).level(3))
    block = pp.orchard(plant, rows=1, columns=2, spacing=8.0, turn=False)
    assert block.trees == 2 and len(block) == 2 * len(plant)
    # The same plant twice, the second 8 m along x.
    two = block.leaf_vertices[block.leaf_tree == 1] - block.leaf_vertices[block.leaf_tree == 0]
    assert np.allclose(two, [8.0, 0.0, 0.0])
    with pytest.raises(ParameterError, match="preset: must be a preset name"):
        pp.orchard(42, rows=1, columns=2)
    with pytest.raises(ParameterError, match="did you mean 'paper'"):
        pp.orchard("papr", rows=1, columns=2)


def test_an_orchard_refuses_a_block_as_its_tree_and_seeds_past_the_range(tmp_path):
    block = pp.orchard(rows=1, columns=2, level=3)
    with pytest.raises(ParameterError, match="holds 2 trees"):
        pp.orchard(block, rows=1, columns=2)
    with pytest.raises(ParameterError, match="next 8 seeds"):
        pp.orchard(rows=3, columns=3, seed=2**64 - 5)


def test_tree_labels_from_odd_files(tmp_path):
    # A tree number too large to be one of ours: the names are not tree labels.
    big = tmp_path / "big.obj"
    big.write_text("o tree_99999999999999999999_cluster_0\nv 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n")
    assert pp.Plant.load(big).trees == 1
    # A .ply with a tree property and no cluster: one cluster per tree.
    import trimesh

    tris = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[5, 0, 0], [6, 0, 0], [5, 1, 0]]], float)
    mesh = trimesh.Trimesh(tris.reshape(-1, 3), np.arange(6).reshape(2, 3), process=False)
    mesh.face_attributes["tree"] = np.array([3, 7], dtype=np.int64)
    mesh.export(tmp_path / "t.ply")
    plant = pp.Plant.load(tmp_path / "t.ply")
    assert plant.trees == 2 and list(plant.leaf_tree) == [0, 1]
    assert len(np.unique(plant.leaf_cluster)) == 2


def test_crowns_standing_inside_each_other_are_warned_of():
    with pytest.warns(UserWarning, match=r"1 m apart within a row, under half the crowns' width"):
        pp.orchard("paper", 1, 2, 1.0, level=4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pp.orchard("paper", 1, 2, 5.0, level=4)  # interlocking, a hedgerow: nothing to say
        pp.orchard("paper", 2, 1, (1.0, 5.0), level=4)  # one tree per row: no row spacing


def test_a_leafless_tree_stands_where_its_trunk_is():
    leafy = pp.tree("paper", seed=1).level(3)
    bare = pp.Plant.from_lsystem(
        "depth: 0\nangle: 30\nradius: 0.3\nradius_ratio: 1\naxiom: F\n"
    ).placed((4.0, 1.0, 0.0))
    both = pp.Plant.combine([leafy, bare])
    light = pp.illuminate(pp.Scene(SITE, both, 175, [10.0, 12.0]), rings=8, sectors=16)
    trees = light.tree_dataframe()
    assert list(trees["leaves"]) == [len(leafy), 0]
    assert trees.loc[1, ["x_m", "y_m"]].tolist() == pytest.approx([4.0, 1.0])
    assert trees.loc[1, "intercepted_mol_d"] == 0.0
    # Its trunk still shades the ground north-west of it at 10 h (sun south-east).
    g = light.ground_dataframe()
    ten = g[g["solar_time_h"] == 10.0]
    near = ten[(ten["x_m"] - 4.0).abs().lt(1.0) & (ten["y_m"] - 1.0).abs().lt(1.0)]
    assert (near["sun_lux"] == 0).any()


def test_the_tables_say_how_the_block_was_laid_out(tmp_path):
    # Two blocks of the same trees that differ only in their layout light
    # differently, so their files must tell them apart: the spacing, the rows'
    # direction and whether the trees were turned travel with the plant's name
    # into the metadata; a level is named once, also for a given Plant.
    kw = {"rows": 1, "columns": 2, "level": 3}
    shrub = pp.tree("shrub", seed=2)
    blocks = {
        "near": pp.orchard(shrub, spacing=(4.0, 6.0), row_azimuth=30.0, turn=False, **kw),
        "far": pp.orchard(shrub, spacing=7.5, **kw),
    }
    meta = {}
    for name, block in blocks.items():
        light = pp.illuminate(pp.Scene(SITE, block, 175, [12]), rings=8, sectors=16, ground=False)
        meta[name] = pd.read_parquet(light.to_parquet(tmp_path / f"{name}.parquet")).attrs
    assert meta["near"]["plant"] == (
        "orchard of 1 x 2 shrub level 3, 4 m x 6 m apart, rows towards 30 deg, unturned"
    )
    assert meta["far"]["plant"] == (
        "orchard of 1 x 2 shrub level 3, 7.5 m x 7.5 m apart, rows towards 90 deg, "
        "each turned at random"
    )
    grown = pp.orchard(lambda s: pp.tree("shrub", seed=s), **kw)
    assert grown.source.startswith("orchard of 1 x 2 shrub level 3, 5 m x 5 m apart")
