"""The light stage of ``polar_plane`` (``_core.face_light``, own planes): its time
and what the complement costs in accuracy (docs/illumination.md).

Per preset (front faces, leaves occluding, 14 hours, n = 32, m = 64): the time of
the light stage as ``illuminate`` runs it (the complement, the default) and with
every receiver's open sky sectors summed directly (``complement=False``, the
reference), best wall-clock of 5 and the CPU time of the best call (all threads);
and the complement's difference from the direct sum per (leaf, hour) of sky
illuminance Y: mean, p95 and max of ``|E / E_direct - 1|`` over the pairs with
``E_direct > 0``, and the share of leaves that take the complement.

Then, for the paper tree's leaves as open receivers (no mask), both against a
fine quadrature of the same dome-interpolated sky (256 x 1024 cells of equal
solid angle in the world frame): which of the two is the better quadrature.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

import polarplane as pp
from common import report
from polarplane import _core

PRESETS = ("paper", "shrub", "big3")


def plant_of(name: str) -> pp.Plant:
    """``big3`` is the big preset at level 3; the others are presets."""
    return pp.tree("big", seed=1).level(3) if name == "big3" else pp.tree(name, seed=1)


def timed(fn: Any, repeat: int = 5) -> tuple[float, float, Any]:
    """(best wall [s], CPU of that call [s], its result) over ``repeat`` calls."""
    best = (float("inf"), 0.0, None)
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        out = fn()
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        if wall < best[0]:
            best = (wall, cpu, out)
    return best


def stats(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
    """mean, p95, max of |a / b - 1| over b > 0 [-]."""
    ok = b > 0
    r = np.abs(a[ok] / b[ok] - 1.0)
    return float(r.mean()), float(np.percentile(r, 95)), float(r.max())


def preset_row(name: str) -> list[Any]:
    """Times and complement-vs-direct differences of one preset."""
    plant = plant_of(name)
    scene = pp.Scene(pp.Site(39.28583, -0.26917), plant, 175, list(range(6, 20)))
    table = scene.table()._core
    n = np.ascontiguousarray(plant.leaf_normals, dtype=np.float64)
    c = np.ascontiguousarray(plant.leaf_centers, dtype=np.float64)
    polygons = np.ascontiguousarray(plant.leaf_vertices, dtype=np.float64)
    occ = _core.OcclusionScene(polygons, np.zeros((0, 9)), len(plant))
    m, _ = occ.masks(c, n, np.arange(len(plant), dtype=np.uint32), 32, 64)
    w1, c1, new = timed(lambda: _core.face_light(table, n, m, True, c, None))
    w0, c0, old = timed(lambda: _core.face_light(table, n, m, True, c, None, complement=False))
    mean, p95, worst = stats(new[0][:, :, 1], old[0][:, :, 1])
    used = float(np.mean(np.abs(new[0] - old[0]).max(axis=(1, 2)) > 0))
    return [name, len(plant), w0, c0, w1, c1, w0 / w1, used, 100 * mean, 100 * p95, 100 * worst]


def main() -> None:
    load = os.getloadavg()[0]
    rows = [preset_row(name) for name in PRESETS]

    # Open receivers against a fine world-frame quadrature of the dome's sky.
    plant = plant_of("paper")
    scene = pp.Scene(pp.Site(39.28583, -0.26917), plant, 175, list(range(6, 20)))
    dome = pp.SkyDome()
    vals = np.stack([dome.sample(s) for s in scene.skies])
    n = np.array(plant.leaf_normals, dtype=np.float64)
    n /= np.linalg.norm(n, axis=1)[:, None]
    n = n[n[:, 2] >= -0.5]  # the normals the complement serves
    nz, na = 256, 1024
    z = (np.arange(nz) + 0.5) / nz
    a = (np.arange(na) + 0.5) / na * 2 * np.pi
    zz, aa = np.meshgrid(z, a, indexing="ij")
    rr = np.sqrt(1 - zz**2)
    d = np.stack([rr * np.cos(aa), rr * np.sin(aa), zz], -1).reshape(-1, 3)
    lum = np.stack([dome.interpolate(d, v)[:, 1] for v in vals], 1)
    dw = 2 * np.pi / (nz * na)
    fine = np.concatenate(
        [(np.maximum(n[i : i + 256] @ d.T, 0) * dw) @ lum for i in range(0, len(n), 256)]
    )
    table = scene.table()._core
    new = _core.face_light(table, n, None, True)[0][:, :, 1]
    old = _core.face_light(table, n, None, True, complement=False)[0][:, :, 1]
    open_rows = [
        ["direct (own 32 x 64 sectors)", *[100 * x for x in stats(old, fine)]],
        ["complement (table's triangle rule, bicubic)", *[100 * x for x in stats(new, fine)]],
    ]

    report(
        "light",
        f"Light stage, 14 hours, front faces, leaves occluding (load average {load:.1f})",
        [
            "preset",
            "leaves",
            "direct s",
            "direct CPU s",
            "complement s",
            "complement CPU s",
            "speed-up",
            "complement share",
            "vs direct: mean %",
            "p95 %",
            "max %",
        ],
        rows,
        open_receivers=open_rows,
    )
    report(
        "light_open",
        f"Paper tree's leaves (n.z >= -0.5, {len(n)}) as open receivers vs a fine quadrature",
        ["open sky by", "mean %", "p95 %", "max %"],
        open_rows,
    )


if __name__ == "__main__":
    main()
