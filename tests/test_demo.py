"""``polarplane demo --small`` end to end (the CI size of the paper's experiment), and ``run``."""

from __future__ import annotations

import json
import struct

import numpy as np
import pandas as pd
import pytest
import trimesh
from PIL import Image

import polarplane as pp
from polarplane.cli import main
from polarplane.scene_file import METHODS


def _image(path):
    """The image at ``path``, loaded and closed: (size, number of frames, pixels as float)."""
    with Image.open(path) as im:
        return im.size, getattr(im, "n_frames", 1), np.asarray(im.convert("RGB"), dtype=float)


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    assert main(["demo", "--small", "--quiet", "--out", str(out)]) == 0
    return out


def test_demo_writes_every_output(demo):
    for hour in ("0700", "1200", "1800"):
        assert _image(demo / "frames" / f"hour_{hour}.png")[0] == (160, 120)
    for m in METHODS:
        (w, h), _, _ = _image(demo / "methods" / f"noon_{m}.png")
        assert w == 160 and h > 120  # the frame and its caption
    assert _image(demo / "fig7_strip.png")[0][0] == 3 * 160
    # The rendered images carry the sRGB profile (test_render checks it).
    for name in ("frames/hour_1200.png", "methods/noon_polar_plane.png", "fig7_strip.png"):
        with Image.open(demo / name) as im:
            assert len(im.info.get("icc_profile", b"")) > 100, name
    assert _image(demo / "day.gif")[1] == 3
    for name in ("illuminance_day", "sky_view_factor", "method_errors"):
        assert (demo / "plots" / f"{name}.png").stat().st_size > 1000
    assert (demo / "sky" / "day175_sky_hours.csv").is_file()
    # The gaps seen from the ground east of the trunk: under the crown less sky
    # than beyond it, each of the scene's rings once per point.
    gaps = pd.read_csv(demo / "gaps.csv")
    assert sorted(set(gaps["x_m"])) == [1.0, 2.5, 4.0] and len(gaps) == 3 * gaps["ring"].nunique()
    mean = gaps.groupby("x_m")["gap_fraction"].mean()
    assert 0.0 < mean[1.0] < mean[4.0] <= 1.0
    assert _image(demo / "gaps.png")[0][0] > 3 * 300


def test_demo_frames_one_exposure_noon_brighter_than_seven(demo):
    noon = _image(demo / "frames" / "hour_1200.png")[2]
    seven = _image(demo / "frames" / "hour_0700.png")[2]
    assert noon.mean() > seven.mean() + 5


def test_the_images_say_what_made_them(demo):
    # The demo's scene (examples/demo.toml) at --small: Valencia, day 175 of
    # 2025, polar_plane; its camera (4, -17, 4.5) -> (0, 0, 3.2), 36 deg, 1 sample.
    run = json.loads((demo / "run.json").read_text())

    def record(name, hours, method="polar_plane"):
        with Image.open(demo / name) as im:
            text = dict(im.text) if hasattr(im, "text") else {}
            comment = im.info.get("comment", b"")
        if name.endswith(".gif"):
            software, title, made = comment.decode().split("; ", 2)
            text = {"Software": software, "Title": title, "Comment": made}
        assert text["Software"] == f"polarplane {pp.__version__}"
        made = json.loads(text["Comment"])
        assert (made["latitude_deg"], made["longitude_deg"]) == (39.28583, -0.26917)
        assert (made["day_of_year"], made["year"], made["method"]) == (175, 2025, method)
        assert made["solar_times_h"] == hours
        assert made["camera"]["position_m"] == [4.0, -17.0, 4.5]
        assert made["camera"]["target_m"] == [0.0, 0.0, 3.2]
        assert (made["camera"]["fov_deg"], made["camera"]["spp"]) == (36.0, 1)
        assert made["exposure_m2_per_cd"] == run["exposure_m2_per_cd"] > 0
        assert "day 175 of 2025" in text["Title"]
        return text

    assert "at 12:00 solar time" in record("frames/hour_1200.png", [12.0])["Title"]
    record("frames/hour_0700.png", [7.0])
    record("methods/noon_v1.png", [12.0], method="v1")
    record("fig7_strip.png", [7.0, 12.0, 18.0])
    record("day.gif", [7.0, 12.0, 18.0])


def test_demo_table_glb_and_record(demo):
    run = json.loads((demo / "run.json").read_text())
    assert run["polarplane"] == pp.__version__
    assert run["scene"]["plant"]["seed"] == 1
    errors = run["errors_against_raycast"]
    assert set(errors) == set(METHODS)
    assert errors["raycast"]["total_rel_rmse"] == 0.0
    for m in ("v1", "v2", "v3", "polar_plane"):
        assert 0.0 < errors[m]["total_rel_rmse"] < 2.0
    n_leaves = len(pp.tree("paper", seed=1).level(2))
    table = pd.read_parquet(demo / "leaves.parquet")
    assert len(table) > 0
    assert len(pd.read_csv(demo / "leaves.csv")) == len(table)
    scene = trimesh.load(demo / "tree.glb")
    leaves = scene.geometry["leaves"]
    assert len(leaves.vertices) == 4 * n_leaves
    for hour in ("0700", "1200", "1800"):
        assert leaves.vertex_attributes[f"_COLOR_{hour}"].shape[0] == 4 * n_leaves
    assert "ground" in scene.geometry
    # The backs: the same leaves wound the other way, with the back faces' light.
    backs = scene.geometry["leaf_backs"]
    assert len(backs.vertices) == 4 * n_leaves
    assert np.allclose(backs.face_normals, -leaves.face_normals, atol=1e-5)
    # Read back as a plant, the lit file gives its leaves (not the ground's
    # cells) and its branches.
    back = pp.Plant.load(demo / "tree.glb")
    assert len(back) == n_leaves and len(back.branch_ids) > 0
    raw = (demo / "tree.glb").read_bytes()
    doc = json.loads(raw[20 : 20 + struct.unpack("<I", raw[12:16])[0]])
    assert doc["materials"][0]["doubleSided"] is True
    sides = {
        m["name"]: doc["materials"][m["primitives"][0]["material"]]["doubleSided"]
        for m in doc["meshes"]
    }
    assert sides == {"leaves": False, "leaf_backs": False, "branches": True, "ground": True}
    assert doc["scenes"][0]["extras"]["polarplane"]["hours_h"] == [7.0, 12.0, 18.0]
    page = (demo / "index.html").read_text()
    for m in METHODS:
        assert f"<code>{m}</code>" in page
    assert pp.__version__ in page and "plant seed 1" in page
    # The errors are against a one-seed reference at --small's 8 x 16 strata:
    # the page says so.
    assert "casts 8 x 16 = 128 stratified rays per leaf face with one seed" in page
    for rel in (
        "day.gif",
        "fig7_strip.png",
        "methods/noon_v1.png",
        "plots/method_errors.png",
        "gaps.png",
    ):
        assert f'src="{rel}"' in page


def test_run_scene_file_with_some_outputs(tmp_path, capsys):
    scene = tmp_path / "scene.toml"
    scene.write_text(
        """
[time]
solar_times = [12]
[plant]
preset = "paper"
level = 3
[ground]
resolution = 2.0
[polar_plane]
rings = 8
sectors = 16
[illumination]
method = "polar_plane"
compare = ["polar_plane"]
[camera]
width = 48
height = 32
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
    assert main(["run", str(scene), "--quiet", "--out", str(tmp_path / "result")]) == 0
    out = tmp_path / "result"
    assert _image(out / "frames" / "hour_1200.png")[0] == (48, 32)
    assert (out / "leaves.csv").is_file() and not (out / "leaves.parquet").exists()
    assert not (out / "tree.glb").exists() and not (out / "day.gif").exists()
    assert (out / "index.html").is_file()
    assert "illumination time" not in capsys.readouterr().out  # quiet
    # Not quiet: the method's time (alone, without the other methods' images:
    # no errors to show).
    alone = tmp_path / "alone.toml"
    alone.write_text(scene.read_text().replace("[output]\n", "[output]\nmethods = false\n"))
    assert main(["run", str(alone), "--out", str(tmp_path / "again")]) == 0
    text = capsys.readouterr().out
    assert "illumination time" in text and "polar_plane" in text and "RMSE" not in text


def test_run_reports_bad_fields(tmp_path, capsys):
    scene = tmp_path / "bad.toml"
    scene.write_text("[sky]\nturbidity = 20\n")
    assert main(["run", str(scene)]) == 2
    err = capsys.readouterr().err
    assert "[sky] turbidity = 20" in err and "[1.7, 10]" in err


def test_run_refuses_a_night_only_scene(tmp_path, capsys):
    scene = tmp_path / "night.toml"
    scene.write_text(
        "[time]\nsolar_times = [23]\n[plant]\nlevel = 4\n[polar_plane]\nrings = 4\nsectors = 8\n"
        '[illumination]\ncompare = ["v1"]\nmethod = "v1"\n[output]\nstrip = []\nsky = false\n'
    )
    assert main(["run", str(scene), "--quiet", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "solar_times = [23.0]: must include an hour of daylight" in err
    assert "warning" not in err and "illumination" not in err  # refused before that work


def test_a_scene_calibrated_to_a_table_runs_to_its_end(tmp_path):
    # The sky job's fisheyes take no table: unset, [output] sky is off for
    # such a scene (it had stopped the run after the lighting and frames,
    # without its run.json).
    scene = tmp_path / "table.toml"
    scene.write_text(
        "[time]\nsolar_times = [12]\n[sky]\n"
        "calibration = {diffuse_horizontal_lux = 15000, direct_normal_lux = 80000}\n"
        "[plant]\nlevel = 4\n[ground]\nresolution = 2.0\n[polar_plane]\nrings = 4\n"
        'sectors = 8\n[illumination]\nmethod = "v1"\ncompare = ["v1"]\nreference = "v1"\n'
        "[camera]\nwidth = 16\nheight = 16\nspp = 1\n[output]\nstrip = []\n"
        "animation = false\nplots = false\ntable = []\ngltf = false\nreport = false\n"
    )
    out = tmp_path / "o"
    assert main(["run", str(scene), "--quiet", "--out", str(out)]) == 0
    record = json.loads((out / "run.json").read_text())
    assert record["scene"]["sky"]["calibration"] == [15000.0, 80000.0]
    assert record["scene"]["output"]["sky"] is False and not (out / "sky").exists()


def test_a_second_run_removes_what_only_the_first_wrote(tmp_path, capsys):
    scene = tmp_path / "scene.toml"
    body = (
        "[plant]\nlevel = 4\n[ground]\nresolution = 2.0\n[polar_plane]\nrings = 4\n"
        'sectors = 8\n[illumination]\nmethod = "v1"\ncompare = ["v1"]\nreference = "v1"\n'
        "[camera]\nwidth = 16\nheight = 16\nspp = 1\n[output]\nstrip = []\nanimation = false\n"
        "plots = false\ntable = []\ngltf = false\nsky = false\nreport = false\n"
    )
    out = tmp_path / "o"
    scene.write_text("[time]\nsolar_times = [11, 12]\n" + body)
    assert main(["run", str(scene), "--quiet", "--out", str(out)]) == 0
    assert (out / "frames" / "hour_1100.png").is_file()
    (out / "mine.txt").write_text("not the run's")
    scene.write_text("[time]\nsolar_times = [12]\n" + body)
    assert main(["run", str(scene), "--out", str(out)]) == 0
    assert not (out / "frames" / "hour_1100.png").exists()
    assert (out / "frames" / "hour_1200.png").is_file() and (out / "mine.txt").is_file()
    assert "removed 1 of the previous run's" in " ".join(capsys.readouterr().err.split())
    # A run without frames removes them and their emptied folder, but not a
    # link the record names (nor what it points to).
    (out / "keep.txt").write_text("a user's file")
    (out / "link.png").symlink_to(out / "keep.txt")
    record = json.loads((out / "run.json").read_text())
    record["files"]["x"] = "link.png"
    (out / "run.json").write_text(json.dumps(record))
    scene.write_text(
        "[time]\nsolar_times = [12]\n" + body.replace("[output]\n", "[output]\nframes = false\n")
    )
    assert main(["run", str(scene), "--quiet", "--out", str(out)]) == 0
    assert not (out / "frames").exists()
    assert (out / "link.png").is_symlink() and (out / "keep.txt").is_file()
    # A run.json polarplane did not write removes nothing.
    other = tmp_path / "other"
    (other / "frames").mkdir(parents=True)
    (other / "frames" / "hour_0900.png").write_text("")
    (other / "run.json").write_text(json.dumps({"files": {"a": "frames/hour_0900.png"}}))
    assert main(["run", str(scene), "--quiet", "--out", str(other)]) == 0
    assert (other / "frames" / "hour_0900.png").is_file()


def test_a_csv_tables_metadata_is_recorded_and_removed_with_it(tmp_path):
    # Each CSV's attrs go to <name>.json beside it: run.json records that file,
    # so a later run that writes no CSV removes it with the table.
    scene = tmp_path / "scene.toml"
    body = (
        "[time]\nsolar_times = [11, 12]\n[plant]\nlevel = 4\n[ground]\nresolution = 2.0\n"
        '[polar_plane]\nrings = 4\nsectors = 8\n[illumination]\nmethod = "v1"\n'
        'compare = ["v1"]\nreference = "v1"\n[camera]\nwidth = 16\nheight = 16\nspp = 1\n'
        "[output]\nstrip = []\nanimation = false\nframes = false\nplots = false\n"
        "gltf = false\nsky = false\nreport = false\n"
    )
    out = tmp_path / "o"
    scene.write_text(body + 'table = ["csv"]\n')
    assert main(["run", str(scene), "--quiet", "--out", str(out)]) == 0
    record = json.loads((out / "run.json").read_text())
    listed = {*record["files"].values(), *record["other_files"]}
    csvs = sorted(p.name for p in out.glob("*.csv"))
    assert csvs and {f"{c}.json" for c in csvs} <= listed, (csvs, listed)
    assert all((out / f"{c}.json").is_file() for c in csvs)
    scene.write_text(body + "table = []\n")
    assert main(["run", str(scene), "--quiet", "--out", str(out)]) == 0
    assert not list(out.glob("*.csv")) and not list(out.glob("*.csv.json"))
