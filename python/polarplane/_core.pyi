# Type stubs of the compiled module polarplane._core (crates/polarplane-py).
# Checked by tests/test_stubs.py against the module itself.

from typing import Any, final

import numpy as np
from numpy.typing import NDArray

__version__: str
MAX_MASK_SAMPLES: int
MAX_MODULES: int
MAX_TABLE_SAMPLES: int

def _raise_core_error(kind: str) -> None: ...

# --- dome ---

@final
class SkyDome:
    def __new__(cls, level: int) -> SkyDome: ...
    @property
    def level(self) -> int: ...
    def __reduce__(self) -> tuple[Any, tuple[int]]: ...
    def vertices(self) -> NDArray[np.float64]: ...
    def vertex_count(self, level: int) -> int: ...
    def triangles(self, level: int) -> NDArray[np.uint32]: ...
    def locate(
        self, directions: NDArray[np.float64]
    ) -> tuple[NDArray[np.uint32], NDArray[np.uint32], NDArray[np.float64], NDArray[np.bool_]]: ...
    def interpolate(
        self, directions: NDArray[np.float64], values: NDArray[np.float64]
    ) -> NDArray[np.float64]: ...

# --- polar_plane ---
@final
class PolarPlane:
    def __new__(cls, rings: int, sectors: int) -> PolarPlane: ...
    @property
    def rings(self) -> int: ...
    @property
    def sectors(self) -> int: ...
    def ring_radii(self) -> NDArray[np.float64]: ...
    def center_radii(self) -> NDArray[np.float64]: ...
    def sector_directions(self) -> NDArray[np.float64]: ...
    def sector_of(
        self, directions: NDArray[np.float64]
    ) -> tuple[NDArray[np.int64], NDArray[np.int64]]: ...
    def form_factor(self, polygon: NDArray[np.float64]) -> float: ...
    def cover(self, polygon: NDArray[np.float64], mask: NDArray[np.bool_]) -> int: ...

def polygon_form_factor(polygon: NDArray[np.float64]) -> float: ...
def tangent_frames(
    normals: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...

# --- orientation ---
@final
class OrientationTable:
    def __new__(
        cls,
        dome: SkyDome,
        rings: int,
        sectors: int,
        stacks: int,
        slices: int,
        vertex_xyz: NDArray[np.float64],
        ground_illuminance: NDArray[np.float64],
        albedo: float,
    ) -> OrientationTable: ...
    def __reduce__(
        self,
    ) -> tuple[
        Any,
        tuple[SkyDome, int, int, int, int, NDArray[np.float64], NDArray[np.float64], float],
    ]: ...
    def with_sky(
        self,
        vertex_xyz: NDArray[np.float64],
        ground_illuminance: NDArray[np.float64],
        albedo: float,
    ) -> OrientationTable: ...
    @property
    def rings(self) -> int: ...
    @property
    def sectors(self) -> int: ...
    @property
    def stacks(self) -> int: ...
    @property
    def slices(self) -> int: ...
    @property
    def dome_level(self) -> int: ...
    @property
    def hours(self) -> int: ...
    @property
    def sky_hash(self) -> int: ...
    @property
    def memory_bytes(self) -> int: ...
    def normals(self) -> NDArray[np.float64]: ...
    def angles(self) -> NDArray[np.float64]: ...
    def illuminance(self) -> NDArray[np.float64]: ...
    def sector_luminance(self, index: int) -> NDArray[np.float64]: ...
    def samples(self, index: int) -> tuple[NDArray[np.int64], NDArray[np.float64]]: ...
    def interpolate_illuminance(self, normals: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def interpolate_plane(
        self, normals: NDArray[np.float64], direct: bool
    ) -> NDArray[np.float64]: ...
    def illuminance_through(
        self, normal: NDArray[np.float64], mask: NDArray[np.bool_] | None = None
    ) -> NDArray[np.float64]: ...
    def save(self, path: str) -> None: ...
    @staticmethod
    def load(path: str, expect: dict[str, int] | None = None) -> OrientationTable: ...
    def header(self) -> str: ...

def orientation_sky_hash(
    dome_level: int,
    vertex_xyz: NDArray[np.float64],
    ground_illuminance: NDArray[np.float64],
    albedo: float,
) -> int: ...

# --- plant ---

@final
class PlantCore:
    @staticmethod
    def from_lsystem(text: str, seed: int, max_modules: int | None = None) -> PlantCore: ...
    @staticmethod
    def from_leaves(
        vertices: NDArray[np.float64],
        clusters: NDArray[np.int64] | None = None,
        trees: NDArray[np.int64] | None = None,
    ) -> PlantCore: ...
    @staticmethod
    def from_parts(
        vertices: NDArray[np.float64],
        clusters: NDArray[np.int64] | None,
        trees: NDArray[np.int64] | None,
        leaf_branch: NDArray[np.int64] | None,
        ids: NDArray[np.int64],
        parents: NDArray[np.int64],
        lengths: NDArray[np.float64],
        base_radii: NDArray[np.float64],
        top_radii: NDArray[np.float64],
        transforms: NDArray[np.float64],
        bears_leaves: NDArray[np.bool_],
        branch_tree: NDArray[np.int64],
        tree_count: int | None = None,
    ) -> PlantCore: ...
    @staticmethod
    def usable_leaves(vertices: NDArray[np.float64]) -> NDArray[np.bool_]: ...
    @staticmethod
    def combine(
        parts: list[PlantCore], offsets: NDArray[np.float64], yaws: NDArray[np.float64]
    ) -> PlantCore: ...
    def level(self, k: int) -> PlantCore: ...
    @staticmethod
    def from_state(state: bytes) -> PlantCore: ...
    def __reduce__(self) -> tuple[Any, tuple[bytes]]: ...
    def arrays(self) -> dict[str, NDArray[Any]]: ...

def lsystem_derive(
    text: str, seed: int, depth: int | None = None, max_modules: int | None = None
) -> str: ...
def lsystem_symbol_counts(
    text: str, seed: int, depth: int | None = None, max_modules: int | None = None
) -> dict[str, int]: ...

# --- raycast ---
RAY_RECEIVER_OFFSET: float
MAX_HEMISPHERE_SAMPLES: int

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

# --- shadow ---
@final
class SunShadows:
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
    ) -> SunShadows: ...
    def __len__(self) -> int: ...
    def sunlit_fraction(
        self,
        points: NDArray[np.float64],
        suns: NDArray[np.float64],
        cast: NDArray[np.bool_],
        group: int = 1,
        normals: NDArray[np.float64] | None = None,
        ignore_id: NDArray[np.int64] | None = None,
        ignore_kind: int = 0,
    ) -> NDArray[np.float64]: ...

# --- render ---
SUN_ANGULAR_RADIUS: float

def camera_directions(
    position: NDArray[np.float64],
    target: NDArray[np.float64],
    up: NDArray[np.float64],
    fov_deg: float,
    width: int,
    height: int,
    xy: NDArray[np.float64],
) -> NDArray[np.float64]: ...
def render_frames(
    scene: RayScene,
    ground_triangles: NDArray[np.int64],
    ground_vertex_count: int,
    leaf_front: NDArray[np.float64],
    leaf_back: NDArray[np.float64],
    leaf_normals: NDArray[np.float64] | None,
    ground_sky: NDArray[np.float64],
    ambient: NDArray[np.float64],
    sun_direction: NDArray[np.float64],
    sun_illuminance: NDArray[np.float64],
    sky_table: NDArray[np.float64],
    sun_disc: bool,
    ground_plane: bool,
    leaf_albedo: NDArray[np.float64],
    bark_albedo: NDArray[np.float64],
    ground_albedo: NDArray[np.float64],
    position: NDArray[np.float64],
    target: NDArray[np.float64],
    up: NDArray[np.float64],
    fov_deg: float,
    width: int,
    height: int,
    spp: int,
    seed: int,
    jitter: bool,
) -> tuple[NDArray[np.float32], NDArray[np.int8]]: ...

# --- visibility ---
@final
class OcclusionScene:
    def __new__(
        cls,
        polygons: NDArray[np.float64],
        cones: NDArray[np.float64],
        cone_owner_offset: int,
        cone_segments: int = 6,
    ) -> OcclusionScene: ...
    def __len__(self) -> int: ...
    def inside(self, points: NDArray[np.float64]) -> NDArray[np.bool_]: ...
    def masks(
        self,
        points: NDArray[np.float64],
        normals: NDArray[np.float64],
        skip: NDArray[np.uint32],
        rings: int,
        sectors: int,
        counter: Counter | None = None,
    ) -> tuple[NDArray[np.uint64], dict[str, int]]: ...

@final
class Counter:
    def __new__(cls) -> Counter: ...
    @property
    def value(self) -> int: ...
    def stop(self) -> None: ...

def face_light(
    table: OrientationTable,
    normals: NDArray[np.float64],
    masks: NDArray[np.uint64] | None = None,
    own_plane: bool = True,
    points: NDArray[np.float64] | None = None,
    ground: tuple[float, float, float, int, NDArray[np.float64]] | None = None,
    mask_samples: int = 1,
    complement: bool = True,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]: ...
def face_light_kept(
    table: OrientationTable,
    normals: NDArray[np.float64],
    masks: NDArray[np.uint64] | None = None,
    own_plane: bool = True,
    points: NDArray[np.float64] | None = None,
    ground: tuple[float, float, float, int, NDArray[np.float64]] | None = None,
    mask_samples: int = 1,
    complement: bool = True,
    budget: int = 0,
) -> tuple[
    tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    FaceCoefficients | None,
]: ...

@final
class FaceCoefficients:
    @property
    def nbytes(self) -> int: ...
    def __len__(self) -> int: ...
    def light(
        self, table: OrientationTable, ground_luminance: NDArray[np.float64] | None = None
    ) -> tuple[
        NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]
    ]: ...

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
) -> tuple[np.ndarray, dict[str, int]]: ...
def visibility_1(
    centers: np.ndarray,
    crown_of: np.ndarray,
    crown_centers: np.ndarray,
    crown_radii: np.ndarray,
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
