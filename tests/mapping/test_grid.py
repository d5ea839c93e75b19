"""OccupancyGrid: validation, transforms and the ROS message adapter."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from semsearch.mapping import OccupancyGrid
from semsearch.mapping.grid import quaternion_to_yaw, yaw_to_quaternion
from tests.strategies import occupancy_grids


def test_validation_names_field_and_value():
    with pytest.raises(ValueError, match=r"resolution must be > 0 \[m\], got -0.1"):
        OccupancyGrid(data=np.zeros((2, 2), np.int8), resolution=-0.1)
    with pytest.raises(ValueError, match="resolution must be finite, got nan"):
        OccupancyGrid(data=np.zeros((2, 2), np.int8), resolution=float("nan"))
    with pytest.raises(TypeError, match="integer dtype.*float64"):
        OccupancyGrid(data=np.zeros((2, 2)), resolution=0.1)
    with pytest.raises(ValueError, match=r"got \[2, 100\]"):
        OccupancyGrid(data=np.array([[0, 2], [100, 1]]), resolution=0.1)
    with pytest.raises(ValueError, match="2-D"):
        OccupancyGrid(data=np.zeros(4, np.int8), resolution=0.1)
    with pytest.raises(ValueError, match="origin must have shape"):
        OccupancyGrid(data=np.zeros((2, 2), np.int8), resolution=0.1, origin=(0.0, 1.0))


def test_data_is_read_only_view_and_caller_array_untouched():
    a = np.zeros((3, 3), np.int8)
    g = OccupancyGrid(data=a, resolution=0.1)
    assert not g.data.flags.writeable
    assert a.flags.writeable
    assert np.shares_memory(a, g.data)
    with pytest.raises(ValueError):
        g.data[0, 0] = 1


def test_known_answer_transforms_with_yaw():
    # A 90 degree yaw: the grid's +x (columns) points along world +y.
    g = OccupancyGrid(data=np.zeros((4, 5), np.int8), resolution=1.0, origin=(10.0, 20.0, math.pi / 2))
    # cell (row 1, col 2) centre is at grid-frame (2.5, 1.5) -> world (10 - 1.5, 20 + 2.5)
    np.testing.assert_allclose(g.cell_to_world([[1, 2]]), [[8.5, 22.5]])
    assert g.world_to_cell([[8.5, 22.5]]).tolist() == [[1, 2]]
    assert g.contains([[8.5, 22.5], [11.0, 22.5]]).tolist() == [True, False]


@given(occupancy_grids(), st.data())
def test_cell_world_round_trip(grid, data):
    h, w = grid.shape
    rr = data.draw(st.lists(st.integers(0, h - 1), min_size=1, max_size=20))
    cc = data.draw(st.lists(st.integers(0, w - 1), min_size=len(rr), max_size=len(rr)))
    rc = np.column_stack((rr, cc)).astype(np.intp)
    xy = grid.cell_to_world(rc)
    np.testing.assert_array_equal(grid.world_to_cell(xy), rc)
    assert grid.contains(xy).all()


@given(occupancy_grids(), st.data())
def test_world_cell_world_within_half_cell(grid, data):
    h, w = grid.shape
    u = data.draw(st.floats(0.0, w * grid.resolution, exclude_max=True))
    v = data.draw(st.floats(0.0, h * grid.resolution, exclude_max=True))
    ox, oy, yaw = grid.origin
    xy = np.array([[ox + math.cos(yaw) * u - math.sin(yaw) * v, oy + math.sin(yaw) * u + math.cos(yaw) * v]])
    back = grid.cell_to_world(grid.world_to_cell(xy))
    # Within res/2 per axis of the grid frame (rotate the difference back).
    d = back - xy
    c, s = math.cos(yaw), math.sin(yaw)
    du, dv = c * d[0, 0] + s * d[0, 1], -s * d[0, 0] + c * d[0, 1]
    tol = grid.resolution / 2 + 1e-9 * (1 + abs(ox) + abs(oy))
    assert abs(du) <= tol and abs(dv) <= tol


@given(occupancy_grids())
def test_masks_partition(grid):
    total = grid.free_mask().astype(int) + grid.occupied_mask() + grid.unknown_mask()
    assert (total == 1).all()


@given(st.floats(-math.pi, math.pi))
def test_quaternion_yaw_round_trip(yaw):
    back = quaternion_to_yaw(*yaw_to_quaternion(yaw))
    assert math.isclose(math.cos(back), math.cos(yaw), abs_tol=1e-12)
    assert math.isclose(math.sin(back), math.sin(yaw), abs_tol=1e-12)


@given(occupancy_grids())
def test_ros_round_trip(grid):
    msg = grid.to_ros()
    assert msg.info.width == grid.width and msg.info.height == grid.height
    assert set(np.unique(msg.data).tolist()) <= {-1, 0, 100}
    back = OccupancyGrid.from_ros(msg)
    np.testing.assert_array_equal(back.data, grid.data)
    assert back.resolution == grid.resolution
    assert back.origin[:2] == grid.origin[:2]
    assert math.isclose(math.cos(back.origin[2] - grid.origin[2]), 1.0, abs_tol=1e-12)


def _msg(data, width, height, resolution=0.05, q=(0.0, 0.0, 0.0, 1.0)):
    pos = SimpleNamespace(x=1.0, y=-2.0, z=0.0)
    ori = SimpleNamespace(x=q[0], y=q[1], z=q[2], w=q[3])
    info = SimpleNamespace(resolution=resolution, width=width, height=height,
                           origin=SimpleNamespace(position=pos, orientation=ori))
    return SimpleNamespace(info=info, data=data)


def test_from_ros_thresholds_like_map_server():
    # ROS 2 hands data out as array('b') or a list; values are percent.
    import array

    msg = _msg(array.array("b", [-1, 0, 24, 25, 50, 65, 66, 100]), width=4, height=2)
    g = OccupancyGrid.from_ros(msg)
    # row 0 is the first `width` entries (nav_msgs row-major, row grows with +y)
    assert g.data.tolist() == [[-1, 0, 0, -1], [-1, -1, 1, 1]]
    assert g.origin == (1.0, -2.0, 0.0)


def test_from_ros_bad_input():
    with pytest.raises(ValueError, match="width\\*height = 4 entries, got 3"):
        OccupancyGrid.from_ros(_msg([0, 0, 0], 2, 2))
    with pytest.raises(ValueError, match=r"-1 or 0..100, got \[101\]"):
        OccupancyGrid.from_ros(_msg([0, 0, 0, 101], 2, 2))
    with pytest.raises(ValueError, match="resolution must be > 0"):
        OccupancyGrid.from_ros(_msg([0, 0, 0, 0], 2, 2, resolution=0.0))
    with pytest.raises(ValueError, match="rotation about \\+z only"):
        OccupancyGrid.from_ros(_msg([0, 0, 0, 0], 2, 2, q=(1.0, 0.0, 0.0, 0.0)))
    with pytest.raises(ValueError, match="must look like nav_msgs/OccupancyGrid"):
        OccupancyGrid.from_ros(SimpleNamespace(data=[0]))


def test_to_ros_fills_a_message_in_place():
    g = OccupancyGrid(data=np.array([[0, 1], [-1, 0]], np.int8), resolution=0.1, origin=(1, 2, 0.5))
    target = _msg([], 0, 0)
    out = g.to_ros(target)
    assert out is target
    assert target.data == [0, 100, -1, 0]
    assert (target.info.width, target.info.height) == (2, 2)
    assert math.isclose(quaternion_to_yaw(target.info.origin.orientation.x, target.info.origin.orientation.y,
                                          target.info.origin.orientation.z, target.info.origin.orientation.w), 0.5)
