"""The Rust versions the project states are the ones its locked crates need.

``Cargo.toml``'s ``rust-version`` (and the README's "Rust >= ...") is what a
``pip install`` needs; cargo refuses to compile a crate whose own
``rust-version`` is newer than the compiler. ``make lint`` and ``make test``
also compile the core's dev-dependencies (the bench crates ``bvh`` and
``nalgebra``), which may need a newer one; the README says which.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # the package depends on tomli on Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]


def _version(text: str) -> tuple[int, ...]:
    """ "1.85" as (1, 85, 0), so that it compares equal to "1.85.0"."""
    parts = [int(x) for x in text.split(".")]
    return tuple(parts + [0] * (3 - len(parts)))


def _needs() -> tuple[tuple[int, ...], tuple[int, ...]]:
    """The newest rust-version among the crates the wheel compiles, and among
    all the host's locked crates (with the dev-dependencies)."""
    host = re.search(
        r"^host: (\S+)$",
        subprocess.run(["rustc", "-vV"], capture_output=True, text=True, check=True).stdout,
        re.M,
    )
    assert host is not None
    command = "cargo metadata --format-version 1 --locked --filter-platform".split()
    run = subprocess.run(
        [*command, host.group(1)], cwd=ROOT, capture_output=True, text=True, check=True
    )
    meta = json.loads(run.stdout)
    msrv = {p["id"]: _version(p["rust_version"] or "0") for p in meta["packages"]}
    nodes = {n["id"]: n for n in meta["resolve"]["nodes"]}
    (binding,) = (p["id"] for p in meta["packages"] if p["name"] == "polarplane-py")
    # The crates the wheel compiles: normal and build dependencies, from the binding.
    built, todo = set(), [binding]
    while todo:
        pid = todo.pop()
        if pid in built:
            continue
        built.add(pid)
        for dep in nodes[pid]["deps"]:
            if any(k["kind"] in (None, "build") for k in dep["dep_kinds"]):
                todo.append(dep["pkg"])
    return max(msrv[p] for p in built), max(msrv.values())


def test_stated_rust_versions_are_what_the_locked_crates_need():
    build, everything = _needs()
    workspace = tomllib.loads((ROOT / "Cargo.toml").read_text(encoding="utf-8"))
    declared = _version(workspace["workspace"]["package"]["rust-version"])
    assert declared >= build, (declared, build)
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    install = re.search(r"building the Rust core \(Rust >= ([\d.]+)\)", readme)
    assert install is not None and _version(install.group(1)) == declared
    dev = re.search(r"`make test`[^.]*? needs? Rust >= ([\d.]+)", readme)
    assert dev is not None, "the README does not say which Rust `make test` needs"
    assert _version(dev.group(1)) >= everything, (dev.group(1), everything)
