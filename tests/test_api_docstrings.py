"""Every name of the public API that docs/DESIGN lists says its units and its errors.

The conventions: "Every public quantity's docstring names its unit", and bad
input raises a ``ValueError`` subclass (``ParameterError``, ``GeometryError``,
``LSystemSyntaxError``, ``LimitError``); a user reading ``help()`` should find
both without opening the code.
"""

from __future__ import annotations

import functools
import inspect
import re

import pytest

import polarplane as pp

# A unit in brackets, as the docstrings write them: [deg], [m], [m^2], [lux],
# [cd/m^2], [h], [Pa], [-] (dimensionless), [m, any consistent unit].
UNIT = re.compile(r"\[(?:deg|m|m\^2|lux|cd/m\^2|h|Pa|-)(?:[\],;]| [^\]]*\])")
ERROR = re.compile(r"\b(?:ParameterError|GeometryError|LSystemSyntaxError|LimitError)\b")

# The public API of DESIGN.md: what takes input names its units and its errors;
# a quantity read off an object, its unit.
UNITS_AND_ERRORS = """
    Site sun_position Sun PreethamSky PreethamSky.luminance PreethamSky.chromaticity
    PolarPlane PolarPlane.form_factor polygon_form_factor Plant.from_leaves tree
    Plant.from_lsystem Plant.save Plant.load Scene illuminate
    orchard gap_fraction calibrate Ground render
""".split()
UNITS = """
    Sun.direction PreethamSky.sun_normal_illuminance PolarPlane.ring_radii
    PolarPlane.center_radii Plant Illumination
""".split()
API = [(name, True, True) for name in UNITS_AND_ERRORS] + [(name, True, False) for name in UNITS]


def _public(name: str) -> object:
    return functools.reduce(
        lambda obj, attr: inspect.getattr_static(obj, attr), name.split("."), pp
    )


@pytest.mark.parametrize(("name", "units", "errors"), API, ids=[a[0] for a in API])
def test_docstring_names_units_and_errors(name, units, errors):
    doc = inspect.getdoc(_public(name)) or ""
    assert doc, f"{name} has no docstring"
    if units:
        assert UNIT.search(doc), f"{name}'s docstring names no unit ([deg], [m], [lux], [-], ...)"
    if errors:
        assert ERROR.search(doc), f"{name}'s docstring names no error it raises"
