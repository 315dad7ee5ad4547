"""pp.Scene and pp.illuminate: physics checked against independent values."""

from __future__ import annotations

import sys

import numpy as np
import pandas as pd
import pytest

import polarplane as pp
from polarplane.illuminate import HEURISTIC_DEFAULTS
from polarplane.orientation import horizontal_illuminance

SITE = pp.Site(39.28583, -0.26917)


def quad(center, half, normal=(0.0, 0.0, 1.0)):
    """A square leaf of half-width ``half`` [m] facing ``normal``, counter-clockwise."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    a = np.cross(n, [0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    a = a / np.linalg.norm(a)
    b = np.cross(n, a)
    c = np.asarray(center, float)
    return np.array(
        [
            c - half * a - half * b,
            c + half * a - half * b,
            c + half * a + half * b,
            c - half * a + half * b,
        ]
    )


def scene_of(leaves, hours=(7.0, 12.0, 18.0), **kw):
    plant = pp.Plant.from_leaves(np.asarray(leaves))
    return pp.Scene(SITE, plant, 175, hours, **kw)


def test_open_horizontal_and_vertical_leaves():
    # A lone horizontal leaf sees the whole sky: sky view factor 1 and the
    # sky's diffuse horizontal illuminance (an independent 128 x 256
    # quadrature of the model); a vertical one sees half the sky (DESIGN).
    s = scene_of([quad((0, 0, 2), 0.05), quad((3, 0, 2), 0.05, (1, 0, 0))])
    light = pp.illuminate(s, "polar_plane")
    assert light.sky_view_factor[0] == pytest.approx(1.0)
    assert light.sky_view_factor[1] == pytest.approx(0.5)
    dhi = np.array([horizontal_illuminance(k)[1] for k in s.skies])
    dhi -= s.sun_normal_xyz[:, 1] * np.maximum(s.sun_directions[:, 2], 0)
    np.testing.assert_allclose(light.sky_illuminance[0], dhi, rtol=5e-3)
    # The back of the horizontal leaf sees only the ground, lit as open ground
    # (the lone leaf's shadow is negligible): a E_open, where the ground's own
    # illuminance comes from its vertices' polar planes (agreeing with the
    # independent quadrature to ~1e-4).
    np.testing.assert_allclose(
        light.back_ground_illuminance[0], 0.2 * light.open_ground_illuminance, rtol=2e-3
    )
    assert np.all(light.back_sky_illuminance[0] == 0)


def test_leaf_under_a_leaf_loses_the_analytic_form_factor():
    # The lower leaf's sky view factor is 1 minus the form factor of the upper
    # leaf (Lambert's formula, pp.polygon_form_factor), up to the plane's
    # sector quadrature.
    upper = quad((0, 0, 1.5), 0.5)
    s = scene_of([quad((0, 0, 1.0), 0.01), upper], hours=(12.0,))
    light = pp.illuminate(s, "polar_plane", rings=64, sectors=128)
    f = pp.polygon_form_factor(upper - np.array([0, 0, 1.0]))
    assert light.sky_view_factor[0] == pytest.approx(1 - f, abs=0.01)
    # And the sun at noon (zenith ~16 deg) is in its shadow: the centre ray is blocked.
    assert light.sun_illuminance[0, 0] == 0.0
    assert light.sun_illuminance[1, 0] > 50_000


@pytest.mark.parametrize("method", ["polar_plane", "raycast"])
def test_without_occlusion_a_leaf_under_a_leaf_is_lit_as_if_alone(method):
    # occlusion=False: every leaf as if nothing hid its sky (docs/illumination.md),
    # for the reference too. The shaded leaf then sees the whole sky (view
    # factor 1) and gets the sky's diffuse horizontal illuminance (an
    # independent 128 x 256 quadrature of the model, minus the beam) and the
    # full beam, with the big leaf above it ignored.
    upper = quad((0, 0, 1.5), 0.5)
    s = scene_of([quad((0, 0, 1.0), 0.01), upper], hours=(9.0, 12.0))
    light = pp.illuminate(s, method, occlusion=False, raycast_samples=(32, 64))
    assert light.sky_view_factor[0] == pytest.approx(1.0)
    dhi = np.array([horizontal_illuminance(k)[1] for k in s.skies])
    dhi -= s.sun_normal_xyz[:, 1] * s.sun_directions[:, 2]
    np.testing.assert_allclose(light.sky_illuminance[0], dhi, rtol=5e-3)
    np.testing.assert_allclose(
        light.sun_illuminance[0], s.sun_normal_xyz[:, 1] * s.sun_directions[:, 2], rtol=1e-12
    )


def test_sun_follows_the_cosine_law_and_night_is_dark():
    s = scene_of([quad((0, 0, 2), 0.05, (0.3, -0.2, 1.0))], hours=(3.0, 9.0, 12.0))
    light = pp.illuminate(s, "polar_plane")
    n = s.plant.leaf_normals[0]
    want = s.sun_normal_xyz[:, 1] * np.maximum(s.sun_directions @ n, 0)
    np.testing.assert_allclose(light.sun_illuminance[0], want, rtol=1e-12)
    assert light.sky_illuminance[0, 0] == 0 and light.sun_illuminance[0, 0] == 0
    assert np.all(np.isfinite(light.front_xyz)) and np.all(np.isfinite(light.par_umol()))


@pytest.fixture(scope="module")
def small_tree():
    plant = pp.tree("shrub", seed=2).level(2)
    return pp.Scene(SITE, plant, 175, (8.0, 12.0, 16.0))


def test_polar_plane_agrees_with_the_raycast_reference(small_tree):
    ref = pp.illuminate(small_tree, "raycast", raycast_samples=(64, 128), ground=False)
    pp_ = pp.illuminate(small_tree, "polar_plane", ground=False)
    ok = ref.sky_illuminance > 0
    err = np.abs(pp_.sky_illuminance[ok] / ref.sky_illuminance[ok] - 1)
    assert err.mean() < 0.04, err.mean()
    # The sky view factor is geometry alone: unbiased against the rays.
    bias = (pp_.sky_view_factor - ref.sky_view_factor).mean()
    assert abs(bias) < 0.01, bias
    assert ref.sky_view_factor.mean() < 0.9  # the tree really occludes


def test_ground_reflection_agrees_with_rays_into_the_shaded_ground(small_tree):
    # Both methods see the same shaded ground (the ground vertices' own light);
    # the reference's rays meet it point by point, the planes' sector centres
    # likewise: the back faces' reflected light must agree on average.
    ref = pp.illuminate(small_tree, "raycast", raycast_samples=(32, 64))
    pp_ = pp.illuminate(small_tree, "polar_plane")
    r, p = ref.back_ground_illuminance[:, 1], pp_.back_ground_illuminance[:, 1]
    lit = r > 0.05 * r.max()
    assert abs(p[lit].sum() / r[lit].sum() - 1) < 0.03
    assert np.median(np.abs(p[lit] / r[lit] - 1)) < 0.08


def test_heuristics_stay_between_dark_and_open(small_tree):
    open_ = pp.illuminate(small_tree, "polar_plane", occlusion=False, ground=False)
    for m in ("v1", "v2", "v3"):
        h = pp.illuminate(small_tree, m, ground=False)
        assert np.all(h.sky_illuminance >= 0)
        assert np.all(h.sky_illuminance <= open_.sky_illuminance * (1 + 1e-9) + 1e-9)
        assert h.sky_view_factor.mean() < 0.95


def test_ground_under_the_tree_is_darker_at_noon(small_tree):
    light = pp.illuminate(small_tree, "polar_plane")
    g = small_tree.ground.vertices
    total = light.ground_xyz[:, 1, 1]
    lo, hi = small_tree.plant.crown_bounds()
    c = 0.5 * (lo + hi)
    near = np.linalg.norm(g[:, :2] - c[:2], axis=1) < 0.3
    far = np.linalg.norm(g[:, :2] - c[:2], axis=1) > 0.45 * small_tree.ground.extent
    assert near.any() and far.any()
    assert total[near].mean() < 0.5 * total[far].mean()
    np.testing.assert_allclose(total[far].mean(), light.open_ground_illuminance[1], rtol=0.05)
    # The same as a table, one row per vertex and hour, with PAR of daylight
    # (about 18 umol/s per klx, as for the leaves).
    df = light.ground_dataframe()
    assert len(df) == len(g) * small_tree.hours
    noon = df[df["solar_time_h"] == 12.0]
    np.testing.assert_allclose(noon["total_lux"], total)
    np.testing.assert_allclose(noon["x_m"], g[:, 0])
    lit = noon["total_lux"] > 1000
    assert 16 < np.median(noon["par_umol_m2_s"][lit] / noon["total_lux"][lit] * 1000) < 21
    with pytest.raises(pp.ParameterError, match="ground=False"):
        pp.illuminate(small_tree, "v1", ground=False).ground_dataframe()


def test_table_export(tmp_path, small_tree):
    light = pp.illuminate(small_tree, "v1", ground=False)
    df = light.to_dataframe()
    nl = len(small_tree.plant)
    assert len(df) == nl * 3
    assert {
        "leaf",
        "solar_time_h",
        "x_m",
        "nz",
        "area_m2",
        "front_sky_lux",
        "front_sun_lux",
        "back_lux",
        "front_par_umol_m2_s",
    } <= set(df.columns)
    np.testing.assert_allclose(df["front_sky_lux"].to_numpy(), light.sky_illuminance.ravel())
    import pandas as pd

    back = pd.read_parquet(light.to_parquet(tmp_path / "l.parquet"))
    assert back.shape == df.shape
    csv = pd.read_csv(light.to_csv(tmp_path / "l.csv"))
    np.testing.assert_allclose(csv["front_lux"], df["front_lux"], rtol=1e-9)
    zipped = pd.read_csv(light.to_csv(tmp_path / "l.csv.gz"))  # compressed as pandas infers
    np.testing.assert_allclose(zipped["front_lux"], df["front_lux"], rtol=1e-9)
    # A name of the other format is refused before anything is written.
    with pytest.raises(pp.errors.ParameterError, match=r"names a \.csv file.*use to_csv"):
        light.to_parquet(tmp_path / "no" / "wrong.CSV")
    with pytest.raises(pp.errors.ParameterError, match=r"names a \.parquet file.*use to_parquet"):
        light.to_csv(tmp_path / "no" / "wrong.parquet")
    for compressed in ("wrong.csv.bz2", "wrong.csv.zip"):
        with pytest.raises(pp.errors.ParameterError, match="use to_csv"):
            light.to_parquet(tmp_path / "no" / compressed)
    with pytest.raises(pp.errors.ParameterError, match="use to_parquet"):
        light.to_csv(tmp_path / "no" / "wrong.parquet.xz")
    with pytest.raises(pp.errors.ParameterError, match="compresses inside the file"):
        light.to_parquet(tmp_path / "no" / "wrong.parquet.gz")  # plain Parquet under a .gz
    assert not (tmp_path / "no").exists()
    # PAR per lux of daylight: about 18 umol/s per klx (issue 2's figure).
    lit = light.front_illuminance > 1000
    ratio = light.par_umol()[lit] / light.front_illuminance[lit] * 1000
    assert 16 < np.median(ratio) < 21
    # The tabulated PAR-per-lux equals the colour module's spectral conversion.
    from polarplane.colour import illuminance_to_par_umol

    x = light.front_xyz[lit][:50]
    exact = illuminance_to_par_umol(x[:, 1], x[:, :2] / x.sum(axis=1)[:, None])
    np.testing.assert_allclose(light.par_umol()[lit][:50], exact, rtol=1e-3)


def test_bad_input():
    s = scene_of([quad((0, 0, 2), 0.05)], hours=(12.0,))
    with pytest.raises(pp.ParameterError, match="method"):
        pp.illuminate(s, "magic")
    with pytest.raises(pp.ParameterError, match="params"):
        pp.illuminate(s, "v1", params={"nope": 1.0})
    with pytest.raises(pp.ParameterError, match="solar_times"):
        pp.Scene(SITE, s.plant, 175, [25.0])
    with pytest.raises(pp.ParameterError, match="ground_albedo"):
        pp.Scene(SITE, s.plant, 175, [12.0], ground_albedo=2)
    for bad in (0, 5, 1.5, True):
        with pytest.raises(pp.ParameterError, match="mask_samples"):
            pp.illuminate(s, mask_samples=bad)  # type: ignore[arg-type]
    # Each refused under the name the caller passed, before the skies are made.
    with pytest.raises(pp.ParameterError, match=r"^dome_level: .*\[0, 9\], got 10"):
        pp.illuminate(s, dome_level=10)
    for flag in ("occlusion", "branches", "own_plane", "ground", "back_faces", "reuse_masks"):
        with pytest.raises(pp.ParameterError, match=f"^{flag}: must be True or False, got 'no'"):
            pp.illuminate(s, **{flag: "no"})  # type: ignore[arg-type]
    with pytest.raises(pp.ParameterError, match=r"^progress: must be a function"):
        pp.illuminate(s, progress=5)  # type: ignore[arg-type]
    # A plane too fine for the orientation table of its sectors at every one
    # of its (2 stacks + 1) x slices orientations (684 at the defaults): the
    # plane named (as the plane's own cap is), with the most sectors the table takes.
    with pytest.raises(
        pp.ParameterError, match=r"^rings: rings \* sectors = 128 \* 512 .*684 o.*49056"
    ):
        pp.illuminate(s, rings=128, sectors=512)
    pp.PolarPlane(128, 512)  # a plane the masks take
    assert "skies" not in s.__dict__  # nothing computed for the refused calls


def test_sub_sector_masks_weigh_each_sector_by_its_open_rays():
    # mask_samples=2: a sector's visible share is the fraction of its 2 x 2
    # sub-sector centre rays that escape. Check the front sky view factor
    # against the BVH casting those rays (an independent intersector), with
    # the sector's side of the horizon taken from its own centre.
    plant = pp.tree("paper", seed=3).level(2)
    s = pp.Scene(SITE, plant, 175, [12.0])
    n, m, k = 16, 32, 2
    light = pp.illuminate(
        s, rings=n, sectors=m, mask_samples=k, branches=False, back_faces=False, ground=False
    )
    nl = len(plant)
    centers, normals = plant.leaf_centers, plant.leaf_normals
    rays = pp.RayScene(polygons=np.ascontiguousarray(plant.leaf_vertices))
    fine = pp.PolarPlane(k * n, k * m).sector_directions
    hit = rays.sector_occlusion(centers, normals, fine, np.arange(nl)).reshape(nl, n, k, m, k)
    open_share = 1.0 - hit.mean(axis=(2, 4))  # (L, n, m)
    coarse = pp.PolarPlane(n, m).sector_directions  # (n m, 3) local
    # The core's tangent frame (Duff et al. 2017): t, and b = n x t.
    sign = np.copysign(1.0, normals[:, 2])
    a = -1.0 / (sign + normals[:, 2])
    t = np.stack(
        [
            1.0 + sign * normals[:, 0] ** 2 * a,
            sign * normals[:, 0] * normals[:, 1] * a,
            -sign * normals[:, 0],
        ],
        axis=1,
    )
    b = np.cross(normals, t)
    up = coarse[None, :, 0] * t[:, None, 2] + coarse[None, :, 1] * b[:, None, 2]
    up = up + coarse[None, :, 2] * normals[:, None, 2]
    want = (open_share.reshape(nl, -1) * (up > 0)).sum(axis=1) / (n * m)
    assert hit.mean() > 0.1  # the crown really occludes
    # Measured: at most one sub-ray differs (a tie, 1/2048); one ray per
    # sector (mask_samples=1) would differ by 4e-3 on average.
    np.testing.assert_allclose(light.sky_view_factor, want, atol=1e-3)
    assert np.abs(light.sky_view_factor - want).mean() < 2e-5


def test_polar_plane_masks_equal_rays_through_the_sector_centres_on_a_tree():
    # Issue 5's proof of exactness on a real tree: every leaf's front mask from
    # the polar-plane projection equals ray casting (the BVH, an independent
    # intersector) through the same sector-centre directions, up to ties on
    # sector boundaries.
    from polarplane import _core

    plant = pp.tree("paper", seed=3).level(2)
    polys = np.ascontiguousarray(plant.leaf_vertices)
    centers = np.ascontiguousarray(plant.leaf_centers)
    normals = np.ascontiguousarray(plant.leaf_normals)
    nl = len(plant)
    occ = _core.OcclusionScene(polys, np.zeros((0, 9)), nl)
    masks, _ = occ.masks(centers, normals, np.arange(nl, dtype=np.uint32), 16, 32)
    bits = np.unpackbits(masks.view(np.uint8), bitorder="little").reshape(nl, 16, 64)[:, :, :32]
    rays = pp.RayScene(polygons=polys)
    local = pp.PolarPlane(16, 32).sector_directions
    hit = rays.sector_occlusion(centers, normals, local, np.arange(nl)).reshape(nl, 16, 32)
    differ = int((bits.astype(bool) != hit).sum())
    assert hit.sum() > 0.1 * hit.size  # the crown really occludes
    assert differ <= 1e-4 * hit.size, f"{differ} of {hit.size} sectors differ"


def test_sunlit_fractions_faces_and_the_daily_light_integral():
    # Two lone leaves, one facing up and one facing down (its front is its
    # lower face), over a clear midsummer day in Valencia, sunrise to sunset.
    hours = np.arange(5.0, 19.5, 0.5)
    s = scene_of([quad((0, 0, 2), 0.05), quad((3, 0, 2), 0.05, (0, 0, -1))], hours=hours)
    light = pp.illuminate(s, "polar_plane", ground=False)
    up = s.sun_directions[:, 2] > 0
    # Nothing shades a lone leaf: the face the sun is in front of is fully sunlit.
    np.testing.assert_array_equal(light.sunlit_fraction[0], up.astype(float))
    np.testing.assert_array_equal(light.back_sunlit_fraction[0], 0.0)
    np.testing.assert_array_equal(light.sunlit_fraction[1], 0.0)
    np.testing.assert_array_equal(light.back_sunlit_fraction[1], up.astype(float))
    cos = np.maximum(s.sun_directions[:, 2], 0.0)
    np.testing.assert_allclose(
        light.sun_illuminance[0], light.sun_normal_illuminance * cos * light.sunlit_fraction[0]
    )
    # Upper and lower pick the face by the normal's z, leaf by leaf.
    np.testing.assert_array_equal(light.par_umol("upper")[0], light.par_umol("front")[0])
    np.testing.assert_array_equal(light.par_umol("upper")[1], light.par_umol("back")[1])
    np.testing.assert_array_equal(
        light.daily_integral("lower"),
        [light.daily_integral("back")[0], light.daily_integral("front")[1]],
    )
    # The open upper face's daily light integral against pvlib's clear-sky
    # global irradiation of that day (Ineichen-Perez, T_L = the scene's
    # turbidity 3) times the PAR photons per joule of clear daylight's global
    # irradiance, about 1.9 to 2.1 umol/J in the literature (McCree 1972;
    # Alados et al. 1996 for southern Spain). The leaf misses the half hour
    # after sunrise and before sunset: under 1 % of the day.
    import pandas as pd
    import pvlib

    t = pd.date_range("2025-06-24", "2025-06-25", freq="1min", tz="UTC")
    zen = pvlib.solarposition.get_solarposition(t, SITE.latitude, SITE.longitude)
    zen = zen["apparent_zenith"]
    am = pvlib.atmosphere.get_absolute_airmass(pvlib.atmosphere.get_relative_airmass(zen))
    ghi = pvlib.clearsky.ineichen(zen, am, 3.0, dni_extra=pvlib.irradiance.get_extra_radiation(175))
    global_mj = ghi["ghi"].sum() * 60 / 1e6  # [MJ m^-2 d^-1]
    dli = light.daily_integral("upper", "par")
    assert 1.9 * 0.99 < dli[0] / global_mj < 2.1
    # A lone horizontal leaf's upper face gets what open ground does.
    assert light.open_daily_integral("par") == pytest.approx(dli[0], rel=0.01)
    assert dli[1] == pytest.approx(dli[0], rel=1e-9)  # the same two faces, swapped
    # ... and equals the integral of the hourly PAR: umol/s over 14.5 h.
    want = np.trapezoid(light.par_umol("upper")[0], hours) * 3600 / 1e6
    assert dli[0] == pytest.approx(want, rel=1e-12)
    # The table carries them, with the leaf's cluster.
    df = light.to_dataframe()
    np.testing.assert_array_equal(df["back_sunlit_fraction"], light.back_sunlit_fraction.ravel())
    np.testing.assert_allclose(
        df["total_par_umol_m2_s"], df["front_par_umol_m2_s"] + df["back_par_umol_m2_s"]
    )
    assert {"cluster", "back_sky_view_factor", "total_lux"} <= set(df.columns)
    assert df.attrs["day_of_year"] == 175 and df.attrs["method"] == "polar_plane"
    assert light.hour_index(12.0) == 14
    with pytest.raises(pp.ParameterError, match="not one of the scene's solar times"):
        light.hour_index(12.25)
    with pytest.raises(pp.ParameterError, match="face"):
        light.daily_integral("top")
    with pytest.raises(pp.ParameterError, match="quantity"):
        light.daily_integral("front", "watts")


def test_hours_must_increase_and_an_integral_needs_two():
    leaf = [quad((0, 0, 2), 0.05)]
    for bad in ([12.0, 7.0, 18.0], [7.0, 12.0, 12.0]):
        with pytest.raises(pp.ParameterError, match="must increase"):
            scene_of(leaf, hours=bad)
    light = pp.illuminate(scene_of(leaf, hours=(12.0,)), "v1")
    with pytest.raises(pp.ParameterError, match="two solar times"):
        light.daily_integral()


def test_masks_are_reused_across_days_and_match_fresh_ones():
    plant = pp.tree("paper", seed=1).level(3)
    kw = {"rings": 16, "sectors": 32}
    first = pp.illuminate(pp.Scene(SITE, plant, 100, [9, 12]), **kw)
    assert "masks_reused" not in first.info and "masks" in first.seconds
    # Another day and other hours: the same masks, taken from the plant.
    june = pp.Scene(SITE, plant, 175, [8, 13, 17])
    again = pp.illuminate(june, **kw)
    assert again.info["masks_reused"] == ["ground", "front", "back"]
    assert "masks" not in again.seconds
    fresh = pp.illuminate(june, reuse_masks=False, **kw)
    for name in ("sky_illuminance", "back_sky_illuminance", "ground_sky_xyz", "sky_view_factor"):
        assert np.array_equal(getattr(again, name), getattr(fresh, name)), name
    # Another plane, other branches or another ground: computed afresh.
    assert "masks_reused" not in pp.illuminate(june, rings=8, sectors=16).info
    assert "masks_reused" not in pp.illuminate(june, branches=False, **kw).info
    other = pp.Scene(SITE, plant, 175, [12], ground=pp.Ground(extent=12.0, resolution=1.0))
    reused = pp.illuminate(other, **kw)
    assert reused.info["masks_reused"] == ["front", "back"]
    # Only the masks computed by the call are counted as its work.
    assert len(reused.info["mask_work"]) == 1
    # Without occlusion there are no masks, and no masks stage.
    assert "masks" not in pp.illuminate(june, occlusion=False, **kw).seconds
    # Threads lighting one plant at once share the store safely.
    from concurrent.futures import ThreadPoolExecutor

    fresh_plant = pp.tree("paper", seed=2).level(3)
    scenes = [pp.Scene(SITE, fresh_plant, 175, [12]) for _ in range(4)]
    with ThreadPoolExecutor(4) as pool:
        lights = list(
            pool.map(
                lambda sc_n: pp.illuminate(sc_n[0], rings=sc_n[1], sectors=16, ground=False),
                zip(scenes, (8, 8, 12, 16), strict=True),
            )
        )
    assert np.array_equal(lights[0].sky_illuminance, lights[1].sky_illuminance)


def test_daylight_coefficients_are_reused_across_days_to_the_bit(monkeypatch):
    # The masks' daylight coefficients are kept with them, so another day
    # costs their products only; the light is that of a fresh call to the bit.
    plant = pp.tree("paper", seed=1).level(3)
    kw = {"rings": 16, "sectors": 32}
    first = pp.illuminate(pp.Scene(SITE, plant, 100, [9, 12]), **kw)
    assert "light_reused" not in first.info
    june = pp.Scene(SITE, plant, 175, [8, 13, 17])
    again = pp.illuminate(june, **kw)
    assert again.info["light_reused"] == ["ground", "front", "back"]
    fresh = pp.illuminate(june, reuse_masks=False, **kw)
    assert "light_reused" not in fresh.info

    def same(a, b):
        for table in ("to_dataframe", "ground_dataframe"):
            x, y = getattr(a, table)(), getattr(b, table)()
            assert x.equals(y), table

    same(again, fresh)
    # What they depend on besides the masks: the table's orientation grid
    # and dome, own planes or the neighbours', the ground grid.
    for other in ({"stacks": 6}, {"dome_level": 4}, {"own_plane": False}):
        light = pp.illuminate(june, **kw, **other)
        assert light.info["masks_reused"] == ["ground", "front", "back"]
        assert "light_reused" not in light.info, other
        assert pp.illuminate(june, **kw, **other).info["light_reused"] == [
            "ground",
            "front",
            "back",
        ]
    grid = pp.Scene(SITE, plant, 175, [12], ground=pp.Ground(extent=12.0, resolution=1.0))
    assert "light_reused" not in pp.illuminate(grid, **kw).info
    # Without masks (no occlusion, or a heuristic) the open light is kept by
    # face and ground mesh too: another mesh's vertices are lit afresh.
    for method in ("polar_plane", "v1"):
        for scene in (june, grid):
            light = pp.illuminate(scene, method, occlusion=False, **kw)
            same(light, pp.illuminate(scene, method, occlusion=False, reuse_masks=False, **kw))
    # Past their bytes they are not kept (the masks are), and the light is the same.
    monkeypatch.setattr(sys.modules["polarplane.illuminate"], "LIGHT_CACHE_BYTES", 1000)
    lean = pp.tree("paper", seed=3).level(3)
    pp.illuminate(pp.Scene(SITE, lean, 100, [12]), **kw)
    kept = pp.illuminate(pp.Scene(SITE, lean, 175, [8, 13, 17]), **kw)
    assert kept.info["masks_reused"] == ["ground", "front", "back"]
    assert "light_reused" not in kept.info
    same(kept, pp.illuminate(pp.Scene(SITE, lean, 175, [8, 13, 17]), reuse_masks=False, **kw))


def test_coefficients_that_did_not_fit_are_not_gathered_again(monkeypatch):
    # A face whose coefficients passed the room left is lit from its masks on
    # later days without being gathered up to that room again (and dropped):
    # with nothing evicted the room cannot grow, unless the cap does.
    module = sys.modules["polarplane.illuminate"]
    monkeypatch.setattr(module, "LIGHT_CACHE_BYTES", 1000)
    budgets: list[int] = []
    gather = module._core.face_light_kept

    def spy(*args, **kwargs):
        budgets.append(kwargs["budget"])
        return gather(*args, **kwargs)

    monkeypatch.setattr(module._core, "face_light_kept", spy)
    plant = pp.tree("paper", seed=1).level(3)
    kw = {"rings": 16, "sectors": 32}
    first = pp.illuminate(pp.Scene(SITE, plant, 100, [9, 12]), **kw)
    assert budgets == [1000, 1000, 1000]
    assert first.info["light_not_kept"] == ["ground", "front", "back"]
    june = pp.Scene(SITE, plant, 175, [8, 13, 17])
    again = pp.illuminate(june, **kw)
    assert budgets[3:] == [0, 0, 0], budgets
    assert again.info["light_not_kept"] == ["ground", "front", "back"]
    assert again.info["masks_reused"] == ["ground", "front", "back"]
    fresh = pp.illuminate(june, reuse_masks=False, **kw)
    for table in ("to_dataframe", "ground_dataframe"):
        assert getattr(again, table)().equals(getattr(fresh, table)()), table
    # With room to spare they are gathered and kept, and reused after that.
    monkeypatch.setattr(module, "LIGHT_CACHE_BYTES", 1 << 29)
    kept = pp.illuminate(june, **kw)
    assert "light_not_kept" not in kept.info and min(budgets[-3:]) > 1000
    assert pp.illuminate(june, **kw).info["light_reused"] == ["ground", "front", "back"]


def test_threads_keep_no_more_daylight_coefficients_than_the_cap(monkeypatch):
    # Two threads lighting one plant with other settings at once both see the
    # room left before either keeps its coefficients: the cap is checked
    # again as they are kept, so together they stay within it.
    import threading
    from concurrent.futures import ThreadPoolExecutor

    module = sys.modules["polarplane.illuminate"]
    kw = {"rings": 16, "sectors": 32, "ground": False, "back_faces": False}
    probe = pp.tree("paper", seed=1).level(3)
    pp.illuminate(pp.Scene(SITE, probe, 175, [12]), **kw)
    (one,) = [v.nbytes for k, v in probe.__dict__["_mask_cache"].items() if k[0] == "coefficients"]
    monkeypatch.setattr(module, "LIGHT_CACHE_BYTES", int(1.5 * one))
    both = threading.Barrier(2)
    gather = module._core.face_light_kept

    def together(*args, **kwargs):
        both.wait(timeout=60)
        return gather(*args, **kwargs)

    monkeypatch.setattr(module._core, "face_light_kept", together)
    plant = pp.tree("paper", seed=1).level(3)
    with ThreadPoolExecutor(2) as pool:
        lights = list(
            pool.map(
                lambda b: pp.illuminate(pp.Scene(SITE, plant, 175, [12]), branches=b, **kw),
                (True, False),
            )
        )
    assert all(light.sky_illuminance.shape == (len(plant), 1) for light in lights)
    kept = [v.nbytes for k, v in plant.__dict__["_mask_cache"].items() if k[0] == "coefficients"]
    assert len(kept) == 1 and sum(kept) <= module.LIGHT_CACHE_BYTES


def test_kept_daylight_coefficients_need_no_masks(monkeypatch):
    # Past the masks' bytes the masks are not kept, but the coefficients
    # made from them are: another day then needs no masks at all (it made
    # them all again, 1.9 s of the paper tree's 2.3 s, and used none).
    monkeypatch.setattr(sys.modules["polarplane.illuminate"], "MASK_CACHE_BYTES", 0)
    plant = pp.tree("paper", seed=1).level(3)
    kw = {"rings": 16, "sectors": 32}
    first = pp.illuminate(pp.Scene(SITE, plant, 100, [9, 12]), **kw)
    assert first.info["masks_not_kept"] == ["ground", "front", "back"]
    june = pp.Scene(SITE, plant, 175, [8, 13, 17])
    again = pp.illuminate(june, **kw)
    assert again.info["light_reused"] == ["ground", "front", "back"]
    assert "mask_work" not in again.info and "masks" not in again.seconds
    assert "occluders" not in again.seconds
    fresh = pp.illuminate(june, reuse_masks=False, **kw)
    for table in ("to_dataframe", "ground_dataframe"):
        assert getattr(again, table)().equals(getattr(fresh, table)()), table
    # Another setting of the light stage has no coefficients kept: its masks are made.
    other = pp.illuminate(june, own_plane=False, **kw)
    assert len(other.info["mask_work"]) == 3 and "light_reused" not in other.info


def test_an_illumination_prints_as_one_line():
    plant = pp.Plant.from_leaves(quad((0.0, 0.0, 1.0), 0.1)[None])
    light = pp.illuminate(pp.Scene(SITE, plant, 175, [9, 12]), rings=8, sectors=16)
    text = repr(light)
    assert "\n" not in text and len(text) < 400, text
    assert text.startswith("Illumination(method='polar_plane', leaves=1, hours=2 (9..12 h)")
    assert "mean front sky view factor=1.000" in text and "masks" in text


@pytest.mark.parametrize("method", ["polar_plane", "raycast"])
def test_progress_hears_the_stages_and_the_share_done(method):
    plant = pp.tree("paper", seed=1, level=3)
    scene = pp.Scene(SITE, plant, 175, [12])
    heard: list[tuple[str, float | None]] = []

    def progress(message, done=None):
        heard.append((message, done))

    kw = {"raycast_samples": (8, 16)} if method == "raycast" else {"rings": 8, "sectors": 16}
    light = pp.illuminate(scene, method, progress=progress, reuse_masks=False, **kw)
    stages = [m for m, d in heard if d is None]
    long = "occlusion masks (front and back)" if method == "polar_plane" else "ray casting"
    assert any(s.startswith(long) for s in stages), stages
    shares = [d for m, d in heard if d is not None and m.startswith(long)]
    # Rising to the whole stage, front and back counted as one.
    assert shares and shares == sorted(shares) and shares[-1] == 1.0
    assert all(0.0 <= d <= 1.0 for d in shares)
    # A one-argument callable hears the stages only; the light is the same.
    said: list[str] = []
    again = pp.illuminate(scene, method, progress=said.append, reuse_masks=False, **kw)
    assert said == stages
    assert np.array_equal(again.sky_illuminance, light.sky_illuminance)


def test_a_night_only_scene_is_warned_of():
    plant = pp.Plant.from_leaves(quad((0.0, 0.0, 1.0), 0.1)[None])
    # Polar night at 70 N in late December: the sun never rises.
    scene = pp.Scene(pp.Site(70.0, 0.0), plant, 355, [11, 12, 13])
    with pytest.warns(UserWarning, match="sun is below the horizon at every solar time"):
        light = pp.illuminate(scene, rings=8, sectors=16)
    assert np.all(light.sky_illuminance == 0) and np.all(light.sun_illuminance == 0)


def test_progress_shares_are_opt_in_and_sub_sector_planes_are_checked_first():
    plant = pp.Plant.from_leaves(quad((0.0, 0.0, 1.0), 0.1)[None])
    scene = pp.Scene(SITE, plant, 175, [12])
    heard: list[tuple] = []

    def anything(*args):  # like print or logging.info: no parameter named done
        heard.append(args)

    pp.illuminate(scene, rings=8, sectors=16, progress=anything, reuse_masks=False)
    assert heard and all(len(a) == 1 for a in heard)
    # 4 x 4 sub-sectors of a 2000-ring plane: named as mask_samples, before any work.
    with pytest.raises(pp.errors.ParameterError, match="mask_samples: 4 x 4 sub-sectors"):
        pp.illuminate(scene, rings=2000, sectors=16, mask_samples=4)


def test_ctrl_c_stops_the_masks_at_once():
    # Ctrl-C during a long mask stage raises within a few receivers, rather
    # than after the whole stage (the core runs with the GIL released).
    import os
    import signal
    import threading
    import time

    from polarplane import _core
    from polarplane._progress import counted

    rng = np.random.default_rng(1)
    u, v = rng.normal(size=(2, 3000, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    v = np.cross(u, v)
    v /= np.linalg.norm(v, axis=1)[:, None]
    corners = np.stack([-u - v, u - v, u + v, -u + v], axis=1) * 0.05
    polygons = np.ascontiguousarray(rng.uniform(-1, 1, (3000, 1, 3)) + corners)
    occ = _core.OcclusionScene(polygons, np.zeros((0, 8)), len(polygons))
    n = 40_000
    points = np.ascontiguousarray(rng.uniform(-1, 1, (n, 3)))
    normals = rng.normal(size=(n, 3))
    normals = np.ascontiguousarray(normals / np.linalg.norm(normals, axis=1)[:, None])
    skip = np.full(n, np.iinfo(np.uint32).max, np.uint32)
    start = time.perf_counter()
    occ.masks(points[:1000], normals[:1000], skip[:1000], 64, 128)
    whole = (time.perf_counter() - start) * n / 1000  # the stage's time, estimated
    if whole < 2.0:  # a machine so fast that the stage would end before the signal
        pytest.skip(f"the mask stage takes {whole:.1f} s here, too short to interrupt")

    def masks(counter):
        return occ.masks(points, normals, skip, 64, 128, counter)

    # Python's own handler, as a terminal gives it: a shell starting pytest
    # in the background (`make test &`) leaves SIGINT ignored, and Python
    # then installs none.
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        timer = threading.Timer(0.2, lambda: os.kill(os.getpid(), signal.SIGINT))
        timer.start()
        start = time.perf_counter()
        with pytest.raises(KeyboardInterrupt):
            counted(masks, None, "masks", 0, n)
        assert time.perf_counter() - start < min(1.0, whole / 2)
        timer.join()
    finally:
        signal.signal(signal.SIGINT, before)

    # A progress callable's own error stops the core just as soon.
    def failing(message, done):
        raise RuntimeError("the display went away")

    start = time.perf_counter()
    with pytest.raises(RuntimeError, match="display"):
        counted(masks, failing, "masks", 0, n)
    assert time.perf_counter() - start < min(1.0, whole / 2)


def test_a_coaxial_disc_quantises_the_view_to_whole_rings():
    # docs/polar-plane.md: every sector centre of a ring is at one polar
    # angle, so a disc centred above the receiver hides whole rings, and the
    # sky view factor is a whole number of rings, within 1/(2n) of the exact
    # 1 - R^2/(R^2 + h^2); moved sideways the disc cuts rings unevenly and
    # the error falls well below that quantum.
    t = np.arange(96) * 2 * np.pi / 96
    ring = np.column_stack([np.cos(t), np.sin(t), np.zeros(96)])
    receiver = 0.002 * ring + [0.0, 0.0, 0.5]
    radius, height = 1.0, 0.25
    exact = 1 - radius**2 / (radius**2 + height**2)
    n = 64
    for shift, bound in (((0.0, 0.0, 0.0), 0.5 / n), ((0.4, 0.3, 0.0), 2e-3)):
        disc = radius * ring + [0.0, 0.0, 0.5 + height] + np.asarray(shift)
        # The polygon's own view factor (Lambert), for the shifted disc.
        v = disc - receiver.mean(axis=0)
        v /= np.linalg.norm(v, axis=1)[:, None]
        w = np.roll(v, -1, axis=0)
        c = np.cross(v, w)
        angles = np.arccos(np.sum(v * w, axis=1))
        hidden = abs(np.sum(c[:, 2] / np.linalg.norm(c, axis=1) * angles)) / (2 * np.pi)
        if shift == (0.0, 0.0, 0.0):
            assert hidden == pytest.approx(1 - exact, abs=2e-3)  # the 96-gon is a disc
        plant = pp.Plant.from_leaves(np.array([receiver, disc]))
        scene = pp.Scene(SITE, plant, 175, [12], sky_calibration="none")
        light = pp.illuminate(scene, rings=n, sectors=2 * n, back_faces=False, ground=False)
        view = light.sky_view_factor[0]
        assert abs(view - (1 - hidden)) <= bound
        if shift == (0.0, 0.0, 0.0):
            assert view * n == pytest.approx(round(view * n), abs=1e-9)  # whole rings
            assert abs(view - (1 - hidden)) > 0.2 / n  # and visibly so here


def test_daily_table_of_a_lone_leaf_is_the_open_days(tmp_path):
    # A lone horizontal leaf facing up: the sun on it at every hour from 6 to
    # 19 h (sunrise 4.6 h, sunset 19.4 h in Valencia on day 175), so 13 h of
    # sun, and its front's daily light integral that of open ground.
    leaf = quad((0.0, 0.0, 1.0), 0.01)
    light = pp.illuminate(scene_of([leaf], hours=range(6, 20)), rings=16, sectors=32)
    day = light.daily_dataframe()
    assert len(day) == 1 and day["sun_h"].iloc[0] == pytest.approx(13.0)
    open_dli = light.open_daily_integral("par")
    assert day["front_dli_mol_m2_d"].iloc[0] == pytest.approx(open_dli, rel=2e-3)
    assert day.attrs["solar_times_h"] == [float(h) for h in range(6, 20)]
    # What made it travels with the Parquet file.
    import pandas as pd

    back = pd.read_parquet(light.to_parquet(tmp_path / "l.parquet")).attrs
    assert back["solar_times_h"] == [float(h) for h in range(6, 20)]
    assert back["rings"] == 16 and back["sectors"] == 32 and back["ground_albedo"] == 0.2
    assert back["sky_calibration"] == "clearsky" and back["leaves"] == 1
    # Not lit on their backs: the back and total columns are unknown, not dark.
    front_only = pp.illuminate(
        scene_of([leaf], hours=range(6, 20)), rings=16, sectors=32, back_faces=False
    )
    table = front_only.to_dataframe()
    assert table["back_lux"].isna().all() and table["total_lux"].isna().all()
    assert table["front_lux"].notna().all()
    assert front_only.daily_dataframe()["back_sky_view_factor"].isna().all()


def test_the_files_say_how_the_leaves_were_lit(tmp_path):
    # Open leaves, leaves without the wood's shade, the reference's seed and
    # strata, a heuristic's parameters: each file tells them apart.
    import pandas as pd

    s = scene_of([quad((0.0, 0.0, 1.0), 0.01), quad((0.0, 0.0, 1.5), 0.2)])
    kw = {"rings": 8, "sectors": 16, "ground": False}
    runs = {
        "open": pp.illuminate(s, occlusion=False, branches=False, sun_points=3, **kw),
        "raycast": pp.illuminate(s, "raycast", raycast_samples=(4, 8), seed=7, sun_disc=4, **kw),
        "v2": pp.illuminate(s, "v2", params={"edge_on": 0.5}, **kw),
    }
    meta = {
        k: pd.read_parquet(v.to_parquet(tmp_path / f"{k}.parquet")).attrs for k, v in runs.items()
    }
    assert meta["open"]["occlusion"] is False and meta["open"]["branches"] is False
    assert meta["open"]["sun_points"] == 3 and "seed" not in meta["open"]
    assert meta["raycast"]["occlusion"] is True and meta["raycast"]["seed"] == 7
    assert meta["raycast"]["raycast_samples"] == [4, 8] and meta["raycast"]["sun_disc"] == 4
    assert meta["open"]["sun_disc"] == 1 and "sun_disc" not in meta["v2"]  # v2: its factor
    from polarplane.orientation import DEFAULT_SLICES, DEFAULT_STACKS

    table = (meta["v2"]["stacks"], meta["v2"]["slices"], meta["v2"]["dome_level"])
    assert table == (DEFAULT_STACKS, DEFAULT_SLICES, pp.dome.DEFAULT_DOME_LEVEL)
    g = meta["raycast"]["ground_mesh"]
    assert g["extent_m"] == s.ground.extent and g["cells"] == s.ground.cells
    assert g["seed"] == s.ground.seed and g["perturbation_m"] == s.ground.perturbation
    assert meta["v2"]["params"]["edge_on"] == 0.5
    assert meta["v2"]["params"].keys() == HEURISTIC_DEFAULTS["v2"].keys()
    assert runs["v2"].daily_dataframe().attrs["params"] == meta["v2"]["params"]


def test_an_infinite_dispersion_is_kept_as_strict_json(tmp_path):
    # dispersion=inf (the Poisson limit) was written into the Parquet file's
    # metadata as the token Infinity, which JSON does not have: a strict
    # parser (here one that refuses it) could not read the file's attrs.
    import json

    import pyarrow.parquet as pq

    def refuse(token):
        raise ValueError(f"not JSON: {token}")

    s = scene_of([quad((0.0, 0.0, 1.0), 0.1)], hours=(12.0,))
    light = pp.illuminate(s, "v2", params={"dispersion": np.inf}, rings=8, sectors=16)
    path = light.to_parquet(tmp_path / "inf.parquet")
    raw = pq.read_schema(path).metadata[b"PANDAS_ATTRS"].decode()
    params = json.loads(raw, parse_constant=refuse)["params"]
    assert params["dispersion"] == "inf" and float(params["dispersion"]) == np.inf
    assert params["edge_on"] == HEURISTIC_DEFAULTS["v2"]["edge_on"]  # finite: a number
    json.dumps(light.to_dataframe().attrs, allow_nan=False)


def test_the_daily_table_writes_as_the_leaves_one_does(tmp_path):
    import pandas as pd

    light = pp.illuminate(scene_of([quad((0.0, 0.0, 1.0), 0.01)]), rings=8, sectors=16)
    back = pd.read_parquet(light.to_parquet(tmp_path / "d.parquet", table="daily"))
    assert len(back) == 1 and back.attrs["leaves"] == 1
    assert list(pd.read_csv(light.to_csv(tmp_path / "d.csv.gz", "daily"))) == list(back)
    with pytest.raises(
        pp.errors.ParameterError, match="table: must be 'leaves', 'daily', 'ground' or"
    ):
        light.to_csv(tmp_path / "no" / "x.csv", table="weekly")
    assert not (tmp_path / "no").exists()


def test_the_csv_keeps_what_made_it_beside_it(tmp_path):
    """The CSV carried no metadata while Parquet kept the table's attrs: now a
    JSON file beside it, <name>.json, holds the same, and pandas.read_csv still
    reads the CSV alone; the documented recipe reads both back."""
    import json
    from pathlib import Path

    import pandas as pd

    light = pp.illuminate(scene_of([quad((0.0, 0.0, 1.0), 0.01)]), rings=8, sectors=16)
    parquet = pd.read_parquet(light.to_parquet(tmp_path / "l.parquet"))
    for name, table in (("l.csv", "leaves"), ("d.csv.gz", "daily"), ("g.csv", "ground_daily")):
        path = light.to_csv(tmp_path / name, table)
        # docs/illumination.md's recipe
        df = pd.read_csv(path)
        df.attrs = json.loads(Path(f"{path}.json").read_text(encoding="utf-8"))
        assert (tmp_path / f"{name}.json").is_file()
        # What Parquet keeps, and the scene's own values.
        assert df.attrs == pd.read_parquet(light.to_parquet(tmp_path / "x.parquet", table)).attrs
        assert df.attrs["method"] == "polar_plane" and df.attrs["day_of_year"] == 175
        assert df.attrs["latitude_deg"] == SITE.latitude
        assert df.attrs["longitude_deg"] == SITE.longitude
        assert df.attrs["solar_times_h"] == [7.0, 12.0, 18.0]
        assert (df.attrs["rings"], df.attrs["sectors"]) == (8, 16)
        # The CSV is the plain table: no comment or metadata rows.
        want = light._table(table)()
        assert list(df) == list(want) and len(df) == len(want)
    np.testing.assert_allclose(pd.read_csv(tmp_path / "l.csv")["front_lux"], parquet["front_lux"])


def _meets_trunk(p, d, radius, height):
    """Whether rays ``p + t d`` (t > 0) meet the solid vertical cylinder of
    ``radius`` round the z axis between z = 0 and ``height`` (analytic)."""
    a = d[..., 0] ** 2 + d[..., 1] ** 2
    b = 2.0 * (p[..., 0] * d[..., 0] + p[..., 1] * d[..., 1])
    c = p[..., 0] ** 2 + p[..., 1] ** 2 - radius**2
    disc = b * b - 4.0 * a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    enter = np.maximum((-b - root) / np.maximum(2.0 * a, 1e-300), 0.0)
    leave = (-b + root) / np.maximum(2.0 * a, 1e-300)
    up = d[..., 2] > 0
    dz = np.where(up, d[..., 2], 1.0)
    enter = np.maximum(enter, np.where(up, -p[..., 2] / dz, -np.inf))
    leave = np.minimum(leave, np.where(up, (height - p[..., 2]) / dz, np.inf))
    return (disc >= 0) & (leave > enter)


@pytest.mark.parametrize("made", ["lsystem", "cylinder", "saved"])
def test_a_leafless_trunk_shades_the_ground(made, tmp_path):
    # A plant of wood alone (a winter tree) still hides sky and sun from the
    # ground: a 1 m trunk of radius 0.3 m, a prism of six sides whose
    # silhouette lies between the cylinders of radius r cos 30 deg and r.
    # Shadow and sky view factor of each ground vertex against the two
    # cylinders, ray by ray in numpy. The trunk grown by an L-system, given
    # as a cylinder (Plant.from_leaves with branches), or saved and loaded.
    trunk = pp.Plant.from_lsystem("depth: 0\nangle: 30\nradius: 0.3\nradius_ratio: 1\naxiom: F\n")
    if made == "cylinder":
        wood = {"base": [[0.0, 0.0, 0.0]], "top": [[0.0, 0.0, 1.0]], "base_radius": [0.3]}
        trunk = pp.Plant.from_leaves(np.zeros((0, 4, 3)), branches=wood)
    elif made == "saved":
        trunk = pp.Plant.load(trunk.save(tmp_path / "trunk.obj"))
    assert len(trunk) == 0 and len(trunk.branch_ids) == 1
    ground = pp.Ground(extent=6.0, resolution=0.1, perturbation=0.02)
    s = pp.Scene(SITE, trunk, 175, (9.0, 12.0, 15.0), ground=ground)
    r = pp.illuminate(s, rings=64, sectors=128)
    p = ground.vertices + 1e-4 * ground.normals
    outside = np.hypot(p[:, 0], p[:, 1]) > 0.3
    inner, outer = 0.3 * np.cos(np.pi / 6), 0.3
    for h, sun in enumerate(s.sun_directions):
        d = np.broadcast_to(sun, p.shape)
        shaded = r.ground_sun_illuminance[:, h] == 0.0
        assert shaded[outside & _meets_trunk(p, d, inner, 1.0)].all()
        assert not shaded[outside & ~_meets_trunk(p, d, outer, 1.0)].any()
        assert shaded[outside].sum() >= 12
    # Sky view factors between those of the two cylinders, from a fine
    # equal-form-factor grid (512 x 1024 directions), up to the 64 x 128
    # plane's sampling.
    sin2 = (np.arange(512) + 0.5) / 512
    phi = (np.arange(1024) + 0.5) * 2 * np.pi / 1024
    st, ct = np.sqrt(sin2)[:, None], np.sqrt(1 - sin2)[:, None]
    dirs = np.stack(np.broadcast_arrays(st * np.cos(phi), st * np.sin(phi), ct), -1).reshape(-1, 3)
    ray = pp.illuminate(s, "raycast", raycast_samples=(64, 128))
    for dist in (0.45, 0.6, 1.0, 2.0):
        i = int(np.argmin(np.abs(np.hypot(p[:, 0], p[:, 1]) - dist)))
        q = np.broadcast_to(p[i], dirs.shape)
        low = 1.0 - _meets_trunk(q, dirs, outer, 1.0).mean()
        high = 1.0 - _meets_trunk(q, dirs, inner, 1.0).mean()
        for got in (r.ground_sky_view_factor[i], ray.ground_sky_view_factor[i]):
            assert low - 0.004 <= got <= high + 0.004, (dist, low, got, high)


def test_the_grounds_daily_table_counts_the_hours_of_a_trunks_shadow(tmp_path):
    # A 2 m trunk of radius 0.3 m on flat ground, every half hour from 5 to
    # 19.5 h: a vertex's hours of sun, trapezoidal over the solar times, are
    # those whose sun ray misses the trunk, ray by ray against the
    # inscribed and circumscribed cylinders of its six-sided prism (vertices
    # where the two agree at every hour). Its DLI is the trapezoid of its
    # hourly PAR; beside the trunk it is below open ground's, far off equal.
    wood = {"base": [[0.0, 0.0, 0.0]], "top": [[0.0, 0.0, 2.0]], "base_radius": [0.3]}
    trunk = pp.Plant.from_leaves(np.zeros((0, 4, 3)), branches=wood)
    ground = pp.Ground(extent=12.0, resolution=0.25, perturbation=0.0)
    hours = np.arange(5.0, 20.0, 0.5)
    s = pp.Scene(SITE, trunk, 175, hours, ground=ground)
    r = pp.illuminate(s, rings=16, sectors=32)
    day = r.ground_daily_dataframe()
    assert len(day) == len(ground.vertices) and day.attrs["leaves"] == 0
    p = ground.vertices + 1e-4 * ground.normals
    up = s.sun_directions[:, 2] > 0
    inner, outer = 0.3 * np.cos(np.pi / 6), 0.3
    lit = {}
    for radius in (inner, outer):
        hit = np.stack(
            [_meets_trunk(p, np.broadcast_to(d, p.shape), radius, 2.0) for d in s.sun_directions], 1
        )
        lit[radius] = (~hit & up[None, :]).astype(float)
    sure = (lit[inner] == lit[outer]).all(axis=1) & (np.hypot(p[:, 0], p[:, 1]) > 0.3)
    expected = np.trapezoid(lit[outer], hours, axis=1)
    assert sure.sum() > 0.9 * len(p)
    assert np.allclose(day["sun_h"][sure], expected[sure], atol=1e-12)
    shaded = sure & (expected < expected.max() - 1)  # an hour or more in the trunk's shadow
    assert shaded.sum() > 20
    assert expected.max() == pytest.approx(np.trapezoid(up.astype(float), hours))
    # The DLI: the hourly table's PAR over the day, and open ground's far off.
    hourly = r.ground_dataframe().pivot(
        index="vertex", columns="solar_time_h", values="par_umol_m2_s"
    )
    dli = np.trapezoid(hourly.to_numpy() * 3600 / 1e6, hourly.columns.to_numpy(), axis=1)
    assert np.allclose(day["dli_mol_m2_d"], dli, rtol=1e-12)
    far = (np.hypot(p[:, 0], p[:, 1]) > 5) & sure & (expected == expected.max())  # never shaded
    assert far.sum() > 100 and np.allclose(day["open_share"][far], 1.0, atol=0.01)
    assert day["open_share"][shaded].max() < day["open_share"][far].min()
    assert day["open_share"][sure].min() > 0.5  # a thin trunk takes some sun and a little sky
    back = pd.read_csv(r.to_csv(tmp_path / "g.csv", table="ground_daily"))
    assert list(back) == list(day) and len(back) == len(day)
    with pytest.raises(pp.errors.ParameterError, match="ground=False"):
        pp.illuminate(s, rings=8, sectors=16, ground=False).ground_daily_dataframe()


def test_without_back_faces_what_needs_them_refuses_or_is_unknown():
    # Lit with back_faces=False the backs' arrays are zero, but a leaf's
    # upper face is its back wherever its normal points down (most of the
    # paper tree's): every quantity that needs the backs refuses, or is NaN
    # in the tables, instead of counting them dark.
    plant = pp.tree("paper", seed=1).level(4)
    scene = pp.Scene(SITE, plant, 175, [10.0, 12.0])
    both = pp.illuminate(scene, rings=8, sectors=16)
    front = pp.illuminate(scene, rings=8, sectors=16, back_faces=False)
    assert both.has_back_faces and not front.has_back_faces
    np.testing.assert_array_equal(front.par_umol("front"), both.par_umol("front"))
    for face in ("back", "upper", "lower", "total"):
        with pytest.raises(pp.ParameterError, match="back_faces=False"):
            front.par_umol(face)
        with pytest.raises(pp.ParameterError, match="back_faces=False"):
            front.daily_integral(face, "par")
    trees = front.tree_dataframe()
    assert trees[["dli_mol_m2_d", "intercepted_mol_d"]].isna().all().all()
    assert both.tree_dataframe()["intercepted_mol_d"].gt(0).all()
    np.testing.assert_allclose(
        trees["front_sky_view_factor"], both.tree_dataframe()["front_sky_view_factor"]
    )
    assert front.to_dataframe()["back_par_umol_m2_s"].isna().all()
    assert np.isnan(front.total_illuminance).all() and np.isnan(front.back_illuminance).all()
    np.testing.assert_array_equal(front.front_illuminance, both.front_illuminance)
    with pytest.raises(pp.ParameterError, match="back_faces=False"):
        pp.RenderLight.from_illumination(front, 1)


def test_leaves_in_the_wood_are_those_inside_the_prism_or_the_cone():
    # A cylinder of radius 0.1 m from z = 0 to 1, leaves of 1 cm centred at
    # z = 0.5 on rings round its axis. The masks see the inscribed six-sided
    # prism (apothem 0.0866 m), raycast the round cylinder: at 0.095 m some
    # centres are outside the prism yet inside the wood the rays meet, and
    # comparisons must leave them out as well (on the conifer 3 such leaves
    # had raised polar_plane's mean error against raycast from 1.0 % to 6.4 %).
    from polarplane.illuminate import (
        branch_cones,
        inside_branches,
        inside_cones,
        leaves_inside_branches,
    )

    azimuths = np.radians(np.arange(0, 360, 15))
    centres = [
        [r * np.cos(a), r * np.sin(a), z]
        for r in (0.05, 0.095, 0.105)
        for a in azimuths
        for z in (0.5, -0.01, 1.01)
    ]
    square = 0.005 * np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]])
    cylinder = {"base": [[0, 0, 0]], "top": [[0, 0, 1]], "base_radius": [0.1]}
    plant = pp.Plant.from_leaves(np.array(centres)[:, None, :] + square, branches=cylinder)
    c = np.array(centres)
    radius = np.hypot(c[:, 0], c[:, 1])
    wood = (radius < 0.1) & (c[:, 2] > 0) & (c[:, 2] < 1)
    assert np.array_equal(inside_cones(branch_cones(plant), c), wood)
    prism = inside_branches(plant, c)
    between = wood & ~prism
    ring = wood & np.isclose(radius, 0.095)  # round the prism's edges and corners
    assert prism[wood & (radius < 0.06)].all() and not prism[~wood].any()
    assert 0 < between.sum() < ring.sum() and not between[~ring].any()
    assert np.array_equal(leaves_inside_branches(plant), wood)
    assert not inside_cones(np.zeros((0, 9)), c).any()


def test_points_on_the_bark_see_the_half_space_the_wood_leaves_open():
    # Looking up from the foot of the bare trunk (a six-sided prism of
    # circumradius 0.3 m): from a point on one of its faces every ray into
    # the wood meets it at once and every ray out escapes (the prism is
    # convex), so exactly half the sector centres are open, ring by ring;
    # from a point on a vertical edge the wood fills the 120 deg wedge of
    # the inner angle: 21 or 22 of each ring's 64 sectors (by where their
    # centres fall), the same in every ring. Points a hair off the surface
    # see the same; the masks once lost the wood there (a point on an edge
    # saw the whole sky, one 1e-9 m off it 13 % too much).
    trunk = pp.Plant.from_lsystem("depth: 0\nangle: 30\nradius: 0.3\nradius_ratio: 1\naxiom: F\n")
    radius = 0.3
    on_edges = [radius * np.array([np.cos(a), np.sin(a), 0.0]) for a in np.radians([0, 60, 180])]
    on_faces = [
        radius * np.cos(np.pi / 6) * np.array([np.cos(a), np.sin(a), 0.0])
        for a in np.radians([30, 90, 150, 210, 270, 330])  # some round inside, some out
    ]
    with pytest.warns(UserWarning, match="inside a branch"):
        g = pp.gap_fraction(trunk, [[0.0, 0.0, 0.5]], rings=32, sectors=64)
    assert g.sky_view_factor[0] == 0.0  # inside the wood: nothing
    for points, open_per_ring in ((on_faces, {32}), (on_edges, {42, 43})):
        for p in points:
            direction = p / np.linalg.norm(p)
            for off, z in ((0.0, 0.05), (0.0, 0.5), (1e-12, 0.05), (1e-9, 0.3), (1e-6, 0.05)):
                q = p + off * direction + [0.0, 0.0, z]
                g = pp.gap_fraction(trunk, [q], rings=32, sectors=64)
                counts = set(g.open[0].sum(axis=1).tolist())
                assert len(counts) == 1 and counts <= open_per_ring, (p, off, counts)


def test_a_very_coarse_table_is_warned_of():
    scene = scene_of([quad((0, 0, 2), 0.05, (1.0, 0.3, 1.0))], hours=(12.0,))
    with pytest.warns(UserWarning, match="1 x 1 orientation table interpolates the open sky"):
        coarse = pp.illuminate(scene, rings=8, sectors=16, stacks=1, slices=1, ground=False)
    fine = pp.illuminate(scene, rings=8, sectors=16, ground=False)
    # Why: a lone tilted leaf's sky is its open sky, which the 1 x 1 table misses.
    assert abs(coarse.sky_illuminance[0, 0] / fine.sky_illuminance[0, 0] - 1) > 0.01


def test_a_receiver_a_hair_off_a_leafs_plane_sees_what_rays_see():
    # A 1 m square leaf in the plane z = 0, its near edge 0.1 m east of a
    # receiver that looks east and down, from heights down to 1e-12 m above
    # that plane: the rays through its sector centres meet the leaf where
    # they cross z = 0 inside the square (analytic), and the masks agree ray
    # for ray. (Within about 1e-11 m of the plane the arcs once marked more
    # than half the sectors.)
    from polarplane import _core

    leaf = np.array([[[0.1, -0.5, 0.0], [1.1, -0.5, 0.0], [1.1, 0.5, 0.0], [0.1, 0.5, 0.0]]])
    plant = pp.Plant.from_leaves(leaf)
    n, m = 32, 64
    local = pp.PolarPlane(n, m).sector_directions
    for normal in ([1.0, 0.0, 0.3], [1.0, 0.2, -0.3]):
        nn = np.array(normal) / np.linalg.norm(normal)
        t, b = _core.tangent_frames(np.ascontiguousarray(nn[None]))
        world = local[:, :1] * t[0] + local[:, 1:2] * b[0] + local[:, 2:3] * nn
        for height in (1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12):
            p = np.array([0.0, 0.0, height])
            g = pp.gap_fraction(plant, [p], [nn], rings=n, sectors=m)
            down = world[:, 2] < 0
            t_hit = np.where(down, -height / np.where(down, world[:, 2], -1.0), np.inf)
            q = p + np.where(down, t_hit, 0.0)[:, None] * world
            hit = down & (q[:, 0] > 0.1) & (q[:, 0] < 1.1) & (np.abs(q[:, 1]) < 0.5)
            np.testing.assert_array_equal(~g.open[0].reshape(-1), hit, err_msg=f"{normal} {height}")


def test_leaves_a_hair_from_a_receiver_and_leaves_of_any_outline_hide_their_sky():
    # A receiver 1e-9 m or less under a parallel square leaf looking up is
    # covered whole (the leaf once fell within the tangent plane's clipping
    # and hid nothing); and a pentagon whose first three vertices are
    # collinear (a vertex on the square's edge) hides what the same square
    # as a quad hides (its normal came from that degenerate triangle).
    s = 0.05
    square = np.array([[-s, -s, 1.0], [s, -s, 1.0], [s, s, 1.0], [-s, s, 1.0]])
    plant = pp.Plant.from_leaves(square[None])
    for d in (1e-6, 2e-9, 1e-9, 1e-10, 1e-12):
        g = pp.gap_fraction(plant, [[0.01, 0.0, 1.0 - d]], rings=32, sectors=64)
        assert g.sky_view_factor[0] == 0.0, d
    pentagon = np.array([[-s, -s, 1.0], [0.0, -s, 1.0], [s, -s, 1.0], [s, s, 1.0], [-s, s, 1.0]])
    for p in ([0.01, 0.0, 0.5], [0.2, 0.1, 0.9], [0.0, 0.0, 1.0 - 1e-7]):
        a = pp.gap_fraction(pp.Plant.from_leaves(pentagon[None]), [p], rings=32, sectors=64)
        b = pp.gap_fraction(plant, [p], rings=32, sectors=64)
        np.testing.assert_array_equal(a.open, b.open)
        assert a.sky_view_factor[0] < 1.0


def test_the_files_say_how_rough_the_ground_was(tmp_path):
    # A ground whose vertices are jittered in height tilts its normals, so
    # its vertices see another sky (a tilted vertex less than the whole
    # hemisphere) and reflect other light: its files must say so.
    leaf = quad((0.0, 0.0, 1.0), 0.05)
    meta, svf = {}, {}
    for jitter in (0.0, 0.3):
        ground = pp.Ground(extent=4.0, resolution=0.5, height_jitter=jitter, seed=3)
        light = pp.illuminate(scene_of([leaf], ground=ground), rings=8, sectors=16)
        path = light.to_parquet(tmp_path / f"g{jitter}.parquet", table="ground_daily")
        meta[jitter] = pd.read_parquet(path).attrs["ground_mesh"]
        svf[jitter] = light.ground_sky_view_factor
    assert not np.allclose(svf[0.0], svf[0.3])
    assert meta[0.0]["height_jitter_m"] == 0.0 and meta[0.3]["height_jitter_m"] == 0.3


def test_relative_errors_refuse_arrays_of_different_shapes():
    # (L, H) estimates against (L,) references with L = H broadcast silently:
    # every leaf's row was compared with every leaf's reference and counted as
    # 3 pairs; other mismatches raised bare numpy errors. Hand-computed: 2
    # against [1, 2, 4] is 100 %, 0 % and 50 % off, mean 50 %.
    from polarplane.illuminate import relative_errors

    e = relative_errors(np.full(3, 2.0), np.array([1.0, 2.0, 4.0]))
    assert e["mean"] == pytest.approx(0.5) and e["pairs"] == 3
    with pytest.raises(pp.ParameterError, match=r"est \(3, 3\), ref \(3,\)"):
        relative_errors(np.full((3, 3), 2.0), np.array([1.0, 2.0, 4.0]))
    with pytest.raises(pp.ParameterError, match=r"open_ \(2,\)"):
        relative_errors(np.ones(3), np.ones(3), np.ones(2))


def test_face_light_refuses_masks_with_a_row_per_word():
    # The core reads the masks flat: a (words, R) array of the same size was
    # taken as (R, words) and lit each receiver through another's sectors.
    dome = pp._core.SkyDome(2)
    sky = np.ones((1, len(dome.vertices()), 3)) * 1000.0
    table = pp._core.OrientationTable(dome, 4, 8, 3, 6, sky, np.ones((1, 3)), 0.2)
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    masks = np.zeros((2, 4), np.uint64)
    masks[0] = 0xFF  # receiver 0 shut, receiver 1 open
    sky_light = pp._core.face_light(table, normals, masks)[0]
    assert sky_light[0, 0, 1] < sky_light[1, 0, 1]
    with pytest.raises(pp.ParameterError, match=r"^masks: must have one row per receiver \(2\)"):
        pp._core.face_light(table, normals, np.ascontiguousarray(masks.T))
