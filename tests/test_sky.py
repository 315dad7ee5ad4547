"""The Preetham sky against its published values, and the calibration."""

import numpy as np
import pytest

import polarplane as pp
from polarplane.errors import ParameterError
from polarplane.sky import (
    diffuse_horizontal_illuminance,
    perez_luminous_efficacy,
    sun_spectral_transmittance,
)
from polarplane.sky.many import skies_xyz

ZENITH = np.array([[0.0, 0.0, 1.0]])
VALENCIA = pp.Site(latitude=39.28583, longitude=-0.26917)


def sky_at(zenith_deg, turbidity=3.0, azimuth_deg=180.0):
    return pp.PreethamSky(pp.Sun(zenith_deg, azimuth_deg), turbidity=turbidity)


@pytest.mark.parametrize(
    ("turbidity", "zenith_deg", "kcd"),
    [(3.0, 20.0, 13.5672), (3.0, 40.0, 8.2114), (3.0, 0.0, 29.4773), (2.0, 60.0, 3.4873)],
)
def test_published_zenith_luminance(turbidity, zenith_deg, kcd):
    sky = sky_at(zenith_deg, turbidity)
    assert sky.zenith_luminance == pytest.approx(kcd * 1000.0, abs=0.1)  # cd/m^2


def test_published_zenith_chromaticity():
    x, y = sky_at(20.0).chromaticity(ZENITH)[0]
    # Published (0.26008, 0.26775); the paper's matrices give (0.26012, 0.26781).
    assert x == pytest.approx(0.26008, abs=1e-4)
    assert y == pytest.approx(0.26775, abs=1e-4)


@pytest.mark.parametrize("turbidity", [1.7, 2.0, 3.0, 6.0, 10.0])
@pytest.mark.parametrize("zenith_deg", [0.0, 10.0, 35.0, 60.0, 85.0])
def test_luminance_at_the_zenith_is_the_zenith_value(turbidity, zenith_deg):
    sky = sky_at(zenith_deg, turbidity, azimuth_deg=37.0)
    assert sky.luminance(ZENITH)[0] == pytest.approx(sky.zenith_luminance, rel=1e-12)
    xz, yz = sky.zenith_chromaticity
    np.testing.assert_allclose(sky.chromaticity(ZENITH)[0], [xz, yz], rtol=1e-12)


def test_xyz_is_consistent_with_luminance_and_chromaticity():
    sky = sky_at(30.0)
    d = np.array([[0.3, 0.4, 0.866], [0.0, -0.9, 0.1], [0.5, 0.5, 0.5]])
    xyz = sky.xyz(d)
    lum = sky.luminance(d)
    np.testing.assert_allclose(xyz[:, 1], lum)
    np.testing.assert_allclose(xyz[:, :2] / xyz.sum(axis=1, keepdims=True), sky.chromaticity(d))


def test_brighter_towards_the_sun_and_the_horizon_and_blue():
    sky = sky_at(50.0, azimuth_deg=90.0)  # sun in the east
    s = sky.sun.direction
    near_sun = s + np.array([0.0, 0.0, 0.1])
    near_sun /= np.linalg.norm(near_sun)
    opposite_mid = np.array([-np.sin(np.radians(50)), 0.0, np.cos(np.radians(50))])
    assert sky.luminance([near_sun])[0] > 3 * sky.luminance([opposite_mid])[0]
    # Horizon brightening away from the sun: at 5 deg elevation vs 60 deg, north.
    low = [0.0, np.cos(np.radians(5)), np.sin(np.radians(5))]
    high = [0.0, np.cos(np.radians(60)), np.sin(np.radians(60))]
    assert sky.luminance([low])[0] > sky.luminance([high])[0]
    x, y = sky.zenith_chromaticity
    assert x < 0.3127 and y < 0.3290  # bluer than D65


def test_below_horizon_and_dark_sky_are_zero_not_nan():
    sky = sky_at(30.0)
    below = np.array([[0.0, 0.6, -0.8], [1.0, 0.0, 0.0]])
    np.testing.assert_array_equal(sky.luminance(below), 0.0)
    night = sky_at(100.0)
    d = np.random.default_rng(1).normal(size=(50, 3))
    for values in (night.luminance(d), night.xyz(d), night.chromaticity(d)):
        assert np.all(np.isfinite(values))
    assert np.all(night.luminance(d) == 0.0)
    assert night.zenith_luminance == 0.0 and night.sun_normal_illuminance == 0.0
    assert np.all(np.isfinite(night.sun_chromaticity))


@pytest.mark.parametrize("turbidity", [1.6, 10.5, float("nan"), 0.0])
def test_turbidity_out_of_range(turbidity):
    with pytest.raises(ParameterError, match="turbidity"):
        sky_at(20.0, turbidity)


def test_many_sun_positions_are_refused():
    sun = pp.sun_position(VALENCIA, 175, [9.0, 12.0])
    with pytest.raises(ParameterError, match="sun"):
        pp.PreethamSky(sun)
    assert pp.PreethamSky(sun[1]).sun.zenith_deg == pytest.approx(sun.zenith_deg[1])


def test_bad_directions():
    sky = sky_at(20.0)
    with pytest.raises(ParameterError, match="directions"):
        sky.luminance(np.zeros((2, 2)))
    with pytest.raises(ParameterError, match="directions"):
        sky.luminance([[np.nan, 0.0, 1.0]])


# --- the sun's direct beam (Preetham Appendix A.3) ---


def test_extraterrestrial_illuminance():
    # No atmosphere: the beam is the extraterrestrial spectrum; the solar
    # illuminance constant is 133.8 klx (Darula, Kittler & Gueymard 2005).
    from polarplane.colour import spectrum_to_xyz
    from polarplane.sky.preetham import _spectral_tables

    tab = _spectral_tables()
    lux = spectrum_to_xyz(tab["wavelength"], tab["extraterrestrial"])[1]
    assert lux == pytest.approx(133.8e3, rel=0.01)


def test_transmittance_closed_form_at_550_nm():
    # T = 1.7 gives beta ~ 0.032; at 550 nm and zenith 0 (m ~ 1) the product of the
    # Rayleigh and aerosol terms, with ozone k_o(550) = 0.085/cm * 0.35 cm.
    m = 1.0 / (1.0 + 0.15 * 93.885**-1.253)
    beta = 0.04608365822050 * 1.7 - 0.04586025928522
    lam = 0.55
    expected = np.exp(-0.008735 * lam**-4.08 * m - beta * lam**-1.3 * m - 0.085 * 0.35 * m)
    tau = sun_spectral_transmittance(1.7, 0.0, np.array([550.0]))[0]
    assert tau == pytest.approx(expected, rel=1e-9)


def test_sun_beam_against_the_clear_sky_model():
    # Independent model: Ineichen-Perez DNI x Perez direct efficacy at the same turbidity.
    for zen in (20.0, 50.0):
        sky = sky_at(zen, 3.0)
        _, dni_lux = pp.clearsky_illuminance(VALENCIA, sky.sun, 3.0)
        assert sky.sun_normal_illuminance == pytest.approx(dni_lux, rel=0.15)


def test_sun_reddens_towards_the_horizon():
    xs = [sky_at(z).sun_chromaticity[0] for z in (0.0, 40.0, 70.0, 85.0)]
    assert np.all(np.diff(xs) > 0)
    x, y = sky_at(20.0).sun_chromaticity
    # High sun: near the daylight locus at 5000-6000 K (D50 (0.3457, 0.3585), D55 (0.3324, 0.3474)).
    assert 0.33 < x < 0.35 and 0.34 < y < 0.36


# --- calibration ---


class Uniform(pp.SkyModel):
    """A uniform sky of 1000 cd/m^2, D65-white."""

    sun = pp.Sun(30.0, 180.0)
    zenith_luminance = 1000.0
    sun_normal_illuminance = 0.0
    sun_chromaticity = (0.3127, 0.329)

    def luminance(self, directions):
        d = np.asarray(directions)
        return np.where(d[..., 2] > 0, 1000.0, 0.0)

    def chromaticity(self, directions):
        return np.broadcast_to([0.3127, 0.329], (*np.shape(directions)[:-1], 2))


def test_quadrature_of_a_uniform_sky_is_pi_l():
    assert diffuse_horizontal_illuminance(Uniform(), n=8) == pytest.approx(1000.0 * np.pi)


def test_preetham_diffuse_horizontal_is_about_32_7_klx():
    sky = sky_at(20.0, 3.0)
    e = diffuse_horizontal_illuminance(sky, n=96)
    assert e == pytest.approx(32.7e3, rel=0.005)
    # Monte Carlo over the hemisphere (cosine-weighted): E = pi * mean(L).
    rng = np.random.default_rng(7)
    u1, u2 = rng.random(200_000), rng.random(200_000)
    r, phi = np.sqrt(u1), 2 * np.pi * u2
    d = np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1 - u1)], axis=1)
    mc = np.pi * sky.luminance(d).mean()
    assert mc == pytest.approx(e, rel=0.01)


def test_calibration_hits_its_targets():
    sky = sky_at(20.0, 3.0)
    cal = pp.calibrate(sky, VALENCIA, (15000.0, 80000.0))
    assert diffuse_horizontal_illuminance(cal) == pytest.approx(15000.0, rel=1e-9)
    assert cal.sun_normal_illuminance == pytest.approx(80000.0, rel=1e-12)
    d = np.array([[0.1, 0.2, 0.97], [0.0, -1.0, 0.05]])
    np.testing.assert_allclose(cal.chromaticity(d), sky.chromaticity(d))
    np.testing.assert_allclose(cal.luminance(d) / sky.luminance(d), cal.sky_scale)
    # XYZ in one pass: the calibrated Y with the model's chromaticity.
    xyz = cal.xyz(d)
    np.testing.assert_allclose(xyz[:, 1], cal.luminance(d), rtol=1e-14)
    s = xyz.sum(axis=1, keepdims=True)
    np.testing.assert_allclose(xyz[:, :2] / s, sky.chromaticity(d), rtol=1e-13)
    assert cal.mode == "user"


def test_calibration_none_keeps_the_model():
    sky = sky_at(20.0, 3.0)
    cal = pp.calibrate(sky, VALENCIA, "none")
    assert cal.sky_scale == 1.0 and cal.sun_scale == 1.0
    assert cal.zenith_luminance == sky.zenith_luminance


def test_clearsky_calibration_is_within_measured_clear_skies():
    # Clear skies measure 10 to 19 klx diffuse horizontal at this sun height (issue 2).
    sky = sky_at(20.0, 3.0)
    cal = pp.calibrate(sky, VALENCIA, "clearsky")
    assert 10e3 < cal.target_dhi_lux < 19e3
    assert 0.25 < cal.sky_scale < 0.6
    assert 80e3 < cal.target_dni_lux < 110e3


def test_calibrated_night_is_dark():
    cal = pp.calibrate(sky_at(95.0), VALENCIA, "clearsky")
    assert cal.sky_scale == 0.0 and cal.sun_normal_illuminance == 0.0
    assert cal.zenith_luminance == 0.0


def test_measured_light_at_a_dark_hour_is_not_dropped_silently():
    # Twilight: a sensor reads 300 lux of diffuse light with the sun's centre
    # 1.2 deg below the horizon, where the Preetham sky is dark, so no scale
    # can meet the reading. The sky stays dark (0 lux), and says so.
    night = sky_at(91.2)
    with pytest.warns(UserWarning, match=r"dhi_lux = 300 lux .* zenith 91.2 deg"):
        cal = pp.calibrate(night, VALENCIA, (300.0, 0.0))
    assert diffuse_horizontal_illuminance(cal) == 0.0
    with pytest.warns(UserWarning, match=r"dni_lux = 50 lux"):
        pp.calibrate(night, VALENCIA, (0.0, 50.0))
    pp.calibrate(night, VALENCIA, (0.0, 0.0))  # nothing lost: no warning
    pp.calibrate(night, VALENCIA, "clearsky")  # pvlib's clear sky is dark too
    # The same through a scene given one measured pair per hour.
    leaf = np.array([[[0, 0, 1], [0.1, 0, 1], [0.1, 0.1, 1], [0, 0.1, 1]]], dtype=float)
    scene = pp.Scene(
        VALENCIA,
        pp.Plant.from_leaves(leaf),
        175,
        [4.4, 12.0],  # sunrise at about 4.6 h solar time on 24 June in Valencia
        sky_calibration=[(300.0, 0.0), (15000.0, 90000.0)],
    )
    with pytest.warns(UserWarning, match=r"solar time 4.4 h \(sun zenith 9.* dhi_lux = 300 lux"):
        skies = scene.skies
    assert skies[0].sky_scale == 0.0
    assert diffuse_horizontal_illuminance(skies[1]) == pytest.approx(15000.0, rel=1e-9)
    # One pair for a whole day, nights included: one warning for the scene.
    day = pp.Scene(
        VALENCIA,
        pp.Plant.from_leaves(leaf),
        175,
        "0-24",
        sky_calibration=(15000.0, 90000.0),
    )
    with pytest.warns(UserWarning) as caught:
        assert len(day.skies) == 25
    assert len(caught) == 1
    assert "solar time 0 h" in str(caught[0].message) and "; 24 h" in str(caught[0].message)
    assert "12 h" not in str(caught[0].message)


def test_perez_efficacies_are_in_the_published_range():
    # Perez et al. 1990 report clear-sky efficacies of about 100-110 lm/W (beam)
    # and 120-140 lm/W (diffuse) for high suns.
    k_d, k_b = perez_luminous_efficacy(100.0, 850.0, 25.0, 1366.0, 2.0)
    assert 115 < k_d < 145 and 95 < k_b < 112


def test_bad_calibration_mode():
    sky = sky_at(20.0)
    with pytest.raises(ParameterError, match="mode"):
        pp.calibrate(sky, VALENCIA, "bright")
    with pytest.raises(ParameterError, match="dhi_lux"):
        pp.calibrate(sky, VALENCIA, (-1.0, 0.0))


def test_calibration_refuses_what_is_not_a_sky_a_site_or_a_sun():
    # They failed as AttributeErrors ("'NoneType' object has no attribute
    # 'pressure'"), where sun_position names its site.
    sky = pp.PreethamSky(pp.Sun(20.0, 180.0), 3.0)
    with pytest.raises(ParameterError, match=r"site: must be a polarplane\.Site, got NoneType"):
        pp.calibrate(sky, None)
    with pytest.raises(ParameterError, match=r"site: must be a polarplane\.Site, got tuple"):
        pp.clearsky_illuminance((39.3, -0.3), sky.sun, 3.0)
    with pytest.raises(ParameterError, match=r"sun: must be a polarplane\.Sun, got str"):
        pp.clearsky_illuminance(pp.Site(39.3, -0.3), "noon", 3.0)
    with pytest.raises(ParameterError, match="sky: must be a sky model"):
        pp.calibrate("clear", pp.Site(39.3, -0.3))


def test_targets_past_any_daylight_are_refused():
    # The sun's illuminance above the atmosphere is about 133 klx at the mean
    # distance (E_sc 1361 W/m^2 times about 98 lm/W; 137 klx at perihelion,
    # 3.4 % nearer), and no diffuse sky is brighter than the sun: a target
    # of 250 klx is a slip of units, refused as the scene files refuse it.
    sky = sky_at(20.0)
    plant = pp.Plant.from_leaves(np.array([[[0, 0, 1], [0.1, 0, 1], [0.1, 0.1, 1], [0, 0.1, 1]]]))
    with pytest.raises(ParameterError, match=r"dni_lux = 250000.0 lux must be finite and in \[0"):
        pp.calibrate(sky, VALENCIA, (1.0e4, 2.5e5))
    with pytest.raises(ParameterError, match=r"sky_calibration dhi_lux: must be a number in \[0"):
        pp.Scene(VALENCIA, plant, 175, [12], sky_calibration=(2.5e5, 9.0e4))
    with pytest.raises(ParameterError, match=r"sky_calibration\[1\] dni_lux"):
        pp.Scene(VALENCIA, plant, 175, [9, 12], sky_calibration=[(1e4, 8e4), (1e4, 1.4e9)])
    # The brightest real daylight passes: 15 klx of sky and 137 klx of sun.
    cal = pp.calibrate(sky, VALENCIA, (1.5e4, 1.37e5))
    assert cal.sun_normal_illuminance == pytest.approx(1.37e5)


def test_a_scenes_skies_are_those_calibrated_hour_by_hour():
    # Scene computes its suns and clear-sky targets for all hours in one
    # vectorised pvlib call each; every hour must be what one sun_position
    # and one calibrate call for it alone give (the night hour included).
    hours = [5.0, 7.5, 12.0, 18.25]
    scene = pp.Scene(VALENCIA, pp.tree("shrub", seed=1), 172, hours)
    for t, cal in zip(hours, scene.skies, strict=True):
        sun = pp.sun_position(VALENCIA, 172, t)
        assert cal.sun.zenith_deg == sun.zenith_deg
        assert cal.sun.azimuth_deg == sun.azimuth_deg
        alone = pp.calibrate(pp.PreethamSky(sun, scene.turbidity), VALENCIA, "clearsky")
        assert cal.mode == alone.mode == "clearsky"
        for name in ("sky_scale", "sun_scale", "target_dhi_lux", "target_dni_lux"):
            assert getattr(cal, name) == pytest.approx(getattr(alone, name), rel=1e-12), name


def test_many_skies_at_once_are_each_sky_on_its_own():
    # skies_xyz evaluates Preetham skies of one turbidity together (the
    # zenith-angle factor once for all); every row must be that sky's own xyz.
    day = [sky_at(z, 3.0, a) for z, a in [(95.0, 60.0), (70.0, 90.0), (20.0, 180.0), (45.0, 250.0)]]
    skies = [
        *day,
        pp.calibrate(sky_at(30.0, 3.0), VALENCIA, (15000.0, 80000.0)),
        sky_at(30.0, 6.0),
        Uniform(),
        pp.calibrate(sky_at(60.0, 6.0, 100.0), VALENCIA, (9000.0, 50000.0)),
    ]
    rng = np.random.default_rng(3)
    d = rng.normal(size=(500, 3))
    d[:3] = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 0.3, -1.0]]  # zenith, horizon, below
    together = skies_xyz(skies, d)
    assert together.shape == (len(skies), 500, 3)
    for h, sky in enumerate(skies):
        np.testing.assert_allclose(together[h], sky.xyz(d), rtol=1e-12, atol=1e-9, err_msg=str(h))
    assert np.all(together[0] == 0.0)  # the sun below the horizon: a dark sky
    assert np.all(together[:, 2] == 0.0)  # below the horizon
    with pytest.raises(ParameterError, match="turbidity"):
        pp.PreethamSky.xyz_of_many([day[1], skies[5]], d)
    with pytest.raises(ParameterError, match="skies"):
        pp.PreethamSky.xyz_of_many([], d)


def test_a_clear_sky_brighter_than_the_top_of_the_atmosphere_warns():
    # Ineichen-Perez's altitude factors (cg1 = 5.09e-5 h + 0.868, fh1 =
    # exp(-h / 8000)) make pvlib's clear sky pass more than the extraterrestrial
    # irradiance at a 4500 m plateau (barley is grown there): impossible, so
    # the calibrated sky would be too bright. Shown with pvlib itself.
    import pandas as pd
    import pvlib

    plateau = pp.Site(29.65, 91.1, elevation=4500.0)
    sun = pp.Sun(6.0, 180.0)  # noon near midsummer
    am = pvlib.atmosphere.get_absolute_airmass(
        pvlib.atmosphere.get_relative_airmass(6.0), plateau.pressure
    )
    cs = pvlib.clearsky.ineichen(
        pd.Series([6.0]), pd.Series([am]), 3.0, altitude=4500.0, dni_extra=1366.1
    )
    assert cs["ghi"].iloc[0] > 1366.1 * np.cos(np.radians(6.0))  # the model's own excess
    with pytest.warns(UserWarning, match=r"elevation 4500 m .* more light than reaches the top"):
        pp.clearsky_illuminance(plateau, sun, 3.0)
    with pytest.warns(UserWarning, match="outside its range"):
        pp.calibrate(pp.PreethamSky(sun, 3.0), plateau)
    # At 3000 m (and at sea level) it stays below: no warning.
    pp.clearsky_illuminance(pp.Site(29.65, 91.1, elevation=3000.0), sun, 3.0)
    pp.clearsky_illuminance(VALENCIA, sun, 1.7)


def test_a_direction_of_any_length_is_that_direction():
    # A direction 1e200 long overflowed when normalised (a RuntimeWarning and
    # the sky's luminance 0), one 1e-200 long underflowed and was refused as
    # of zero length: both are directions, the same as at length 1.
    sky = pp.PreethamSky(pp.Sun(40.0, 180.0), 3.0)
    unit = np.array([[0.6, 0.0, 0.8], [0.0, 0.0, 1.0], [-0.36, 0.48, 0.8]])
    for scale in (1e200, 1e-200, 1e300, 1e-300):
        np.testing.assert_allclose(sky.xyz(unit * scale), sky.xyz(unit), rtol=1e-13)
    with pytest.raises(ParameterError, match="zero-length"):
        sky.luminance([[0.0, 0.0, 0.0]])
