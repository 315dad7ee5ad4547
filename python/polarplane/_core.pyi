# Type stubs of the compiled module polarplane._core (crates/polarplane-py).
# Checked by tests/test_stubs.py against the module itself.

__version__: str

def _raise_core_error(kind: str) -> None: ...

# --- plant ---
from typing import Any, final  # noqa: E402

import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

@final
class PlantCore:
    @staticmethod
    def from_lsystem(text: str, seed: int, max_modules: int | None = None) -> PlantCore: ...
    @staticmethod
    def from_leaves(
        vertices: NDArray[np.float64], clusters: NDArray[np.int64] | None = None
    ) -> PlantCore: ...
    def level(self, k: int) -> PlantCore: ...
    def arrays(self) -> dict[str, NDArray[Any]]: ...

def lsystem_derive(
    text: str, seed: int, depth: int | None = None, max_modules: int | None = None
) -> str: ...
def lsystem_symbol_counts(
    text: str, seed: int, depth: int | None = None, max_modules: int | None = None
) -> dict[str, int]: ...
