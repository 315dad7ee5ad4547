"""A user's script of the public API type-checks with ``mypy --strict``.

``polarplane`` ships ``py.typed``, so a user's mypy reads its annotations; an
annotation narrower than what a function takes and its docstring promises
turns a correct call into a type error. The script is DESIGN.md's public API,
with the inputs the docstrings allow beside it. mypy runs without the
project's configuration, as a user's would, on a fresh cache (about 5 s).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

USER_SCRIPT = """
import datetime

import numpy as np

import polarplane as pp

site = pp.Site(latitude=39.28583, longitude=-0.26917)
sun = pp.sun_position(site, day_of_year=175, solar_time=12.0)
sun.zenith_deg, sun.azimuth_deg, sun.direction
sky = pp.PreethamSky(sun, turbidity=3.0)
directions = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.1]])
sky.luminance(directions)
sky.chromaticity(directions)
sky.sun_normal_illuminance
plane = pp.PolarPlane(rings=32, sectors=64)
plane.ring_radii, plane.center_radii
polygon = np.array([[-0.5, -0.5, 1.0], [0.5, -0.5, 1.0], [0.5, 0.5, 1.0], [-0.5, 0.5, 1.0]])
f: float = plane.form_factor(polygon)
f = pp.polygon_form_factor(polygon)
quads = np.array([[[0.0, 0.0, 1.0], [0.1, 0.0, 1.0], [0.1, 0.1, 1.0], [0.0, 0.1, 1.0]]])
plant = pp.Plant.from_leaves(quads)
plant = pp.tree("paper", seed=1)
plant = pp.Plant.from_lsystem("axiom: F", seed=1)
plant.leaf_vertices, plant.leaf_normals
plant.save("tree.obj"); pp.Plant.load("tree.obj")
scene = pp.Scene(site=site, plant=plant, day_of_year=175, solar_times=[6, 7, 8, 19],
                 turbidity=3.0, ground_albedo=0.2,
                 sky_calibration="clearsky")
light = pp.illuminate(scene, method="polar_plane", rings=32, sectors=64)
light.sky_illuminance, light.sun_illuminance, light.sky_view_factor

# What the docstrings allow beside it.
# One time gives floats, many give arrays (sun_position's Returns).
zenith: float = sun.zenith_deg
azimuth: float = sun.azimuth_deg
elevation: float = sun.elevation_deg
elevations: np.ndarray = pp.sun_position(site, day_of_year=175, solar_time=[9.0]).elevation_deg
suns = pp.sun_position(site, day_of_year=175, solar_time=[9.0, 12.0])
zeniths: np.ndarray = suns.zenith_deg
first: float = suns[0].zenith_deg
noon = datetime.datetime(2025, 6, 24, 12, tzinfo=datetime.timezone.utc)
at_noon: float = pp.sun_position_at(site, noon).zenith_deg
def mean_zenith(s: pp.Sun) -> float:  # a bare Sun takes either
    return float(np.mean(s.zenith_deg))
mean_zenith(sun) + mean_zenith(suns)
# A camera's points as any 3 numbers (Camera's Parameters).
camera = pp.Camera(position=np.array([4.0, -17.0, 4.5]), target=[0.0, 0.0, 3.2], up=(0, 0, 1))
scene = pp.Scene(site, plant, solar_times=np.arange(6, 20))
scene = pp.Scene(site, plant, leaf_reflectance=np.array([0.1, 0.2, 0.05]))  # (3,) float
floor = {"floor": 0}  # a "mapping" of parameters: dict[str, int] is one
light = pp.illuminate(scene, method="v1", params=floor)
"""


def test_user_script_passes_mypy_strict(tmp_path):
    script = tmp_path / "user.py"
    script.write_text(textwrap.dedent(USER_SCRIPT), encoding="utf-8")
    config = tmp_path / "mypy.ini"
    config.write_text("[mypy]\n", encoding="utf-8")
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "mypy",
            "--strict",
            "--config-file",
            str(config),
            "--cache-dir",
            str(tmp_path / "cache"),
            str(script),
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 0, run.stdout + run.stderr
