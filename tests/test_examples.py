"""The examples run, and say what solar geometry expects."""

from __future__ import annotations

import importlib.util
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_row_orientation_moves_light_from_side_to_side(tmp_path, capsys):
    # East-west rows light their south sides more at the equinox and in
    # winter (the sun at midday in the south) but not near the June solstice
    # (it rises and sets in the north); north-south rows share the day
    # between east and west. The total the trees intercept barely changes.
    results = _load("row_orientation").main(["--small", "--out", str(tmp_path)])
    assert (tmp_path / "row_orientation.png").stat().st_size > 10_000
    assert "alleys" in capsys.readouterr().out
    for day in (80, 172, 355):
        ns, ew = results["north-south", day], results["east-west", day]
        assert abs(ns["right_over_left"] - 1) < 0.05, (day, ns)
        tree = ns["intercepted_per_tree"] / ew["intercepted_per_tree"]
        assert abs(tree - 1) < 0.05, (day, tree)
        if day == 172:
            assert abs(ew["right_over_left"] - 1) < 0.05, (day, ew)
        else:
            assert ew["right_over_left"] > 1.08, (day, ew)
            # Low sun across east-west rows shades their alleys all day.
            assert ew["alley_share"] < ns["alley_share"], (day, ns, ew)
