"""MissionCoverage and remembered_visibility_region (#17), on hand-built maps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from semsearch.mapping import OccupancyGrid
from semsearch.mapping.lifelong import MissionCoverage, remembered_visibility_region
from semsearch.mapping.visibility import visibility_region


def room(h=40, w=60, res=0.1):
    data = np.zeros((h, w), np.int8)
    data[[0, -1], :] = 1
    data[:, [0, -1]] = 1
    return OccupancyGrid(data=data, resolution=res)


def test_a_scan_sweeps_what_lies_within_reach_and_the_field_of_view():
    g = room()
    cov = MissionCoverage(reach=1.0, fov=math.pi / 2)
    angles = np.linspace(-math.pi, math.pi, 720, endpoint=False)
    cov.update(g, [3.0, 2.0, 0.0], angles, np.full(720, np.nan))
    m = cov.mask(g)
    xy = g.cell_to_world(np.argwhere(np.ones(g.shape, bool))).reshape(g.shape[0], g.shape[1], 2)
    d = np.hypot(xy[..., 0] - 3.0, xy[..., 1] - 2.0)
    bearing = np.abs(np.arctan2(xy[..., 1] - 2.0, xy[..., 0] - 3.0))
    inside = (d <= 0.9) & (bearing <= math.pi / 4 - 0.1)  # well inside the swept sector
    # Outside by more than a cell: a beam touches every cell it passes within half a diagonal.
    outside = ((d >= 1.0 + 0.15) | (bearing >= math.pi / 4 + 0.075 / d + 0.01)) & (d > 0.1)
    assert m[inside].all()
    assert not m[outside].any()
    view = cov.view(g)
    assert (view.data[~m] == -1).all() and (view.data[m] == g.data[m]).all()


def test_a_wall_stops_the_sweep():
    g = room()
    data = g.data.copy()
    data[:, 35] = 1  # a wall at x = 3.5 m
    g = g.with_data(data)
    cov = MissionCoverage(reach=4.0)
    angles = np.array([0.0])
    cov.update(g, [3.0, 2.05, 0.0], angles, np.array([0.55]))  # the return inside the wall cell
    m = cov.mask(g)
    assert m[20, 30:36].all() and not m[20, 36:].any()


def test_coverage_follows_the_grid_when_it_grows():
    g = room()
    cov = MissionCoverage(reach=1.0)
    cov.update(g, [3.0, 2.0, 0.0], np.linspace(-math.pi, math.pi, 360, endpoint=False), np.full(360, np.nan))
    before = cov.mask(g)
    big = OccupancyGrid(data=np.zeros((50, 70), np.int8), resolution=0.1, origin=(-0.5, -0.5, 0.0))
    after = cov.mask(big)
    np.testing.assert_array_equal(after[5:45, 5:65], before)
    assert not after[:5].any() and not after[:, :5].any()


def test_bad_coverage_arguments():
    with pytest.raises(ValueError, match="reach"):
        MissionCoverage(reach=0.0)
    with pytest.raises(ValueError, match="fov must be <= 2 pi"):
        MissionCoverage(reach=1.0, fov=7.0)
    cov = MissionCoverage(reach=1.0)
    with pytest.raises(ValueError, match="ranges must have the shape of angles"):
        cov.update(room(), [1.0, 1.0, 0.0], [0.0, 1.0], [1.0])
    with pytest.raises(TypeError, match="grid must be an OccupancyGrid"):
        cov.update(np.zeros((3, 3)), [1.0, 1.0, 0.0], [0.0], [1.0])


def test_unknown_cells_near_a_remembered_object_do_not_hide_it_but_far_ones_and_walls_do():
    g = room()
    data = g.data.copy()
    data[12:28, 24:37] = -1  # the unmapped inside of a cabinet (0.65 m to its edges), the object at its centre
    data[:, 45] = -1         # an unmapped wall 1.5 m east of the cabinet
    data[30, 10:50] = 1      # a real wall north
    g = g.with_data(data)
    p = np.array([3.05, 2.0])
    plain = visibility_region(g, p, 0.1, 4.0)
    remembered = remembered_visibility_region(g, p, 0.1, 4.0)
    assert not plain[20, 40] and remembered[20, 40]  # seen across the cabinet's inside
    assert not remembered[20, 48]                    # not through the far unknown band
    assert not remembered[35, 30]                    # not through the wall
    assert (remembered <= (g.data == 0)).all()       # only free cells
    assert (plain <= remembered).all()               # it only adds cells
