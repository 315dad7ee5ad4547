"""``make build`` rebuilds the compiled module whenever what it is built from changes."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    "changed",
    [
        "Cargo.lock",
        "Cargo.toml",
        "crates/polarplane-py/Cargo.toml",
        "crates/polarplane-core/src/lib.rs",
    ],
)
def test_build_follows_its_inputs(changed):
    # Only meaningful from a built tree: there make has nothing to run, so a
    # rebuild listed below comes from FILE alone.
    if subprocess.run(["make", "-q", ".venv/.built"], cwd=ROOT, check=False).returncode != 0:
        pytest.skip("the module is not built or out of date: make build first")
    # make -n -W FILE: what make would run were FILE just changed (nothing runs).
    run = subprocess.run(
        ["make", "-n", "-W", changed, ".venv/.built"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    assert "maturin develop" in run.stdout, run.stdout
