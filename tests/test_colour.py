"""Colour: CIE daylight spectra, sRGB, PAR and radiometric conversions."""

import numpy as np
import pytest

import polarplane as pp
from polarplane import colour
from polarplane.errors import ParameterError

D65_XY = (0.31271, 0.32902)


def test_d65_spectrum_from_its_chromaticity():
    # CIE 15:2004 Table T.1, D65 relative SPD. The CIE computed it with M1, M2
    # rounded to three decimals, hence 0.3 % agreement rather than exact.
    published = {
        400: 82.7549,
        450: 117.008,
        500: 109.354,
        550: 104.046,
        600: 90.0062,
        650: 80.0268,
        700: 71.6091,
        750: 63.5927,
    }
    wl, s = colour.daylight_spectrum(D65_XY)
    values = dict(zip(wl.tolist(), s.tolist(), strict=True))
    assert values[560.0] == pytest.approx(100.0, abs=1e-9)
    for w, v in published.items():
        assert values[float(w)] == pytest.approx(v, rel=3e-3)


def test_daylight_spectrum_reproduces_its_chromaticity():
    for xy in [(0.3457, 0.3585), D65_XY, (0.28, 0.29)]:
        wl, s = colour.daylight_spectrum(xy)
        xyz = colour.spectrum_to_xyz(wl, s)
        np.testing.assert_allclose(colour.xyz_to_chromaticity(xyz), xy, atol=2e-3)


def test_ybar_peak_and_equal_energy_white():
    wl, cmf = colour.cie_cmfs()
    assert wl[np.argmax(cmf[:, 1])] == 555.0 and cmf[:, 1].max() == pytest.approx(1.0)
    # Illuminant E (flat spectrum) has chromaticity (1/3, 1/3).
    xyz = colour.spectrum_to_xyz(wl, np.ones_like(wl))
    np.testing.assert_allclose(colour.xyz_to_chromaticity(xyz), [1 / 3, 1 / 3], atol=1e-3)


def test_monochromatic_555_nm_is_683_lm_per_w():
    wl = np.arange(540.0, 571.0, 1.0)
    spike = np.where(wl == 555.0, 1.0, 0.0)  # 1 W/m^2 in a 1 nm bin (trapezoid weight 1)
    assert colour.spectrum_to_xyz(wl, spike)[1] == pytest.approx(683.0, rel=1e-9)


def test_par_per_klx_of_high_sun():
    # Sun at high elevation: about 18.1 umol s^-1 of PAR per klx (issue 2; cf.
    # Thimijan & Heins 1983: ~18.5 for sunlight).
    sky = pp.PreethamSky(pp.Sun(20.0, 180.0), 3.0)
    par = colour.illuminance_to_par_umol(1000.0, sky.sun_chromaticity)
    assert par == pytest.approx(18.1, rel=0.015)


def test_par_and_watts_scale_linearly_and_bands_add():
    xy = (0.33, 0.34)
    assert colour.illuminance_to_par_umol(2e4, xy) == pytest.approx(
        20 * colour.illuminance_to_par_umol(1e3, xy)
    )
    whole = colour.illuminance_to_w_m2(1e5, xy)
    parts = colour.illuminance_to_w_m2(1e5, xy, (300, 500)) + colour.illuminance_to_w_m2(
        1e5, xy, (500, 830)
    )
    assert whole == pytest.approx(parts, rel=1e-3)
    # Photons per joule of daylight PAR: 4.57 umol/J (McCree 1972; Thimijan & Heins 1983).
    par = colour.illuminance_to_par_umol(1e5, xy)
    assert par / colour.illuminance_to_w_m2(1e5, xy, (400, 700)) == pytest.approx(4.57, rel=0.015)


def test_srgb_white_and_transfer_function():
    white = colour.xyY_to_xyz(np.array([0.3127, 0.3290]), 1.0)
    np.testing.assert_allclose(colour.xyz_to_srgb(white), [1.0, 1.0, 1.0], atol=1e-3)
    # IEC 61966-2-1: 0.5 linear -> 0.7354 encoded; 0.002 -> 12.92 * 0.002.
    np.testing.assert_allclose(
        colour.linear_srgb_to_srgb(np.array([0.5, 0.002])), [0.735357, 0.02584], atol=1e-5
    )
    grey = colour.xyz_to_srgb(white * 200.0, exposure=1 / 400.0)
    np.testing.assert_allclose(grey, 0.735357, atol=1e-3)


def test_bad_inputs():
    with pytest.raises(ParameterError, match="chromaticity"):
        colour.daylight_spectrum((0.7, 0.5))
    with pytest.raises(ParameterError, match="exposure"):
        colour.xyz_to_srgb(np.ones(3), exposure=0.0)
    with pytest.raises(ParameterError, match="band_nm"):
        colour.illuminance_to_w_m2(1.0, D65_XY, (200, 900))
