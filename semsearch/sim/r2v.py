"""Worlds from R2V floor plans (Liu et al., "Raster-to-Vector", ICCV 2017; LIFULL HOME'S plans).

One record (a line of ``r2v_floorplans.jsonl``) has ``walls`` and ``doors_segments`` as
``[x0, y0, x1, y1]`` in image pixels (y down), ``meters_per_px_estimate``, ``rooms`` with a
``type`` and a ``polygon`` in pixels (flood fill between walls and doors), and ``objects``:
the plan's fixtures with a ``class``, a ``bbox`` ``[x0, y0, x1, y1]``, a ``position`` and a
``room``.

Frame: ``x = (px - px_min) * s``, ``y = (py_max - py) * s`` [m] with ``s`` the scale
[m/px] and ``px_min``, ``py_max`` the walls' extreme pixel coordinates: the image's y axis
is flipped, so the world is the plan seen from above, not mirrored.

What becomes what (the rules of :mod:`semsearch.sim.world`):

- floor: the room polygons grown by ``polygon_gap_px`` (3 px) so they reach the wall lines
  (the flood fill stops a few pixels short of them); everything else, including regions the
  annotation left unlabelled, is outside and occupied;
- walls: bands of ``wall_thickness`` (0.1 m) around every wall segment;
- doors: a door segment whose two sides (probed ``0.3 m`` off its midpoint) are both floor
  is cut through the walls and listed; others (entrances, balcony windows drawn as doors on
  the outer wall) stay closed. Thick walls drawn as two parallel faces, and the few doors
  drawn beside their wall, are cut through as well (walls parallel to the door, alongside it,
  up to 0.3 m away);
- rooms: their type through :data:`R2V_ROOM_TYPES`; a ``+``-joined open plan takes the
  first of its parts in the order of :data:`R2V_JOINED_PRIORITY` (a kitchen-living room
  is a Kitchen: its fixtures are kitchen fixtures);
- objects: the fixtures, class through :data:`R2V_FIXTURE_CLASSES` (their own name where
  ProcTHOR has no such class), footprint the bbox (yaw 0), height 0. Fixtures named in
  ``obstacles`` (default :data:`R2V_OBSTACLES`: toilets, bathtubs, cooking counters) block;
  the rest (basins, entrances, stairs, special symbols) do not.
"""

from __future__ import annotations

import os
from collections.abc import Collection, Iterator, Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from scipy import ndimage as ndi

from semsearch._io import in_file, missing_file, parse_json
from semsearch._validation import (
    _short,
    bounded_repr,
    check_finite_scalar,
    check_json_label,
    check_json_list,
    check_positive,
)
from semsearch.sim.world import (
    MAX_WORLD_ITEMS,
    World,
    _band_mask,
    _polygon_mask,
    _RawObject,
    _wall_half,
    assemble_world,
    grid_geometry,
)

__all__ = [
    "R2V_FIXTURE_CLASSES",
    "R2V_JOINED_PRIORITY",
    "R2V_OBSTACLES",
    "R2V_ROOM_TYPES",
    "load_r2v",
    "read_r2v",
]

#: R2V room type -> ProcTHOR room type (CamelCase of its own name where ProcTHOR has none).
R2V_ROOM_TYPES: Mapping[str, str] = MappingProxyType(
    {
        "bathroom": "Bathroom",
        "washing_room": "Bathroom",
        "bedroom": "Bedroom",
        "kitchen": "Kitchen",
        "living_room": "LivingRoom",
        "hallway": "Hallway",
        "closet": "Closet",
        "balcony": "Balcony",
        "other": "Other",
    }
)

#: The part that names a ``+``-joined open plan (first match wins).
R2V_JOINED_PRIORITY = (
    "Kitchen",
    "Bathroom",
    "LivingRoom",
    "Bedroom",
    "Hallway",
    "Closet",
    "Balcony",
    "Other",
)

#: R2V fixture -> ProcTHOR / AI2-THOR class; fixtures not listed keep their own name.
R2V_FIXTURE_CLASSES: Mapping[str, str] = MappingProxyType(
    {
        "toilet": "Toilet",
        "washing_basin": "Sink",
        "bathtub": "Bathtub",
        "cooking_counter": "CounterTop",
    }
)

#: Fixtures (R2V names) whose bbox is an obstacle by default.
R2V_OBSTACLES = frozenset({"toilet", "bathtub", "cooking_counter"})


def read_r2v(path: str | os.PathLike[str]) -> Iterator[dict[str, Any]]:
    """The records of an R2V ``.jsonl`` file, one dict per non-empty line, in file order."""
    p = Path(path)
    if not p.is_file():
        raise missing_file("path", p)
    with open(p, "rb") as fh:
        for n, line in enumerate(fh, 1):
            if line.strip():
                yield parse_json(line, f"line {n} of {str(p)!r}")


def room_type(r2v_type: str) -> str:
    """The ProcTHOR-style room type of an R2V room type (``+``-joined allowed).

    Examples
    --------
    >>> room_type("kitchen+living_room"), room_type("bedroom"), room_type("garage")
    ('Kitchen', 'Bedroom', 'Garage')
    """
    parts = [R2V_ROOM_TYPES.get(p, _camel(p)) for p in str(r2v_type).split("+") if p]
    if not parts:
        return "Other"
    for name in R2V_JOINED_PRIORITY:
        if name in parts:
            return name
    return parts[0]


def _camel(name: str) -> str:
    return "".join(w[:1].upper() + w[1:] for w in name.replace("-", "_").split("_") if w) or "Other"


def _numbers(value: Any, what: str, shape: str) -> np.ndarray:
    """``value`` as a finite float64 array (JSON numbers only: no strings, no bools)."""
    if isinstance(value, (str, bytes, Mapping)):
        raise TypeError(f"record field {what!r} must be {shape}, got {bounded_repr(value)}")
    try:
        arr = np.asarray(value)
        if arr.dtype.kind not in "iuf":
            if arr.dtype.kind == "O" and arr.size and all(
                isinstance(v, int) and not isinstance(v, bool) for v in arr.ravel()
            ):
                pass  # Python ints too large for int64: float64 below, checked for overflow
            elif arr.size:
                raise TypeError(
                    f"record field {what!r} must be {shape} of numbers, got {bounded_repr(value)}"
                )
        arr = np.asarray(value, dtype=np.float64)
    except (ValueError, OverflowError) as exc:
        raise ValueError(
            f"record field {what!r} must be {shape} of numbers, got {bounded_repr(value)}"
        ) from exc
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"record field {what!r} must be finite, got {bounded_repr(value)}")
    return arr


def _segments(value: Any, what: str) -> np.ndarray:
    arr = _numbers(value, what, "a list of [x0, y0, x1, y1]")
    if arr.size % 4:
        raise ValueError(
            f"record field {what!r} must be a list of [x0, y0, x1, y1], got {bounded_repr(value)}"
        )
    return arr.reshape(-1, 4)


def _parallel_offset(door: np.ndarray, walls: np.ndarray, max_gap: float = 0.3) -> float:
    """How far [m] the farthest wall parallel to ``door`` and alongside it lies, up to ``max_gap``.

    Plans draw thick walls as their two faces, and a few doors beside their wall; a door cut
    must pass all of these.
    """
    d = door[1] - door[0]
    length = float(np.hypot(*d))
    u = d / length
    n = np.array([-u[1], u[0]])
    best = 0.0
    for p, q in walls:
        w = q - p
        lw = float(np.hypot(*w))
        if lw == 0.0 or abs(u[0] * w[1] - u[1] * w[0]) > 0.05 * lw:
            continue
        off = abs(float((p - door[0]) @ n))
        s0, s1 = sorted((float((p - door[0]) @ u), float((q - door[0]) @ u)))
        if off <= max_gap and s0 < length and s1 > 0.0:
            best = max(best, off)
    return best


def _floor_and_rooms(
    labels: np.ndarray,
    walls: np.ndarray,
    doors: np.ndarray,
    shape: tuple[int, int],
    res: float,
    origin: tuple[float, float],
    wall_thickness: float,
    gap: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The building's floor and the room labels grown over it up to the walls.

    Outside = the space that is not wall (all doors closed) and is connected to the grid's
    border; floor = the rest, not wall, plus the room polygons grown by ``gap`` [m] (should a
    wall line leave a hole, the rooms still get their polygon). Labels spread from the
    polygons over the floor without crossing walls (a watershed on flat ground); floor
    reached by no room (an unlabelled region) stays 0.
    """
    from skimage.segmentation import watershed

    half = _wall_half(wall_thickness, res)
    closed = _band_mask(shape, res, origin, np.concatenate([walls, doors]).reshape(-1, 2, 2), half)
    open_space, _n = ndi.label(~closed)
    border = np.unique(
        np.concatenate([open_space[0, :], open_space[-1, :], open_space[:, 0], open_space[:, -1]])
    )
    outside = np.isin(open_space, border[border > 0])
    grown = labels.copy()
    if gap > 0 and labels.any():
        dist, (ir, ic) = ndi.distance_transform_edt(labels == 0, return_indices=True)
        near = (labels == 0) & (dist <= gap / res + 0.5)
        grown[near] = labels[ir[near], ic[near]]
    floor = (~outside & ~closed) | (grown > 0)
    spread = watershed(np.zeros(shape, dtype=np.float64), markers=grown, mask=floor & ~closed)
    out = np.where(grown > 0, grown, spread).astype(np.int32)
    return floor | (out > 0), out


def load_r2v(
    record: Mapping[str, Any],
    resolution: float = 0.05,
    *,
    meters_per_px: float | None = None,
    wall_thickness: float = 0.1,
    polygon_gap_px: float = 3.0,
    obstacles: Collection[str] = R2V_OBSTACLES,
    robot_radius: float | None = 0.18,
    max_cells: int | None = None,
    max_extent: float | None = None,
) -> World:
    """Load one R2V floor-plan record as a :class:`~semsearch.sim.world.World`.

    Parameters
    ----------
    record : mapping
        One parsed line of ``r2v_floorplans.jsonl`` (see :func:`read_r2v`).
    resolution : float
        Cell side [m], > 0.
    meters_per_px : float, optional
        Scale [m/px]; default the record's ``meters_per_px_estimate``.
    wall_thickness : float
        Width of the wall bands [m], > 0.
    polygon_gap_px : float
        How far [px] the room polygons are grown to reach the wall lines, >= 0.
    obstacles : collection of str
        R2V fixture names whose bbox blocks (default :data:`R2V_OBSTACLES`).
    robot_radius : float or None
        Keep only what a disc robot of this radius [m] can reach (see Notes); ``None``
        keeps the plan as drawn.
    max_cells, max_extent : optional
        Largest grid [cells] and longest side [m] accepted; default
        :data:`~semsearch.sim.world.MAX_WORLD_CELLS` (loading costs about 100 bytes and
        1 microsecond per cell) and :data:`~semsearch.sim.world.MAX_WORLD_EXTENT`.

    Returns
    -------
    World
        Named by the record's ``id``, without episodes.

    Raises
    ------
    TypeError, ValueError
        On a record that lacks a field or has a malformed one (the message names the
        record's ``id`` and the field), on a plan larger than the limits, or on one
        whose walls all have zero length.

    Notes
    -----
    The plans are annotations of images: some hold two flats, rooms whose door was not
    drawn, or specks of a few square centimetres typed "other". With ``robot_radius`` set
    (the default 0.18 m), the world keeps the free space connected to the largest region
    where such a robot can go (:meth:`World.navigable_mask`); free space not connected to
    it becomes occupied, with its rooms, objects and doors. A room left with no navigable cell (a
    speck, a closet behind a door narrower than the robot) loses its label (0) and type; its
    cells stay as they are. Every remaining room can then be entered.

    Examples
    --------
    >>> rec = {"id": "two_rooms", "meters_per_px_estimate": 0.02,
    ...        "walls": [[0, 0, 400, 0], [400, 0, 400, 200], [400, 200, 0, 200],
    ...                  [0, 200, 0, 0], [200, 0, 200, 200]],
    ...        "doors_segments": [[200, 80, 200, 130]],
    ...        "rooms": [{"id": "room|1", "type": "bedroom",
    ...                   "polygon": [[3, 3], [197, 3], [197, 197], [3, 197]]},
    ...                  {"id": "room|2", "type": "kitchen+living_room",
    ...                   "polygon": [[203, 3], [397, 3], [397, 197], [203, 197]]}],
    ...        "objects": [{"class": "toilet", "bbox": [20, 20, 50, 60], "room": "room|1"}]}
    >>> w = load_r2v(rec)
    >>> w.room_types, len(w.doors), w.objects[0].cls, w.objects[0].size.tolist()
    ({1: 'Bedroom', 2: 'Kitchen'}, 1, 'Toilet', [0.6, 0.8])
    """
    if not isinstance(record, Mapping):
        raise TypeError(f"record must be a mapping (a parsed R2V line), got {_short(record)}")
    res = check_positive("resolution", resolution, "m")
    rid = record.get("id")
    with in_file(f"R2V record {bounded_repr(rid, 80)}" if rid is not None else "R2V record"):
        for key in ("walls", "rooms"):
            if key not in record:
                raise ValueError(f"record lacks the field {key!r}")
        return _load(record, res, meters_per_px, wall_thickness, polygon_gap_px, obstacles,
                     robot_radius, max_cells, max_extent)


def _load(
    record: Mapping[str, Any],
    res: float,
    meters_per_px: float | None,
    wall_thickness: float,
    polygon_gap_px: float,
    obstacles: Collection[str],
    robot_radius: float | None,
    max_cells: int | None,
    max_extent: float | None,
) -> World:
    if meters_per_px is None:
        if "meters_per_px_estimate" not in record:
            raise ValueError("record lacks 'meters_per_px_estimate'; pass meters_per_px")
        scale = check_positive("record['meters_per_px_estimate']", record["meters_per_px_estimate"], "m/px")
    else:
        scale = check_positive("meters_per_px", meters_per_px, "m/px")
    gap = check_finite_scalar("polygon_gap_px", polygon_gap_px)
    if gap < 0.0:
        raise ValueError(f"polygon_gap_px must be >= 0 [px], got {gap!r}")
    for key in ("walls", "doors_segments", "rooms", "objects"):
        if isinstance(record.get(key), list) and len(record[key]) > MAX_WORLD_ITEMS:
            raise ValueError(
                f"record field {key!r} lists {len(record[key])} items, more than "
                f"MAX_WORLD_ITEMS={MAX_WORLD_ITEMS} (semsearch.sim.world)"
            )
    walls_px = _segments(record["walls"], "walls")
    if walls_px.shape[0] == 0:
        raise ValueError("record field 'walls' must not be empty")
    if not np.any((walls_px[:, 0] != walls_px[:, 2]) | (walls_px[:, 1] != walls_px[:, 3])):
        raise ValueError(
            f"record field 'walls' has {walls_px.shape[0]} segment(s), all of zero length: the plan "
            "has no walls"
        )
    doors_px = _segments(record.get("doors_segments") or [], "doors_segments")
    px_min = float(walls_px[:, [0, 2]].min())
    py_max = float(walls_px[:, [1, 3]].max())

    def to_world(px: Any, what: str) -> np.ndarray:
        a = np.asarray(px, dtype=np.float64).reshape(-1, 2)
        with np.errstate(over="ignore", invalid="ignore"):
            out = np.column_stack(((a[:, 0] - px_min) * scale, (py_max - a[:, 1]) * scale))
        if not np.all(np.isfinite(out)):
            raise ValueError(
                f"record field {what!r} has coordinates that overflow to infinity in metres "
                f"(scale {scale!r} m/px), got {bounded_repr(np.asarray(px).tolist())}"
            )
        return out

    walls = to_world(walls_px.reshape(-1, 2), "walls").reshape(-1, 2, 2)
    doors = to_world(doors_px.reshape(-1, 2), "doors_segments").reshape(-1, 2, 2)
    pts = walls.reshape(-1, 2)
    polygons = []
    types: dict[int, str] = {}
    index: dict[str, int] = {}
    for k, room in enumerate(check_json_list("record field 'rooms'", record["rooms"])):
        poly = room.get("polygon") if isinstance(room, Mapping) else None
        if not isinstance(poly, list) or len(poly) < 3:
            raise ValueError(f"rooms[{k}].polygon must list >= 3 [x, y] vertices, got {bounded_repr(poly)}")
        vertices = _numbers(poly, f"rooms[{k}].polygon", "a list of [x, y] vertices")
        if vertices.ndim != 2 or vertices.shape[1] != 2:
            raise ValueError(f"rooms[{k}].polygon must list >= 3 [x, y] vertices, got {bounded_repr(poly)}")
        polygons.append(to_world(vertices, f"rooms[{k}].polygon"))
        rtype = room.get("type", "other")
        if not isinstance(rtype, str):
            raise TypeError(f"rooms[{k}].type must be a string, got {bounded_repr(rtype)}")
        types[k + 1] = room_type(rtype)
        index[check_json_label(f"rooms[{k}].id", room.get("id"), str(k))] = k + 1
        pts = np.concatenate([pts, polygons[-1]])
    origin, shape = grid_geometry(
        pts.min(axis=0), pts.max(axis=0), res, margin=0.25, max_cells=max_cells,
        max_extent=max_extent, what="the plan",
    )

    labels = np.zeros(shape, dtype=np.int32)
    for k, poly in enumerate(polygons):
        labels[_polygon_mask(shape, res, origin, poly)] = k + 1
    inside, labels = _floor_and_rooms(labels, walls, doors, shape, res, origin, wall_thickness, gap * scale)

    # Interior doors: both sides of the midpoint are floor.
    keep = []
    depths: list[float] = []
    probe = 0.3
    for seg in doors:
        d = seg[1] - seg[0]
        length = float(np.hypot(*d))
        if length == 0.0:
            continue
        n = np.array([-d[1], d[0]]) / length
        mid = 0.5 * (seg[0] + seg[1])
        sides = np.array([mid + probe * n, mid - probe * n])
        col = np.floor((sides[:, 0] - origin[0]) / res)
        row = np.floor((sides[:, 1] - origin[1]) / res)
        ok = (row >= 0) & (row < shape[0]) & (col >= 0) & (col < shape[1])
        if ok.all() and inside[row.astype(int), col.astype(int)].all():
            keep.append(seg)
            depths.append(_wall_half(wall_thickness, res) + res + _parallel_offset(seg, walls))

    block = {str(o) for o in obstacles}
    raw = []
    for k, obj in enumerate(check_json_list("record field 'objects'", record.get("objects") or [])):
        if not isinstance(obj, Mapping) or "class" not in obj:
            raise ValueError(f"objects[{k}] must be a mapping with a 'class', got {bounded_repr(obj)}")
        name = obj["class"]
        if not isinstance(name, str) or not name:
            raise TypeError(f"objects[{k}].class must be a fixture name, got {bounded_repr(name)}")
        bbox = obj.get("bbox")
        if bbox is not None:
            b = _segments(bbox, f"objects[{k}].bbox")
            if b.shape[0] != 1:
                raise ValueError(f"objects[{k}].bbox must be [x0, y0, x1, y1], got {bounded_repr(bbox)}")
            corners = to_world(b.reshape(2, 2), f"objects[{k}].bbox")
            lo, hi = corners.min(axis=0), corners.max(axis=0)
            with np.errstate(over="ignore"):
                centre = 0.5 * (lo + hi)
                size = (float(hi[0] - lo[0]), float(hi[1] - lo[1]))
            if not (np.all(np.isfinite(centre)) and np.all(np.isfinite(size))):
                raise ValueError(f"objects[{k}].bbox overflows in metres, got {bounded_repr(bbox)}")
        elif "position" in obj:
            pos = _numbers(obj["position"], f"objects[{k}].position", "[x, y]")
            if pos.shape != (2,):
                raise ValueError(f"objects[{k}].position must be [x, y], got {bounded_repr(obj['position'])}")
            centre = to_world(pos, f"objects[{k}].position")[0]
            size = (0.3, 0.3)
        else:
            raise ValueError(f"objects[{k}] must have a 'bbox' or a 'position', got {bounded_repr(obj)}")
        raw.append(
            _RawObject(
                cls=R2V_FIXTURE_CLASSES.get(name, name),
                xy=(float(centre[0]), float(centre[1])),
                size=size,
                obstacle=name in block,
                room=index.get(check_json_label(f"objects[{k}].room", obj.get("room"), "None"), -1),
            )
        )
    world = assemble_world(
        name=check_json_label("record field 'id'", record.get("id"), "r2v_plan"),
        resolution=res,
        origin=origin,
        shape=shape,
        room_labels=labels,
        room_types=types,
        inside=inside,
        walls=walls,
        wall_thickness=wall_thickness,
        doors=np.array(keep).reshape(-1, 2, 2),
        door_depths=depths,
        objects=raw,
    )
    if robot_radius is None:
        return world
    return _prune_unreachable(world, check_positive("robot_radius", robot_radius, "m"))


def _prune_unreachable(world: World, robot_radius: float) -> World:
    """The part of ``world`` a robot of ``robot_radius`` [m] reaches (``load_r2v`` Notes)."""
    from dataclasses import replace

    from semsearch.mapping.rooms import room_at

    nav = world.navigable_mask(robot_radius)
    free = world.free_mask()
    comp, _ = ndi.label(free, structure=np.ones((3, 3), dtype=bool))
    keep_ids = np.unique(comp[nav])
    keep = np.isin(comp, keep_ids[keep_ids > 0]) if nav.any() else free
    occ = np.asarray(world.occupancy.data).copy()
    occ[free & ~keep] = 1
    labels = np.asarray(world.rooms).copy()
    labels[free & ~keep] = 0
    reached = set(np.unique(labels[nav]).tolist()) - {0}
    labels[~np.isin(labels, sorted(reached))] = 0
    types = {k: v for k, v in world.room_types.items() if k in reached}
    grid = world.occupancy.with_data(occ)
    objects = []
    for o in world.objects:
        rc = grid.world_to_cell(o.xy)
        r, c = int(rc[0, 0]), int(rc[0, 1])
        if free[r, c] and not keep[r, c]:
            continue
        if not free[r, c]:
            # On an obstacle: kept when a kept free cell lies within 1 m.
            rad = int(np.ceil(1.0 / grid.resolution))
            win = keep[max(r - rad, 0) : r + rad + 1, max(c - rad, 0) : c + rad + 1]
            if not win.any():
                continue
        room = o.room_id if o.room_id in reached else int(room_at(labels, rc)[0])
        objects.append(replace(o, room_id=room))
    # Doors onto space that was dropped are no doors any more.
    new_free = occ == 0
    reach = 0.05 + 2.0 * grid.resolution
    doors = []
    for seg in world.doors:
        d = seg[1] - seg[0]
        n = np.array([-d[1], d[0]]) / max(float(np.hypot(*d)), 1e-12)
        m = 0.5 * (seg[0] + seg[1])
        pts = m + np.linspace(-reach, reach, 9)[:, None] * n
        rc = grid.world_to_cell(pts)
        if grid.cell_inside(rc).all() and new_free[rc[:, 0], rc[:, 1]].all():
            doors.append(seg)
    return replace(
        world,
        occupancy=grid,
        rooms=labels,
        room_types=types,
        objects=tuple(objects),
        doors=np.array(doors).reshape(-1, 2, 2),
    )
