"""Independent validity checks of a World, shared by the loader and generator tests.

They use only the world's arrays and plain geometry (scipy's binary_dilation for the robot's
inflation, not the package's own navigable_mask), so they can catch the loaders' mistakes.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage as ndi

ROBOT_RADIUS = 0.18
EIGHT = np.ones((3, 3), dtype=bool)


def disk(radius_cells: float) -> np.ndarray:
    n = math.floor(radius_cells)
    yy, xx = np.mgrid[-n : n + 1, -n : n + 1]
    return (xx * xx + yy * yy) <= radius_cells * radius_cells


def inflated_free(world, radius: float = ROBOT_RADIUS) -> np.ndarray:
    """Free cells not within ``radius`` of a non-free cell (obstacles dilated by a disc)."""
    blocked = world.occupancy.data != 0
    grown = ndi.binary_dilation(blocked, structure=disk(radius / world.occupancy.resolution))
    return ~grown


def cells_along(world, p, q, step_frac: float = 0.2) -> np.ndarray:
    """Cells (row, col) visited by the segment p -> q, sampled every step_frac * res."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    n = max(int(np.ceil(np.hypot(*(q - p)) / (step_frac * world.occupancy.resolution))), 1)
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    rc = world.occupancy.world_to_cell(p + t * (q - p))
    return np.unique(rc, axis=0)


def value_at(world, xy) -> int:
    r, c = world.occupancy.world_to_cell(np.asarray(xy, float))[0]
    return int(world.occupancy.data[r, c])


def in_rect(obj, xy, pad: float) -> bool:
    d = np.asarray(xy, float) - obj.xy
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    u, v = c * d[0] + s * d[1], -s * d[0] + c * d[1]
    return abs(u) <= obj.size[0] / 2 + pad and abs(v) <= obj.size[1] / 2 + pad


def check_objects(world, radius: float = ROBOT_RADIUS, see_within: float = 2.5) -> None:
    """Every object is on free space, its own footprint or its parent's; and seeable:
    a cell of the main component of the inflated free space lies within see_within [m]
    (half the detector's default 5 m range; a pillow at the head of a bed is ~2 m from the
    bed's foot)."""
    res = world.occupancy.resolution
    by_id = {o.id: o for o in world.objects}
    free = inflated_free(world, radius)
    lab, _ = ndi.label(free, structure=EIGHT)
    area = np.bincount(lab.ravel())
    area[0] = 0
    main = lab == int(np.argmax(area))
    dist = ndi.distance_transform_edt(~main) * res
    for o in world.objects:
        v = value_at(world, o.xy)
        if v != 0:
            ok = o.obstacle and in_rect(o, o.xy, res)
            if o.parent:
                p = by_id[o.parent]
                ok = ok or (p.obstacle and in_rect(p, o.xy, res))
            assert ok, (
                f"{world.name}: object {o.id} {o.cls} at {o.xy} lies on an occupied cell not its footprint"
            )
        r, c = world.occupancy.world_to_cell(o.xy)[0]
        assert dist[r, c] <= see_within, (
            f"{world.name}: object {o.id} {o.cls} is {dist[r, c]:.2f} m from reachable space"
        )
        if o.room_id:
            assert o.room_id in world.room_types


def check_reachable(world, start, radius: float = ROBOT_RADIUS) -> None:
    """Every room has a cell in the start's 8-connected component of the inflated free space."""
    free = inflated_free(world, radius)
    r, c = world.occupancy.world_to_cell(np.asarray(start[:2], float))[0]
    assert free[r, c], f"{world.name}: start {start} is not clear of obstacles by {radius} m"
    lab, _ = ndi.label(free, structure=EIGHT)
    comp = lab == lab[r, c]
    for k, t in world.room_types.items():
        assert (comp & (world.rooms == k)).any(), f"{world.name}: room {k} ({t}) is unreachable from {start}"


def check_doors(world, probe: float = 0.3, rooms_required: int = 2):
    """Each door: its midpoint's neighbourhood across the wall is free, and rooms on at least
    ``rooms_required`` of its sides (R2V doors may join spaces the annotation left unlabelled).

    Returns the (room, room) pairs, for comparison with the source.
    """
    res = world.occupancy.resolution
    pairs = []
    for seg in world.doors:
        d = seg[1] - seg[0]
        n = np.array([-d[1], d[0]]) / np.hypot(*d)
        m = 0.5 * (seg[0] + seg[1])
        half_depth = 0.05 + 2 * res
        rc = cells_along(world, m - half_depth * n, m + half_depth * n)
        vals = world.occupancy.data[rc[:, 0], rc[:, 1]]
        assert np.all(vals == 0), f"{world.name}: door {seg.tolist()} is blocked at its midpoint"
        sides = []
        for sgn in (1.0, -1.0):
            found = 0
            for dist in np.arange(half_depth, probe + 1e-9, res / 2):
                r, c = world.occupancy.world_to_cell(m + sgn * dist * n)[0]
                if world.rooms[r, c] > 0:
                    found = int(world.rooms[r, c])
                    break
            sides.append(found)
        ok = sum(s > 0 for s in sides) >= rooms_required
        assert ok, f"{world.name}: door {seg.tolist()} has no room on a side: {sides}"
        pairs.append(tuple(sides))
    return pairs


def check_walls_block(
    world, walls, doors, spacing: float = 0.3, reach: float = 0.25, door_clearance: float | None = None
) -> int:
    """A short segment crossing a wall away from every door passes an occupied cell.

    walls, doors: (M, 2, 2) source segments [m]; crossings closer than door_clearance [m]
    (default 0.15 m + 2 cells) to a door are skipped. Returns the number of crossings tested.
    """
    res = world.occupancy.resolution
    tested = 0
    doors = np.asarray(doors, float).reshape(-1, 2, 2)
    for p, q in np.asarray(walls, float).reshape(-1, 2, 2):
        d = q - p
        length = float(np.hypot(*d))
        if length < 0.5:
            continue
        u = d / length
        n = np.array([-u[1], u[0]])
        for t in np.arange(0.2, length - 0.2 + 1e-9, spacing):
            x = p + t * u
            if len(doors):
                a, b = doors[:, 0], doors[:, 1]
                ab = b - a
                L2 = np.maximum((ab * ab).sum(1), 1e-12)
                s = np.clip(((x - a) * ab).sum(1) / L2, 0, 1)
                near = np.hypot(*(a + s[:, None] * ab - x).T)
                if near.min() < (0.15 + 2 * res if door_clearance is None else door_clearance):
                    continue
            rc = cells_along(world, x - reach * n, x + reach * n)
            inside = world.occupancy.cell_inside(rc)
            vals = world.occupancy.data[rc[inside, 0], rc[inside, 1]]
            assert np.any(vals == 1), (
                f"{world.name}: crossing the wall {p.tolist()}-{q.tolist()} at {x} is free"
            )
            tested += 1
    return tested
