"""The README's and the docs' snippets run as written (in a scratch folder),
and every command line they show is one the parser accepts."""

import re
import shlex
from pathlib import Path

import numpy as np
import pytest

from polarplane.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = [README, *sorted((ROOT / "docs").glob("*.md"))]


def _python_blocks(page: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", page.read_text(encoding="utf-8"), re.DOTALL)


def test_the_readme_python_block_runs(tmp_path, monkeypatch):
    blocks = _python_blocks(README)
    assert blocks, "the README has no Python block"
    monkeypatch.chdir(tmp_path)  # it writes leaves.parquet and tree.obj
    names: dict[str, object] = {}
    exec(compile(blocks[0], str(README), "exec"), names)
    assert (tmp_path / "leaves.parquet").is_file() and (tmp_path / "tree.obj").is_file()
    light, plant = names["light"], names["plant"]
    assert light.sky_illuminance.shape == (len(plant), 14)


def test_the_sky_page_python_block_runs():
    page = ROOT / "docs" / "sky.md"
    names: dict[str, object] = {}
    exec(compile(_python_blocks(page)[0], str(page), "exec"), names)
    assert names["cal"].sun_normal_illuminance > 0


def test_the_lsystem_page_python_block_runs(tmp_path, monkeypatch):
    # It reads "my.lsys": the page's own example grammar.
    page = ROOT / "docs" / "lsystem.md"
    text = page.read_text(encoding="utf-8")
    grammar = re.search(r"```\n(# A small tree\..*?)```", text, re.DOTALL)
    assert grammar is not None
    (tmp_path / "my.lsys").write_text(grammar.group(1), encoding="utf-8")
    monkeypatch.chdir(tmp_path)  # it writes tree.obj
    names: dict[str, object] = {}
    exec(compile(_python_blocks(page)[0], str(page), "exec"), names)
    assert (tmp_path / "tree.obj").is_file()


def test_the_raycast_page_python_block_runs():
    # Its comments say what comes out: the sky view factor under the unit square
    # near 1 - 0.5541264 (analytic), the closest hit 1 m up on the leaf (kind 0).
    page = ROOT / "docs" / "raycast.md"
    names: dict[str, object] = {}
    exec(compile(_python_blocks(page)[0], str(page), "exec"), names)
    svf, hits = names["svf"], names["hits"]
    assert svf[0] == pytest.approx(1 - 0.5541264, abs=0.01)
    assert hits.t[0] == pytest.approx(1.0) and hits.kind[0] == 0


def test_the_gaps_page_python_block_runs(tmp_path, monkeypatch):
    page = ROOT / "docs" / "gaps.md"
    monkeypatch.chdir(tmp_path)  # it writes gaps.png
    names: dict[str, object] = {}
    exec(compile(_python_blocks(page)[0], str(page), "exec"), names)
    assert (tmp_path / "gaps.png").is_file()
    gaps = names["gaps"]
    assert gaps.gap.shape == (2, 64) and gaps.open.shape == (2, 64, 128)


def test_the_illumination_page_python_block_runs(tmp_path, monkeypatch):
    page = ROOT / "docs" / "illumination.md"
    monkeypatch.chdir(tmp_path)  # it writes leaves.parquet, leaves.csv and ground.csv
    names: dict[str, object] = {}
    exec(compile(_python_blocks(page)[0], str(page), "exec"), names)
    light, plant = names["light"], names["plant"]
    assert light.sky_illuminance.shape == (len(plant), 14)
    assert (tmp_path / "leaves.parquet").is_file() and (tmp_path / "leaves.csv").is_file()
    # table="ground_daily": one row per ground vertex, with its share of open ground's DLI
    header = (tmp_path / "ground.csv").read_text(encoding="utf-8").splitlines()[0]
    assert "open_share" in header.split(",")
    # "What the files keep": the CSV and its attrs read back as the Parquet file's.
    import pandas as pd

    (recipe,) = [b for b in _python_blocks(page) if "df.attrs = " in b]
    exec(compile(recipe, str(page), "exec"), names)
    df, parquet = names["df"], pd.read_parquet(tmp_path / "leaves.parquet")
    assert df.attrs == parquet.attrs and df.attrs["method"] == "polar_plane"
    assert list(df) == list(parquet) and len(df) == len(parquet)


def test_the_render_page_python_block_runs(tmp_path, monkeypatch):
    # As written it renders 14 frames of 1024 x 768 (about 40 s); here its
    # camera is made 160 x 120, every call else as on the page.
    import polarplane as pp

    real_camera = pp.Camera

    def small_camera(*args, **kwargs):
        kwargs.update(width=160, height=120)
        return real_camera(*args, **kwargs)

    monkeypatch.setattr(pp, "Camera", small_camera)
    page = ROOT / "docs" / "render.md"
    monkeypatch.chdir(tmp_path)  # it writes hour_0.png .. hour_13.png
    names: dict[str, object] = {}
    exec(compile(_python_blocks(page)[0], str(page), "exec"), names)
    written = sorted(tmp_path.glob("hour_*.png"))
    assert len(written) == 14
    from PIL import Image

    with Image.open(tmp_path / "hour_6.png") as im:
        assert im.size == (160, 120)
        # noon, one exposure for the day: a lit frame, neither black nor white
        pixels = np.asarray(im.convert("L"), dtype=float)
    assert 40 < pixels.mean() < 230


def _command_lines() -> list[tuple[str, str]]:
    """Every ``polarplane ...`` line of a code block (fenced or indented) of
    the README and the docs, without its comment."""
    found = []
    for page in PAGES:
        fenced = False
        for line in page.read_text(encoding="utf-8").splitlines():
            if line.startswith("```"):
                fenced = not fenced
                continue
            code = line.strip() if fenced or line.startswith("    ") else ""
            if code.startswith("polarplane ") and ": error:" not in code:
                found.append((f"{page.name}: {code}", code.split("  #")[0].strip()))
    return found


COMMAND_LINES = _command_lines()


def test_the_docs_show_command_lines():
    assert len(COMMAND_LINES) > 15


@pytest.mark.parametrize("line", [c for _, c in COMMAND_LINES], ids=[i for i, _ in COMMAND_LINES])
def test_every_documented_command_line_parses(line):
    args, extra = build_parser().parse_known_args(shlex.split(line)[1:])
    assert not extra, f"unknown arguments {extra}"
    assert args.command is not None
