"""Speed of the visibility methods (issue 5), against Embree on the same rays.

Part 1, the paper's experiment: the "paper" preset (~3300 leaves), 14 hours,
n = 32, m = 64. Times ``pp.illuminate`` for every method, in the paper's scope
(front faces, leaves occlude, no ground) and in full (both faces, branches
occlude, ground vertices, shadow rays), table build included; the heuristics'
own kernels, and their illuminate in the paper's scope at 32 x 64; and Embree
(embreex) casting the same rays as the masks test against the same leaves:
one per sector centre, at the paper's 32 x 64 (issue 5's speed settings) and
at illuminate's default 64 x 128, on every core as ours runs (one thread per
core, each a share of the rays; the ratios are against this), and from one
thread. Above 4000 leaves Embree times a random subset of 4000 receivers and
is scaled. Best of 5 runs (and passes) up to 4000 leaves, of 3 up to 20000,
one above.

Part 2, scale: the same for 1k to 100k leaves (levels of detail of the "big"
preset and the "paper" preset), each size in its own process so its peak
memory is its own.

Run: ``.venv/bin/python bench/bench_illuminate.py`` (``--quick`` skips 100k).
"""

from __future__ import annotations

import json
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from itertools import pairwise
from typing import Any

import numpy as np

import polarplane as pp
from common import best_of, best_run, child_json, report
from polarplane import _core
from polarplane.illuminate import DEFAULT_MASK_SAMPLES, DEFAULT_RINGS, DEFAULT_SECTORS

SITE = pp.Site(39.28583, -0.26917)
#: The planes timed: the paper's (32 x 64, one ray per sector; issue 5's speed
#: settings) and illuminate's defaults.
CONFIGS = {
    "paper": (32, 64, 1),
    "default": (DEFAULT_RINGS, DEFAULT_SECTORS, DEFAULT_MASK_SAMPLES),
}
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


def sector_rays(
    plant: pp.Plant, leaves: np.ndarray, local: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Origins and directions (float32) of the front sector-centre rays of ``leaves``
    (indices), for the local directions ``local`` (S, 3) of a polar plane."""
    n = plant.leaf_normals[leaves]
    t, b = tangent_frames(n)
    d = (
        local[None, :, 0:1] * t[:, None]
        + local[None, :, 1:2] * b[:, None]
        + local[None, :, 2:3] * n[:, None]
    )
    o = np.repeat(plant.leaf_centers[leaves] + 1e-5 * n, len(local), axis=0)
    return o.astype(np.float32), d.reshape(-1, 3).astype(np.float32)


#: The full run (both faces, branches, ground) is timed up to this many leaves
#: (above, it takes several minutes and is not one of issue 5's targets).
FULL_MAX_LEAVES = 30000

#: Receivers whose rays Embree casts at most; above, a random subset (the
#: per-ray cost does not depend on which receivers cast) is timed and scaled.
EMBREE_RECEIVERS = 4000
#: Rays per Embree query call (bounds the float32 ray arrays' memory).
EMBREE_CHUNK_RAYS = 4_000_000


def embree_seconds(
    plant: pp.Plant, rings: int, sectors: int, samples: int = 1, repeat: int = 1
) -> dict[str, float] | None:
    """Build and query times of Embree's OCCLUDED test on the same rays as the
    masks: one per sub-sector centre of a (samples n) x (samples m) plane (the
    sector centres for samples = 1), from every leaf's front; the query time
    is the fastest of ``repeat`` passes over the rays (as ours is the fastest
    of as many runs). A pass casts on every core, as ours does: embreex's
    ``run`` releases the GIL, so each of ``os.cpu_count()`` threads casts a
    contiguous share of the rays; ``query_one_thread`` is the same rays from
    one thread (one ``run`` call casts serially)."""
    try:
        from embreex import rtcore_scene as rtcs
        from embreex.mesh_construction import TriangleMesh
    except ImportError:
        return None
    q = plant.leaf_vertices
    tris = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]]).astype(np.float32)
    local = pp.PolarPlane(samples * rings, samples * sectors).sector_directions
    t0 = time.perf_counter()
    es = rtcs.EmbreeScene()
    TriangleMesh(es, tris)
    es.run(np.zeros((1, 3), np.float32), np.array([[0, 0, 1]], np.float32), query="OCCLUDED")
    build = time.perf_counter() - t0
    nl = len(plant)
    idx = np.arange(nl)
    if nl > EMBREE_RECEIVERS:
        idx = np.sort(np.random.default_rng(0).choice(nl, EMBREE_RECEIVERS, replace=False))
    per_call = max(1, EMBREE_CHUNK_RAYS // len(local))
    threads = os.cpu_count() or 1

    def cast(o: np.ndarray, d: np.ndarray) -> np.ndarray:
        return np.asarray(es.run(o, d, query="OCCLUDED"))

    # Per pass: seconds from one thread, and from `threads` threads.
    serial_s: list[float] = []
    threaded_s: list[float] = []
    with ThreadPoolExecutor(threads) as pool:
        for _ in range(repeat):
            one = every = 0.0
            for start in range(0, len(idx), per_call):
                o, d = sector_rays(plant, idx[start : start + per_call], local)
                t0 = time.perf_counter()
                serial = cast(o, d)
                one += time.perf_counter() - t0
                cuts = [int(c) for c in np.linspace(0, len(o), threads + 1)]
                shares = [(o[a:b], d[a:b]) for a, b in pairwise(cuts)]
                t0 = time.perf_counter()
                parts = list(pool.map(lambda od: cast(*od), shares))
                every += time.perf_counter() - t0
                if not np.array_equal(np.concatenate(parts), serial):
                    raise RuntimeError("Embree's threaded pass differs from its serial pass")
            serial_s.append(one)
            threaded_s.append(every)
    scale = nl / len(idx)
    return {
        "build": build,
        "query": min(threaded_s) * scale,
        "query_one_thread": min(serial_s) * scale,
        "threads": float(threads),
        "rays": float(nl * len(local)),
        "timed_receivers": float(len(idx)),
    }


def paper_scope(
    scene: pp.Scene, method: str, rings: int, sectors: int, mask_samples: int
) -> pp.Illumination:
    """``method`` in the paper's scope (front faces, leaves occlude, no
    ground), the orientation table rebuilt (it is part of the cost)."""
    scene._tables.clear()
    return pp.illuminate(
        scene,
        method,
        rings=rings,
        sectors=sectors,
        mask_samples=mask_samples,
        branches=False,
        back_faces=False,
        ground=False,
        reuse_masks=False,  # every run computes its masks (they are what is timed)
    )


def one_size(preset: str, level: int, quick: bool) -> dict[str, Any]:
    """Times at one tree size (run in a child process)."""
    import resource

    plant = pp.tree(preset, seed=1).level(level) if level else pp.tree(preset, seed=1)
    row: dict[str, Any] = {"preset": preset, "level": level, "leaves": len(plant)}
    reps = 1 if len(plant) > 20000 else 3 if len(plant) > 4000 else 5

    def sky_setup() -> pp.Scene:
        """A fresh scene's suns, calibrated skies and open ground: shared by
        every method, so timed apart from them (the same for every size)."""
        s = pp.Scene(SITE, plant, 175, HOURS)
        _ = s.skies, s.open_ground_xyz
        return s

    row["sky_setup_s"], scene = best_run(sky_setup, repeat=reps)
    for key, (n, m, k) in CONFIGS.items():
        # The stages are those of the fastest run.
        row[f"polar_plane_paper_scope_{key}_s"], light = best_run(
            lambda n=n, m=m, k=k: paper_scope(scene, "polar_plane", n, m, k),
            repeat=reps,
            warmup=0,
        )
        row[f"stages_paper_scope_{key}"] = light.seconds
        row[f"mean_occluded_{key}"] = float(1 - light.sky_view_factor.mean())
    if len(plant) <= FULL_MAX_LEAVES:
        t0 = time.perf_counter()
        full = pp.illuminate(scene, "polar_plane", reuse_masks=False)
        row["polar_plane_full_s"] = time.perf_counter() - t0
        row["stages_full"] = full.seconds
    else:
        row["polar_plane_full_s"] = float("nan")
    # Peak memory of our runs, before the Embree rays exist.
    row["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    for key, (n, m, k) in CONFIGS.items():
        emb = embree_seconds(plant, n, m, k, repeat=reps)
        if emb:
            row[f"embree_{key}_build_s"], row[f"embree_{key}_query_s"] = emb["build"], emb["query"]
            row[f"embree_{key}_query_one_thread_s"] = emb["query_one_thread"]
            row[f"embree_{key}_threads"] = emb["threads"]
            row[f"embree_{key}_rays"] = emb["rays"]
            row[f"embree_{key}_timed_receivers"] = emb["timed_receivers"]
    return row


def heuristics_row() -> list[list[Any]]:
    plant = pp.tree("paper", seed=1)
    scene = pp.Scene(SITE, plant, 175, HOURS)
    c, n, a = plant.leaf_centers, plant.leaf_normals, plant.leaf_areas
    suns = np.ascontiguousarray(scene.sun_directions)
    of = np.zeros(len(c), dtype=np.int64)  # one tree: one crown
    centre = c.mean(axis=0)[None, :]
    radius = np.array([np.linalg.norm(c - centre, axis=1).max()])
    kernels = {
        "v1": lambda: [_core.visibility_1(c, of, centre, radius, tuple(s), 0.1, 1.0) for s in suns],
        "v2": lambda: _core.visibility_2(c, n, a, 0.5, 0.5, 1.0),
        "v3": lambda: _core.visibility_3(c, n, a, suns, 0.5, 0.5, 1.0, 0.2),
    }
    target = {"v1": 0.02, "v2": 0.2, "v3": 0.2}
    _ = scene.skies, scene.open_ground_xyz
    rings, sectors, samples = CONFIGS["paper"]
    rows = []
    for m, fn in kernels.items():
        k = best_of(fn, repeat=5)
        # Issue 5's 32 x 64, as for polar_plane's paper-scope row.
        full = best_of(
            lambda m=m: paper_scope(scene, m, rings, sectors, samples), repeat=3, warmup=1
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
        r = child_json(__file__, "--child", preset, str(level))
        records.append(r)
        row: list[Any] = [r["leaves"]]
        for key in CONFIGS:
            ours = r[f"polar_plane_paper_scope_{key}_s"]
            build = r.get(f"embree_{key}_build_s", float("nan"))
            emb = build + r.get(f"embree_{key}_query_s", float("nan"))
            masks = r[f"stages_paper_scope_{key}"].get("masks", 0.0)
            row += [ours, masks, emb, emb / ours]
            if key == "paper":
                # Like for like: Embree's rays give the masks and nothing else.
                row += [emb / masks]
                one = build + r.get(f"embree_{key}_query_one_thread_s", float("nan"))
                row += [one, one / ours]
        rows.append([*row, r["polar_plane_full_s"], r["sky_setup_s"], r["peak_rss_mb"]])
    leaves = np.array([r["leaves"] for r in records], float)
    slopes = {}
    for key in CONFIGS:
        secs = np.array([r[f"polar_plane_paper_scope_{key}_s"] for r in records], float)
        slopes[key] = (
            float(np.polyfit(np.log(leaves), np.log(secs), 1)[0]) if len(leaves) > 1 else None
        )
    report(
        "illuminate_scale",
        "polar_plane, 14 hours, paper scope (front faces, leaves occlude), table included: "
        "the paper's 32x64 plane (one ray per sector) and the defaults "
        f"({DEFAULT_RINGS}x{DEFAULT_SECTORS}, mask_samples={DEFAULT_MASK_SAMPLES}); Embree "
        "casting the same rays on every core (and from one thread); ratio = Embree over our "
        "whole run, ratio masks = over our masks stage, the work Embree's rays do; "
        "full = both faces, branches, ground, defaults; sky setup = a fresh scene's suns, "
        "calibrated skies and open ground, shared by all methods and not in their times "
        f"(cost ~ L^{slopes['paper']:.2f} at 32x64, L^{slopes['default']:.2f} at the defaults)",
        [
            "leaves",
            "32x64 [s]",
            "masks",
            "Embree",
            "ratio",
            "ratio masks",
            "Embree 1 thread",
            "ratio",
            "defaults [s]",
            "masks",
            "Embree",
            "ratio",
            "full [s]",
            "sky setup [s]",
            "peak RSS [MB]",
        ],
        rows,
        records=records,
        exponent=slopes,
        targets={"paper_3k_s": 0.4, "big_100k_s": 30.0, "embree_ratio_3k": 5, "exponent": 1.3},
    )
    report(
        "illuminate_heuristics",
        "heuristics on the paper preset, 14 hours: kernel, and illuminate in the paper's"
        " scope at 32 x 64, table included",
        ["method", "leaves", "kernel [s]", "illuminate [s]", "target [s]"],
        heuristics_row(),
    )


if __name__ == "__main__":
    main()
