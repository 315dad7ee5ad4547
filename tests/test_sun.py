"""The sun's position: the SPA paper's worked example, solar noon, input checks."""

import datetime as dt
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import polarplane as pp
from polarplane.errors import ParameterError

VALENCIA = pp.Site(latitude=39.28583, longitude=-0.26917)


def test_reda_andreas_2004_worked_example():
    # Reda & Andreas (2004), Solar Energy 76, Table A5.1/A5.2: 2003-10-17 12:30:30
    # local time (UTC-7), 39.742476 N, 105.1786 W, 1830.14 m, 820 mbar, 11 C, dT 67 s.
    site = pp.Site(39.742476, -105.1786, elevation=1830.14)
    t = pd.Timestamp("2003-10-17 12:30:30", tz=dt.timezone(dt.timedelta(hours=-7)))
    sun = pp.sun_position_at(site, t, pressure=82000.0, temperature=11.0, delta_t=67.0)
    assert sun.zenith_deg == pytest.approx(50.11162, abs=1e-4)
    assert sun.azimuth_deg == pytest.approx(194.34024, abs=1e-4)
    assert sun.direction.shape == (3,)


def test_direction_is_a_unit_vector_in_east_north_up():
    sun = pp.Sun(zenith_deg=60.0, azimuth_deg=90.0)  # low in the east
    np.testing.assert_allclose(sun.direction, [np.sqrt(3) / 2, 0.0, 0.5], atol=1e-12)
    sun = pp.Sun(zenith_deg=np.array([0.0, 90.0]), azimuth_deg=np.array([0.0, 180.0]))
    np.testing.assert_allclose(sun.direction, [[0, 0, 1], [0, -1, 0]], atol=1e-12)


def test_solar_noon_is_due_south_and_highest_in_the_north():
    noon = pp.sun_position(VALENCIA, 175, 12.0)
    assert noon.azimuth_deg == pytest.approx(180.0, abs=0.01)
    around = pp.sun_position(VALENCIA, 175, [11.9, 11.99, 12.01, 12.1])
    assert np.all(around.elevation_deg < noon.elevation_deg)
    # Noon elevation from the declination (about +23.4 deg on day 175) to 0.1 deg,
    # plus about 0.005 deg of refraction at 74 deg elevation.
    assert noon.elevation_deg == pytest.approx(90.0 - 39.28583 + 23.42, abs=0.1)


def test_solar_noon_is_due_north_in_the_south():
    noon = pp.sun_position(pp.Site(-33.9, 18.4), 175, 12.0)
    az = noon.azimuth_deg % 360.0
    assert min(az, 360.0 - az) < 0.01


def test_apparent_solar_time_matches_the_spa_transit():
    # The UTC instant of solar_time = 12 is the SPA's own sun transit.
    import pvlib

    noon = pp.sun_position(VALENCIA, 175, 12.0)
    day = pd.DatetimeIndex([pd.Timestamp("2025-06-24", tz="UTC")])
    transit = pvlib.solarposition.sun_rise_set_transit_spa(
        day, VALENCIA.latitude, VALENCIA.longitude
    )["transit"].iloc[0]
    assert abs((noon.times_utc[0] - transit).total_seconds()) < 2.0


def test_vectorised_matches_scalar_and_morning_mirrors_afternoon():
    hours = np.arange(6, 20)
    many = pp.sun_position(VALENCIA, 175, hours)
    assert many.zenith_deg.shape == (14,) and many.direction.shape == (14, 3)
    one = pp.sun_position(VALENCIA, 175, 9.0)
    assert many[3].zenith_deg == pytest.approx(one.zenith_deg, abs=1e-9)
    # Symmetry about noon (to the day's declination drift, < 0.02 deg).
    np.testing.assert_allclose(many.zenith_deg[:6], many.zenith_deg[-2:-8:-1], atol=0.02)
    np.testing.assert_allclose(many.azimuth_deg[:6], 360.0 - many.azimuth_deg[-2:-8:-1], atol=0.02)
    assert len([s for s in many]) == 14 and bool(np.all(many.is_up))


def test_datetime_index_input():
    times = pd.date_range("2025-06-24 04:00", periods=3, freq="6h", tz="UTC")
    sun = pp.sun_position_at(VALENCIA, times)
    assert sun.zenith_deg.shape == (3,)
    assert not sun[0].is_up  # 04:00 UTC is before sunrise in Valencia


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"latitude": 91.0, "longitude": 0.0}, "latitude"),
        ({"latitude": 0.0, "longitude": -181.0}, "longitude"),
        ({"latitude": 0.0, "longitude": 0.0, "elevation": 1e5}, "elevation"),
        ({"latitude": float("nan"), "longitude": 0.0}, "latitude"),
    ],
)
def test_bad_site_names_the_field(kwargs, name):
    with pytest.raises(ParameterError, match=name):
        pp.Site(**kwargs)


def test_bad_times():
    with pytest.raises(ParameterError, match="solar_time"):
        pp.sun_position(VALENCIA, 175, 25.0)
    with pytest.raises(ParameterError, match="day_of_year"):
        pp.sun_position(VALENCIA, 0, 12.0)
    with pytest.raises(ParameterError, match="timezone-aware"):
        pp.sun_position_at(VALENCIA, dt.datetime(2025, 6, 24, 12))


@pytest.mark.parametrize("delta_t", [float("nan"), float("inf"), 8000.5, -9000.0, "67", True])
def test_bad_delta_t_is_refused_naming_it_and_the_spa_range(delta_t):
    # The SPA takes TT - UT1 in [-8000, 8000] s (Reda & Andreas 2004, Table 1).
    # A NaN used to surface as "zenith_deg must be finite", 1e9 s gave a sun
    # from another day and text a TypeError.
    t = pd.Timestamp("2025-06-24 12:00", tz="UTC")
    with pytest.raises(ParameterError, match=r"delta_t: must be a number in \[-8000, 8000\] \[s\]"):
        pp.sun_position(VALENCIA, 175, 12.0, delta_t=delta_t)
    with pytest.raises(ParameterError, match=r"delta_t: must be a number in \[-8000, 8000\] \[s\]"):
        pp.sun_position_at(VALENCIA, t, delta_t=delta_t)


def test_delta_t_at_the_ends_of_the_spa_range_is_taken():
    # One hour of TT - UT1 moves the sun by 15 deg of hour angle at most
    # (pvlib's SPA with the same delta_t is the reference).
    import pvlib

    t = pd.Timestamp("2025-06-24 12:00", tz="UTC")
    for delta_t in (-8000, 8000.0):
        sun = pp.sun_position_at(VALENCIA, t, delta_t=delta_t)
        ref = pvlib.solarposition.spa_python(
            pd.DatetimeIndex([t]),
            VALENCIA.latitude,
            VALENCIA.longitude,
            pressure=VALENCIA.pressure,
            temperature=12.0,
            delta_t=float(delta_t),
        )
        assert sun.zenith_deg == pytest.approx(float(ref["apparent_zenith"].iloc[0]), abs=1e-9)


@pytest.mark.parametrize(
    ("day", "hour", "name"),
    [
        (True, 12.0, "day_of_year"),
        ([174, True], 12.0, "day_of_year"),
        (np.array([True]), 12.0, "day_of_year"),
        ("175", 12.0, "day_of_year"),
        (175, True, "solar_time"),
        (175, "12", "solar_time"),
    ],
)
def test_booleans_and_text_are_not_days_or_hours(day, hour, name):
    # numpy reads True as day 1 (1 January) or 1 h, and parses "175": the
    # project refuses booleans and text as numbers (DESIGN.md, errors).
    with pytest.raises(ParameterError, match=rf"{name} must be numbers"):
        pp.sun_position(VALENCIA, day, hour)


def test_empty_or_mismatched_times_name_the_parameters():
    # No hour at all, or days and hours that do not broadcast: the project's
    # error naming them, not numpy's "zero-size array to reduction operation".
    with pytest.raises(ParameterError, match=r"solar_time: needs at least one hour \[h\]"):
        pp.sun_position(VALENCIA, 175, [])
    with pytest.raises(ParameterError, match=r"day_of_year: needs at least one day"):
        pp.sun_position(VALENCIA, [], 12.0)
    with pytest.raises(ParameterError, match=r"day_of_year \(2,\) and solar_time \(3,\)"):
        pp.sun_position(VALENCIA, [174, 175], [11.0, 12.0, 13.0])


def test_bad_sun():
    with pytest.raises(ParameterError, match="zenith_deg"):
        pp.Sun(190.0, 0.0)
    with pytest.raises(ParameterError, match="azimuth_deg"):
        pp.Sun(10.0, float("nan"))
    with pytest.raises(ParameterError, match="shape"):
        pp.Sun(np.array([10.0, 20.0]), 0.0)


def test_an_azimuth_and_the_same_one_a_turn_away_make_the_same_sun():
    # Sun(40, -10) pointed where Sun(40, 350) does but was another Sun (not
    # equal, azimuth_deg -10 outside the documented compass range).
    for given, compass in ((-10.0, 350.0), (370.0, 10.0), (-370.0, 350.0), (720.0, 0.0)):
        sun = pp.Sun(40.0, given)
        assert sun == pp.Sun(40.0, compass) and sun.azimuth_deg == compass
        np.testing.assert_allclose(sun.direction, pp.Sun(40.0, compass).direction, atol=1e-15)
    many = pp.Sun(np.array([30.0, 40.0, 50.0]), np.array([-10.0, 370.0, -1e-20]))
    np.testing.assert_array_equal(many.azimuth_deg, [350.0, 10.0, 0.0])  # never 360
    east = 90.0 + 1e-13  # inside [0, 360): kept bit for bit
    assert pp.Sun(40.0, east).azimuth_deg == east


def test_sun_times_must_be_aware_and_one_per_position():
    # Two positions with one instant were taken, and the clear sky of the
    # second came out NaN (pvlib aligned the day's extraterrestrial
    # irradiance by index); naive times or text failed later, elsewhere.
    one = pd.DatetimeIndex([pd.Timestamp("2025-06-24 12:00", tz="Europe/Madrid")])
    with pytest.raises(
        ParameterError, match=r"times_utc: must hold one instant per position \(2\), got 1"
    ):
        pp.Sun(np.array([10.0, 20.0]), np.array([0.0, 0.0]), one)
    with pytest.raises(ParameterError, match="times_utc: must be timezone-aware"):
        pp.Sun(10.0, 0.0, pd.DatetimeIndex(["2025-06-24 12:00"]))
    with pytest.raises(ParameterError, match=r"times_utc: must be a pandas\.DatetimeIndex"):
        pp.Sun(10.0, 0.0, "2025-06-24 12:00")
    with pytest.raises(ParameterError, match="times_utc: NaT"):
        pp.Sun(10.0, 0.0, pd.DatetimeIndex([pd.NaT], tz="UTC"))
    # Aware times in any zone are kept as UTC: 12:00 in Madrid in summer is 10:00 UTC.
    sun = pp.Sun(10.0, 0.0, one)
    assert sun.times_utc[0] == pd.Timestamp("2025-06-24 10:00", tz="UTC")
    assert str(sun.times_utc.tz) == "UTC"


def test_importing_polarplane_leaves_pvlib_and_pandas_for_later():
    # They take about 1.8 s to import on a 2-core machine; `import polarplane`
    # and `polarplane --help` must not pay that (sun.py and
    # sky/calibration.py import them where they are used).
    code = "import sys, polarplane; print(sorted({'pvlib', 'pandas'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_valencia_summer_2am_reading_is_often_the_previous_solar_day():
    # docs/sky.md and Scene.at_times: under summer time (UTC+2) solar midnight
    # in Valencia falls at civil 02:00 - lambda/15 - E, with lambda = -0.26917 deg
    # (+1.08 min) and E (Spencer 1971, pvlib's equation_of_time_spencer71): -2.0
    # min on 24 June, so 02:00 is AST 23:57 of day 174; +3.7 min on 14 May, so
    # 02:00 is AST 00:03 of day 134 (the readings before 01:45 are always the
    # previous solar day's).
    import pvlib

    for date, doy, day, late in (("2025-06-24", 175, 174, True), ("2025-05-14", 134, 134, False)):
        e_min = float(pvlib.solarposition.equation_of_time_spencer71(doy))
        hours = (-0.26917 / 15.0 + e_min / 60.0) % 24.0  # 02:00 CEST is 00:00 UTC
        t = pd.DatetimeIndex([f"{date} 02:00"], tz="Europe/Madrid")
        years, days, ast = pp.apparent_solar_time(VALENCIA, t)
        assert years[0] == 2025 and days[0] == day and (ast[0] > 23.0) == late
        assert ast[0] == pytest.approx(hours, abs=0.01)  # SPA's E against Spencer's


@pytest.mark.parametrize(("day", "year"), [(1, 2025), (175, 2025), (300, 2025), (366, 2024)])
def test_apparent_solar_time_inverts_sun_position_at_midnight_too(day, year):
    # sun_position's instants are good to 1 ms; solar midnight (AST 0) came
    # back microseconds early, as 24 h of the previous solar day, so a
    # day's instants from 0 h made Scene.at_times refuse them as two days.
    hours = [0.0, 0.25, 6.0, 12.0, 23.5]
    instants = pp.sun_position(VALENCIA, day, hours, year=year).times_utc
    years, days, ast = pp.apparent_solar_time(VALENCIA, instants)
    assert years.tolist() == [year] * 5 and days.tolist() == [day] * 5
    np.testing.assert_allclose(ast, hours, atol=1e-6)
    leaf = np.array([[[0, 0, 1], [0.1, 0, 1], [0.1, 0.1, 1], [0, 0.1, 1]]], dtype=float)
    scene = pp.Scene.at_times(VALENCIA, pp.Plant.from_leaves(leaf), instants)
    assert (scene.year, scene.day_of_year) == (year, day)


def _noaa_position(latitude, longitude, instant):
    """Geometric zenith and azimuth [deg] and true solar time [h] by the NOAA
    solar calculator's formulas (Meeus' low-precision ones), written out here
    independently of pvlib's SPA."""
    t = (instant.to_julian_date() - 2451545.0) / 36525.0
    l0 = (280.46646 + t * (36000.76983 + 0.0003032 * t)) % 360.0
    m = np.radians(357.52911 + t * (35999.05029 - 0.0001537 * t))
    e = 0.016708634 - t * (0.000042037 + 0.0000001267 * t)
    c = (
        np.sin(m) * (1.914602 - t * (0.004817 + 0.000014 * t))
        + np.sin(2 * m) * (0.019993 - 0.000101 * t)
        + np.sin(3 * m) * 0.000289
    )
    omega = np.radians(125.04 - 1934.136 * t)
    lam = np.radians(l0 + c - 0.00569 - 0.00478 * np.sin(omega))
    eps0 = 23.0 + (26.0 + (21.448 - t * (46.815 + t * (0.00059 - 0.001813 * t))) / 60.0) / 60.0
    eps = np.radians(eps0 + 0.00256 * np.cos(omega))
    decl = np.arcsin(np.sin(eps) * np.sin(lam))
    y = np.tan(eps / 2) ** 2
    l0r = np.radians(l0)
    eot_min = 4.0 * np.degrees(
        y * np.sin(2 * l0r)
        - 2 * e * np.sin(m)
        + 4 * e * y * np.sin(m) * np.cos(2 * l0r)
        - 0.5 * y * y * np.sin(4 * l0r)
        - 1.25 * e * e * np.sin(2 * m)
    )
    utc_min = instant.hour * 60 + instant.minute + (instant.second + instant.microsecond / 1e6) / 60
    tst_min = (utc_min + eot_min + 4.0 * longitude) % 1440.0
    ha = np.radians(tst_min / 4.0 - 180.0)
    lat = np.radians(latitude)
    cos_z = np.sin(lat) * np.sin(decl) + np.cos(lat) * np.cos(decl) * np.cos(ha)
    zenith = np.degrees(np.arccos(cos_z))
    azimuth = (
        np.degrees(np.arctan2(np.sin(ha), np.cos(ha) * np.sin(lat) - np.tan(decl) * np.cos(lat)))
        + 180.0
    ) % 360.0
    return zenith, azimuth, tst_min / 60.0


@pytest.mark.parametrize(
    ("latitude", "longitude", "year", "day", "hour"),
    [
        (39.28583, -0.26917, 2025, 175, 9.0),  # the paper's Valencia, morning
        (-33.8688, 151.2093, 2025, 355, 9.0),  # Sydney, southern summer: sun in the north-east
        (-33.8688, 151.2093, 2025, 172, 15.5),  # Sydney, southern winter afternoon
        (0.0, 0.0, 2024, 366, 12.0),  # a leap year's last day
        (-78.0, 166.0, 2024, 60, 11.0),  # McMurdo, 29 February
        (10.0, 179.9, 2025, 1, 8.5),  # by the date line: the UTC instant is in 2024
        (69.65, 18.96, 2025, 172, 18.0),  # Tromso, polar day
    ],
)
def test_positions_agree_with_the_noaa_formulas(latitude, longitude, year, day, hour):
    # The SPA's apparent zenith minus the NOAA geometric one is the
    # refraction, under 0.12 deg this high; the NOAA formulas are good to
    # about 0.01 deg in angle and 0.1 min in the equation of time here.
    site = pp.Site(latitude, longitude)
    sun = pp.sun_position(site, day, hour, year=year)
    zenith, azimuth, solar_time = _noaa_position(latitude, longitude, sun.times_utc[0])
    assert sun.zenith_deg < 80.0
    refraction = zenith - sun.zenith_deg
    assert 0.0 <= refraction < 0.12
    assert abs(sun.azimuth_deg - azimuth) < 0.02
    assert solar_time == pytest.approx(hour, abs=0.1 / 60.0)
