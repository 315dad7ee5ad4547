"""The heuristics in an orchard against the exact method (docs/visibility.md, Orchards).

The default 3 x 3 orchard (``pp.orchard(rows=3, columns=3)``), Valencia, day
175, 7, 12 and 18 h, front faces, no ground: the mean and 95th percentile of
the per-leaf relative error of the front sky illuminance of v1, v2 and v3
against ``polar_plane`` at its defaults, and the total bias of the sky and of
sky plus sun. "v1, the block as one ball" is the same leaves as one plant
(``Plant.from_leaves`` without trees), which v1 takes as one crown. Then the
middle tree lit alone, and an east-west row of three trees (level 3, 16 x 32):
the share of its light (sky and sun, area-weighted) each tree loses to its
neighbours, by polar_plane and by v1. Writes docs/figures/orchard_heuristics.json.
Run: ``.venv/bin/python docs/scripts/orchard_heuristics.py`` (about 2 minutes).
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

import polarplane as pp
from polarplane.illuminate import relative_errors

SITE = pp.Site(39.28583, -0.26917)
OUT = Path(__file__).resolve().parents[1] / "figures" / "orchard_heuristics.json"


def lit(plant: pp.Plant, method: str, hours: list[int], **kw: object) -> pp.Illumination:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the heuristics on several trees say so
        return pp.illuminate(
            pp.Scene(SITE, plant, 175, hours), method, ground=False, back_faces=False, **kw
        )


def main() -> None:
    block = pp.orchard(rows=3, columns=3)
    hours = [7, 12, 18]
    ref = lit(block, "polar_plane", hours)
    one_ball = pp.Plant.from_leaves(block.leaf_vertices)
    rows = {}
    for name, plant, method in (
        ("v1, the block as one ball", one_ball, "v1"),
        ("v1, a ball per tree and its neighbours' chords", block, "v1"),
        ("v2", block, "v2"),
        ("v3", block, "v3"),
    ):
        r = lit(plant, method, hours)
        sky = relative_errors(r.sky_illuminance, ref.sky_illuminance)
        both = relative_errors(
            r.sky_illuminance + r.sun_illuminance, ref.sky_illuminance + ref.sun_illuminance
        )
        rows[name] = {
            "mean": sky["mean"],
            "p95": sky["p95"],
            "total_bias_sky": sky["total_bias"],
            "total_bias_sky_sun": both["total_bias"],
        }
        print(
            f"| {name} | {100 * sky['mean']:.1f} % | {100 * sky['p95']:.0f} % | "
            f"{100 * sky['total_bias']:+.1f} % | {100 * both['total_bias']:+.1f} % |"
        )
    middle = block.leaf_tree == 4
    alone = pp.Plant.from_leaves(block.leaf_vertices[middle])
    solo = relative_errors(
        lit(alone, "v1", hours).sky_illuminance, lit(alone, "polar_plane", hours).sky_illuminance
    )
    v1 = lit(block, "v1", hours)
    in_block = relative_errors(v1.sky_illuminance[middle], ref.sky_illuminance[middle])
    print(
        f"middle tree, v1: alone {100 * solo['mean']:.1f} %, in the block {100 * in_block['mean']:.1f} %"
    )

    row = pp.orchard(rows=1, columns=3, level=3)
    trees = [pp.Plant.from_leaves(row.leaf_vertices[row.leaf_tree == t]) for t in range(3)]
    lost: dict[str, dict[str, list[float]]] = {}
    for hour in (7, 12, 17):
        lost[str(hour)] = {}
        for method in ("polar_plane", "v1"):

            def energy(plant: pp.Plant, method: str = method, hour: int = hour) -> np.ndarray:
                r = lit(plant, method, [hour], rings=16, sectors=32)
                return (r.sky_illuminance + r.sun_illuminance)[:, 0] * plant.leaf_areas

            e = energy(row)
            lost[str(hour)][method] = [
                float(1 - e[row.leaf_tree == t].sum() / energy(trees[t]).sum()) for t in range(3)
            ]
        pairs = zip(lost[str(hour)]["polar_plane"], lost[str(hour)]["v1"], strict=True)
        print(
            f"| {hour} h | "
            + " | ".join(f"{100 * a:.1f} % / {100 * b:.1f} %" for a, b in pairs)
            + " |"
        )
    OUT.write_text(
        json.dumps(
            {
                "block": rows,
                "middle_tree_v1_mean": {"alone": solo["mean"], "in_block": in_block["mean"]},
                "row_lost_share": lost,
            },
            indent=2,
        )
    )
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
