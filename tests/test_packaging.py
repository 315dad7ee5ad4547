"""The source distribution holds what a build from it needs, and no more.

``pip install`` of the sdist (outside the project) builds the Rust core and
installs the package; what it cannot find there, it cannot build or ship.
It runs in a git checkout and in a source tree without .git (an unpacked
archive): there the repository's files are those the root .gitignore does
not ignore, which a test in a checkout compares with git's own lists.
"""

from __future__ import annotations

import fnmatch
import subprocess
import sys
import tarfile
from email.parser import Parser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MATURIN = Path(sys.executable).parent / "maturin"
# A git checkout (a worktree's .git is a file), or a source tree without one
# (an unpacked archive), where the repository's files are found by walking.
GIT = (ROOT / ".git").exists()


def _git_files(*folders: str, untracked: bool = False) -> set[str]:
    """The files under ``folders`` git tracks (and, with ``untracked``, those it
    would add: not ignored), that exist."""
    extra = ["--others", "--exclude-standard"] if untracked else []
    listed = subprocess.run(
        ["git", "ls-files", "--cached", *extra, "-z", "--", *folders],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split("\0")
    return {f for f in listed if f and (ROOT / f).is_file()}


def _gitignore_rules() -> list[tuple[bool, str, bool, bool]]:
    """The root .gitignore's patterns as (negated, glob, directories only, anchored)."""
    rules = []
    for line in (ROOT / ".gitignore").read_text(encoding="utf-8").splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        negated = line.startswith("!")
        pattern = line[negated:]
        dir_only = pattern.endswith("/")
        pattern = pattern.rstrip("/")
        anchored = "/" in pattern  # git: a slash but at the end ties it to the root
        rules.append((negated, pattern.lstrip("/"), dir_only, anchored))
    return rules


def _ignored(path: str, rules: list[tuple[bool, str, bool, bool]]) -> bool:
    """Whether git ignores ``path`` (relative, a file) by ``rules``: a pattern
    matches the file or any folder above it, the last matching rule decides."""
    parts = path.split("/")
    ignored = False
    for negated, pattern, dir_only, anchored in rules:
        # The folders above the file, and the file itself unless the rule is for folders.
        prefixes = ["/".join(parts[:i]) for i in range(1, len(parts) + (not dir_only))]
        names = prefixes if anchored else [p.rsplit("/", 1)[-1] for p in prefixes]
        if any(_glob_match(n, pattern) for n in names):
            ignored = not negated
    return ignored


def _glob_match(path: str, pattern: str) -> bool:
    """git's glob: ``*`` and ``?`` do not cross a ``/`` (fnmatch's do)."""
    names, globs = path.split("/"), pattern.split("/")
    return len(names) == len(globs) and all(map(fnmatch.fnmatchcase, names, globs))


def _walked_files(*folders: str) -> set[str]:
    """The files under ``folders`` that git would track, found without git:
    every file the root .gitignore does not ignore (the only .gitignore)."""
    rules = _gitignore_rules()
    found = set()
    for folder in folders:
        for path in (ROOT / folder).rglob("*"):
            rel = path.relative_to(ROOT).as_posix()
            assert path.name != ".gitignore", f"{rel}: a nested .gitignore, which this ignores"
            if path.is_file() and not _ignored(rel, rules):
                found.add(rel)
    return found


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
    # Every file of the package the repository holds is in it.
    tracked = _git_files("python", "crates") if GIT else _walked_files("python", "crates")
    assert tracked <= members, sorted(tracked - members)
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


@pytest.mark.skipif(not GIT, reason="no .git here (a source archive): no git to compare with")
def test_the_walk_without_git_finds_what_git_would_list():
    """The sdist test's fallback for a tree without .git, against git's own
    verdicts: the files it tracks or would add, and which paths it ignores
    (build output and caches that need not exist here)."""
    assert _walked_files("python", "crates") == _git_files("python", "crates", untracked=True)
    probes = [
        "python/polarplane/__pycache__/sun.cpython-311.pyc",
        "python/polarplane/_core.abi3.so",
        "python/polarplane/_core.pyd",
        "python/polarplane.egg-info/PKG-INFO",
        "python/.mypy_cache/3.11/x.json",
        "crates/polarplane-core/src/lib.rs",
        "crates/polarplane-py/target/release/x",
        "target/release/x",
        "bench/results/light.json",
        "bench/results/.keep",
        "bench/results/sub/x.npz",
        "out/leaves.csv",
        "python/out/x.py",
    ]
    ignored = subprocess.run(
        ["git", "check-ignore", "--no-index", "--stdin"],
        cwd=ROOT,
        input="\n".join(probes) + "\n",
        capture_output=True,
        text=True,
        check=False,  # 1: none ignored
    ).stdout.split()
    rules = _gitignore_rules()
    assert {p for p in probes if _ignored(p, rules)} == set(ignored)
