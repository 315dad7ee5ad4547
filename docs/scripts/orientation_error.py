"""Interpolation error of the orientation table (docs/orientation-table.md).

Default scene (Valencia, day 175, T = 3, clear-sky calibration, albedo 0.2),
solar hours 6-19, plane 32 x 64, default dome. For 3000 random normals
(uniform over the sphere) it compares, per hour,
  (a) the unoccluded illuminance interpolated bilinearly between the four
      neighbouring orientations (paper §2.4) with the leaf's own plane
      computed directly from the dome, for three grids;
  (b) the per-sector luminances of the paper's interpolated plane (sector
      index by sector index, mode="neighbours") with the leaf's own plane
      (mode="direct"), as the RMS over sectors relative to the mean.
Writes docs/figures/orientation_error.png and .json.
Run: ``.venv/bin/python docs/scripts/orientation_error.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import polarplane as pp
from polarplane.sky import PreethamSky, calibrate

HERE = Path(__file__).resolve().parent
HOURS = [float(h) for h in range(6, 20)]
GRIDS = [(6, 24), (9, 36), (18, 72)]


def main() -> None:
    site = pp.Site(39.28583, -0.26917)
    skies = [calibrate(PreethamSky(s, 3.0), site, "clearsky")
             for s in pp.sun_position(site, 175, HOURS)]
    rng = np.random.default_rng(3)
    normals = rng.normal(size=(3000, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    theta = np.degrees(np.arccos(np.clip(normals[:, 2], -1, 1)))
    base = pp.OrientationTable.from_skies(skies, stacks=GRIDS[0][0], slices=GRIDS[0][1])
    direct = np.stack([base.illuminance_through(n) for n in normals])  # (L, H), grid-free
    res: dict[str, object] = {}
    bands = np.arange(0, 181, 10)
    fig, axes = plt.subplots(1, 4, figsize=(20, 4.6))
    for stacks, slices in GRIDS:
        t = base if (stacks, slices) == GRIDS[0] else pp.OrientationTable.from_skies(
            skies, stacks=stacks, slices=slices)
        interp = t.interpolate_illuminance(normals)
        rel = np.abs(interp / direct - 1.0)  # (L, H)
        worst_hour = rel.max(axis=1)
        per_band = [float(np.percentile(worst_hour[(theta >= a) & (theta < a + 10)], 95))
                    for a in bands[:-1]]
        res[f"{stacks}x{slices}"] = {
            "mean": float(rel.mean()),
            "p95": float(np.percentile(rel, 95)),
            "max": float(rel.max()),
            "p95_by_theta_band": per_band,
        }
        axes[0].semilogy(bands[:-1] + 5, per_band, "o-", ms=3,
                         label=f"{stacks} x {slices} (steps {90 / stacks:g} x {360 / slices:g} deg)")
        print(f"{stacks}x{slices}: mean {rel.mean():.2e} p95 {np.percentile(rel, 95):.2e} "
              f"max {rel.max():.2e}")
    axes[0].set_title("(a) interpolated illuminance vs the leaf's own plane\n"
                      "95th pct over normals of the worst hour")
    axes[0].set_xlabel("theta of the normal [deg]")
    axes[0].set_ylabel("relative error")
    axes[0].legend(fontsize=7)
    # (b) per-sector plane: neighbours vs direct, default grid.
    t = pp.OrientationTable.from_skies(skies)
    sub = normals[:600]
    th = theta[:600]
    k = HOURS.index(12.0)
    d = t.interpolate_plane(sub, mode="direct")[:, :, k]
    q = t.interpolate_plane(sub, mode="neighbours")[:, :, k]
    rms = np.sqrt(((q - d) ** 2).mean(axis=1)) / d.mean(axis=1)
    axes[1].semilogy(th, rms, ".", ms=3)
    axes[1].set_title("(b) per-sector luminance, paper's interpolated plane\n"
                      "vs the leaf's own plane (RMS / mean), 12 h, default grid")
    axes[1].set_xlabel("theta of the normal [deg]")
    res["plane_rms_by_theta_band"] = [
        float(np.median(rms[(th >= a) & (th < a + 10)])) if np.any((th >= a) & (th < a + 10))
        else None for a in bands[:-1]
    ]
    res["plane_rms_max"] = float(rms.max())
    # (c) both against an independent quadrature of the whole sphere (sky above,
    # open ground below): E(n) = 4 pi / N sum_i L_i max(0, n . w_i) over a
    # Fibonacci sphere of N points; 400 normals.
    t9 = pp.OrientationTable.from_skies(skies)
    n_q = 400_000
    i = np.arange(n_q) + 0.5
    z = 1.0 - 2.0 * i / n_q
    a = np.pi * (1.0 + 5**0.5) * i
    w = np.stack([np.sqrt(1 - z * z) * np.cos(a), np.sqrt(1 - z * z) * np.sin(a), z], axis=1)
    lum = np.empty((n_q, len(HOURS)))
    sky_dirs = w[:, 2] > 0
    albedo = 0.2
    from polarplane.orientation import horizontal_illuminance

    for k, sky in enumerate(skies):
        lum[sky_dirs, k] = sky.luminance(w[sky_dirs])
        lum[~sky_dirs, k] = albedo * horizontal_illuminance(sky)[1] / np.pi
    sub = normals[:400]
    cos = np.clip(sub @ w.T, 0.0, None)  # (400, N)
    exact = 4 * np.pi / n_q * cos @ lum  # (400, H)
    rel_direct = np.abs(direct[:400] / exact - 1.0).max(axis=1)
    rel_interp = np.abs(t9.interpolate_illuminance(sub) / exact - 1.0).max(axis=1)
    axes[2].semilogy(theta[:400], rel_direct, ".", ms=3, label="leaf's own plane (direct)")
    axes[2].semilogy(theta[:400], rel_interp, "x", ms=3, label="interpolated, default grid")
    axes[2].set_title("(c) both against a quadrature of the sphere\n"
                      "(400 000 points), worst hour")
    axes[2].set_xlabel("theta of the normal [deg]")
    axes[2].legend(fontsize=7)
    res["vs_quadrature"] = {
        "direct_mean": float(rel_direct.mean()), "direct_p95": float(np.percentile(rel_direct, 95)),
        "direct_max": float(rel_direct.max()),
        "interp_mean": float(rel_interp.mean()), "interp_p95": float(np.percentile(rel_interp, 95)),
        "interp_max": float(rel_interp.max()),
    }
    # (d) the quadrature's own convergence: half the points.
    half = 4 * np.pi / (n_q // 2) * cos[:, ::2] @ lum[::2]
    res["quadrature_self_check_max"] = float(np.abs(half / exact - 1.0).max())
    axes[3].semilogy(theta[:400], np.abs(half / exact - 1.0).max(axis=1), ".", ms=3)
    axes[3].set_title("(d) the quadrature with half the points\nvs all of them, worst hour")
    axes[3].set_xlabel("theta of the normal [deg]")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    out = HERE.parent / "figures" / "orientation_error.png"
    fig.savefig(out, dpi=120)
    (HERE.parent / "figures" / "orientation_error.json").write_text(json.dumps(res, indent=1))
    print(json.dumps(res, indent=1))
    print(out)


if __name__ == "__main__":
    main()
