"""Worlds from real building maps: an occupancy image plus a ground-truth room image.

Built for the room-segmentation maps of Bormann et al. (ICRA 2016; the ``ipa_room_maps`` of
the shared test data: offices, labs, a university building), but any pair of images of the
same size works: ``map_image`` is a map_server-style image (white free, black occupied, grey
unknown), ``rooms_image`` has the rooms as white regions separated by black lines.

:func:`room_map_world` labels the white regions (4-connected, so a one-pixel line separates
two rooms), drops regions under ``min_room_area`` and gives the free cells on the separating
lines (door openings) the label of the nearest room. :func:`office_room_types` types the
rooms of an office floor; objects come from a caller's ``furnish(room_type, rng)`` (the
simulator cannot see the knowledge base: :mod:`semsearch.eval.devsuite` passes one that samples
the shipped knowledge base's per-room-type networks).

Room types of an office floor (decided here; the knowledge base knows the four household
room types Bathroom, Bedroom, Kitchen and LivingRoom only):

- **Hallway**: corridors, i.e. rooms whose ellipse axes (``skimage.measure.regionprops``)
  have a ratio >= 4, or whose convex-hull fill (solidity) is < 0.5 and area > 30 m^2;
- **Storage**: rooms under 3 m^2 (closets, shafts), left empty;
- **Bathroom**: restrooms, one per ten rooms (at least one), drawn among the rooms of
  3-12 m^2 (the smallest rooms when none is that size);
- **Kitchen**: a kitchenette, one per fifteen rooms (at least one), drawn among the rooms
  of 6-30 m^2 left (any room left when none is);
- **LivingRoom**: every other room (offices, labs, meeting rooms: desks and tables,
  chairs, screens, plants, which the living-room network holds; the bedroom network
  would add beds).

Objects stand on free cells of their room within 0.3 m of a wall or piece of furniture,
with a cell where the robot can stand (``World.navigable_mask``) within 1 m; they are no
obstacles (the furniture is already in the map) and have the default 0.3 m footprint.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage as ndi

from semsearch._validation import _short, check_positive, check_rng
from semsearch.mapping.grid import FREE
from semsearch.mapping.io import load_image_map
from semsearch.sim.world import World, WorldObject

__all__ = ["office_room_types", "read_room_image", "room_map_world"]

#: Signature of a furnisher: (room type, rng) -> class names to place in one room.
Furnisher = Callable[[str, np.random.Generator], Sequence[str]]
#: Signature of a room typer: (labels, resolution [m], rng) -> label -> type.
RoomTyper = Callable[[NDArray[np.int32], float, np.random.Generator], Mapping[int, str]]

_NEAR_WALL = 0.3  # [m] an object stands this close to a non-free cell
_REACH = 1.0  # [m] a navigable cell lies this close to an object


def read_room_image(path: str | os.PathLike[str], shape: tuple[int, int] | None = None) -> NDArray[np.int32]:
    """(H, W) int32 room labels of a ground-truth segmentation image (grid convention: row 0
    at the bottom): white regions (grey level > 200 of every colour channel), labelled
    4-connected from 1; 0 elsewhere. ``shape``: the map's, checked."""
    from PIL import Image

    p = Path(path)
    try:
        with Image.open(p) as im:
            rgb = np.asarray(im.convert("RGB"), dtype=np.uint8)
    except OSError as exc:
        raise OSError(f"rooms_image {str(path)!r} cannot be read: {exc}") from exc
    white = np.all(rgb > 200, axis=2)
    white = np.flipud(white)
    if shape is not None and white.shape != tuple(shape):
        raise ValueError(
            f"rooms_image {str(path)!r} must have the map's shape {tuple(shape)}, got {white.shape}"
        )
    lab, _ = ndi.label(white)
    return lab.astype(np.int32)


def office_room_types(
    rooms: NDArray[np.int32], resolution: float, rng: Any = None
) -> dict[int, str]:
    """Types of the rooms of an office floor (module docstring), label -> type.

    Parameters
    ----------
    rooms : (H, W) int array
        Room labels, 0 = none.
    resolution : float
        [m/cell].
    rng : numpy.random.Generator or int or None
        Draws the restrooms and kitchenettes among their candidates.
    """
    from skimage.measure import regionprops

    res = check_positive("resolution", resolution, "m")
    gen = check_rng(rng)
    lab = np.asarray(rooms)
    if lab.ndim != 2 or not np.issubdtype(lab.dtype, np.integer):
        raise TypeError(f"rooms must be an (H, W) integer array, got {_short(rooms)}")
    types: dict[int, str] = {}
    area: dict[int, float] = {}
    for rp in regionprops(lab.astype(np.int32)):
        k = int(rp.label)
        a = float(rp.area) * res * res
        area[k] = a
        minor = max(float(rp.axis_minor_length), 1.0)
        ratio = float(rp.axis_major_length) / minor
        if ratio >= 4.0 or (float(rp.solidity) < 0.5 and a > 30.0):
            types[k] = "Hallway"
        elif a < 3.0:
            types[k] = "Storage"
    rest = sorted(k for k in area if k not in types)
    n = len(rest)

    def draw(cands: list[int], count: int) -> list[int]:
        count = min(count, len(cands))
        if count <= 0:
            return []
        picked = gen.choice(np.array(cands), size=count, replace=False)
        return sorted(int(v) for v in picked)

    if n:
        n_bath = max(1, round(n / 10))
        cands = [k for k in rest if 3.0 <= area[k] <= 12.0]
        if not cands:
            cands = sorted(rest, key=lambda k: (area[k], k))[:n_bath]
        for k in draw(cands, n_bath):
            types[k] = "Bathroom"
        left = [k for k in rest if k not in types]
        n_kitchen = max(1, n // 15)
        cands = [k for k in left if 6.0 <= area[k] <= 30.0] or left
        for k in draw(cands, n_kitchen):
            types[k] = "Kitchen"
        for k in rest:
            types.setdefault(k, "LivingRoom")
    return dict(sorted(types.items()))


def room_map_world(
    map_image: str | os.PathLike[str],
    rooms_image: str | os.PathLike[str],
    *,
    resolution: float = 0.05,
    furnish: Furnisher | None = None,
    room_types: Mapping[int, str] | RoomTyper | None = None,
    ensure: Mapping[str, str] | None = None,
    rng: Any = None,
    name: str | None = None,
    min_room_area: float = 0.5,
    robot_radius: float = 0.18,
) -> World:
    """A :class:`World` from an occupancy image and a ground-truth room image (module docstring).

    Parameters
    ----------
    map_image, rooms_image : path
        The map (thresholded as map_server does, alpha ignored) and the room image.
    resolution : float
        [m/pixel].
    furnish : callable, optional
        ``furnish(room_type, rng) -> class names`` for each room in label order; None: no
        objects.
    room_types : mapping or callable, optional
        Label -> type, or ``f(rooms, resolution, rng) -> mapping``; default
        :func:`office_room_types`.
    ensure : mapping class -> room type, optional
        Classes placed once in the first room of that type (by label) when ``furnish`` put
        none anywhere (e.g. ``{"Toilet": "Bathroom"}``).
    rng : numpy.random.Generator or int or None
        The room typing, the furnishing and the placements, in that order.
    name : str, optional
        Default: the map file's stem.
    min_room_area : float
        [m^2] regions smaller than this are no rooms.
    robot_radius : float
        [m] of the robot that must reach every object.
    """
    res = check_positive("resolution", resolution, "m")
    check_positive("min_room_area", min_room_area, "m^2")
    check_positive("robot_radius", robot_radius, "m")
    gen = check_rng(rng)
    grid = load_image_map(map_image, res, use_alpha=False)
    lab = read_room_image(rooms_image, grid.shape)
    free = grid.data == FREE
    lab[~free] = 0
    sizes = np.bincount(lab.ravel())
    small = np.flatnonzero(sizes * res * res < min_room_area)
    small = small[small > 0]
    if small.size:
        lab[np.isin(lab, small)] = 0
    lab = _relabel(lab)
    if lab.max() > 0:  # free cells of the separating lines take the nearest room's label
        dist, (ri, ci) = ndi.distance_transform_edt(lab == 0, return_indices=True)
        near = lab[ri, ci]
        fill = free & (lab == 0) & (dist * res <= 0.5)
        lab[fill] = near[fill]
    if room_types is None:
        types = office_room_types(lab, res, gen)
    elif callable(room_types):
        types = dict(room_types(lab, res, gen))
    else:
        types = dict(room_types)
    stem = Path(map_image).stem if name is None else name
    bare = World(
        occupancy=grid, rooms=lab, room_types=types, objects=(), doors=np.zeros((0, 2, 2)), name=stem
    )
    if furnish is None:
        return bare
    # Candidate cells: free, near a non-free cell, near a navigable cell.
    near_wall = ndi.distance_transform_edt(free) * res <= _NEAR_WALL + 1e-9
    nav = bare.navigable_mask(robot_radius)
    reach = ndi.distance_transform_edt(~nav) * res <= _REACH if nav.any() else np.zeros_like(nav)
    cand = free & near_wall & reach & (lab > 0)
    objects: list[WorldObject] = []
    per_room: dict[int, list[str]] = {}
    for k, rtype in types.items():
        per_room[k] = [str(c) for c in furnish(rtype, gen)]
    for cls, rtype in (ensure or {}).items():
        if any(cls in v for v in per_room.values()):
            continue
        for k in sorted(types):
            if types[k] == rtype and np.any(cand & (lab == k)):
                per_room[k].append(cls)
                break
    for k in sorted(per_room):
        cells = np.argwhere(cand & (lab == k))
        if cells.size == 0:
            continue
        for cls in per_room[k]:
            rc = cells[int(gen.integers(len(cells)))]
            xy = grid.cell_to_world(rc[None, :])[0]
            objects.append(WorldObject(id=len(objects) + 1, cls=cls, xy=xy, room_id=k))
    return World(
        occupancy=grid, rooms=lab, room_types=types, objects=tuple(objects), doors=np.zeros((0, 2, 2)),
        name=stem,
    )


def _relabel(lab: NDArray[np.int32]) -> NDArray[np.int32]:
    """Labels renumbered 1..K in order of first appearance in label order (0 stays 0)."""
    present = np.unique(lab)
    present = present[present > 0]
    lut = np.zeros(int(lab.max(initial=0)) + 1, dtype=np.int32)
    lut[present] = np.arange(1, present.size + 1, dtype=np.int32)
    return lut[lab]

