"""CSV tables with what made them (docs/illumination.md, "What the files keep").

A table's ``DataFrame.attrs`` (the method, site, day, hours, sky, ground,
plant and version), which Parquet keeps in its file's metadata, go to a JSON
file beside the CSV named after it: ``leaves.csv`` gets ``leaves.csv.json``,
``season.csv.gz`` gets ``season.csv.gz.json`` (plain JSON, not compressed).
The CSV itself stays the plain table ``pandas.read_csv`` reads; both back::

    df = pandas.read_csv(path)
    df.attrs = json.loads(pathlib.Path(f"{path}.json").read_text(encoding="utf-8"))
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["metadata_path", "write_csv"]


def metadata_path(path: str | Path) -> Path:
    """The JSON file beside the CSV ``path`` that holds its table's ``attrs``."""
    p = Path(path)
    return p.with_name(p.name + ".json")


def _plain(value: Any) -> Any:
    """numpy's numbers and arrays as JSON's (Python's) numbers and lists."""
    if isinstance(value, np.generic | np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def write_csv(df: Any, path: str | Path) -> Path:
    """Writes ``df`` as CSV to ``path`` (without its index; compressed as
    pandas infers from the name) and its ``attrs`` to :func:`metadata_path`
    of it; returns ``path``. The folders must exist."""
    p = Path(path)
    df.to_csv(p, index=False)
    text = json.dumps(df.attrs, indent=2, default=_plain)
    metadata_path(p).write_text(text + "\n", encoding="utf-8")
    return p
