"""Ray casting: our BVH (obvhs CWBVH, our f64 intersectors) against Embree (embreex).

The same rays against the same leaves: synthetic crowns of square leaves
(0.1 m) at one leaf density (3000 leaves in a ball of radius 1.5 m; 100k
leaves in a ball 3.2x wider), and from 3000 receiver leaves the 32 x 64
sector-centre directions of the polar plane (sin²θ = (i + ½)/32,
φ = 2π (j + ½)/64) in each leaf's tangent frame: 6.1M rays, the workload
issue 5's exact method must beat by 5x. Prints build times and rays/s (per
wall second and per CPU second: this machine is shared) and writes
bench/results/raycast.json.

Run: ``.venv/bin/pip install embreex`` then ``.venv/bin/python bench/bench_raycast.py``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import report
from polarplane.raycast import RECEIVER_OFFSET, RayScene


def tangent_frames(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Duff et al. 2017 frames of unit normals (N, 3), as geometry::tangent_frame."""
    sign = np.copysign(1.0, n[:, 2])
    a = -1.0 / (sign + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    t = np.column_stack([1 + sign * n[:, 0] ** 2 * a, sign * b, -sign * n[:, 0]])
    bb = np.column_stack([b, sign + n[:, 1] ** 2 * a, -n[:, 1]])
    return t, bb


def crown(leaves: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(L, 4, 3) square leaves of side 0.1 m, their centres and unit normals."""
    rng = np.random.default_rng(seed)
    radius = 1.5 * (leaves / 3000) ** (1 / 3)
    c = rng.normal(size=(leaves, 3))
    c *= (rng.uniform(size=leaves) ** (1 / 3) / np.linalg.norm(c, axis=1))[:, None]
    centres = c * radius + [0.0, 0.0, radius + 1.0]
    n = rng.normal(size=(leaves, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t, b = tangent_frames(n)
    h = 0.05
    quads = np.stack(
        [
            centres - h * t - h * b,
            centres + h * t - h * b,
            centres + h * t + h * b,
            centres - h * t + h * b,
        ],
        axis=1,
    )
    return quads, centres, n


def sector_centres(rings: int = 32, sectors: int = 64) -> np.ndarray:
    """Local sector-centre directions (rings * sectors, 3) of equal form factor."""
    s2 = (np.arange(rings) + 0.5) / rings
    phi = 2 * np.pi * (np.arange(sectors) + 0.5) / sectors
    s, p = np.meshgrid(np.sqrt(s2), phi, indexing="ij")
    return np.column_stack(
        [(s * np.cos(p)).ravel(), (s * np.sin(p)).ravel(), np.sqrt(1 - s**2).ravel()]
    )


def timed(fn, repeat: int = 3):
    """(best wall seconds, CPU seconds of that run, its result)."""
    best = (np.inf, 0.0, None)
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        w, c = time.perf_counter() - w0, time.process_time() - c0
        if w < best[0]:
            best = (w, c, out)
    return best


def run(leaves: int, local: np.ndarray, rtcs, mesh) -> tuple[list[list], float | None]:
    """The rows of one crown size, and the fraction of rays where Embree agrees with us."""
    quads, centres, normals = crown(leaves)
    receivers = np.arange(0, leaves, max(leaves // 3000, 1))[:3000]
    t, b = tangent_frames(normals[receivers])
    # World rays: (R, S, 3) -> (R*S, 3), leaving each centre along its normal.
    world = (
        local[None, :, 0:1] * t[:, None, :]
        + local[None, :, 1:2] * b[:, None, :]
        + local[None, :, 2:3] * normals[receivers][:, None, :]
    ).reshape(-1, 3)
    start = centres[receivers] + RECEIVER_OFFSET * normals[receivers]
    origins = np.repeat(start, len(local), axis=0)
    ignore = np.repeat(receivers, len(local))
    nrays = len(world)
    rows = []

    wb, _, scene = timed(lambda: RayScene(polygons=quads))
    w, c, mask = timed(
        lambda: scene.sector_occlusion(
            centres[receivers], normals[receivers], local, ignore_id=receivers
        )
    )
    name = "polarplane (obvhs CWBVH)"
    rows.append(
        [
            leaves,
            name,
            "sector_occlusion",
            wb * 1e3,
            nrays,
            nrays / w / 1e6,
            nrays / c / 1e6,
            float(mask.mean()),
        ]
    )
    w, c, occ = timed(lambda: scene.occluded(origins, world, ignore_id=ignore))
    rows.append(
        [
            leaves,
            name,
            "occluded",
            wb * 1e3,
            nrays,
            nrays / w / 1e6,
            nrays / c / 1e6,
            float(occ.mean()),
        ]
    )
    if rtcs is None:
        return rows, None
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]).astype(np.float32)

    def build():
        es = rtcs.EmbreeScene()
        mesh(es, tris)
        # Embree builds lazily on the first query: include it in the build.
        es.run(np.zeros((1, 3), np.float32), np.array([[0, 0, 1]], np.float32), query="OCCLUDED")
        return es

    wb, _, es = timed(build)
    o32, d32 = origins.astype(np.float32), world.astype(np.float32)
    w, c, hit = timed(lambda: es.run(o32, d32, query="OCCLUDED"))
    emb = np.asarray(hit) != -1
    rows.append(
        [
            leaves,
            "embreex (Embree)",
            "OCCLUDED",
            wb * 1e3,
            nrays,
            nrays / w / 1e6,
            nrays / c / 1e6,
            float(emb.mean()),
        ]
    )
    return rows, float(np.mean(emb == mask.ravel()))


def main() -> int:
    try:
        from embreex import rtcore_scene as rtcs
        from embreex.mesh_construction import TriangleMesh
    except ImportError as exc:  # a bench-only dependency
        print(f"embreex not importable ({exc}); run `.venv/bin/pip install embreex`")
        rtcs, TriangleMesh = None, None
    local = sector_centres()
    rows = []
    extra: dict[str, object] = {}
    for leaves in (3000, 100_000):
        r, agree = run(leaves, local, rtcs, TriangleMesh)
        rows += r
        if agree is not None:
            extra[f"agreement_{leaves}"] = agree
            print(f"{leaves} leaves: our mask equals Embree's on {agree:.6f} of the rays")
    report(
        "raycast",
        "Sector-centre rays (3000 receivers x 32 x 64) against square-leaf crowns",
        [
            "leaves",
            "caster",
            "query",
            "build [ms]",
            "rays",
            "Mrays/s (wall)",
            "Mrays/s (per CPU s)",
            "occluded",
        ],
        rows,
        **extra,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
