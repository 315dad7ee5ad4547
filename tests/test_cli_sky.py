"""``polarplane sky`` at a small size, in a temporary folder (the demo: tests/test_demo.py)."""

import csv
import json

import numpy as np
import pytest
from PIL import Image

from polarplane.cli import build_parser, main
from polarplane.commands.sky import fisheye_directions, fisheye_position, parse_hours
from polarplane.errors import ParameterError


def _rows(path):
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_parse_hours():
    assert parse_hours("6-19") == [float(h) for h in range(6, 20)]
    assert parse_hours("7,12,18") == [7.0, 12.0, 18.0]
    assert parse_hours("12, 6-8,7.5") == [6.0, 7.0, 7.5, 8.0, 12.0]
    for bad in ("19-6", "noon", "25", "6-"):
        with pytest.raises(ParameterError, match="hours"):
            parse_hours(bad)
    with pytest.raises(ParameterError, match="goes past 24 h"):
        parse_hours("25-3")
    # A step; and a range that its steps do not end is refused, not cut short.
    assert parse_hours("6-8/0.5") == [6.0, 6.5, 7.0, 7.5, 8.0]
    assert parse_hours("6-7/0.1") == pytest.approx([6 + k / 10 for k in range(11)])
    with pytest.raises(ParameterError, match=r"'6.5-9' does not end .* give 6.5-8.5, or 6.5-9/0.5"):
        parse_hours("6.5-9")
    with pytest.raises(ParameterError, match="needs a step > 0 h"):
        parse_hours("6-9/0")
    # Ends are exact and never dropped: a step larger than the range, or one
    # that misses the end, is refused; minutes make 1441 hours, ending at 24.
    for bad in ("6-19/100000000", "6-7/2000000", "6-19/7"):
        with pytest.raises(ParameterError, match="does not end"):
            parse_hours(bad)
    minutes = parse_hours("0-24/0.01666666667")
    assert len(minutes) == 1441 and minutes[-1] == 24.0
    assert parse_hours("6-19/0.3333333")[-1] == 19.0 and len(parse_hours("6-19/0.3333333")) == 40
    assert parse_hours(" 6 - 8 / 1 , 7 ") == [6.0, 7.0, 8.0]
    with pytest.raises(ParameterError, match="at most 1441"):
        parse_hours("0-24/0.001")


def test_fisheye_orientation():
    d, inside = fisheye_directions(64)
    assert inside[32, 32] and not inside[0, 0]
    np.testing.assert_allclose(d[32, 32], [0, 0, 1], atol=0.05)
    assert d[1, 32, 1] > 0.9  # top of the image: north
    assert d[32, 1, 0] > 0.9  # left of the image: east (seen from below)
    assert fisheye_position(90.0, 90.0) == pytest.approx((-1.0, 0.0))


def test_help_gives_units(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["sky", "--help"])
    text = capsys.readouterr().out
    for unit in ("[deg]", "[h]", "[px]", "[m]", "[lux]", "[-]"):
        assert unit in text


def test_sky_command_writes_images_plot_and_table(tmp_path):
    out = tmp_path / "sky"
    argv = ["sky", "--lat", "39.28583", "--lon", "-0.26917", "--day", "175"]
    code = main([*argv, "--hours", "6,12", "--size", "48", "--out", str(out)])
    assert code == 0
    names = sorted(p.name for p in out.iterdir())
    for h in ("0600", "1200"):
        assert f"day175_{h}_rgb.png" in names and f"day175_{h}_luminance.png" in names
    assert "day175_sky_over_day.png" in names
    rows = _rows(out / "day175_sky_hours.csv")
    assert [float(r["solar_time_h"]) for r in rows] == [6.0, 12.0]
    noon = rows[1]
    assert float(noon["sun_azimuth_deg"]) == pytest.approx(180.0, abs=0.05)
    assert float(noon["dhi_target_lux"]) < float(noon["dhi_model_lux"])
    info = json.loads((out / "sky_info.json").read_text())
    assert info["calibration"] == "clearsky" and info["solar_hours"] == [6.0, 12.0]
    assert info["year"] == 2025 and info["day_of_year"] == 175
    # Dawn is darker than noon in the true-colour images (one exposure for the day).
    dawn = np.asarray(Image.open(out / "day175_0600_rgb.png").convert("L"), dtype=float)
    noon_img = np.asarray(Image.open(out / "day175_1200_rgb.png").convert("L"), dtype=float)
    assert dawn.mean() < noon_img.mean()


def test_sky_command_rejects_bad_turbidity(tmp_path, capsys):
    argv = ["sky", "--lat", "39", "--lon", "0", "--day", "175", "--hours", "12"]
    code = main([*argv, "--turbidity", "1.0", "--size", "32", "--out", str(tmp_path)])
    assert code == 2
    assert "turbidity" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("option", "value", "words"),
    [
        ("--lat", "91", ["--lat", "91"]),
        ("--lon", "-200", ["--lon", "-200"]),
        ("--elevation", "20000", ["--elevation", "20000"]),
        ("--day", "400", ["--day", "400"]),
        ("--turbidity", "12", ["--turbidity", "12"]),
        ("--day", "366", ["--day", "366", "2025 is not a leap year"]),
        ("--year", "1500", ["--year", "1500"]),
    ],
)
def test_sky_command_names_the_bad_option_and_value(tmp_path, capsys, option, value, words):
    argv = {"--lat": "39", "--lon": "0", "--day": "175"}
    argv[option] = value
    flat = [x for kv in argv.items() for x in kv]
    assert main(["sky", *flat, "--hours", "12", "--size", "32", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    for word in words:
        assert word in err
    assert not any(tmp_path.iterdir())  # refused before anything was written


def test_sky_command_warns_of_a_polar_night(tmp_path, capsys):
    # Tromso (69.6 N) on 21 December: the noon sun stands at
    # 90 - 69.6 - 23.44 = -3.0 deg, so every hour is dark. The command
    # writes its (black) images and table, and says so, as `light` does.
    out = tmp_path / "sky"
    argv = ["sky", "--lat", "69.6", "--lon", "18.9", "--day", "355", "--hours", "0,6,12,18"]
    assert main([*argv, "--size", "16", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "warning: the sun is below the horizon at every solar time given" in err
    assert "latitude 69.6 on day 355" in err
    rows = _rows(out / "day355_sky_hours.csv")
    assert all(float(r["sun_zenith_deg"]) > 90.0 for r in rows)
    assert float(rows[2]["sun_zenith_deg"]) == pytest.approx(90 + 3.0, abs=0.6)  # refraction
    for r in rows:
        assert float(r["dhi_target_lux"]) == 0.0 and float(r["dni_lux"]) == 0.0


def test_sky_day_warns_only_when_every_hour_is_dark():
    from polarplane.commands.sky import compute_sky_day
    from polarplane.sun import Site

    tromso = Site(69.6, 18.9)
    with pytest.warns(UserWarning, match="below the horizon at every solar time given"):
        compute_sky_day(tromso, 355, [11.0, 12.0], 3.0, "clearsky")
    # Midsummer there: the midnight sun stands at 69.6 + 23.44 - 90 = 3.0 deg; no warning.
    day = compute_sky_day(tromso, 172, [0.0, 12.0], 3.0, "clearsky")
    assert all(float(s.sun.zenith_deg) < 90.0 for s in day.skies)


@pytest.mark.parametrize("day", ["0", "367", "400"])
def test_a_day_out_of_any_year_is_not_blamed_on_the_leap_year(tmp_path, capsys, day):
    # Only day 366 needs a leap year; day 0 or 400 is wrong in every year.
    argv = ["sky", "--lat", "39", "--lon", "0", "--day", day, "--hours", "12"]
    assert main([*argv, "--size", "32", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert f"--day: day of the year = {day} is outside [1, 365]" in err
    assert "leap" not in err


@pytest.mark.parametrize("hours", ["12,12.001", "23.999,24", "6-7/0.01"])
def test_hours_that_name_the_same_files_are_refused(tmp_path, capsys, hours):
    # Each hour's images are named by its minute of solar time (HHMM): two
    # hours in one minute (12 h and 12.001 h, 3.6 s apart; or 36 s steps)
    # would write one file over the other, and "wrote N files" would count both.
    argv = ["sky", "--lat", "39", "--lon", "0", "--day", "175", "--hours", hours]
    assert main([*argv, "--size", "16", "--out", str(tmp_path / "sky")]) == 2
    err = capsys.readouterr().err
    assert "--hours:" in err and "round to the same minute of solar time" in err
    assert not (tmp_path / "sky").exists()


def test_sky_record_names_the_command_it_was_given(tmp_path):
    # sky_info.json records the command main() ran, quoted so it runs again
    # (a folder with a space); it recorded sys.argv, here pytest's own.
    import shlex

    out = tmp_path / "my sky"
    argv = ["sky", "--lat", "39", "--lon", "0", "--day", "175", "--hours", "12"]
    argv += ["--size", "16", "--out", str(out)]
    assert main(argv) == 0
    info = json.loads((out / "sky_info.json").read_text())
    assert info["command"] == shlex.join(["polarplane", *argv])
    assert shlex.split(info["command"])[-1] == str(out)
