"""The README's Python block runs as written (in a scratch folder)."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_the_readme_python_block_runs(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.DOTALL)
    assert blocks, "the README has no Python block"
    monkeypatch.chdir(tmp_path)  # it writes leaves.parquet and tree.obj
    names: dict[str, object] = {}
    exec(compile(blocks[0], str(README), "exec"), names)
    assert (tmp_path / "leaves.parquet").is_file() and (tmp_path / "tree.obj").is_file()
    light, plant = names["light"], names["plant"]
    assert light.sky_illuminance.shape == (len(plant), 14)
