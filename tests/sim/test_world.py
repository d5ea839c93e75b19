"""World, WorldObject, Episode: validation, queries, rasterisation rules, save/load."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage as ndi

from semsearch.mapping import OccupancyGrid
from semsearch.sim import Episode, World, WorldObject, footprint_cells, footprint_corners, generate_house
from semsearch.sim.world import _RawObject, assemble_world

from .checks import check_doors, check_objects, check_reachable, check_walls_block, inflated_free


def two_rooms(door: bool = True, objects=(), res: float = 0.05) -> World:
    """Two 3 x 3 m rooms side by side, a 1 m door in the shared wall at x = 3."""
    walls = np.array(
        [
            [(0, 0), (6, 0)],
            [(6, 0), (6, 3)],
            [(6, 3), (0, 3)],
            [(0, 3), (0, 0)],
            [(3, 0), (3, 3)],
        ],
        dtype=float,
    )
    doors = np.array([[(3.0, 1.0), (3.0, 2.0)]]) if door else np.zeros((0, 2, 2))
    rooms = [
        np.array([(0, 0), (3, 0), (3, 3), (0, 3)], float),
        np.array([(3, 0), (6, 0), (6, 3), (3, 3)], float),
    ]
    return assemble_world(
        name="two_rooms",
        resolution=res,
        origin=(-0.25, -0.25),
        shape=(int(3.5 / res), int(6.5 / res)),
        room_polygons=rooms,
        room_types={1: "Kitchen", 2: "LivingRoom"},
        walls=walls,
        doors=doors,
        objects=list(objects),
    )


# -- data types ----------------------------------------------------------------------------


def test_world_object_validation():
    o = WorldObject(id=3, cls="Sofa", xy=[1.0, 2.0], size=[2.0, 0.9], yaw=3 * math.pi, room_id=1)
    assert o.yaw == pytest.approx(math.pi)
    assert not o.xy.flags.writeable
    assert o.height == 0.0 and not o.obstacle and o.parent == 0
    assert WorldObject(id=1, cls="Cup", xy=(0, 0)).size.tolist() == [0.3, 0.3]
    with pytest.raises(ValueError, match=r"size must be >= 0 \[m\], got \[-1.0, 1.0\]"):
        WorldObject(id=1, cls="Cup", xy=(0, 0), size=(-1, 1))
    with pytest.raises(ValueError, match="cls must be a non-empty string"):
        WorldObject(id=1, cls="", xy=(0, 0))
    with pytest.raises(ValueError, match=r"xy must have shape \(2\)"):
        WorldObject(id=1, cls="Cup", xy=(0, 0, 0))
    with pytest.raises(ValueError, match="room_id must be >= 0"):
        WorldObject(id=1, cls="Cup", xy=(0, 0), room_id=-1)
    with pytest.raises(ValueError, match="height must be >= 0"):
        WorldObject(id=1, cls="Cup", xy=(0, 0), height=-0.1)
    with pytest.raises(TypeError, match="id must be an int"):
        WorldObject(id=1.5, cls="Cup", xy=(0, 0))
    with pytest.raises(TypeError, match="obstacle must be a bool"):
        WorldObject(id=1, cls="Cup", xy=(0, 0), obstacle=1)
    with pytest.raises(ValueError, match="target must be a non-empty string"):
        Episode(start=(0, 0, 0), target="")
    with pytest.raises(ValueError, match=r"start must have shape \(3\)"):
        Episode(start=(0, 0), target="Cup")


def test_world_validation():
    w = two_rooms()
    grid = w.occupancy
    base = dict(occupancy=grid, rooms=w.rooms, room_types=w.room_types, objects=(), doors=w.doors, name="x")
    with pytest.raises(ValueError, match="rooms must have the occupancy's shape"):
        World(**{**base, "rooms": np.zeros((2, 2), np.int32)})
    with pytest.raises(ValueError, match=r"room_types lacks a type for room label\(s\) \[2\]"):
        World(**{**base, "room_types": {1: "Kitchen"}})
    with pytest.raises(TypeError, match="rooms must be an integer"):
        World(**{**base, "rooms": np.zeros(grid.shape)})
    with pytest.raises(ValueError, match="rooms labels must be >= 0"):
        World(**{**base, "rooms": -np.ones(grid.shape, np.int32)})
    a = WorldObject(id=1, cls="Cup", xy=(1, 1))
    with pytest.raises(ValueError, match=r"unique ids, got duplicates \[1\]"):
        World(**{**base, "objects": (a, a)})
    with pytest.raises(ValueError, match=r"doors must have shape \(N, 2, 2\)"):
        World(**{**base, "doors": np.zeros((1, 4))})
    with pytest.raises(TypeError, match="occupancy must be an OccupancyGrid"):
        World(**{**base, "occupancy": np.zeros(grid.shape)})
    with pytest.raises(TypeError, match=r"episodes\[0\] must be an Episode"):
        World(**{**base, "episodes": ("go",)})
    ok = World(**base)
    assert not ok.rooms.flags.writeable and ok.rooms.dtype == np.int32
    assert ok.doors.shape == (1, 2, 2)


def test_footprint_corners_and_cells():
    o = WorldObject(id=1, cls="Bed", xy=(1.0, 1.0), size=(1.0, 0.5), yaw=math.pi / 2)
    corners = footprint_corners(o)
    np.testing.assert_allclose(corners.min(axis=0), [0.75, 0.5])
    np.testing.assert_allclose(corners.max(axis=0), [1.25, 1.5])
    grid = OccupancyGrid(data=np.zeros((40, 40), np.int8), resolution=0.05)
    rr, cc = footprint_cells(grid, o)
    centres = grid.cell_to_world(np.column_stack((rr, cc)))
    # Exactly the cells whose centre lies in the rotated rectangle (brute force).
    all_rc = np.argwhere(np.ones(grid.shape, bool))
    all_xy = grid.cell_to_world(all_rc)
    inside = (np.abs(all_xy[:, 0] - 1.0) <= 0.25 + 1e-9) & (np.abs(all_xy[:, 1] - 1.0) <= 0.5 + 1e-9)
    assert len(centres) == inside.sum() == 10 * 20
    # A tiny object still owns its centre cell.
    tiny = WorldObject(id=2, cls="Pen", xy=(0.512, 0.512), size=(0.0, 0.0))
    rr, cc = footprint_cells(grid, tiny)
    assert list(zip(rr.tolist(), cc.tolist())) == [(10, 10)]


# -- the rasterisation rules ---------------------------------------------------------------


def test_walls_doors_rooms_on_a_hand_built_world():
    w = two_rooms()
    data = w.occupancy.data
    assert set(np.unique(data).tolist()) == {0, 1}
    # Wall bands: 0.1 m thick, so the cell centres within 0.05 m of x = 3 (two columns).
    row = w.occupancy.world_to_cell([0.5, 2.6])[0][0]
    cols = np.flatnonzero(data[row] == 1)
    xs = w.occupancy.cell_to_world(np.column_stack((np.full(cols.size, row), cols)))[:, 0]
    inner = xs[(xs > 1) & (xs < 5)]
    np.testing.assert_allclose(inner, [2.975, 3.025])
    # The outside is occupied; the door row is open.
    assert data[0, 0] == 1 and data[-1, -1] == 1
    across = w.occupancy.world_to_cell([[2.85, 1.5], [3.15, 1.5]])
    r, c0, c1 = across[0, 0], across[0, 1], across[1, 1]
    assert np.all(data[r, c0 : c1 + 1] == 0)
    wall_row = w.occupancy.world_to_cell([3.0, 2.5])[0][0]
    assert np.any(data[wall_row, c0 : c1 + 1] == 1)
    assert sorted(check_doors(w)[0]) == [1, 2]
    assert check_walls_block(w, [[(3, 0), (3, 3)], [(0, 0), (6, 0)]], w.doors) > 10
    check_reachable(w, w.sample_start(0))
    # Rooms: 0 on the walls, typed.
    assert w.rooms[row, cols[(xs > 1) & (xs < 5)]].tolist() == [0, 0]
    assert w.room_types == {1: "Kitchen", 2: "LivingRoom"}
    closed = two_rooms(door=False)
    with pytest.raises(AssertionError, match="unreachable"):
        check_reachable(closed, closed.sample_start(0))


def test_coarse_resolution_walls_stay_closed_diagonally():
    """At 0.1 m a 0.1 m wall would leak 8-connected motion; the band is widened to 1.5 cells."""
    w = two_rooms(door=False, res=0.1)
    _, n = ndi.label(w.free_mask(), structure=np.ones((3, 3), bool))
    assert n == 2


def test_objects_obstacles_children_and_snapping():
    table = _RawObject(cls="DiningTable", xy=(1.5, 1.5), size=(1.0, 0.6), yaw=0.3, obstacle=True)
    cup = _RawObject(cls="Cup", xy=(1.6, 1.5), size=(0.1, 0.1), height=0.75, parent=0)
    # A painting hung on the shared wall, its centre in the wall band, on the kitchen side.
    painting = _RawObject(cls="Painting", xy=(2.99, 2.0), size=(0.6, 0.05), yaw=math.pi / 2, height=1.2)
    w = two_rooms(objects=[table, cup, painting])
    t, c, p = w.objects
    assert (t.id, c.id, p.id) == (1, 2, 3)
    assert t.obstacle and not c.obstacle and c.parent == 1 and c.height == 0.75
    assert t.room_id == c.room_id == 1
    fp = w.footprint_labels()
    rr, cc = np.nonzero(fp == 1)
    assert np.all(w.occupancy.data[rr, cc] == 1)
    assert fp.max() == 1  # only the table blocks
    # The cup keeps its position (on its parent's footprint), the painting moved off the wall
    # onto a free cell of its own room (the kitchen, x < 3), by less than 10 cm.
    np.testing.assert_allclose(c.xy, [1.6, 1.5])
    r, col = w.occupancy.world_to_cell(p.xy)[0]
    assert w.occupancy.data[r, col] == 0 and w.rooms[r, col] == 1 and p.room_id == 1
    assert np.hypot(*(p.xy - [2.99, 2.0])) < 0.1
    check_objects(w)


def test_navigable_mask_and_sample_start_clearance():
    w = generate_house(11)
    nav = w.navigable_mask(0.18)
    # Independent: obstacles dilated by a disc of 0.18 m, then the largest 8-component.
    free = inflated_free(w, 0.18)
    lab, _ = ndi.label(free, structure=np.ones((3, 3), bool))
    area = np.bincount(lab.ravel())
    area[0] = 0
    np.testing.assert_array_equal(nav, lab == np.argmax(area))
    rng = np.random.default_rng(5)
    blocked = np.argwhere(w.occupancy.data != 0)
    centres = w.occupancy.cell_to_world(blocked)
    for _ in range(20):
        pose = w.sample_start(rng)
        assert pose.shape == (3,) and -math.pi <= pose[2] < math.pi
        d = np.hypot(*(centres - pose[:2]).T).min()
        assert d > 0.18
    assert np.array_equal(w.sample_start(np.random.default_rng(3)), w.sample_start(np.random.default_rng(3)))
    with pytest.raises(ValueError, match="no free cell at least robot_radius=5.0"):
        w.sample_start(0, robot_radius=5.0)
    with pytest.raises(ValueError, match="robot_radius must be > 0"):
        w.navigable_mask(0.0)
    with pytest.raises(TypeError, match="rng must be"):
        w.sample_start("seed")


def test_objects_of_class_and_lookup():
    w = generate_house(2)
    tvs = w.objects_of_class("Television")
    assert tvs and all(o.cls == "Television" for o in tvs)
    assert w.objects_of_class("Unicorn") == ()
    assert w.object_by_id(tvs[0].id) is tvs[0]
    with pytest.raises(ValueError, match="object_id 99999"):
        w.object_by_id(99999)


@settings(max_examples=5)
@given(st.integers(0, 2**32 - 1))
def test_save_load_round_trip(tmp_path_factory, seed):
    w = generate_house(seed, n_rooms=2)
    w = World(
        occupancy=w.occupancy,
        rooms=w.rooms,
        room_types=w.room_types,
        objects=w.objects,
        doors=w.doors,
        name=w.name,
        episodes=(Episode(start=w.sample_start(seed), target="Television"),),
    )
    path = tmp_path_factory.mktemp("w") / "w.npz"
    w.save(path)
    v = World.load(path)
    np.testing.assert_array_equal(v.occupancy.data, w.occupancy.data)
    np.testing.assert_array_equal(v.rooms, w.rooms)
    np.testing.assert_array_equal(v.doors, w.doors)
    assert v.occupancy.resolution == w.occupancy.resolution and v.occupancy.origin == w.occupancy.origin
    assert v.room_types == w.room_types and v.name == w.name
    assert v.objects == w.objects and v.episodes == w.episodes


def test_load_errors(tmp_path):
    with pytest.raises(ValueError, match="path not found"):
        World.load(tmp_path / "none.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a readable .npz semsearch.World file"):
        World.load(junk)
    other = tmp_path / "other.npz"
    np.savez(other, occupancy=np.zeros((2, 2), np.int8))
    with pytest.raises(ValueError, match=r"not a semsearch.World file: it lacks \[.doors., .meta., .rooms.\]"):
        World.load(other)
    meta = np.frombuffer(b'{"format": "something.else"}', dtype=np.uint8)
    np.savez(
        other,
        occupancy=np.zeros((2, 2), np.int8),
        rooms=np.zeros((2, 2), np.int32),
        doors=np.zeros((0, 2, 2)),
        meta=meta,
    )
    with pytest.raises(ValueError, match="format is .something.else."):
        World.load(other)
