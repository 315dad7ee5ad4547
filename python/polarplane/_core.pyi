# Type stubs of the compiled module polarplane._core (crates/polarplane-py).
# Checked by tests/test_stubs.py against the module itself.
import numpy as np

__version__: str

def _raise_core_error(kind: str) -> None: ...

# --- visibility ---
def occlusion_masks(
    points: np.ndarray,
    normals: np.ndarray,
    skip: np.ndarray,
    polygons: np.ndarray,
    cones: np.ndarray,
    rings: int,
    sectors: int,
    cone_owner_offset: int,
    cone_segments: int = 6,
) -> np.ndarray: ...
def visibility_1(
    centers: np.ndarray,
    tree_center: tuple[float, float, float] | list[float],
    crown_radius: float,
    sun: tuple[float, float, float] | list[float],
    floor: float,
    extinction: float,
) -> np.ndarray: ...
def visibility_2(
    centers: np.ndarray,
    normals: np.ndarray,
    areas: np.ndarray,
    edge_on: float,
    parallel: float,
    dispersion: float,
) -> np.ndarray: ...
def visibility_3(
    centers: np.ndarray,
    normals: np.ndarray,
    areas: np.ndarray,
    suns: np.ndarray,
    edge_on: float,
    parallel: float,
    dispersion: float,
    sun_boost: float,
) -> np.ndarray: ...
