"""Running a scene file: light the plant with each method, render the day, write the report.

:func:`run_scene` takes a :class:`~polarplane.scene_file.SceneSpec` (a scene
file, or the demo's embedded one) and writes under its output folder:

- ``frames/hour_HHMM.png``: one 1024 x 768 (by default) frame per solar hour,
  lit by the scene's method, all with ONE exposure (chosen on the brightest
  hour), so dawn is darker than noon;
- ``methods/noon_<method>.png``: the tree at the hour nearest noon lit by
  each compared method, captioned with the time and the method's cost (the
  analogues of the paper's Figs. 2 to 6);
- ``fig7_strip.png``: the ``strip`` hours side by side (Fig. 7);
- ``day.gif``: the frames as an animation (Pillow);
- ``plots/``: illuminance over the day of the sunlit and the shaded part of
  the crown, a histogram of the leaves' sky view factor, each method's error
  against the reference per hour, a map of the ground's daily light over
  open ground's (``ground_light.png``);
- ``leaves.parquet``, ``leaves.csv``: the per-leaf table (``light.to_parquet``);
  ``ground_daily.parquet``, ``ground_daily.csv``: one row per ground vertex
  over the day (``light.ground_daily_dataframe``);
- ``tree.glb``: leaves, branches and ground with per-hour vertex colours
  (:func:`polarplane.export.save_lit_glb`);
- ``sky/``: the sky job of ``polarplane sky`` (fisheye skies, the day's sky light);
- ``run.json`` and ``index.html``: times, errors per method, the parameters,
  version, seeds and command line.

Files that the previous run into the folder wrote (as its ``run.json``
lists them) and this run does not write again are removed, so the folder
holds one run; nothing else in it is touched. Progress is shown with rich on
stderr throughout.
"""

from __future__ import annotations

import html
import json
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
from numpy.typing import NDArray

from . import __version__
from ._checks import json_finite
from ._csv import metadata_path, write_csv
from .errors import ParameterError
from .scene_file import PlantSpec, SceneSpec

__all__ = [
    "METHOD_NAMES",
    "RunResult",
    "build_plant",
    "build_scene",
    "camera_for",
    "method_errors",
    "method_label",
    "percent",
    "plant_of",
    "run_scene",
]

#: Display names of the methods, as the paper calls them.
METHOD_NAMES = {
    "v1": "Visibility_1",
    "v2": "Visibility_2",
    "v3": "Visibility_3",
    "polar_plane": "Visibility_PolarPlane",
    "raycast": "ray casting (reference)",
}


def method_label(method: str) -> str:
    """A method as plots and captions show it: the name the API, the command
    line and the tables use, then the paper's, e.g. "v1 (Visibility_1)"."""
    if method == "raycast":
        return "raycast (reference)"
    paper = METHOD_NAMES.get(method)
    return f"{method} ({paper})" if paper else method


@dataclass
class RunResult:
    """What :func:`run_scene` made: the lights per method, the files, timings [s], errors."""

    spec: SceneSpec
    folder: Path
    lights: dict[str, Any]
    files: dict[str, Path] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)
    errors: dict[str, dict[str, Any]] = field(default_factory=dict)
    exposure: float = 0.0
    render_seconds: list[float] = field(default_factory=list)
    #: Files of the previous run into the folder (its run.json's) that this
    #: run did not write again, and so removed.
    removed: list[Path] = field(default_factory=list)


def _previous_files(out: Path) -> set[Path]:
    """The files inside ``out`` that the last polarplane run into it recorded
    in its run.json (none without a readable one written by polarplane).
    Links are skipped, so neither a link nor what it points to is removed."""
    try:
        record = json.loads((out / "run.json").read_text(encoding="utf-8"))
        if "polarplane" not in record:
            return set()
        names = [*record["files"].values(), *record.get("other_files", [])]
    except (OSError, ValueError, KeyError, AttributeError, TypeError):
        return set()
    root = out.resolve()
    found = set()
    for name in names:
        p = out / str(name)
        if p.is_symlink():
            continue
        r = p.resolve()
        if r.is_relative_to(root) and r != root and r.is_file():
            found.add(r)
    return found


# --- the scene ---------------------------------------------------------------------------


def build_plant(spec: SceneSpec) -> Any:
    """The plant of ``spec.plant``: see :func:`plant_of`."""
    return plant_of(spec.plant)


def plant_of(p: PlantSpec) -> Any:
    """The plant of ``p`` (preset, grammar file or mesh), at its level of
    detail; an orchard block of them (``pp.orchard``) with ``orchard``."""
    from .plant import Plant, orchard, read_grammar, tree

    mesh = Plant.load(p.mesh) if p.mesh is not None else None

    def grow(seed: int) -> Plant:
        if p.preset is not None:
            return tree(p.preset, seed=seed)
        if p.grammar is not None:
            plant = Plant.from_lsystem(read_grammar(p.grammar), seed=seed)
            plant.source = str(p.grammar)
            return plant
        assert mesh is not None
        return mesh

    if p.orchard is not None:
        rows, columns = p.orchard
        if p.identical:  # one plant for every tree, unturned
            one = grow(p.seed)
            return orchard(
                one,
                rows,
                columns,
                p.spacing,
                p.seed,
                p.level,
                turn=False,
                row_azimuth=p.row_azimuth,
            )
        return orchard(
            grow, rows, columns, p.spacing, seed=p.seed, level=p.level, row_azimuth=p.row_azimuth
        )
    plant = grow(p.seed)
    return plant.level(p.level) if p.level else plant


def build_scene(spec: SceneSpec, plant: Any = None) -> Any:
    """The ``pp.Scene`` of ``spec``: site, day, hours, sky and calibration, plant, ground."""
    from .ground import Ground
    from .scene import Scene
    from .sun import Site

    g = spec.ground
    ground = Ground(
        extent=g.extent,
        resolution=g.resolution,
        perturbation=g.perturbation,
        height_jitter=g.height_jitter,
        seed=g.seed,
    )
    return Scene(
        site=Site(spec.latitude, spec.longitude, spec.elevation),
        plant=build_plant(spec) if plant is None else plant,
        ground=ground,
        day_of_year=spec.day_of_year,
        year=spec.year,
        solar_times=list(spec.solar_times),
        turbidity=spec.sky.turbidity,
        ground_albedo=g.albedo,
        sky_calibration=spec.sky.calibration,
    )


def _illuminate(
    scene: Any, method: str, spec: SceneSpec, progress: Callable[..., None] | None = None
) -> Any:
    """``pp.illuminate`` with the scene file's polar plane and ray-cast strata;
    each method computes its own masks, so the report's times compare."""
    from .illuminate import illuminate

    return illuminate(
        scene,
        method=method,
        rings=spec.rings,
        sectors=spec.sectors,
        mask_samples=spec.mask_samples,
        raycast_samples=spec.raycast_samples,
        sun_disc=spec.sun_disc,
        progress=progress,
        reuse_masks=False,
    )


# --- numbers -------------------------------------------------------------------------------


def _total_front(light: Any) -> NDArray[np.float64]:
    """(L, H) total illuminance on the leaves' front faces [lux]."""
    return np.asarray(light.front_xyz, dtype=np.float64)[..., 1]


def method_errors(light: Any, reference: Any) -> dict[str, Any]:
    """Errors of ``light`` against ``reference`` over the leaves' front faces.

    For the total (sky + sun + ground-reflected), the sky and the sun
    illuminance [lux], over the daylight hours (open ground illuminance > 0):
    the relative RMS error ``sqrt(mean((E - E_ref)^2)) / mean(E_ref)`` and
    the relative bias ``mean(E - E_ref) / mean(E_ref)`` over all leaves and
    hours [-]; per hour, the relative RMS error of the total (H,) [-].
    """
    day = np.asarray(reference.open_ground_illuminance) > 0
    out: dict[str, Any] = {}
    pairs = {
        "total": (_total_front(light), _total_front(reference)),
        "sky": (np.asarray(light.sky_illuminance), np.asarray(reference.sky_illuminance)),
        "sun": (np.asarray(light.sun_illuminance), np.asarray(reference.sun_illuminance)),
    }
    for name, (e, r) in pairs.items():
        e, r = e[:, day], r[:, day]
        scale = float(np.mean(r)) if r.size else 0.0
        if scale > 0:
            out[f"{name}_rel_rmse"] = float(np.sqrt(np.mean((e - r) ** 2)) / scale)
            out[f"{name}_rel_bias"] = float(np.mean(e - r) / scale)
        else:
            out[f"{name}_rel_rmse"] = out[f"{name}_rel_bias"] = float("nan")
    e, r = _total_front(light), _total_front(reference)
    if len(r) == 0:  # a plant without leaves: nothing to compare
        out["total_rel_rmse_per_hour"] = [None] * r.shape[1]
        return out
    mean_r = r.mean(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        per_hour = np.sqrt(((e - r) ** 2).mean(axis=0)) / mean_r
    out["total_rel_rmse_per_hour"] = [
        float(x) if mean_r[i] > 0 else None for i, x in enumerate(per_hour)
    ]
    return out


# --- images ---------------------------------------------------------------------------------


def _caption(image: NDArray[np.uint8], lines: list[str]) -> Any:
    """The image with a dark caption band of ``lines`` at its bottom (a PIL image); the
    text shrinks (down to 6 px) to fit the image's width with its margins."""
    from PIL import Image, ImageDraw, ImageFont

    h, w = image.shape[:2]
    size = max(10, round(h / 32))
    font = ImageFont.load_default(size=size)
    while size > 6 and max(font.getlength(t) for t in lines) > w - size:
        size -= 1
        font = ImageFont.load_default(size=size)
    band = round(size * 1.35 * len(lines) + size * 0.6)
    out = Image.new("RGB", (w, h + band), (24, 24, 24))
    out.paste(Image.fromarray(image), (0, 0))
    draw = ImageDraw.Draw(out)
    for k, text in enumerate(lines):
        draw.text(
            (round(size * 0.5), h + round(size * 0.3 + k * size * 1.35)),
            text,
            fill=(235, 235, 235),
            font=font,
        )
    return out


def _resize(image: Any, size: tuple[int, int]) -> Any:
    """A display-sRGB PIL image resized (Lanczos) in linear light, as light adds up: in the
    8-bit sRGB values a fine pattern of sunlit leaves and dark gaps comes out too dark."""
    from PIL import Image

    from .colour import linear_srgb_to_srgb

    a = np.asarray(image.convert("RGB"), dtype=np.float64) / 255.0
    linear = np.where(a <= 0.04045, a / 12.92, ((a + 0.055) / 1.055) ** 2.4)  # IEC 61966-2-1
    channels = [
        np.asarray(
            Image.fromarray(linear[..., k].astype(np.float32), mode="F").resize(
                size, Image.Resampling.LANCZOS
            )
        )
        for k in range(3)
    ]
    shown = linear_srgb_to_srgb(np.clip(np.stack(channels, axis=-1), 0.0, 1.0))
    return Image.fromarray(np.round(shown * 255.0).astype(np.uint8))


def _hhmm(hour: float) -> str:
    minutes = round(hour * 60)
    return f"{minutes // 60:d}:{minutes % 60:02d}"


def camera_for(spec: SceneSpec, plant: Any) -> Any:
    """The :class:`~polarplane.render.Camera` of ``spec.camera``; without a position or target,
    one framing the plant from the south-south-east (see docs/scenes.md). A view straight down
    or up has north at the top of the image (up +y), any other the world's up (+z)."""
    from .render import Camera

    c = spec.camera
    target, position = c.target, c.position
    if target is None or position is None:
        lo, hi = plant.crown_bounds()
        height = float(max(hi[2], 1e-3))
        centre = np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * height])
        radius = float(max(np.max(hi - lo) / 2, height / 2))
        # Far enough for the plant's height and crown to fill ~60 % of the image height.
        dist = 1.6 * radius / np.tan(np.radians(c.fov_deg) / 2)
        view = np.array([np.sin(np.radians(13.0)), -np.cos(np.radians(13.0)), 0.15])
        t = centre if target is None else np.asarray(target, dtype=float)
        p = t + dist * view / np.linalg.norm(view) if position is None else np.asarray(position)
        target = (float(t[0]), float(t[1]), float(t[2]))
        position = (float(p[0]), float(p[1]), float(p[2]))
    # A view straight down or up has no "up" in +z (the file has no up key): north at the top.
    f = np.subtract(target, position, dtype=float)
    up = (0.0, 1.0, 0.0) if np.hypot(f[0], f[1]) <= 1e-6 * np.linalg.norm(f) else (0.0, 0.0, 1.0)
    return Camera(
        position=position,
        target=target,
        up=up,
        fov_deg=c.fov_deg,
        width=c.width,
        height=c.height,
    )


# --- plots ----------------------------------------------------------------------------------


def _plots(folder: Path, spec: SceneSpec, light: Any, errors: dict[str, Any]) -> dict[str, Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    hours = np.asarray(light.hours, dtype=np.float64)
    noon = int(np.argmin(np.abs(hours - 12.0)))
    # What each leaf receives: both faces (a leaf's front is only its vertex
    # order), and sunlit when the sun reaches either face.
    both = light.info.get("back_faces", True)
    total = np.asarray(light.total_illuminance if both else _total_front(light))
    sun = np.asarray(light.sun_illuminance)[:, noon]
    if both:
        sun = sun + np.asarray(light.back_sun_illuminance)[:, noon]
    sunlit = sun > 0

    # Illuminance over the day: the crown part sunlit at noon against the shaded part.
    fig, ax = plt.subplots(figsize=(7, 5.0), dpi=110)
    for mask, name, col in (
        (sunlit, "sunlit at noon", "#d98c1a"),
        (
            ~sunlit,
            "no sun at noon on either face" if both else "shaded at noon",
            "#2a6f97",
        ),
    ):
        if not mask.any():
            continue
        part = total[mask]
        ax.plot(
            hours, part.mean(axis=0), color=col, lw=2, label=f"{name} ({mask.sum()} leaves): mean"
        )
        ax.fill_between(
            hours,
            np.percentile(part, 25, axis=0),
            np.percentile(part, 75, axis=0),
            color=col,
            alpha=0.25,
            label=f"{name}: 25-75 %",
        )
    ax.plot(
        hours,
        np.asarray(light.open_ground_illuminance),
        "k--",
        lw=1,
        label="open horizontal ground",
    )
    ax.set_xlabel("solar time [h]")
    ax.set_ylabel(
        "illuminance on both leaf faces, summed [lux]"
        if both
        else "illuminance on the leaf front face [lux]"
    )
    ax.set_title(f"Leaves over the day ({method_label(spec.method)})")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    files["plot_day"] = folder / "illuminance_day.png"
    fig.savefig(files["plot_day"])
    plt.close(fig)

    # Sky view factor histogram.
    fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
    svf = np.asarray(light.sky_view_factor, dtype=np.float64)
    ax.hist(svf, bins=40, range=(0, 1), color="#4a8c3a")
    ax.set_xlabel("sky view factor of the leaf front face [-]")
    ax.set_ylabel("leaves")
    mean = f"mean {svf.mean():.3f}, " if len(svf) else ""
    ax.set_title(f"Sky view factor ({mean}{len(svf)} leaves)")
    fig.tight_layout()
    files["plot_svf"] = folder / "sky_view_factor.png"
    fig.savefig(files["plot_svf"])
    plt.close(fig)

    # The light on the ground over the day: the tree's shadow as data.
    if light.info.get("ground", True) and len(hours) >= 2:
        files["plot_ground"] = _ground_plot(folder / "ground_light.png", spec, light, plt)

    # Each method's error against the reference, per hour.
    if len(errors) > 1:
        fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
        lowest = np.inf
        # Marker and line style differ per method: the heuristics' curves lie
        # within a few per cent of each other and would hide one another.
        styles = iter([("o", "-"), ("s", "--"), ("^", ":"), ("D", "-."), ("v", "-")] * 4)
        for m, err in errors.items():
            if m == spec.reference:
                continue
            y = np.array([np.nan if v is None else 100 * v for v in err["total_rel_rmse_per_hour"]])
            marker, line = next(styles)
            ax.plot(hours, y, marker=marker, linestyle=line, markersize=5, label=method_label(m))
            if np.any(np.isfinite(y)):
                lowest = min(lowest, float(np.nanmin(y)))
        ax.set_xlabel("solar time [h]")
        ax.set_ylabel(f"relative RMS error against {spec.reference} [%]")
        ax.set_title("Total illuminance on the leaves: error per method")
        if np.isfinite(lowest) and lowest > 0:
            ax.set_yscale("log")
        ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.0, 0.5))
        ax.grid(alpha=0.3, which="both")
        fig.tight_layout()
        files["plot_errors"] = folder / "method_errors.png"
        fig.savefig(files["plot_errors"])
        plt.close(fig)
    return files


def _ground_plot(path: Path, spec: SceneSpec, light: Any, plt: Any) -> Path:
    """A map of each ground vertex's daily light over open ground's
    (:meth:`Illumination.ground_daily_dataframe`), seen from above, north up."""
    import matplotlib.tri as mtri

    day = light.ground_daily_dataframe()
    day = day[day["sky_view_factor"] > 0]  # not those inside the trunk (docs/illumination.md)
    x, y, share = day["x_m"].to_numpy(), day["y_m"].to_numpy(), day["open_share"].to_numpy()
    fig, ax = plt.subplots(figsize=(6.4, 5.4), dpi=110)
    tri = mtri.Triangulation(x, y)
    shown = ax.tripcolor(tri, share, shading="gouraud", cmap="viridis", vmin=0.0, vmax=1.0)
    half = bool(np.nanmin(share) < 0.5 < np.nanmax(share))
    if half:
        ax.tricontour(tri, share, levels=[0.5], colors="white", linewidths=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x, east [m]")
    ax.set_ylabel("y, north [m]")
    hours = np.asarray(light.hours, dtype=np.float64)
    ax.set_title(
        f"Light on the ground, {hours[0]:g}-{hours[-1]:g} h ({method_label(spec.method)})\n"
        f"open ground {light.open_daily_integral('par'):.1f} mol m$^{{-2}}$ d$^{{-1}}$ of PAR"
        + ("; white: half of it" if half else f"; the least {np.nanmin(share):.2f} of it"),
        fontsize=10,
    )
    bar = fig.colorbar(shown, ax=ax, shrink=0.85)
    bar.set_label("daily light integral over open ground's [-]")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


# --- the report -----------------------------------------------------------------------------


_CSS = (
    "body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}"
    "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.3em .6em;"
    "text-align:right}td:first-child,th:first-child{text-align:left}"
    "figure{display:inline-block;width:32%;margin:0 .5% 1em}figcaption{font-size:.9em}"
    "pre{background:#f4f4f4;padding:1em;overflow:auto;font-size:.8em}"
)


def percent(v: Any, signed: bool = False) -> str:
    """The fraction ``v`` as a percentage to two decimals (with its sign when
    ``signed``), or "" when there is none (None or not finite)."""
    if v is None or not np.isfinite(v):
        return ""
    return f"{100 * v:+.2f} %" if signed else f"{100 * v:.2f} %"


def _reference_noise(spec: SceneSpec) -> str:
    """The report's sentence on the ray-cast reference's own noise ("" when
    the reference is another method): the errors include it."""
    if spec.reference != "raycast":
        return ""
    a, b = spec.raycast_samples
    return (
        f"The reference casts {a} x {b} = {a * b} stratified rays per leaf face"
        " with one seed, so these errors include its own noise: docs/accuracy.md"
        " measures it per leaf (about 2.4 % at 32 x 64 on the paper tree, 0.4 %"
        " at 128 x 256) and compares the methods against 8 seeds of 128 x 256."
    )


def _html(result: RunResult, command: str) -> str:
    spec, folder = result.spec, result.folder

    def rel(p: Path) -> str:
        return html.escape(str(p.relative_to(folder)))

    def img(key: str, alt: str, width: str = "100%") -> str:
        p = result.files.get(key)
        return (
            f'<img src="{rel(p)}" alt="{html.escape(alt)}" style="max-width:{width}">' if p else ""
        )

    rows, timed = [], []  # per method: with the errors; the name and time only
    for m in result.lights:
        err = result.errors.get(m, {})

        def pct(key: str, err: dict[str, Any] = err) -> str:
            return percent(err.get(key), signed="bias" in key)

        timed.append(
            f"<tr><td>{html.escape(METHOD_NAMES.get(m, m))}</td><td><code>{m}</code></td>"
            f"<td>{result.seconds['illuminate_' + m]:.2f}</td>"
        )
        rows.append(
            f"{timed[-1]}<td>{pct('total_rel_rmse')}</td><td>{pct('total_rel_bias')}</td>"
            f"<td>{pct('sky_rel_rmse')}</td><td>{pct('sun_rel_rmse')}</td></tr>"
        )
    methods = "".join(
        f"<figure>{img('method_' + m, m)}"
        f"<figcaption>{html.escape(method_label(m))}</figcaption></figure>"
        for m in result.lights
        if "method_" + m in result.files
    )
    frames = "".join(
        f'<a href="{rel(p)}"><img src="{rel(p)}" alt="{k}" style="width:16%"></a>'
        for k, p in result.files.items()
        if k.startswith("frame_")
    )
    downloads = "".join(
        f'<li><a href="{rel(result.files[k])}">{rel(result.files[k])}</a></li>'
        for k in (
            "table_parquet",
            "table_csv",
            "ground_parquet",
            "ground_csv",
            "gaps_table",
            "gltf",
            "run_json",
        )
        if k in result.files
    )
    timing = "".join(
        f"<tr><td>{html.escape(k)}</td><td>{v:.2f}</td></tr>" for k, v in result.seconds.items()
    )
    compared = [m for m in result.errors if m != spec.reference]
    per_hour = ""
    if compared:
        head = "".join(f"<th>{html.escape(m)}</th>" for m in compared)
        body = []
        for i, h in enumerate(spec.solar_times):
            cells = []
            for m in compared:
                v = result.errors[m]["total_rel_rmse_per_hour"][i]
                cells.append(f"<td>{'' if v is None else f'{100 * v:.2f} %'}</td>")
            body.append(f"<tr><td>{_hhmm(h)}</td>{''.join(cells)}</tr>")
        per_hour = (
            "<p>Per hour, the relative RMS error of the total on the front faces:</p>"
            f"<table><tr><th>solar time</th>{head}</tr>{''.join(body)}</table>"
        )
    skies = "".join(
        f'<img src="{rel(p)}" alt="{k}" style="width:{"48%" if "over_day" in k else "16%"}">'
        for k, p in result.files.items()
        if k.startswith("sky_")
    )
    params = html.escape(json.dumps(spec.to_dict(), indent=2))
    n_leaves = len(next(iter(result.lights.values())).sky_view_factor)
    label = html.escape(spec.plant.label)
    hours = ", ".join(_hhmm(h) for h in spec.solar_times)
    calibration = html.escape(str(spec.sky.calibration))
    parts = [
        '<!doctype html>\n<html lang="en"><head><meta charset="utf-8">',
        f"<title>polarplane: {label}</title><style>{_CSS}</style></head><body>",
        "<h1>Natural illumination of a tree over a day</h1>",
        f"<p>Plant {label} ({n_leaves} leaves) at {abs(spec.latitude):.5f}&deg;"
        f" {'N' if spec.latitude >= 0 else 'S'}, {abs(spec.longitude):.5f}&deg;"
        f" {'E' if spec.longitude >= 0 else 'W'}, day {spec.day_of_year}, solar hours {hours};",
        f"Preetham sky T = {spec.sky.turbidity:g}, calibration {calibration};",
        f"polar plane {spec.rings} x {spec.sectors}. Frames lit with <code>{spec.method}</code>;",
        f"one exposure ({result.exposure:.4g} m&sup2;/cd) for every hour, so dawn is darker",
        "than noon.</p>",
        f"<h2>The day</h2>{img('gif', 'the day')}",
        f"<h2>Side by side (Fig. 7)</h2>{img('strip', 'strip')}",
        *(
            [
                f"<h2>Noon, lit with each method (Figs. 2 to 6)</h2>{methods}",
                "<h2>Times and errors per method</h2>",
                "<p>Errors of the total (sky + sun + ground-reflected), sky and sun illuminance",
                f"on the leaves' front faces against <code>{spec.reference}</code>, over all",
                "leaves and daylight hours: relative RMS error sqrt(mean((E &minus;",
                "E<sub>ref</sub>)&sup2;)) / mean(E<sub>ref</sub>) and relative bias mean(E",
                "&minus; E<sub>ref</sub>) / mean(E<sub>ref</sub>).",
                _reference_noise(spec),
                "</p>",
                "<table><tr><th>method</th><th>name</th><th>illumination [s]</th>",
                "<th>total RMSE</th><th>total bias</th><th>sky RMSE</th><th>sun RMSE</th></tr>",
                "".join(rows),
                "</table>",
                per_hour,
            ]
            if compared
            else [
                # One method lit: nothing to compare, only its time.
                f"<h2>Noon</h2>{methods}",
                "<table><tr><th>method</th><th>name</th><th>illumination [s]</th></tr>",
                "".join(f"{r}</tr>" for r in timed),
                "</table>",
            ]
        ),
        "<h2>Plots</h2>",
        img("plot_day", "day", "49%"),
        img("plot_errors", "errors", "49%"),
        img("plot_svf", "svf", "49%"),
        img("plot_ground", "ground", "49%"),
        *(
            [
                "<h2>Gaps: the sky seen through the tree</h2><p>Virtual hemispherical",
                "photographs (<code>pp.gap_fraction</code>, the exact polar-plane rays)",
                "looking up from the points of <code>[output] gaps</code> (the first six",
                "pictured): plant black, sky white, north at the top and east on the left;",
                "every point's gap fraction per ring in <code>gaps.csv</code>",
                "(docs/visibility.md).</p>",
                img("gaps_photos", "gaps"),
            ]
            if "gaps_photos" in result.files
            else []
        ),
        f"<h2>Every hour</h2><p>{frames}</p>",
        "<h2>The sky</h2><p>Fisheye skies looking up (north top, east left), one exposure for",
        f"the day, and the sky's illuminance over the day (docs/sky.md).</p><p>{skies}</p>",
        f"<h2>Files</h2><ul>{downloads}</ul>",
        f"<h2>Stage times [s]</h2><table>{timing}</table>",
        f"<h2>What made this</h2><p>polarplane {html.escape(__version__)},",
        f"Python {platform.python_version()}, command <code>{html.escape(command)}</code>,",
        f"scene file <code>{html.escape(spec.source)}</code>, plant seed {spec.plant.seed},",
        f"ground seed {spec.ground.seed}, render seed {spec.camera.seed}.</p>",
        f"<pre>{params}</pre></body></html>",
    ]
    return "\n".join(parts) + "\n"


def _no_daylight(spec: SceneSpec) -> NoReturn:
    """Refuses a scene whose solar times are all at night: nothing to see."""
    raise ParameterError(
        f"{spec.source}: [time] solar_times = {list(spec.solar_times)!r}: must include"
        f" an hour of daylight (the sun is down at every one on day {spec.day_of_year})"
    )


# --- the run's stages ----------------------------------------------------------------------


@dataclass
class _Frames:
    """The rendered frames: the day's one exposure [m^2 cd^-1], the main
    method's tone-mapped image per hour index, and seconds per frame."""

    exposure: float
    hour_images: dict[int, NDArray[np.uint8]]
    render_seconds: list[float]
    #: The PNG text chunks of an image of a method at some hour indices.
    made_by: Callable[[str, list[int]], dict[str, str]]


def _light_methods(
    scene: Any, spec: SceneSpec, methods: list[str], progress: Any, seconds: dict[str, float]
) -> dict[str, Any]:
    """Each method's light of ``scene``, timed into ``seconds["illuminate_<m>"]``."""
    task = progress.add_task("illumination per method", total=len(methods))
    lights: dict[str, Any] = {}
    for m in methods:
        progress.update(task, description=f"illumination: {m}")
        t0 = time.perf_counter()

        def say(msg: str, done: float | None = None, m: str = m) -> None:
            share = "" if done is None else f" {100 * done:.0f} %"
            progress.update(task, description=f"illumination: {m}: {msg}{share}")

        lights[m] = _illuminate(scene, m, spec, say)
        seconds[f"illuminate_{m}"] = time.perf_counter() - t0
        progress.advance(task)
    progress.update(task, description="illumination per method")
    return lights


def _frame_jobs(
    spec: SceneSpec, methods: list[str], brightest: int, noon: int, n_frames: int
) -> list[tuple[str, int]]:
    """The (method, hour index) frames to make: the method's hours (the
    brightest first, to fix the day's one exposure), then the other methods
    at noon; the main method's noon image is its noon frame."""
    jobs: list[tuple[str, int]] = [(spec.method, brightest)]
    if n_frames:
        jobs += [(spec.method, h) for h in range(n_frames) if h != brightest]
    if spec.output.methods:
        if not n_frames and noon != brightest:
            jobs.append((spec.method, noon))
        jobs += [(m, noon) for m in methods if m != spec.method]
    return jobs


def _render_frames(
    spec: SceneSpec,
    scene: Any,
    lights: dict[str, Any],
    methods: list[str],
    out: Path,
    progress: Any,
    seconds: dict[str, float],
    files: dict[str, Path],
) -> _Frames:
    """Renders the frames and the methods' captioned noon images, saving
    them under ``out`` (named in ``files``), in batches that trace each
    camera ray once (``render_hours``), all at the brightest hour's exposure."""
    from ._checks import hour_label
    from .render import (
        RenderGeometry,
        RenderLight,
        exposure_for,
        render_hours,
        save_png,
        save_srgb_png,
        tone_map,
    )

    o, hours = spec.output, list(spec.solar_times)
    n_frames = len(hours) if o.frames or o.animation or o.strip else 0
    t0 = time.perf_counter()
    geometry = RenderGeometry.from_plant(scene.plant, scene.ground)
    camera = camera_for(spec, scene.plant)
    ground_rgb, leaf_rgb = _albedos(spec, scene)
    seconds["render_geometry"] = time.perf_counter() - t0
    open_ground = np.asarray(lights[spec.method].open_ground_illuminance)
    brightest = int(np.argmax(open_ground))
    if not open_ground[brightest] > 0:
        _no_daylight(spec)
    noon = int(np.argmin(np.abs(np.asarray(hours) - 12.0)))
    jobs = _frame_jobs(spec, methods, brightest, noon, n_frames)
    task = progress.add_task("frames", total=len(jobs))
    t0 = time.perf_counter()
    exposure = 0.0

    def made_by(m: str, at: list[int]) -> dict[str, str]:
        """The PNG text chunks of an image of method ``m`` at hour indices ``at``."""
        return image_record(spec, camera, exposure, m, [hours[h] for h in at])

    shown: dict[tuple[str, int], NDArray[np.uint8]] = {}
    frame_seconds: dict[tuple[str, int], float] = {}
    batch = 6
    for start in range(0, len(jobs), batch):
        part = jobs[start : start + batch]
        frames = render_hours(
            geometry,
            [RenderLight.from_illumination(lights[m], h) for m, h in part],
            camera,
            spp=spec.camera.spp,
            seed=spec.camera.seed,
            ground_albedo=ground_rgb,
            leaf_albedo=leaf_rgb,
        )
        for job, f in zip(part, frames, strict=True):
            if exposure == 0.0:
                exposure = exposure_for(f)  # the brightest hour's frame
            frame_seconds[job] = f.seconds
            shown[job] = tone_map(f, exposure)
            m, h = job
            if m == spec.method and o.frames and n_frames:
                label = hour_label(hours[h])
                files[f"frame_{label}"] = save_png(
                    out / "frames" / f"hour_{label}.png", shown[job], made_by(m, [h])
                )
            progress.advance(task)
    if o.methods:
        for m in methods:
            cap = _caption(
                shown[(m, noon)],
                [
                    f"{method_label(m)}. At {_hhmm(hours[noon])} solar time.",
                    f"Illumination: {seconds[f'illuminate_{m}']:.2f} s;"
                    f" rendering: {frame_seconds[(m, noon)]:.2f} s per frame.",
                ],
            )
            files[f"method_{m}"] = save_srgb_png(
                cap, out / "methods" / f"noon_{m}.png", made_by(m, [noon])
            )
    seconds["render"] = time.perf_counter() - t0
    return _Frames(
        exposure,
        {h: img for (m, h), img in shown.items() if m == spec.method},
        list(frame_seconds.values()),
        made_by,
    )


def image_record(
    spec: SceneSpec, camera: Any, exposure: float, method: str, hours: list[float]
) -> dict[str, str]:
    """What made a rendered image, as PNG text chunks: ``Software`` (polarplane's
    version), ``Source`` (the scene), ``Title`` and ``Comment``, a JSON object
    of the site, day, year, solar times [h], method, sky, plant, exposure
    [m^2/cd] and camera (position and target [m], vertical field of view
    [deg], samples per pixel, seed)."""
    times = ", ".join(_hhmm(h) for h in hours)
    record = {
        "latitude_deg": spec.latitude,
        "longitude_deg": spec.longitude,
        "elevation_m": spec.elevation,
        "day_of_year": spec.day_of_year,
        "year": spec.year,
        "solar_times_h": hours,
        "method": method,
        "turbidity": spec.sky.turbidity,
        "calibration": spec.sky.calibration,
        "ground_albedo": spec.ground.albedo,
        "plant": spec.plant.label,
        "exposure_m2_per_cd": exposure,
        "camera": {
            "position_m": [float(x) for x in camera.position],
            "target_m": [float(x) for x in camera.target],
            "fov_deg": float(camera.fov_deg),
            "spp": spec.camera.spp,
            "seed": spec.camera.seed,
        },
    }
    return {
        "Software": f"polarplane {__version__}",
        "Source": spec.source,
        "Title": (
            f"{method_label(method)} at {times} solar time, day {spec.day_of_year} of "
            f"{spec.year}, {spec.latitude:g} N {spec.longitude:g} E"
        ),
        "Comment": json.dumps(record),
    }


def _albedos(spec: SceneSpec, scene: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The ground's and the leaves' RGB reflectances [-] for images and the .glb."""
    from .render import ground_colour

    ground_rgb = ground_colour(spec.ground.albedo)
    return ground_rgb, np.asarray(scene.leaf_reflectance, dtype=float)


def _save_strip(spec: SceneSpec, frames: _Frames, path: Path) -> Path:
    """The ``strip`` hours' frames side by side, captioned, at most 2048 px wide (Fig. 7)."""
    from PIL import Image

    hours = list(spec.solar_times)
    idx = [hours.index(h) for h in spec.output.strip]
    panels = [_caption(frames.hour_images[i], [f"{_hhmm(hours[i])} solar time"]) for i in idx]
    w = sum(p.width for p in panels)
    strip = Image.new("RGB", (w, panels[0].height))
    x = 0
    for p in panels:
        strip.paste(p, (x, 0))
        x += p.width
    scale = min(1.0, 2048 / w)
    if scale < 1:
        size = (round(w * scale), round(strip.height * scale))
        strip = _resize(strip, size)
    from .render import save_srgb_png

    return save_srgb_png(strip, path, frames.made_by(spec.method, idx))


def _save_animation(spec: SceneSpec, frames: _Frames, path: Path) -> Path:
    """Every hour's frame, captioned, as a GIF at most 640 px wide, half a second each
    (each frame dithered to its own palette of 256 colours)."""
    from PIL import Image

    hours = list(spec.solar_times)
    gif = [
        _caption(
            frames.hour_images[i],
            [f"day {spec.day_of_year}, {_hhmm(hours[i])} solar time ({spec.method})"],
        )
        for i in range(len(hours))
    ]
    scale = min(1.0, 640 / gif[0].width)
    if scale < 1:
        gif = [_resize(g, (round(g.width * scale), round(g.height * scale))) for g in gif]
    # Each frame's own 256 colours, error-diffused: without dithering the sky's smooth
    # gradients fall into flat bands of one palette colour each.
    gif = [
        g.quantize(
            palette=g.quantize(256, method=Image.Quantize.MEDIANCUT),
            dither=Image.Dither.FLOYDSTEINBERG,
        )
        for g in gif
    ]
    path.parent.mkdir(parents=True, exist_ok=True)
    made = frames.made_by(spec.method, list(range(len(hours))))
    gif[0].save(
        path,
        save_all=True,
        append_images=gif[1:],
        duration=500,
        loop=0,
        optimize=True,
        comment="; ".join(made[k] for k in ("Software", "Title", "Comment") if k in made),
    )
    return path


def _save_gaps(
    spec: SceneSpec, scene: Any, out: Path, files: dict[str, Path], progress: Any
) -> None:
    """Virtual hemispherical photographs from the ground points asked for."""
    from .gaps import MAX_PHOTOS, gap_fraction

    task = progress.add_task("gaps", total=len(spec.output.gaps))

    def say(msg: str, done: float | None = None) -> None:
        if done is not None:
            progress.update(task, completed=round(done * len(spec.output.gaps)))

    gaps = gap_fraction(
        scene.plant, spec.output.gaps, rings=spec.rings, sectors=spec.sectors, progress=say
    )
    out.mkdir(parents=True, exist_ok=True)
    files["gaps_table"] = out / "gaps.csv"
    write_csv(gaps.to_dataframe(), files["gaps_table"])  # and gaps.csv.json, its attrs
    files["gaps_photos"] = gaps.save_photos(out / "gaps.png", MAX_PHOTOS)


def _save_exports(
    spec: SceneSpec, scene: Any, light: Any, exposure: float, out: Path, command: str
) -> dict[str, Path]:
    """The per-leaf tables and the lit .glb the output asks for."""
    from .export import save_lit_glb

    o, files = spec.output, {}
    out.mkdir(parents=True, exist_ok=True)
    if "parquet" in o.table:
        files["table_parquet"] = out / "leaves.parquet"
        light.to_parquet(files["table_parquet"])
    if "csv" in o.table:
        files["table_csv"] = out / "leaves.csv"
        light.to_csv(files["table_csv"])
    if light.info.get("ground", True) and light.scene.hours >= 2:
        for kind, write in (("parquet", light.to_parquet), ("csv", light.to_csv)):
            if kind in o.table:
                files[f"ground_{kind}"] = write(out / f"ground_daily.{kind}", "ground_daily")
    if o.gltf:
        ground_rgb, leaf_rgb = _albedos(spec, scene)
        files["gltf"] = save_lit_glb(
            out / "tree.glb",
            light,
            exposure,
            ground_albedo=ground_rgb,
            leaf_albedo=leaf_rgb,
            metadata={
                "generator": f"polarplane {__version__}",
                "method": spec.method,
                "command": command,
            },
        )
    return files


def _sky_job(
    spec: SceneSpec, out: Path, command: str, quiet: bool, files: dict[str, Path]
) -> list[Path]:
    """``polarplane sky``'s job for the scene's site and day under ``out/sky``;
    the images the report shows go into ``files``, the rest are returned."""
    from .commands.sky import run_sky_job
    from .sun import Site

    if not isinstance(spec.sky.calibration, str):
        raise ParameterError(
            f"{spec.source}: [output] sky = true needs [sky] calibration 'clearsky' or"
            f" 'none', got {spec.sky.calibration!r}"
        )
    sky_files = run_sky_job(
        Site(spec.latitude, spec.longitude, spec.elevation),
        spec.day_of_year,
        list(spec.solar_times),
        spec.sky.turbidity,
        spec.sky.calibration,
        spec.output.sky_size,
        out / "sky",
        command=command,
        quiet=quiet,
        year=spec.year,
    )
    other = []
    for p in sky_files:
        if p.name.endswith("_rgb.png") or p.name.endswith("_sky_over_day.png"):
            files[f"sky_{p.stem}"] = p
        else:
            other.append(p)  # written and recorded, not shown in the report
    return other


def _remove_stale(out: Path, previous: set[Path], written: set[Path]) -> list[Path]:
    """Removes what the previous run wrote and this one did not (frames of
    hours no longer asked for, say), and the folders that left empty."""
    removed = sorted(previous - written)
    for p in removed:
        p.unlink(missing_ok=True)
    for folder in sorted({p.parent for p in removed}, key=lambda d: -len(d.parts)):
        if folder != out.resolve() and folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()
    return removed


def run_scene(
    spec: SceneSpec, folder: Path | None = None, command: str = "", quiet: bool = False
) -> RunResult:
    """Runs ``spec`` and writes its outputs under ``folder`` (default ``spec.output.folder``).

    Shows progress with rich on stderr (nothing when ``quiet``). Returns the
    lights, the written files, stage times [s] and the methods' errors.
    """
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    out = Path(spec.output.folder if folder is None else folder)
    o = spec.output
    previous = _previous_files(out)
    t_start = time.perf_counter()
    methods = list(
        dict.fromkeys([spec.method, *spec.compare, spec.reference] if o.methods else [spec.method])
    )
    images = bool(o.frames or o.animation or o.strip)
    progress = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
        console=Console(stderr=True, quiet=quiet),
        transient=False,
    )
    seconds: dict[str, float] = {}
    files: dict[str, Path] = {}
    other: list[Path] = []
    with progress:
        t0 = time.perf_counter()
        task = progress.add_task("scene (plant, ground, skies)", total=1)
        scene = build_scene(spec)
        if not np.any(scene.sun_directions[:, 2] > 0):  # before any sky or light work
            _no_daylight(spec)
        progress.update(task, completed=1)
        seconds["scene"] = time.perf_counter() - t0

        lights = _light_methods(scene, spec, methods, progress, seconds)
        light = lights[spec.method]
        errors: dict[str, Any] = {}
        if spec.reference in lights:
            errors = {m: method_errors(lights[m], lights[spec.reference]) for m in lights}

        frames = _render_frames(spec, scene, lights, methods, out, progress, seconds, files)

        t0 = time.perf_counter()
        if o.strip and images:
            files["strip"] = _save_strip(spec, frames, out / "fig7_strip.png")
        if o.animation and images:
            files["gif"] = _save_animation(spec, frames, out / "day.gif")
        seconds["images"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        if o.plots:
            files.update(_plots(out / "plots", spec, light, errors))
        seconds["plots"] = time.perf_counter() - t0

        if o.gaps:
            t0 = time.perf_counter()
            _save_gaps(spec, scene, out, files, progress)
            seconds["gaps"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        files.update(_save_exports(spec, scene, light, frames.exposure, out, command))
        seconds["exports"] = time.perf_counter() - t0

    if o.sky:
        t0 = time.perf_counter()
        other += _sky_job(spec, out, command, quiet, files)
        seconds["sky"] = time.perf_counter() - t0

    # Each CSV's attrs went to a JSON file beside it: recorded (not shown), so
    # a later run into the folder that writes no CSV removes them too.
    other += [metadata_path(p) for p in files.values() if p.name.endswith((".csv", ".csv.gz"))]
    seconds["total"] = time.perf_counter() - t_start
    result = RunResult(
        spec=spec,
        folder=out,
        lights=lights,
        files=files,
        seconds=seconds,
        errors=errors,
        exposure=frames.exposure,
        render_seconds=frames.render_seconds,
    )
    files["run_json"] = out / "run.json"
    if o.report:
        files["report"] = out / "index.html"
    record = {
        "polarplane": __version__,
        "command": command,
        "scene": spec.to_dict(),
        "exposure_m2_per_cd": frames.exposure,
        "seconds": seconds,
        "render_seconds_per_frame": frames.render_seconds,
        "errors_against_" + spec.reference: errors,
        "files": {k: str(p.relative_to(out)) for k, p in files.items()},
        "other_files": [str(p.relative_to(out)) for p in other],
    }
    written = {p.resolve() for p in [*files.values(), *other]}
    result.removed = _remove_stale(out, previous, written)
    files["run_json"].write_text(json.dumps(json_finite(record), indent=2, allow_nan=False) + "\n")
    if o.report:
        files["report"].write_text(_html(result, command), encoding="utf-8")
    return result
