"""Worlds from ProcTHOR house JSON (the AI2-THOR / ProcTHOR house schema).

A house has ``rooms[]`` (``floorPolygon`` of ``(x, y, z)`` vertices [m], ``roomType``),
``walls[]`` (ids ``wall|room|x0|z0|x1|z1``, a ``polygon`` whose first two vertices are the
wall's base from start to end), ``doors[]`` (``wall0``, ``wall1``, ``room0``, ``room1`` and
a ``holePolygon`` whose two x values are the opening's extent along ``wall0`` from its start
[m]), and ``objects[]`` (``assetId``, ``position`` ``(x, y = height, z)`` of the bounding
box's centre, ``rotation`` in degrees, nested ``children`` standing on them).

Frames. ProcTHOR (Unity) is left-handed with y up. Seen from above, Unity's x points right
and z up the screen, so its ``(x, z)`` are our ``(x, y)`` without a mirror; a rotation of
``+theta`` degrees about Unity's y turns clockwise seen from above, so an object's yaw is
``-radians(rotation.y)``. The asset's bounding-box x and z are the footprint's extent along
its own x and y axes.

What becomes what (the rules of :mod:`semsearch.sim.world`):

- rooms: one label per entry of ``rooms[]`` in file order (1, 2, ...), typed by
  ``roomType``;
- walls: every wall base segment (both faces of a shared wall, the exterior faces) as an
  occupied band of ``wall_thickness`` (0.1 m); the outside of the building is occupied;
- doors: the openings of doors between two rooms are cut through their wall and listed in
  ``World.doors``; a door to the outside (``room0 == room1`` or a ``wall1`` on the exterior)
  stays closed and is not listed;
- objects: the type is the asset's ``objectType`` from the shipped table (reduced from
  ``asset-database.json``), else the prefix of the object id ("Television|3|1"); the
  footprint is the asset's bounding box (0.3 x 0.3 m if unknown). A top-level object whose
  underside is within ``floor_tolerance`` (0.3 m) of the floor is an obstacle (beds, sofas,
  tables, chairs, fridges, counters, plants on the floor); wall-mounted objects (paintings,
  most televisions) and children are not. ``height`` is the underside's height above the
  floor.
"""

from __future__ import annotations

import functools
import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from semsearch._io import in_file, missing_file, parse_json
from semsearch._validation import (
    _short,
    bounded_repr,
    check_finite_number,
    check_finite_scalar,
    check_json_label,
    check_json_list,
    check_json_mapping,
    check_positive,
)
from semsearch.sim.world import (
    DEFAULT_OBJECT_SIZE,
    MAX_WORLD_ITEMS,
    World,
    _RawObject,
    assemble_world,
    grid_geometry,
)

__all__ = ["MAX_CHILD_DEPTH", "asset_table", "load_procthor"]

#: Deepest nesting of ``children`` a house may have (objects on objects on ...; ProcTHOR's
#: houses nest two or three levels).
MAX_CHILD_DEPTH = 32

_DATA = Path(__file__).resolve().parent / "data" / "procthor_assets.json"


@functools.lru_cache(maxsize=1)
def _table() -> dict[str, Any]:
    with open(_DATA, encoding="utf-8") as fh:
        data: dict[str, Any] = json.load(fh)
    return data


def asset_table() -> dict[str, tuple[str, float, float, float]]:
    """The shipped ``assetId -> (objectType, size_x, size_y, size_z)`` table [m].

    Reduced from ProcTHOR's ``asset-database.json`` (Apache-2.0, notice in
    ``semsearch/sim/data/NOTICE``) by ``scripts/build_asset_sizes.py``; y is up.

    Examples
    --------
    >>> table = asset_table()
    >>> table["Alarm_Clock_1"][0], len(table) > 1000
    ('AlarmClock', True)
    """
    return {k: (v[0], float(v[1]), float(v[2]), float(v[3])) for k, v in _table()["assets"].items()}


def _load_house(source: Any) -> tuple[dict[str, Any], str]:
    if isinstance(source, (str, os.PathLike)):
        p = Path(source)
        if not p.is_file():
            err = missing_file("source", p)
            err.args = (f"source must be a ProcTHOR house JSON file, got missing path {str(p)!r}",)
            raise err
        data = parse_json(p.read_bytes(), f"source {str(p)!r}")
        name = p.stem
        where = f"house {str(p)!r}"
    elif isinstance(source, Mapping):
        data = dict(source)
        name = check_json_label("house id", data.get("id") or data.get("name"), "procthor_house")
        where = f"house {name!r}"
    else:
        raise TypeError(f"source must be a path or a parsed house mapping, got {_short(source)}")
    if not isinstance(data, dict):
        raise ValueError(f"source must hold a JSON object (a house), got {type(data).__name__}")
    for key in ("rooms", "walls"):
        if not isinstance(data.get(key), list) or not data[key]:
            raise ValueError(
                f"{where} must have a non-empty list {key!r}, got {bounded_repr(data.get(key))}"
            )
    for key in ("rooms", "walls", "doors", "objects"):
        if isinstance(data.get(key), list) and len(data[key]) > MAX_WORLD_ITEMS:
            raise ValueError(
                f"{where} lists {len(data[key])} {key}, more than MAX_WORLD_ITEMS={MAX_WORLD_ITEMS} "
                "(semsearch.sim.world)"
            )
    return data, name


def _xz(v: Any, what: str) -> tuple[float, float]:
    check_json_mapping(what, v)
    for key in ("x", "z"):
        if key not in v:
            raise ValueError(f"{what} must have numeric 'x' and 'z', got {bounded_repr(v)}")
    return check_finite_number(f"{what}.x", v["x"]), check_finite_number(f"{what}.z", v["z"])


def load_procthor(
    source: str | os.PathLike[str] | Mapping[str, Any],
    resolution: float = 0.05,
    *,
    wall_thickness: float = 0.1,
    floor_tolerance: float = 0.3,
    name: str | None = None,
    max_cells: int | None = None,
    max_extent: float | None = None,
) -> World:
    """Load a ProcTHOR house as a :class:`~semsearch.sim.world.World`.

    Parameters
    ----------
    source : path or mapping
        A house JSON file, or its parsed content.
    resolution : float
        Cell side [m], > 0.
    wall_thickness : float
        Width of the occupied wall bands [m], > 0 (at least 1.5 cells are used).
    floor_tolerance : float
        A top-level object whose underside is at most this high [m] stands on the floor
        and is an obstacle.
    name : str, optional
        The world's name; default the file stem (or the mapping's ``id``).
    max_cells, max_extent : optional
        Largest grid [cells] and longest side [m] accepted; default
        :data:`~semsearch.sim.world.MAX_WORLD_CELLS` and
        :data:`~semsearch.sim.world.MAX_WORLD_EXTENT`.

    Returns
    -------
    World
        Without episodes.

    Raises
    ------
    MissingFileError
        If the file does not exist (a ``FileNotFoundError``; also a ``ValueError``).
    TypeError, ValueError
        On invalid JSON, a house without rooms or walls, an entry of the wrong type, a
        missing, non-numeric or non-finite coordinate, ``children`` nested deeper than
        :data:`MAX_CHILD_DEPTH`, or a house larger than the limits; the message names
        the house and the field (``objects[3].children[0].position.y``).

    Examples
    --------
    >>> square = [{"x": 0, "y": 0, "z": 0}, {"x": 0, "y": 0, "z": 3},
    ...           {"x": 3, "y": 0, "z": 3}, {"x": 3, "y": 0, "z": 0}]
    >>> walls = [{"id": f"wall|1|{i}", "polygon": [square[i], square[(i + 1) % 4]]}
    ...          for i in range(4)]
    >>> house = {"rooms": [{"id": "room|1", "roomType": "Bedroom", "floorPolygon": square}],
    ...          "walls": walls, "doors": [],
    ...          "objects": [{"id": "Bed|1|0", "assetId": "Bed_1",
    ...                       "position": {"x": 1.5, "y": 0.4, "z": 1.5},
    ...                       "rotation": {"x": 0, "y": 90, "z": 0}}]}
    >>> w = load_procthor(house, 0.1)
    >>> w.room_types, w.objects[0].cls, w.objects[0].obstacle
    ({1: 'Bedroom'}, 'Bed', True)
    >>> bool(w.occupancy.data[w.occupancy.world_to_cell([1.5, 1.5])[0][0], 15] == 1)
    True
    """
    res = check_positive("resolution", resolution, "m")
    tol = check_finite_scalar("floor_tolerance", floor_tolerance)
    house, default_name = _load_house(source)
    where = f"house {str(source)!r}" if isinstance(source, (str, os.PathLike)) else f"house {default_name!r}"
    with in_file(where):
        return _build(house, name or default_name, res, tol, wall_thickness, max_cells, max_extent)


def _build(
    house: dict[str, Any],
    name: str,
    res: float,
    tol: float,
    wall_thickness: float,
    max_cells: int | None,
    max_extent: float | None,
) -> World:
    table = _table()["assets"]
    known_types = {v[0] for v in table.values()}

    room_index: dict[str, int] = {}
    polygons = []
    types: dict[int, str] = {}
    for k, room in enumerate(house["rooms"]):
        check_json_mapping(f"rooms[{k}]", room)
        poly = room.get("floorPolygon")
        if not isinstance(poly, list) or len(poly) < 3:
            raise ValueError(f"rooms[{k}].floorPolygon must list >= 3 vertices, got {bounded_repr(poly)}")
        polygons.append(np.array([_xz(v, f"rooms[{k}].floorPolygon[{j}]") for j, v in enumerate(poly)]))
        room_index[check_json_label(f"rooms[{k}].id", room.get("id"), f"room|{k}")] = k + 1
        types[k + 1] = check_json_label(f"rooms[{k}].roomType", room.get("roomType"), "Unknown")

    walls: dict[str, np.ndarray] = {}
    empty: set[str] = set()
    for k, wall in enumerate(house["walls"]):
        check_json_mapping(f"walls[{k}]", wall)
        wall_id = check_json_label(f"walls[{k}].id", wall.get("id"), f"wall|{k}")
        if wall.get("empty"):
            empty.add(wall_id)  # an open connection: no wall
        poly = wall.get("polygon")
        if not isinstance(poly, list) or len(poly) < 2:
            raise ValueError(f"walls[{k}].polygon must list >= 2 vertices, got {bounded_repr(poly)}")
        heights = []
        for j, v in enumerate(poly):
            check_json_mapping(f"walls[{k}].polygon[{j}]", v)
            heights.append(check_finite_number(f"walls[{k}].polygon[{j}].y", v.get("y", 0.0)))
        base = [(j, v) for j, v in enumerate(poly) if abs(heights[j]) < 1e-6][:2]
        if len(base) < 2:
            base = list(enumerate(poly[:2]))
        walls[wall_id] = np.array(
            [_xz(v, f"walls[{k}].polygon[{j}]") for j, v in base]
        )

    door_segments = []
    for k, door in enumerate(check_json_list("doors", house.get("doors") or [])):
        check_json_mapping(f"doors[{k}]", door)
        r0 = check_json_label(f"doors[{k}].room0", door.get("room0"), "")
        r1 = check_json_label(f"doors[{k}].room1", door.get("room1"), "")
        w0 = check_json_label(f"doors[{k}].wall0", door.get("wall0"), "")
        w1 = check_json_label(f"doors[{k}].wall1", door.get("wall1"), "")
        if r0 == r1 or "exterior" in w0 or "exterior" in w1:
            continue  # a door to the outside stays closed
        if w0 not in walls:
            raise ValueError(f"doors[{k}].wall0 must name a wall of the house, got {bounded_repr(w0)}")
        hole = door.get("holePolygon")
        if not isinstance(hole, list) or len(hole) < 2:
            raise ValueError(f"doors[{k}].holePolygon must list 2 vertices, got {bounded_repr(hole)}")
        xs = []
        for j, v in enumerate(hole[:2]):
            check_json_mapping(f"doors[{k}].holePolygon[{j}]", v)
            if "x" not in v:
                raise ValueError(
                    f"doors[{k}].holePolygon[{j}] must have a numeric 'x', got {bounded_repr(v)}"
                )
            xs.append(check_finite_number(f"doors[{k}].holePolygon[{j}].x", v["x"]))
        a0, a1 = sorted(xs)
        p, q = walls[w0]
        d = q - p
        length = float(np.hypot(*d))
        if length == 0.0:
            continue
        u = d / length
        a0, a1 = max(a0, 0.0), min(a1, length)
        door_segments.append([p + a0 * u, p + a1 * u])

    raw: list[_RawObject] = []

    def add(obj: Any, parent: int, where: str) -> list[tuple[Any, int, str]]:
        """Append ``obj``; return its children to add (depth first, in file order)."""
        check_json_mapping(where, obj)
        pos = obj.get("position")
        if not isinstance(pos, Mapping):
            raise ValueError(f"{where}.position must be a mapping with x, y, z, got {bounded_repr(pos)}")
        x, z = _xz(pos, f"{where}.position")
        y = check_finite_number(f"{where}.position.y", pos.get("y", 0.0))
        asset = check_json_label(f"{where}.assetId", obj.get("assetId"), "")
        entry = table.get(asset)
        if entry is not None:
            cls, sx, sy, sz = entry[0], float(entry[1]), float(entry[2]), float(entry[3])
        else:
            prefix = check_json_label(f"{where}.id", obj.get("id"), "").split("|", 1)[0]
            cls = prefix if prefix else (asset or "Unknown")
            if prefix not in known_types and not prefix:
                cls = "Unknown"
            sx, sz = DEFAULT_OBJECT_SIZE
            sy = 0.0
        rot = obj.get("rotation")
        rot = {} if rot is None else check_json_mapping(f"{where}.rotation", rot)
        yaw = -math.radians(check_finite_number(f"{where}.rotation.y", rot.get("y", 0.0)))
        bottom = y - 0.5 * sy
        index = len(raw)
        raw.append(
            _RawObject(
                cls=cls,
                xy=(x, z),
                size=(sx, sz),
                yaw=yaw,
                height=max(0.0, bottom),
                obstacle=parent < 0 and bottom <= tol,
                parent=parent,
            )
        )
        children = check_json_list(f"{where}.children", obj.get("children") or [])
        return [(child, index, f"{where}.children[{j}]") for j, child in enumerate(children)]

    # Depth first in file order, without recursion (a hostile file may nest deeply).
    for k, obj in enumerate(check_json_list("objects", house.get("objects") or [])):
        stack: list[tuple[Any, int, str, int]] = [(obj, -1, f"objects[{k}]", 0)]
        while stack:
            item, parent, where, depth = stack.pop()
            if depth > MAX_CHILD_DEPTH:
                raise ValueError(
                    f"{where} is nested {depth} levels deep in 'children', more than "
                    f"MAX_CHILD_DEPTH={MAX_CHILD_DEPTH} (semsearch.sim.procthor)"
                )
            if len(raw) >= MAX_WORLD_ITEMS:
                raise ValueError(
                    f"the house has more than MAX_WORLD_ITEMS={MAX_WORLD_ITEMS} objects "
                    "(semsearch.sim.world), counting children"
                )
            kids = add(item, parent, where)
            stack.extend((c, i, w, depth + 1) for c, i, w in reversed(kids))

    pts = np.concatenate(polygons + [w for w in walls.values()])
    origin, shape = grid_geometry(
        pts.min(axis=0), pts.max(axis=0), res, margin=0.25, max_cells=max_cells,
        max_extent=max_extent, what="the house",
    )
    return assemble_world(
        name=name,
        resolution=res,
        origin=origin,
        shape=shape,
        room_polygons=polygons,
        room_types=types,
        walls=np.array([seg for key, seg in walls.items() if key not in empty]).reshape(-1, 2, 2),
        wall_thickness=wall_thickness,
        doors=np.array(door_segments).reshape(-1, 2, 2),
        objects=raw,
    )
