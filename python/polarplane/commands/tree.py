"""``polarplane tree``: grow a tree from a preset or an L-system and write it.

    polarplane tree --preset paper --seed 1 -o tree.glb
    polarplane tree --grammar my.lsys --seed 3 --level 1 -o my.obj

Prints the tree's statistics (leaves, branches, leaf area, height, crown
bounding box) and writes the mesh (.obj, .ply or .glb) and, beside it, a
preview picture (``tree.png`` for ``tree.glb``): orthographic side and top
views with leaves as green polygons and branches as brown lines.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import LSystemSyntaxError, ParameterError
from ..plant import Plant, presets, read_grammar, tree

__all__ = ["add_parser", "draw_preview", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "tree",
        help="grow a tree from an L-system, print its statistics, write its mesh and a preview",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    source = p.add_mutually_exclusive_group()
    source.add_argument(
        "--preset",
        default="paper",
        help=f"preset tree, one of {', '.join(presets())} (default: paper)",
    )
    source.add_argument(
        "--grammar", type=Path, help="an L-system file in the .lsys format (docs/lsystem.md)"
    )
    p.add_argument("--seed", type=int, default=1, help="random seed (integer, default 1)")
    p.add_argument(
        "--level",
        type=int,
        default=0,
        help="level of detail [-], 0 to 16 (0 = full; each level about halves the leaves; "
        "default 0)",
    )
    p.add_argument(
        "-o",
        "--output",
        type=Path,
        default=Path("tree.glb"),
        help="mesh file to write, .obj .ply or .glb (coordinates in m; default tree.glb)",
    )
    p.add_argument(
        "--no-preview", action="store_true", help="do not write the preview picture (.png)"
    )
    p.set_defaults(run=run)
    return p


def draw_preview(plant: Plant, path: Path, title: str = "") -> Path:
    """Orthographic side (looking north) and top views of ``plant`` as a PNG [m axes]."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PolyCollection

    fig, axes = plt.subplots(1, 2, figsize=(11, 5.5), constrained_layout=True)
    base = plant.branch_transforms[:, :3, 3]
    tops = plant.branch_tops()
    dpi = 110
    views = [
        ("side view (looking north)", (0, 2), "x east [m]", "z up [m]"),
        ("top view", (0, 1), "x east [m]", "y north [m]"),
    ]
    for ax, (name, (a, b), xl, yl) in zip(axes, views, strict=True):
        if len(plant.leaf_areas):
            polys = plant.leaf_vertices[:, :, [a, b]]
            shade = 0.35 + 0.4 * np.abs(plant.leaf_normals[:, 2 if b == 2 else 1])
            colors = np.stack([0.15 * shade, 0.55 * shade + 0.2, 0.12 * shade], axis=1)
            ax.add_collection(
                PolyCollection(
                    list(polys), facecolors=colors, edgecolors="none", alpha=0.85, zorder=2
                )
            )
        lo, hi = plant.crown_bounds()
        pts = [lo, hi, np.zeros(3)]
        if len(tops):
            pts += [tops.min(axis=0), tops.max(axis=0)]
        allp = np.array(pts)
        ax.set_xlim(allp[:, a].min() - 0.3, allp[:, a].max() + 0.3)
        ax.set_ylim(min(allp[:, b].min(), 0.0) - 0.3, allp[:, b].max() + 0.3)
        if b == 2:
            ax.axhline(0.0, color="#8a7a5a", lw=1.0, zorder=0)
        ax.set_aspect("equal")
        # Branches as lines as wide as their diameter (points per metre of this view).
        fig.canvas.draw()
        points_per_m = ax.bbox.width / np.ptp(ax.get_xlim()) * 72.0 / fig.dpi
        widths = np.maximum(2.0 * plant.branch_base_radii * points_per_m, 0.3)
        if b != 2:
            widths = np.minimum(widths, 1.5)  # vertical trunks seen end-on: no blobs
        segs = np.stack([base[:, [a, b]], tops[:, [a, b]]], axis=1)
        order = np.argsort(widths)  # thick branches last, on top
        if len(segs):
            ax.add_collection(
                LineCollection(
                    list(segs[order]), linewidths=widths[order], colors="#6b4423", zorder=1
                )
            )
        ax.set_title(name)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def run(args: argparse.Namespace) -> int:
    """Run ``polarplane tree``: grow, print the statistics, write the mesh and the preview.

    The steps are shown on stderr (the statistics table goes to stdout); bad
    options are refused before anything is grown, naming the option.
    """
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from ..mesh_io import FORMATS

    if args.output.suffix.lower() not in FORMATS:
        raise ParameterError(
            f"--output: extension {args.output.suffix!r} of {str(args.output)!r} "
            f"is not one of {', '.join(FORMATS)}"
        )
    if args.level < 0 or args.level > 16:
        raise ParameterError(f"--level: must be a whole number in [0, 16], got {args.level}")
    # The folder made (or refused) before the tree is grown.
    try:
        args.output.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ParameterError(
            f"--output: cannot make the folder of {str(args.output)!r}: {err.strerror or err}"
        ) from None
    status = Console(stderr=True)
    if args.grammar is not None:
        text = read_grammar(args.grammar, "--grammar")
        name = args.grammar.name
        with status.status(f"growing {escape(name)}"):
            try:
                plant = Plant.from_lsystem(text, seed=args.seed)
            except LSystemSyntaxError as err:
                raise LSystemSyntaxError(f"{args.grammar}: {err}") from None
        plant.source = str(args.grammar)
    else:
        name = f"preset {args.preset}"
        with status.status(f"growing {escape(name)}"):
            plant = tree(args.preset, seed=args.seed)
    if args.level:
        with status.status(f"level of detail {args.level}"):
            plant = plant.level(args.level)
    s = plant.stats()
    table = Table(title=escape(f"{name}, seed {args.seed}, level {args.level}"))
    table.add_column("quantity")
    table.add_column("value", justify="right")
    table.add_row("leaves", f"{s.leaves}")
    table.add_row("branches", f"{s.branches}")
    table.add_row("clusters", f"{s.clusters}")
    table.add_row(escape("leaf area [m^2]"), f"{s.leaf_area_m2:.2f}")
    table.add_row(escape("height [m]"), f"{s.height_m:.2f}")
    box = " .. ".join(
        "(" + ", ".join(f"{v:.2f}" for v in c) + ")" for c in (s.crown_min, s.crown_max)
    )
    table.add_row(escape("crown bounding box [m]"), box)
    console = Console()
    console.print(table)
    with status.status(f"writing {escape(str(args.output))}"):
        out = plant.save(args.output)
    leaves_only = out.suffix.lower() == ".ply" and len(plant.branch_ids)
    note = " (leaves only: .ply holds no branches; .obj and .glb do)" if leaves_only else ""
    console.print(f"wrote {escape(str(out))}{note}")
    if not args.no_preview:
        with status.status("drawing the preview"):
            png = draw_preview(plant, out.with_suffix(".png"), title=f"{name}, seed {args.seed}")
        console.print(f"wrote {escape(str(png))}")
    return 0
