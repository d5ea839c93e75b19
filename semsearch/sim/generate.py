"""A procedural house generator: typed rooms off a hallway, furnished by ProcTHOR's annotations.

Layout. A straight hallway runs along +x; the rooms line up on its two sides (north and
south, in a random order), each a rectangle of a size drawn per type, each with one door
onto the hallway (0.9 m wide, 1.1 m for the living room), so every room is reachable from
every other through the hallway. With ``n_rooms == 1`` there is no hallway. The default
types are LivingRoom, Kitchen, Bedroom, Bathroom (in that order, cut to ``n_rooms``); more
rooms are Bedrooms and Bathrooms.

Objects. The shipped table (reduced from ProcTHOR's ``placement-annotations.json``,
``receptacles.json``, ``asset-database.json`` and 24 houses; see
``semsearch/sim/data/NOTICE``) says which object types belong in which room type (0 not
placed, 1 may be, 2 typically) and where (floor, wall, on a receptacle). A type is placed in
a room with probability 0.85 (annotation 2), 0.35 (annotation 1), or 0.5 if the annotation
is 0 but the houses hold it there at least 3 times (televisions, sinks, paintings), all
times ``density``. Floor types stand against a wall, outside the door zones, as obstacles
(footprint = the type's median asset size); wall types hang on a wall at 1.2-1.6 m; small
types (and types the houses mostly hold on others or hang on walls, such as televisions)
stand on a receptacle of the room with ProcTHOR's frequency of that pair. Classes in
``ensure`` (default ``("Television",)``) appear at least once in the first room of the type
that holds them most (by annotation, then by the houses' counts: a television goes to the
living room), on their usual receptacle (a television on a TV stand), which is placed if
missing.

Validity: if the furniture leaves a room without navigable space or an object out of reach
(no navigable cell within 1 m) for a robot of ``robot_radius``, the largest obstacles of
that room are removed (never an ``ensure`` object's receptacle) until it does not.

Everything random comes from ``rng``: the same Generator state gives the same house.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from semsearch._validation import _short, check_finite_scalar, check_positive, check_rng
from semsearch.sim.procthor import _table
from semsearch.sim.world import World, _RawObject, assemble_world, grid_geometry

__all__ = ["DEFAULT_ROOM_TYPES", "generate_house"]

#: Room types of a generated house, in order, for ``n_rooms`` up to 4.
DEFAULT_ROOM_TYPES = ("LivingRoom", "Kitchen", "Bedroom", "Bathroom")

# Width along the hallway and depth [m] ranges per room type.
_SIZES = {
    "LivingRoom": ((4.0, 5.5), (3.8, 5.0)),
    "Kitchen": ((3.0, 4.0), (3.2, 4.5)),
    "Bedroom": ((3.0, 4.2), (3.2, 4.5)),
    "Bathroom": ((2.2, 2.8), (2.4, 3.2)),
}
_OTHER_SIZE = ((2.5, 3.5), (3.0, 4.0))
_CLEAR = 0.05  # gap kept between furniture [m]


def _p_place(entry: dict[str, Any], room_type: str) -> float:
    a = int(entry["rooms"].get(room_type, 0))
    if a >= 2:
        return 0.85
    if a == 1:
        return 0.35
    if int(entry["observed"].get(room_type, 0)) >= 3:
        return 0.5
    return 0.0


class _Room:
    __slots__ = ("box", "door_zones", "hall_side", "index", "placed", "type")

    def __init__(self, index: int, rtype: str, box: tuple[float, float, float, float], hall_side: int):
        self.index = index
        self.type = rtype
        self.box = box  # x0, y0, x1, y1 [m], wall lines
        self.hall_side = hall_side  # +1: hallway above (y1), -1: below (y0), 0: none
        self.door_zones: list[tuple[float, float, float, float]] = []
        self.placed: list[int] = []  # indices into the raw object list


def _overlaps(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _against_wall(
    rng: np.random.Generator,
    room: _Room,
    size: tuple[float, float],
    taken: list[tuple[float, float, float, float]],
    inset: float,
    tries: int = 12,
) -> tuple[float, float, float, tuple[float, float, float, float]] | None:
    """A spot against a wall for a footprint of ``size`` (along, depth): (x, y, yaw, aabb)."""
    x0, y0, x1, y1 = room.box
    x0, y0, x1, y1 = x0 + inset, y0 + inset, x1 - inset, y1 - inset
    along, depth = size
    for _ in range(tries):
        side = int(rng.integers(4))  # 0 south, 1 east, 2 north, 3 west wall
        if side in (0, 2):
            span, other = x1 - x0, y1 - y0
        else:
            span, other = y1 - y0, x1 - x0
        if along > span or depth > other - 0.9:
            continue
        t = float(rng.uniform(0.0, span - along)) + 0.5 * along
        if side == 0:
            cx, cy, yaw = x0 + t, y0 + 0.5 * depth, math.pi / 2
            box = (cx - 0.5 * along, y0, cx + 0.5 * along, y0 + depth)
        elif side == 2:
            cx, cy, yaw = x0 + t, y1 - 0.5 * depth, -math.pi / 2
            box = (cx - 0.5 * along, y1 - depth, cx + 0.5 * along, y1)
        elif side == 1:
            cx, cy, yaw = x1 - 0.5 * depth, y0 + t, math.pi
            box = (x1 - depth, cy - 0.5 * along, x1, cy + 0.5 * along)
        else:
            cx, cy, yaw = x0 + 0.5 * depth, y0 + t, 0.0
            box = (x0, cy - 0.5 * along, x0 + depth, cy + 0.5 * along)
        grown = (box[0] - _CLEAR, box[1] - _CLEAR, box[2] + _CLEAR, box[3] + _CLEAR)
        if any(_overlaps(grown, z) for z in room.door_zones) or any(_overlaps(grown, b) for b in taken):
            continue
        # The asset's x is along the wall, its z (our own y) the depth; its front faces the
        # room: own y axis points away from the wall, so yaw is that direction minus 90 deg.
        return cx, cy, yaw - math.pi / 2, box
    return None


def generate_house(
    rng: Any = None,
    *,
    n_rooms: int = 4,
    room_types: Sequence[str] | None = None,
    ensure: Sequence[str] = ("Television",),
    density: float = 1.0,
    resolution: float = 0.05,
    wall_thickness: float = 0.1,
    robot_radius: float = 0.18,
    name: str | None = None,
) -> World:
    """Generate a furnished house (module docstring), seeded by ``rng``.

    Parameters
    ----------
    rng : numpy.random.Generator or int or None
        Source of randomness; the same Generator state gives the same house.
    n_rooms : int
        Number of rooms besides the hallway, >= 1.
    room_types : sequence of str, optional
        Their types (length ``n_rooms``); default :data:`DEFAULT_ROOM_TYPES`, then
        Bedrooms and Bathrooms drawn at random.
    ensure : sequence of str
        Object classes that must appear at least once.
    density : float
        Factor on the placement probabilities, >= 0 (0: only the ``ensure`` objects).
    resolution : float
        Cell side [m], > 0.
    wall_thickness : float
        Wall band width [m], > 0.
    robot_radius : float
        Radius [m] of the robot the house must admit, > 0.
    name : str, optional
        Default ``"generated_house"``.

    Returns
    -------
    World
        Rooms labelled in the order hallway (when there is one), then the rooms.

    Raises
    ------
    ValueError
        On bad parameters, or an ``ensure`` class the table does not know.

    Examples
    --------
    >>> w = generate_house(7)
    >>> sorted(w.room_types.values())
    ['Bathroom', 'Bedroom', 'Hallway', 'Kitchen', 'LivingRoom']
    >>> [o.room_id for o in w.objects_of_class("Television")][:1] == [
    ...     k for k, v in w.room_types.items() if v == "LivingRoom"]
    True
    >>> w2 = generate_house(7)
    >>> bool((w2.occupancy.data == w.occupancy.data).all())
    True
    """
    gen = check_rng(rng)
    if isinstance(n_rooms, bool) or not isinstance(n_rooms, (int, np.integer)) or n_rooms < 1:
        raise ValueError(f"n_rooms must be an int >= 1, got {_short(n_rooms)}")
    n = int(n_rooms)
    dens = check_finite_scalar("density", density)
    if dens < 0:
        raise ValueError(f"density must be >= 0, got {dens!r}")
    res = check_positive("resolution", resolution, "m")
    check_positive("wall_thickness", wall_thickness, "m")
    radius = check_positive("robot_radius", robot_radius, "m")
    table = _table()["types"]
    receptacles: dict[str, dict[str, float]] = _table()["receptacles"]
    if isinstance(ensure, str):
        raise TypeError(f"ensure must be a sequence of class names, got the string {ensure!r}")
    for c in ensure:
        if c not in table or table[c]["size"] is None:
            raise ValueError(f"ensure names the class {c!r}, which the ProcTHOR table does not know")
    if room_types is None:
        types = list(DEFAULT_ROOM_TYPES[:n])
        while len(types) < n:
            types.append(str(gen.choice(["Bedroom", "Bathroom"])))
    else:
        types = [str(t) for t in room_types]
        if len(types) != n or not all(types):
            raise ValueError(f"room_types must list n_rooms={n} non-empty names, got {_short(room_types)}")

    # -- layout ----------------------------------------------------------------------------
    order = gen.permutation(n)
    hall_w = float(gen.uniform(1.2, 1.6)) if n > 1 else 0.0
    rows: dict[int, list[int]] = {1: [], -1: []}
    for k, i in enumerate(order):
        rows[1 if k % 2 == 0 else -1].append(int(i))
    depth = {s: float(gen.uniform(0.0, 1.0)) for s in (1, -1)}
    rooms: list[_Room | None] = [None] * n
    lengths = {}
    for side, members in rows.items():
        x = 0.0
        for i in members:
            (wa, wb), (da, db) = _SIZES.get(types[i], _OTHER_SIZE)
            w = float(gen.uniform(wa, wb))
            d = da + depth[side] * (db - da)
            if n == 1:
                box = (0.0, 0.0, w, d)
            elif side == 1:
                box = (x, hall_w, x + w, hall_w + d)
            else:
                box = (x, -d, x + w, 0.0)
            rooms[i] = _Room(i, types[i], box, -side if n > 1 else 0)
            x += w
        lengths[side] = x
    room_list = [r for r in rooms if r is not None]
    half = max(0.5 * wall_thickness, 0.75 * res)
    polygons = []
    rtypes: dict[int, str] = {}
    walls = []
    doors = []
    if n > 1:
        hall_len = max(lengths.values())
        hall = (0.0, 0.0, hall_len, hall_w)
        polygons.append(hall)
        rtypes[1] = "Hallway"
    for r in room_list:
        polygons.append(r.box)
        rtypes[len(polygons)] = r.type
    for x0, y0, x1, y1 in polygons:
        walls += [[(x0, y0), (x1, y0)], [(x1, y0), (x1, y1)], [(x1, y1), (x0, y1)], [(x0, y1), (x0, y0)]]
    for r in room_list:
        if r.hall_side == 0:
            continue
        x0, y0, x1, y1 = r.box
        width = 1.1 if r.type == "LivingRoom" else 0.9
        width = min(width, x1 - x0 - 0.6)
        a = float(gen.uniform(x0 + 0.3, x1 - 0.3 - width))
        y = y0 if r.hall_side == -1 else y1
        doors.append([(a, y), (a + width, y)])
        # Keep 0.9 m in front of the door free on both sides.
        r.door_zones.append((a - 0.15, y - 0.9, a + width + 0.15, y + 0.9))

    # -- objects ---------------------------------------------------------------------------
    raw: list[_RawObject] = []
    boxes: dict[int, tuple[float, float, float, float]] = {}
    inset = half + 0.02
    protected: set[int] = set()

    def size_of(cls: str) -> tuple[float, float, float]:
        s = table[cls]["size"]
        return float(s[0]), float(s[1]), float(s[2])

    def place_floor(room: _Room, cls: str, tries: int = 12) -> int | None:
        sx, _sy, sz = size_of(cls)
        taken = [boxes[j] for j in room.placed if j in boxes]
        spot = _against_wall(gen, room, (sx, sz), taken, inset, tries)
        if spot is None:
            return None
        cx, cy, yaw, box = spot
        raw.append(_RawObject(cls=cls, xy=(cx, cy), size=(sx, sz), yaw=yaw, height=0.0, obstacle=True))
        k = len(raw) - 1
        boxes[k] = box
        room.placed.append(k)
        return k

    def place_on(room: _Room, parent: int, cls: str) -> int:
        p = raw[parent]
        sx, _sy, sz = size_of(cls)
        u = float(gen.uniform(-0.35, 0.35)) * p.size[0]
        v = float(gen.uniform(-0.35, 0.35)) * p.size[1]
        c, s = math.cos(p.yaw), math.sin(p.yaw)
        xy = (p.xy[0] + c * u - s * v, p.xy[1] + s * u + c * v)
        height = size_of(raw[parent].cls)[1]
        raw.append(_RawObject(cls=cls, xy=xy, size=(sx, sz), yaw=p.yaw, height=height, parent=parent))
        room.placed.append(len(raw) - 1)
        return len(raw) - 1

    def place_wall(room: _Room, cls: str) -> None:
        x0, y0, x1, y1 = room.box
        side = int(gen.integers(4))
        off = half + 0.03
        if side in (0, 2):
            x = float(gen.uniform(x0 + 0.3, x1 - 0.3))
            y = y0 + off if side == 0 else y1 - off
            yaw = 0.0 if side == 0 else math.pi
        else:
            y = float(gen.uniform(y0 + 0.3, y1 - 0.3))
            x = x1 - off if side == 1 else x0 + off
            yaw = math.pi / 2 if side == 1 else -math.pi / 2
        sx, _sy, sz = size_of(cls)
        raw.append(
            _RawObject(cls=cls, xy=(x, y), size=(sx, sz), yaw=yaw, height=float(gen.uniform(1.2, 1.6)))
        )
        room.placed.append(len(raw) - 1)

    # Largest footprints first, so that beds and sofas find a wall before the stools do.
    def mostly_on_others(e: dict[str, Any]) -> bool:
        # Held by others, or hung on walls when standing alone (televisions, paintings).
        return sum(e["on"].values()) + e["hung"] >= 0.5 * max(sum(e["observed"].values()), 1)

    floor_types = sorted(
        (c for c, e in table.items() if e["size"] is not None and e["onFloor"] and not mostly_on_others(e)),
        key=lambda c: (-table[c]["size"][0] * table[c]["size"][2], c),
    )
    for room in room_list:
        for cls in floor_types:
            entry = table[cls]
            p = _p_place(entry, room.type) * dens
            count = 2 if entry["multiplePerRoom"] and cls in ("Chair", "Stool") else 1
            for _ in range(count):
                if p > 0 and gen.random() < p:
                    place_floor(room, cls)
        for cls, entry in table.items():
            if entry["size"] is None or not entry["onWall"]:
                continue
            p = _p_place(entry, room.type) * dens
            if p > 0 and gen.random() < p:
                place_wall(room, cls)
        for k in list(room.placed):
            if raw[k].parent >= 0:
                continue
            rec = dict(receptacles.get(raw[k].cls, {}))
            held = max(sum(table.get(raw[k].cls, {}).get("observed", {}).values()), 1)
            for cls, e in table.items():
                n_on = int(e["on"].get(raw[k].cls, 0))
                if n_on and cls not in rec:
                    rec[cls] = min(0.5, n_on / held)
            for cls, q in sorted(rec.items()):
                entry = table.get(cls)
                if entry is None or entry["size"] is None:
                    continue
                fits = (
                    int(entry["rooms"].get(room.type, 0)) >= 1 or int(entry["observed"].get(room.type, 0)) > 0
                )
                if fits and gen.random() < min(1.0, q * dens):
                    place_on(room, k, cls)

    for cls in ensure:
        entry = table[cls]
        score = {
            r.type: (int(entry["rooms"].get(r.type, 0)), int(entry["observed"].get(r.type, 0)))
            for r in room_list
        }
        room = max(room_list, key=lambda r: (score[r.type], -r.index))
        if any(raw[k].cls == cls for k in room.placed):
            continue
        below = sorted(entry["on"].items(), key=lambda kv: (-kv[1], kv[0]))
        done = False
        for parent_cls, _ in below:
            if parent_cls not in table or table[parent_cls]["size"] is None:
                continue
            parent = next((k for k in room.placed if raw[k].cls == parent_cls and raw[k].parent < 0), None)
            if parent is None:
                parent = place_floor(room, parent_cls, tries=64)
            if parent is not None:
                protected.add(parent)
                protected.add(place_on(room, parent, cls))
                done = True
                break
        if not done:
            spot = place_floor(room, cls, tries=64) if entry["onFloor"] else None
            if spot is None:
                place_wall(room, cls)
                spot = len(raw) - 1
            protected.add(spot)

    # -- assemble and repair ----------------------------------------------------------------
    lo = np.min(np.array(polygons)[:, :2], axis=0)
    hi = np.max(np.array(polygons)[:, 2:], axis=0)
    origin, shape = grid_geometry(lo, hi, res, margin=0.25)
    rect_polys = [np.array([(a, b), (c, b), (c, d), (a, d)]) for a, b, c, d in polygons]
    label_of = {r.index: (2 if n > 1 else 1) + i for i, r in enumerate(room_list)}
    for _ in range(len(raw) + 1):
        for i, ro in enumerate(raw):
            owner = next(rm for rm in room_list if i in rm.placed)
            ro.room = label_of[owner.index]
        world = assemble_world(
            name=name or "generated_house",
            resolution=res,
            origin=origin,
            shape=shape,
            room_polygons=rect_polys,
            room_types=rtypes,
            walls=np.array(walls),
            wall_thickness=wall_thickness,
            doors=np.array(doors).reshape(-1, 2, 2),
            objects=raw,
        )
        culprit = _first_problem(world, radius, label_of, room_list, raw, protected)
        if culprit is None:
            return world
        # Drop the obstacle and whatever stands on it.
        drop = {culprit} | {i for i, r in enumerate(raw) if r.parent == culprit}
        keep = [i for i in range(len(raw)) if i not in drop]
        remap = {old: new for new, old in enumerate(keep)}
        raw = [raw[i] for i in keep]
        for ro in raw:
            ro.parent = remap.get(ro.parent, -1) if ro.parent >= 0 else -1
        for rm in room_list:
            rm.placed = [remap[i] for i in rm.placed if i in remap]
        boxes = {remap[i]: b for i, b in boxes.items() if i in remap}
        protected = {remap[i] for i in protected if i in remap}
    raise RuntimeError("generate_house could not repair the furniture layout")  # pragma: no cover


def _first_problem(
    world: World,
    radius: float,
    label_of: dict[int, int],
    room_list: list[_Room],
    raw: list[_RawObject],
    protected: set[int],
) -> int | None:
    """Index of an obstacle to remove, or None if every room and object is reachable."""
    nav = world.navigable_mask(radius)
    grid = world.occupancy
    reach_cells = math.ceil(1.0 / grid.resolution)
    bad_rooms = []
    for rm in room_list:
        if not (nav & (world.rooms == label_of[rm.index])).any():
            bad_rooms.append(rm)
    if not bad_rooms:
        from scipy import ndimage as ndi

        far = ndi.distance_transform_edt(~nav) if nav.any() else None
        for i, o in enumerate(world.objects):
            r, c = grid.world_to_cell(o.xy)[0]
            if far is None or far[r, c] > reach_cells:
                owner = next(rm for rm in room_list if i in rm.placed)
                bad_rooms.append(owner)
                break
    if not bad_rooms:
        return None
    rm = bad_rooms[0]
    candidates = [i for i in rm.placed if raw[i].obstacle and i not in protected]
    if not candidates:
        candidates = [i for i in rm.placed if raw[i].obstacle]
    if not candidates:
        # Nothing to remove in that room: remove the largest obstacle anywhere.
        candidates = [i for i, r in enumerate(raw) if r.obstacle]
        if not candidates:
            raise RuntimeError(f"generated house has an unreachable room {rm.type!r} without furniture")
    return max(candidates, key=lambda i: (raw[i].size[0] * raw[i].size[1], -i))
