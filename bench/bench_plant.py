"""Benchmark: growing the preset trees (derivation + 3D turtle), levels of detail, mesh export.

The "big" preset (about 100,000 leaves) must derive and interpret in under
10 s on the project's machine (issue 4). Run with ``make bench`` or
``python bench/bench_plant.py``; writes bench/results/plant.json.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import polarplane as pp
from common import best_of, report


def main() -> None:
    rows = []
    for name in pp.presets():
        text = pp.plant.preset_text(name)
        grow = best_of(lambda text=text: pp.Plant.from_lsystem(text, seed=1), repeat=3)
        plant = pp.tree(name, seed=1)
        lod = best_of(lambda plant=plant: plant.level(2), repeat=3)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            plant.save(Path(tmp) / "t.obj")
            save_obj = time.perf_counter() - t0
            t0 = time.perf_counter()
            pp.Plant.load(Path(tmp) / "t.obj")
            load_obj = time.perf_counter() - t0
        s = plant.stats()
        rows.append([name, s.leaves, s.branches, grow, lod, save_obj, load_obj])
    report(
        "plant",
        "Preset trees, seed 1: derivation + turtle (best of 3), level(2), OBJ save, load; in s",
        [
            "preset",
            "leaves",
            "branches",
            "grow (s)",
            "level(2) (s)",
            "save .obj (s)",
            "load .obj (s)",
        ],
        rows,
        requirement="big: grow < 10 s",
    )


if __name__ == "__main__":
    main()
