# Type stubs of the compiled module polarplane._core (crates/polarplane-py).
# Checked by tests/test_stubs.py against the module itself.

__version__: str

def _raise_core_error(kind: str) -> None: ...

# --- raycast ---
from typing import final  # noqa: E402

import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

RAY_RECEIVER_OFFSET: float

@final
class RayScene:
    def __new__(
        cls,
        triangles: NDArray[np.float64] | None = None,
        triangle_kinds: NDArray[np.uint8] | None = None,
        triangle_ids: NDArray[np.int64] | None = None,
        polygons: NDArray[np.float64] | None = None,
        polygon_kinds: NDArray[np.uint8] | None = None,
        polygon_ids: NDArray[np.int64] | None = None,
        cones: NDArray[np.float64] | None = None,
        cone_ids: NDArray[np.int64] | None = None,
        cone_caps: NDArray[np.bool_] | None = None,
        layout: str = "cwbvh",
    ) -> RayScene: ...
    def __len__(self) -> int: ...
    @property
    def build_seconds(self) -> float: ...
    @property
    def box_padding(self) -> float: ...
    def occluded(
        self,
        origins: NDArray[np.float64],
        directions: NDArray[np.float64],
        t_min: float,
        t_max: float,
        ignore_id: NDArray[np.int64] | None = None,
        ignore_kind: int = 0,
    ) -> NDArray[np.bool_]: ...
    def closest_hit(
        self,
        origins: NDArray[np.float64],
        directions: NDArray[np.float64],
        t_min: float,
        t_max: float,
        ignore_id: NDArray[np.int64] | None = None,
        ignore_kind: int = 0,
    ) -> tuple[
        NDArray[np.float64],
        NDArray[np.int8],
        NDArray[np.int64],
        NDArray[np.int64],
        NDArray[np.bool_],
        NDArray[np.float64],
        NDArray[np.float64],
        NDArray[np.float64],
    ]: ...
    def sun_visibility(
        self,
        points: NDArray[np.float64],
        sun_direction: NDArray[np.float64],
        normals: NDArray[np.float64] | None = None,
        ignore_id: NDArray[np.int64] | None = None,
        ignore_kind: int = 0,
    ) -> NDArray[np.bool_]: ...
    def sector_occlusion(
        self,
        points: NDArray[np.float64],
        normals: NDArray[np.float64],
        directions: NDArray[np.float64],
        ignore_id: NDArray[np.int64] | None = None,
        ignore_kind: int = 0,
    ) -> NDArray[np.bool_]: ...
    def sector_occlusion_per_receiver(
        self,
        points: NDArray[np.float64],
        normals: NDArray[np.float64],
        directions: NDArray[np.float64],
        ignore_id: NDArray[np.int64] | None = None,
        ignore_kind: int = 0,
    ) -> NDArray[np.bool_]: ...
    def hemisphere_visibility(
        self,
        points: NDArray[np.float64],
        normals: NDArray[np.float64],
        n_theta: int,
        n_phi: int,
        seed: int,
        keys: NDArray[np.uint64] | None = None,
        ignore_id: NDArray[np.int64] | None = None,
        ignore_kind: int = 0,
    ) -> tuple[NDArray[np.float32], NDArray[np.bool_]]: ...
