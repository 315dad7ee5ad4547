"""Speed of the visibility methods (issue 5), against Embree on the same rays.

Part 1, the paper's experiment: the "paper" preset (~3300 leaves), 14 hours,
n = 32, m = 64. Times ``pp.illuminate`` for every method, in the paper's scope
(front faces, leaves occlude, no ground) and in full (both faces, branches
occlude, ground vertices, shadow rays), table build included; the heuristics'
own kernels; and Embree (embreex) casting the same sector-centre rays (one per
sector of every leaf's front polar plane) against the same leaves.

Part 2, scale: the same for 1k to 100k leaves (levels of detail of the "big"
preset and the "paper" preset), each size in its own process so its peak
memory is its own.

Run: ``.venv/bin/python bench/bench_illuminate.py`` (``--quick`` skips 100k).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from typing import Any

import numpy as np

import polarplane as pp
from common import best_of, report
from polarplane import _core

SITE = pp.Site(39.28583, -0.26917)
HOURS = list(range(6, 20))


def tangent_frames(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The core's tangent frames (Duff et al. 2017), vectorised: (t, b) with t x b = n."""
    x, y, z = n[:, 0], n[:, 1], n[:, 2]
    sign = np.copysign(1.0, z)
    a = -1.0 / (sign + z)
    b = x * y * a
    t = np.stack([1.0 + sign * x * x * a, sign * b, -sign * x], axis=1)
    bt = np.stack([b, sign + y * y * a, -y], axis=1)
    return t, bt


def sector_rays(plant: pp.Plant, rings: int, sectors: int) -> tuple[np.ndarray, np.ndarray]:
    """Origins and directions of every leaf's front sector-centre rays (float32)."""
    local = pp.PolarPlane(rings, sectors).sector_directions  # (S, 3)
    n = plant.leaf_normals
    t, b = tangent_frames(n)
    d = (
        local[None, :, 0:1] * t[:, None]
        + local[None, :, 1:2] * b[:, None]
        + local[None, :, 2:3] * n[:, None]
    )
    o = np.repeat(plant.leaf_centers + 1e-5 * n, len(local), axis=0)
    return o.astype(np.float32), d.reshape(-1, 3).astype(np.float32)


def embree_seconds(plant: pp.Plant, rings: int, sectors: int) -> dict[str, float] | None:
    """Build and query times of Embree's OCCLUDED test on the sector-centre rays."""
    try:
        from embreex import rtcore_scene as rtcs
        from embreex.mesh_construction import TriangleMesh
    except ImportError:
        return None
    q = plant.leaf_vertices
    tris = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]]).astype(np.float32)
    o, d = sector_rays(plant, rings, sectors)
    t0 = time.perf_counter()
    es = rtcs.EmbreeScene()
    TriangleMesh(es, tris)
    es.run(np.zeros((1, 3), np.float32), np.array([[0, 0, 1]], np.float32), query="OCCLUDED")
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    es.run(o, d, query="OCCLUDED")
    return {"build": build, "query": time.perf_counter() - t0, "rays": float(len(o))}


def one_size(preset: str, level: int, quick: bool) -> dict[str, Any]:
    """Times at one tree size (run in a child process)."""
    import resource

    plant = pp.tree(preset, seed=1).level(level) if level else pp.tree(preset, seed=1)
    scene = pp.Scene(SITE, plant, 175, HOURS)
    _ = scene.skies, scene.open_ground_xyz
    row: dict[str, Any] = {"preset": preset, "level": level, "leaves": len(plant)}

    def paper_scope() -> pp.Illumination:
        scene._tables.clear()  # the table is part of the cost
        return pp.illuminate(scene, "polar_plane", branches=False, back_faces=False, ground=False)

    reps = 1 if len(plant) > 20000 else 3
    row["polar_plane_paper_scope_s"] = best_of(paper_scope, repeat=reps, warmup=0)
    light = paper_scope()
    row["stages_paper_scope"] = light.seconds
    row["mean_occluded"] = float(1 - light.sky_view_factor.mean())
    t0 = time.perf_counter()
    full = pp.illuminate(scene, "polar_plane")
    row["polar_plane_full_s"] = time.perf_counter() - t0
    row["stages_full"] = full.seconds
    # Peak memory of our runs, before the Embree rays (L * n * m of them) exist.
    row["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    emb = embree_seconds(plant, 32, 64)
    if emb:
        row["embree_build_s"], row["embree_query_s"] = emb["build"], emb["query"]
        row["embree_rays"] = emb["rays"]
    return row


def heuristics_row() -> list[list[Any]]:
    plant = pp.tree("paper", seed=1)
    scene = pp.Scene(SITE, plant, 175, HOURS)
    c, n, a = plant.leaf_centers, plant.leaf_normals, plant.leaf_areas
    suns = np.ascontiguousarray(scene.sun_directions)
    centre = tuple(c.mean(axis=0))
    radius = float(np.linalg.norm(c - c.mean(axis=0), axis=1).max())
    kernels = {
        "v1": lambda: [_core.visibility_1(c, centre, radius, tuple(s), 0.1, 1.0) for s in suns],
        "v2": lambda: _core.visibility_2(c, n, a, 0.5, 0.5, 1.0),
        "v3": lambda: _core.visibility_3(c, n, a, suns, 0.5, 0.5, 1.0, 0.2),
    }
    target = {"v1": 0.02, "v2": 0.2, "v3": 0.2}
    rows = []
    for m, fn in kernels.items():
        k = best_of(fn, repeat=5)
        scene._tables.clear()
        full = best_of(
            lambda m=m: pp.illuminate(scene, m, back_faces=False, ground=False),
            repeat=3,
            warmup=1,
        )
        rows.append([m, len(plant), k, full, target[m]])
    return rows


def main() -> None:
    quick = "--quick" in sys.argv
    if len(sys.argv) > 2 and sys.argv[1] == "--child":
        print(json.dumps(one_size(sys.argv[2], int(sys.argv[3]), quick)))
        return
    sizes = [("shrub", 2), ("paper", 0), ("big", 3), ("big", 2), ("big", 0)]
    if quick:
        sizes = sizes[:-1]
    rows, records = [], []
    for preset, level in sizes:
        out = subprocess.run(
            [sys.executable, __file__, "--child", preset, str(level)],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        r = json.loads(out.strip().splitlines()[-1])
        records.append(r)
        emb = r.get("embree_build_s", float("nan")) + r.get("embree_query_s", float("nan"))
        rows.append(
            [
                r["leaves"],
                r["polar_plane_paper_scope_s"],
                r["stages_paper_scope"].get("masks", 0.0),
                r["stages_paper_scope"].get("table", 0.0),
                r["polar_plane_full_s"],
                emb,
                emb / r["polar_plane_paper_scope_s"],
                r["peak_rss_mb"],
            ]
        )
    leaves = np.array([r["leaves"] for r in records], float)
    secs = np.array([r["polar_plane_paper_scope_s"] for r in records], float)
    slope = float(np.polyfit(np.log(leaves), np.log(secs), 1)[0]) if len(leaves) > 1 else None
    report(
        "illuminate_scale",
        "polar_plane, 14 hours, n=32 m=64: paper scope (front faces, leaves) and full; "
        f"Embree on the same sector rays (cost ~ L^{slope:.2f})",
        [
            "leaves",
            "polar_plane [s]",
            "masks [s]",
            "table [s]",
            "full [s]",
            "Embree [s]",
            "Embree / ours",
            "peak RSS [MB]",
        ],
        rows,
        records=records,
        exponent=slope,
        targets={"paper_3k_s": 0.4, "big_100k_s": 30.0, "embree_ratio_3k": 5, "exponent": 1.3},
    )
    report(
        "illuminate_heuristics",
        "heuristics on the paper preset, 14 hours: kernel and full illuminate (front faces)",
        ["method", "leaves", "kernel [s]", "illuminate [s]", "target [s]"],
        heuristics_row(),
    )


if __name__ == "__main__":
    main()
