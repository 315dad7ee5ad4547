"""Convergence of the polar-plane form factor against the exact one (docs/polar-plane.md).

For small, medium and large rectangles at many random placements in front of a
receiver, the error of ``PolarPlane.form_factor`` against Lambert's formula
(``polygon_form_factor``) as the number of cells n*m grows, for three ring to
sector shapes (m = n, 2n, 4n). Writes docs/figures/polar_plane_convergence.png
and prints the table. Run: ``.venv/bin/python docs/scripts/polar_plane_convergence.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import polarplane as pp

HERE = Path(__file__).resolve().parent
SIZES = {"small": 0.05, "medium": 0.25, "large": 1.0}  # rectangle half-width at distance 1
PLACEMENTS = 300
SEED = 2005


def random_rectangles(half: float, count: int, seed: int) -> list[np.ndarray]:
    """Rectangles facing the receiver at distance 1 in cosine-weighted random
    directions, half-widths half * U(0.5, 1.5), random roll and a random tilt."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        r = np.sqrt(rng.uniform(0.0, 0.95))
        a = rng.uniform(0, 2 * np.pi)
        c = np.array([r * np.cos(a), r * np.sin(a), np.sqrt(1 - r * r)])
        # A frame around the line of sight, tilted up to 60 degrees.
        u = np.cross(c, rng.normal(size=3))
        u /= np.linalg.norm(u)
        v = np.cross(c, u)
        tilt = rng.uniform(0, np.radians(60))
        u = np.cos(tilt) * u + np.sin(tilt) * c
        hu, hv = half * rng.uniform(0.5, 1.5, 2)
        out.append(np.array([c - hu * u - hv * v, c + hu * u - hv * v,
                             c + hu * u + hv * v, c - hu * u + hv * v]))
    return out


def main() -> None:
    ns = [4, 8, 16, 32, 64, 128, 256]
    shapes = {"m = n": 1, "m = 2n": 2, "m = 4n": 4}
    results: dict[str, dict[str, list[list[float]]]] = {}
    for name, half in SIZES.items():
        polys = random_rectangles(half, PLACEMENTS, SEED)
        exact = np.array([pp.polygon_form_factor(p) for p in polys])
        results[name] = {"exact_mean": [[float(exact.mean())]]}
        for label, k in shapes.items():
            rows = []
            for n in ns:
                plane = pp.PolarPlane(n, k * n)
                got = np.array([plane.form_factor(p) for p in polys])
                err = np.abs(got - exact)
                rows.append([n * k * n, float(err.mean()), float(np.mean(err / exact))])
            results[name][label] = rows
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    colours = {"small": "tab:blue", "medium": "tab:orange", "large": "tab:green"}
    styles = {"m = n": ":", "m = 2n": "-", "m = 4n": "--"}
    for name in SIZES:
        for label in shapes:
            rows = np.array(results[name][label])
            kw = {"color": colours[name], "ls": styles[label], "marker": "o", "ms": 3}
            axes[0].loglog(rows[:, 0], rows[:, 1], label=f"{name}, {label}", **kw)
            axes[1].loglog(rows[:, 0], rows[:, 2], **kw)
            f_mean = results[name]["exact_mean"][0][0]
            axes[2].loglog(rows[:, 0] * f_mean, rows[:, 2], **kw)
    x = np.array([0.03, 1e5])
    axes[2].loglog(x, 0.7 * x**-0.75, color="k", lw=1.0, label=r"$0.7\,(F\,nm)^{-3/4}$")
    axes[2].legend(fontsize=8)
    axes[2].set_title("relative error against cells covered")
    axes[1].axhline(0.01, color="grey", lw=0.8)
    axes[0].set_title("mean absolute error of the form factor")
    axes[1].set_title("mean relative error")
    for ax in axes:
        ax.set_xlabel("cells n*m")
    axes[2].set_xlabel("cells covered, F * n*m (mean F of the size class)")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2)
    fig.suptitle(
        f"Polar-plane form factor vs Lambert's exact value, {PLACEMENTS} random rectangles per size"
        f" (half-width {', '.join(f'{v:g}' for v in SIZES.values())} at distance 1)",
        fontsize=9,
    )
    fig.tight_layout()
    out = HERE.parent / "figures" / "polar_plane_convergence.png"
    fig.savefig(out, dpi=120)
    (HERE.parent / "figures" / "polar_plane_convergence.json").write_text(
        json.dumps(results, indent=1)
    )
    for name in SIZES:
        print(f"{name}: mean exact F = {results[name]['exact_mean'][0][0]:.4g}")
        for label in shapes:
            cells = " ".join(
                f"{int(c)}:{e:.2e}/{r:.1%}" for c, e, r in results[name][label]
            )
            print(f"  {label}: {cells}")
    print(out)


if __name__ == "__main__":
    main()
