"""Scene files: the shipped demo scene; errors naming the field, the value and what is allowed."""

from __future__ import annotations

from pathlib import Path

import pytest

import polarplane as pp
from polarplane.errors import ParameterError
from polarplane.scene_file import (
    DEFAULT_SCENE_PATH,
    METHODS,
    default_scene,
    load_scene_file,
    parse_scene,
)

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "demo.toml"


def test_example_is_the_embedded_demo_scene():
    assert EXAMPLE.read_text() == DEFAULT_SCENE_PATH.read_text()


def test_demo_scene_is_the_papers_experiment():
    s = default_scene()
    assert (s.latitude, s.longitude, s.day_of_year) == (39.28583, -0.26917, 175)
    assert s.solar_times == tuple(float(h) for h in range(6, 20))
    assert s.plant.preset == "paper" and s.plant.seed == 1 and s.plant.level == 0
    assert s.sky.turbidity == 3.0 and s.sky.calibration == "clearsky"
    assert set(s.compare) == set(METHODS) and s.reference == "raycast"
    assert (s.camera.width, s.camera.height) == (1024, 768)
    assert s.output.strip == (7.0, 12.0, 18.0)


def test_empty_file_gives_the_defaults():
    s = parse_scene({})
    assert s.plant.preset == "paper" and s.method == "polar_plane"
    assert s.camera.position is None


def test_calibration_table_and_hour_list():
    s = parse_scene(
        {
            "sky": {"calibration": {"diffuse_horizontal_lux": 2e4, "direct_normal_lux": 8e4}},
            "time": {"solar_times": [7, 12.5, 18]},
            "output": {"strip": [7, 18]},
        }
    )
    assert s.sky.calibration == (2e4, 8e4)
    assert s.solar_times == (7.0, 12.5, 18.0)


@pytest.mark.parametrize(
    ("data", "pattern"),
    [
        ({"site": {"latitude": 91}}, r"\[site\] latitude = 91: must be a number in \[-90, 90\]"),
        ({"site": {"latitude": "north"}}, r"\[site\] latitude = 'north'"),
        ({"sky": {"turbidity": 0}}, r"\[sky\] turbidity = 0: must be a number in \[1.7, 10\]"),
        ({"sky": {"model": "cie"}}, r"\[sky\] model = 'cie': must be one of 'preetham'"),
        ({"sky": {"calibration": "sunny"}}, r"\[sky\] calibration = 'sunny': must be 'clearsky'"),
        ({"time": {"day_of_year": 0}}, r"\[time\] day_of_year = 0: must be a whole number in"),
        (
            {"time": {"day_of_year": 366}},
            r"day_of_year = 366: must be a whole number in \[1, 365\]",
        ),
        ({"time": {"year": 1500}}, r"\[time\] year = 1500: must be a whole number in \[1678"),
        (
            {"time": {"solar_times": "6-19/7"}},
            r"'6-19/7': range '6-19/7' does not end .* give 6-13",
        ),
        ({"plant": {"identical": True}}, r"\[plant\] identical = True: must be absent without"),
        ({"time": {"solar_times": [12, 7]}}, r"solar_times = \[12, 7\]: must be increasing"),
        ({"time": {"solar_times": [25]}}, r"solar_times = \[25\]: must be a list of hours in"),
        (  # frames/hour_1200.png, the glb's _COLOR_1200 would be written twice
            {"time": {"solar_times": [12, 12.001]}},
            r"solar_times = \[12, 12.001\]: 12 h and 12.001 h round to the same minute",
        ),
        ({"plant": {"preset": "oak"}}, r"\[plant\] preset = 'oak': must be one of .*'paper'"),
        (
            {"plant": {"preset": "paper", "mesh": "t.obj"}},
            r"\[plant\] mesh = 't.obj': must be absent",
        ),
        (
            {"plant": {"mesh": "missing.obj"}},
            r"\[plant\] mesh = 'missing.obj': must be an existing",
        ),
        ({"plant": {"seed": -1}}, r"\[plant\] seed = -1: must be a whole number"),
        ({"ground": {"albedo": 1.5}}, r"\[ground\] albedo = 1.5: must be a number in \[0, 1\]"),
        ({"ground": {"perturbation": 0.3}}, r"\[ground\] perturbation = 0.3: .*under half a cell"),
        ({"polar_plane": {"rings": 0}}, r"\[polar_plane\] rings = 0: must be a whole number"),
        ({"illumination": {"method": "v4"}}, r"\[illumination\] method = 'v4': must be one of"),
        ({"illumination": {"compare": ["v1", "v1"]}}, r"compare = \['v1', 'v1'\]: must be a list"),
        ({"illumination": {"raycast_samples": [0, 8]}}, r"raycast_samples = \[0, 8\]: must be two"),
        (
            {"illumination": {"sun_disc": 0}},
            r"\[illumination\] sun_disc = 0: must be a whole number in \[1, 256\]",
        ),
        ({"camera": {"position": [0, 0]}}, r"\[camera\] position = \[0, 0\]: must be a list of 3"),
        (
            {"camera": {"width": 10}},
            r"\[camera\] width = 10: must be a whole number in \[16, 8192\]",
        ),
        ({"camera": {"spp": True}}, r"\[camera\] spp = True"),
        (
            {"camera": {"position": [0, -10, -1]}},
            r"\[camera\] position = \[0.0, -10.0, -1.0\]: must be above the ground: z > 0",
        ),
        ({"camera": {"position": [3, 0, 0]}}, r"\[camera\] position = .*: must be above"),
        ({"output": {"gltf": "yes"}}, r"\[output\] gltf = 'yes': must be true or false"),
        (
            {"output": {"table": ["xlsx"]}},
            r"\[output\] table = \['xlsx'\]: must be a list of formats",
        ),
        ({"output": {"strip": [3]}}, r"\[output\] strip = \[3.0\]: must be solar times"),
        ({"camera": {"zoom": 2}}, r"\[camera\] zoom = 2: must be absent: unknown key; allowed"),
        ({"lights": {}}, r"\[lights\] = \{\}: unknown section; allowed sections are \[site\]"),
    ],
)
def test_bad_fields_name_field_value_and_allowed(data, pattern):
    with pytest.raises(ParameterError, match=pattern):
        parse_scene(data, source="s.toml")


def test_the_plane_and_strata_take_the_librarys_ranges():
    # A scene file refused rings = 2048 that pp.PolarPlane and the command
    # line take; its ranges are now theirs.
    from polarplane.illuminate import MAX_RAYCAST_STRATA
    from polarplane.polar_plane import MAX_RINGS, MAX_SECTORS, PolarPlane

    top = {
        "polar_plane": {"rings": MAX_RINGS, "sectors": 1},
        "illumination": {"raycast_samples": [MAX_RAYCAST_STRATA, 2]},
    }
    spec = parse_scene(top, source="s.toml")
    assert (spec.rings, spec.sectors, spec.raycast_samples) == (
        MAX_RINGS,
        1,
        (MAX_RAYCAST_STRATA, 2),
    )
    assert PolarPlane(MAX_RINGS, 1).rings == MAX_RINGS
    for data in (
        {"polar_plane": {"rings": MAX_RINGS + 1}},
        {"polar_plane": {"sectors": MAX_SECTORS + 1}},
    ):
        with pytest.raises(ParameterError, match=rf"in \[1, {MAX_RINGS}\]"):
            parse_scene(data, source="s.toml")
    with pytest.raises(ParameterError, match=rf"in \[1, {MAX_RAYCAST_STRATA}\]"):
        parse_scene(
            {"illumination": {"raycast_samples": [MAX_RAYCAST_STRATA + 1, 2]}}, source="s.toml"
        )


def test_files_relative_to_the_scene_and_bad_toml(tmp_path):
    (tmp_path / "bush.lsys").write_text("axiom: A\n")
    scene = tmp_path / "scene.toml"
    scene.write_text('[plant]\ngrammar = "bush.lsys"\nseed = 4\n')
    s = load_scene_file(scene)
    assert s.plant.grammar == tmp_path / "bush.lsys" and s.plant.preset is None
    scene.write_text("[plant\n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_scene_file(scene)
    with pytest.raises(ParameterError, match="cannot read it"):
        load_scene_file(tmp_path / "absent.toml")


def test_reduced_keeps_the_strip_hours():
    s = default_scene().reduced()
    assert set(s.output.strip) <= set(s.solar_times)
    assert (s.camera.width, s.camera.height, s.camera.spp) == (160, 120, 1)
    other = parse_scene({"output": {"strip": [8, 12]}}).reduced()
    assert other.output.strip == (12.0,)


def test_plant_from_grammar_and_mesh_files(tmp_path):
    import numpy as np

    import polarplane as pp
    from polarplane.plant import preset_text
    from polarplane.report import build_plant

    (tmp_path / "shrub.lsys").write_text(preset_text("shrub"))
    pp.tree("shrub", seed=3).save(tmp_path / "shrub.obj")
    (tmp_path / "g.toml").write_text('[plant]\ngrammar = "shrub.lsys"\nseed = 3\n')
    (tmp_path / "m.toml").write_text('[plant]\nmesh = "shrub.obj"\n')
    want = pp.tree("shrub", seed=3)
    from_grammar = build_plant(load_scene_file(tmp_path / "g.toml"))
    np.testing.assert_array_equal(from_grammar.leaf_vertices, want.leaf_vertices)
    from_mesh = build_plant(load_scene_file(tmp_path / "m.toml"))  # with its branches
    assert len(from_mesh) == len(want)
    np.testing.assert_array_equal(from_mesh.branch_transforms, want.branch_transforms)
    np.testing.assert_allclose(
        np.sort(from_mesh.leaf_centers, axis=0), np.sort(want.leaf_centers, axis=0), atol=1e-9
    )


def test_an_unset_strip_follows_the_hours():
    # Once the default [7, 12, 18] refused a scene of other hours.
    assert parse_scene({"time": {"solar_times": "12"}}).output.strip == (12.0,)
    some = parse_scene({"time": {"solar_times": "8-10"}})
    assert some.output.strip == (8.0, 9.0, 10.0)
    assert some.reduced().output.strip == (7.0, 12.0, 18.0)
    assert parse_scene({"time": {"solar_times": "6-19"}}).output.strip == (7.0, 12.0, 18.0)
    with pytest.raises(ParameterError, match="strip"):
        parse_scene({"time": {"solar_times": "8-10"}, "output": {"strip": [7]}})


def test_a_leap_day_needs_its_year():
    spec = parse_scene({"time": {"day_of_year": 366, "year": 2024}}, source="s.toml")
    assert (spec.day_of_year, spec.year) == (366, 2024)
    from polarplane.report import build_scene

    scene = build_scene(spec, plant=__import__("polarplane").tree("paper", 1, 5))
    assert (scene.day_of_year, scene.year) == (366, 2024)


def test_output_gaps_are_points(tmp_path):
    from polarplane.scene_file import load_scene_file

    def spec(text: str):
        (tmp_path / "s.toml").write_text(text)
        return load_scene_file(tmp_path / "s.toml")

    assert spec("[output]\ngaps = [[1, 0, 0.05], [2.5, -1, 0]]\n").output.gaps == (
        (1.0, 0.0, 0.05),
        (2.5, -1.0, 0.0),
    )
    assert spec("").output.gaps == ()
    for bad in ("[1, 0, 0]", "[[1, 0]]", "[[1, 0, true]]", '"here"'):
        with pytest.raises(ParameterError, match="gaps"):
            spec(f"[output]\ngaps = {bad}\n")


def test_a_frame_past_the_renderers_pixel_cap_is_refused_when_read():
    # 8192 x 8192 = 67.1 Mpx: each side is allowed, their product is past the
    # renderer's 40 Mpx, which had stopped the run only after the lighting.
    with pytest.raises(
        ParameterError,
        match=r"s.toml: \[camera\] width x height = 8192 x 8192 = 67 Mpx: must be at most 40 Mpx",
    ):
        parse_scene({"camera": {"width": 8192, "height": 8192}}, source="s.toml")
    s = parse_scene({"camera": {"width": 8192, "height": 4096}})  # 33.6 Mpx
    pp.Camera(position=(0, -9, 2), target=(0, 0, 2), width=s.camera.width, height=s.camera.height)


def test_ground_defaults_out_of_their_range_are_named():
    # A 0.2 m square: the default 0.5 m cell is larger than the square.
    with pytest.raises(
        ParameterError,
        match=r"s.toml: \[ground\] resolution = 0.5 \(the default\): must be a number in "
        r"\[0.001, 0.2\] \[m\] \(at most extent\); give one",
    ):
        parse_scene({"ground": {"extent": 0.2}}, source="s.toml")
    # 0.15 m cells: the default 0.1 m move is past half a cell (0.075 m).
    with pytest.raises(
        ParameterError,
        match=r"\[ground\] perturbation = 0.1 \(the default\): must be a number in \[0, 0.07485\]",
    ):
        parse_scene({"ground": {"extent": 0.3, "resolution": 0.15}}, source="s.toml")
    g = parse_scene({"ground": {"extent": 0.3, "resolution": 0.15, "perturbation": 0.05}}).ground
    pp.Ground(g.extent, g.resolution, g.perturbation, g.height_jitter, g.seed)


def test_a_calibration_table_leaves_the_sky_job_out_or_refuses_it():
    table = {"diffuse_horizontal_lux": 2e4, "direct_normal_lux": 8e4}
    assert parse_scene({}).output.sky is True
    assert parse_scene({"sky": {"calibration": table}}).output.sky is False
    off = parse_scene({"sky": {"calibration": table}, "output": {"sky": False}})
    assert off.output.sky is False
    with pytest.raises(
        ParameterError,
        match=r"s.toml: \[output\] sky = true: must be false or absent when \[sky\] calibration "
        "is a table",
    ):
        parse_scene({"sky": {"calibration": table}, "output": {"sky": True}}, source="s.toml")
