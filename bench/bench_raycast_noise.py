"""Noise of the stratified reference integrator against sample count (docs/raycast.md).

Two receivers with a known answer and one crown: (a) under the coaxial unit
square at unit height, sky view factor 1 - 0.5541264; (b) a horizontal receiver
beside a long wall (d = 1 m, H = 2 m); (c) 200 leaves inside a 3000-leaf
crown under the CIE overcast sky L ∝ (1 + 2 cos θ)/3 (Moon and Spencer), where
the reference is the same integral at 128 x 256 samples. The noise is the
standard deviation over 64 independent jitter keys, relative to the mean
value of the integral; the bias is the mean's distance to the analytic value.
Writes bench/results/raycast_noise.json and docs/figures/raycast_noise.png.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_raycast import crown  # noqa: E402
from common import report  # noqa: E402
from polarplane.raycast import RayScene  # noqa: E402

STRATA = [(4, 8), (8, 16), (16, 32), (32, 64), (64, 128)]
KEYS = 64


def overcast(d: np.ndarray) -> np.ndarray:
    """CIE standard overcast sky luminance relative to the zenith's, 0 below the horizon."""
    return np.where(d[:, 2] > 0, (1 + 2 * d[:, 2]) / 3, 0.0)


def main() -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sq = np.array([[-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], float)
    wall = np.array([[1, -1000, 0], [1, 1000, 0], [1, 1000, 2], [1, -1000, 2]], float)
    cases = {
        "square (a = h = 1 m)": (RayScene(polygons=sq[None]), 1 - 0.5541264),
        "wall (d = 1 m, H = 2 m)": (
            RayScene(polygons=wall[None]),
            1 - 0.5 * (1 - 1 / np.sqrt(5)),
        ),
    }
    rows = []
    curves: dict[str, list[float]] = {}
    up = np.tile([0.0, 0.0, 1.0], (KEYS, 1))
    for name, (scene, exact) in cases.items():
        curves[name] = []
        for nt, nphi in STRATA:
            v = scene.sky_view_factor(np.zeros((KEYS, 3)), up, nt, nphi, seed=1)
            noise = float(v.std(ddof=1) / v.mean())
            curves[name].append(noise)
            rows.append(
                [
                    name,
                    nt * nphi,
                    float(v.mean()),
                    exact,
                    noise,
                    float(abs(v.mean() - exact) / exact),
                ]
            )
    # A crown under an overcast sky: per-leaf noise over 16 keys, then averaged.
    quads, centres, normals = crown(3000)
    scene = RayScene(polygons=quads)
    leaves = np.arange(0, 3000, 15)
    ref = scene.sky_illuminance(
        centres[leaves], normals[leaves], overcast, 128, 256, seed=7, ignore_id=leaves
    )
    name = "crown, overcast sky (200 leaves)"
    curves[name] = []
    for nt, nphi in STRATA:
        est = np.stack(
            [
                scene.sky_illuminance(
                    centres[leaves], normals[leaves], overcast, nt, nphi, seed=s, ignore_id=leaves
                )
                for s in range(16)
            ]
        )
        rel = est.std(axis=0, ddof=1) / np.maximum(est.mean(axis=0), 1e-12)
        noise = float(np.sqrt(np.mean(rel**2)))
        curves[name].append(noise)
        rows.append(
            [
                name,
                nt * nphi,
                float(est.mean()),
                float(ref.mean()),
                noise,
                float(abs(est.mean() - ref.mean()) / ref.mean()),
            ]
        )
    report(
        "raycast_noise",
        "Stratified cosine-weighted integrator: relative noise (1σ) vs samples",
        ["case", "samples", "mean", "reference", "relative noise", "relative bias"],
        rows,
    )
    fig, ax = plt.subplots(figsize=(6, 4))
    s = [a * b for a, b in STRATA]
    for name, c in curves.items():
        ax.loglog(s, c, "o-", label=name)
    ax.axhline(0.005, color="k", ls="--", lw=0.8, label="0.5 %")
    ax.set_xlabel("samples per receiver (n_theta x n_phi)")
    ax.set_ylabel("relative noise (1σ)")
    ax.set_title("Reference integrator noise")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = HERE.parent / "docs" / "figures" / "raycast_noise.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
