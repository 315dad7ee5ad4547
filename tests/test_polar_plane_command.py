"""``polarplane polar-plane`` end to end, on a small grid."""

import json

import pytest

from polarplane.cli import main


def test_polar_plane_command_writes_figures(tmp_path, capsys):
    out = tmp_path / "pp"
    argv = [
        "polar-plane",
        "--stacks",
        "3",
        "--slices",
        "8",
        "--rings",
        "8",
        "--sectors",
        "16",
        "--hours",
        "9,12",
        "--hour",
        "12",
        "--map-hours",
        "9,12",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    assert (out / "polar_plane.png").stat().st_size > 10_000
    assert (out / "illuminance_map.png").stat().st_size > 10_000
    record = json.loads((out / "polar_plane.json").read_text())
    assert record["table"]["rings"] == 8 and record["orientation"]["theta_deg"] == pytest.approx(30)
    assert record["illuminance_lux"]["12.0"] > 1000.0
    # It says what it wrote: the two figures and the record (docs/orientation-table.md).
    files = (
        f"{out / 'polar_plane.png'}, {out / 'illuminance_map.png'} and {out / 'polar_plane.json'}"
    )
    assert capsys.readouterr().out.strip().endswith(f"wrote {files}")


def test_polar_plane_defaults_follow_the_hours(tmp_path):
    # Without --hour and --map-hours, hours 9 and 10 draw the plane at 10 h
    # (nearest noon) and map both; once the defaults 12 and 8,12,16 refused them.
    small = ["--stacks", "2", "--slices", "4", "--rings", "4", "--sectors", "8"]
    argv = ["polar-plane", *small, "--hours", "9,10", "--out", str(tmp_path)]
    assert main(argv) == 0
    record = json.loads((tmp_path / "polar_plane.json").read_text())
    assert set(record["illuminance_lux"]) == {"9.0", "10.0"}


def test_polar_plane_command_refuses_unknown_hour(tmp_path, capsys):
    argv = ["polar-plane", "--hours", "9,12", "--hour", "10", "--out", str(tmp_path)]
    assert main(argv) == 2
    assert "--hour" in capsys.readouterr().err


def test_polar_plane_help_names_units(capsys):
    with pytest.raises(SystemExit):
        main(["polar-plane", "--help"])
    text = capsys.readouterr().out
    for unit in ("[deg]", "[h]", "[-]"):
        assert unit in text


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--lat", "-95"], ["--lat", "-95"]),
        (["--day", "0"], ["--day", "0"]),
        (["--turbidity", "1"], ["--turbidity", "1"]),
        (["--theta-deg", "200"], ["--theta-deg", "[0, 180]", "200"]),
        (["--stacks", "0"], ["--stacks", "0"]),
    ],
)
def test_polar_plane_command_names_the_bad_option(tmp_path, capsys, argv, words):
    assert main(["polar-plane", *argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    for word in words:
        assert word in err
    assert not (tmp_path / "o").exists()


def test_polar_plane_command_warns_of_a_polar_night(tmp_path, capsys):
    # Tromso (69.6 N) on 21 December: noon sun at 90 - 69.6 - 23.44 = -3.0 deg.
    out = tmp_path / "pp"
    argv = ["polar-plane", "--lat", "69.6", "--lon", "18.9", "--day", "355", "--hours", "11,12"]
    grid = ["--stacks", "3", "--slices", "8", "--rings", "8", "--sectors", "16"]
    assert main([*argv, *grid, "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "warning: the sun is below the horizon at every solar time given (11, 12 h)" in err
    record = json.loads((out / "polar_plane.json").read_text())
    assert record["illuminance_lux"]["12.0"] == 0.0


def test_polar_plane_record_says_what_made_it(tmp_path):
    # The JSON record names the site, day, sky, albedo and the hours drawn, so
    # a figure made with the defaults can be told from one made elsewhere;
    # it held only the table's key and the orientation.
    small = ["--stacks", "2", "--slices", "4", "--rings", "4", "--sectors", "8"]
    argv = [
        "polar-plane",
        *small,
        *("--lat", "-33.8688", "--lon", "151.2093", "--day", "355", "--year", "2024"),
        *("--turbidity", "4.5", "--calibration", "none", "--albedo", "0.3"),
        *("--hours", "9,10", "--map-hours", "9", "--out", str(tmp_path)),
    ]
    assert main(argv) == 0
    record = json.loads((tmp_path / "polar_plane.json").read_text())
    assert record["site"] == {"latitude_deg": -33.8688, "longitude_deg": 151.2093}
    assert (record["day_of_year"], record["year"]) == (355, 2024)
    assert (record["turbidity"], record["calibration"], record["albedo"]) == (4.5, "none", 0.3)
    assert record["hour"] == 10.0  # the default: the hour of --hours nearest noon
    assert record["map_hours"] == [9.0]


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--albedo", "2"], ["--albedo", "[0, 1]", "2"]),
        (["--stacks", "0"], ["--stacks", "[1, 180]", "0"]),
        (["--slices", "721"], ["--slices", "[1, 720]", "721"]),
        (["--rings", "0"], ["--rings", "0"]),
        (["--sectors", "0"], ["--sectors", "0"]),
        (["--dome-level", "10"], ["--dome-level", "[0, 9]", "10"]),
    ],
)
def test_polar_plane_command_refuses_the_table_options_before_the_skies(
    tmp_path, capsys, monkeypatch, argv, words
):
    # A bad table option is refused before any sky is computed; it was refused
    # only once the skies of every hour were made (3 s for the default 14 hours).
    from polarplane.commands import polar_plane

    def no_skies(*_):
        raise AssertionError("the skies were computed before the options were checked")

    monkeypatch.setattr(polar_plane, "_skies", no_skies)
    assert main(["polar-plane", *argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    for word in words:
        assert word in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("abc", ["cannot read 'abc'"]),
        ("25", ["outside [0, 24] h"]),
        ("12-6", ["'12-6' goes backwards"]),
    ],
)
def test_polar_plane_command_names_map_hours_it_cannot_read(tmp_path, capsys, text, words):
    # Unreadable --map-hours were reported as "--hours: ...", the option not given.
    argv = ["polar-plane", "--hours", "12", "--map-hours", text, "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "error: --map-hours: " in err and "error: --hours" not in err
    for word in words:
        assert word in err
    assert not (tmp_path / "o").exists()


def test_polar_plane_record_names_the_command_it_was_given(tmp_path):
    # polar_plane.json records the command main() ran, quoted so it runs
    # again (a folder with a space); it recorded sys.argv, here pytest's own.
    import shlex

    small = ["--stacks", "2", "--slices", "4", "--rings", "4", "--sectors", "8"]
    argv = ["polar-plane", *small, "--hours", "12", "--out", str(tmp_path / "a b")]
    assert main(argv) == 0
    record = json.loads((tmp_path / "a b" / "polar_plane.json").read_text())
    assert record["command"] == shlex.join(["polarplane", *argv])
