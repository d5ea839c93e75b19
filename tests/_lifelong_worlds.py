"""A three-room row house for the lifelong tests (fresh objects on every call)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from semsearch.mapping import FusedMap, MapObject, OccupancyGrid
from semsearch.sim import World, WorldObject

CLASSES = ("Bed", "Sofa", "TVStand", "Television", "Toilet")


def row_house(res: float = 0.05) -> World:
    """12 m x 3 m, three rooms in a row split by walls at x = 4 and 8 m with doors at
    y in [1.1, 1.9] m. Room 1 (x < 4, "Bedroom"): a bed. Room 2 ("Bathroom"): a toilet on
    the floor. Room 3 (x > 8, "LivingRoom"): a sofa and a TV stand at (11.5, 1.5) with a
    television on it."""
    w, h = round(12.0 / res), round(3.0 / res)
    xs = (np.arange(w) + 0.5) * res
    ys = (np.arange(h) + 0.5) * res
    X, Y = np.meshgrid(xs, ys)
    occ = np.zeros((h, w), np.int8)
    occ[(X < 0.1) | (X > 11.9) | (Y < 0.1) | (Y > 2.9)] = 1
    for xw in (4.0, 8.0):
        occ[(np.abs(X - xw) < 0.05 + 1e-9) & ~((Y > 1.1) & (Y < 1.9))] = 1
    objects = (
        WorldObject(id=1, cls="Bed", xy=(1.5, 0.5), size=(1.8, 0.7), room_id=1, obstacle=True),
        WorldObject(id=2, cls="Toilet", xy=(6.0, 2.6), size=(0.3, 0.3), room_id=2),
        WorldObject(id=3, cls="Sofa", xy=(10.0, 0.45), size=(1.6, 0.6), room_id=3, obstacle=True),
        WorldObject(id=4, cls="TVStand", xy=(11.5, 1.5), size=(0.4, 1.0), room_id=3, obstacle=True),
        WorldObject(id=5, cls="Television", xy=(11.6, 1.5), size=(0.1, 0.8), room_id=3, height=0.5,
                    parent=4),
    )
    for o in objects:
        if o.obstacle:
            occ[(np.abs(X - o.xy[0]) <= o.size[0] / 2) & (np.abs(Y - o.xy[1]) <= o.size[1] / 2)] = 1
    rooms = np.select([X < 4.0, X < 8.0], [1, 2], 3).astype(np.int32)
    rooms[occ == 1] = 0
    return World(
        occupancy=OccupancyGrid(data=occ, resolution=res),
        rooms=rooms,
        room_types={1: "Bedroom", 2: "Bathroom", 3: "LivingRoom"},
        objects=objects,
        doors=np.array([[[4.0, 1.1], [4.0, 1.9]], [[8.0, 1.1], [8.0, 1.9]]]),
        name="row_house",
    )


def corner_room(res: float = 0.05) -> World:
    """4 m x 4 m, split by a partition at x = 2 m from the south wall up to y = 2.5 m; a
    television on the floor at (1, 1), west of the partition. East of it the television
    is seen only over the partition's end: from (2.5, y) for y above about 3.2 m."""
    X, Y, occ = _square(res)
    occ[(np.abs(X - 2.0) < 0.06) & (Y < 2.5)] = 1
    return _tv_room(occ, res, (1.0, 1.0), (0.1, 0.6), "corner_room")


def _square(res: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int8]]:
    """Cell-centre coordinates X, Y of a 4 m x 4 m map and its occupancy, walled round."""
    n = round(4.0 / res)
    xs = (np.arange(n) + 0.5) * res
    X, Y = np.meshgrid(xs, xs)
    occ = np.zeros((n, n), np.int8)
    occ[(X < 0.1) | (X > 3.9) | (Y < 0.1) | (Y > 3.9)] = 1
    return X, Y, occ


def _tv_room(occ: NDArray[np.int8], res: float, xy: tuple[float, float], size: tuple[float, float],
             name: str) -> World:
    """One living room (every free cell) with a television on the floor at ``xy``."""
    return World(
        occupancy=OccupancyGrid(data=occ, resolution=res),
        rooms=np.where(occ == 0, 1, 0).astype(np.int32),
        room_types={1: "LivingRoom"},
        objects=(WorldObject(id=1, cls="Television", xy=xy, size=size, room_id=1),),
        doors=np.zeros((0, 2, 2)),
        name=name,
    )


def saved_map(world: World, *, last_seen: float = 0.0) -> FusedMap:
    """The map a mission that saw everything would have saved: the true grid and one
    object per true object, certain of its class, at its true position."""
    objs = tuple(
        MapObject(id=k, mean=o.xy, cov=np.eye(2) * 0.01, class_probs=np.eye(len(CLASSES))[CLASSES.index(o.cls)],
                  n_observations=20, last_seen=last_seen)
        for k, o in enumerate(world.objects)
    )
    return FusedMap.fuse(world.occupancy, objs, world.rooms, classes=CLASSES, stamp=last_seen)


def closet_room(res: float = 0.05) -> World:
    """4 m x 4 m with a closed closet in its south-west corner: walls one cell thick at
    x = 0.8 m and y = 0.8 m around a television on the floor at (0.45, 0.45). No cell the
    robot can reach sees it (the closet's door is shut)."""
    X, Y, occ = _square(res)
    occ[((np.abs(X - 0.8) < 0.025 + 1e-9) & (Y < 0.825)) | ((np.abs(Y - 0.8) < 0.025 + 1e-9) & (X < 0.825))] = 1
    return _tv_room(occ, res, (0.45, 0.45), (0.1, 0.3), "closet_room")
