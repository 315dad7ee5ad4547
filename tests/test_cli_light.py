"""``polarplane light`` end to end on a small tree."""

import json

import numpy as np
import pandas as pd
import pytest

import polarplane as pp
from polarplane.cli import COMMANDS, build_parser, main
from polarplane.errors import ParameterError


def test_light_writes_the_table(tmp_path, capsys):
    out = tmp_path / "leaves.csv"
    grammar = tmp_path / "t.lsys"
    # A trunk with two leafy side branches (docs/lsystem.md syntax).
    grammar.write_text(
        "depth: 0\nangle: 40\nleaf: 0.2, 0.1\n"
        "axiom: F(1) [ + F(0.6) L L ] [ - F(0.6) L L ] F(0.5) L\n",
        encoding="utf-8",
    )
    code = main(["light", "--grammar", str(grammar), "--hours", "8,12", "-o", str(out)])
    assert code == 0
    df = pd.read_csv(out)
    assert set(df["solar_time_h"]) == {8.0, 12.0}
    assert df["leaf"].nunique() == 5 and len(df) == 10
    assert np.all(df["front_sky_view_factor"].between(0, 1))
    captured = capsys.readouterr()
    assert "mean sky view factor" in captured.out and "wrote" in captured.out
    assert "daily light integral" in captured.out and "mol m^-2 d^-1" in captured.out
    # The hourly table sums both faces: its sky column is the leaves' mean of
    # front plus back sky illuminance.
    at8 = df[df["solar_time_h"] == 8.0]
    both = (at8["front_sky_lux"] + at8["back_sky_lux"]).mean()
    front = at8["front_sky_lux"].mean()
    assert f" {both:.0f} " in captured.out and f" {front:.0f} " not in captured.out
    # Not a terminal: no spinner, so each stage is a line on stderr instead.
    assert "occlusion masks" in captured.err and " s  " in captured.err


def test_light_writes_into_a_new_folder_and_names_a_bad_latitude(tmp_path, capsys):
    out = tmp_path / "new" / "deeper" / "l.csv"
    grammar = tmp_path / "t.lsys"
    grammar.write_text("depth: 0\nleaf: 0.2, 0.1\naxiom: F(1) L\n", encoding="utf-8")
    assert main(["light", "--grammar", str(grammar), "--hours", "12", "-o", str(out)]) == 0
    assert out.is_file()
    assert main(["light", "--lat", "-95", "--hours", "12"]) == 2
    assert "--lat: must be a number in [-90, 90] [deg], got -95.0" in capsys.readouterr().err


def test_light_help_names_units(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["light", "--help"])
    text = capsys.readouterr().out
    assert "[deg]" in text and "[h]" in text and "--compare" in text


def test_every_help_shows_literals_without_their_backticks(capsys):
    # The help is the commands' docstrings, whose ``literals`` are for the docs.
    for name in ("", *(c.replace("_", "-") for c in COMMANDS)):
        with pytest.raises(SystemExit):
            build_parser().parse_args([name, "--help"] if name else ["--help"])
        text = capsys.readouterr().out
        assert "usage:" in text and "``" not in text, name
    with pytest.raises(SystemExit):
        build_parser().parse_args(["light", "--help"])
    assert "--daily also one row per leaf" in " ".join(capsys.readouterr().out.split())


def test_a_mistyped_choice_gets_one_line_and_the_nearest_name(capsys):
    with pytest.raises(SystemExit) as done:
        main(["light", "--method", "polarplane"])
    assert done.value.code == 2
    err = capsys.readouterr().err
    assert "did you mean 'polar_plane'?" in err and "usage:" not in err
    assert "(see polarplane light --help)" in err
    with pytest.raises(SystemExit):
        main(["lihgt"])
    assert "did you mean 'light'?" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["light", "--method", "zzz"])
    assert "did you mean" not in capsys.readouterr().err


def test_the_nearest_choice_also_from_newer_pythons_unquoted_list(capsys):
    # Python 3.12.8+ prints the choices bare: (choose from a, b, c).
    parser = build_parser()
    with pytest.raises(SystemExit):
        parser.error(
            "argument --method: invalid choice: 'polarplane' "
            "(choose from polar_plane, raycast, v1, v2, v3)"
        )
    assert "did you mean 'polar_plane'?" in capsys.readouterr().err


def test_an_unknown_option_points_to_the_subcommand_and_its_nearest_option(capsys):
    with pytest.raises(SystemExit) as done:
        main(["light", "--hourz", "12"])
    assert done.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("polarplane light: error: unrecognized arguments: --hourz 12")
    assert "did you mean '--hours'?" in err and "(see polarplane light --help)" in err
    with pytest.raises(SystemExit):
        main(["polar-plane", "--bogus"])
    err = capsys.readouterr().err
    assert "polarplane polar-plane: error" in err and "did you mean" not in err


def test_an_abbreviated_option_is_refused_with_the_whole_one_named(capsys):
    # argparse's default would read --hour as --hours and --pres as --preset.
    for argv, whole in (
        (["light", "--hour", "12"], "--hours"),
        (["light", "--pres", "paper"], "--preset"),
        (["gaps", "--view-ca", "270,90"], "--view-cap"),
    ):
        with pytest.raises(SystemExit) as done:
            main(argv)
        assert done.value.code == 2
        err = capsys.readouterr().err
        assert f"unrecognized arguments: {' '.join(argv[1:])}" in err, argv
        assert f"did you mean '{whole}'?" in err, argv


def test_light_names_its_options_and_refuses_before_the_work(tmp_path, capsys):
    def error(*argv):
        assert main(["light", *argv]) == 2
        err = capsys.readouterr().err
        # Refused at once: no stage ran.
        assert "occlusion masks" not in err and "sky of each hour" not in err
        return err

    assert "--output: must end in .parquet, .csv or .csv.gz" in error("-o", "t.txt")
    stl = tmp_path / "tree.stl"
    stl.write_text("solid\n")
    assert "--mesh: " + repr(str(stl)) + " is not one of .obj, .ply, .glb" in error(
        "--mesh", str(stl)
    )
    assert "366 is outside [1, 365]; 2025 is not a leap year (--year)" in error("--day", "366")
    assert "--hours: range '6.5-9' does not end" in error("--hours", "6.5-9")
    missing = str(tmp_path / "missing.lsys")
    assert f"--grammar: cannot read {missing!r}" in error("--grammar", missing)
    assert "--mesh: cannot read" in error("--mesh", str(tmp_path / "missing.obj"))
    # The library's parameter names come out as the command's options.
    assert "error: --hours: [25.0] outside" in error("--hours", "25")
    assert main(["light", "--albedo", "2", "--hours", "12", "--level", "4"]) == 2
    assert "error: --albedo: must be a number in [0, 1]" in capsys.readouterr().err
    args = ["--mask-samples", "5", "--hours", "12", "--level", "4", "-o", str(tmp_path / "x.csv")]
    assert main(["light", *args]) == 2
    assert "error: --mask-samples: must be a whole number" in capsys.readouterr().err
    assert main(["light", *args[2:], "--sun-disc", "0"]) == 2
    assert "error: --sun-disc: must be a whole number in [1, 256]" in capsys.readouterr().err
    assert main(["light", "--preset", "papr"]) == 2
    assert "did you mean 'paper'?" in capsys.readouterr().err
    # Day 366 of a leap year, and a compressed CSV.
    out = tmp_path / "leap.csv.gz"
    argv = ["--day", "366", "--year", "2024", "--hours", "12", "--level", "4", "-o", str(out)]
    assert main(["light", *argv]) == 0
    assert len(pd.read_csv(out)) > 0


def test_light_takes_a_sun_disc(tmp_path):
    # Penumbras in the table: the same run with a point sun and with the disc
    # (the physics is checked against an analytic edge in test_sun_shadows.py).
    out = {k: tmp_path / f"{k}.csv" for k in (1, 8)}
    small = ["--hours", "9", "--level", "3", "--rings", "8", "--sectors", "16"]
    for k, path in out.items():
        assert main(["light", *small, "--sun-disc", str(k), "-o", str(path)]) == 0
    point, disc = (pd.read_csv(out[k]) for k in (1, 8))
    quarters = {k: (4 * t["front_sunlit_fraction"]) % 1 for k, t in ((1, point), (8, disc))}
    # 2 x 2 points per leaf: a point sun lights quarters; a penumbra shares of them.
    assert np.allclose(np.minimum(quarters[1], 1 - quarters[1]), 0, atol=1e-9)
    assert (np.minimum(quarters[8], 1 - quarters[8]) > 1e-3).sum() >= 5  # 10 of 421 here
    assert abs(disc["front_sun_lux"].sum() / point["front_sun_lux"].sum() - 1) < 0.01


def test_light_writes_the_grounds_day(tmp_path, capsys):
    # One row per ground vertex over the day (its physics against a trunk's
    # shadow: test_illuminate.py), and per vertex and day with --days.
    g = tmp_path / "ground.csv"
    small = ["--hours", "8-16/4", "--level", "3", "--rings", "8", "--sectors", "16"]
    assert main(["light", *small, "--ground-daily", str(g), "-o", str(tmp_path / "l.csv")]) == 0
    table = pd.read_csv(g)
    assert list(table)[:2] == ["vertex", "x_m"] and "open_share" in table and "sun_h" in table
    assert (
        0 <= table["open_share"].min() < 0.5 < table["open_share"].max() <= 1.001
    )  # 0 in the trunk
    assert "vertices get" in capsys.readouterr().out
    season = tmp_path / "season.parquet"
    assert main(["light", *small, "--days", "80,172", "--ground-daily", str(season)]) == 0
    both = pd.read_parquet(season)
    assert sorted(both["day_of_year"].unique()) == [80, 172] and len(both) == 2 * len(table)
    # A season's CSV keeps the same attrs as its Parquet, in <name>.json beside it.
    assert main(["light", *small, "--days", "80,172", "--ground-daily", str(g)]) == 0
    assert json.loads((tmp_path / "ground.csv.json").read_text()) == both.attrs
    assert both.attrs["day_of_year"] == [80, 172]
    assert not (tmp_path / "daily.parquet").exists()
    capsys.readouterr()
    same = ["--ground-daily", str(g), "-o", str(g)]
    assert main(["light", *small, *same]) == 2
    assert "--ground-daily: " in capsys.readouterr().err
    assert main(["light", "--hours", "12", "--ground-daily", str(g)]) == 2
    assert "--ground-daily: needs two hours" in capsys.readouterr().err


def test_light_takes_the_grounds_size(tmp_path, capsys):
    # A long orchard row's default ground is 4 block widths square (1.44 M
    # vertices for 30 trees 5 m apart, 124 s of the ground's masks); the
    # command line can choose it, as the library and scene files do.
    g = tmp_path / "ground.csv"
    small = ["--hours", "8-16/4", "--level", "3", "--rings", "8", "--sectors", "16"]
    out = ["--ground-daily", str(g), "-o", str(tmp_path / "l.csv")]
    assert main(["light", *small, "--ground-extent", "12", "--ground-resolution", "1", *out]) == 0
    table = pd.read_csv(g)
    assert len(table) == 13 * 13  # 12 cells of 1 m a side
    # Interior vertices move by at most a fifth of a cell (0.2 m) along x and y.
    grid = np.linspace(-6, 6, 13)
    near = np.abs(table["x_m"].to_numpy()[:, None] - grid[None, :]).min(axis=1)
    assert near.max() <= 0.2 + 1e-12 and np.abs(table[["x_m", "y_m"]].to_numpy()).max() == 6
    # Without them, the scene's own default ground.
    assert main(["light", *small, "--ground-resolution", "2", *out]) == 0
    plant = pp.tree("paper", seed=1).level(3)
    lo, hi = plant.crown_bounds()
    width = max(hi[0] - lo[0], hi[1] - lo[1])
    side = round(max(10.0, 4 * width) / 2) + 1
    assert len(pd.read_csv(g)) == side * side, (side, width)
    capsys.readouterr()
    for option, value, message in (
        ("--ground-resolution", "0", "--ground-resolution: must be a finite number > 0 [m]"),
        ("--ground-extent", "-1", "--ground-extent: must be a finite number > 0 [m], got -1.0"),
        ("--ground-resolution", "0.001", "--ground-resolution: 0.001 m cells would make"),
        ("--ground-extent", "10000", "--ground-resolution: gives 20000 cells per side"),
    ):
        assert main(["light", *small, option, value]) == 2
        assert message in capsys.readouterr().err, (option, value)


def test_compare_methods_takes_a_one_argument_say():
    import polarplane as pp
    from polarplane.commands.light import compare_methods

    leaves = np.array([[[0.0, 0, 1], [0.2, 0, 1], [0.2, 0.2, 1], [0, 0.2, 1]]])
    leaves = np.concatenate([leaves, leaves + np.array([0.05, 0.05, 0.5])])
    scene = pp.Scene(pp.Site(39.28583, -0.26917), pp.Plant.from_leaves(leaves), 175, [12])
    said: list[str] = []
    out = compare_methods(scene, say=said.append, rings=8, sectors=16, raycast_samples=(8, 16))
    assert set(out) == {"raycast", "polar_plane", "v1", "v2", "v3"}
    assert "method raycast" in said and all("None" not in s for s in said)


def test_compare_with_a_table_computes_the_leaves_masks_once(tmp_path, capsys):
    # The table after --compare lights polar_plane again, with the ground:
    # its leaves' masks are the comparison's (they were made twice).
    argv = ["light", "--level", "4", "--hours", "12", "--rings", "8", "--sectors", "16"]
    argv += ["--raycast-samples", "8x16", "--compare", "-o", str(tmp_path / "l.csv")]
    assert main(argv) == 0
    err = capsys.readouterr().err
    stages = [line for line in err.splitlines() if "occlusion masks" in line]
    assert len(stages) == 1 and "method polar_plane" in stages[0], stages
    table = pd.read_csv(tmp_path / "l.csv")
    fresh = tmp_path / "fresh.csv"
    assert main([*argv[:-3], "-o", str(fresh)]) == 0
    pd.testing.assert_frame_equal(table, pd.read_csv(fresh))
    capsys.readouterr()
    # Another method's table computes no polar_plane masks to keep.
    assert main([*argv, "--method", "v1"]) == 0
    assert sum("occlusion masks" in line for line in capsys.readouterr().err.splitlines()) == 1


def test_compare_leaves_out_leaves_in_the_wood_only_when_the_wood_occludes():
    # A leaf centred inside a branch has its reference inside the wood, so
    # --compare leaves it out; with --no-branches nothing is inside anything
    # and every leaf counts. The errors are recomputed here from each
    # method's own sky illuminance.
    import polarplane as pp
    from polarplane.commands.light import compare_methods
    from polarplane.illuminate import leaves_inside_branches

    plant = pp.tree("shrub", seed=1).level(3)
    inside = leaves_inside_branches(plant)
    assert inside.sum() == 1
    scene = pp.Scene(pp.Site(39.28583, -0.26917), plant, 175, [9, 15])
    kw = {"rings": 8, "sectors": 16, "raycast_samples": (4, 8)}
    for branches, keep in ((True, ~inside), (False, np.ones(len(plant), bool))):
        out = compare_methods(scene, branches=branches, **kw)
        assert out["polar_plane"]["left_out"] == np.count_nonzero(~keep)
        light = {
            m: pp.illuminate(scene, m, ground=False, branches=branches, **kw).sky_illuminance[keep]
            for m in ("raycast", "polar_plane")
        }
        ok = light["raycast"] > 0
        rel = light["polar_plane"][ok] / light["raycast"][ok] - 1
        assert out["polar_plane"]["pairs"] == ok.sum()
        assert out["polar_plane"]["mean"] == pytest.approx(np.abs(rel).mean(), rel=1e-12)
        assert out["polar_plane"]["bias"] == pytest.approx(rel.mean(), rel=1e-12)


def test_a_saved_plant_keeps_its_wood_and_another_tools_warns(tmp_path, capsys):
    import polarplane as pp

    saved = tmp_path / "tree.obj"
    pp.tree("paper", seed=1, level=3).save(saved)
    grown, loaded = str(tmp_path / "grown.csv"), str(tmp_path / "loaded.csv")
    base = ["--hours", "12", "--rings", "8", "--sectors", "16"]
    assert main(["light", "--preset", "paper", "--level", "3", *base, "-o", grown]) == 0
    capsys.readouterr()
    # Loaded back with its branches (their record), it is lit as the tree it was.
    assert main(["light", "--mesh", str(saved), *base, "-o", loaded]) == 0
    assert "warning" not in capsys.readouterr().err
    a, b = pd.read_csv(grown), pd.read_csv(loaded)
    numbers = a.select_dtypes("number").columns
    np.testing.assert_allclose(b[numbers], a[numbers], rtol=1e-12, atol=1e-12)
    # Another tool's file: cone meshes without the record are not read, and said so.
    other = tmp_path / "other.obj"
    text = saved.read_text().splitlines(keepends=True)
    other.write_text("".join(line for line in text if not line.startswith("#@")))
    argv = ["light", "--mesh", str(other), *base, "-o", loaded]
    assert main(argv) == 0
    assert "'branches' object is not read" in capsys.readouterr().err
    # --no-branches: the wood would not occlude anyway, so nothing is lost.
    assert main([*argv, "--no-branches"]) == 0
    assert "warning" not in capsys.readouterr().err


def test_light_writes_a_daily_table_per_leaf(tmp_path, capsys):
    import polarplane as pp

    daily = tmp_path / "days" / "daily.csv"
    argv = ["light", "--level", "4", "--hours", "6-19/0.5", "--rings", "8", "--sectors", "16"]
    argv += ["--raycast-samples", "8x16"]
    assert main([*argv, "--compare", "--daily", str(daily)]) == 0  # with --compare: no -o needed
    df = pd.read_csv(daily)
    assert len(df) == len(pp.tree("paper", seed=1, level=4))
    # The day's integrals per leaf: both faces sum, and hours of sun within the day's span.
    np.testing.assert_allclose(
        df["total_dli_mol_m2_d"], df["front_dli_mol_m2_d"] + df["back_dli_mol_m2_d"], rtol=1e-12
    )
    assert df["sun_h"].between(0, 13).all() and df["sun_h"].max() > 6
    assert str(daily) in capsys.readouterr().out.replace("\n", "")
    assert main([*argv[:3], "--hours", "12", "--daily", str(daily)]) == 2
    assert "--daily: needs two hours or more" in capsys.readouterr().err
    same = str(tmp_path / "t.parquet")
    assert main([*argv[:3], "--hours", "11,12", "-o", same, "--daily", same]) == 2
    assert "is the -o table too" in capsys.readouterr().err


BARE_TRUNK = "depth: 0\nangle: 30\nradius: 0.3\nradius_ratio: 1\naxiom: F\n"


def test_light_refuses_a_plant_without_leaves(tmp_path, capsys):
    grammar = tmp_path / "bare.lsys"
    grammar.write_text(BARE_TRUNK)
    out = tmp_path / "x.csv"
    argv = ["light", "--grammar", str(grammar), "--hours", "10,12", "-o", str(out)]
    assert main([*argv, "--rings", "8", "--sectors", "16"]) == 2
    assert "no leaves to light" in capsys.readouterr().err
    assert not out.exists()


def test_parse_days():
    from polarplane._checks import parse_days

    assert parse_days("80-262/91", 365) == [80, 171, 262]
    assert parse_days("355, 172,172-174", 365) == [172, 173, 174, 355]
    assert parse_days("366", 366) == [366]
    for text, message in (
        ("264-80", "goes backwards"),
        ("80-264/7", "give 80-262/7"),
        ("80-90/0", "step of 1 day"),
        ("366", r"days \[366\] outside \[1, 365\] \(days of the year\) \(not a leap year"),
        ("0,5", r"days \[0\] outside"),
        ("june", "cannot read 'june'"),
        ("1.5", "cannot read '1.5'"),
    ):
        with pytest.raises(ParameterError, match=message):
            parse_days(text, 365)


def test_light_over_a_season(tmp_path, capsys, monkeypatch):
    # Several days, the masks computed on the first and reused: each day's
    # rows are those a run on that day alone writes (its own sun and sky).
    daily, hourly = tmp_path / "season.csv", tmp_path / "hours.parquet"
    base = ["light", "--level", "4", "--hours", "5-20/0.5", "--rings", "8", "--sectors", "16"]
    argv = [*base, "--days", "142,172,355", "--daily", str(daily), "-o", str(hourly)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    season, hours = pd.read_csv(daily), pd.read_parquet(hourly)
    n = len(pp.tree("paper", seed=1, level=4))
    assert len(season) == 3 * n and sorted(set(season["day_of_year"])) == [142, 172, 355]
    assert len(hours) == 3 * n * 31
    for d in (142, 172, 355):
        one = tmp_path / f"one{d}.csv"
        assert (
            main([*base, "--day", str(d), "--daily", str(one), "-o", str(tmp_path / "x.csv")]) == 0
        )
        alone = pd.read_csv(one)
        day = season[season["day_of_year"] == d].drop(columns="day_of_year").reset_index(drop=True)
        numbers = alone.select_dtypes("number").columns
        np.testing.assert_allclose(day[numbers], alone[numbers], rtol=1e-12, atol=1e-12)
    # The summary: one row per day; more light near the June solstice than
    # in May, far less at the December one (Valencia, 39.3 N).
    rows = [line for line in printed.splitlines() if line.startswith("│")]
    opens = {int(r.split("│")[1]): float(r.split("│")[4]) for r in rows}
    assert set(opens) == {142, 172, 355}
    assert opens[172] > opens[142] > 2 * opens[355] > 0
    # Without -o or --daily the season is written as daily.parquet.
    monkeypatch.chdir(tmp_path)
    assert main([*base, "--days", "172,173"]) == 0
    assert len(pd.read_parquet("daily.parquet")) == 2 * n
    assert not (tmp_path / "leaves.parquet").exists()
    # One hour integrates to no day: the hourly table then, per day.
    assert (
        main([*base[:3], "--hours", "12", "--rings", "8", "--sectors", "16", "--days", "172,173"])
        == 0
    )
    assert sorted(set(pd.read_parquet("leaves.parquet")["day_of_year"])) == [172, 173]
    capsys.readouterr()
    assert main([*base, "--days", "172,175", "--compare"]) == 2
    assert "--compare compares the methods on one day" in capsys.readouterr().err
    assert main([*base, "--days", "80-264/7"]) == 2
    assert "give 80-262/7" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        build_parser().parse_args([*base, "--day", "172", "--days", "172,175"])


def test_light_takes_the_sites_elevation(tmp_path, capsys):
    # --elevation sets the Site's (pvlib's clear sky calibrates the sky with
    # it): the table is the library's at that elevation, and higher up the
    # beam is stronger (less air: Ineichen-Perez's direct normal at 2000 m is
    # 1.10 times sea level's at 20 deg zenith; its diffuse grows too, 1.33x).
    base = ["light", "--level", "4", "--hours", "9,12", "--rings", "8", "--sectors", "16"]
    tables = {}
    for e in (0.0, 2000.0):
        out = tmp_path / f"e{e:g}.csv"
        assert main([*base, "--elevation", f"{e:g}", "-o", str(out)]) == 0
        tables[e] = pd.read_csv(out)
    plant = pp.tree("paper", seed=1, level=4)
    scene = pp.Scene(pp.Site(39.28583, -0.26917, 2000.0), plant, 175, [9, 12])
    light = pp.illuminate(scene, rings=8, sectors=16)
    got = tables[2000.0].sort_values(["leaf", "solar_time_h"])["front_sun_lux"].to_numpy()
    np.testing.assert_allclose(got, light.sun_illuminance.ravel(), rtol=1e-9)
    high, low = tables[2000.0], tables[0.0]
    assert high["front_sun_lux"].sum() > 1.05 * low["front_sun_lux"].sum()
    capsys.readouterr()
    assert main([*base, "--elevation", "-900", "-o", str(tmp_path / "x.csv")]) == 2
    assert "--elevation: must be a number in [-500, 9000] [m]" in capsys.readouterr().err


def test_the_commands_start_without_trimesh():
    # trimesh takes about 1.6 s to import; only reading and writing meshes need
    # it, so `polarplane --help` and a preset's `light` start without it.
    import subprocess
    import sys

    code = (
        "import sys, polarplane, polarplane.cli as c; c.build_parser(); "
        "import polarplane.export; print('trimesh' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_the_grounds_summary_leaves_out_the_vertices_under_the_trunk(tmp_path, capsys):
    # A ground vertex on the trunk's foot sees no sky (the wood covers its
    # hemisphere, docs/illumination.md): its 0 is no shade, and the summary
    # leaves it out as the demo's map does, counting the light under the
    # crown only.
    import re

    g = tmp_path / "ground.csv"
    small = ["--hours", "8-16/4", "--level", "3", "--rings", "8", "--sectors", "16"]
    assert main(["light", *small, "--ground-daily", str(g), "-o", str(tmp_path / "l.csv")]) == 0
    out = " ".join(capsys.readouterr().out.split())
    table = pd.read_csv(g)
    plant = pp.tree("paper", seed=1).level(3)
    root = np.flatnonzero(plant.branch_parents < 0)[0]
    foot = np.asarray(plant.branch_transforms)[root, :3, 3]
    radius = plant.branch_base_radii[root]
    near = np.hypot(table["x_m"] - foot[0], table["y_m"] - foot[1]) < radius
    dark = table["sky_view_factor"] == 0
    assert dark.any() and (near[dark]).all()  # the only vertices in the dark: on the trunk
    seen = table[~dark]["open_share"]
    m = re.search(r"ground: (\d+) vertices get ([\d.]+) to ([\d.]+) .*?; (\d+) under half", out)
    assert m, out
    assert int(m.group(1)) == len(seen) and float(m.group(2)) == round(seen.min(), 2) > 0.1
    assert float(m.group(3)) == round(seen.max(), 2) and int(m.group(4)) == (seen < 0.5).sum()
    assert f"({int(dark.sum())} seeing no sky, as under the trunk, left out)" in out
