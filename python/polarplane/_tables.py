"""The spectral tables shipped in ``polarplane/sky/data`` (each file names its source)."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parent / "sky" / "data"


@cache
def read_table(name: str) -> np.ndarray:
    """A numeric CSV table (rows, columns) from ``sky/data``: '#' lines are its
    header comments, the first other line the column names."""
    lines = [ln for ln in (DATA / name).read_text().splitlines() if ln.strip()]
    rows = [ln for ln in lines if not ln.startswith("#")][1:]
    table = np.array([[float(v) for v in ln.split(",")] for ln in rows])
    table.setflags(write=False)
    return table
