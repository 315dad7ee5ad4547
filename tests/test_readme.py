"""The README's and the docs' Python snippets run as written (in a scratch folder)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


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
