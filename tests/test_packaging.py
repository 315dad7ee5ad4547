"""The source distribution holds what a build from it needs, and no more.

``pip install`` of the sdist (outside the project) builds the Rust core and
installs the package; what it cannot find there, it cannot build or ship.
"""

from __future__ import annotations

import subprocess
import sys
import tarfile
from email.parser import Parser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MATURIN = Path(sys.executable).parent / "maturin"


@pytest.fixture(scope="module")
def sdist(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The sdist ``maturin sdist`` builds from the project (a few seconds)."""
    out = tmp_path_factory.mktemp("sdist")
    subprocess.run(
        [str(MATURIN), "sdist", "--out", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    (archive,) = out.glob("polarplane-*.tar.gz")
    return archive


def _sdist_members(archive: Path) -> set[str]:
    with tarfile.open(archive) as tar:
        names = tar.getnames()
    top = {n.split("/", 1)[0] for n in names}
    assert len(top) == 1, top
    return {n.split("/", 1)[1] for n in names if "/" in n}


def test_sdist_holds_the_build_and_the_licence(sdist):
    members = _sdist_members(sdist)
    needed = {
        "pyproject.toml",
        "Cargo.toml",
        "Cargo.lock",
        "README.md",
        "LICENSE",
        "crates/polarplane-core/Cargo.toml",
        "crates/polarplane-core/src/lib.rs",
        "crates/polarplane-py/Cargo.toml",
        "crates/polarplane-py/src/lib.rs",
        "python/polarplane/__init__.py",
        "python/polarplane/_core.pyi",
        "python/polarplane/py.typed",
        "python/polarplane/presets/paper.lsys",
        "python/polarplane/scenes/demo.toml",
        "python/polarplane/sky/data/cie1931_2deg_cmf.csv",
    }
    assert needed <= members, sorted(needed - members)
    # Every file of the package the repository tracks is in it.
    tracked = subprocess.run(
        ["git", "ls-files", "python", "crates"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert set(tracked) <= members, sorted(set(tracked) - members)
    folders = {"target", "out", ".venv", "bench", "__pycache__", ".mypy_cache", ".pytest_cache"}
    suffixes = (".so", ".pyd", ".pyc", ".npz")
    stray = sorted(m for m in members if folders & set(m.split("/")[:-1]) or m.endswith(suffixes))
    assert not stray, stray


def test_sdist_metadata_gives_the_licence_as_an_spdx_expression(sdist):
    """PEP 639 (core metadata 2.4): the licence as an SPDX expression in
    License-Expression, not the legacy free-text License field that
    ``license = {text = ...}`` wrote; every License-File it names is in the sdist."""
    with tarfile.open(sdist) as tar:
        (info,) = (
            m for m in tar.getmembers() if m.name.count("/") == 1 and m.name.endswith("/PKG-INFO")
        )
        fields = Parser().parsestr(tar.extractfile(info).read().decode())
    assert fields["Metadata-Version"] == "2.4"
    assert fields.get_all("License-Expression") == ["MIT"]
    assert fields.get_all("License") is None
    # The expression is the licence the text is.
    assert (ROOT / "LICENSE").read_text(encoding="utf-8").startswith("MIT License")
    files = fields.get_all("License-File")
    assert files == ["LICENSE"]
    assert set(files) <= _sdist_members(sdist)
