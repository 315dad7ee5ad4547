"""Interpolation error of the sky dome against the exact Preetham model, by level
(docs/sky-dome.md).

Default scene (Valencia 39.28583 N, 0.26917 W, day 175, T = 3), solar hours 7,
10, 13, 16, 19: the dome's vertices are given the model's XYZ, and the
barycentric interpolation at 20 000 uniformly random sky directions, and at the
2048 sector centres of an upward 32 x 64 polar plane (whose mean gives the
horizontal illuminance), is compared with the model evaluated there directly.
Writes docs/figures/sky_dome_error.png and .json.
Run: ``.venv/bin/python docs/scripts/sky_dome_error.py``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import polarplane as pp

HERE = Path(__file__).resolve().parent
HOURS = [7.0, 10.0, 13.0, 16.0, 19.0]
LEVELS = list(range(0, 9))


def main() -> None:
    site = pp.Site(39.28583, -0.26917)
    suns = list(pp.sun_position(site, 175, HOURS))
    rng = np.random.default_rng(175)
    d = rng.normal(size=(20000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d[:, 2] = np.abs(d[:, 2])
    up = pp.PolarPlane(32, 64).sector_directions
    res: dict[str, dict[str, list[float]]] = {}
    for sun, hour in zip(suns, HOURS, strict=True):
        sky = pp.PreethamSky(sun, 3.0)
        exact = sky.luminance(d)
        exact_up = sky.luminance(up)
        e_exact = np.pi * exact_up.mean()
        # Away from the sun's aureole (more than 10 deg from the sun).
        far = d @ np.asarray(sun.direction) < np.cos(np.radians(10.0))
        rows: dict[str, list[float]] = {k: [] for k in
                                        ("p50", "p99", "max", "p99_far", "e_rel", "ms")}
        for level in LEVELS:
            dome = pp.SkyDome(level)
            values = dome.sample(sky)
            got = dome.interpolate(d, values)[:, 1]
            rel = np.abs(got / exact - 1.0)
            t0 = time.perf_counter()
            got_up = dome.interpolate(up, values)[:, 1]
            rows["ms"].append(1e3 * (time.perf_counter() - t0))
            rows["p50"].append(float(np.percentile(rel, 50)))
            rows["p99"].append(float(np.percentile(rel, 99)))
            rows["max"].append(float(rel.max()))
            rows["p99_far"].append(float(np.percentile(rel[far], 99)))
            rows["e_rel"].append(float(abs(np.pi * got_up.mean() / e_exact - 1.0)))
        res[f"{hour:g}"] = rows
        print(f"hour {hour:g} (sun zenith {float(sun.zenith_deg):.1f} deg):")
        for k, v in rows.items():
            print(f"  {k:8s} " + " ".join(f"{x:.2e}" for x in v))
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    for hour, rows in res.items():
        axes[0].semilogy(LEVELS, rows["p50"], "o-", ms=3, label=f"{hour} h median")
        axes[0].semilogy(LEVELS, rows["p99"], "s--", ms=3, label=f"{hour} h 99th pct")
        axes[1].semilogy(LEVELS, rows["p99_far"], "o-", ms=3, label=f"{hour} h")
        axes[2].semilogy(LEVELS, rows["e_rel"], "o-", ms=3, label=f"{hour} h")
    axes[0].set_title("relative error of the luminance, all directions")
    axes[1].set_title("99th percentile, more than 10 deg from the sun")
    axes[2].set_title("horizontal illuminance through a 32 x 64 plane")
    for ax in axes:
        ax.set_xlabel("dome level (4 * 4^level triangles)")
        ax.grid(True, which="both", alpha=0.3)
        ax.axhline(0.01, color="grey", lw=0.8)
    axes[2].axhline(0.001, color="grey", lw=0.8, ls=":")
    axes[0].legend(fontsize=6, ncol=2)
    axes[1].legend(fontsize=7)
    fig.suptitle("Sky dome vs exact Preetham (T = 3), Valencia, day 175, 20 000 random directions",
                 fontsize=10)
    fig.tight_layout()
    out = HERE.parent / "figures" / "sky_dome_error.png"
    fig.savefig(out, dpi=120)
    (HERE.parent / "figures" / "sky_dome_error.json").write_text(json.dumps(res, indent=1))
    print(out)


if __name__ == "__main__":
    main()
