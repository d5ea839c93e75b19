"""The project's own scenario files: a map, rooms, objects and episodes in one JSON file.

The schema is documented in ``docs/scenario.md``; in short::

    {
      "format": "semsearch.scenario", "version": 1,          # optional, checked if given
      "name": "my_flat",                                     # optional: default file stem
      "map": {"yaml": "map.yaml"}                            # a map_server map, or
           | {"image": "map.png", "resolution": 0.05, "origin": [x, y, yaw],
              "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196},
      "rooms": {"image": "rooms.png", "types": {"1": "Kitchen", ...}}   # label image, or
             | {"polygons": [{"type": "Kitchen", "polygon": [[x, y], ...]}, ...]},
      "objects": [{"class": "Television", "x": 1.0, "y": 2.0,
                   "size": [0.3, 0.3], "yaw": 0.0, "height": 0.0,
                   "obstacle": false, "room": 1}, ...],      # size ... room optional
      "doors": [[x0, y0, x1, y1], ...],                      # optional
      "episodes": [{"start": [x, y, yaw], "target": "Television"}, ...]
    }

Relative paths are relative to the scenario file's folder. The label image holds room ids
as pixel values (8- or 16-bit grey, 0 = no room), top row first like the map image, and must
have the map's size. Objects marked ``"obstacle": true`` have their footprint marked occupied.
Every field is validated; a ``ValueError`` names the field and the offending value.
"""

from __future__ import annotations

import difflib
import io
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from semsearch._io import atomic_write, in_file, missing_file, parse_json
from semsearch._validation import _short, bounded_repr, check_finite_number, check_json_label
from semsearch.mapping.grid import FREE, OCCUPIED, OccupancyGrid
from semsearch.mapping.io import (
    MAX_IMAGE_PIXELS,
    _open_image,
    _resolve_limit,
    load_image_map,
    load_map,
    save_map,
)
from semsearch.sim.world import (
    DEFAULT_OBJECT_SIZE,
    Episode,
    World,
    WorldObject,
    _polygon_mask,
    footprint_cells,
)

__all__ = ["SCENARIO_FORMAT", "load_scenario", "save_scenario"]

SCENARIO_FORMAT = "semsearch.scenario"
SCENARIO_VERSION = 1
_TOP_KEYS = {"format", "version", "name", "map", "rooms", "objects", "doors", "episodes"}
_OBJECT_KEYS = {"class", "x", "y", "size", "yaw", "height", "obstacle", "room", "id", "parent"}


def _num(field: str, value: Any) -> float:
    try:
        return check_finite_number(field, value)
    except (TypeError, ValueError):
        raise ValueError(
            f"scenario field {field} must be a finite number, got {bounded_repr(value)}"
        ) from None


def _vec(field: str, value: Any, n: int) -> list[float]:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ValueError(f"scenario field {field} must be a list of {n} numbers, got {_short(value)}")
    return [_num(f"{field}[{i}]", v) for i, v in enumerate(value)]


def _path(base: Path, field: str, value: Any) -> Path:
    if not isinstance(value, str) or not value or "\x00" in value:
        raise ValueError(f"scenario field {field} must be a file name, got {bounded_repr(value)}")
    p = Path(value)
    p = p if p.is_absolute() else base / p
    if not p.is_file():
        err = missing_file(f"scenario field {field}", p)
        err.args = (f"scenario field {field} names a missing file: {str(p)!r}",)
        raise err
    return p


def _load_grid(base: Path, spec: Any, max_pixels: int) -> OccupancyGrid:
    if not isinstance(spec, Mapping):
        raise ValueError(f"scenario field 'map' must be an object with 'yaml' or 'image', got {_short(spec)}")
    if "yaml" in spec:
        extra = set(spec) - {"yaml"}
        if extra:
            raise ValueError(f"scenario field 'map' with 'yaml' takes no other keys, got {sorted(extra)}")
        return load_map(_path(base, "map.yaml", spec["yaml"]), max_pixels=max_pixels)
    if "image" in spec:
        allowed = {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode"}
        extra = set(spec) - allowed
        if extra:
            raise ValueError(
                f"scenario field 'map' has unknown key(s) {sorted(extra)}; allowed {sorted(allowed)}"
            )
        if "resolution" not in spec:
            raise ValueError("scenario field 'map' with 'image' needs 'resolution' [m/pixel]")
        res = _num("map.resolution", spec["resolution"])
        if res <= 0:
            raise ValueError(f"scenario field map.resolution must be > 0 [m], got {res!r}")
        origin = _vec("map.origin", spec.get("origin", [0.0, 0.0, 0.0]), 3)
        negate = spec.get("negate", 0)
        if negate not in (0, 1, True, False) or isinstance(negate, float):
            raise ValueError(f"scenario field map.negate must be 0 or 1, got {_short(negate)}")
        return load_image_map(
            _path(base, "map.image", spec["image"]),
            res,
            (origin[0], origin[1], origin[2]),
            negate=bool(negate),
            occupied_thresh=_num("map.occupied_thresh", spec.get("occupied_thresh", 0.65)),
            free_thresh=_num("map.free_thresh", spec.get("free_thresh", 0.196)),
            mode=check_json_label("scenario field map.mode", spec.get("mode"), "trinary"),
            max_pixels=max_pixels,
        )
    raise ValueError(f"scenario field 'map' must have 'yaml' or 'image', got keys {sorted(spec)}")


def _load_rooms(
    base: Path, spec: Any, grid: OccupancyGrid, max_pixels: int
) -> tuple[np.ndarray, dict[int, str]]:
    if spec is None:
        return np.zeros(grid.shape, dtype=np.int32), {}
    if not isinstance(spec, Mapping):
        raise ValueError(f"scenario field 'rooms' must be an object, got {_short(spec)}")
    if "image" in spec:
        p = _path(base, "rooms.image", spec["image"])
        arr, _mode = _open_image(p, "scenario field rooms.image", max_pixels, convert=False)
        if arr.ndim != 2 or not np.issubdtype(arr.dtype, np.integer):
            raise ValueError(
                f"scenario field rooms.image must be a single-channel integer image, got shape "
                f"{arr.shape} dtype {arr.dtype} in {str(p)!r}"
            )
        labels = np.ascontiguousarray(np.flipud(arr)).astype(np.int32)
        if labels.shape != grid.shape:
            raise ValueError(
                f"scenario field rooms.image must have the map's size {grid.shape[::-1]} (W, H), "
                f"got {labels.shape[::-1]}"
            )
        raw_types = spec.get("types")
        if not isinstance(raw_types, Mapping):
            raise ValueError(
                f"scenario field rooms.types must map room ids to types, got {_short(raw_types)}"
            )
        types: dict[int, str] = {}
        for k, v in raw_types.items():
            try:
                key = int(k)
            except (TypeError, ValueError):
                raise ValueError(f"scenario field rooms.types has a non-integer key {k!r}") from None
            if key < 1 or not isinstance(v, str) or not v:
                raise ValueError(
                    f"scenario field rooms.types[{k!r}] must be a type name for an id >= 1, got {v!r}"
                )
            types[key] = v
        missing = sorted(set(np.unique(labels).tolist()) - {0} - set(types))
        if missing:
            raise ValueError(f"scenario field rooms.types lacks the room id(s) {missing[:10]} of rooms.image")
        return labels, types
    if "polygons" in spec:
        polys = spec["polygons"]
        if not isinstance(polys, list):
            raise ValueError(f"scenario field rooms.polygons must be a list, got {_short(polys)}")
        labels = np.zeros(grid.shape, dtype=np.int32)
        types = {}
        ox, oy, oyaw = grid.origin
        if oyaw != 0.0:
            raise ValueError(f"scenario rooms.polygons need a map with origin yaw 0, got {oyaw!r}")
        for k, room in enumerate(polys):
            if not isinstance(room, Mapping) or not isinstance(room.get("type"), str) or not room["type"]:
                raise ValueError(
                    f"scenario field rooms.polygons[{k}] needs a 'type' name, got {_short(room)}"
                )
            pts = room.get("polygon")
            if not isinstance(pts, list) or len(pts) < 3:
                raise ValueError(
                    f"scenario field rooms.polygons[{k}].polygon must list >= 3 [x, y] points, "
                    f"got {_short(pts)}"
                )
            poly = np.array([_vec(f"rooms.polygons[{k}].polygon[{j}]", q, 2) for j, q in enumerate(pts)])
            labels[_polygon_mask(grid.shape, grid.resolution, (ox, oy), poly)] = k + 1
            types[k + 1] = room["type"]
        return labels, types
    raise ValueError(f"scenario field 'rooms' must have 'image' or 'polygons', got keys {sorted(spec)}")


def _near(xy: Any) -> bool:
    """Whether the point [m] is near enough for cell arithmetic (a cell index fits intp)."""
    return bool(np.all(np.abs(np.asarray(xy, dtype=np.float64)) < 1e12))


def _check_bool(field: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"scenario field {field} must be true or false, got {_short(value)}")
    return value


def load_scenario(path: str | os.PathLike[str], *, max_pixels: int | None = None) -> World:
    """Load a scenario file (``docs/scenario.md``) as a :class:`~semsearch.sim.world.World`.

    Objects get ids 1..N in file order unless they give their own; ``room`` defaults to
    the label under the object (the nearest room's if none). Objects marked obstacles have
    their footprint marked occupied. Doors are optional and only listed (the map already
    holds the openings).

    Every episode's ``target`` must be the class of an object of the scenario (else the
    episode could never succeed; the message suggests close names).

    Parameters
    ----------
    path : path
        The scenario JSON file.
    max_pixels : int, optional
        Largest map or room image [pixels] decoded, checked from its header first;
        default :data:`semsearch.mapping.io.MAX_IMAGE_PIXELS`.

    Raises
    ------
    MissingFileError
        If the file, or a file it names, does not exist (a ``FileNotFoundError``; also a
        ``ValueError``).
    ValueError
        On invalid JSON (or JSON nested deeper than the parser's limit), an unknown or
        missing field, or a bad value; the message names the field (``objects[2].x``)
        and the value.
    OSError
        When reading fails.

    Examples
    --------
    >>> import tempfile, os
    >>> from semsearch.sim import generate_house
    >>> folder = tempfile.mkdtemp()
    >>> w = generate_house(5, n_rooms=2)
    >>> save_scenario(w, os.path.join(folder, "house.json"))
    >>> v = load_scenario(os.path.join(folder, "house.json"))
    >>> bool((v.occupancy.data == w.occupancy.data).all()), v.room_types == w.room_types
    (True, True)
    """
    p = Path(path)
    limit = _resolve_limit("max_pixels", max_pixels, MAX_IMAGE_PIXELS)
    if not p.is_file():
        raise missing_file("path", p)
    doc = parse_json(p.read_bytes(), f"scenario {str(p)!r}")
    with in_file(f"scenario {str(p)!r}"):
        return _load(p, doc, limit)


def _load(p: Path, doc: Any, limit: int) -> World:
    """The body of :func:`load_scenario`: ``doc`` is the parsed file ``p``."""
    if not isinstance(doc, dict):
        raise ValueError(f"scenario {str(p)!r} must hold a JSON object, got {type(doc).__name__}")
    extra = set(doc) - _TOP_KEYS
    if extra:
        raise ValueError(f"scenario has unknown field(s) {sorted(extra)}; allowed {sorted(_TOP_KEYS)}")
    if "format" in doc and doc["format"] != SCENARIO_FORMAT:
        raise ValueError(f"scenario field 'format' must be {SCENARIO_FORMAT!r}, got {doc['format']!r}")
    if "version" in doc and doc["version"] != SCENARIO_VERSION:
        raise ValueError(f"scenario field 'version' must be {SCENARIO_VERSION}, got {doc['version']!r}")
    if "map" not in doc:
        raise ValueError("scenario lacks the field 'map'")
    name = doc.get("name", p.stem)
    if not isinstance(name, str) or not name:
        raise ValueError(f"scenario field 'name' must be a non-empty string, got {_short(name)}")
    base = p.parent
    grid = _load_grid(base, doc["map"], limit)
    labels, types = _load_rooms(base, doc.get("rooms"), grid, limit)

    raw_objects = doc.get("objects", [])
    if not isinstance(raw_objects, list):
        raise ValueError(f"scenario field 'objects' must be a list, got {_short(raw_objects)}")
    data = np.asarray(grid.data).copy()
    objects: list[WorldObject] = []
    for k, o in enumerate(raw_objects):
        f = f"objects[{k}]"
        if not isinstance(o, Mapping):
            raise ValueError(f"scenario field {f} must be an object, got {_short(o)}")
        bad = set(o) - _OBJECT_KEYS
        if bad:
            raise ValueError(
                f"scenario field {f} has unknown key(s) {sorted(bad)}; allowed {sorted(_OBJECT_KEYS)}"
            )
        for key in ("class", "x", "y"):
            if key not in o:
                raise ValueError(f"scenario field {f} lacks {key!r}")
        cls = o["class"]
        if not isinstance(cls, str) or not cls:
            raise ValueError(f"scenario field {f}.class must be a class name, got {_short(cls)}")
        xy = (_num(f"{f}.x", o["x"]), _num(f"{f}.y", o["y"]))
        if not _near(xy) or not grid.contains(xy)[0]:
            raise ValueError(f"scenario field {f} (x, y) = {xy} lies off the map")
        size = _vec(f"{f}.size", o.get("size", list(DEFAULT_OBJECT_SIZE)), 2)
        if min(size) < 0:
            raise ValueError(f"scenario field {f}.size must be >= 0 [m], got {size}")
        height = _num(f"{f}.height", o.get("height", 0.0))
        if height < 0:
            raise ValueError(f"scenario field {f}.height must be >= 0 [m], got {height!r}")
        oid = o.get("id", k + 1)
        if isinstance(oid, bool) or not isinstance(oid, int) or not -(2**31) <= oid < 2**31:
            raise ValueError(f"scenario field {f}.id must be a 32-bit integer, got {_short(oid)}")
        parent = o.get("parent", 0)
        if isinstance(parent, bool) or not isinstance(parent, int) or not 0 <= parent < 2**31:
            raise ValueError(f"scenario field {f}.parent must be an integer id >= 0, got {_short(parent)}")
        room = o.get("room")
        if room is None:
            from semsearch.mapping.rooms import room_at

            room = int(room_at(labels, grid.world_to_cell(xy))[0])
        elif isinstance(room, bool) or not isinstance(room, int) or room < 0 or (room and room not in types):
            raise ValueError(f"scenario field {f}.room must be 0 or a room id of 'rooms', got {_short(room)}")
        obj = WorldObject(
            id=oid,
            cls=cls,
            xy=np.array(xy, dtype=np.float64),
            size=np.array(size, dtype=np.float64),
            yaw=_num(f"{f}.yaw", o.get("yaw", 0.0)),
            room_id=room,
            height=height,
            obstacle=_check_bool(f"{f}.obstacle", o.get("obstacle", False)),
            parent=parent,
        )
        if obj.obstacle:
            if grid.origin[2] != 0.0:
                raise ValueError(
                    f"scenario obstacle objects need a map with origin yaw 0, got {grid.origin[2]!r}"
                )
            rr, cc = footprint_cells(grid, obj)
            data[rr, cc] = OCCUPIED
        objects.append(obj)
    ids = [o.id for o in objects]
    if len(set(ids)) != len(ids):
        raise ValueError(
            f"scenario field objects has duplicate ids {sorted({i for i in ids if ids.count(i) > 1})}"
        )

    raw_doors = doc.get("doors", [])
    if not isinstance(raw_doors, list):
        raise ValueError(
            f"scenario field 'doors' must be a list of [x0, y0, x1, y1], got {_short(raw_doors)}"
        )
    doors = np.array([_vec(f"doors[{k}]", d, 4) for k, d in enumerate(raw_doors)]).reshape(-1, 2, 2)

    raw_eps = doc.get("episodes", [])
    if not isinstance(raw_eps, list):
        raise ValueError(f"scenario field 'episodes' must be a list, got {_short(raw_eps)}")
    episodes = []
    free = data == FREE
    present = {o.cls for o in objects}
    for k, e in enumerate(raw_eps):
        f = f"episodes[{k}]"
        if not isinstance(e, Mapping) or set(e) != {"start", "target"}:
            raise ValueError(
                f"scenario field {f} must be an object with 'start' and 'target', got {_short(e)}"
            )
        start = _vec(f"{f}.start", e["start"], 3)
        if not isinstance(e["target"], str) or not e["target"]:
            raise ValueError(f"scenario field {f}.target must be a class name, got {_short(e['target'])}")
        if e["target"] not in present:
            close = difflib.get_close_matches(e["target"], sorted(present), n=3)
            hint = f"; did you mean {' or '.join(map(repr, close))}?" if close else ""
            raise ValueError(
                f"scenario field {f}.target {e['target']!r} is the class of no object of the "
                f"scenario, so the episode could never succeed{hint} (classes present: "
                f"{bounded_repr(sorted(present), 300)})"
            )
        rc = grid.world_to_cell(start[:2]) if _near(start[:2]) else np.array([[-1, -1]])
        if not grid.cell_inside(rc)[0] or not free[rc[0, 0], rc[0, 1]]:
            raise ValueError(f"scenario field {f}.start {start} must lie on a free cell of the map")
        episodes.append(Episode(start=np.array(start, dtype=np.float64), target=e["target"]))
    return World(
        occupancy=grid.with_data(data),
        rooms=labels,
        room_types=types,
        objects=tuple(objects),
        doors=doors,
        name=name,
        episodes=tuple(episodes),
    )


def save_scenario(world: World, path: str | os.PathLike[str]) -> None:
    """Write ``world`` as a scenario file ``path`` with its map and room images beside it.

    Files: ``path`` (the JSON), ``<stem>_map.yaml`` + ``<stem>_map.pgm`` (map_server, see
    :func:`semsearch.mapping.io.save_map`) and ``<stem>_rooms.png`` (16-bit grey labels, top
    row first). Objects keep their ids, rooms, sizes and flags, so :func:`load_scenario`
    gives back the same world (unknown map cells stay unknown). All files are written
    atomically.
    """
    if not isinstance(world, World):
        raise TypeError(f"world must be a World, got {type(world).__name__}")
    p = Path(path)
    if int(np.max(world.rooms, initial=0)) > 65535:
        raise ValueError(f"world.rooms labels must be <= 65535 to save, got {int(world.rooms.max())}")
    from PIL import Image

    map_yaml = p.with_name(f"{p.stem}_map.yaml")
    rooms_png = p.with_name(f"{p.stem}_rooms.png")
    save_map(world.occupancy, map_yaml)
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(np.flipud(world.rooms)).astype(np.uint16)).save(buf, format="PNG")
    with atomic_write(rooms_png, "wb") as fh:
        fh.write(buf.getvalue())
    doc = {
        "format": SCENARIO_FORMAT,
        "version": SCENARIO_VERSION,
        "name": world.name,
        "map": {"yaml": map_yaml.name},
        "rooms": {"image": rooms_png.name, "types": {str(k): v for k, v in world.room_types.items()}},
        "objects": [o.to_dict() for o in world.objects],
        "doors": [[float(v) for v in d.reshape(4)] for d in world.doors],
        "episodes": [e.to_dict() for e in world.episodes],
    }
    with atomic_write(p, "w") as fh:
        fh.write(json.dumps(doc, indent=1, allow_nan=False))
