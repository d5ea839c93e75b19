"""Small hand-built worlds for the simulator tests (fresh objects on every call)."""

from __future__ import annotations

import numpy as np

from semsearch.mapping import OccupancyGrid
from semsearch.sim import World, WorldObject


def two_room_world(res: float = 0.05) -> World:
    """A 6 m x 3 m box split at x = 3 m by a wall with a door at y in [1.2, 2.0] m.

    Room 1 (x < 3, "LivingRoom"): a sofa (obstacle) at (1.0, 0.5). Room 2 (x > 3,
    "Bedroom"): a TV stand (obstacle) at (5.5, 1.5) with a television on it, a bed
    (obstacle) at (4.5, 0.4) and a toilet on the floor at (4.0, 2.6) that is no obstacle.
    Walls 0.1 m thick on the outside, one at x in [2.95, 3.05].
    """
    w, h = round(6.0 / res), round(3.0 / res)
    xs = (np.arange(w) + 0.5) * res
    ys = (np.arange(h) + 0.5) * res
    X, Y = np.meshgrid(xs, ys)
    occ = np.zeros((h, w), np.int8)
    occ[(X < 0.1) | (X > 5.9) | (Y < 0.1) | (Y > 2.9)] = 1
    occ[(np.abs(X - 3.0) < 0.05 + 1e-9) & ~((Y > 1.2) & (Y < 2.0))] = 1
    objects = (
        WorldObject(id=1, cls="Sofa", xy=(1.0, 0.5), size=(1.6, 0.6), room_id=1, obstacle=True),
        WorldObject(id=2, cls="TVStand", xy=(5.5, 1.5), size=(0.4, 1.0), room_id=2, obstacle=True),
        WorldObject(id=3, cls="Television", xy=(5.6, 1.5), size=(0.1, 0.8), room_id=2, height=0.5,
                    parent=2),
        WorldObject(id=4, cls="Bed", xy=(4.5, 0.45), size=(1.2, 0.6), room_id=2, obstacle=True),
        WorldObject(id=5, cls="Toilet", xy=(4.0, 2.6), size=(0.3, 0.3), room_id=2),
    )
    for o in objects:
        if o.obstacle:
            c, s = np.cos(o.yaw), np.sin(o.yaw)
            u = (X - o.xy[0]) * c + (Y - o.xy[1]) * s
            v = -(X - o.xy[0]) * s + (Y - o.xy[1]) * c
            occ[(np.abs(u) <= o.size[0] / 2) & (np.abs(v) <= o.size[1] / 2)] = 1
    rooms = np.where(X < 3.0, 1, 2).astype(np.int32)
    rooms[occ == 1] = 0
    return World(
        occupancy=OccupancyGrid(data=occ, resolution=res),
        rooms=rooms,
        room_types={1: "LivingRoom", 2: "Bedroom"},
        objects=objects,
        doors=np.array([[[3.0, 1.2], [3.0, 2.0]]]),
        name="two_rooms",
    )
