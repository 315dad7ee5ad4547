"""Rendered images checked for what they must show (issue 6), and the render API.

The scene is the paper preset tree (3268 leaves) on a coarse ground (1 m
cells). Its light comes from the ray-casting API alone
(:func:`_raycast_light`: the sky model integrated over each receiver's
visible directions, the sun with a shadow ray), independently of the
visibility methods, so these tests check the renderer, not the methods.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

import polarplane as pp
from polarplane.errors import ParameterError
from polarplane.render import LEAF_ALBEDO, PIXEL_KINDS, branch_cones, open_sky_xyz

SITE = pp.Site(latitude=39.28583, longitude=-0.26917)
GOLDEN = Path(__file__).resolve().parent / "data" / "render_golden.png"


def _sky(hour: float) -> pp.CalibratedSky:
    sun = pp.sun_position(SITE, day_of_year=175, solar_time=hour)
    return pp.calibrate(pp.PreethamSky(sun, turbidity=3.0), SITE)


@pytest.fixture(scope="module")
def tree() -> tuple[pp.Plant, pp.Ground, pp.RenderGeometry]:
    plant = pp.tree("paper", seed=1)
    ground = pp.Ground(extent=20.0, resolution=1.0)
    return plant, ground, pp.RenderGeometry.from_plant(plant, ground)


def _raycast_light(geom: pp.RenderGeometry, plant: pp.Plant, hour: float) -> pp.RenderLight:
    """Sky by cosine-weighted ray casting of the visible sky model, sun with shadow rays."""
    sky = _sky(hour)
    scene = geom.scene
    c, n = plant.leaf_centers, plant.leaf_normals
    ids = np.arange(len(c))
    s = np.asarray(sky.sun.direction, dtype=float)
    sun_xyz = np.asarray(sky.sun_normal_xyz) if s[2] > 0 else np.zeros(3)

    def sky_e(points: np.ndarray, normals: np.ndarray, ignore: np.ndarray | None) -> np.ndarray:
        d, vis = scene.hemisphere_visibility(points, normals, 4, 8, ignore_id=ignore)
        d = d.astype(float)
        lum = np.zeros((*d.shape[:2], 3))
        up = vis & (d[..., 2] > 0)
        lum[up] = sky.xyz(d[up])
        return np.pi * lum.mean(axis=1)

    faces = []
    for sign in (1.0, -1.0):
        vis = scene.sun_visibility(c, s, sign * n, ignore_id=ids)
        cos = np.maximum(sign * (n @ s), 0.0)
        faces.append(sky_e(c, sign * n, ids) + sun_xyz * (cos * vis)[:, None])
    gv = geom.ground_vertices + np.array([0.0, 0.0, 1e-4])
    up = np.tile([0.0, 0.0, 1.0], (len(gv), 1))
    return pp.RenderLight.from_sky(sky, faces[0], faces[1], sky_e(gv, up, None))


TOP = pp.Camera(position=(0.0, 0.0, 40.0), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0),
                fov_deg=30.0, width=96, height=96)  # fmt: skip
SIDE = pp.Camera(position=(4.0, -17.0, 4.5), target=(0.0, 0.0, 3.2), fov_deg=36.0,
                 width=128, height=96)  # fmt: skip


def test_sky_pixels_match_the_sky_model_in_their_direction(tree):
    _, _, geom = tree
    cam = pp.Camera(position=(0.0, -15.0, 1.5), target=(0.0, 0.0, 6.0), fov_deg=60.0,
                    width=80, height=60)  # fmt: skip
    sky = _sky(9.0)
    light = pp.RenderLight.from_sky(
        sky,
        np.zeros((geom.n_leaves, 3)),
        np.zeros((geom.n_leaves, 3)),
        np.zeros((geom.n_ground_vertices, 3)),
    )
    frame = pp.render(geom, light, cam, spp=1, jitter=False)
    is_sky = frame.kind == PIXEL_KINDS["sky"]
    assert is_sky.sum() > 1000
    d = cam.pixel_directions()[is_sky]
    want = sky.xyz(d)
    got = frame.xyz[is_sky]
    # The sky table (128 x 512, bilinear) against the model itself: within 2 % of
    # its luminance everywhere but beside the sun (not in this view: it is behind).
    np.testing.assert_allclose(got, want, rtol=0.02, atol=1e-3 * want[:, 1].max())


def _ground_luminance(frame: pp.Rendering) -> np.ndarray:
    y = frame.luminance.copy()
    y[frame.kind != PIXEL_KINDS["ground"]] = np.nan
    return y


def _world_xy(cam: pp.Camera) -> np.ndarray:
    """Where each pixel's centre ray meets z = 0 [m] (top camera: all rays go down)."""
    d = cam.pixel_directions()
    t = -cam.position[2] / d[..., 2]
    return np.asarray(cam.position)[:2] + d[..., :2] * t[..., None]


@pytest.mark.parametrize("hour", [9.0, 12.0, 16.0])
def test_ground_under_the_tree_is_darker_and_the_shadow_lies_away_from_the_sun(tree, hour):
    plant, _, geom = tree
    light = _raycast_light(geom, plant, hour)
    frame = pp.render(geom, light, TOP, spp=4, seed=3)
    y = _ground_luminance(frame)
    xy = _world_xy(TOP)
    r = np.hypot(xy[..., 0], xy[..., 1])
    open_ground = np.nanmedian(y[r > 9.0])
    # The open ground's luminance is rho E_open / pi with the open sky and sun.
    rho = 0.2  # luminance factor of GROUND_ALBEDO
    e_open = open_sky_xyz(light_sky := _sky(hour))[1] + light_sky.sun_normal_illuminance * max(
        0.0, float(light_sky.sun.direction[2])
    )
    assert open_ground == pytest.approx(rho * e_open / np.pi, rel=0.03)
    if hour == 12.0:
        # At noon the ground under the crown (within 2 m of the trunk, seen through the
        # crown's gaps) is darker than open ground: measured 0.59 of it; without the
        # sun's shadow rays it would be 0.97 (the sky's occlusion alone).
        assert np.nanmean(y[r < 2.0]) < 0.75 * open_ground
    # The shadow (ground darker than half the open ground) lies on the side away from the sun.
    dark = (y < 0.5 * open_ground) & np.isfinite(y)
    assert dark.sum() > 20
    centroid = xy[dark].mean(axis=0)
    s = np.asarray(light_sky.sun.direction, dtype=float)
    s_h = s[:2] / np.linalg.norm(s[:2])
    assert float(centroid @ s_h) < -0.3
    # The crown's centre of mass projected along the sun onto the ground: the shadow's.
    crown = plant.leaf_centers.mean(axis=0)
    expected = crown[:2] - crown[2] * s[:2] / s[2]
    assert np.linalg.norm(centroid - expected) < 0.5 + 0.25 * np.linalg.norm(expected)


def test_leaves_are_brighter_at_noon_than_at_seven(tree):
    plant, _, geom = tree
    noon = pp.render(geom, _raycast_light(geom, plant, 12.0), SIDE, spp=4)
    seven = pp.render(geom, _raycast_light(geom, plant, 7.0), SIDE, spp=4)
    leaf = PIXEL_KINDS["leaf"]
    assert (noon.kind == leaf).sum() > 200
    assert (
        noon.luminance[noon.kind == leaf].mean() > 1.3 * seven.luminance[seven.kind == leaf].mean()
    )
    # With one exposure (the noon frame's) the displayed 7:00 frame is darker too.
    e = pp.exposure_for(noon)
    assert pp.tone_map(seven, e).mean() < pp.tone_map(noon, e).mean()


def _golden_scene() -> tuple[pp.RenderGeometry, pp.RenderLight, pp.Camera]:
    """Four leaves, a trunk and a 4 x 4 ground under a 10:00 sky; illuminances by hand."""
    leaves = np.array(
        [
            [[-1.0, -0.2, 2.0], [0.0, -0.2, 2.0], [0.0, 0.2, 2.6], [-1.0, 0.2, 2.6]],
            [[0.1, -0.3, 2.2], [1.1, -0.3, 2.2], [1.1, 0.3, 2.2], [0.1, 0.3, 2.2]],
            [[-0.5, -0.5, 3.0], [0.5, -0.5, 3.0], [0.5, 0.5, 3.2], [-0.5, 0.5, 3.2]],
            [[0.4, -0.6, 1.4], [0.4, 0.4, 1.4], [0.4, 0.4, 2.0], [0.4, -0.6, 2.0]],
        ]
    )
    cones = branch_cones([[0.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]], [2.2], [0.12], [0.06])
    g = np.linspace(-4.0, 4.0, 5)
    x, yy = np.meshgrid(g, g)
    verts = np.stack([x.ravel(), yy.ravel(), np.zeros(x.size)], axis=1)
    i = np.arange(4)
    jj, ii = np.meshgrid(i, i, indexing="ij")
    v = (jj * 5 + ii).ravel()
    tris = np.concatenate([np.stack([v, v + 1, v + 6], 1), np.stack([v, v + 6, v + 5], 1)])
    geom = pp.RenderGeometry(
        leaves=leaves, branches=cones, ground_vertices=verts, ground_triangles=tris
    )
    sky = _sky(10.0)
    front = np.array([[40e3, 42e3, 38e3], [70e3, 72e3, 66e3], [20e3, 21e3, 22e3], [5e3] * 3])
    back = 0.2 * front
    ground = np.full((25, 3), 15e3) * (0.6 + 0.4 * np.hypot(verts[:, :1], verts[:, 1:2]) / 5.7)
    light = pp.RenderLight.from_sky(sky, front, back, ground)
    cam = pp.Camera(position=(1.5, -5.0, 2.6), target=(0.0, 0.0, 1.7), fov_deg=55.0,
                    width=64, height=48)  # fmt: skip
    return geom, light, cam


def _golden_render() -> np.ndarray:
    geom, light, cam = _golden_scene()
    # The leaf albedo the golden was made and reviewed with (the default
    # LEAF_ALBEDO was (0.06, 0.12, 0.03) then).
    frame = pp.render(geom, light, cam, spp=4, seed=7, leaf_albedo=(0.06, 0.12, 0.03))
    return pp.tone_map(frame, 1.0 / 12000.0)


def test_golden_image():
    """A 64 x 48 frame against tests/data/render_golden.png.

    The golden was made once by ``_golden_render()`` (``python -c "import sys;
    sys.path.insert(0, 'tests'); import test_render as t; from PIL import Image;
    Image.fromarray(t._golden_render()).save('tests/data/render_golden.png')"``)
    and reviewed by eye, enlarged 8x: a blue sky fading to grey at the horizon
    over a sandy ground; the tilted leaf green, the edge-on horizontal leaves as
    thin light strips, the vertical leaf seen from its dim side almost black; a
    brown trunk; the trunk's and the leaves' sun shadows falling west-north-west
    on the ground, away from the 10:00 sun (azimuth 113 deg, elevation 60 deg).
    Made again when the branches took the light the open ground reflects: only
    the trunk's two columns changed (38 pixels, its shaded side and the
    crown's shadow spots on it lighter by up to 56 levels), reviewed the same way.

    Tolerance, per pixel the largest difference of its three 8-bit channels:
    at most 0.5 % of the pixels more than 2 levels off, and a mean of at most
    0.04 (room for a few edge samples to flip with floating-point differences
    between machines). Measured sensitivity: leaf albedo +5 % puts 1.3 % of the
    pixels more than 2 off, ground sky illuminance +5 % 0.8 %, sky +5 % 33 %,
    another jitter seed (0, 1, 8, 11 for the 7 used) 3.0-3.2 % (mean 1.0-1.2).
    """
    got = _golden_render().astype(int)
    with Image.open(GOLDEN) as im:
        want = np.asarray(im.convert("RGB")).astype(int)
    assert got.shape == want.shape
    diff = np.abs(got - want).max(axis=2)
    assert (diff > 2).mean() <= 0.005, (diff > 2).mean()
    assert diff.mean() <= 0.04, diff.mean()


def test_from_illumination_takes_the_hour_columns():
    plant_leaves, hours, ground_vertices = 3, 4, 5
    rng = np.random.default_rng(0)
    skies = [_sky(h) for h in (7.0, 10.0, 12.0, 17.0)]
    light = SimpleNamespace(
        scene=SimpleNamespace(skies=skies),
        front_xyz=rng.uniform(0, 1e5, (plant_leaves, hours, 3)),
        back_xyz=rng.uniform(0, 1e4, (plant_leaves, hours, 3)),
        ground_sky_xyz=rng.uniform(0, 3e4, (ground_vertices, hours, 3)),
        sun_normal_illuminance=np.array([5e4, 8e4, 9e4, 6e4]),
    )
    rl = pp.RenderLight.from_illumination(light, 2)
    np.testing.assert_array_equal(rl.leaf_front_xyz, light.front_xyz[:, 2])
    np.testing.assert_array_equal(rl.leaf_back_xyz, light.back_xyz[:, 2])
    np.testing.assert_array_equal(rl.ground_sky_xyz, light.ground_sky_xyz[:, 2])
    np.testing.assert_allclose(rl.sun_direction, skies[2].sun.direction)
    assert rl.sun_normal_xyz[1] == pytest.approx(9e4)
    # The open sky on a horizontal plane: the model's diffuse horizontal illuminance.
    assert rl.sky_illuminance_xyz[1] == pytest.approx(skies[2].target_dhi_lux, rel=0.01)
    with pytest.raises(ParameterError, match="hour_index"):
        pp.RenderLight.from_illumination(light, 4)
    assert rl.leaf_reflectance is None  # a scene without one: LEAF_ALBEDO
    light.scene.leaf_reflectance = (0.3, 0.1, 0.05)
    rl = pp.RenderLight.from_illumination(light, 2)
    np.testing.assert_array_equal(rl.leaf_reflectance, [0.3, 0.1, 0.05])


def test_render_uses_the_lights_leaf_reflectance_unless_given_one(tree):
    import dataclasses

    plant, _, geom = tree
    light = _raycast_light(geom, plant, 12.0)
    cam = pp.Camera(position=(4.0, -17.0, 4.5), target=(0.0, 0.0, 3.2), fov_deg=36.0,
                    width=32, height=24)  # fmt: skip
    red = dataclasses.replace(light, leaf_reflectance=np.array([0.4, 0.05, 0.05]))
    default = pp.render(geom, light, cam, spp=1, jitter=False).image
    given = pp.render(geom, light, cam, spp=1, jitter=False, leaf_albedo=[0.4, 0.05, 0.05]).image
    scenes = pp.render(geom, red, cam, spp=1, jitter=False).image
    np.testing.assert_array_equal(scenes, given)
    assert not np.array_equal(scenes, default)
    np.testing.assert_array_equal(
        pp.render(geom, red, cam, spp=1, jitter=False, leaf_albedo=LEAF_ALBEDO).image, default
    )
    # Hours rendered together share one leaf colour: lights that differ are
    # refused unless the call names the colour.
    with pytest.raises(ParameterError, match="leaf_reflectance differ"):
        pp.render_hours(geom, [red, light], cam, spp=1, jitter=False)
    both = pp.render_hours(geom, [red, light], cam, spp=1, jitter=False, leaf_albedo=LEAF_ALBEDO)
    np.testing.assert_array_equal(both[1].image, default)


def test_render_hours_equals_render_of_each_hour(tree):
    plant, _, geom = tree
    lights = [_raycast_light(geom, plant, h) for h in (7.0, 12.0, 18.0)]
    cam = pp.Camera(position=(4.0, -17.0, 4.5), target=(0.0, 0.0, 3.2), fov_deg=36.0,
                    width=48, height=36)  # fmt: skip
    frames = pp.render_hours(geom, lights, cam, spp=4, seed=2)
    for light, frame in zip(lights, frames, strict=True):
        one = pp.render(geom, light, cam, spp=4, seed=2)
        np.testing.assert_array_equal(frame.image, one.image)
        np.testing.assert_array_equal(frame.kind, one.kind)
    assert not np.array_equal(frames[0].image, frames[1].image)


def test_night_sun_gives_no_beam():
    sky = _sky(21.0)  # after sunset on day 175
    z = np.zeros((1, 3))
    rl = pp.RenderLight.from_sky(sky, z, z, z)
    assert not np.any(rl.sun_normal_xyz)


def test_render_refuses_mismatched_light(tree):
    _, _, geom = tree
    sky = _sky(12.0)
    bad = pp.RenderLight.from_sky(
        sky, np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((geom.n_ground_vertices, 3))
    )
    with pytest.raises(ParameterError, match="leaf_front_xyz"):
        pp.render(geom, bad, SIDE)
    with pytest.raises(ParameterError, match="spp"):
        pp.render(geom, bad, SIDE, spp=0)


@pytest.mark.parametrize(
    ("field", "bad", "where"),
    [
        ("leaf_front_xyz", (2, 1, -1.0), r"row 2 is \[0, -1, 0\]"),
        ("leaf_back_xyz", (0, 0, np.nan), r"row 0 is \[nan, 0, 0\]"),
        ("ground_sky_xyz", (4, 2, np.inf), r"row 4 is \[0, 0, inf\]"),
        ("ground_sky_xyz", (1, 1, -1e-9), r"row 1 is \[0, -1e-09, 0\]"),
        ("sky_illuminance_xyz", (1, -5.0), r"got \[[0-9.e+]+, -5, "),
        ("sun_normal_xyz", (0, np.nan), r"got \[nan, "),
    ],
)
def test_render_light_refuses_negative_or_non_finite_illuminance(field, bad, where):
    sky = _sky(12.0)
    z = np.zeros((3, 3))
    values = {"leaf_front_xyz": z, "leaf_back_xyz": z, "ground_sky_xyz": np.zeros((5, 3))}
    light = pp.RenderLight.from_sky(sky, **values, n_elevation=4, n_azimuth=8)
    wrong = np.array(getattr(light, field), dtype=float)
    wrong[bad[:-1]] = bad[-1]
    message = rf"^{field}: must be finite and >= 0 \[lux\] \(CIE XYZ\); {where}"
    with pytest.raises(ParameterError, match=message):
        dataclasses.replace(light, **{field: wrong})
    if field in values:  # through the public constructor too
        with pytest.raises(ParameterError, match=message):
            pp.RenderLight.from_sky(sky, **{**values, field: wrong}, n_elevation=4, n_azimuth=8)


def test_sky_table_refuses_negative_or_non_finite_radiance():
    xyz = np.ones((2, 4, 3))
    for value in (-1.0, np.nan):
        xyz[1, 3, 0] = value
        with pytest.raises(
            ParameterError, match=r"xyz: must be finite and >= 0 \[cd/m\^2\].*entry \(1, 3\)"
        ):
            pp.SkyTable(xyz)


def test_cameras_under_the_ground_or_too_large_are_refused(tree):
    _, _, geom = tree
    n = geom.n_leaves
    light = pp.RenderLight.from_sky(
        _sky(12.0), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((geom.n_ground_vertices, 3))
    )
    for z in (0.0, -1.0):
        low = pp.Camera(position=(0.0, -15.0, z), target=(0.0, 0.0, 3.0), width=8, height=6)
        with pytest.raises(ParameterError, match="not above the ground"):
            pp.render(geom, light, low)
        assert pp.render(geom, light, low, spp=1, ground_plane=False).image.shape[:2] == (6, 8)
    with pytest.raises(ParameterError, match="Mpx"):
        pp.Camera(position=(0.0, -15.0, 2.0), target=(0.0, 0.0, 3.0), width=16384, height=16384)


def test_absurd_renders_are_refused_at_once_with_their_cost(tree, monkeypatch):
    # 16384 x 2441 px (the 40 Mpx cap) at 4096 samples per pixel was
    # accepted: 1.6e11 camera rays, 16 h at the measured 2.8 M rays/s. The
    # core is replaced by one that fails, so a render that reaches it fails
    # at once rather than run for hours.
    import re

    from polarplane import _core

    def reached(*args):
        raise AssertionError("the render reached the core")

    _, _, geom = tree
    n = geom.n_leaves
    light = pp.RenderLight.from_sky(
        _sky(12.0), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((geom.n_ground_vertices, 3))
    )
    where = {"position": (0.0, -15.0, 2.0), "target": (0.0, 0.0, 3.0)}
    wide = pp.Camera(**where, width=16384, height=2441)
    samples = re.escape(f"{16384 * 2441 * 4096:.3g}")
    hours = 16384 * 2441 * 4096 / 2.8e6 / 3600.0  # 16.25 h
    monkeypatch.setattr(_core, "render_frames", reached)
    with pytest.raises(ParameterError, match=rf"{samples} camera samples .*about {hours:.0f} h"):
        pp.render(geom, light, wide, spp=4096)
    # Eight hours of 8192 x 4096 px frames: 17.7 GB at 66 bytes per pixel and hour.
    big = pp.Camera(**where, width=8192, height=4096)
    gb = 66 * 8192 * 4096 * 8 / 1e9
    with pytest.raises(ParameterError, match=rf"^lights: 8 hours .* {gb:.1f} GB for 8 hour"):
        pp.render_hours(geom, [light] * 8, big, spp=1)
    # The largest a scene file may ask, in the report's batches of 6 hours,
    # reaches the core.
    scene_max = pp.Camera(**where, width=8192, height=4882)
    with pytest.raises(AssertionError, match="reached the core"):
        pp.render_hours(geom, [light] * 6, scene_max, spp=256)


@pytest.mark.parametrize(
    ("position", "target", "east"),
    [((0.0, 0.0, 30.0), (0.0, 0.0, 0.0), 1.0), ((0.5, 0.5, 1.0), (0.5, 0.5, 9.0), -1.0)],
)
def test_a_scene_camera_straight_down_or_up_has_north_at_the_top(position, target, east):
    """A scene file has no up key: a vertical view used to fail ("up ... parallel to the
    view direction"). Looking down east is on the right; looking up, on the left (as the
    sky's fisheyes)."""
    from polarplane.report import camera_for
    from polarplane.scene_file import parse_scene

    spec = parse_scene(
        {"camera": {"position": list(position), "target": list(target), "fov_deg": 40.0}}
    )
    cam = camera_for(spec, None)
    w, h = cam.width, cam.height
    top, right, centre = cam.directions([[w / 2, 0.0], [w, h / 2], [w / 2, h / 2]])
    down = np.sign(target[2] - position[2])
    np.testing.assert_allclose(centre, [0.0, 0.0, down], atol=1e-12)
    # The top edge is 20 deg (half the field of view) north of the view's axis.
    np.testing.assert_allclose(
        top, [0.0, np.sin(np.radians(20.0)), down * np.cos(np.radians(20.0))], atol=1e-12
    )
    # The right edge: tan(20 deg) W / H to the east (looking down) or west (up).
    r = np.array([east * np.tan(np.radians(20.0)) * w / h, 0.0, down])
    np.testing.assert_allclose(right, r / np.linalg.norm(r), atol=1e-12)


@pytest.mark.parametrize("albedo", [0.0, 0.1, 0.2, 0.5, 0.79, 0.85, 0.9, 1.0])
def test_ground_colour_has_the_albedo_as_luminance_factor(albedo):
    """The images' ground reflects as much as the illumination's: its colour's luminance
    factor (IEC 61966-2-1: Y = 0.2126 R + 0.7152 G + 0.0722 B) is the albedo, the soil's
    hue up to where its red reaches 1, mixed towards white above (1: white). Clipping the
    scaled soil colour instead gave 0.866 for 0.9 and 0.939 for 1; the Y of the inverted
    four-decimal XYZ -> RGB matrix gave 0.99996 for 1 and was off by 2e-5 at 0.9."""
    from polarplane.render import GROUND_ALBEDO, ground_colour

    c = ground_colour(albedo)
    assert c.min() >= 0.0 and c.max() <= 1.0
    assert float(c @ [0.2126, 0.7152, 0.0722]) == pytest.approx(albedo, abs=1e-12)
    soil = np.asarray(GROUND_ALBEDO)
    if albedo <= 0.78:
        want = soil * (albedo / float(soil @ [0.2126, 0.7152, 0.0722]))
        np.testing.assert_allclose(c, want, rtol=1e-12)
    if albedo == 1.0:
        np.testing.assert_allclose(c, [1.0, 1.0, 1.0])


def test_images_of_an_illumination_show_its_ground_albedo():
    """pp.render of RenderLight.from_illumination used GROUND_ALBEDO (luminance factor 0.2)
    whatever the scene's ground_albedo lit the leaves with: the open ground beyond the
    mesh must have the luminance albedo * E_open / pi of the illumination's open ground."""
    leaf = np.array([[[-0.1, -0.1, 1.0], [0.1, -0.1, 1.0], [0.1, 0.1, 1.0], [-0.1, 0.1, 1.0]]])
    plant = pp.Plant.from_leaves(leaf)
    cam = pp.Camera(position=(0.0, -15.0, 3.0), target=(0.0, 0.0, 0.0), fov_deg=40.0,
                    width=48, height=36)  # fmt: skip
    for albedo in (0.6, 0.9):
        scene = pp.Scene(SITE, plant, day_of_year=175, solar_times=[12.0], ground_albedo=albedo)
        light = pp.illuminate(scene, method="v1", rings=8, sectors=16)
        geom = pp.RenderGeometry.from_plant(plant, scene.ground)
        frame = pp.render(geom, pp.RenderLight.from_illumination(light, 0), cam, spp=1)
        y = np.median(frame.luminance[frame.kind == PIXEL_KINDS["ground_plane"]])
        e_open = float(np.asarray(light.open_ground_illuminance)[0])
        assert y == pytest.approx(albedo * e_open / np.pi, rel=0.02)


@pytest.mark.parametrize(("width", "height"), [(160, 120), (320, 240), (1024, 768)])
def test_captions_fit_in_the_frame(width, height):
    """The captions of the methods' images, the strip and the animation: at 160 x 120 (the
    run command's --small) they ran off the right edge ("...rendering: 0.0")."""
    from polarplane.report import _caption

    lines = [
        "v1 (Visibility_1). At 12:00 solar time.",
        "Illumination: 35.93 s; rendering: 0.47 s per frame.",
        "day 175, 12:00 solar time (polar_plane)",
    ]
    out = np.asarray(_caption(np.zeros((height, width, 3), np.uint8), lines))
    band = out[height:]
    assert band.shape[0] > 0 and out.shape[1] == width
    text = np.flatnonzero((band > 128).any(axis=(0, 2)))
    assert text.min() >= 2 and text.max() <= width - 3  # a dark margin on both sides


def _frames(hour_images):
    """A stand-in for report._Frames: the images by hour index, no text chunks."""
    return SimpleNamespace(hour_images=hour_images, made_by=lambda method, at: {})


def test_the_animation_keeps_smooth_gradients_smooth(tmp_path):
    """day.gif: 256 colours per frame. Without dithering a sky's gradient fell into flat
    bands (8 x 8 block means off by 1.2 levels at the 90th percentile, 2.1 at the 99th, on
    this gradient of 6040 colours); error-diffused they keep the frame's local mean."""
    from PIL import ImageSequence

    from polarplane.report import _save_animation

    h, w = 240, 320
    yy, xx = np.mgrid[0:h, 0:w] / np.array([h, w])[:, None, None]
    rgb = [120 + 80 * xx + 30 * yy, 100 + 60 * yy + 20 * xx, 60 + 40 * xx * yy]
    img = np.round(np.stack(rgb, axis=-1)).astype(np.uint8)
    spec = SimpleNamespace(solar_times=[12.0], day_of_year=175, method="v1")
    path = _save_animation(spec, _frames({0: img}), tmp_path / "day.gif")
    with Image.open(path) as gif:
        shown = np.asarray(next(ImageSequence.Iterator(gif)).convert("RGB"))[:h].astype(float)

    def blocks(a: np.ndarray) -> np.ndarray:
        return a.reshape(h // 8, 8, w // 8, 8, 3).mean(axis=(1, 3))

    err = np.abs(blocks(shown) - blocks(img.astype(float)))
    assert np.percentile(err, 90) < 0.8 and np.percentile(err, 99) < 1.6


def test_exposure_and_tone_map_take_what_they_say_and_refuse_the_rest():
    """exposure_for took an (H, W, 3) XYZ frame (what tone_map takes) as luminance, mixing
    X and Z into its percentile; a white given as text raised TypeError; tone_map turned
    NaN pixels into 0 with a RuntimeWarning."""
    y = np.arange(1.0, 101.0).reshape(10, 10)  # cd/m^2
    xyz = np.stack([10.0 * y, y, 20.0 * y], axis=-1)
    # The 90th percentile of 1..100 (linear interpolation): 90.1 cd/m^2.
    assert pp.exposure_for(xyz) == pytest.approx(1.0 / 90.1)
    assert pp.exposure_for(y) == pytest.approx(1.0 / 90.1)
    assert pp.exposure_for(xyz, white=2.0) == pytest.approx(2.0 / 90.1)
    with pytest.raises(ParameterError, match="frame: must be a Rendering"):
        pp.exposure_for(np.ones((4, 4, 4)))
    with pytest.raises(ParameterError, match="white"):
        pp.exposure_for(y, white="a")
    with pytest.raises(ParameterError, match="white"):
        pp.exposure_for(y, white=-1.0)
    bad = xyz.copy()
    bad[3, 4, 1] = np.nan
    with pytest.raises(ParameterError, match="frame: must be finite"):
        pp.tone_map(bad, 0.01)
    # white / Y overflowed to an exposure of inf (a subnormal Y, or a white
    # near the float range), which tone_map and the images' metadata then met.
    for frame, white in ((np.full((2, 2), 1e-310), 1.0), (np.full((2, 2), 1e-3), 1e308)):
        with pytest.raises(ParameterError, match="overflows"):
            pp.exposure_for(frame, white=white)


def _linear(srgb: np.ndarray) -> np.ndarray:
    a = np.asarray(srgb, dtype=float) / 255.0
    return np.where(a <= 0.04045, a / 12.92, ((a + 0.055) / 1.055) ** 2.4)


def test_the_strip_and_the_animation_shrink_in_linear_light(tmp_path):
    """A 1-pixel black and white checkerboard is half the light of white: shrunk, it must
    show linear 0.5 (sRGB 188), as light adds up. Resized in the 8-bit sRGB values it came
    out at sRGB 128 (linear 0.22): fine sunlit leaves against dark gaps darkened."""
    from PIL import ImageSequence

    from polarplane.report import _save_animation, _save_strip

    h, w = 96, 1024
    board = np.where((np.add.outer(np.arange(h), np.arange(w)) % 2)[..., None] == 1, 255, 0)
    board = np.repeat(board, 3, axis=2).astype(np.uint8)
    frames = _frames({0: board, 1: board, 2: board})
    spec = SimpleNamespace(
        solar_times=[7.0, 12.0, 18.0],
        day_of_year=175,
        method="v1",
        output=SimpleNamespace(strip=[7.0, 12.0, 18.0]),
    )
    with Image.open(_save_strip(spec, frames, tmp_path / "strip.png")) as im:
        strip = np.asarray(im.convert("RGB"))
    assert strip.shape[1] == 2048  # 3 x 1024 shrunk to the strip's 2048 px
    inner = strip[4 : round(h * 2 / 3) - 4, 4:-4]
    assert _linear(inner).mean() == pytest.approx(0.5, abs=0.02)
    with Image.open(_save_animation(spec, frames, tmp_path / "day.gif")) as gif:
        first = np.asarray(next(ImageSequence.Iterator(gif)).convert("RGB"))
    assert first.shape[1] == 640
    inner = first[4 : round(h * 640 / 1024) - 4, 4:-4]
    assert _linear(inner).mean() == pytest.approx(0.5, abs=0.03)


def test_text_and_nan_arguments_get_the_projects_errors():
    """A colour or a beam given as text raised numpy's bare ValueError ("could not convert
    string to float"), NaN image points gave NaN ray directions."""
    leaf = np.array([[[-0.1, -0.1, 1.0], [0.1, -0.1, 1.0], [0.1, 0.1, 1.0], [-0.1, 0.1, 1.0]]])
    geom = pp.RenderGeometry(leaves=leaf)
    sky = _sky(12.0)
    z = np.zeros((1, 3))
    light = pp.RenderLight.from_sky(sky, z, z, np.zeros((0, 3)))
    cam = pp.Camera(position=(0.0, -5.0, 1.0), target=(0.0, 0.0, 1.0), width=8, height=6)
    with pytest.raises(ParameterError, match="ground_albedo: must be linear sRGB"):
        pp.render(geom, light, cam, ground_albedo="red")
    with pytest.raises(ParameterError, match="leaf_albedo: must be linear sRGB"):
        pp.render(geom, light, cam, leaf_albedo=["a", 0, 0])
    with pytest.raises(ParameterError, match="sun_normal_illuminance"):
        pp.RenderLight.from_sky(sky, z, z, np.zeros((0, 3)), sun_normal_illuminance="a")
    with pytest.raises(ParameterError, match="sun_normal_illuminance"):
        pp.RenderLight.from_sky(sky, z, z, np.zeros((0, 3)), sun_normal_illuminance=-1.0)
    with pytest.raises(ParameterError, match="xy: must be finite"):
        cam.directions([[np.nan, 2.0]])


def test_the_ground_under_the_trunk_is_shown_with_its_neighbours_light():
    # A ground vertex inside the trunk sees no sky (every ray starts in the
    # wood): its 0 is the data, but shown it darkened the cells round the
    # trunk. Images and the glTF take the mean of its neighbours instead.
    from polarplane.illuminate import GROUND_OFFSET, inside_branches
    from polarplane.render import ground_outside_wood

    plant = pp.tree("paper", seed=1).level(3)
    ground = pp.Ground(extent=12.0, resolution=0.5)
    scene = pp.Scene(pp.Site(39.28583, -0.26917), plant, 175, [7.0, 12.0], ground=ground)
    light = pp.illuminate(scene, rings=16, sectors=32)
    under = inside_branches(plant, ground.vertices + GROUND_OFFSET * ground.normals)
    assert under.sum() == 1
    (i,) = np.flatnonzero(under)
    assert (light.ground_sky_xyz[i] == 0).all()  # the data as it is
    shown = pp.RenderLight.from_illumination(light, 0).ground_sky_xyz
    n = ground.cells + 1
    j, k = divmod(int(i), n)
    around = [(j + a) * n + k + b for a in (-1, 0, 1) for b in (-1, 0, 1) if a or b]
    np.testing.assert_allclose(shown[i], light.ground_sky_xyz[around, 0].mean(axis=0))
    assert shown[i, 1] > 1000.0
    others = np.flatnonzero(~under)
    np.testing.assert_array_equal(shown[others], light.ground_sky_xyz[others, 0])
    # Without wood nothing is under it: the values stay as they are.
    leaves_only = pp.Plant.from_leaves(plant.leaf_vertices)
    open_scene = pp.Scene(scene.site, leaves_only, 175, [7.0, 12.0], ground=ground)
    values = np.zeros((len(ground.vertices), 3))
    values[i] = 5.0
    np.testing.assert_array_equal(ground_outside_wood(open_scene, values), values)


def test_pngs_carry_an_srgb_profile(tmp_path):
    # So colour-managed viewers show the display-sRGB values as sRGB.
    from io import BytesIO

    from PIL import ImageCms

    from polarplane.render import save_png

    image = np.zeros((4, 6, 3), np.uint8)
    image[1, 2] = (200, 100, 50)
    path = save_png(tmp_path / "a" / "f.png", image)
    with Image.open(path) as im:
        assert np.array_equal(np.asarray(im), image)  # the values as given
        profile = ImageCms.ImageCmsProfile(BytesIO(im.info["icc_profile"]))
    assert "sRGB" in ImageCms.getProfileDescription(profile)


def test_the_srgb_profile_is_the_same_bytes_every_time():
    # LittleCMS stamps a new profile with the current second (the header's
    # creation date, bytes 24-35), so every PNG written a second apart had
    # other bytes for the same pixels and text.
    from polarplane.render import ICC_PROFILE_DATE, srgb_icc_profile

    profile = srgb_icc_profile.__wrapped__()
    assert profile is not None
    stamped = b"".join(v.to_bytes(2, "big") for v in ICC_PROFILE_DATE)
    assert profile[24:36] == stamped and srgb_icc_profile.__wrapped__() == profile


def test_a_camera_takes_lists_and_arrays_and_keeps_floats():
    """Camera's points were annotated as tuples only, while it takes any 3 numbers;
    one built from arrays kept them, so it could not be hashed nor compared with an
    equal one (numpy's ambiguous truth value)."""
    kw = {"fov_deg": 40.0, "width": 8, "height": 6}
    tuples = pp.Camera(position=(0.0, -5.0, 1.0), target=(0.0, 0.0, 1.0), up=(0.0, 0.0, 1.0), **kw)
    arrays = pp.Camera(
        position=np.array([0, -5, 1]), target=[0.0, 0.0, 1.0], up=np.array([0.0, 0.0, 1.0]), **kw
    )
    assert arrays == tuples
    assert hash(arrays) == hash(tuples)
    assert arrays.position == (0.0, -5.0, 1.0)
    assert all(type(x) is float for x in (*arrays.position, *arrays.target, *arrays.up))
    # The centre ray points from the position to the target: +y.
    np.testing.assert_allclose(arrays.directions([[4.0, 3.0]]), [[0.0, 1.0, 0.0]], atol=1e-12)
    with pytest.raises(ParameterError, match=r"position: must be 3 finite numbers \[m\]"):
        pp.Camera(position=[0.0, 1.0], target=(0.0, 0.0, 1.0))
