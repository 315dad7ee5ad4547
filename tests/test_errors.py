"""The error classes, and the mapping of every core error variant onto them."""

import pytest

import polarplane as pp
from polarplane import _core


def test_parameter_error_is_value_error():
    assert issubclass(pp.ParameterError, ValueError)
    assert issubclass(pp.ParameterError, pp.PolarPlaneError)
    for cls in (pp.GeometryError, pp.LSystemSyntaxError, pp.LimitError):
        assert issubclass(cls, ValueError)
        assert issubclass(cls, pp.PolarPlaneError)


@pytest.mark.parametrize(
    ("kind", "cls", "text"),
    [
        ("parameter", pp.ParameterError, "rings: must lie in [1, 4096], got 0"),
        ("geometry", pp.GeometryError, "leaf 7: has zero area"),
        ("parse", pp.LSystemSyntaxError, "line 3, column 5: expected '->'"),
        ("limit", pp.LimitError, "derivation would exceed 1000 modules"),
        ("interrupted", KeyboardInterrupt, "interrupted"),
    ],
)
def test_core_errors_map_to_python_classes(kind, cls, text):
    with pytest.raises(cls) as info:
        _core._raise_core_error(kind)
    assert str(info.value) == text


def test_version_is_the_core_version():
    assert pp.__version__ == _core.__version__
    assert pp.__version__.count(".") == 2
