# Type stubs of the compiled module polarplane._core (crates/polarplane-py).
# Checked by tests/test_stubs.py against the module itself.

__version__: str

def _raise_core_error(kind: str) -> None: ...
