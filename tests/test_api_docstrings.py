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


# Illumination's fields and the unit help() must give each: the paper's
# quantities (illuminance in lux, view factors and fractions dimensionless).
ILLUMINATION_UNITS = {
    "sky_illuminance": "lux",
    "sun_illuminance": "lux",
    "ground_illuminance": "lux",
    "back_sky_illuminance": "lux",
    "back_sun_illuminance": "lux",
    "back_ground_illuminance": "lux",
    "front_xyz": "lux",
    "back_xyz": "lux",
    "sky_view_factor": "-",
    "back_sky_view_factor": "-",
    "ground_sky_xyz": "lux",
    "ground_sun_illuminance": "lux",
    "ground_sky_view_factor": "-",
    "sunlit_fraction": "-",
    "back_sunlit_fraction": "-",
    "seconds": "s",
    # PAR, derived: photon flux density and daily light integral.
    "par_umol(face)": "umol m^-2 s^-1",
    'daily_integral(face, "par")': "mol m^-2 d^-1",
}


def test_help_of_illumination_gives_every_fields_unit():
    """The fields' units were ``#:`` comments, which help() does not show."""
    import dataclasses
    import pydoc

    text = pydoc.render_doc(pp.Illumination, renderer=pydoc.plaintext)
    # The entries: "name : type [unit]" lines, a line naming several with commas
    # (outside parentheses) giving each the same type and unit.
    entries = {}
    for head, rest in re.findall(r"^ \|  (\S.*?) : (.*)$", text, re.M):
        for name in re.split(r", (?![^(]*\))", head):
            entries.setdefault(name, rest)
    fields = {f.name for f in dataclasses.fields(pp.Illumination)}
    assert fields - {"scene", "method", "info"} <= set(ILLUMINATION_UNITS), "a field untested"
    assert fields <= set(entries), f"help() omits {sorted(fields - set(entries))}"
    for name, unit in ILLUMINATION_UNITS.items():
        assert f"[{unit}]" in entries.get(name, ""), f"help() gives no [{unit}] for {name}"
