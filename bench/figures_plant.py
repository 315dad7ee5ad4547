"""Makes the figures of docs/lsystem.md: a preview of each preset tree, and
levels of detail of "paper". Run ``python bench/figures_plant.py``."""

from __future__ import annotations

from pathlib import Path

import polarplane as pp
from polarplane.commands.tree import draw_preview

FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"


def main() -> None:
    FIGURES.mkdir(parents=True, exist_ok=True)
    for name in pp.presets():
        plant = pp.tree(name, seed=1)
        s = plant.stats()
        title = f'pp.tree("{name}", seed=1): {s.leaves} leaves, {s.height_m:.1f} m tall'
        draw_preview(plant, FIGURES / f"plant_{name}.png", title=title)
    paper = pp.tree("paper", seed=1)
    for k in (1, 3):
        q = paper.level(k)
        title = (
            f'pp.tree("paper").level({k}): {len(q)} leaves, {len(q.branch_ids)} branches, '
            f"leaf area {q.leaf_areas.sum():.2f} m^2 (level 0: {paper.leaf_areas.sum():.2f} m^2)"
        )
        draw_preview(q, FIGURES / f"plant_paper_level{k}.png", title=title)


if __name__ == "__main__":
    main()
