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


@pytest.mark.parametrize(
    "argv",
    [
        ["light", "--hours", "12", "-o", "{file}/x.csv"],
        ["gaps", "-o", "{file}/g.csv"],
        ["tree", "-o", "{file}/t.glb"],
        ["polar-plane", "-o", "{file}/pp"],
        ["sky", "--lat", "39", "--lon", "0", "--day", "175", "--hours", "12", "-o", "{file}/s"],
        ["light", "--hours", "12", "-o", "{folder}"],
    ],
)
def test_commands_refuse_outputs_they_cannot_write_before_any_work(argv, tmp_path, capsys):
    from polarplane.cli import main

    (tmp_path / "a_file").write_text("")
    argv = [a.format(file=tmp_path / "a_file", folder=tmp_path) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "cannot be written" in err or "is a folder; name a file" in err


def test_polar_plane_names_the_dome_level_option(tmp_path, capsys):
    from polarplane.cli import main

    assert main(["polar-plane", "--dome-level", "99", "-o", str(tmp_path / "pp")]) == 2
    assert "--dome-level: must lie in [0, 9], got 99" in capsys.readouterr().err


def test_default_outputs_are_checked_before_any_work_too(tmp_path, capsys, monkeypatch):
    from polarplane.cli import main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "leaves.parquet").mkdir()  # where light writes without -o
    assert main(["light", "--preset", "paper", "--level", "3", "--hours", "12"]) == 2
    assert "'leaves.parquet' is a folder" in capsys.readouterr().err
    (tmp_path / "outf").write_text("")
    (tmp_path / "s.toml").write_text('[output]\nfolder = "outf"\n')
    assert main(["run", "s.toml", "--small", "--quiet"]) == 2
    assert "is a file; name a folder" in capsys.readouterr().err
