"""An orchard block against one tree (docs/lsystem.md, "Several plants: orchards").

The paper preset in Valencia on day 175, 6-19 h, ``pp.illuminate`` at its
defaults (64 x 128, both faces, branches, the ground): one tree (seed 1), a
3 x 3 block 5 m apart (``pp.orchard(seed=1)``), and the block's middle tree
on its own where it stands (the same seed and turn). Per tree: leaves, the
leaf-area-weighted front sky view factor and daily light integral of both
faces [mol m^-2 d^-1] (``Illumination.tree_dataframe``), and the time of each
run [s].

Run: ``.venv/bin/python bench/bench_orchard.py`` (about 1.5 minutes).
"""

from __future__ import annotations

import time

import numpy as np

import polarplane as pp
from common import report

SITE = pp.Site(39.28583, -0.26917)
HOURS = list(range(6, 20))
ROWS = COLUMNS = 3
SPACING = 5.0
SEED = 1


def lit(plant: pp.Plant) -> tuple[float, pp.Illumination]:
    """Seconds of ``pp.illuminate`` at its defaults (the sky set up first), and the result."""
    scene = pp.Scene(SITE, plant, 175, HOURS)
    _ = scene.skies, scene.open_ground_xyz
    t0 = time.perf_counter()
    light = pp.illuminate(scene, reuse_masks=False)
    return time.perf_counter() - t0, light


def main() -> None:
    rows: list[list[object]] = []
    records: dict[str, object] = {}

    def add(name: str, plant: pp.Plant) -> None:
        seconds, light = lit(plant)
        trees = light.tree_dataframe()
        records[name] = {"seconds": seconds, "trees": trees.to_dict(orient="records")}
        for r in trees.itertuples():
            label = name if len(trees) == 1 else f"{name}, tree {r.tree}"
            rows.append(
                [
                    label,
                    r.leaves,
                    r.front_sky_view_factor,
                    r.dli_mol_m2_d,
                    r.open_dli_mol_m2_d,
                    seconds if r.tree == 0 else float("nan"),
                ]
            )

    add("one tree", pp.tree("paper", seed=SEED))
    block = pp.orchard("paper", ROWS, COLUMNS, SPACING, seed=SEED)
    add(f"{ROWS} x {COLUMNS} block at {SPACING:g} m", block)
    # The middle tree alone where it stands: its own leaves and branches, placed
    # and turned as in the block (the block's turns are drawn from its seed).
    middle = (ROWS // 2) * COLUMNS + COLUMNS // 2
    turn = np.random.default_rng(SEED).uniform(0.0, 360.0, ROWS * COLUMNS)[middle]
    alone = pp.tree("paper", seed=SEED + middle).placed((0.0, 0.0, 0.0), float(turn))
    add("middle tree alone", alone)
    report(
        "orchard",
        "paper preset, Valencia, day 175, 6-19 h, illuminate at its defaults (both "
        "faces, branches, ground): per tree, leaf-area weighted",
        ["plant", "leaves", "front SVF", "DLI [mol/m2/d]", "open DLI", "illuminate [s]"],
        rows,
        records=records,
    )


if __name__ == "__main__":
    main()
