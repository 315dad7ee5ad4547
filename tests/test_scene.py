"""pp.Scene's inputs."""

import numpy as np
import pytest

import polarplane as pp


def test_solar_times_take_the_command_lines_text():
    plant = pp.Plant.from_leaves(np.array([[[0, 0, 1], [0.1, 0, 1], [0.1, 0.1, 1], [0, 0.1, 1.0]]]))
    site = pp.Site(45.0, 5.0)
    assert pp.Scene(site, plant, 172, "6-8/0.5").solar_times.tolist() == [6.0, 6.5, 7.0, 7.5, 8.0]
    assert pp.Scene(site, plant, 172, "12,7").solar_times.tolist() == [7.0, 12.0]  # a set of hours
    with pytest.raises(pp.errors.ParameterError, match=r"solar_times: range '6.5-9' does not end"):
        pp.Scene(site, plant, 172, "6.5-9")
    with pytest.raises(pp.errors.ParameterError, match="must increase"):
        pp.Scene(site, plant, 172, [12, 7])  # a sequence keeps its order: refused


def test_day_366_names_the_year():
    plant = pp.Plant.from_leaves(np.array([[[0, 0, 1], [0.1, 0, 1], [0.1, 0.1, 1.0]]]))
    with pytest.raises(pp.errors.ParameterError, match="366 needs a leap year; year = 2025"):
        pp.Scene(pp.Site(45.0, 5.0), plant, 366, [12])
    assert pp.Scene(pp.Site(45.0, 5.0), plant, 366, [12], year=2024).day_of_year == 366
