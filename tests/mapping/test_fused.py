"""FusedMap: room assignment of objects, exact save/load round trips, clear errors on bad files."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from semsearch.mapping import FusedMap, MapObject, OccupancyGrid
from tests.strategies import occupancy_grids

CLASSES = ("Television", "Sofa", "Toilet")


def obj(i, xy, probs=(0.7, 0.2, 0.1), **kw):
    return MapObject(id=i, mean=xy, cov=np.array([[0.02, 0.005], [0.005, 0.01]]), class_probs=probs, **kw)


@st.composite
def fused_maps(draw):
    grid = draw(occupancy_grids(max_side=20))
    rooms = draw(hnp.arrays(np.int32, grid.shape, elements=st.integers(0, 5)))
    n = draw(st.integers(0, 5))
    objects = []
    for i in range(n):
        xy = grid.cell_to_world(np.array([[draw(st.integers(0, grid.height - 1)), draw(st.integers(0, grid.width - 1))]]))[0]
        p = np.array(draw(st.lists(st.floats(0.01, 1.0), min_size=3, max_size=3)))
        objects.append(obj(10 * i + 1, xy, p / p.sum(), n_observations=draw(st.integers(0, 50)),
                           last_seen=draw(st.floats(0, 1e4))))
    return FusedMap.fuse(grid, objects, rooms, classes=CLASSES, stamp=draw(st.floats(0, 1e5)))


@settings(max_examples=30)
@given(fused_maps())
def test_save_load_round_trip_is_exact(tmp_path_factory, fused):
    path = tmp_path_factory.mktemp("fm") / "map.npz"
    fused.save(path)
    back = FusedMap.load(path)
    assert back == fused
    assert back.object_rooms == fused.object_rooms
    assert back.rooms.dtype == np.int32 and back.grid.data.dtype == np.int8


def test_fuse_assigns_room_of_cell_or_nearest_room_cell():
    data = np.zeros((5, 9), np.int8)
    data[:, 4] = 1  # a wall between two rooms
    grid = OccupancyGrid(data=data, resolution=1.0, origin=(0.0, 0.0, 0.0))
    rooms = np.zeros((5, 9), np.int32)
    rooms[:, :4] = 1
    rooms[:, 5:] = 2
    objects = [
        obj(0, [0.5, 0.5]),  # in room 1
        obj(1, [8.5, 4.5]),  # in room 2
        obj(2, [4.5, 2.5]),  # on the wall column, equidistant: either room, but a room
        obj(3, [4.9, 2.5]),  # on the wall; room 2 cells are as near as room 1 ones -> a room
        obj(4, [20.0, 2.5]),  # off the grid to the east: nearest room is 2
        obj(5, [-3.0, -3.0]),  # off the grid south-west: room 1
    ]
    fused = FusedMap.fuse(grid, objects, rooms, classes=CLASSES, stamp=1.0)
    got = fused.object_rooms
    assert got[0] == 1 and got[1] == 2 and got[4] == 2 and got[5] == 1
    assert got[2] in (1, 2) and got[3] in (1, 2)
    assert [o.id for o in fused.objects_in_room(2)] == sorted(i for i, r in got.items() if r == 2)
    assert fused.room_ids().tolist() == [1, 2]


def test_fuse_without_rooms_gives_room_zero():
    grid = OccupancyGrid(data=np.zeros((3, 3), np.int8), resolution=1.0)
    fused = FusedMap.fuse(grid, [obj(0, [1.5, 1.5], room_id=4)], None, classes=CLASSES)
    assert fused.object_rooms == {0: 0}
    assert fused.rooms.shape == (3, 3) and not fused.rooms.any()


def test_validation():
    grid = OccupancyGrid(data=np.zeros((3, 3), np.int8), resolution=1.0)
    with pytest.raises(ValueError, match=r"rooms must have the grid's shape \(3, 3\), got \(2, 3\)"):
        FusedMap(grid=grid, classes=CLASSES, rooms=np.zeros((2, 3), np.int32))
    with pytest.raises(ValueError, match="rooms labels must be >= 0"):
        FusedMap(grid=grid, classes=CLASSES, rooms=-np.ones((3, 3), np.int32))
    with pytest.raises(ValueError, match="unique ids, got duplicates \\[1\\]"):
        FusedMap(grid=grid, classes=CLASSES, objects=(obj(1, [0, 0]), obj(1, [1, 1])))
    with pytest.raises(ValueError, match="class_probs must have len\\(classes\\) = 2 entries, got 3"):
        FusedMap(grid=grid, classes=("a", "b"), objects=(obj(1, [0, 0]),))
    with pytest.raises(ValueError, match="classes must be unique"):
        FusedMap(grid=grid, classes=("a", "a"))
    with pytest.raises(TypeError, match="grid must be an OccupancyGrid"):
        FusedMap(grid=np.zeros((3, 3)), classes=CLASSES)


def test_bad_files(tmp_path):
    with pytest.raises(ValueError, match="path not found"):
        FusedMap.load(tmp_path / "none.npz")
    (tmp_path / "junk.npz").write_bytes(b"junk")
    with pytest.raises(ValueError, match="not a readable .npz semsearch.FusedMap file"):
        FusedMap.load(tmp_path / "junk.npz")
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(ValueError, match=r"lacks \['grid', 'meta', 'rooms'\]"):
        FusedMap.load(tmp_path / "other.npz")
    # an archive with a pickled object array is refused, never unpickled
    np.savez(tmp_path / "pickled.npz", grid=np.zeros((2, 2), np.int8), rooms=np.zeros((2, 2), np.int32),
             meta=np.array([{"evil": 1}], dtype=object))
    with pytest.raises(ValueError, match="not a readable .npz semsearch.FusedMap file.*allow_pickle"):
        FusedMap.load(tmp_path / "pickled.npz")
    grid = OccupancyGrid(data=np.zeros((2, 2), np.int8), resolution=1.0)
    FusedMap(grid=grid, classes=CLASSES).save(tmp_path / "ok.npz")
    with zipfile.ZipFile(tmp_path / "ok.npz") as z:
        meta = json.loads(np.lib.format.read_array(z.open("meta.npy")).tobytes())
    assert meta["format"] == "semsearch.FusedMap" and meta["version"] == 1
    meta["version"] = 99
    np.savez(tmp_path / "future.npz", grid=np.zeros((2, 2), np.int8), rooms=np.zeros((2, 2), np.int32),
             meta=np.frombuffer(json.dumps(meta).encode(), np.uint8))
    with pytest.raises(ValueError, match="format version 99"):
        FusedMap.load(tmp_path / "future.npz")


def test_save_is_atomic(tmp_path, monkeypatch):
    grid = OccupancyGrid(data=np.zeros((2, 2), np.int8), resolution=1.0)
    first = FusedMap(grid=grid, classes=CLASSES, stamp=1.0)
    first.save(tmp_path / "m.npz")

    def fail(*args, **kwargs):
        raise OSError("disk full")

    import os

    monkeypatch.setattr(os, "fsync", fail)
    with pytest.raises(OSError, match="disk full"):
        FusedMap(grid=grid, classes=CLASSES, stamp=2.0).save(tmp_path / "m.npz")
    monkeypatch.undo()
    assert FusedMap.load(tmp_path / "m.npz").stamp == 1.0
    assert [p.name for p in tmp_path.iterdir()] == ["m.npz"]
