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
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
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
    # (c) the default grid's illuminance map error at noon against theta, all normals.
    t9 = pp.OrientationTable.from_skies(skies)
    rel = np.abs(t9.interpolate_illuminance(normals) / direct - 1.0)
    axes[2].semilogy(theta, rel[:, k], ".", ms=2, label="12 h")
    axes[2].semilogy(theta, rel[:, HOURS.index(8.0)], ".", ms=2, label="8 h")
    axes[2].set_title("(c) default grid, every normal (interpolated illuminance)")
    axes[2].set_xlabel("theta of the normal [deg]")
    axes[2].legend(fontsize=7)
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
