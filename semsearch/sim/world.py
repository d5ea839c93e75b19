"""The ground-truth world the simulator plays: true occupancy, rooms, objects, doors.

Decisions, written once (the loaders in :mod:`semsearch.sim.procthor`,
:mod:`semsearch.sim.r2v`, :mod:`semsearch.sim.scenario` and the generator
:mod:`semsearch.sim.generate` all follow them):

- ``occupancy`` holds only 0 (free) and 1 (occupied) for the built-in loaders. The outside
  of the building is **occupied**, so the robot cannot drive out and a range ray that leaves
  through an opening ends there; nothing outside is ever free. A scenario file may bring a
  map with unknown (-1) cells; they are not free (not traversable).
- Walls are occupied bands around the wall lines: a cell is a wall cell when its centre lies
  within ``max(wall_thickness / 2, 0.75 * resolution)`` of the segment (default
  ``wall_thickness`` 0.1 m). The floor ``0.75 * resolution`` keeps any wall closed to
  8-connected motion at coarse resolutions (two diagonal neighbours are at most
  ``sqrt(2) * resolution`` apart).
- Doors are cut through the walls: the cells whose centres lie within the door segment's
  extent along the wall and within ``half_thickness + resolution`` across it are freed.
  ``doors`` lists only interior doors (each joins two rooms); doors to the outside stay
  closed and are not listed.
- Room labels: ``rooms`` is the room polygons rasterised (a cell belongs to a room when its
  centre lies inside the polygon), 0 on the walls that remain after the doors are cut and
  outside. Cells under furniture keep their room.
- Objects whose ``obstacle`` flag is set (floor furniture: beds, sofas, tables, fridges,
  counters...) have their footprint (a ``size`` rectangle rotated by ``yaw``, every cell
  whose centre falls in it, at least the centre cell) marked occupied, so they block the
  robot and the range sensor. Objects standing on others (``parent`` != 0) and objects on
  walls are not obstacles. An object's ``xy`` lies on a free cell, on its own footprint, or on
  the footprint of its ``parent``: the object it stands on, or the furniture it hangs above
  (a painting over a sofa becomes the sofa's child). The loaders move an object whose
  centre falls in a wall band (paintings, wall-mounted televisions) to the nearest free or
  furniture cell of its room, a few centimetres. A sensor's line of sight to an obstacle
  object (or to an object on one) should therefore stop at the first cell of
  :meth:`World.footprint_labels` that belongs to it or to its parent, not require free
  cells up to ``xy``.

Examples
--------
>>> import numpy as np
>>> from semsearch.sim import generate_house
>>> world = generate_house(0)
>>> world.occupancy.resolution, sorted(set(world.room_types.values()))[:2]
(0.05, ['Bathroom', 'Bedroom'])
>>> len(world.objects_of_class("Television")) >= 1
True
>>> pose = world.sample_start(np.random.default_rng(1))
>>> bool(world.navigable_mask()[tuple(world.occupancy.world_to_cell(pose[:2])[0])])
True
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage as ndi

from semsearch._geometry import wrap_angle
from semsearch._io import in_file, read_npz_json, write_npz_json
from semsearch._validation import (
    _short,
    as_float_array,
    bounded_repr,
    check_finite_number,
    check_finite_scalar,
    check_json_list,
    check_json_mapping,
    check_positive,
    check_rng,
    readonly,
)
from semsearch.mapping.grid import FREE, OCCUPIED, OccupancyGrid

__all__ = [
    "DEFAULT_OBJECT_SIZE",
    "MAX_WORLD_CELLS",
    "MAX_WORLD_EXTENT",
    "MAX_WORLD_ITEMS",
    "Episode",
    "World",
    "WorldObject",
    "footprint_corners",
]

#: Footprint [m] given to an object whose size is unknown.
DEFAULT_OBJECT_SIZE = (0.3, 0.3)

#: Largest grid [cells] the world builders (ProcTHOR, R2V) rasterise: 1e7 cells, a 158 m
#: square at 5 cm, about 1 GB and 10 s for an R2V plan (the costliest). Raise it per call
#: with ``max_cells=``, or for every call by assigning this constant.
MAX_WORLD_CELLS = 10_000_000

#: Largest side [m] of a world the builders accept (``max_extent=``, or assign this).
MAX_WORLD_EXTENT = 1000.0

#: Most rooms, walls, doors or objects (each) a ProcTHOR house or R2V plan may list: each
#: is rasterised in turn, so their number bounds the loading time.
MAX_WORLD_ITEMS = 100_000

FORMAT_NAME = "semsearch.World"
FORMAT_VERSION = 1

_CONN8 = np.ones((3, 3), dtype=bool)


def _check_int(name: str, value: Any, low: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an int, got {_short(value)} ({type(value).__name__})")
    out = int(value)
    if low is not None and out < low:
        raise ValueError(f"{name} must be >= {low}, got {out}")
    return out


def _check_name(name: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"{name} must be a non-empty string, got {_short(value)}")
    return value


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class WorldObject:
    """One true object of the world.

    Parameters
    ----------
    id : int
        Identifier, unique in its world (the loaders number objects 1..N; 0 means "none" in
        ``parent``).
    cls : str
        Class name; the ProcTHOR object type names ("Television", "Toilet", "Sofa", ...).
    xy : (2,) array_like
        Centre [m], world frame.
    size : (2,) array_like
        Footprint extent along the object's own x and y axes [m], >= 0 (default 0.3 x 0.3
        when unknown).
    yaw : float
        Heading of the object's own x axis [rad], counter-clockwise from world +x; stored
        wrapped to (-pi, pi].
    room_id : int
        Label of the room it stands in (0 if none), >= 0.
    height : float
        Height of its underside above the floor [m], >= 0: 0 for floor furniture, > 0 for
        objects on others or on walls. Informative.
    obstacle : bool
        Whether its footprint is occupied in the world's occupancy (floor furniture).
    parent : int
        Id of the floor object it stands on, directly or through others, or hangs above (a
        painting over a sofa); 0 if none.

    Examples
    --------
    >>> o = WorldObject(id=1, cls="Sofa", xy=(1.0, 2.0), size=(2.0, 0.9), yaw=4.0, room_id=1)
    >>> o.xy.tolist(), round(o.yaw, 4), o.obstacle
    ([1.0, 2.0], -2.2832, False)
    >>> o == WorldObject.from_dict(o.to_dict())
    True
    """

    id: int
    cls: str
    xy: NDArray[np.float64]
    size: NDArray[np.float64] = field(default_factory=lambda: np.array(DEFAULT_OBJECT_SIZE))
    yaw: float = 0.0
    room_id: int = 0
    height: float = 0.0
    obstacle: bool = False
    parent: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "id", _check_int("id", self.id))
        object.__setattr__(self, "cls", _check_name("cls", self.cls))
        xy = as_float_array("xy", self.xy, (2,)).copy()
        object.__setattr__(self, "xy", readonly(xy))
        size = as_float_array("size", self.size, (2,)).copy()
        if np.any(size < 0.0):
            raise ValueError(f"size must be >= 0 [m], got {size.tolist()}")
        object.__setattr__(self, "size", readonly(size))
        object.__setattr__(self, "yaw", wrap_angle(check_finite_scalar("yaw", self.yaw)))
        object.__setattr__(self, "room_id", _check_int("room_id", self.room_id, 0))
        height = check_finite_scalar("height", self.height)
        if height < 0.0:
            raise ValueError(f"height must be >= 0 [m], got {height!r}")
        object.__setattr__(self, "height", height)
        if not isinstance(self.obstacle, (bool, np.bool_)):
            raise TypeError(f"obstacle must be a bool, got {_short(self.obstacle)}")
        object.__setattr__(self, "obstacle", bool(self.obstacle))
        object.__setattr__(self, "parent", _check_int("parent", self.parent, 0))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, WorldObject):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash((self.id, self.cls))

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python fields (JSON-serialisable)."""
        return {
            "id": self.id,
            "class": self.cls,
            "x": float(self.xy[0]),
            "y": float(self.xy[1]),
            "size": [float(self.size[0]), float(self.size[1])],
            "yaw": self.yaw,
            "room": self.room_id,
            "height": self.height,
            "obstacle": self.obstacle,
            "parent": self.parent,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> WorldObject:
        """The inverse of :meth:`to_dict`.

        Raises ``TypeError`` or ``ValueError`` naming the key for a record that is not a
        mapping, lacks ``id``, ``class``, ``x`` or ``y``, or holds a malformed value.
        """
        check_json_mapping("d", d)
        missing = [k for k in ("id", "class", "x", "y") if k not in d]
        if missing:
            raise ValueError(f"d lacks the key(s) {missing}, got keys {sorted(map(str, d))[:12]}")
        size = d.get("size", DEFAULT_OBJECT_SIZE)
        if not isinstance(size, (list, tuple, np.ndarray)) or len(size) != 2:
            raise ValueError(f"size must be [sx, sy] [m], got {bounded_repr(size)}")
        return cls(
            id=d["id"],
            cls=d["class"],
            xy=np.array([check_finite_number("x", d["x"]), check_finite_number("y", d["y"])]),
            size=np.array([check_finite_number(f"size[{i}]", v) for i, v in enumerate(size)]),
            yaw=d.get("yaw", 0.0),
            room_id=d.get("room", 0),
            height=d.get("height", 0.0),
            obstacle=d.get("obstacle", False),
            parent=d.get("parent", 0),
        )


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Episode:
    """A search task in a world: where the robot starts and what it looks for.

    Parameters
    ----------
    start : (3,) array_like
        Start pose ``(x, y, yaw)`` [m, m, rad].
    target : str
        Target class name.

    Examples
    --------
    >>> Episode(start=(1.0, 2.0, 0.5), target="Television").start.tolist()
    [1.0, 2.0, 0.5]
    """

    start: NDArray[np.float64]
    target: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", readonly(as_float_array("start", self.start, (3,)).copy()))
        object.__setattr__(self, "target", _check_name("target", self.target))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Episode):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(self.target)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python fields (JSON-serialisable)."""
        return {"start": [float(v) for v in self.start], "target": self.target}


def footprint_corners(obj: WorldObject) -> NDArray[np.float64]:
    """The four corners ``(4, 2)`` [m] of an object's footprint rectangle, counter-clockwise.

    Examples
    --------
    >>> o = WorldObject(id=1, cls="Bed", xy=(0.0, 0.0), size=(2.0, 1.0), yaw=math.pi / 2)
    >>> np.round(footprint_corners(o), 6).tolist()
    [[0.5, -1.0], [0.5, 1.0], [-0.5, 1.0], [-0.5, -1.0]]
    """
    hx, hy = 0.5 * obj.size
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + obj.xy


@dataclass(frozen=True, slots=True, kw_only=True)
class World:
    """The true world of a simulation.

    Parameters
    ----------
    occupancy : OccupancyGrid
        The true map: 0 free, 1 occupied (walls, obstacle furniture, the outside of the
        building); -1 unknown only from scenario maps that have it (never traversable).
    rooms : (H, W) ndarray of int
        Room labels on the same grid, 0 = none; stored as a read-only int32 array.
    room_types : dict int -> str
        Type of every room label that occurs in ``rooms`` ("Kitchen", "LivingRoom",
        "Bedroom", "Bathroom", "Hallway", ...: ProcTHOR's names).
    objects : sequence of WorldObject
        The objects, ids unique; stored as a tuple.
    doors : (N, 2, 2) array_like
        Door opening segments ``[[x0, y0], [x1, y1]]`` [m] (interior doors).
    name : str
        Name of the world (house file stem, floor-plan id, ...).
    episodes : sequence of Episode
        Search tasks that come with the world (scenario files); may be empty.

    Raises
    ------
    TypeError, ValueError
        On malformed fields; the message names the field and the value.

    Examples
    --------
    >>> from semsearch.sim import generate_house
    >>> w = generate_house(0, n_rooms=2)
    >>> w.rooms.shape == w.occupancy.shape, w.rooms.dtype
    (True, dtype('int32'))
    >>> sorted(w.room_types.values())
    ['Hallway', 'Kitchen', 'LivingRoom']
    >>> tv = w.objects_of_class("Television")[0]
    >>> w.room_types[tv.room_id], w.object_by_id(tv.parent).cls
    ('LivingRoom', 'TVStand')
    """

    occupancy: OccupancyGrid
    rooms: NDArray[np.int32]
    room_types: dict[int, str]
    objects: tuple[WorldObject, ...]
    doors: NDArray[np.float64]
    name: str
    episodes: tuple[Episode, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.occupancy, OccupancyGrid):
            raise TypeError(f"occupancy must be an OccupancyGrid, got {type(self.occupancy).__name__}")
        rooms = self.rooms
        if (
            not isinstance(rooms, np.ndarray)
            or rooms.dtype == np.bool_
            or not np.issubdtype(rooms.dtype, np.integer)
        ):
            raise TypeError(f"rooms must be an integer numpy array, got {_short(rooms)}")
        if rooms.shape != self.occupancy.shape:
            raise ValueError(
                f"rooms must have the occupancy's shape {self.occupancy.shape}, got {rooms.shape}"
            )
        if rooms.size and rooms.min() < 0:
            raise ValueError(f"rooms labels must be >= 0, got minimum {int(rooms.min())}")
        object.__setattr__(self, "rooms", readonly(rooms.astype(np.int32, copy=True)))
        if not isinstance(self.room_types, Mapping):
            raise TypeError(f"room_types must be a dict int -> str, got {_short(self.room_types)}")
        types: dict[int, str] = {}
        for k, v in self.room_types.items():
            types[_check_int("room_types key", k, 1)] = _check_name(f"room_types[{k!r}]", v)
        present = np.unique(self.rooms)
        missing = [int(r) for r in present if r > 0 and int(r) not in types]
        if missing:
            raise ValueError(f"room_types lacks a type for room label(s) {missing[:10]}")
        object.__setattr__(self, "room_types", dict(sorted(types.items())))
        objs = tuple(self.objects)
        for i, o in enumerate(objs):
            if not isinstance(o, WorldObject):
                raise TypeError(f"objects[{i}] must be a WorldObject, got {type(o).__name__}")
        ids = [o.id for o in objs]
        if len(set(ids)) != len(ids):
            dup = sorted({i for i in ids if ids.count(i) > 1})
            raise ValueError(f"objects must have unique ids, got duplicates {dup[:10]}")
        object.__setattr__(self, "objects", objs)
        doors = as_float_array("doors", np.zeros((0, 2, 2)) if len(self.doors) == 0 else self.doors)
        if doors.ndim != 3 or doors.shape[1:] != (2, 2):
            raise ValueError(f"doors must have shape (N, 2, 2) [m], got shape {doors.shape}")
        object.__setattr__(self, "doors", readonly(doors.copy()))
        object.__setattr__(self, "name", _check_name("name", self.name))
        eps = tuple(self.episodes)
        for i, e in enumerate(eps):
            if not isinstance(e, Episode):
                raise TypeError(f"episodes[{i}] must be an Episode, got {type(e).__name__}")
        object.__setattr__(self, "episodes", eps)

    # -- loaders -------------------------------------------------------------------------
    @classmethod
    def from_procthor(cls, source: Any, resolution: float = 0.05, **kwargs: Any) -> World:
        """A ProcTHOR house; see :func:`semsearch.sim.procthor.load_procthor`."""
        from semsearch.sim.procthor import load_procthor

        return load_procthor(source, resolution, **kwargs)

    @classmethod
    def from_scenario(cls, path: str | os.PathLike[str], **kwargs: Any) -> World:
        """A scenario file; see :func:`semsearch.sim.scenario.load_scenario`."""
        from semsearch.sim.scenario import load_scenario

        return load_scenario(path, **kwargs)

    @classmethod
    def from_r2v(cls, record: Any, resolution: float = 0.05, **kwargs: Any) -> World:
        """An R2V floor plan; see :func:`semsearch.sim.r2v.load_r2v`."""
        from semsearch.sim.r2v import load_r2v

        return load_r2v(record, resolution, **kwargs)

    # -- queries -------------------------------------------------------------------------
    def objects_of_class(self, cls: str) -> tuple[WorldObject, ...]:
        """The objects of class ``cls`` (exact name), in id order of ``objects``."""
        return tuple(o for o in self.objects if o.cls == cls)

    def object_by_id(self, object_id: int) -> WorldObject:
        """The object with id ``object_id``; ``ValueError`` if there is none."""
        for o in self.objects:
            if o.id == object_id:
                return o
        raise ValueError(f"object_id {object_id!r} is not an object of world {self.name!r}")

    def free_mask(self) -> NDArray[np.bool_]:
        """(H, W) bool: traversable free space (cells that are 0)."""
        return self.occupancy.data == FREE

    def navigable_mask(self, robot_radius: float = 0.18) -> NDArray[np.bool_]:
        """(H, W) bool: where a disc robot of ``robot_radius`` [m] can stand and go.

        The free cells farther than ``robot_radius`` from every cell that is not free
        (centre to centre, the obstacles dilated by a disc of that radius), restricted to
        the largest 8-connected component of them (ties: the one with the lowest flat
        index). All False if no cell qualifies.
        """
        r = check_positive("robot_radius", robot_radius, "m")
        ok = _clear_of_obstacles(self.free_mask(), r / self.occupancy.resolution)
        lab, n = ndi.label(ok, structure=_CONN8)
        if n == 0:
            return ok
        area = np.bincount(lab.ravel(), minlength=n + 1)
        area[0] = 0
        return lab == int(np.argmax(area))

    def sample_start(self, rng: Any, robot_radius: float = 0.18) -> NDArray[np.float64]:
        """A random start pose ``(x, y, yaw)`` [m, m, rad] in navigable free space.

        The position is the centre of a cell drawn uniformly from
        ``navigable_mask(robot_radius + resolution / sqrt(2))``: its centre lies that far
        from every obstacle cell's centre, so the robot's disc clears every obstacle cell
        (a square reaches up to half its diagonal closer than its centre), in the main
        connected component. The yaw is uniform in [-pi, pi).

        Parameters
        ----------
        rng : numpy.random.Generator or int or None
            Source of randomness.
        robot_radius : float
            [m], > 0.

        Raises
        ------
        ValueError
            If no cell is navigable for that radius.
        """
        gen = check_rng(rng)
        r = check_positive("robot_radius", robot_radius, "m")
        mask = self.navigable_mask(r + self.occupancy.resolution / math.sqrt(2.0))
        cells = np.flatnonzero(mask)
        if cells.size == 0:
            raise ValueError(
                f"world {self.name!r} has no free cell at least robot_radius={robot_radius!r} m "
                "from obstacles"
            )
        k = int(cells[gen.integers(cells.size)])
        rc = np.array(np.unravel_index(k, mask.shape), dtype=np.intp)[None, :]
        xy = self.occupancy.cell_to_world(rc)[0]
        yaw = float(gen.uniform(-math.pi, math.pi))
        return np.array([xy[0], xy[1], yaw])

    def footprint_labels(self) -> NDArray[np.int32]:
        """(H, W) int32: the id of the obstacle object whose footprint covers each cell, else 0.

        Where footprints overlap, the later object in ``objects`` wins. The cells are those
        the loaders marked occupied for the object (every cell whose centre lies in the
        rotated rectangle, at least the centre cell).
        """
        out = np.zeros(self.occupancy.shape, dtype=np.int32)
        for o in self.objects:
            if o.obstacle:
                rr, cc = footprint_cells(self.occupancy, o)
                out[rr, cc] = o.id
        return out

    # -- variants ------------------------------------------------------------------------
    def with_objects_moved(
        self, rng: Any, *, classes: Sequence[str], fraction: float = 1.0, robot_radius: float = 0.18
    ) -> World:
        """A rearranged house: objects of ``classes`` moved to another plausible room.

        For tests and benchmarks of maps that outlive missions (the laptop travels). Of the
        N objects whose class is in ``classes``, ``ceil(fraction * N)`` (at least one)
        drawn by ``rng`` move, each to a room other than its own whose type the knowledge
        base's placement table (ProcTHOR's annotations, the table of
        :mod:`semsearch.sim.generate`) says may hold the class (annotation >= 1, or held
        there at least 3 times in ProcTHOR's houses); to any other room when none does.
        In that room the object stands on a receptacle of a type it is found on (a
        television on a TV stand or a dresser; it becomes the receptacle's child), else
        on a free cell where a robot of ``robot_radius`` can stand. A spot counts only if
        some navigable cell sees the object (its true visibility region, as the simulator
        judges success, meets :meth:`navigable_mask`); rooms and spots are tried in an
        order drawn from ``rng``. Nothing else changes: not the occupancy, not the ids,
        not the name.

        Parameters
        ----------
        rng : numpy.random.Generator or int or None
            Source of randomness.
        classes : sequence of str
            The classes to move (exact names); objects standing on the floor as obstacles
            (``obstacle=True``: furniture whose footprint is in the occupancy) cannot move.
        fraction : float
            Share of those objects to move, in (0, 1].
        robot_radius : float
            [m], > 0.

        Returns
        -------
        World

        Raises
        ------
        ValueError
            If no object has one of ``classes``, one of them is an obstacle, ``fraction``
            is outside (0, 1], or an object has no other room with a spot seen from
            navigable space.

        Examples
        --------
        >>> from semsearch.sim import generate_house
        >>> w = generate_house(0)
        >>> m = w.with_objects_moved(np.random.default_rng(0), classes=["Television"])
        >>> old, new = w.objects_of_class("Television")[0], m.objects_of_class("Television")[0]
        >>> new.id == old.id, new.room_id != old.room_id, len(m.objects) == len(w.objects)
        (True, True, True)
        """
        from semsearch.sim.procthor import _table
        from semsearch.sim.simulator import visibility_region

        gen = check_rng(rng)
        if isinstance(classes, str) or not isinstance(classes, Iterable):
            raise TypeError(f"classes must be a sequence of class names, got {_short(classes)}")
        names = tuple(_check_name("classes[i]", c) for c in classes)
        if not names:
            raise ValueError("classes must name at least one class, got []")
        if isinstance(fraction, bool) or not isinstance(fraction, (int, float)) or not 0.0 < fraction <= 1.0:
            raise ValueError(f"fraction must lie in (0, 1], got {fraction!r}")
        r = check_positive("robot_radius", robot_radius, "m")
        movers = [i for i, o in enumerate(self.objects) if o.cls in names]
        if not movers:
            raise ValueError(f"classes {list(names)} name no object of world {self.name!r}")
        fixed = sorted({self.objects[i].cls for i in movers if self.objects[i].obstacle})
        if fixed:
            raise ValueError(
                f"classes {fixed} are floor obstacles of world {self.name!r} (their footprint is in "
                "the occupancy) and cannot be moved"
            )
        k = max(1, math.ceil(fraction * len(movers) - 1e-9))
        chosen = sorted(int(i) for i in gen.choice(len(movers), size=k, replace=False))
        table = _table()["types"]
        nav = self.navigable_mask(r)
        objs = list(self.objects)
        for j in chosen:
            idx = movers[j]
            o = objs[idx]
            entry = table.get(o.cls)

            def plausible(rtype: str, entry: Any = entry) -> bool:
                if entry is None:
                    return True
                return int(entry["rooms"].get(rtype, 0)) >= 1 or int(entry["observed"].get(rtype, 0)) >= 3

            others = [rid for rid in self.room_types if rid != o.room_id and bool((self.rooms == rid).any())]
            good = [rid for rid in others if plausible(self.room_types[rid])] or others
            moved = None
            for rid in (good[int(t)] for t in gen.permutation(len(good))):
                moved = self._spot(o, rid, entry, nav, gen, visibility_region)
                if moved is not None:
                    break
            if moved is None:
                raise ValueError(
                    f"object {o.id} ({o.cls}) of world {self.name!r} has no other room with a spot "
                    "seen from navigable space"
                )
            objs[idx] = moved
        return replace(self, objects=tuple(objs))

    def _spot(
        self, o: WorldObject, room: int, entry: Any, nav: NDArray[np.bool_], gen: np.random.Generator,
        region: Any,
    ) -> WorldObject | None:
        """``o`` placed in ``room`` on a receptacle, else on a floor cell; None if no spot is
        seen from navigable space (:meth:`with_objects_moved`)."""
        on = set(entry["on"]) if entry is not None else set()
        hosts = [p for p in self.objects if p.obstacle and p.room_id == room and p.cls in on]
        tries: list[WorldObject] = []
        for t in gen.permutation(len(hosts)):
            p = hosts[int(t)]
            tries.append(replace(o, xy=p.xy.copy(), room_id=room, parent=p.id, height=max(o.height, 0.5)))
        cells = np.argwhere(nav & (self.rooms == room))
        if cells.size:
            for t in gen.choice(len(cells), size=min(20, len(cells)), replace=False):
                xy = self.occupancy.cell_to_world(cells[int(t)][None, :])[0]
                tries.append(replace(o, xy=xy, room_id=room, parent=0, height=0.0))
        for cand in tries:
            if (region(self, cand) & nav).any():
                return cand
        return None

    # -- files ---------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the world to ``path``, one ``.npz`` archive, atomically (no pickle).

        Arrays ``occupancy`` (int8), ``rooms`` (int32), ``doors`` (float64) and ``meta``
        (UTF-8 JSON bytes: format, version, name, resolution, origin, room types, objects,
        episodes).
        """
        meta = {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "name": self.name,
            "resolution": self.occupancy.resolution,
            "origin": list(self.occupancy.origin),
            "room_types": {str(k): v for k, v in self.room_types.items()},
            "objects": [o.to_dict() for o in self.objects],
            "episodes": [e.to_dict() for e in self.episodes],
        }
        write_npz_json(
            path,
            {"occupancy": self.occupancy.data, "rooms": self.rooms, "doors": self.doors},
            meta,
        )

    @classmethod
    def load(cls, path: str | os.PathLike[str], *, max_cells: int | None = None) -> World:
        """Read a world written by :meth:`save`.

        Parameters
        ----------
        path : path
            The ``.npz`` file.
        max_cells : int, optional
            Largest grid [cells] read, checked from the array headers before anything is
            allocated; default :data:`semsearch.mapping.io.MAX_GRID_CELLS`.

        Raises
        ------
        MissingFileError
            If the file does not exist (a ``FileNotFoundError``; also a ``ValueError``).
        ValueError, TypeError
            If it is not such an archive (truncated, corrupt, pickled), of another format
            or version, too large, or holds malformed fields; the message names the file
            and the field.
        OSError
            When reading fails.

        Examples
        --------
        >>> import tempfile, os
        >>> from semsearch.sim import generate_house
        >>> w = generate_house(3, n_rooms=2)
        >>> p = os.path.join(tempfile.mkdtemp(), "w.npz")
        >>> w.save(p)
        >>> v = World.load(p)
        >>> bool((v.occupancy.data == w.occupancy.data).all()), v.objects == w.objects
        (True, True)
        """
        from semsearch.mapping import io as map_io

        limit = map_io._resolve_limit("max_cells", max_cells, map_io.MAX_GRID_CELLS)

        def check(name: str, shape: tuple[int, ...], dtype: np.dtype[Any]) -> None:
            if name == "doors":
                if len(shape) != 3 or shape[1:] != (2, 2) or shape[0] > MAX_WORLD_ITEMS:
                    raise ValueError(
                        f"array 'doors' must have shape (N, 2, 2) with N <= {MAX_WORLD_ITEMS}, "
                        f"got {shape}"
                    )
                return
            if len(shape) != 2:
                raise ValueError(f"array {name!r} must be 2-D (H, W), got shape {shape}")
            if shape[0] * shape[1] > limit:
                raise ValueError(
                    f"array {name!r} has shape {shape} = {shape[0] * shape[1]:.3g} cells, more "
                    f"than max_cells={limit}; pass max_cells= to load it "
                    "(default semsearch.mapping.io.MAX_GRID_CELLS)"
                )

        arrays, meta = read_npz_json(
            path,
            arrays=("occupancy", "rooms", "doors"),
            format_name=FORMAT_NAME,
            version=FORMAT_VERSION,
            meta_keys=("name", "resolution", "origin", "room_types", "objects", "episodes"),
            check_array=check,
        )
        occ, rooms, doors = arrays["occupancy"], arrays["rooms"], arrays["doors"]
        with in_file(repr(str(path))):
            o = check_json_list("meta field 'origin'", meta["origin"])
            if len(o) != 3:
                raise ValueError(f"meta field 'origin' must be [x, y, yaw], got {bounded_repr(o)}")
            ox, oy, oyaw = (check_finite_number(f"meta field origin[{i}]", v) for i, v in enumerate(o))
            res = check_finite_number("meta field 'resolution'", meta["resolution"])
            grid = OccupancyGrid(data=occ, resolution=res, origin=(ox, oy, oyaw))
            raw_types = check_json_mapping("meta field 'room_types'", meta["room_types"])
            room_types = {}
            for k, v in raw_types.items():
                try:
                    room_types[int(k)] = v
                except ValueError:
                    raise ValueError(
                        f"meta field 'room_types' keys must be integer room labels, got {bounded_repr(k)}"
                    ) from None
            objects = []
            for i, d in enumerate(check_json_list("meta field 'objects'", meta["objects"])):
                with in_file(f"meta field objects[{i}]"):
                    objects.append(WorldObject.from_dict(check_json_mapping("object", d)))
            episodes = []
            for i, e in enumerate(check_json_list("meta field 'episodes'", meta["episodes"])):
                with in_file(f"meta field episodes[{i}]"):
                    e = check_json_mapping("episode", e)
                    for key in ("start", "target"):
                        if key not in e:
                            raise ValueError(f"lacks the key {key!r}, got keys {sorted(e)[:10]}")
                    episodes.append(Episode(start=e["start"], target=e["target"]))
            return cls(
                occupancy=grid,
                rooms=rooms,
                room_types=room_types,
                objects=tuple(objects),
                doors=doors,
                name=meta["name"],
                episodes=tuple(episodes),
            )


# -- rasterisation (shared by the loaders and the generator) -------------------------------


def _clear_of_obstacles(free: NDArray[np.bool_], radius_cells: float) -> NDArray[np.bool_]:
    """Free cells whose centre is farther than ``radius_cells`` from every non-free centre."""
    if not free.any():
        return free.copy()
    if free.all():
        return free.copy()
    dist = ndi.distance_transform_edt(free)
    return np.asarray(dist > radius_cells)


def _window(
    grid_shape: tuple[int, int], res: float, origin: tuple[float, float], lo: NDArray[Any], hi: NDArray[Any]
) -> tuple[slice, slice, NDArray[np.float64], NDArray[np.float64]] | None:
    """Row/col slices covering the world box [lo, hi] and the centres (x row, y col) there."""
    ox, oy = origin
    c0 = max(math.floor((lo[0] - ox) / res) - 1, 0)
    c1 = min(math.floor((hi[0] - ox) / res) + 2, grid_shape[1])
    r0 = max(math.floor((lo[1] - oy) / res) - 1, 0)
    r1 = min(math.floor((hi[1] - oy) / res) + 2, grid_shape[0])
    if c0 >= c1 or r0 >= r1:
        return None
    xs = ox + (np.arange(c0, c1, dtype=np.float64) + 0.5) * res
    ys = oy + (np.arange(r0, r1, dtype=np.float64) + 0.5) * res
    return slice(r0, r1), slice(c0, c1), xs, ys


def _band_mask(
    shape: tuple[int, int], res: float, origin: tuple[float, float], segments: NDArray[Any], half: float
) -> NDArray[np.bool_]:
    """Cells whose centre lies within ``half`` [m] of any segment of ``segments`` (M, 2, 2)."""
    out = np.zeros(shape, dtype=bool)
    for seg in np.asarray(segments, dtype=np.float64).reshape(-1, 2, 2):
        p, q = seg[0], seg[1]
        win = _window(shape, res, origin, np.minimum(p, q) - half, np.maximum(p, q) + half)
        if win is None:
            continue
        rs, cs, xs, ys = win
        X, Y = np.meshgrid(xs, ys)
        d = q - p
        L2 = float(d @ d)
        if L2 == 0.0:
            t = np.zeros_like(X)
        else:
            t = np.clip(((X - p[0]) * d[0] + (Y - p[1]) * d[1]) / L2, 0.0, 1.0)
        dist2 = (X - p[0] - t * d[0]) ** 2 + (Y - p[1] - t * d[1]) ** 2
        out[rs, cs] |= dist2 <= half * half
    return out


def _rect_mask_into(
    out: NDArray[np.bool_],
    res: float,
    origin: tuple[float, float],
    centre: NDArray[Any],
    axis: NDArray[Any],
    half_u: float,
    half_v: float,
) -> None:
    """Set the cells whose centre lies in the rectangle (centre, unit ``axis``, half extents)."""
    c = np.asarray(centre, dtype=np.float64)
    a = np.asarray(axis, dtype=np.float64)
    n = np.array([-a[1], a[0]])
    ext = abs(a) * half_u + abs(n) * half_v
    win = _window((out.shape[0], out.shape[1]), res, origin, c - ext, c + ext)
    if win is None:
        return
    rs, cs, xs, ys = win
    X, Y = np.meshgrid(xs, ys)
    u = (X - c[0]) * a[0] + (Y - c[1]) * a[1]
    v = (X - c[0]) * n[0] + (Y - c[1]) * n[1]
    eps = 1e-9
    out[rs, cs] |= (np.abs(u) <= half_u + eps) & (np.abs(v) <= half_v + eps)


def footprint_cells(grid: OccupancyGrid, obj: WorldObject) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """``rr, cc`` of the cells of ``obj``'s footprint on ``grid`` (yaw-0 grids): every cell
    whose centre lies in the rotated ``size`` rectangle, and at least the centre's cell."""
    ox, oy, _ = grid.origin
    mask = np.zeros(grid.shape, dtype=bool)
    axis = np.array([math.cos(obj.yaw), math.sin(obj.yaw)])
    _rect_mask_into(mask, grid.resolution, (ox, oy), obj.xy, axis, 0.5 * obj.size[0], 0.5 * obj.size[1])
    rc = grid.world_to_cell(obj.xy)[0]
    if grid.cell_inside(rc[None, :])[0]:
        mask[rc[0], rc[1]] = True
    rr, cc = np.nonzero(mask)
    return rr.astype(np.intp), cc.astype(np.intp)


def _polygon_mask(
    shape: tuple[int, int], res: float, origin: tuple[float, float], polygon: NDArray[Any]
) -> NDArray[np.bool_]:
    """Cells whose centre lies inside ``polygon`` (K, 2) [m] (skimage.draw.polygon)."""
    from skimage.draw import polygon as draw_polygon

    poly = np.asarray(polygon, dtype=np.float64)
    rows = (poly[:, 1] - origin[1]) / res - 0.5
    cols = (poly[:, 0] - origin[0]) / res - 0.5
    rr, cc = draw_polygon(rows, cols, shape=shape)
    out = np.zeros(shape, dtype=bool)
    out[rr, cc] = True
    return out


@dataclass(slots=True, kw_only=True)
class _RawObject:
    """An object before assembly: what a loader read."""

    cls: str
    xy: tuple[float, float]
    size: tuple[float, float] = DEFAULT_OBJECT_SIZE
    yaw: float = 0.0
    height: float = 0.0
    obstacle: bool = False
    parent: int = -1  # index into the raw list, -1 = none
    room: int = -1  # room label if the loader knows it, -1 = from the raster


def _wall_half(wall_thickness: float, res: float) -> float:
    t = check_positive("wall_thickness", wall_thickness, "m")
    return max(0.5 * t, 0.75 * res)


def assemble_world(
    *,
    name: str,
    resolution: float,
    origin: tuple[float, float],
    shape: tuple[int, int],
    room_polygons: Sequence[NDArray[Any]] | None = None,
    room_labels: NDArray[Any] | None = None,
    room_types: Mapping[int, str],
    inside: NDArray[np.bool_] | None = None,
    walls: NDArray[Any],
    wall_thickness: float = 0.1,
    doors: NDArray[Any],
    door_depths: Sequence[float] | None = None,
    objects: Iterable[_RawObject] = (),
    episodes: Sequence[Episode] = (),
) -> World:
    """Build a :class:`World` from geometry in metres (the module docstring's rules).

    ``room_polygons[k]`` is room ``k + 1`` (or ``room_labels`` gives the raster directly);
    ``inside`` is the building's floor (default: the union of the rooms); ``walls`` (M, 2, 2)
    and ``doors`` (N, 2, 2) are segments [m]. Doors are cut and listed as given (the loader
    drops exterior doors); ``door_depths`` [m] overrides the half-depth of each cut (default
    ``half_thickness + resolution``), for doors drawn beside their wall. A cut frees only
    floor and wall cells. Objects are assigned ids 1..N in order.
    """
    res = float(resolution)
    org = (float(origin[0]), float(origin[1]))
    if room_labels is None:
        labels = np.zeros(shape, dtype=np.int32)
        for k, poly in enumerate(room_polygons or ()):
            labels[_polygon_mask(shape, res, org, poly)] = k + 1
    else:
        labels = np.asarray(room_labels, dtype=np.int32).copy()
    floor = labels > 0 if inside is None else inside.copy()
    half = _wall_half(wall_thickness, res)
    wall = _band_mask(shape, res, org, np.asarray(walls).reshape(-1, 2, 2), half)
    cut = np.zeros(shape, dtype=bool)
    door_arr = np.asarray(doors, dtype=np.float64).reshape(-1, 2, 2)
    depths = [half + res] * len(door_arr) if door_depths is None else list(door_depths)
    if len(depths) != len(door_arr):
        raise ValueError(f"door_depths must have one entry per door ({len(door_arr)}), got {len(depths)}")
    for seg, depth in zip(door_arr, depths):
        d = seg[1] - seg[0]
        length = float(np.hypot(*d))
        if length == 0.0:
            continue
        _rect_mask_into(
            cut, res, org, 0.5 * (seg[0] + seg[1]), d / length, 0.5 * length, max(depth, half + res)
        )
    cut &= floor | wall
    wall &= ~cut
    occ = np.where(floor | cut, FREE, OCCUPIED).astype(np.int8)
    occ[wall] = OCCUPIED
    labels[wall | ~(floor | cut)] = 0
    grid = OccupancyGrid(data=occ, resolution=res, origin=(org[0], org[1], 0.0))

    raw = list(objects)
    # Roots: an object's parent is the floor object it stands on, through any chain.
    root = list(range(len(raw)))
    for i in range(len(raw)):
        j = i
        seen = 0
        while raw[j].parent >= 0 and seen <= len(raw):
            j = raw[j].parent
            seen += 1
        root[i] = j
    prelim = [
        WorldObject(
            id=i + 1,
            cls=r.cls,
            xy=np.array(r.xy, dtype=np.float64),
            size=np.array(r.size, dtype=np.float64),
            yaw=r.yaw,
            room_id=0,
            height=max(0.0, r.height),
            obstacle=r.obstacle and r.parent < 0,
            parent=root[i] + 1 if root[i] != i else 0,
        )
        for i, r in enumerate(raw)
    ]
    data = occ
    covered = np.zeros(shape, dtype=np.int32)  # id of the obstacle whose footprint covers a cell
    for o in prelim:
        if o.obstacle:
            rr, cc = footprint_cells(grid, o)
            data[rr, cc] = OCCUPIED
            covered[rr, cc] = o.id
    grid = OccupancyGrid(data=data, resolution=res, origin=(org[0], org[1], 0.0))

    # Rooms of the objects: the loader's room, else the label under it, else the nearest.
    rc_all = grid.world_to_cell(np.array([o.xy for o in prelim]).reshape(-1, 2))
    inside_grid = grid.cell_inside(rc_all)
    if not np.all(inside_grid):
        bad = [prelim[i].cls for i in np.flatnonzero(~inside_grid)[:5]]
        raise ValueError(f"objects {bad} of world {name!r} lie off the grid")
    room_of = np.zeros(len(prelim), dtype=np.int64)
    if len(prelim) and labels.any():
        from semsearch.mapping.rooms import room_at

        room_of[:] = room_at(labels, rc_all)
    for i, ro in enumerate(raw):
        if ro.room >= 0:
            room_of[i] = ro.room
    # Children take their root's room.
    for i, o in enumerate(prelim):
        if o.parent:
            room_of[i] = room_of[o.parent - 1]

    # Where objects may lie: free cells, and furniture footprints (an object on or above it).
    free = data == FREE
    standable = free | (covered > 0)
    per_room_index: dict[int, tuple[NDArray[np.intp], NDArray[np.intp]]] = {}
    final: list[WorldObject] = []
    for i, o in enumerate(prelim):
        r, c = int(rc_all[i, 0]), int(rc_all[i, 1])
        xy = o.xy
        parent = o.parent
        if not free[r, c] and not _on_footprint(o, prelim, grid, xy):
            if not covered[r, c]:
                # In a wall band (a painting): to the nearest free or furniture cell of its room.
                target = int(room_of[i])
                if target not in per_room_index:
                    mine = standable & (labels == target)
                    allowed = mine if target > 0 and mine.any() else standable
                    _, idx = ndi.distance_transform_edt(~allowed, return_indices=True)
                    per_room_index[target] = (idx[0], idx[1])
                ir, ic = per_room_index[target]
                r, c = int(ir[r, c]), int(ic[r, c])
                xy = grid.cell_to_world(np.array([[r, c]], dtype=np.intp))[0]
            if not free[r, c] and covered[r, c] and not o.obstacle:
                # On or above another object's footprint (a painting over a sofa): it is seen
                # where that object is seen, so that object becomes its parent.
                parent = int(covered[r, c])
        final.append(replace(o, xy=xy, room_id=int(room_of[i]), parent=parent))
    types = {int(k): v for k, v in room_types.items() if (labels == int(k)).any()}
    present = set(np.unique(labels).tolist()) - {0}
    for k in present:
        if k not in types:
            types[k] = room_types[k]
    return World(
        occupancy=grid,
        rooms=labels,
        room_types=types,
        objects=tuple(final),
        doors=door_arr,
        name=name,
        episodes=tuple(episodes),
    )


def _in_rect(obj: WorldObject, xy: ArrayLike, pad: float) -> bool:
    d = np.asarray(xy, dtype=np.float64) - obj.xy
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    u = c * d[0] + s * d[1]
    v = -s * d[0] + c * d[1]
    return abs(u) <= 0.5 * obj.size[0] + pad and abs(v) <= 0.5 * obj.size[1] + pad


def _on_footprint(o: WorldObject, objs: Sequence[WorldObject], grid: OccupancyGrid, xy: ArrayLike) -> bool:
    """Whether ``xy``'s cell is covered by ``o``'s own footprint or its parent's."""
    pad = grid.resolution
    if o.obstacle and _in_rect(o, xy, pad):
        return True
    if o.parent:
        p = objs[o.parent - 1]
        if p.obstacle and _in_rect(p, xy, pad):
            return True
    return False


def grid_geometry(
    lo: ArrayLike,
    hi: ArrayLike,
    resolution: float,
    margin: float = 0.25,
    *,
    max_cells: int | None = None,
    max_extent: float | None = None,
    what: str = "world",
) -> tuple[tuple[float, float], tuple[int, int]]:
    """Origin (x, y) [m] and shape (H, W) of a grid covering the box [lo, hi] with a margin.

    The origin is snapped to a multiple of the resolution, so that round coordinates
    fall on cell boundaries.

    Raises
    ------
    ValueError
        Naming ``what`` and the limit, when the box is not finite, a side is longer than
        ``max_extent`` [m] (default :data:`MAX_WORLD_EXTENT`) or the grid would have more
        than ``max_cells`` cells (default :data:`MAX_WORLD_CELLS`).
    """
    res = check_positive("resolution", resolution, "m")
    cells_limit = MAX_WORLD_CELLS if max_cells is None else max_cells
    if isinstance(cells_limit, bool) or not isinstance(cells_limit, (int, np.integer)) or cells_limit < 1:
        raise ValueError(f"max_cells must be an int >= 1, got {bounded_repr(cells_limit)}")
    extent_limit = check_positive("max_extent", MAX_WORLD_EXTENT if max_extent is None else max_extent, "m")
    with np.errstate(over="ignore", invalid="ignore"):
        lo_a = np.asarray(lo, dtype=np.float64) - margin
        hi_a = np.asarray(hi, dtype=np.float64) + margin
        span = hi_a - lo_a
    if not (np.all(np.isfinite(lo_a)) and np.all(np.isfinite(hi_a)) and np.all(np.isfinite(span))):
        raise ValueError(
            f"{what} spans [{lo_a.tolist()}, {hi_a.tolist()}] [m], which is not finite "
            "(coordinates too large)"
        )
    if float(span.max()) > extent_limit:
        raise ValueError(
            f"{what} spans {span[0]:.4g} x {span[1]:.4g} m, more than max_extent={extent_limit!r} m; "
            "pass max_extent= to load it (default semsearch.sim.world.MAX_WORLD_EXTENT)"
        )
    with np.errstate(over="ignore"):
        est = np.abs(np.concatenate([lo_a, hi_a, span])) / res
    if not np.all(est < 2.0**52):
        raise ValueError(
            f"{what} spans [{lo_a.tolist()}, {hi_a.tolist()}] [m]: too far from the origin, or too "
            f"many cells, for resolution={resolution!r} m"
        )
    ox = math.floor(lo_a[0] / res) * res
    oy = math.floor(lo_a[1] / res) * res
    w = math.ceil((hi_a[0] - ox) / res)
    h = math.ceil((hi_a[1] - oy) / res)
    if h * w > cells_limit:
        raise ValueError(
            f"resolution={resolution!r} m gives {what} a grid of {h} x {w} = {h * w:.3g} cells for "
            f"{span[0]:.1f} x {span[1]:.1f} m, more than max_cells={int(cells_limit)}; pass max_cells= "
            "(or a coarser resolution) to load it (default semsearch.sim.world.MAX_WORLD_CELLS)"
        )
    return (ox, oy), (h, w)
