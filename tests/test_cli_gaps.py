"""``polarplane gaps``: virtual hemispherical photographs, end to end."""

import numpy as np
import pandas as pd
import pytest
from PIL import Image

import polarplane as pp
from polarplane.cli import main
from polarplane.commands.gaps import BANDS_DEG, band_gaps, draw_photos


def test_gaps_writes_the_table_and_the_photographs(tmp_path, capsys):
    out = tmp_path / "g" / "gaps.csv"
    argv = ["gaps", "--preset", "paper", "--level", "3", "--rings", "16", "--sectors", "32"]
    code = main([*argv, "--at", "1,0,0.05", "--at=-3,0.5,1", "-o", str(out)])
    assert code == 0
    df = pd.read_csv(out)
    assert list(df.columns) == [
        "point", "x_m", "y_m", "z_m", "ring", "zenith_deg", "gap_fraction"
    ]  # fmt: skip
    assert len(df) == 2 * 16
    want = pp.gap_fraction(
        pp.tree("paper", seed=1).level(3), [[1, 0, 0.05], [-3, 0.5, 1]], rings=16, sectors=32
    )
    np.testing.assert_allclose(df["gap_fraction"].to_numpy().reshape(2, 16), want.gap)
    np.testing.assert_allclose(df["zenith_deg"][:16], want.zenith_deg)
    assert (tmp_path / "g" / "gaps.png").is_file()
    printed = capsys.readouterr().out
    assert f"{want.sky_view_factor[0]:.3f}" in printed and "75-90" in printed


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
    ],
)
def test_gaps_refuses_bad_options(tmp_path, capsys, argv, says):
    extra = [] if "-o" in argv else ["-o", str(tmp_path / "x.csv")]
    code = main(["gaps", "--preset", "paper", *argv, *extra])
    assert code == 2
    assert says in capsys.readouterr().err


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
        path = draw_photos(gaps, np.zeros((1, 3)), tmp_path / "p.png", np.array([0.0, 0.0, 1.0]))
        img = np.asarray(Image.open(path).convert("L"), float)
        h, w = img.shape
        dark = np.argwhere(img < 40)  # the leaf: black (the axes' lines are grey or red)
        assert len(dark) > 100
        y, x = dark.mean(axis=0)
        assert check(x, y, w, h), (center, x / w, y / h)


def test_band_gaps_weigh_rings_by_solid_angle():
    n, m = 16, 8
    zen = np.degrees(np.arcsin(np.sqrt((np.arange(n) + 0.5) / n)))
    open_ = np.random.default_rng(3).random((2, n, m)) < np.linspace(0.1, 0.9, n)[:, None]
    got = band_gaps(pp.GapFraction(zenith_deg=zen, open=open_))
    # Each ring's solid angle over 2 pi: cos of its inner edge minus its outer.
    edges = np.radians(np.degrees(np.arcsin(np.sqrt(np.arange(n + 1) / n))))
    solid = np.cos(edges[:-1]) - np.cos(edges[1:])
    share = open_.mean(axis=2)
    several = 0
    for b in range(len(BANDS_DEG) - 1):
        inside = (zen >= BANDS_DEG[b]) & (zen < BANDS_DEG[b + 1])
        w = solid[inside]
        np.testing.assert_allclose(got[:, b], share[:, inside] @ w / w.sum())
        if inside.sum() > 1:
            several += 1
            assert not np.allclose(got[:, b], share[:, inside].mean(axis=1))  # not unweighted
    assert several >= 3
