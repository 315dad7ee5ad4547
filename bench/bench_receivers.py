"""Where the masks beat Embree and where they do not: cost per receiver by how
much of its sky ends up occluded, our mask walk against Embree's OCCLUDED
rays through the same 32 x 64 sector centres, one thread each.

For each tree size (the "big" preset at level 3, 13k leaves, and level 0,
103k) every leaf's front mask is computed once to sort the receivers into
classes of occluded share; then, per class, a random sample of up to 600 of
its receivers is timed both ways, alternately, best of 3. Run in a child
process per size with ``RAYON_NUM_THREADS=1`` (the core's thread pool is
sized when it is first used). The sample's receivers are scattered along the
tree, so both sides lose some of the locality a whole run has; the ratios,
measured side by side, are the figure to read (docs/visibility.md).
"""

from __future__ import annotations

import json
import os
import sys
import time
from typing import Any

import numpy as np

import polarplane as pp
from bench_illuminate import sector_rays
from common import child_json, report
from polarplane import _core

RINGS, SECTORS = 32, 64
#: Lower edges of the classes of occluded share (the last class ends at 1).
EDGES = (0.0, 0.5, 0.7, 0.8, 0.9, 0.95)
SAMPLE = 600


def one_size(level: int) -> dict[str, Any]:
    """Per class: receivers, our and Embree's microseconds per receiver."""
    from embreex import rtcore_scene as rtcs
    from embreex.mesh_construction import TriangleMesh

    plant = pp.tree("big", seed=1).level(level)
    n = len(plant)
    q = np.ascontiguousarray(plant.leaf_vertices)
    scene = _core.OcclusionScene(q, np.zeros((0, 9)), n)
    points, normals = plant.leaf_centers, plant.leaf_normals
    skip = np.arange(n, dtype=np.uint32)
    masks, _ = scene.masks(points, normals, skip, RINGS, SECTORS)
    occluded = np.unpackbits(masks.view(np.uint8), axis=1).sum(axis=1) / (RINGS * SECTORS)
    es = rtcs.EmbreeScene()
    TriangleMesh(es, np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]]).astype(np.float32))
    local = pp.PolarPlane(RINGS, SECTORS).sector_directions
    rng = np.random.default_rng(0)
    classes = []
    for lo, hi in zip(EDGES, (*EDGES[1:], 1.01), strict=True):
        members = np.flatnonzero((occluded >= lo) & (occluded < hi))
        if len(members) == 0:
            continue
        sub = np.sort(rng.choice(members, min(len(members), SAMPLE), replace=False))
        o, d = sector_rays(plant, sub, local)
        ours = embree = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            mine, _ = scene.masks(points[sub], normals[sub], skip[sub], RINGS, SECTORS)
            ours = min(ours, time.perf_counter() - t0)
            t0 = time.perf_counter()
            es.run(o, d, query="OCCLUDED")
            embree = min(embree, time.perf_counter() - t0)
        if not np.array_equal(mine, masks[sub]):
            raise RuntimeError("a receiver's mask depends on the others timed with it")
        classes.append(
            {
                "occluded_from": lo,
                "occluded_to": min(hi, 1.0),
                "receivers": len(members),
                "share": len(members) / n,
                "ours_us": 1e6 * ours / len(sub),
                "embree_us": 1e6 * embree / len(sub),
            }
        )
    return {
        "leaves": n,
        "level": level,
        "mean_occluded": float(occluded.mean()),
        "classes": classes,
    }


def main() -> None:
    if len(sys.argv) > 2 and sys.argv[1] == "--child":
        print(json.dumps(one_size(int(sys.argv[2]))))
        return
    try:
        import embreex  # noqa: F401
    except ImportError:
        print("embreex is not installed (pip install -e '.[bench]'): nothing to compare")
        return
    env = {**os.environ, "RAYON_NUM_THREADS": "1"}
    rows, records = [], []
    for level in (3, 0):
        r = child_json(__file__, "--child", str(level), env=env)
        records.append(r)
        ours_mean = sum(c["share"] * c["ours_us"] for c in r["classes"])
        embree_mean = sum(c["share"] * c["embree_us"] for c in r["classes"])
        for c in r["classes"]:
            rows.append(
                [
                    r["leaves"],
                    f"{c['occluded_from']:.2f}-{c['occluded_to']:.2f}",
                    f"{c['receivers']} ({c['share']:.0%})",
                    c["ours_us"],
                    c["embree_us"],
                    c["embree_us"] / c["ours_us"],
                ]
            )
        rows.append(
            [r["leaves"], "all (weighted)", "", ours_mean, embree_mean, embree_mean / ours_mean]
        )
    report(
        "receivers",
        "masks against Embree per receiver, by the share of its 32 x 64 sectors occluded "
        "(front faces, leaves occlude; one thread each; up to 600 receivers per class)",
        ["leaves", "occluded", "receivers", "ours [us]", "Embree [us]", "ratio"],
        rows,
        records=records,
    )


if __name__ == "__main__":
    main()
