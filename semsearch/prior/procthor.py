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
    "annotation_frequencies",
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
