"""Shared helpers of the benchmarks: timing, a printed table, a JSON record.

Every benchmark script in bench/ is run by hand (``make bench``), never as a
timed test. Each prints a table and writes ``bench/results/<name>.json`` with
the machine, the version and the figures, so a closing note can cite them.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.markup import escape
from rich.table import Table

import polarplane as pp

RESULTS = Path(__file__).resolve().parent / "results"


def best_run(fn: Callable[[], Any], repeat: int = 5, warmup: int = 1) -> tuple[float, Any]:
    """The fastest of ``repeat`` wall-clock timings of ``fn()`` [s], after ``warmup``
    calls, and what that fastest call returned."""
    for _ in range(warmup):
        fn()
    best: tuple[float, Any] | None = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        t = time.perf_counter() - t0
        if best is None or t < best[0]:
            best = (t, out)
    if best is None:
        raise ValueError(f"repeat: must be >= 1, got {repeat}")
    return best


def best_of(fn: Callable[[], Any], repeat: int = 5, warmup: int = 1) -> float:
    """The fastest of ``repeat`` wall-clock timings of ``fn()`` [s], after ``warmup`` calls."""
    return best_run(fn, repeat, warmup)[0]


def child_json(script: str, *args: str, env: dict[str, str] | None = None) -> Any:
    """Runs ``script`` (a benchmark's own file) in a fresh Python process with
    ``args`` and returns the JSON object its last line of output prints (the
    benchmarks time each size in a child, so sizes share no caches)."""
    out = subprocess.run(
        [sys.executable, script, *args], check=True, capture_output=True, text=True, env=env
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def machine() -> dict[str, Any]:
    """What the figures were measured on."""
    return {
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "polarplane": pp.__version__,
    }


def report(name: str, title: str, columns: list[str], rows: list[list[Any]], **extra: Any) -> Path:
    """Prints ``rows`` as a table and writes them, with ``extra``, to results/<name>.json."""
    table = Table(title=escape(title))
    for col in columns:
        table.add_column(escape(col))
    for row in rows:
        table.add_row(*[f"{v:.4g}" if isinstance(v, float) else str(v) for v in row])
    Console().print(table)
    RESULTS.mkdir(exist_ok=True)
    path = RESULTS / f"{name}.json"
    record = {
        "name": name,
        "title": title,
        "machine": machine(),
        "columns": columns,
        "rows": rows,
        **extra,
    }
    path.write_text(json.dumps(record, indent=2, default=float))
    return path
