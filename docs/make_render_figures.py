"""The figures of docs/render.md and the README, from a demo run's output folder.

Run ``polarplane demo --out out`` first, then
``.venv/bin/python docs/make_render_figures.py out``: writes
docs/figures/render_strip.png (7:00, 12:00 and 18:00 side by side, Fig. 7)
and docs/figures/render_methods.png (noon with each method, Figs. 2 to 6),
both scaled down from the demo's images in linear light, as the strip
itself is (``polarplane.report._resize``; nothing is re-rendered); and,
when ``out/orchard`` exists (``polarplane run examples/orchard.toml``),
docs/figures/orchard_strip.png from its strip (docs/lsystem.md).
"""

from __future__ import annotations

import sys
from pathlib import Path

from PIL import Image

from polarplane.report import _resize

FIGURES = Path(__file__).resolve().parent / "figures"
METHODS = ("v1", "v2", "v3", "polar_plane", "raycast")


def _strip(src: Path, dst: Path, width: int = 1536) -> None:
    """``src`` scaled to ``width`` pixels wide, into ``dst``."""
    with Image.open(src) as strip:
        _resize(strip, (width, round(strip.height * width / strip.width))).save(dst)


def main() -> None:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "out")
    FIGURES.mkdir(exist_ok=True)
    _strip(out / "fig7_strip.png", FIGURES / "render_strip.png")
    if (out / "orchard" / "fig7_strip.png").is_file():
        _strip(out / "orchard" / "fig7_strip.png", FIGURES / "orchard_strip.png")
        print(f"wrote {FIGURES / 'orchard_strip.png'}")
    panels = []
    for m in METHODS:
        with Image.open(out / "methods" / f"noon_{m}.png") as im:
            panels.append(_resize(im, (512, round(im.height * 512 / im.width))))
    row = Image.new("RGB", (512 * 3, panels[0].height * 2), (255, 255, 255))
    for i, p in enumerate(panels):
        row.paste(p, ((i % 3) * 512, (i // 3) * p.height))
    row.save(FIGURES / "render_methods.png")
    print(f"wrote {FIGURES / 'render_strip.png'}, {FIGURES / 'render_methods.png'}")


if __name__ == "__main__":
    main()
