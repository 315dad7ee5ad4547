"""Regenerates docs/accuracy.md, its figures (docs/figures/accuracy_*.png) and
bench/results/accuracy.json: per-leaf error of every visibility method's front
sky illuminance against the ray-cast reference.

Scene: ``pp.tree("paper", seed=1)`` at Valencia (39.28583 N, 0.26917 W), day
175, 7:00, 12:00 and 18:00 local solar time, calibrated clear sky (T = 3).

Reference: the mean of ``REF_SEEDS`` independent jitter seeds of the raycast
integrator at ``REF_SAMPLES`` strata per leaf (bench/reference.py); its own
noise is measured from the spread of those seeds, and at lower sample counts
for the choice. Ray casts and polar-plane runs are cached in
bench/results/*.npz, so a rerun only computes what is missing (delete them to
time everything again).

Run: ``.venv/bin/python bench/accuracy.py`` (about 40 min from an empty cache
on this shared 2-core machine, most of it the reference rays).
"""

from __future__ import annotations

import itertools
import json
import os
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import polarplane as pp  # noqa: E402
import reference as R  # noqa: E402
from common import machine  # noqa: E402
from polarplane.illuminate import HEURISTIC_DEFAULTS, leaves_inside_branches  # noqa: E402
from polarplane.illuminate import relative_errors as errors  # noqa: E402

ROOT = HERE.parent
DOC = ROOT / "docs" / "accuracy.md"
FIG = ROOT / "docs" / "figures"

REF_SAMPLES = (128, 256)
REF_SEEDS = 8
NOISE_SAMPLES = [(32, 64), (64, 128), (128, 256)]
NOISE_SEEDS = 4  # seeds per lower sample count
SVF_BINS = [0.0, 0.05, 0.1, 0.2, 0.4, 0.6, 1.0001]
PP_RINGS = [(8, 16), (16, 32), (32, 64), (64, 128)]
#: Sub-sector masks: (rings, sectors, mask_samples).
PP_MASK_SAMPLES = [(32, 64, 2), (32, 64, 3), (64, 128, 2)]
PP_DOME = [3, 4, 5, 6]
PP_TABLE = [(5, 18), (9, 36), (18, 72)]
#: Coarse tables under the own plane, against 18 x 72 (stacks, slices): where
#: ``illuminate`` starts to warn (below 3 x 12).
COARSE_TABLES = [(9, 36), (4, 16), (3, 12), (2, 4), (1, 1)]
RAYCAST_DEFAULT = (64, 128)

Array = NDArray[np.float64]


OPEN: Array | None = None  # (L, H) open front sky illuminance [lux], set in main()


def per_hour(est: Array, ref: Array) -> list[dict[str, float]]:
    return [errors(est[:, h : h + 1], ref[:, h : h + 1]) for h in range(ref.shape[1])]


def binned(est: Array, ref: Array, svf: Array) -> list[dict[str, float]]:
    """Mean and p95 |rel| per bin of the reference's sky view factor."""
    out = []
    for lo, hi in itertools.pairwise(SVF_BINS):
        sel = (svf >= lo) & (svf < hi)
        e = errors(est[sel], ref[sel]) if (ref[sel] > 0).any() else {"mean": np.nan, "p95": np.nan}
        out.append({"lo": lo, "hi": min(hi, 1.0), "leaves": int(sel.sum()), **e})
    return out


def noise_study() -> tuple[list[dict[str, Any]], Array, Array, float]:
    """Reference noise per sample count; returns rows, the reference (L, H), its svf (L,),
    and the reference's cost [s]."""
    sc = R.scene()
    rays = R.ray_scene(sc)
    rows = []
    ref = view = None
    ref_cost = 0.0
    for samples in NOISE_SAMPLES:
        k = REF_SEEDS if samples == REF_SAMPLES else NOISE_SEEDS
        runs = [R.cached_front_sky("paper", 1, samples, s, sc, rays) for s in range(k)]
        x = np.stack([r[0] for r in runs])
        v = np.mean([r[1] for r in runs], axis=0)
        m = x.mean(axis=0)
        ok = m > 0
        sd = x.std(axis=0, ddof=1)
        rel = sd[ok] / m[ok]  # one seed's per-leaf relative noise (1 sigma)
        diff = np.abs(x[0] - x[1])[ok] / m[ok]
        low = np.repeat((v < 0.1)[:, None], m.shape[1], axis=1)[ok]
        secs = float(np.mean([r[2] for r in runs]))
        rows.append(
            {
                "samples": f"{samples[0]}x{samples[1]}",
                "rays_per_leaf": samples[0] * samples[1],
                "seeds": k,
                "sigma_mean": float(rel.mean()),
                "sigma_p95": float(np.percentile(rel, 95)),
                "sigma_mean_svf_lt_0.1": float(rel[low].mean()),
                "sigma_mean_svf_ge_0.1": float(rel[~low].mean()),
                "seed_diff_mean": float(diff.mean()),
                "seed_diff_p95": float(np.percentile(diff, 95)),
                "mean_of_seeds_sigma_mean": float(rel.mean() / np.sqrt(k)),
                "mean_of_seeds_sigma_p95": float(np.percentile(rel, 95) / np.sqrt(k)),
                "seconds_per_seed": secs,
            }
        )
        if samples == REF_SAMPLES:
            ref, view, ref_cost = m, v, secs * k
    assert ref is not None and view is not None
    return rows, ref, view, ref_cost


def run_method(sc_factory: Any, method: str, **kw: Any) -> tuple[Array, Array, float]:
    """Front sky Y, sky view factor and wall seconds of one ``illuminate`` call."""
    sc = sc_factory()
    _ = sc.skies
    t0 = time.perf_counter()
    light = pp.illuminate(sc, method=method, ground=False, reuse_masks=False, **kw)
    return light.sky_illuminance, light.sky_view_factor, time.perf_counter() - t0


def coarse_tables() -> list[dict[str, float]]:
    """Mean |relative error| of the front sky light with the own plane
    (default) at the coarse ``COARSE_TABLES``, against an 18 x 72 table: the
    paper tree at level 3, a 16 x 32 plane, the study's hours (cheap: the
    table enters only through the open sky the complement interpolates)."""
    plant = pp.tree("paper", seed=1).level(3)
    sc = pp.Scene(site=pp.Site(**R.SITE), plant=plant, day_of_year=R.DAY, solar_times=list(R.HOURS))

    def sky(stacks: int, slices: int) -> Array:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the warning below 3 x 12 is the point
            light = pp.illuminate(
                sc, rings=16, sectors=32, stacks=stacks, slices=slices, ground=False
            )
        return light.sky_illuminance

    fine = sky(18, 72)
    lit = fine > 0
    rows = []
    for st, sl in COARSE_TABLES:
        rel = np.abs(sky(st, sl)[lit] / fine[lit] - 1)
        rows.append({"stacks": st, "slices": sl, "mean": float(rel.mean())})
    return rows


def main() -> int:
    t_start = time.perf_counter()
    load = os.getloadavg()
    print("reference noise ...", flush=True)
    noise, ref, ref_svf, ref_cost = noise_study()

    results: dict[str, Any] = {}

    def record(name: str, est: Array, seconds: float, **extra: Any) -> None:
        assert OPEN is not None
        k = keep
        results[name] = {
            "studied": errors(est[k], ref[k], OPEN[k]),
            "all": errors(est, ref, OPEN),
            "hours": per_hour(est[k], ref[k]),
            "svf_bins": binned(est[k], ref[k], ref_svf[k]),
            "svf_ge_0.05": {
                "leaves": int((k & (ref_svf >= 0.05)).sum()),
                **errors(est[k & (ref_svf >= 0.05)], ref[k & (ref_svf >= 0.05)]),
            },
            "seconds": seconds,
            **extra,
        }
        e = results[name]["studied"]
        print(
            f"{name:40s} mean {100 * e['mean']:6.2f} %  p95 {100 * e['p95']:6.2f} %  "
            f"bias {100 * e['bias']:+6.2f} %  {seconds:7.2f} s",
            flush=True,
        )

    # every method at its defaults
    global OPEN
    estimates: dict[str, Array] = {}
    OPEN, _, _ = run_method(R.scene, "polar_plane", occlusion=False)
    inside = leaves_inside_branches(R.scene().plant)
    keep = ~inside
    sky, _, secs = run_method(R.scene, "polar_plane")  # timed in this run, beside the others
    record("polar_plane", sky, secs)
    estimates["polar_plane"] = sky
    rc_path = R.RESULTS / "accuracy_raycast_default.npz"
    if rc_path.exists():
        z = np.load(rc_path)
        sky, secs = z["sky"], float(z["seconds"])
    else:
        sky, _, secs = run_method(R.scene, "raycast", raycast_samples=RAYCAST_DEFAULT, seed=1000)
        np.savez(rc_path, sky=sky, seconds=secs)
    record(f"raycast {RAYCAST_DEFAULT[0]}x{RAYCAST_DEFAULT[1]} (seed 1000)", sky, secs)
    estimates["raycast"] = sky
    sky, _, secs = run_method(R.scene, "polar_plane", occlusion=False)
    record("open (no occlusion)", sky, secs)
    estimates["open"] = sky
    for m in ("v1", "v2", "v3"):
        sky, _, secs = run_method(R.scene, m)
        record(m, sky, secs, params=HEURISTIC_DEFAULTS[m])
        estimates[m] = sky

    # polar_plane's parameters
    sweeps: dict[str, list[dict[str, Any]]] = {
        "mask_samples": [],
        "rings": [],
        "dome": [],
        "table": [],
        "other": [],
    }
    for n, m, k in PP_MASK_SAMPLES:
        sky, _, secs = R.cached_polar_plane("paper", rings=n, sectors=m, mask_samples=k)
        name = f"polar_plane {n}x{m} mask_samples={k}"
        record(name, sky, secs)
        sweeps["mask_samples"].append({"rings": n, "sectors": m, "mask_samples": k, "name": name})
    for n, m in PP_RINGS:
        sky, _, secs = R.cached_polar_plane("paper", rings=n, sectors=m)
        name = f"polar_plane {n}x{m}"
        record(name, sky, secs)
        sweeps["rings"].append({"rings": n, "sectors": m, "name": name})
    for lvl in PP_DOME:
        sky, _, secs = R.cached_polar_plane("paper", dome_level=lvl)
        name = f"polar_plane dome level {lvl}"
        record(name, sky, secs)
        sweeps["dome"].append({"dome_level": lvl, "name": name})
    for st, sl in PP_TABLE:
        sky, _, secs = R.cached_polar_plane("paper", own_plane=False, stacks=st, slices=sl)
        name = f"polar_plane own_plane=False {st}x{sl}"
        record(name, sky, secs)
        sweeps["table"].append({"stacks": st, "slices": sl, "name": name})
    sky, _, secs = R.cached_polar_plane("paper", own_plane=True, stacks=18, slices=72)
    record("polar_plane own_plane=True 18x72", sky, secs)
    sweeps["other"].append({"name": "polar_plane own_plane=True 18x72"})
    sky, _, secs = R.cached_polar_plane("paper", branches=False)
    record("polar_plane branches=False", sky, secs)
    sweeps["other"].append({"name": "polar_plane branches=False"})

    out = {
        "coarse_tables": coarse_tables(),
        "machine": machine(),
        "load_average_at_start": load,
        "inside_branch_leaves": np.nonzero(inside)[0].tolist(),
        "scene": {
            "preset": "paper",
            "seed": 1,
            "site": R.SITE,
            "day": R.DAY,
            "hours": R.HOURS,
            "leaves": int(ref.shape[0]),
        },
        "reference": {
            "samples": REF_SAMPLES,
            "seeds": REF_SEEDS,
            "seconds": ref_cost,
            "zero_leaf_hours": int((ref <= 0).sum()),
        },
        "noise": noise,
        "methods": results,
        "sweeps": sweeps,
        "wall_seconds": time.perf_counter() - t_start,
    }
    R.RESULTS.mkdir(exist_ok=True)
    (R.RESULTS / "accuracy.json").write_text(json.dumps(out, indent=2, default=float))
    figures(out, estimates, ref, ref_svf, inside)
    write_doc(out)
    return 0


# --- figures ---------------------------------------------------------------

METHOD_ORDER = ["polar_plane", "raycast", "v1", "v2", "v3", "open"]


def figures(
    out: dict[str, Any], est: dict[str, Array], ref: Array, svf: Array, inside: NDArray[np.bool_]
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    FIG.mkdir(exist_ok=True)
    hours = out["scene"]["hours"]
    colours = ["tab:orange", "tab:blue", "tab:purple"]
    names = [m for m in METHOD_ORDER if m in est]

    # scatter, method vs reference
    fig, axes = plt.subplots(2, 3, figsize=(13, 8.5), sharex=True, sharey=True)
    lim = (max(ref[ref > 0].min(), 10.0), ref.max() * 1.3)
    for ax, m in zip(axes.flat, names, strict=False):
        for h, c in enumerate(colours):
            ax.scatter(
                ref[:, h],
                np.maximum(est[m][:, h], lim[0]),
                s=2,
                alpha=0.35,
                color=c,
                label=f"{hours[h]:g} h",
                rasterized=True,
            )
        ax.plot(lim, lim, "k-", lw=0.8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(lim)
        ax.set_ylim(lim)
        ax.scatter(
            ref[inside].ravel(),
            np.maximum(est[m][inside], lim[0]).ravel(),
            s=20,
            marker="x",
            color="k",
            label="centre inside a branch",
        )
        e = errors(est[m][~inside], ref[~inside])
        ax.set_title(f"{m}: mean {100 * e['mean']:.1f} %, p95 {100 * e['p95']:.1f} %")
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("reference (raycast) sky illuminance [lux]")
    for ax in axes[:, 0]:
        ax.set_ylabel("method [lux]")
    axes.flat[0].legend(markerscale=2, loc="lower right")
    fig.suptitle(
        "Front-face sky illuminance per leaf, paper preset, 3268 leaves, 7/12/18 h "
        "(titles: leaves outside branches)"
    )
    fig.tight_layout()
    fig.savefig(FIG / "accuracy_scatter.png", dpi=80)
    plt.close(fig)

    # histograms of the signed relative error
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.5))
    ok = (ref > 0) & ~inside[:, None]
    for m in names:
        rel = (est[m][ok] - ref[ok]) / ref[ok]
        axes[0].hist(np.clip(rel, -1, 1), bins=np.linspace(-1, 1, 161), histtype="step", label=m)
    axes[0].set_xlabel("relative error (clipped to ±1), leaves outside branches")
    axes[0].set_ylabel("leaf-hours")
    axes[0].set_yscale("log")
    axes[0].legend()
    for m in ("polar_plane", "raycast"):
        rel = (est[m][ok] - ref[ok]) / ref[ok]
        axes[1].hist(
            np.clip(rel, -0.15, 0.15), bins=np.linspace(-0.15, 0.15, 121), histtype="step", label=m
        )
    axes[1].set_xlabel("relative error (clipped to ±0.15)")
    axes[1].legend()
    axes[1].set_title("exact methods, zoomed")
    fig.tight_layout()
    fig.savefig(FIG / "accuracy_hist.png", dpi=80)
    plt.close(fig)

    # error binned by sky view factor
    fig, ax = plt.subplots(figsize=(8, 4.5))
    res = out["methods"]
    label = {
        "raycast": next(k for k in res if k.startswith("raycast")),
        "open": "open (no occlusion)",
    }
    centres = None
    for m in names:
        b = res[label.get(m, m)]["svf_bins"]
        centres = np.arange(len(b))
        ax.plot(centres, [100 * x["mean"] for x in b], "o-", label=m)
    assert centres is not None
    b = res["polar_plane"]["svf_bins"]
    ax.set_xticks(centres, [f"{x['lo']:.2f}-{x['hi']:.2f}\n({x['leaves']})" for x in b])
    ax.set_yscale("log")
    ax.set_xlabel("sky view factor of the leaf (reference), (leaves)")
    ax.set_ylabel("mean |relative error| [%]")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.tight_layout()
    fig.savefig(FIG / "accuracy_svf.png", dpi=80)
    plt.close(fig)

    # polar_plane's parameters
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2), sharey=True)
    sw = out["sweeps"]
    for ax, key, xl in zip(
        axes,
        ("rings", "dome", "table"),
        ("rings x sectors", "dome level", "stacks x slices (own_plane=False)"),
        strict=True,
    ):
        rows = sw[key]
        labels = [r["name"].split(" ")[-1] for r in rows]
        x = np.arange(len(rows))
        ax.plot(x, [100 * res[r["name"]]["studied"]["mean"] for r in rows], "o-", label="mean")
        ax.plot(x, [100 * res[r["name"]]["studied"]["p95"] for r in rows], "s-", label="p95")
        ax.plot(
            x, [100 * abs(res[r["name"]]["studied"]["bias"]) for r in rows], "^-", label="|bias|"
        )
        ax.set_xticks(x, labels)
        ax.set_xlabel(xl)
        ax.grid(alpha=0.3, which="both")
        ax.set_yscale("log")
    for ax in axes:
        ax.axhline(2, color="k", ls=":", lw=0.8)
        ax.axhline(5, color="k", ls="--", lw=0.8)
    axes[0].set_ylabel("relative error against raycast [%]")
    axes[0].legend()
    fig.suptitle("polar_plane: per-leaf error as its parameters vary (others at defaults)")
    fig.tight_layout()
    fig.savefig(FIG / "accuracy_polar_plane.png", dpi=80)
    plt.close(fig)

    # reference noise
    fig, ax = plt.subplots(figsize=(7, 4.5))
    nz = out["noise"]
    rays = [r["rays_per_leaf"] for r in nz]
    ax.loglog(rays, [100 * r["sigma_mean"] for r in nz], "o-", label="one seed, mean")
    ax.loglog(rays, [100 * r["sigma_p95"] for r in nz], "s-", label="one seed, p95")
    ax.loglog(
        rays,
        [100 * r["sigma_mean_svf_lt_0.1"] for r in nz],
        "v--",
        label="one seed, mean, svf < 0.1",
    )
    last = nz[-1]
    ax.loglog(
        [last["rays_per_leaf"] * last["seeds"]] * 2,
        [100 * last["mean_of_seeds_sigma_mean"], 100 * last["mean_of_seeds_sigma_p95"]],
        "k*",
        ms=10,
        label=f"reference: mean of {last['seeds']} seeds (mean, p95)",
    )
    ax.axhline(0.5, color="k", ls=":", lw=0.8)
    ax.set_yticks([0.1, 0.2, 0.5, 1, 2, 5, 10])
    ax.yaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
    ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("rays per leaf")
    ax.set_ylabel("per-leaf relative noise, 1 sigma [%]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(FIG / "accuracy_noise.png", dpi=80)
    plt.close(fig)


# --- the page --------------------------------------------------------------


def pct(x: float) -> str:
    return f"{100 * x:.2f} %"


def write_doc(out: dict[str, Any]) -> None:
    res = out["methods"]
    ref = out["reference"]
    sc = out["scene"]
    L = []
    L.append("# Accuracy of the visibility methods\n")
    L.append(
        "Generated by `bench/accuracy.py` (do not edit by hand; numbers also in "
        "`bench/results/accuracy.json`, which it writes and git does not keep). "
        'Scene: `pp.tree("paper", seed=1)` '
        f"({sc['leaves']} leaves) at Valencia (39.28583 N, 0.26917 W), day {sc['day']}, "
        "7:00, 12:00 and 18:00 local solar time, the calibrated clear sky (turbidity 3). "
        "Compared quantity: each leaf's **front-face sky illuminance** [lux] (occluded "
        "sky only; no sun, no ground-reflected light). Error of a (leaf, hour): "
        "`(E_method - E_ref) / E_ref`; *mean* is the mean of its absolute value over "
        "the leaf-hours, *p95* the 95th percentile of the absolute value, *bias* the "
        "mean signed value. Leaf-hours whose reference is 0 (completely hidden leaves) "
        f"are left out: {ref['zero_leaf_hours']} of {3 * sc['leaves']}.\n"
    )
    L.append("## The reference and its own noise\n")
    L.append(
        f"`raycast` (docs/raycast.md): stratified cosine-weighted rays of the sky model itself. "
        f"The reference is the mean of **{ref['seeds']} independent seeds at "
        f"{ref['samples'][0]} x {ref['samples'][1]} strata** per leaf "
        f"({ref['seeds'] * ref['samples'][0] * ref['samples'][1]:,} rays per leaf), "
        f"{ref['seconds']:.0f} s of casting in all here. Per-leaf noise = the standard deviation "
        "over seeds of one seed's value, divided by the leaf's mean (1 sigma), for every "
        "leaf-hour; the mean of N seeds has that over sqrt(N).\n"
    )
    L.append(
        "| strata | rays/leaf | seeds | one seed: mean | p95 | mean, svf < 0.1 | mean, svf >= 0.1 "
        "| two seeds' difference: mean | p95 | mean of the seeds: mean | p95 | s per seed |"
    )
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in out["noise"]:
        L.append(
            f"| {r['samples']} | {r['rays_per_leaf']} | {r['seeds']} | {pct(r['sigma_mean'])} | "
            f"{pct(r['sigma_p95'])} | {pct(r['sigma_mean_svf_lt_0.1'])} | "
            f"{pct(r['sigma_mean_svf_ge_0.1'])} | {pct(r['seed_diff_mean'])} | "
            f"{pct(r['seed_diff_p95'])} | {pct(r['mean_of_seeds_sigma_mean'])} | "
            f"{pct(r['mean_of_seeds_sigma_p95'])} | {r['seconds_per_seed']:.0f} |"
        )
    first, last = out["noise"][0], out["noise"][-1]
    # How one seed's mean noise falls with the rays per leaf S, from the table.
    fall = np.log(first["sigma_mean"] / last["sigma_mean"]) / np.log(
        last["rays_per_leaf"] / first["rays_per_leaf"]
    )
    L.append(
        f"\n**The reference's own noise: mean {pct(last['mean_of_seeds_sigma_mean'])}, "
        f"p95 {pct(last['mean_of_seeds_sigma_p95'])} per leaf-hour** (1 sigma, relative), both "
        "below the 0.5 % asked. Leaves with sky view factor < 0.1 dominate: their "
        "one-seed noise is several times the others'. One seed's mean noise falls as about "
        f"S^-{fall:.2f} with "
        "S rays per leaf (stratification), faster than averaging seeds (S^-0.5), so a "
        "higher strata count is the cheaper way down; seeds are still needed to measure it. "
        "Seconds are for the front face, Y only (bench/reference.py), on the shared "
        "2-core machine (load average at start "
        f"{out['load_average_at_start'][0]:.1f}).\n"
    )
    L.append("![reference noise](figures/accuracy_noise.png)\n")
    L.append("## Every method at its defaults\n")
    n_in = len(out["inside_branch_leaves"])
    L.append(
        f"Two sets of leaves: **studied**, the {sc['leaves'] - n_in} leaves whose centre lies "
        f"outside every branch, and **all** {sc['leaves']}. The other {n_in} (leaves "
        f"{', '.join(map(str, out['inside_branch_leaves']))}) have their centre inside a "
        "branch (inside both its truncated cone, which the rays of `raycast` meet, and the "
        "six-sided prism the masks stand it for): the rays of `raycast` start inside the "
        "wood and nearly all "
        "hit its wall (its tubes are open at the ends, so a few escape along the axis), and "
        "`polar_plane` gives a receiver inside a branch's closed prism a fully occluded mask. "
        "Neither is a physical leaf, and a leaf-hour whose reference is 0 is left out, so "
        "they are kept apart: polar_plane's mean is "
        f"{pct(res['polar_plane']['studied']['mean'])} on the studied leaves and "
        f"{pct(res['polar_plane']['all']['mean'])} on all; every other figure below is for "
        "the studied set.\n"
    )
    L.append(
        "| method | mean | median | p95 | bias | total bias | \\|dE\\|/E_open | 7 h mean | "
        "12 h mean | 18 h mean | all leaves: mean / p95 | seconds |"
    )
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    main_rows = [
        "polar_plane",
        next(k for k in res if k.startswith("raycast")),
        "v1",
        "v2",
        "v3",
        "open (no occlusion)",
    ]
    for k in main_rows:
        e = res[k]["studied"]
        a = res[k]["all"]
        hs = res[k]["hours"]
        L.append(
            f"| {k} | {pct(e['mean'])} | {pct(e['median'])} | {pct(e['p95'])} | "
            f"{pct(e['bias'])} | {pct(e['total_bias'])} | {pct(e['open_mean'])} | "
            f"{pct(hs[0]['mean'])} | {pct(hs[1]['mean'])} | {pct(hs[2]['mean'])} | "
            f"{pct(a['mean'])} / {pct(a['p95'])} | {res[k]['seconds']:.2f} |"
        )
    pe = res["polar_plane"]["studied"]
    pa = res["polar_plane"]["all"]
    met_mean = pe["mean"] <= 0.02
    met_p95 = pe["p95"] <= 0.05
    L.append(
        "\nSeconds: one `pp.illuminate(scene, method, ground=False)` call on a fresh scene "
        "(both faces, the 3 hours, the orientation table's build and the sun's shadow rays "
        "included; the heuristics' own factor is a small part of theirs, see "
        "docs/visibility.md). Heuristic parameters: the fitted `HEURISTIC_DEFAULTS` "
        "(bench/fit_heuristics.py; fitted against polar_plane on this same scene, so "
        "this is their fit set).\n"
    )
    L.append(
        "Mean, median, p95: of |relative error|; bias: mean signed relative error; total "
        "bias: the studied leaves' summed illuminance over the reference's, minus 1; "
        "|dE|/E_open: mean |E - E_ref| over the leaf's open (unoccluded) sky illuminance, the "
        "error as a share of the light the leaf could get, which stays meaningful where "
        "E_ref is tiny.\n"
    )
    L.append(
        f"**Targets (polar_plane at defaults: mean <= 2 %, p95 <= 5 %), studied leaves: mean "
        f"{pct(pe['mean'])} {'met' if met_mean else 'NOT met'}, p95 {pct(pe['p95'])} "
        f"{'met' if met_p95 else 'NOT met'}. All leaves: mean {pct(pa['mean'])} "
        f"{'met' if pa['mean'] <= 0.02 else 'NOT met'}, p95 {pct(pa['p95'])} "
        f"{'met' if pa['p95'] <= 0.05 else 'NOT met'}.**\n"
    )
    lit = res["polar_plane"]["svf_ge_0.05"]
    paper = res["polar_plane 32x64"]["studied"]
    sub = res["polar_plane 32x64 mask_samples=2"]["studied"]
    L.append(
        "Where the error sits: the leaves that see almost no sky. On the studied leaves "
        f"with a sky view factor >= 0.05 ({lit['leaves']} of {sc['leaves'] - n_in}), "
        f"polar_plane's mean is {pct(lit['mean'])} and its p95 {pct(lit['p95'])}. At the "
        f"paper's 32 x 64 plane (one ray per sector) the studied leaves give "
        f"{pct(paper['mean'])} and {pct(paper['p95'])}, outside the targets; that is why the "
        "default plane is 64 x 128. Testing the same 64 x 128 rays as 2 x 2 sub-sector "
        "samples of a 32 x 64 plane (`mask_samples=2`, each sector at its centre's "
        f"luminance, weighted by its open share) gives {pct(sub['mean'])} and "
        f"{pct(sub['p95'])} for about the same time: the masks are the same, and the "
        "finer plane's own luminance per ray is the better quadrature (tables below).\n"
    )
    L.append("![scatter](figures/accuracy_scatter.png)\n")
    L.append("![histograms](figures/accuracy_hist.png)\n")
    L.append("### By sky view factor\n")
    b0 = res["polar_plane"]["svf_bins"]
    L.append(
        "| method | "
        + " | ".join(f"svf {b['lo']:.2f}-{b['hi']:.2f} ({b['leaves']})" for b in b0)
        + " |"
    )
    L.append("|---|" + "---|" * len(b0))
    for k in main_rows:
        L.append(
            f"| {k} | "
            + " | ".join(f"{pct(b['mean'])} / {pct(b['p95'])}" for b in res[k]["svf_bins"])
            + " |"
        )
    L.append(
        "\n(mean / p95 of |relative error| per bin of the reference's sky view factor; "
        "leaves per bin in brackets.)\n"
    )
    L.append("![by sky view factor](figures/accuracy_svf.png)\n")
    L.append("## polar_plane's parameters\n")
    L.append(
        "Each row changes one parameter from the defaults (64 x 128, one mask sample per "
        "sector, dome level 5, own plane, table 9 x 36, branches occlude). Seconds: "
        "one `illuminate` call, as measured when the run was made and cached "
        "(bench/results/polar_plane_*.npz); the machine's load changes between runs, so "
        "compare them loosely.\n"
    )
    L.append("| variant | mean | median | p95 | bias | seconds |")
    L.append("|---|---|---|---|---|---|")
    for key in ("mask_samples", "rings", "dome", "table", "other"):
        for r in out["sweeps"][key]:
            e = res[r["name"]]["studied"]
            L.append(
                f"| {r['name']} | {pct(e['mean'])} | {pct(e['median'])} | {pct(e['p95'])} | "
                f"{pct(e['bias'])} | "
                f"{res[r['name']]['seconds']:.2f} |"
            )
    L.append("\n![polar_plane parameters](figures/accuracy_polar_plane.png)\n")
    L.append(NOTES.format(coarse=coarse_text(out["coarse_tables"])))
    DOC.write_text("\n".join(L))


def coarse_text(rows: list[dict[str, float]]) -> str:
    """The coarse tables' errors as text ("0.0046 % at 9 x 36, ..."), two digits."""
    parts = [f"{100 * r['mean']:.2g} % at {r['stacks']} x {r['slices']}" for r in rows]
    return ", ".join(parts[:-1]) + " and " + parts[-1]


NOTES = """## Reading the numbers

- With `own_plane=True` (the default) the orientation table's stacks x slices
  enter the sky light only through the open sky the complement interpolates
  (bicubic, within 0.02 % at the 95th percentile of a fine quadrature at 9 x
  36, docs/illumination.md), so the row "own_plane=True 18x72" is close to the
  defaults; they matter for the paper's interpolation, `own_plane=False`,
  which needs a finer table than 9 x 36 to match the own plane. Very coarse
  tables do cost the own plane, through that open sky: against 18 x 72 (the
  paper tree at level 3, 16 x 32 plane, 7, 12 and 18 h), the mean error of
  the sky light is {coarse}, so `illuminate` warns below 3 x 12. The dome
  level barely matters from level 4 on: the sector quadrature dominates.
- Branches occlude: ignoring them (`branches=False`, as the paper did) raises
  the error several-fold (the row `polar_plane branches=False` above) against
  a reference whose rays do hit them.

- What polar_plane's error is made of: the occlusion mask is exact for the
  directions it tests (`masks_equal_sector_centre_ray_casting` and
  `cone_masks_equal_ray_casting_against_all_their_faces` in
  crates/polarplane-core/src/occlusion.rs, and
  `test_sub_sector_masks_weigh_each_sector_by_its_open_rays` in
  tests/test_illuminate.py, check the masks against rays cast through those
  directions), so its error against the reference is the quadrature error of
  the mask's k x k sub-sector centres per sector (each sector counts the share
  of them left open, at the luminance of its centre) plus the sky dome's
  interpolation of the sky model. The first shrinks as k, rings and sectors
  grow; the second is set by the dome level. A third part is geometry: the
  masks stand each branch's truncated cone for a six-sided prism with its
  corners on the cone (docs/visibility.md, "Branches"), while the reference's
  rays meet the cone itself, so the masks hide a little less of the sky
  behind a branch. Under a long horizontal cylinder of radius 0.1 m at 1 m
  (form factor r/h = 0.1 from a horizontal receiver), rays through the sector
  centres of a 256 x 512 plane hide 0.1002 and the masks 0.0906 (axis at 0
  deg to the prism's frame), 0.0963 (15 deg), 0.0998 (30 deg); on the paper
  tree (32 x 64, front faces, studied leaves) the masks leave 9501 of 6.69 M
  sector centres open that rays against the cones find hidden (20 the other
  way), the leaves' open share 0.22 % larger on average (p95 0.91 %).
- Relative errors are largest for leaves that see little sky: an error of a
  few hidden sectors is a large fraction of a small value. The by-view-factor
  table shows how much of the mean those leaves carry.
- The heuristics estimate occlusion from a few scalars per leaf or pair; their
  error is an order of magnitude above polar_plane's; see docs/visibility.md
  for their held-out errors on the other presets.
- A receiver centred under a round occluder (a disc or square coaxial with
  its normal) sees the sky view factor quantised to whole rings, up to about
  `1 / (2 n)` off: docs/polar-plane.md, "Receivers on the axis of a round
  occluder", measures it. In a crown, where occluders are not coaxial, it
  averages out, as the per-leaf errors above show.
- Against an analytic value rather than the ray-cast reference: under random
  canopies (a Boolean model of leaves, for which Beer's law is exact) the
  masks' gap fractions, the ground's sunlit share and sky illuminance, and
  the leaves' own sky view factors agree with Beer's law within the
  canopies' sampling noise (docs/gaps.md).
"""


if __name__ == "__main__":
    sys.exit(main())
