"""pp.Scene's inputs."""

import numpy as np
import pytest

import polarplane as pp


def test_solar_times_take_the_command_lines_text():
    plant = pp.Plant.from_leaves(np.array([[[0, 0, 1], [0.1, 0, 1], [0.1, 0.1, 1], [0, 0.1, 1.0]]]))
    site = pp.Site(45.0, 5.0)
    assert pp.Scene(site, plant, 172, "6-8/0.5").solar_times.tolist() == [6.0, 6.5, 7.0, 7.5, 8.0]
    assert pp.Scene(site, plant, 172, "12,7").solar_times.tolist() == [7.0, 12.0]  # a set of hours
    with pytest.raises(pp.errors.ParameterError, match=r"solar_times: range '6.5-9' does not end"):
        pp.Scene(site, plant, 172, "6.5-9")
    with pytest.raises(pp.errors.ParameterError, match="must increase"):
        pp.Scene(site, plant, 172, [12, 7])  # a sequence keeps its order: refused


def test_day_366_names_the_year():
    plant = pp.Plant.from_leaves(np.array([[[0, 0, 1], [0.1, 0, 1], [0.1, 0.1, 1.0]]]))
    with pytest.raises(pp.errors.ParameterError, match="366 needs a leap year; year = 2025"):
        pp.Scene(pp.Site(45.0, 5.0), plant, 366, [12])
    assert pp.Scene(pp.Site(45.0, 5.0), plant, 366, [12], year=2024).day_of_year == 366


def test_a_scenes_inputs_cannot_change_once_it_is_made():
    # Its suns, skies and orientation tables are computed once and cached, so
    # a changed input lit with the old ones while the tables' metadata named
    # the new (turbidity), or mixed them (ground_albedo: the table's old, the
    # ground's new); an array of hours the caller changed afterwards moved the
    # scene's hours under its cached suns.
    plant = pp.Plant.from_leaves(np.array([[[0, 0, 1], [0.1, 0, 1], [0.1, 0.1, 1], [0, 0.1, 1.0]]]))
    site = pp.Site(45.0, 5.0)
    hours = np.array([9.0, 12.0])
    pairs = [[10000.0, 50000.0], [20000.0, 80000.0]]
    scene = pp.Scene(site, plant, 172, hours, sky_calibration=pairs)
    hours[0], pairs[0][0] = 10.0, 0.0  # the caller's own arrays, copied
    assert scene.solar_times.tolist() == [9.0, 12.0]
    assert np.asarray(scene.sky_calibration).tolist() == [[10000.0, 50000.0], [20000.0, 80000.0]]
    changes = {
        "site": pp.Site(40.0, 5.0),
        "plant": plant,
        "day_of_year": 100,
        "year": 2024,
        "solar_times": [8.0, 9.0],
        "turbidity": 6.0,
        "ground_albedo": 0.5,
        "sky_calibration": "none",
        "ground": pp.Ground(extent=4.0),
    }
    for name, value in changes.items():
        with pytest.raises(AttributeError, match=f"{name}: a Scene's inputs are fixed"):
            setattr(scene, name, value)
    light = pp.illuminate(scene, rings=8, sectors=16, stacks=3, slices=12, ground=False)
    for shared in (light.hours, light.sun_direction, light.open_ground_illuminance):
        with pytest.raises(ValueError, match="read-only"):
            shared[0] = 0.0
    assert light.to_dataframe().attrs["solar_times_h"] == [9.0, 12.0]
    scene.leaf_reflectance = np.array([0.3, 0.1, 0.05])  # for rendering only: still free


def test_the_leaf_reflectance_is_the_scenes_own_copy():
    # Given as an array the caller changes later, the scene's leaf colour
    # (what renders and the lit .glb use) stays the one it was made with.
    refl = np.array([0.1, 0.2, 0.05])
    scene = pp.Scene(
        pp.Site(39.28583, -0.26917),
        pp.tree("paper", seed=1).level(4),
        175,
        [12],
        leaf_reflectance=refl,
    )
    refl[:] = 0.9
    assert scene.leaf_reflectance.tolist() == [0.1, 0.2, 0.05]
