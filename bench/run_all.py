"""Runs every ``bench/bench_*.py`` in turn (``make bench``); ``run_all.py sky plant``
runs only those.

Each script prints its table and writes ``bench/results/<name>.json``. A script
that ends with ``sys.exit(status)`` or fails does not stop the others; the
summary at the end lists each script's status, time and result files, and the
exit status is non-zero if any failed.
"""

from __future__ import annotations

import runpy
import sys
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"


def run_script(script: Path) -> int:
    """Runs one script as ``__main__``; returns its exit status (1 if it raised)."""
    try:
        runpy.run_path(str(script), run_name="__main__")
    except SystemExit as done:
        code = done.code
        if code is None:
            return 0
        return code if isinstance(code, int) else 1
    except Exception:
        traceback.print_exc()
        return 1
    return 0


def main() -> int:
    sys.path.insert(0, str(HERE))
    only = set(sys.argv[1:])
    scripts = [
        s
        for s in sorted(HERE.glob("bench_*.py"))
        if not only or s.stem.removeprefix("bench_") in only
    ]
    summary = []
    for script in scripts:
        print(f"== {script.name}", flush=True)
        start = time.time()
        status = run_script(script)
        took = time.time() - start
        written = sorted(p.name for p in RESULTS.glob("*.json") if p.stat().st_mtime >= start)
        summary.append((script.name, status, took, written))
    print("\n== summary")
    for name, status, took, written in summary:
        state = "ok" if status == 0 else f"FAILED ({status})"
        files = ", ".join(written) if written else "no JSON written"
        print(f"{name:28s} {state:12s} {took:7.1f} s  {files}")
    return 1 if any(status for _, status, _, _ in summary) else 0


if __name__ == "__main__":
    sys.exit(main())
