"""Bad input a user might give: each is refused with the project's error,
naming the parameter as the user spelled it, before any long computation,
and never as a bare ValueError, an OverflowError from the core or a silently
wrong number."""

import math
import warnings

import numpy as np
import pytest

import polarplane as pp
from polarplane import _checks
from polarplane.sky.calibration import clearsky_illuminance, diffuse_horizontal_illuminance

SITE = pp.Site(39.28583, -0.26917)
SQUARE = np.array([[[0.0, 0.0, 1.0], [0.1, 0.0, 1.0], [0.1, 0.1, 1.0], [0.0, 0.1, 1.0]]])


@pytest.fixture(scope="module")
def plant():
    return pp.Plant.from_leaves(SQUARE)


@pytest.fixture(scope="module")
def scene(plant):
    return pp.Scene(SITE, plant, 175, [0, 12])


def test_whole_and_number_checks():
    assert _checks.whole("k", 3.0, 1) == 3
    assert _checks.whole("k", np.int64(4), 1, 9) == 4
    for bad in (2.7, True, "3", math.nan, 0, 10):
        with pytest.raises(pp.ParameterError, match=r"^k: must be a whole number"):
            _checks.whole("k", bad, 1, 9)
    assert _checks.number("x", np.float32(1.5), 0.0) == 1.5
    for bad in (math.nan, math.inf, "1", None, -1.0):
        with pytest.raises(pp.ParameterError, match=r"^x: must be a finite number >= 0 \[m\]"):
            _checks.number("x", bad, 0.0, unit="m")
    assert _checks.days_in_year(2024) == 366
    assert _checks.days_in_year(1900) == 365
    assert _checks.days_in_year(2000) == 366


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"day_of_year": 175.5}, "day_of_year: must be a whole number in \\[1, 365\\]"),
        ({"day_of_year": 366}, "day_of_year: 366 needs a leap year; year = 2025 has 365 days"),
        ({"day_of_year": "x"}, "day_of_year"),
        ({"year": "x"}, "year"),
        ({"turbidity": "x"}, "turbidity: must be a number in \\[1.7, 10\\]"),
        ({"ground_albedo": math.nan}, "ground_albedo"),
        ({"solar_times": ["a"]}, "solar_times"),
        ({"solar_times": [True, 12]}, "solar_times: must be a list of hours"),
        ({"solar_times": np.array([False, True])}, "solar_times: must be a list of hours"),
        ({"sky_calibration": "foo"}, "sky_calibration: must be 'clearsky', 'none'"),
        ({"sky_calibration": 5}, "sky_calibration: must be"),
        ({"sky_calibration": (-1.0, 5.0)}, "sky_calibration dhi_lux: must be a number in \\[0, "),
        ({"sky_calibration": [(1.0, 2.0), (1.0, math.nan)]}, "sky_calibration\\[1\\] dni_lux"),
    ],
)
def test_scene_refuses_bad_input_when_built(plant, kwargs, match):
    args = {"day_of_year": 175, "solar_times": [6, 12]} | kwargs
    with pytest.raises(pp.ParameterError, match=match):
        pp.Scene(SITE, plant, **args)


def test_a_leap_day_needs_a_leap_year(plant):
    scene = pp.Scene(SITE, plant, 366, [12], year=2024)
    # 31 December 2024 at noon: the sun is low in the south, as on 31 December of any year.
    december = pp.Scene(SITE, plant, 365, [12], year=2025)
    assert abs(scene.suns[0].zenith_deg - december.suns[0].zenith_deg) < 0.5
    assert scene.suns[0].zenith_deg > 60.0


def test_sun_position_refuses_a_fractional_day_and_a_bad_site():
    # Once 175.5 meant midnight of day 176 at "noon": refused, the hour is solar_time's.
    with pytest.raises(pp.ParameterError, match="not a whole day"):
        pp.sun_position(SITE, 175.5, 12.0)
    with pytest.raises(pp.ParameterError, match=r"site: must be a polarplane\.Site"):
        pp.sun_position((39.0, 0.0), 175, 12.0)
    with pytest.raises(pp.ParameterError, match="solar_time"):
        pp.sun_position(SITE, 175, "noon")


def test_default_ground_of_a_plant_in_millimetres_says_so():
    huge = pp.Plant.from_leaves(SQUARE * 1e4)
    with pytest.raises(pp.ParameterError, match="are its coordinates in metres"):
        pp.Scene(SITE, huge, 175, [12])


@pytest.mark.parametrize(
    ("method", "kwargs", "match"),
    [
        ("raycast", {"seed": -1}, "seed: must be a whole number in \\[0, 2\\^64\\)"),
        ("raycast", {"raycast_samples": (-1, 4)}, "raycast_samples\\[0\\]"),
        ("raycast", {"raycast_samples": 8}, "raycast_samples: must be two whole numbers"),
        ("polar_plane", {"sun_points": 2.7}, "sun_points: must be a whole number"),
        ("polar_plane", {"rings": 0}, "rings: must lie in \\[1, 4096\\]"),
        ("polar_plane", {"sectors": 0}, "sectors"),
        ("v1", {"params": {"floor": math.nan}}, "params\\['floor'\\]: must be a finite number"),
        ("v1", {"params": {"floor": -5}}, "params\\['floor'\\]: must lie in \\[0, 1\\]"),
        ("v1", {"params": {"extinction": -1}}, "extinction"),
        ("v3", {"params": {"sun_boost": -1}}, "sun_boost"),
        ("v2", {"params": {"edge_on": "a"}}, "params\\['edge_on'\\]"),
        ("v1", {"params": [("floor", 0.5)]}, "params: must be a mapping"),
        ("v2", {"params": {"dispersion": -math.inf}}, r"params\['dispersion'\]: must be > 0 \(inf"),
        ("v3", {"params": {"dispersion": math.nan}}, r"params\['dispersion'\]: must be > 0 \(inf"),
        ("polar_plane", {"params": "floor"}, "params: must be a mapping"),
    ],
)
def test_illuminate_refuses_bad_input(scene, method, kwargs, match):
    with pytest.raises(pp.ParameterError, match=match):
        pp.illuminate(scene, method, ground=False, **kwargs)


def test_v2_takes_an_infinite_dispersion(scene):
    light = pp.illuminate(scene, "v2", ground=False, params={"dispersion": math.inf})
    assert np.all(np.isfinite(light.sky_illuminance))
    # numpy's infinities too, of any float width: the Poisson limit either way.
    for inf in (np.float64(np.inf), np.float32(np.inf)):
        again = pp.illuminate(scene, "v2", ground=False, params={"dispersion": inf})
        np.testing.assert_array_equal(again.sky_illuminance, light.sky_illuminance)


def test_heuristic_view_factor_does_not_depend_on_the_hours_asked_for(plant):
    # V of v1 follows the sun; averaged over the sunlit hours only, adding
    # midnight (or any night hour) leaves the view factor as it was.
    for method in ("v1", "v3"):
        noon = pp.illuminate(pp.Scene(SITE, plant, 175, [12]), method, ground=False)
        night = pp.illuminate(pp.Scene(SITE, plant, 175, [0, 12]), method, ground=False)
        np.testing.assert_allclose(night.sky_view_factor, noon.sky_view_factor, rtol=1e-12)
        assert 0.0 < noon.sky_view_factor[0] <= 1.0


def test_camera_is_checked_when_built():
    with pytest.raises(pp.ParameterError, match="width: must be a whole number"):
        pp.Camera((0.0, -5.0, 1.0), (0.0, 0.0, 1.0), width=-3)
    with pytest.raises(pp.ParameterError, match="target: must differ"):
        pp.Camera((0.0, 0.0, 1.0), (0.0, 0.0, 1.0))
    with pytest.raises(pp.ParameterError, match="fov_deg"):
        pp.Camera((0.0, -5.0, 1.0), (0.0, 0.0, 1.0), fov_deg=0.0)
    assert pp.Camera((0.0, -5.0, 1.0), (0.0, 0.0, 1.0)).width == 1024


def test_leaves_that_are_not_flat_convex_polygons_are_refused():
    concave = [[[0, 0, 1], [2, 0, 1], [0, 2, 1], [0.5, 0.5, 1]]]
    with pytest.raises(pp.GeometryError, match="leaf 0: is not convex at vertex 3"):
        pp.Plant.from_leaves(np.array(concave, float))
    warped = [[[0, 0, 1], [1, 0, 1], [1, 1, 1.2], [0, 1, 1]]]
    with pytest.raises(pp.GeometryError, match="leaf 0: is not flat"):
        pp.Plant.from_leaves(np.array(warped, float))
    with pytest.raises(pp.GeometryError, match="too large"):
        pp.Plant.from_leaves(SQUARE * 1e200)
    # Triangles and the presets' leaves pass.
    assert len(pp.Plant.from_leaves(SQUARE[:, :3])) == 1
    paper = pp.tree("paper", seed=1)
    assert len(pp.Plant.from_leaves(paper.leaf_vertices)) == len(paper)


def test_sky_inputs_are_checked():
    sun = pp.sun_position(SITE, 175, 12.0)
    with pytest.raises(pp.ParameterError, match="precipitable_water_cm"):
        clearsky_illuminance(SITE, sun, 3.0, math.nan)
    with pytest.raises(pp.ParameterError, match="linke_turbidity"):
        clearsky_illuminance(SITE, sun, 0.5)
    with pytest.raises(pp.ParameterError, match="n: must be a whole number"):
        diffuse_horizontal_illuminance(pp.PreethamSky(sun, 3.0), n=math.nan)


def test_ray_scene_refuses_a_negative_seed():
    rays = pp.RayScene(polygons=SQUARE)
    with pytest.raises(pp.ParameterError, match="seed"):
        rays.hemisphere_visibility(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), seed=-1)
    with pytest.raises(pp.ParameterError, match="n_theta"):
        rays.hemisphere_visibility(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), n_theta=0)


def test_a_scene_at_instants_has_the_suns_of_those_instants(plant):
    import pandas as pd

    times = pd.date_range("2025-06-24 07:00", periods=4, freq="3h", tz="Europe/Madrid")
    scene = pp.Scene.at_times(SITE, plant, times)
    direct = pp.sun_position_at(SITE, times)
    np.testing.assert_allclose(scene._sun_hours.zenith_deg, direct.zenith_deg, atol=1e-3)
    np.testing.assert_allclose(scene._sun_hours.azimuth_deg, direct.azimuth_deg, atol=1e-3)
    assert scene.day_of_year == 175
    # Valencia is 0.27 deg west of Greenwich, in CEST (UTC+2): 7:00 local
    # civil time is about 4:50 apparent solar time in late June.
    assert 4.7 < scene.solar_times[0] < 5.0
    two_days = pd.DatetimeIndex(["2025-06-24 12:00", "2025-06-25 12:00"], tz="UTC")
    with pytest.raises(pp.ParameterError, match="one apparent solar day"):
        pp.Scene.at_times(SITE, plant, two_days)
    with pytest.raises(pp.ParameterError, match="timezone-aware"):
        pp.Scene.at_times(SITE, plant, [pd.Timestamp("2025-06-24 12:00")])
    with pytest.raises(pp.ParameterError, match="day_of_year: is given by the times"):
        pp.Scene.at_times(SITE, plant, times, day_of_year=3)


def test_instants_are_checked():
    import pandas as pd

    with pytest.raises(pp.ParameterError, match="at least one instant"):
        pp.apparent_solar_time(SITE, [])
    with pytest.raises(pp.ParameterError, match="NaT"):
        pp.apparent_solar_time(SITE, [pd.Timestamp("2025-06-24 12:00", tz="UTC"), pd.NaT])
    # One instant as text, and instants in two time zones, are fine.
    year, day, hour = pp.apparent_solar_time(SITE, "2025-06-24T12:00Z")
    assert (year[0], day[0]) == (2025, 175) and 11.9 < hour[0] < 12.1
    mixed = [
        pd.Timestamp("2025-06-24 14:00", tz="Europe/Madrid"),
        pd.Timestamp("2025-06-24 13:00", tz="UTC"),
    ]
    _, _, hours = pp.apparent_solar_time(SITE, mixed)
    assert hours[1] - hours[0] == pytest.approx(1.0, abs=1e-3)
    # A civil day in Valencia in summer begins on the previous solar day.
    # 2:00 CEST is 0:00 UTC, a few minutes before solar midnight in Valencia.
    civil = pd.date_range("2025-06-24", periods=24, freq="1h", tz="Europe/Madrid")
    with pytest.raises(pp.ParameterError, match=r"\(2025, 174\), \(2025, 175\)"):
        pp.Scene.at_times(SITE, pp.Plant.from_leaves(SQUARE), civil)
    assert pp.Scene.at_times(SITE, pp.Plant.from_leaves(SQUARE), civil[3:]).hours == 21
    with pytest.raises(pp.ParameterError, match="times: must increase"):
        pp.Scene.at_times(SITE, pp.Plant.from_leaves(SQUARE), civil[3:][::-1])


def test_numpy_booleans_are_not_numbers():
    with pytest.raises(pp.ParameterError):
        _checks.whole("k", np.True_, 0)
    with pytest.raises(pp.ParameterError):
        _checks.number("x", np.bool_(True))


def test_a_star_leaf_is_refused():
    t = 2 * np.pi * np.arange(0, 10, 2) / 5
    star = np.stack([np.cos(t), np.sin(t), np.ones(5)], axis=1)
    with pytest.raises(pp.GeometryError, match="crosses itself"):
        pp.Plant.from_leaves(star[None])


def test_a_plant_below_the_ground_is_warned_of():
    sunk = np.asarray(SQUARE, dtype=np.float64).copy()
    sunk[..., 2] -= 0.5 + sunk[..., 2].max()
    with pytest.warns(UserWarning, match=r"reach z = -0\.5 m, below the ground"):
        pp.Scene(SITE, pp.Plant.from_leaves(sunk), 175, [12])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pp.Scene(SITE, pp.Plant.from_leaves(SQUARE), 175, [12])
        pp.Scene(SITE, pp.tree("shrub", seed=1), 175, [12])


def _calls_with_bad_values():
    from polarplane.render import SkyTable, exposure_for, tone_map

    frame = np.ones((4, 4, 3))
    quad = np.zeros((1, 4, 3))
    return {
        "sun_position_at site": lambda: pp.sun_position_at(None, []),
        "Site latitude True": lambda: pp.Site(True, 0.0),
        "Site latitude text": lambda: pp.Site("45", "0"),
        "branch_mesh segments": lambda: pp.tree("shrub").branch_mesh(2),
        # Huge counts tried to allocate terabytes (MemoryError), or were not
        # checked at all for a plant without branches; "no" turned the trees.
        "branch_mesh segments huge": lambda: pp.Plant.from_lsystem("axiom: F").branch_mesh(2**40),
        "save branch_segments": lambda: pp.Plant.from_leaves(SQUARE).save(
            "x.obj", branch_segments=2
        ),
        "orchard turn": lambda: pp.orchard(rows=1, columns=1, turn="no"),
        "from_lsystem max_modules": lambda: pp.Plant.from_lsystem("axiom: F", max_modules="x"),
        # Bytes or a path were parsed as their repr ("b'axiom: F'": "expected '->'").
        "from_lsystem bytes": lambda: pp.Plant.from_lsystem(b"axiom: F\n"),
        "from_leaves text": lambda: pp.Plant.from_leaves("abc"),
        "from_leaves ragged": lambda: pp.Plant.from_leaves([np.eye(3), np.ones((4, 3))]),
        "leaf_sun_samples grid": lambda: pp.RayScene.leaf_sun_samples(quad, grid="a"),
        # It tried to allocate L x 1e10 points (MemoryError).
        "leaf_sun_samples grid huge": lambda: pp.RayScene.leaf_sun_samples(quad, grid=100_000),
        "SkyTable.directions": lambda: SkyTable.directions("a"),
        "exposure_for percentile": lambda: exposure_for(frame, percentile="90"),
        "tone_map exposure": lambda: tone_map(frame, exposure="1"),
        "xyz_to_srgb exposure": lambda: pp.xyz_to_srgb(np.ones(3), exposure=None),
        "par shapes": lambda: pp.illuminance_to_par_umol(np.ones(3), np.full((2, 2), 0.33)),
        "par illuminance": lambda: pp.illuminance_to_par_umol("x", (0.33, 0.33)),
    }


def _flags_given_text():
    """Every public switch given "no", which Python reads as true."""
    plant = pp.Plant.from_leaves(SQUARE)
    scene = pp.Scene(SITE, plant, 175, [12])
    light = pp.illuminate(scene, rings=4, sectors=8, ground=False)
    gaps = pp.gap_fraction(plant, [(0.05, 0.05, 0.5)], rings=4, sectors=8)
    table = scene.table(4, 8, 2, 4, 1)
    return {
        "per_tree": lambda no: light.star(per_tree=no),
        "pooled": lambda no: gaps.effective_lai(pooled=no),
        "by_ring": lambda no: gaps.clumping_index(by_ring=no),
        "branches": lambda no: pp.gap_fraction(
            plant, [(0, 0, 0.5)], rings=4, sectors=8, branches=no
        ),
        "xyz": lambda no: table.interpolate_plane([(0, 0, 1)], xyz=no),
        "turn": lambda no: pp.orchard(rows=1, columns=1, turn=no),
    }


@pytest.mark.parametrize("name", sorted(_flags_given_text()))
def test_a_switch_takes_true_or_false_only(name):
    # star(per_tree="no") gave the per-tree table, as "no" is true.
    call = _flags_given_text()[name]
    with pytest.raises(pp.ParameterError, match=f"^{name}: must be True or False, got 'no'"):
        call("no")
    call(np.bool_(False))


@pytest.mark.parametrize("call", sorted(_calls_with_bad_values()))
def test_public_calls_refuse_bad_values_with_a_parameter_error(call):
    # Each used to leak a raw TypeError, ValueError or AttributeError (or,
    # for the sites, to accept a boolean or text as a latitude).
    with pytest.raises(pp.ParameterError):
        _calls_with_bad_values()[call]()
