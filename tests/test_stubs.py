"""The type stubs of the compiled module list exactly what it exports.

``make lint`` also runs ``mypy.stubtest`` for signatures; this test keeps the
names honest even where stubtest is not run.
"""

import ast
from pathlib import Path

from polarplane import _core

STUB = Path(__file__).resolve().parents[1] / "python" / "polarplane" / "_core.pyi"


def _stub_names() -> set[str]:
    tree = ast.parse(STUB.read_text())
    names: set[str] = set()
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return names


def test_stub_matches_module():
    exported = {n for n in dir(_core) if not n.startswith("__") or n == "__version__"}
    assert _stub_names() == exported
