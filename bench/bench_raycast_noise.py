"""Noise of the stratified reference integrator against sample count (docs/raycast.md).

Two receivers with a known answer and one crown: (a) under the coaxial unit
square at unit height, sky view factor 1 - 0.5541264; (b) a horizontal receiver
beside a long wall (d = 1 m, H = 2 m); (c) 200 leaves inside a 3000-leaf
crown under the CIE overcast sky L ∝ (1 + 2 cos θ)/3 (Moon and Spencer), where
the reference is the same integral at 128 x 256 samples. The noise is the
standard deviation over independent jitter keys (64 for (a), (b); 16 per
leaf for (c)), as a fraction of the receiver's unoccluded value (the sky
view factor's 1; the overcast sky's 7π/9 on an open horizontal receiver),
and also relative to the value itself (median over leaves).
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
            sigma = float(v.std(ddof=1))
            curves[name].append(sigma)
            rows.append(
                [
                    name,
                    nt * nphi,
                    float(v.mean()),
                    exact,
                    sigma,
                    sigma / float(v.mean()),
                    float(abs(v.mean() - exact)),
                ]
            )
    # Inside a crown: 200 leaves of a 3000-leaf crown, 16 jitter keys each.
    quads, centres, normals = crown(3000)
    scene = RayScene(polygons=quads)
    leaves = np.arange(0, 3000, 15)
    p, n = centres[leaves], normals[leaves]
    ref_svf = scene.sky_view_factor(p, n, 128, 256, seed=7, ignore_id=leaves)
    ref_e = scene.sky_illuminance(p, n, overcast, 128, 256, seed=7, ignore_id=leaves)
    # The overcast sky on an open horizontal receiver: π ∫ L cos / π = 7π/9 (zenith units).
    e_open = 7 * np.pi / 9
    for label, fn, ref, scale in [
        (
            "crown leaves, sky view factor",
            lambda nt, nphi, s: scene.sky_view_factor(p, n, nt, nphi, seed=s, ignore_id=leaves),
            ref_svf,
            1.0,
        ),
        (
            "crown leaves, overcast illuminance / open value",
            lambda nt, nphi, s: scene.sky_illuminance(
                p, n, overcast, nt, nphi, seed=s, ignore_id=leaves
            ),
            ref_e,
            e_open,
        ),
    ]:
        curves[label] = []
        for nt, nphi in STRATA:
            est = np.stack([fn(nt, nphi, s) for s in range(16)])
            sd = est.std(axis=0, ddof=1)
            sigma = float(np.sqrt(np.mean(sd**2)) / scale)
            rel = float(np.median(sd / np.maximum(est.mean(axis=0), 1e-12)))
            curves[label].append(sigma)
            rows.append(
                [
                    label,
                    nt * nphi,
                    float(est.mean() / scale),
                    float(ref.mean() / scale),
                    sigma,
                    rel,
                    float(abs(est.mean() - ref.mean()) / scale),
                ]
            )
    report(
        "raycast_noise",
        "Stratified cosine-weighted integrator: noise (1σ over jitter keys) vs samples",
        [
            "case",
            "samples",
            "mean",
            "reference",
            "σ (of open value)",
            "σ / value (median)",
            "|bias| (of open value)",
        ],
        rows,
    )
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    s = [a * b for a, b in STRATA]
    for name, c in curves.items():
        ax.loglog(s, c, "o-", label=name)
    ax.axhline(0.005, color="k", ls="--", lw=0.8, label="0.5 % of the open value")
    ax.set_xlabel("samples per receiver (n_theta x n_phi)")
    ax.set_ylabel("noise 1σ, fraction of the unoccluded value")
    ax.set_title("Stratified cosine-weighted reference integrator")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    out = HERE.parent / "docs" / "figures" / "raycast_noise.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
