"""Fits the free parameters of the heuristics v1, v2, v3 against ``polar_plane``.

Fit set: the "paper" preset (seed 1) at Valencia on day 175, 7:00, 12:00 and
18:00 solar time. Target: ``polar_plane``'s front-face sky illuminance at its
defaults (64 x 128; docs/accuracy.md). A heuristic's estimate is
its factor V times the leaf's open (unoccluded) front sky illuminance, exactly
as ``illuminate`` forms it.

Loss: the mean over (leaf, hour) of the relative error |E_h - E_pp| / E_pp,
over the pairs with E_pp > 0 (completely hidden leaves are left out), on the
leaves whose centre lies outside every branch (all but 2 on the paper preset;
docs/accuracy.md says why). Minimised by Nelder-Mead from three starts per
heuristic, on transformed parameters that keep every value legal (floor in
[0, 1], extinction >= 0, edge_on >= 0, edge_on + parallel >= 0, dispersion > 0
through its logarithm, sun_boost >= 0); the best start wins.

Held out: the "conifer" and "shrub" presets (seed 1), same site and hours,
against ``polar_plane`` and against the ray-cast reference (64 x 128, seed 0;
its own noise there is ~1 % per leaf, far below the heuristics' errors).

Writes bench/results/heuristics_fit.json, prints a table, and rewrites the
generated section of docs/visibility.md. Run:
``.venv/bin/python bench/fit_heuristics.py`` (about 10 min here);
``--reuse`` takes the parameters from an earlier heuristics_fit.json and only
measures.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import polarplane as pp  # noqa: E402
import reference as R  # noqa: E402
from common import best_of, machine, report  # noqa: E402
from polarplane.illuminate import _heuristic, leaves_inside_branches  # noqa: E402
from polarplane.illuminate import relative_errors as errors  # noqa: E402

DOC = HERE.parent / "docs" / "visibility.md"
HELD_OUT = ("conifer", "shrub")
HELD_OUT_SAMPLES = (64, 128)
#: The guesses HEURISTIC_DEFAULTS held before this fit, evaluated with the current formulas.
UNFITTED: dict[str, dict[str, float]] = {
    "v1": {"floor": 0.1, "extinction": 1.0},
    "v2": {"edge_on": 0.5, "parallel": 0.5, "dispersion": 1.0},
    "v3": {"edge_on": 0.5, "parallel": 0.5, "dispersion": 1.0, "sun_boost": 0.2},
}
MAX_DISPERSION = 1e4  # an upper bound for k: beyond it (1 + s/k)^-k is exp(-s) to 1e-4 s^2

Vector = NDArray[np.float64]


def to_params(method: str, x: Vector) -> dict[str, float]:
    """Transformed optimisation variables -> legal parameters."""
    if method == "v1":
        return {"floor": 1 / (1 + math.exp(-x[0])), "extinction": math.exp(x[1])}
    a = math.exp(x[0])
    p = {
        "edge_on": a,
        "parallel": math.exp(x[1]) - a,  # edge_on + parallel = exp(x1) >= 0
        "dispersion": min(math.exp(x[2]), MAX_DISPERSION),
    }
    if method == "v3":
        p["sun_boost"] = math.exp(x[3])
    return p


def from_params(method: str, p: dict[str, float]) -> Vector:
    """Legal parameters -> transformed variables (inverse of :func:`to_params`)."""
    if method == "v1":
        f = min(max(p["floor"], 1e-6), 1 - 1e-6)
        return np.array([math.log(f / (1 - f)), math.log(max(p["extinction"], 1e-6))])
    x = [
        math.log(max(p["edge_on"], 1e-6)),
        math.log(max(p["edge_on"] + p["parallel"], 1e-6)),
        math.log(p["dispersion"]),
    ]
    if method == "v3":
        x.append(math.log(max(p["sun_boost"], 1e-6)))
    return np.array(x)


STARTS: dict[str, list[dict[str, float]]] = {
    "v1": [
        {"floor": 0.1, "extinction": 1.0},
        {"floor": 0.5, "extinction": 2.0},
        {"floor": 0.8, "extinction": 0.3},
    ],
    "v2": [
        {"edge_on": 0.5, "parallel": 0.5, "dispersion": 1.0},
        {"edge_on": 0.3, "parallel": 0.0, "dispersion": 10.0},
        {"edge_on": 1.0, "parallel": -0.5, "dispersion": 0.3},
    ],
    "v3": [
        {"edge_on": 0.5, "parallel": 0.5, "dispersion": 1.0, "sun_boost": 0.2},
        {"edge_on": 0.3, "parallel": 0.0, "dispersion": 10.0, "sun_boost": 0.05},
        {"edge_on": 1.0, "parallel": -0.5, "dispersion": 0.3, "sun_boost": 0.5},
    ],
}


class Case:
    """One preset's scene, its open front sky and its polar-plane target."""

    def __init__(self, preset: str) -> None:
        self.preset = preset
        self.scene = R.scene(preset)
        #: Leaves whose centre lies outside every branch: the studied ones
        #: (docs/accuracy.md: a centre inside a branch is no physical leaf, and
        #: the exact methods disagree there).
        self.keep = ~leaves_inside_branches(self.scene.plant)
        pp_sky, self.view, self.pp_seconds = R.cached_polar_plane(preset)
        self.pp = pp_sky[self.keep]
        light = pp.illuminate(self.scene, "polar_plane", occlusion=False, ground=False)
        self.open = light.sky_illuminance[self.keep]

    def estimate(self, method: str, params: dict[str, float]) -> Vector:
        """The heuristic's front sky illuminance (L', H) [lux] on the studied leaves,
        as ``illuminate`` forms it."""
        v = _heuristic(method, self.scene.plant, self.scene, params)
        return v[self.keep] * self.open


def fit(case: Case, method: str) -> tuple[dict[str, float], float, int]:
    """Best parameters, their loss, and the number of loss evaluations."""
    best: tuple[dict[str, float], float] | None = None
    evals = 0

    def loss(x: Vector) -> float:
        nonlocal evals
        evals += 1
        return errors(case.estimate(method, to_params(method, x)), case.pp)["mean"]

    for start in STARTS[method]:
        r = minimize(
            loss,
            from_params(method, start),
            method="Nelder-Mead",
            options={"maxiter": 600, "xatol": 1e-4, "fatol": 1e-7},
        )
        p = to_params(method, r.x)
        if best is None or r.fun < best[1]:
            best = (p, float(r.fun))
    assert best is not None
    return best[0], best[1], evals


def method_seconds(sc: pp.Scene, method: str, params: dict[str, float] | None) -> float:
    """Best-of-3 wall-clock seconds of the heuristic's factor alone (the pair loops)."""
    fn: Callable[[], object] = lambda: _heuristic(method, sc.plant, sc, params or {})  # noqa: E731
    return best_of(fn, repeat=3, warmup=1)


def main() -> int:
    t_start = time.perf_counter()
    cases = {p: Case(p) for p in ("paper", *HELD_OUT)}
    refs = {}
    for p in HELD_OUT:
        sky, _, _ = R.cached_front_sky(p, 1, HELD_OUT_SAMPLES, 0, cases[p].scene)
        refs[p] = sky[cases[p].keep]
    fitted: dict[str, dict[str, float]] = {}
    record: dict[str, object] = {"loss": "mean |E_h - E_pp| / E_pp over (leaf, hour), E_pp > 0"}
    rows = []
    table: dict[str, dict[str, dict[str, float]]] = {}
    open_errors = {p: errors(c.open, c.pp, c.open) for p, c in cases.items()}
    open_ray = {p: errors(cases[p].open, refs[p], cases[p].open) for p in HELD_OUT}
    pp_ray = {p: errors(cases[p].pp, refs[p], cases[p].open) for p in HELD_OUT}
    previous = R.RESULTS / "heuristics_fit.json"
    reuse = "--reuse" in sys.argv and previous.exists()
    for m in ("v1", "v2", "v3"):
        if reuse:
            params = json.loads(previous.read_text())["fitted"][m]
            loss, evals = errors(cases["paper"].estimate(m, params), cases["paper"].pp)["mean"], 0
        else:
            params, loss, evals = fit(cases["paper"], m)
        fitted[m] = params
        table[m] = {}
        for p, c in cases.items():
            est = c.estimate(m, params)
            e_pp = errors(est, c.pp, c.open)
            table[m][f"{p} vs polar_plane"] = e_pp
            if p in refs:
                table[m][f"{p} vs raycast"] = errors(est, refs[p], c.open)
            unf = errors(c.estimate(m, dict(UNFITTED[m])), c.pp, c.open)
            table[m][f"{p} vs polar_plane, unfitted"] = unf
            rows.append(
                [
                    m,
                    p,
                    100 * e_pp["mean"],
                    100 * e_pp["p95"],
                    100 * e_pp["bias"],
                    100 * errors(est, refs[p])["mean"] if p in refs else "-",
                    100 * unf["mean"],
                    100 * open_errors[p]["mean"],
                    100 * e_pp["open_mean"],
                ]
            )
        print(f"{m}: {params} loss {loss:.4f} ({evals} evaluations)")
    seconds = {
        m: method_seconds(cases["paper"].scene, m, fitted.get(m)) for m in ("v1", "v2", "v3")
    }
    sc = R.scene("paper")
    _ = sc.skies
    t0 = time.perf_counter()
    light = pp.illuminate(sc, "polar_plane", ground=False, reuse_masks=False)
    seconds["polar_plane: illuminate, both faces, table, sun rays"] = time.perf_counter() - t0
    seconds["polar_plane: its masks alone (both faces)"] = light.seconds["masks"]
    t0 = time.perf_counter()
    light = pp.illuminate(sc, "v3", ground=False)
    seconds["v3: illuminate, both faces (table cached)"] = time.perf_counter() - t0
    record.update(
        fitted=fitted,
        unfitted=UNFITTED,
        polar_plane_vs_raycast=pp_ray,
        errors=table,
        open_errors=open_errors,
        open_vs_raycast=open_ray,
        seconds_paper=seconds,
        leaves={p: len(c.scene.plant) for p, c in cases.items()},
        studied_leaves={p: int(c.keep.sum()) for p, c in cases.items()},
        hours=list(R.HOURS),
        held_out_reference=f"raycast {HELD_OUT_SAMPLES[0]}x{HELD_OUT_SAMPLES[1]}, seed 0",
        wall_seconds=time.perf_counter() - t_start,
    )
    (R.RESULTS / "heuristics_fit.json").write_text(
        json.dumps({"machine": machine(), **record}, indent=2, default=float)
    )
    report(
        "heuristics_fit_table",
        "Heuristics fitted on paper, mean/p95/bias of relative error [%]",
        [
            "method",
            "preset",
            "mean vs pp",
            "p95 vs pp",
            "bias vs pp",
            "mean vs raycast",
            "unfitted mean vs pp",
            "open (V=1) mean vs pp",
            "|dE|/E_open vs pp",
        ],
        rows,
    )
    leaves = {p: f"{int(c.keep.sum())} of {len(c.scene.plant)}" for p, c in cases.items()}
    write_doc(fitted, table, open_errors, open_ray, pp_ray, seconds, leaves)
    return 0


def pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def write_doc(
    fitted: dict[str, dict[str, float]],
    table: dict[str, dict[str, dict[str, float]]],
    open_errors: dict[str, dict[str, float]],
    open_ray: dict[str, dict[str, float]],
    pp_ray: dict[str, dict[str, float]],
    seconds: dict[str, float],
    leaves: dict[str, str],
) -> None:
    """Rewrites the section of docs/visibility.md between the fit markers."""
    lines = ["<!-- fit:begin (generated by bench/fit_heuristics.py) -->", ""]
    lines += ["Fitted parameters (`HEURISTIC_DEFAULTS` in `python/polarplane/illuminate.py`):", ""]
    lines += ["| method | parameters |", "|---|---|"]
    for m, p in fitted.items():
        lines.append(f"| {m} | " + ", ".join(f"`{k}` = {v:.4g}" for k, v in p.items()) + " |")
    lines += [
        "",
        "Per-leaf relative error of the front sky illuminance, 7/12/18 h pooled "
        "(mean, median and 95th percentile of |rel|, mean signed rel = bias; "
        "|dE|/E_open = mean |E - E_against| / E_open, the error as a share of the "
        "leaf's unoccluded light, which stays meaningful where E_against is tiny). "
        f"Leaves (studied: centre outside every branch): paper {leaves['paper']} (fit), "
        f"conifer {leaves['conifer']}, shrub {leaves['shrub']} (held out). "
        f"Raycast: {HELD_OUT_SAMPLES[0]} x "
        f"{HELD_OUT_SAMPLES[1]}, seed 0.",
        "",
        "| method | preset | against | mean | median | p95 | bias | \\|dE\\|/E_open |",
        "|---|---|---|---|---|---|---|---|",
    ]

    def row(name: str, preset: str, against: str, e: dict[str, float]) -> str:
        return (
            f"| {name} | {preset} | {against} | {pct(e['mean'])} | {pct(e['median'])} | "
            f"{pct(e['p95'])} | {pct(e['bias'])} | {pct(e['open_mean'])} |"
        )

    for p in leaves:
        lines.append(row("open (V = 1)", p, "polar_plane", open_errors[p]))
        if p in open_ray:
            lines.append(row("open (V = 1)", p, "raycast", open_ray[p]))
            lines.append(row("polar_plane", p, "raycast", pp_ray[p]))
    for m, rows in table.items():
        for key, e in rows.items():
            preset, against = key.split(" vs ")
            tag = " (fit)" if preset == "paper" and "unfitted" not in against else ""
            lines.append(row(m, preset + tag, against, e))
    lines += [
        "",
        "Cost on the paper preset, 3268 leaves, 3 hours, on this shared 2-core machine "
        f"(load average {os.getloadavg()[0]:.1f} at the end): each heuristic's factor alone "
        "(best of 3), against the exact method's masks; and whole `illuminate` calls:",
        "",
        "| method | seconds |",
        "|---|---|",
    ]
    for k, v in seconds.items():
        lines.append(f"| {k} | {v:.4g} |")
    lines += ["", "<!-- fit:end -->"]
    text = DOC.read_text()
    a = text.index("<!-- fit:begin")
    b = text.index("<!-- fit:end -->") + len("<!-- fit:end -->")
    DOC.write_text(text[:a] + "\n".join(lines) + text[b:])


if __name__ == "__main__":
    sys.exit(main())
