"""Rooms and their objects from ProcTHOR houses, and ProcTHOR's placement annotations.

Readers for the public ProcTHOR data (Apache-2.0) the default knowledge base is learned
from; nothing here is needed at run time. A house JSON has ``rooms[]`` with a ``roomType``
and a ``floorPolygon`` of ``(x, z)`` vertices [m], and ``objects[]`` with an ``assetId``,
a ``position`` and nested ``children`` (objects standing on others). An object's type is its
asset's ``objectType`` in ``asset-database.json``; its room is the room whose floor polygon
holds its ``(x, z)`` position (the nearest one if none does); children share their parent's
room.

``placement-annotations.json`` says, per object type, how it may be placed in each room
type: ``inKitchens``, ``inLivingRooms``, ``inBedrooms``, ``inBathrooms`` with values 0 (not
placed there), 1 (may be placed) and 2 (typically placed).

The vocabulary beyond ProcTHOR's object types (classes the houses do not hold as objects)
comes from three readers, each giving expected counts of rooms per room type for
:class:`~semsearch.prior.SemanticPrior`'s ``independent`` classes: the houses' doors and
windows (:func:`house_openings`), categories over ProcTHOR types (:func:`group_counts`) and
the annotation row of a ProcTHOR type (:func:`annotation_counts`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from semsearch._validation import _short

__all__ = [
    "ANNOTATION_KEYS",
    "ENTRANCE",
    "WINDOW",
    "annotation_counts",
    "annotation_frequencies",
    "group_counts",
    "house_openings",
    "house_rooms",
    "impute_annotated_classes",
    "read_asset_types",
    "read_houses",
    "read_placement_annotations",
]

#: Room type -> its column of ``placement-annotations.json``.
ANNOTATION_KEYS = {
    "Bathroom": "inBathrooms",
    "Bedroom": "inBedrooms",
    "Kitchen": "inKitchens",
    "LivingRoom": "inLivingRooms",
}


#: Class of the room a house's exterior door opens into (:func:`house_openings`).
ENTRANCE = "Entrance"
#: Class of a room with a window in one of its walls (:func:`house_openings`).
WINDOW = "Window"


def _load(source: Any, what: str) -> Any:
    if isinstance(source, (str, os.PathLike)):
        with open(source, encoding="utf-8") as fh:
            return json.load(fh)
    if isinstance(source, Mapping):
        return source
    raise TypeError(f"{what} must be a path or a parsed JSON mapping, got {_short(source)}")


def read_asset_types(asset_database: str | os.PathLike[str] | Mapping[str, Any]) -> dict[str, str]:
    """``assetId -> objectType`` from ProcTHOR's ``asset-database.json``."""
    db = _load(asset_database, "asset_database")
    out: dict[str, str] = {}
    for object_type, assets in db.items():
        for asset in assets:
            out[asset["assetId"]] = asset.get("objectType", object_type)
    return out


def _inside(x: float, z: float, polygon: Sequence[Mapping[str, float]]) -> bool:
    """Even-odd rule point-in-polygon test on ``(x, z)``."""
    hit = False
    n = len(polygon)
    for i in range(n):
        x0, z0 = polygon[i]["x"], polygon[i]["z"]
        x1, z1 = polygon[(i + 1) % n]["x"], polygon[(i + 1) % n]["z"]
        if (z0 > z) != (z1 > z) and x < x0 + (z - z0) * (x1 - x0) / (z1 - z0):
            hit = not hit
    return hit


def _distance(x: float, z: float, polygon: Sequence[Mapping[str, float]]) -> float:
    """Distance [m] from ``(x, z)`` to the polygon's boundary."""
    best = math.inf
    n = len(polygon)
    for i in range(n):
        x0, z0 = polygon[i]["x"], polygon[i]["z"]
        x1, z1 = polygon[(i + 1) % n]["x"], polygon[(i + 1) % n]["z"]
        dx, dz = x1 - x0, z1 - z0
        seg = dx * dx + dz * dz
        t = 0.0 if seg == 0.0 else min(1.0, max(0.0, ((x - x0) * dx + (z - z0) * dz) / seg))
        best = min(best, math.hypot(x - x0 - t * dx, z - z0 - t * dz))
    return best


def _object_types(
    obj: Mapping[str, Any], asset_types: Mapping[str, str], known: set[str]
) -> Iterable[str]:
    stack = [obj]
    while stack:
        o = stack.pop()
        t = asset_types.get(o.get("assetId", ""))
        if t is None:
            # Fall back on the id's prefix ("Television|3|1"), which ProcTHOR sets to the type.
            prefix = str(o.get("id", "")).split("|", 1)[0]
            if prefix in known:
                t = prefix
        if t is not None:
            yield t
        stack.extend(o.get("children") or [])


def house_rooms(
    house: str | os.PathLike[str] | Mapping[str, Any], asset_types: Mapping[str, str]
) -> list[tuple[str, frozenset[str]]]:
    """The rooms of one ProcTHOR house as ``(room_type, object types present)`` pairs.

    Parameters
    ----------
    house : path or mapping
        A ProcTHOR house JSON file, or its parsed content.
    asset_types : mapping str -> str
        ``assetId -> objectType`` (see :func:`read_asset_types`).

    Returns
    -------
    list of (str, frozenset of str)
        One pair per room, in the house's room order.

    Examples
    --------
    >>> house = {"rooms": [{"id": "room|1", "roomType": "Bathroom", "floorPolygon": [
    ...     {"x": 0, "z": 0}, {"x": 2, "z": 0}, {"x": 2, "z": 2}, {"x": 0, "z": 2}]}],
    ...     "objects": [{"assetId": "Toilet_1", "position": {"x": 1, "y": 0, "z": 1},
    ...                  "children": [{"assetId": "Toilet_Paper"}]}]}
    >>> [(rt, sorted(classes)) for rt, classes in
    ...  house_rooms(house, {"Toilet_1": "Toilet", "Toilet_Paper": "ToiletPaper"})]
    [('Bathroom', ['Toilet', 'ToiletPaper'])]
    """
    data = _load(house, "house")
    rooms = data.get("rooms") or []
    found: list[set[str]] = [set() for _ in rooms]
    if not rooms:
        return []
    known = set(asset_types.values())
    for obj in data.get("objects") or []:
        pos = obj.get("position") or {}
        x, z = float(pos.get("x", math.nan)), float(pos.get("z", math.nan))
        if not (math.isfinite(x) and math.isfinite(z)):
            continue
        hits = [i for i, r in enumerate(rooms) if _inside(x, z, r["floorPolygon"])]
        if hits:
            k = hits[0]
        else:
            k = min(range(len(rooms)), key=lambda i: _distance(x, z, rooms[i]["floorPolygon"]))
        found[k].update(_object_types(obj, asset_types, known))
    return [(str(r["roomType"]), frozenset(s)) for r, s in zip(rooms, found)]


def read_houses(
    houses_dir: str | os.PathLike[str], asset_types: Mapping[str, str]
) -> dict[str, list[tuple[str, frozenset[str]]]]:
    """``house file stem -> its rooms`` for every ``*.json`` of ``houses_dir``, sorted by name."""
    paths = sorted(Path(houses_dir).glob("*.json"))
    if not paths:
        raise ValueError(f"houses_dir must hold ProcTHOR house *.json files, got none in {houses_dir}")
    return {p.stem: house_rooms(p, asset_types) for p in paths}


def read_placement_annotations(
    source: str | os.PathLike[str] | Mapping[str, Any],
) -> dict[str, dict[str, int]]:
    """``room type -> {object type: annotation 0 / 1 / 2}``, structural types left out."""
    data = _load(source, "placement annotations")
    structure = data.get("isStructure", {})
    out: dict[str, dict[str, int]] = {}
    for room_type, key in ANNOTATION_KEYS.items():
        column = data[key]
        out[room_type] = {
            c: int(v) for c, v in sorted(column.items()) if v is not None and not structure.get(c)
        }
    return out


def annotation_frequencies(
    rooms: Sequence[tuple[str, Iterable[str]]], annotations: Mapping[str, Mapping[str, int]]
) -> dict[int, float]:
    """Calibrate annotation values on real rooms: ``value -> mean presence frequency``.

    For every room type of ``annotations`` that ``rooms`` holds and every class that occurs
    somewhere in ``rooms`` (so the generator does place it), take its frequency among that
    type's rooms; average these frequencies per annotation value.

    Examples
    --------
    >>> rooms = [("Bathroom", {"Toilet"}), ("Bathroom", {"Toilet", "Candle"})]
    >>> annotation_frequencies(rooms, {"Bathroom": {"Toilet": 2, "Candle": 1}})
    {1: 0.5, 2: 1.0}
    """
    seen = {c for _, classes in rooms for c in classes}
    sums: dict[int, list[float]] = {}
    for room_type, column in annotations.items():
        of_type = [set(classes) for rt, classes in rooms if rt == room_type]
        if not of_type:
            continue
        for c, value in column.items():
            if c in seen:
                freq = sum(c in r for r in of_type) / len(of_type)
                sums.setdefault(value, []).append(freq)
    return {v: sum(f) / len(f) for v, f in sorted(sums.items())}


def impute_annotated_classes(
    rooms: Sequence[tuple[str, Iterable[str]]],
    annotations: Mapping[str, Mapping[str, int]],
    frequencies: Mapping[int, float],
) -> tuple[list[tuple[str, dict[str, float]]], list[str]]:
    """Add the annotated classes that ``rooms`` never hold, as presence probabilities.

    A class that occurs in no room at all (ProcTHOR's generator never placed it: towels,
    shower curtains, light switches) says nothing about real rooms through its zero count.
    For such a class annotated ``a >= 1`` in a room type, every room of that type gets it
    with presence probability ``frequencies[a]`` (independent of the room's other
    classes); ``a = 0`` adds nothing. The other classes keep their observed presence (1).

    Returns
    -------
    rooms : list of (str, dict str -> float)
        Soft rooms for :meth:`~semsearch.prior.SemanticPrior.from_rooms`.
    imputed : list of str
        The classes added, sorted.

    Examples
    --------
    >>> rooms = [("Bathroom", {"Toilet"}), ("Kitchen", {"Fridge"})]
    >>> soft, added = impute_annotated_classes(
    ...     rooms, {"Bathroom": {"Towel": 2, "Toilet": 2}, "Kitchen": {"Towel": 0}}, {1: 0.3, 2: 0.4})
    >>> soft[0], soft[1], added
    (('Bathroom', {'Toilet': 1.0, 'Towel': 0.4}), ('Kitchen', {'Fridge': 1.0}), ['Towel'])
    """
    seen = {c for _, classes in rooms for c in classes}
    imputed: set[str] = set()
    out: list[tuple[str, dict[str, float]]] = []
    for room_type, classes in rooms:
        presence = {c: 1.0 for c in sorted(classes)}
        for c, value in (annotations.get(room_type) or {}).items():
            if value >= 1 and c not in seen:
                presence[c] = float(frequencies[value])
                imputed.add(c)
        out.append((room_type, presence))
    return out, sorted(imputed)


def house_openings(
    house: str | os.PathLike[str] | Mapping[str, Any],
) -> list[tuple[str, frozenset[str]]]:
    """The rooms of one ProcTHOR house with the openings of their walls, as classes.

    A room holds :data:`ENTRANCE` if one of the house's exterior doors (a door whose
    ``wall0`` or ``wall1`` is a ``wall|exterior|...`` wall) opens into it, and :data:`WINDOW`
    if one of the house's ``windows[]`` is in one of its walls. A door or window names its
    rooms in ``room0`` and ``room1`` (the same room for an exterior one).

    Returns
    -------
    list of (str, frozenset of str)
        One pair per room, in the house's room order (as :func:`house_rooms`).

    Examples
    --------
    >>> house = {"rooms": [{"id": "room|1", "roomType": "LivingRoom"},
    ...                    {"id": "room|2", "roomType": "Bathroom"}],
    ...          "doors": [{"room0": "room|1", "room1": "room|1", "wall0": "wall|1|0|0|1|0",
    ...                     "wall1": "wall|exterior|0|0|1|0"},
    ...                    {"room0": "room|1", "room1": "room|2", "wall0": "wall|1|1|0|1|1",
    ...                     "wall1": "wall|2|1|0|1|1"}],
    ...          "windows": [{"room0": "room|1", "room1": "room|1"}]}
    >>> [(rt, sorted(c)) for rt, c in house_openings(house)]
    [('LivingRoom', ['Entrance', 'Window']), ('Bathroom', [])]
    """
    data = _load(house, "house")
    rooms = data.get("rooms") or []
    index = {r.get("id"): i for i, r in enumerate(rooms)}
    found: list[set[str]] = [set() for _ in rooms]
    for door in data.get("doors") or []:
        walls = f"{door.get('wall0', '')} {door.get('wall1', '')}"
        if "wall|exterior|" not in walls:
            continue
        for key in ("room0", "room1"):
            k = index.get(door.get(key))
            if k is not None:
                found[k].add(ENTRANCE)
    for window in data.get("windows") or []:
        for key in ("room0", "room1"):
            k = index.get(window.get(key))
            if k is not None:
                found[k].add(WINDOW)
    return [(str(r["roomType"]), frozenset(s)) for r, s in zip(rooms, found)]


def group_counts(
    rooms: Sequence[tuple[str, Iterable[str] | Mapping[str, float]]],
    groups: Mapping[str, Iterable[str]],
) -> dict[str, dict[str, float]]:
    """Expected number of rooms of each type that hold some member of each group.

    Parameters
    ----------
    rooms : sequence of (str, set of str or mapping str -> float)
        Rooms with their classes, or their classes' presence probabilities (as the soft
        rooms of :func:`impute_annotated_classes`).
    groups : mapping str -> iterable of str
        Group name -> member classes. A room holds the group with probability
        ``1 - prod_m (1 - p_m)`` over its members (presences independent, as imputed).

    Returns
    -------
    dict str -> (dict str -> float)
        Group -> {room type: expected count}, for every room type of ``rooms``, sorted.

    Examples
    --------
    >>> rooms = [("Bedroom", {"Desk": 1.0}), ("Bedroom", {"Bed": 1.0}),
    ...          ("Kitchen", {"DiningTable": 1.0, "SideTable": 0.5})]
    >>> group_counts(rooms, {"Table": ["Desk", "DiningTable", "SideTable"]})
    {'Table': {'Bedroom': 1.0, 'Kitchen': 1.0}}
    """
    types = sorted({rt for rt, _ in rooms})
    out: dict[str, dict[str, float]] = {}
    for name, members in groups.items():
        member_list = sorted(set(members))
        counts = dict.fromkeys(types, 0.0)
        for room_type, classes in rooms:
            presence = classes if isinstance(classes, Mapping) else dict.fromkeys(classes, 1.0)
            absent = 1.0
            for m in member_list:
                absent *= 1.0 - float(presence.get(m, 0.0))
            counts[room_type] += 1.0 - absent
        out[name] = counts
    return out


def annotation_counts(
    rooms: Sequence[tuple[str, Any]],
    annotations: Mapping[str, Mapping[str, int]],
    frequencies: Mapping[int, float],
    like: Mapping[str, str],
) -> dict[str, dict[str, float]]:
    """Expected number of rooms of each type holding a class, from an annotation row.

    For a class ProcTHOR has no asset of, ``like[class]`` names the ProcTHOR type whose
    row of ``placement-annotations.json`` it takes. As for :func:`impute_annotated_classes`,
    a room of a type annotated ``a >= 1`` holds the class with probability
    ``frequencies[a]``, so the count is ``n_k * frequencies[a]`` for the ``n_k`` rooms of
    type k; ``a = 0`` and room types without annotations count 0.

    Returns
    -------
    dict str -> (dict str -> float)
        Class -> {room type: expected count}, for every room type of ``rooms``, sorted.

    Raises
    ------
    ValueError
        If a ``like`` type has no annotation.

    Examples
    --------
    >>> rooms = [("Bathroom", {"Toilet"}), ("Bathroom", set()), ("Kitchen", {"Fridge"})]
    >>> annotation_counts(rooms, {"Bathroom": {"ShowerCurtain": 2}, "Kitchen": {"ShowerCurtain": 0}},
    ...                   {1: 0.25, 2: 0.5}, {"Bathtub": "ShowerCurtain"})
    {'Bathtub': {'Bathroom': 1.0, 'Kitchen': 0.0}}
    """
    n_rooms: dict[str, int] = {}
    for room_type, _ in rooms:
        n_rooms[room_type] = n_rooms.get(room_type, 0) + 1
    known = {c for column in annotations.values() for c in column}
    out: dict[str, dict[str, float]] = {}
    for name, ref in like.items():
        if ref not in known:
            raise ValueError(
                f"like[{name!r}] must be an annotated ProcTHOR type, got {ref!r}"
            )
        counts = {}
        for room_type in sorted(n_rooms):
            value = (annotations.get(room_type) or {}).get(ref, 0)
            counts[room_type] = n_rooms[room_type] * float(frequencies[value]) if value >= 1 else 0.0
        out[name] = counts
    return out
