"""Polar-plane form factor timing and sky-dome point location throughput."""

from __future__ import annotations

import numpy as np

import polarplane as pp
from common import best_of, report


def _quads(half: float, count: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        c = rng.normal(size=3)
        c[2] = abs(c[2]) + 0.2
        c /= np.linalg.norm(c)
        u = np.cross(c, rng.normal(size=3))
        u /= np.linalg.norm(u)
        v = np.cross(c, u)
        out.append(
            np.array(
                [c - half * (u + v), c + half * (u - v), c + half * (u + v), c - half * (u - v)]
            )
        )
    return out


def main() -> None:
    rows = []
    for n, m in [(16, 32), (32, 64), (64, 128), (128, 256)]:
        plane = pp.PolarPlane(n, m)
        for name, half in [("small", 0.05), ("medium", 0.25), ("large", 1.0)]:
            polys = _quads(half, 200, 1)
            t = best_of(lambda plane=plane, polys=polys: [plane.form_factor(p) for p in polys])
            rows.append([f"form_factor {n}x{m}", name, 1e6 * t / len(polys)])
    polys = _quads(0.25, 200, 2)
    t = best_of(lambda: [pp.polygon_form_factor(p) for p in polys])
    rows.append(["polygon_form_factor (Lambert)", "medium", 1e6 * t / len(polys)])
    d = np.random.default_rng(3).normal(size=(1_000_000, 3))
    d[:, 2] = np.abs(d[:, 2])
    for level in (3, 5, 7):
        dome = pp.SkyDome(level)
        t = best_of(lambda dome=dome: dome.locate(d), repeat=3)
        rows.append([f"SkyDome({level}).locate, 1e6 directions", "-", 1e6 * t / len(d)])
    report(
        "polar_plane",
        "Polar plane and sky dome (per call, us; form_factor includes the Python call)",
        ["what", "polygon size", "us per item"],
        rows,
    )


if __name__ == "__main__":
    main()
