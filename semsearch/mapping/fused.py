"""The fused map E_t = (G_t, O_t, R_t): grid, objects and rooms, with an open file format.

File format (``FusedMap.save``): one ``.npz`` archive (NumPy's zip of ``.npy`` arrays,
readable without pickle) holding

- ``grid``: (H, W) int8, -1 unknown, 0 free, 1 occupied (row grows with +y);
- ``rooms``: (H, W) int32 room labels, 0 = no room;
- ``meta``: UTF-8 JSON bytes (a uint8 array) with ``format`` ("semsearch.FusedMap"),
  ``version`` (1), ``resolution`` [m/cell], ``origin`` [x, y, yaw], ``classes`` (the
  vocabulary of the objects' class distributions), ``stamp`` [s] and ``objects`` (a list
  of :meth:`MapObject.to_dict` records).

JSON floats are written with Python's shortest round-trip repr, so a save/load round trip
is exact.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from semsearch._io import in_file, read_npz_json, write_npz_json
from semsearch._validation import (
    check_finite_number,
    check_finite_scalar,
    check_json_list,
    readonly,
)
from semsearch.mapping.grid import OccupancyGrid
from semsearch.mapping.objects import MapObject

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "FusedMap"]

FORMAT_NAME = "semsearch.FusedMap"
FORMAT_VERSION = 1


def _check_rooms(rooms: Any, shape: tuple[int, int]) -> NDArray[np.int32]:
    if not isinstance(rooms, np.ndarray):
        raise TypeError(f"rooms must be a numpy array, got {type(rooms).__name__}")
    if rooms.shape != shape:
        raise ValueError(f"rooms must have the grid's shape {shape}, got {rooms.shape}")
    if not np.issubdtype(rooms.dtype, np.integer):
        raise TypeError(f"rooms must have an integer dtype, got {rooms.dtype}")
    if rooms.size and int(rooms.min()) < 0:
        raise ValueError(f"rooms labels must be >= 0 (0 = no room), got minimum {int(rooms.min())}")
    if rooms.size and int(rooms.max()) > np.iinfo(np.int32).max:
        raise ValueError(f"rooms labels must fit int32, got maximum {int(rooms.max())}")
    return rooms if rooms.dtype == np.int32 else rooms.astype(np.int32)


def _with_rooms(
    grid: OccupancyGrid, objs: tuple[MapObject, ...], rooms: NDArray[np.int32]
) -> tuple[MapObject, ...]:
    """``objs`` with the room of their mean's cell (the nearest room cell's when that has
    none); 0 for all when there are no rooms."""
    if objs and rooms.any():
        from semsearch.mapping.rooms import room_at

        rc = grid.world_to_cell(np.array([o.mean for o in objs]))
        h, w = grid.shape
        rc = np.column_stack((np.clip(rc[:, 0], 0, h - 1), np.clip(rc[:, 1], 0, w - 1)))
        ids = room_at(rooms, rc)
        return tuple(o.with_room(int(r)) for o, r in zip(objs, ids))
    return tuple(o.with_room(0) for o in objs)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class FusedMap:
    """Grid, objects and rooms of one instant: the paper's fused map E_t.

    Parameters
    ----------
    grid : OccupancyGrid
        The geometric map G_t.
    classes : sequence of str
        The vocabulary the objects' ``class_probs`` are over.
    objects : sequence of MapObject
        The object map O_t; ids must be unique and every ``class_probs`` must have
        ``len(classes)`` entries.
    rooms : (H, W) ndarray of int, optional
        Room labels R_t (0 = no room); zeros when omitted.
    stamp : float
        Time of the map [s].

    Notes
    -----
    Qian, Fu, Xiao, Section "Map Fusion". A plain data type: :meth:`fuse` builds one and
    gives each object the room of its cell (the nearest room cell's when its own cell has
    none, METHOD.md section 4); :meth:`save` and :meth:`load` keep it between missions.

    Examples
    --------
    >>> import numpy as np
    >>> from semsearch.mapping import FusedMap, MapObject, OccupancyGrid
    >>> grid = OccupancyGrid(data=np.zeros((4, 4), np.int8), resolution=0.5)
    >>> rooms = np.zeros((4, 4), np.int32); rooms[:, 2:] = 7
    >>> cup = MapObject(id=0, mean=[1.6, 0.2], cov=np.eye(2) * 0.01, class_probs=[1.0, 0.0])
    >>> fused = FusedMap.fuse(grid, [cup], rooms, classes=("cup", "tv"), stamp=3.0)
    >>> fused.objects[0].room_id, fused.objects_in_room(7)[0].id
    (7, 0)
    """

    grid: OccupancyGrid
    classes: tuple[str, ...]
    objects: tuple[MapObject, ...] = ()
    rooms: NDArray[np.int32] = None  # type: ignore[assignment]
    stamp: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.grid, OccupancyGrid):
            raise TypeError(f"grid must be an OccupancyGrid, got {type(self.grid).__name__}")
        if isinstance(self.classes, str) or not isinstance(self.classes, Iterable):
            raise TypeError(f"classes must be a sequence of str, got {self.classes!r}")
        classes = tuple(self.classes)
        bad = [c for c in classes if not isinstance(c, str) or not c]
        if bad or not classes:
            raise ValueError(f"classes must be non-empty strings, got {list(classes)!r}")
        if len(set(classes)) != len(classes):
            raise ValueError(f"classes must be unique, got {list(classes)!r}")
        objects = tuple(self.objects)
        ids = []
        for i, obj in enumerate(objects):
            if not isinstance(obj, MapObject):
                raise TypeError(f"objects[{i}] must be a MapObject, got {type(obj).__name__}")
            if obj.class_probs.shape != (len(classes),):
                raise ValueError(
                    f"objects[{i}].class_probs must have len(classes) = {len(classes)} entries, "
                    f"got {obj.class_probs.shape[0]}"
                )
            ids.append(obj.id)
        if len(set(ids)) != len(ids):
            dup = sorted({i for i in ids if ids.count(i) > 1})
            raise ValueError(f"objects must have unique ids, got duplicates {dup}")
        rooms = self.rooms
        if rooms is None:
            rooms = np.zeros(self.grid.shape, np.int32)
        rooms = _check_rooms(rooms, self.grid.shape)
        object.__setattr__(self, "classes", classes)
        object.__setattr__(self, "objects", objects)
        object.__setattr__(self, "rooms", readonly(rooms))
        object.__setattr__(self, "stamp", check_finite_scalar("stamp", self.stamp))

    # -- construction ----------------------------------------------------------------------
    @classmethod
    def fuse(
        cls,
        grid: OccupancyGrid,
        objects: Iterable[MapObject],
        rooms: NDArray[Any] | None,
        *,
        classes: Sequence[str],
        stamp: float = 0.0,
    ) -> FusedMap:
        """A fused map whose objects carry the room of their mean's cell.

        An object whose cell has no room (a wall, unknown space, or off the grid) gets
        the room of the nearest room cell; every object gets 0 when there are no rooms.
        """
        if rooms is None:
            rooms = np.zeros(grid.shape, np.int32)
        rooms = _check_rooms(rooms, grid.shape)
        objs = _with_rooms(grid, tuple(objects), rooms)
        return cls(grid=grid, classes=tuple(classes), objects=objs, rooms=rooms, stamp=stamp)

    @classmethod
    def _fuse_trusted(
        cls, grid: OccupancyGrid, objects: tuple[MapObject, ...], rooms: NDArray[np.int32],
        classes: tuple[str, ...], stamp: float,
    ) -> FusedMap:
        """:meth:`fuse` without validation, for the agent's every frame: the grid comes
        from a checked :class:`~semsearch.types.Observation`, the objects from its
        :class:`~semsearch.mapping.ObjectMap` (unique ids, ``len(classes)`` probabilities),
        the rooms from :func:`~semsearch.mapping.track_rooms` (int32 >= 0 of the grid's
        shape), and the classes were checked when the agent was built. The checks of a
        public construction cost whole-map passes per frame on a building-size map."""
        self = object.__new__(cls)
        object.__setattr__(self, "grid", grid)
        object.__setattr__(self, "classes", classes)
        object.__setattr__(self, "objects", _with_rooms(grid, objects, rooms))
        object.__setattr__(self, "rooms", readonly(rooms))
        object.__setattr__(self, "stamp", float(stamp))
        return self

    # -- queries ---------------------------------------------------------------------------
    @property
    def object_rooms(self) -> dict[int, int]:
        """Room id of every object, by object id."""
        return {o.id: o.room_id for o in self.objects}

    def room_ids(self) -> NDArray[np.int32]:
        """The room labels present, ascending, without 0."""
        ids = np.unique(self.rooms)
        return ids[ids > 0].astype(np.int32)

    def objects_in_room(self, room_id: int) -> tuple[MapObject, ...]:
        """The objects whose ``room_id`` is ``room_id``."""
        return tuple(o for o in self.objects if o.room_id == room_id)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, FusedMap):
            return NotImplemented
        return (
            self.classes == other.classes
            and self.stamp == other.stamp
            and self.grid.resolution == other.grid.resolution
            and self.grid.origin == other.grid.origin
            and np.array_equal(self.grid.data, other.grid.data)
            and np.array_equal(self.rooms, other.rooms)
            and self.objects == other.objects
        )

    __hash__ = None  # type: ignore[assignment]

    # -- files -----------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the map to ``path`` (an ``.npz`` archive, module docstring), atomically."""
        meta = {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "resolution": self.grid.resolution,
            "origin": list(self.grid.origin),
            "classes": list(self.classes),
            "stamp": self.stamp,
            "objects": [o.to_dict() for o in self.objects],
        }
        write_npz_json(path, {"grid": self.grid.data, "rooms": self.rooms}, meta)

    @classmethod
    def load(cls, path: str | os.PathLike[str], *, max_cells: int | None = None) -> FusedMap:
        """Read a map written by :meth:`save` (never unpickles).

        Parameters
        ----------
        path : path
            The ``.npz`` file.
        max_cells : int, optional
            Largest grid [cells] read, checked from the array headers before anything
            is allocated; default :data:`semsearch.mapping.io.MAX_GRID_CELLS`.

        Raises
        ------
        MissingFileError
            If the file does not exist (a ``FileNotFoundError``; also a ``ValueError``).
        ValueError, TypeError
            If it is not such an archive (truncated, corrupt, pickled), of another
            format or version, too large, or holds inconsistent fields; the message
            names the file and the field.
        OSError
            When reading fails.
        """
        from semsearch.mapping import io as map_io

        limit = map_io._resolve_limit("max_cells", max_cells, map_io.MAX_GRID_CELLS)
        where = repr(str(path))
        arrays, meta = read_npz_json(
            path,
            arrays=("grid", "rooms"),
            format_name=FORMAT_NAME,
            version=FORMAT_VERSION,
            meta_keys=("resolution", "origin", "classes", "stamp", "objects"),
            check_array=lambda name, shape, dtype: _check_grid_header(name, shape, dtype, limit),
        )
        with in_file(where):
            origin = meta["origin"]
            if not isinstance(origin, list) or len(origin) != 3:
                raise ValueError(f"meta field 'origin' must be [x, y, yaw], got {origin!r}"[:300])
            ox, oy, oyaw = (check_finite_number(f"meta field origin[{i}]", v) for i, v in enumerate(origin))
            res = check_finite_number("meta field 'resolution'", meta["resolution"])
            classes = check_json_list("meta field 'classes'", meta["classes"])
            stamp = check_finite_number("meta field 'stamp'", meta["stamp"])
            grid = OccupancyGrid(data=arrays["grid"], resolution=res, origin=(ox, oy, oyaw))
            objects = []
            for i, d in enumerate(check_json_list("meta field 'objects'", meta["objects"])):
                with in_file(f"meta field objects[{i}]"):
                    objects.append(MapObject.from_dict(d))
            return cls(
                grid=grid,
                classes=tuple(classes),
                objects=tuple(objects),
                rooms=arrays["rooms"],
                stamp=stamp,
            )


def _check_grid_header(name: str, shape: tuple[int, ...], dtype: np.dtype[Any], max_cells: int) -> None:
    """Refuse an array of a FusedMap file from its header: not 2-D, or over ``max_cells``."""
    if len(shape) != 2:
        raise ValueError(f"array {name!r} must be 2-D (H, W), got shape {shape}")
    cells = shape[0] * shape[1]
    if cells > max_cells:
        raise ValueError(
            f"array {name!r} has shape {shape} = {cells:.3g} cells, more than "
            f"max_cells={max_cells}; pass max_cells= to load it "
            "(default semsearch.mapping.io.MAX_GRID_CELLS)"
        )
