"""``polarplane gaps``: virtual hemispherical photographs, end to end."""

import json
import warnings

import numpy as np
import pandas as pd
import pytest
from PIL import Image

import polarplane as pp
from polarplane.cli import main
from polarplane.commands.gaps import photo_path
from polarplane.errors import ParameterError
from polarplane.gaps import BANDS_DEG


def test_gaps_writes_the_table_and_the_photographs(tmp_path, capsys):
    out = tmp_path / "g" / "gaps.csv"
    argv = ["gaps", "--preset", "paper", "--level", "3", "--rings", "16", "--sectors", "32"]
    code = main([*argv, "--at", "1,0,0.05", "--at=-3,0.5,1", "-o", str(out)])
    assert code == 0
    df = pd.read_csv(out)
    assert list(df.columns) == [
        "point", "x_m", "y_m", "z_m", "normal_x", "normal_y", "normal_z", "sky_view_factor",
        "effective_lai", "ring", "angle_deg", "gap_fraction"
    ]  # fmt: skip
    assert len(df) == 2 * 16
    want = pp.gap_fraction(
        pp.tree("paper", seed=1).level(3), [[1, 0, 0.05], [-3, 0.5, 1]], rings=16, sectors=32
    )
    np.testing.assert_allclose(df["gap_fraction"].to_numpy().reshape(2, 16), want.gap)
    np.testing.assert_allclose(df["angle_deg"][:16], want.angle_deg)
    # Each point's effective LAI on all its rows, from the rings below 75 deg.
    lai = want.effective_lai(75.0)
    assert (lai > 0).all()
    np.testing.assert_allclose(df["effective_lai"], np.repeat(lai, 16))
    assert (tmp_path / "g" / "gaps.png").is_file()
    printed = capsys.readouterr().out
    assert f"{want.sky_view_factor[0]:.3f}" in printed and "75-90" in printed
    assert f"{lai[0]:.3f}" in printed and f"{lai[1]:.3f}" in printed and "below 75°" in printed
    assert "[m² m⁻²]" in printed  # the unit, not taken for rich markup
    # Two points looking up: their pooled LAI and the clumping between them.
    pooled, omega = want.effective_lai(75.0, pooled=True), want.clumping_index(75.0)
    assert 0.0 < omega < 1.0
    assert f"pooled over the 2 points: effective LAI {pooled:.3f} m² m⁻²" in printed
    assert (
        f"clumping index {omega:.3f} (Lang & Xiang), LAI corrected {pooled / omega:.3f}" in printed
    )


def test_gaps_parquet_says_what_made_it(tmp_path):
    out = tmp_path / "gaps.parquet"
    argv = ["gaps", "--preset", "paper", "--level", "3", "--rings", "16", "--sectors", "32"]
    assert main([*argv, "--at", "1,0,0.05", "--no-branches", "--no-photo", "-o", str(out)]) == 0
    attrs = pd.read_parquet(out).attrs
    plant = pp.tree("paper", seed=1).level(3)
    assert attrs["plant_seed"] == 1 and attrs["leaves"] == len(plant) and attrs["trees"] == 1
    assert attrs["plant"] == str(plant.source) and "paper" in attrs["plant"]
    assert attrs["branches"] is False and (attrs["rings"], attrs["sectors"]) == (16, 32)
    assert attrs["lai_max_angle_deg"] == 75.0 and attrs["view_cap_deg"] is None
    assert attrs["polarplane"] == pp.__version__
    # The CSV's, beside it in gaps.csv.json, are the same.
    csv = tmp_path / "gaps.csv"
    assert main([*argv, "--at", "1,0,0.05", "--no-branches", "--no-photo", "-o", str(csv)]) == 0
    assert json.loads((tmp_path / "gaps.csv.json").read_text()) == attrs


def test_gaps_lai_max_angle_chooses_the_rings(tmp_path, capsys):
    # --lai-max-angle 40 keeps the rings centred below 40 deg: the LAI the
    # library reads from them.
    out = tmp_path / "lai.csv"
    argv = ["gaps", "--preset", "paper", "--level", "3", "--rings", "16", "--sectors", "32"]
    assert (
        main([*argv, "--at", "1,0,0.05", "--lai-max-angle", "40", "--no-photo", "-o", str(out)])
        == 0
    )
    want = pp.gap_fraction(pp.tree("paper", seed=1).level(3), [1, 0, 0.05], rings=16, sectors=32)
    df = pd.read_csv(out)
    np.testing.assert_allclose(df["effective_lai"], want.effective_lai(40.0)[0])
    assert want.effective_lai(40.0)[0] != pytest.approx(want.effective_lai(75.0)[0], rel=1e-3)
    assert "below 40°" in capsys.readouterr().out


def test_gaps_default_point_misses_the_trunk_and_no_photo(tmp_path, capsys):
    out = tmp_path / "g.parquet"
    assert main(["gaps", "--preset", "paper", "--level", "3", "--no-photo", "-o", str(out)]) == 0
    df = pd.read_parquet(out)
    assert 0.0 < df["gap_fraction"].mean() < 1.0  # under the crown, not inside the trunk
    assert df["z_m"].iloc[0] == pytest.approx(0.05)
    assert not (tmp_path / "g.png").exists()


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--at", "1,2"], "--at: must be three numbers"),
        (["--normal", "0,0,0"], "--normal: must not be zero"),
        (["-o", "gaps.txt"], "--output: must end in .csv"),
        (["--level", "20"], "--level"),
        (["--rings", "0"], "rings"),
        (["--lai-max-angle", "95"], "--lai-max-angle: must be a number in (0, 90] [deg]"),
        (["--lai-max-angle", "0"], "--lai-max-angle: must be a number in (0, 90]"),
        (["--rings", "1", "--lai-max-angle", "30"], "--lai-max-angle: no ring of a 1-ring plane"),
    ],
)
def test_gaps_refuses_bad_options(tmp_path, capsys, argv, says):
    extra = [] if "-o" in argv else ["-o", str(tmp_path / "x.csv")]
    code = main(["gaps", "--preset", "paper", *argv, *extra])
    assert code == 2
    assert says in capsys.readouterr().err


def test_photo_beside_the_table_in_any_case(tmp_path):
    assert photo_path(tmp_path / "d.CSV.GZ") == tmp_path / "d.png"
    assert photo_path(tmp_path / "gaps.v2.parquet") == tmp_path / "gaps.v2.png"
    assert photo_path(tmp_path / "a.csv") == tmp_path / "a.png"


def test_tilted_view_counts_no_ground_as_sky_and_labels_its_axes(tmp_path, capsys):
    out = tmp_path / "down.csv"
    argv = ["gaps", "--preset", "paper", "--level", "3", "--at", "1,0,1", "--normal=0,0,-1"]
    assert main([*argv, "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "angle from the normal" in printed and "0.000" in printed  # no sky looking down
    assert "LAI" not in printed  # the effective LAI looks up only: the column is empty
    df = pd.read_csv(out)
    assert (df["normal_z"] == -1.0).all() and df["gap_fraction"].max() == 1.0
    assert df["effective_lai"].isna().all()
    assert (tmp_path / "down.png").is_file()


def test_default_point_warns_when_the_plant_reaches_below_it(tmp_path, capsys):
    mesh = tmp_path / "low.obj"
    mesh.write_text("v -1 -1 -0.5\nv 1 -1 -0.5\nv 1 1 -0.5\nv -1 1 -0.5\nf 1 2 3 4\n")
    assert main(["gaps", "--mesh", str(mesh), "--no-photo", "-o", str(tmp_path / "l.csv")]) == 0
    assert "default point" in capsys.readouterr().err


def test_photo_puts_east_on_the_left_and_north_at_the_top(tmp_path):
    # A camera on the ground looking up sees a leaf standing east of it on
    # the left of the picture, one north of it at the top (north up, east
    # left, as the sky is seen from below).
    def wall(center, normal):
        n = np.asarray(normal, float)
        a = np.cross(n, [0.0, 0.0, 1.0])
        c = np.asarray(center, float)
        up = np.array([0.0, 0.0, 1.0])
        return np.array([c - a - up, c + a - up, c + a + up, c - a + up])

    for center, normal, check in [
        ((1.5, 0.0, 1.2), (-1.0, 0.0, 0.0), lambda x, y, w, h: x < 0.45 * w),
        ((0.0, 1.5, 1.2), (0.0, -1.0, 0.0), lambda x, y, w, h: y < 0.45 * h),
    ]:
        plant = pp.Plant.from_leaves([wall(center, normal)])
        gaps = pp.gap_fraction(plant, [[0.0, 0.0, 0.0]], rings=32, sectors=64)
        assert 0.0 < gaps.sky_view_factor[0] < 1.0
        path = gaps.save_photos(tmp_path / "p.png")
        img = np.asarray(Image.open(path).convert("L"), float)
        h, w = img.shape
        dark = np.argwhere(img < 40)  # the leaf: black (the axes' lines are grey or red)
        assert len(dark) > 100
        y, x = dark.mean(axis=0)
        assert check(x, y, w, h), (center, x / w, y / h)


@pytest.mark.parametrize("n", [2, 5, 16, 64])
def test_bands_weigh_rings_by_the_solid_angle_they_share_with_the_band(n):
    # A band's gap is the mean over its solid angle of the gap of the ring
    # each direction falls in: here by a fine grid, uniform in cos(theta)
    # (uniform in solid angle), each direction's ring from sin^2 theta.
    m = 8
    angle = np.degrees(np.arcsin(np.sqrt((np.arange(n) + 0.5) / n)))
    open_ = np.random.default_rng(n).random((2, n, m)) < np.linspace(0.1, 0.9, n)[:, None]
    up = np.tile([0.0, 0.0, 1.0], (2, 1))
    gaps = pp.GapFraction(
        angle_deg=angle,
        open=open_,
        above_horizon=np.ones_like(open_),
        normals=up,
        points=np.zeros((2, 3)),
    )
    got = gaps.bands()
    share = open_.mean(axis=2)
    for b in range(len(BANDS_DEG) - 1):
        lo, hi = np.cos(np.radians(BANDS_DEG[b : b + 2]))
        cos = hi + (lo - hi) * (np.arange(20000) + 0.5) / 20000
        ring = np.minimum((n * (1 - cos**2)).astype(int), n - 1)
        np.testing.assert_allclose(got[:, b], share[:, ring].mean(axis=1), atol=2e-4)
    assert np.isfinite(got).all()  # a ring wider than a band counts in it
    # One band over the hemisphere: the rings' gaps weighted by solid angle
    # (not by form factor: that mean is the sky view factor).
    cos_edges = np.sqrt(1 - np.arange(n + 1) / n)
    whole = share @ (cos_edges[:-1] - cos_edges[1:])
    np.testing.assert_allclose(gaps.bands([0, 90])[:, 0], whole, atol=1e-12)
    with pytest.raises(pp.ParameterError, match="edges_deg"):
        gaps.bands([30, 10])
    with pytest.raises(pp.ParameterError, match="edges_deg"):
        gaps.bands("x")


def test_gap_fraction_reports_progress_and_tables_each_points_values():
    plant = pp.tree("paper", seed=1).level(3)
    calls = []

    def progress(message, done=None):
        calls.append((message, done))

    points = [[1.0, 0.0, 0.05], [0.5, 0.5, 0.05], [-1.0, 0.0, 0.5]]
    normals = [[0, 0, 1], [0, 0, 1], [1, 0, 0]]
    g = pp.gap_fraction(plant, points, normals, rings=16, sectors=32, progress=progress)
    assert calls[0] == ("gaps seen from 3 point(s)", None)
    shares = [d for _, d in calls if d is not None]
    assert shares and shares[-1] == 1.0 and shares == sorted(shares)
    # The table's per-point columns: the sky view factor, and the effective
    # LAI of the points looking up (the third looks east: empty).
    each = g.to_dataframe().groupby("point").first()
    np.testing.assert_allclose(each["sky_view_factor"], g.sky_view_factor)
    up = pp.gap_fraction(plant, points[:2], rings=16, sectors=32)
    np.testing.assert_allclose(each["effective_lai"].iloc[:2], up.effective_lai())
    assert np.isnan(each["effective_lai"].iloc[2])
    with pytest.raises(pp.ParameterError, match="max_angle_deg"):
        g.to_dataframe(lai_max_angle_deg=95.0)


def test_gaps_default_point_stands_clear_of_a_leafless_trunk(tmp_path, capsys):
    # A leafless plant's crown is its wood's axes: a quarter of its width
    # from the centre is inside the trunk, so the point moves east clear of it.
    grammar = tmp_path / "bare.lsys"
    grammar.write_text("depth: 0\nangle: 30\nradius: 0.3\nradius_ratio: 1\naxiom: F\n")
    out = tmp_path / "gaps.csv"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["gaps", "--grammar", str(grammar), "--rings", "16", "--sectors", "32",
                     "-o", str(out)]) == 0  # fmt: skip
    df = pd.read_csv(out)
    x = df["x_m"].iloc[0]
    assert 0.33 <= x <= 0.41 and (df["x_m"] == x).all()  # 3-11 cm off the bark
    # Beside a 1 m trunk the wood hides much of the western sky (from 5 cm
    # off, a third of the hemisphere's form factor or so), and at most the
    # near-zenith rays heading west (ring 0 reaches 10 deg from the zenith).
    assert 0.5 < df["sky_view_factor"].iloc[0] < 0.9
    assert df["gap_fraction"].iloc[0] >= 0.5


def test_a_view_cap_sees_the_tree_only_where_it_stands(tmp_path, capsys):
    # 4 m east of the paper tree a cap looking west sees its crown, one looking
    # east open sky: an LAI of exactly 0 (no ray there meets a leaf), and a
    # cap on the crown reads more than the whole view, whose sky past the
    # crown counts as gap.
    plant = pp.tree("paper", seed=1)
    gf = pp.gap_fraction(plant, [[4.0, 0.0, 0.05]], rings=32, sectors=64)
    whole = gf.effective_lai()[0]
    west = gf.effective_lai(view_cap=(270.0, 90.0))[0]
    east = gf.effective_lai(view_cap=(90.0, 90.0))[0]
    assert east == 0.0 and west > 3.0 * whole > 0.0
    # The sectors a cap keeps: 16 of 64 for 90 deg, centred on the azimuth.
    from polarplane.gaps import view_cap_sectors

    keep = view_cap_sectors(64, (270.0, 90.0))
    assert keep.sum() == 16
    compass = (90.0 - (np.arange(64) + 0.5) * 360.0 / 64) % 360.0
    assert np.all(np.abs(compass[keep] - 270.0) <= 45.0)
    for bad, message in (
        ((270.0, 0.0), "width in"),
        ((270.0, 400.0), "width in"),
        ((np.nan, 90.0), "finite azimuth"),
        ((270.0, 1.0), "holds no sector centre"),
        ("west", "must be"),
    ):
        with pytest.raises(ParameterError, match=message):
            gf.effective_lai(view_cap=bad)
    # The command: --view-cap, its LAI in the table and the CSV.
    out = tmp_path / "g.csv"
    argv = ["gaps", "--at", "4,0,0.05", "--rings", "32", "--sectors", "64", "--no-photo"]
    assert main([*argv, "--view-cap", "270,90", "-o", str(out)]) == 0
    assert "view cap 90° wide at azimuth 270°" in capsys.readouterr().out.replace("\n", " ")
    assert pd.read_csv(out)["effective_lai"].iloc[0] == pytest.approx(west, rel=1e-12)
    assert main([*argv, "--view-cap", "270", "-o", str(out)]) == 2
    assert "--view-cap: must be AZ,WIDTH" in capsys.readouterr().err
    # A cap reads the LAI, which a point not looking up has none of: refused,
    # not ignored.
    assert main([*argv, "--view-cap", "270,90", "--normal", "1,0,0", "-o", str(out)]) == 2
    assert "--view-cap: a view cap reads the effective LAI" in capsys.readouterr().err
    assert main([*argv, "--view-cap", "270,90", "--normal", "0.01,0,1", "-o", str(out)]) == 0
