"""Room segmentation of partial occupancy grids, stable room IDs, and the room of a cell.

A room is free space enclosed by walls and entered through a door (Qian, Fu, Xiao, Sec. 4
of ``docs/METHOD.md``; the paper uses ipa_room_segmentation). Two of the methods of
Bormann, Jordan, Li, Hampp, Hägele, "Room Segmentation: Survey, Implementation, and
Analysis" (ICRA 2016) are implemented with scipy and scikit-image:

``"morphological"`` (default)
    Erode the free space step by step (one cell per step, with a disc: the Euclidean
    distance transform thresholded at the step). A connected piece of the eroded space
    whose area falls within ``[min_core_area, max_core_area]`` becomes the core (seed) of a
    room. ipa_room_segmentation takes it out at once (``split_cores=False``); by default
    the piece is eroded further and, if it breaks into two or more pieces of at least
    ``min_core_area`` each, those replace it (recursively). Without that, two small rooms
    whose joint core is below ``max_core_area`` (a flat's bathroom and hall) are one room.
    Pieces smaller than ``min_core_area`` vanish (they can only shrink).
``"distance"``
    Threshold the distance transform once, at the distance that gives the largest number of
    connected pieces with an area within ``[min_core_area, max_core_area]``; those pieces
    are the room cores.

In both, the cores are then grown back over the free space by a watershed on the negated
distance transform, constrained to free cells (4-connected), so rooms meet at the
narrowest places between them: the doors. A connected piece of free space that no core
reaches gets a room of its own when it covers at least ``min_room_area``; smaller pieces
stay 0. Unknown and occupied cells are always 0, and unknown space counts as a wall, so a
partial map is segmented as far as it is known.

Conventions: labels are ``(H, W) int32``, 0 = no room, rooms numbered ``1..n`` (as
``skimage.measure.label``); areas in [m²] and distances in [m] are converted to cells with
the grid resolution [m/cell].
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from semsearch._lazy import lazy_module
from semsearch._validation import _short, check_finite_scalar, check_positive, readonly

if TYPE_CHECKING:
    from scipy import ndimage as ndi
else:
    ndi = lazy_module("scipy.ndimage")

__all__ = [
    "ROOM_METHODS",
    "RoomTrack",
    "gt_labels_from_image",
    "room_at",
    "room_segmentation_scores",
    "segment_rooms",
    "track_rooms",
]

#: Methods of :func:`segment_rooms` and their default core-area bounds ``(min, max)`` [m²]:
#: ipa_room_segmentation's defaults (``room_area_factor_{lower,upper}_limit_*``).
ROOM_METHODS: dict[str, tuple[float, float]] = {
    "morphological": (0.8, 47.0),
    "distance": (0.35, 163.0),
}

_FREE, _OCCUPIED, _UNKNOWN = 0, 1, -1
_CONN4 = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=bool)  # ndi.generate_binary_structure(2, 1)
_CONN8 = np.ones((3, 3), dtype=bool)  # ndi.generate_binary_structure(2, 2)


# -- input checks ---------------------------------------------------------------------------


def _grid_data(grid: Any, resolution: Any) -> tuple[NDArray[np.int8], float]:
    """``(data, resolution)`` of an ``OccupancyGrid``-like object or a plain array."""
    if hasattr(grid, "data") and hasattr(grid, "resolution") and not isinstance(grid, np.ndarray):
        res = check_positive("grid.resolution", grid.resolution, "m")
        if resolution is not None:
            given = check_positive("resolution", resolution, "m")
            if not math.isclose(given, res, rel_tol=1e-9):
                raise ValueError(
                    f"resolution={given!r} [m] contradicts grid.resolution={res!r} [m]; "
                    "leave resolution out when passing an OccupancyGrid"
                )
        return _check_trinary("grid.data", grid.data), res
    if resolution is None:
        raise TypeError(
            "resolution [m/cell] is required when grid is a plain array, got resolution=None"
        )
    return _check_trinary("grid", grid), check_positive("resolution", resolution, "m")


def _check_trinary(name: str, value: Any) -> NDArray[np.int8]:
    if not isinstance(value, np.ndarray):
        raise TypeError(
            f"{name} must be an OccupancyGrid or an (H, W) int8 numpy array, "
            f"got {type(value).__name__}"
        )
    if value.ndim != 2 or value.shape[0] < 1 or value.shape[1] < 1:
        raise ValueError(f"{name} must be a non-empty 2-D (H, W) array, got shape {value.shape}")
    if value.dtype == np.bool_ or not np.issubdtype(value.dtype, np.integer):
        raise TypeError(
            f"{name} must have an integer dtype (int8) with values in {{-1, 0, 1}}, "
            f"got dtype {value.dtype}"
        )
    bad = (value < _UNKNOWN) | (value > _OCCUPIED)
    if np.any(bad):
        found = np.unique(value[bad])[:8].tolist()
        raise ValueError(
            f"{name} values must be -1 (unknown), 0 (free) or 1 (occupied), got {found}"
        )
    return np.asarray(value, dtype=np.int8)


def _check_labels(name: str, value: Any) -> NDArray[np.int32]:
    if not isinstance(value, np.ndarray):
        raise TypeError(f"{name} must be an (H, W) integer numpy array, got {type(value).__name__}")
    if value.ndim != 2 or value.shape[0] < 1 or value.shape[1] < 1:
        raise ValueError(f"{name} must be a non-empty 2-D (H, W) array, got shape {value.shape}")
    if value.dtype == np.bool_ or not np.issubdtype(value.dtype, np.integer):
        raise TypeError(f"{name} must have an integer dtype (int32), got dtype {value.dtype}")
    if value.size and int(value.min()) < 0:
        raise ValueError(f"{name} must be >= 0 (0 = no room), got minimum {int(value.min())}")
    if value.size and int(value.max()) > np.iinfo(np.int32).max:
        raise ValueError(f"{name} must fit in int32, got maximum {int(value.max())}")
    return np.asarray(value, dtype=np.int32)


# -- segmentation ---------------------------------------------------------------------------


def segment_rooms(
    grid: Any,
    *,
    resolution: float | None = None,
    method: str = "morphological",
    min_core_area: float | None = None,
    max_core_area: float | None = None,
    min_room_area: float = 1.0,
    split_cores: bool = True,
) -> NDArray[np.int32]:
    """Segment the free space of a (partial) occupancy grid into rooms.

    Parameters
    ----------
    grid : OccupancyGrid or (H, W) ndarray of int8
        Anything with ``.data`` ((H, W) int8 in {-1 unknown, 0 free, 1 occupied}) and
        ``.resolution`` [m/cell], or the (H, W) array itself together with ``resolution``.
    resolution : float, optional
        Cell side [m/cell], > 0; required for a plain array, and if given with an
        ``OccupancyGrid`` it must equal ``grid.resolution``.
    method : {"morphological", "distance"}
        How room cores are found (module docstring). Default ``"morphological"``: on the
        ten complete ipa maps both methods reach a mean recall and precision above 0.95;
        on partially explored maps, the situation of a robot in an unknown building, the
        morphological method is the better one (``benchmarks/rooms_ipa.py --partial``):
        its decisions are local, where the distance method picks one threshold for the
        whole map.
    min_core_area, max_core_area : float, optional
        Area bounds of a room core, the eroded (morphological) or thresholded (distance)
        piece of free space that seeds a room [m²], > 0. Defaults per method
        (:data:`ROOM_METHODS`, ipa_room_segmentation's): 0.8 and 47.0 for
        ``"morphological"``, 0.35 and 163.0 for ``"distance"``.
    min_room_area : float
        A connected piece of free space that no core reaches becomes a room of its own when
        its area is at least this [m²], > 0; smaller pieces stay 0. Default 1.0.
    split_cores : bool
        ``"morphological"`` only: split a core that erodes into two or more pieces of at
        least ``min_core_area`` (default True); False is ipa_room_segmentation's rule.

    Returns
    -------
    labels : (H, W) ndarray of int32
        0 on unknown and occupied cells and on free cells of no room; rooms ``1..n``,
        numbered in the order their cores were found.

    Raises
    ------
    TypeError
        If ``grid`` is neither grid-like nor an integer array, ``resolution`` is missing
        for a plain array, or ``split_cores`` is not a bool.
    ValueError
        If ``grid`` has the wrong shape or values, ``method`` is unknown, or an area or
        the resolution is not > 0, or ``min_core_area >= max_core_area``.

    Notes
    -----
    Bormann et al. (ICRA 2016), Sec. III-A (morphological) and III-B (distance transform);
    the door-following watershed growth replaces ipa's plain wavefront growth (on the ipa
    maps it raises the precision; ``benchmarks/rooms_ipa.py``). Erosion by ``k`` cells is
    computed as the Euclidean distance transform thresholded at ``k``, so each step costs
    one labelling of the pieces still in play, inside their bounding boxes. Room numbers are not
    stable as the map grows: pass successive results through :func:`track_rooms`.

    Examples
    --------
    Two 3 m x 3 m rooms joined by a 0.8 m door, at 0.1 m/cell:

    >>> import numpy as np
    >>> g = np.ones((32, 63), np.int8)
    >>> g[1:31, 1:31] = 0
    >>> g[1:31, 32:62] = 0
    >>> g[12:20, 31] = 0
    >>> labels = segment_rooms(g, resolution=0.1)
    >>> labels.dtype, labels.max()
    (dtype('int32'), np.int32(2))
    >>> int(labels[5, 5]), int(labels[5, 50]), int(labels[0, 0])
    (1, 2, 0)
    """
    data, res = _grid_data(grid, resolution)
    if not isinstance(method, str) or method not in ROOM_METHODS:
        raise ValueError(f"method must be one of {sorted(ROOM_METHODS)}, got {_short(method)}")
    lo_default, hi_default = ROOM_METHODS[method]
    lo = lo_default if min_core_area is None else check_positive("min_core_area", min_core_area, "m²")
    hi = hi_default if max_core_area is None else check_positive("max_core_area", max_core_area, "m²")
    if lo >= hi:
        raise ValueError(
            f"min_core_area must be < max_core_area [m²], got min_core_area={lo!r}, "
            f"max_core_area={hi!r}"
        )
    min_room = check_positive("min_room_area", min_room_area, "m²")
    if not isinstance(split_cores, (bool, np.bool_)):
        raise TypeError(f"split_cores must be a bool, got {_short(split_cores)}")

    free = data == _FREE
    labels = np.zeros(data.shape, dtype=np.int32)
    if not free.any():
        return labels
    # Everything happens inside the free cells' bounding box, padded by one non-free cell.
    rows = np.flatnonzero(free.any(axis=1))
    cols = np.flatnonzero(free.any(axis=0))
    r0, r1 = max(int(rows[0]) - 1, 0), min(int(rows[-1]) + 2, data.shape[0])
    c0, c1 = max(int(cols[0]) - 1, 0), min(int(cols[-1]) + 2, data.shape[1])
    box = (slice(r0, r1), slice(c0, c1))
    sub_free = np.pad(free[box], 1, constant_values=False)

    # Distance to the nearest non-free cell [cells]: unknown space counts as a wall.
    dist = ndi.distance_transform_edt(sub_free)
    cell_area = res * res
    lo_cells, hi_cells = lo / cell_area, hi / cell_area
    if method == "morphological":
        seeds = _morphological_cores(sub_free, dist, lo_cells, hi_cells, bool(split_cores))
    else:
        seeds = _distance_cores(sub_free, dist, lo_cells, hi_cells)
    grown = _grow(seeds, sub_free, dist, min_room / cell_area)
    labels[box] = grown[1:-1, 1:-1]
    return labels


_Box = tuple[slice, slice]
_Piece = tuple[_Box, NDArray[np.bool_]]
_Region = tuple[_Box, NDArray[np.bool_], "_Piece | None"]


def _pieces(
    box: _Box, mask: NDArray[np.bool_], dist: NDArray[np.float64], step: int, lo: float
) -> tuple[NDArray[np.int64], list[_Piece]]:
    """The 8-connected pieces of ``mask`` eroded by ``step`` cells with at least ``lo`` cells.

    Returns their areas [cells] and (bounding box in the full array, mask in that box).
    """
    eroded = mask & (dist[box] > step)
    lab, n = ndi.label(eroded, structure=_CONN8)
    if n <= 1:  # the common case: the piece only shrank
        one = int(np.count_nonzero(eroded)) if n else 0
        if n == 0 or one < lo:
            return np.zeros(0, dtype=np.int64), []
        return np.array([one], dtype=np.int64), [(box, eroded)]
    area = np.bincount(lab.ravel(), minlength=n + 1)
    keep = np.flatnonzero(area >= lo)
    keep = keep[keep > 0]
    if keep.size == 0:
        return np.zeros(0, dtype=np.int64), []
    pieces = []
    objects = ndi.find_objects(lab)
    for i in keep:
        sl = objects[i - 1]
        assert sl is not None  # every label 1..n occurs
        sub = (
            slice(box[0].start + sl[0].start, box[0].start + sl[0].stop),
            slice(box[1].start + sl[1].start, box[1].start + sl[1].stop),
        )
        pieces.append((sub, lab[sl] == i))
    return area[keep], pieces


def _morphological_cores(
    free: NDArray[np.bool_], dist: NDArray[np.float64], lo: float, hi: float, split: bool
) -> NDArray[np.int32]:
    """Room cores by iterated erosion (areas in cells).

    A piece of at most ``hi`` cells becomes a pending core; with ``split`` it is replaced by
    its sub-pieces if later erosion breaks it into two or more pieces of at least ``lo``
    cells each, and it is kept (at its pending extent) when it vanishes or only sheds
    smaller bits. Without ``split`` a pending core is final at once (ipa's rule).
    """
    seeds = np.zeros(free.shape, dtype=np.int32)
    n_seeds = 0

    def settle(core: _Piece) -> None:
        nonlocal n_seeds
        n_seeds += 1
        seeds[core[0]][core[1]] = n_seeds

    whole = (slice(0, free.shape[0]), slice(0, free.shape[1]))
    # (box, mask, pending core or None while the piece is larger than ``hi``)
    regions: list[_Region] = [(whole, free, None)]
    step = 0
    while regions:
        step += 1
        nxt: list[_Region] = []
        for box, mask, pending in regions:
            area, pieces = _pieces(box, mask, dist, step, lo)
            if pending is None:
                for a, piece in zip(area, pieces):
                    if a > hi:
                        nxt.append((*piece, None))
                    elif split:
                        nxt.append((*piece, piece))
                    else:
                        settle(piece)
                continue
            if not pieces:
                settle(pending)
            elif len(pieces) == 1:
                nxt.append((*pieces[0], pending))
            else:
                nxt.extend((*piece, piece) for piece in pieces)
        regions = nxt
    return seeds


def _distance_cores(
    free: NDArray[np.bool_], dist: NDArray[np.float64], lo: float, hi: float
) -> NDArray[np.int32]:
    """Room cores from the best single threshold of the distance transform (cells)."""
    whole = (slice(0, free.shape[0]), slice(0, free.shape[1]))
    regions: list[_Piece] = [(whole, free)]
    best_step, best_count = 0, 0
    step = 0
    while regions:
        step += 1
        count = 0
        nxt: list[_Piece] = []
        for box, mask in regions:
            # Pieces below ``lo`` only shrink; the others may still split into cores.
            area, pieces = _pieces(box, mask, dist, step, lo)
            count += int(np.count_nonzero(area <= hi))
            nxt.extend(pieces)
        # ipa scans thresholds downwards and keeps a strictly better count: ties go high.
        if count >= best_count and count > 0:
            best_step, best_count = step, count
        regions = nxt
    seeds = np.zeros(free.shape, dtype=np.int32)
    if best_count == 0:
        return seeds
    lab, n = ndi.label(free & (dist > best_step), structure=_CONN8)
    area = np.bincount(lab.ravel(), minlength=n + 1)
    ok = (area >= lo) & (area <= hi)
    ok[0] = False
    ids = np.cumsum(ok, dtype=np.int64).astype(np.int32)
    ids[~ok] = 0
    return ids[lab]


def _grow(
    seeds: NDArray[np.int32], free: NDArray[np.bool_], dist: NDArray[np.float64], min_room: float
) -> NDArray[np.int32]:
    """Grow cores over free cells (watershed on -dist), then label unreached pieces."""
    from skimage.segmentation import watershed

    n = int(seeds.max())
    if n > 0:
        grown = watershed(-dist, markers=seeds, mask=free, connectivity=1).astype(np.int32)
    else:
        grown = np.zeros(free.shape, dtype=np.int32)
    rest, k = ndi.label(free & (grown == 0), structure=_CONN4)
    if k:
        area = np.bincount(rest.ravel(), minlength=k + 1)
        ok = area >= min_room
        ok[0] = False
        ids = np.cumsum(ok, dtype=np.int64).astype(np.int32) + n
        ids[~ok] = 0
        sel = rest > 0
        grown[sel] = ids[rest[sel]]
    # Number the rooms 1..n, in the order of their cores (a guard: none should be missing).
    present = np.zeros(int(grown.max()) + 1, dtype=bool)
    present[grown.ravel()] = True
    present[0] = False
    remap = np.cumsum(present, dtype=np.int64).astype(np.int32)
    remap[0] = 0
    return remap[grown]


# -- scores ---------------------------------------------------------------------------------


def room_segmentation_scores(
    labels: NDArray[Any],
    gt_labels: NDArray[Any],
    *,
    free: NDArray[np.bool_] | None = None,
) -> tuple[float, float]:
    """Per-room recall and precision of a segmentation against ground truth.

    The scored cells ``D`` are those inside some ground-truth room (``gt_labels > 0``)
    and, if ``free`` is given, free in the map. For each ground-truth room ``g`` with
    cells in ``D``: recall ``= max_s |g ∩ s ∩ D| / |g ∩ D|`` over segments ``s``
    (``labels > 0``; cells of ``D`` labelled 0 count in ``|g ∩ D|`` but in no
    segment), averaged over those rooms. For each segment ``s`` with cells in ``D``:
    precision ``= max_g |s ∩ g ∩ D| / |s ∩ D|``, averaged over those segments; segments
    entirely outside ``D`` are ignored. Both averages weigh every room equally, not by
    area, as in Bormann et al. (ICRA 2016), Sec. IV.

    Parameters
    ----------
    labels : (H, W) ndarray of int
        Segmentation, 0 = no room.
    gt_labels : (H, W) ndarray of int
        Ground-truth rooms, 0 = no room (walls, outside).
    free : (H, W) ndarray of bool, optional
        Free cells of the map; ``None`` scores every cell of a ground-truth room.

    Returns
    -------
    recall, precision : float
        In [0, 1]. Precision is 0.0 when no segment touches ``D``.

    Raises
    ------
    TypeError, ValueError
        On non-integer or negative labels, a non-boolean ``free``, shapes that differ, or
        no ground-truth room cell in ``D`` (nothing to score).

    Examples
    --------
    A 2 x 4 map of two ground-truth rooms, segmented as one room:

    >>> import numpy as np
    >>> gt = np.array([[1, 1, 2, 2], [1, 1, 2, 2]])
    >>> room_segmentation_scores(np.ones((2, 4), np.int32), gt)
    (1.0, 0.5)
    >>> room_segmentation_scores(np.array([[1, 2, 2, 2], [1, 2, 2, 2]]), gt)
    (0.75, 0.8333333333333333)
    """
    seg = _check_labels("labels", labels)
    gt = _check_labels("gt_labels", gt_labels)
    if seg.shape != gt.shape:
        raise ValueError(
            f"labels and gt_labels must have the same shape, got {seg.shape} and {gt.shape}"
        )
    domain = gt > 0
    if free is not None:
        if not isinstance(free, np.ndarray) or free.dtype != np.bool_:
            raise TypeError(f"free must be a boolean numpy array, got {_short(free)}")
        if free.shape != gt.shape:
            raise ValueError(f"free must have shape {gt.shape}, got shape {free.shape}")
        domain &= free
    if not domain.any():
        raise ValueError("no cell is inside a ground-truth room (and free): nothing to score")
    g = gt[domain].astype(np.int64)
    s = seg[domain].astype(np.int64)
    g_ids, g_idx = np.unique(g, return_inverse=True)
    s_ids, s_idx = np.unique(s, return_inverse=True)
    pair, count = np.unique(g_idx * len(s_ids) + s_idx, return_counts=True)
    pg, ps = np.divmod(pair, len(s_ids))
    g_area = np.bincount(g_idx, minlength=len(g_ids))
    in_segment = s_ids[ps] > 0
    best_g = np.zeros(len(g_ids), dtype=np.int64)
    np.maximum.at(best_g, pg[in_segment], count[in_segment])
    recall = float(np.mean(best_g / g_area))
    seg_cols = np.flatnonzero(s_ids > 0)
    if seg_cols.size == 0:
        return recall, 0.0
    best_s = np.zeros(len(s_ids), dtype=np.int64)
    np.maximum.at(best_s, ps, count)
    s_area = np.bincount(s_idx, minlength=len(s_ids))
    precision = float(np.mean(best_s[seg_cols] / s_area[seg_cols]))
    return recall, precision


def gt_labels_from_image(
    path: str | os.PathLike[str],
    resolution: float = 0.05,
    *,
    min_room_area: float = 1.0,
) -> NDArray[np.int32]:
    """Ground-truth room labels from an ipa_room_segmentation ``*_gt_segmentation.png``.

    The image shows the rooms white, separated by black lines. Its pixels are thresholded
    as map_server does on the colour channels' mean (trinary mode, ``free_thresh`` 0.196,
    no alpha: :func:`semsearch.mapping.io.load_image_map` with ``use_alpha=False``), the
    free (white) pixels are labelled as 4-connected regions, and regions smaller than
    ``min_room_area`` (specks between double wall lines, anti-aliased line ends) are
    dropped.

    Parameters
    ----------
    path : path
        The ground-truth image (PNG/PGM).
    resolution : float
        [m/pixel], > 0; 0.05 for the ipa maps.
    min_room_area : float
        Smallest kept region [m²], > 0.

    Returns
    -------
    gt_labels : (H, W) ndarray of int32
        Rooms ``1..n`` in raster order of the flipped image, 0 elsewhere; bottom row first,
        like the map loaded with :func:`~semsearch.mapping.io.load_image_map`.

    Raises
    ------
    ValueError
        If the file is missing or unreadable, or a parameter is not > 0.

    Notes
    -----
    Data of Bormann et al. (ICRA 2016), ``ipa320/ipa_coverage_planning``.
    """
    from semsearch.mapping.io import load_image_map

    res = check_positive("resolution", resolution, "m")
    min_area = check_positive("min_room_area", min_room_area, "m²")
    white = load_image_map(path, res, use_alpha=False).data == _FREE
    lab, n = ndi.label(white, structure=_CONN4)
    area = np.bincount(lab.ravel(), minlength=n + 1)
    keep = area >= min_area / (res * res)
    keep[0] = False
    ids = np.cumsum(keep, dtype=np.int64).astype(np.int32)
    ids[~keep] = 0
    return ids[lab]


# -- stable IDs -----------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, kw_only=True)
class RoomTrack:
    """Room labels with IDs that persist as the map grows (output of :func:`track_rooms`).

    Parameters
    ----------
    labels : (H, W) ndarray of int32
        Room IDs, 0 = no room. Stored as a read-only view.
    next_id : int
        The smallest ID never issued; every later new room gets an ID >= this one, so an
        ID that disappears is never reused. Must exceed ``labels.max()``.
    """

    labels: NDArray[np.int32]
    next_id: int

    def __post_init__(self) -> None:
        lab = _check_labels("labels", self.labels)
        object.__setattr__(self, "labels", readonly(lab))
        if isinstance(self.next_id, bool) or not isinstance(self.next_id, (int, np.integer)):
            raise TypeError(f"next_id must be an int, got {_short(self.next_id)}")
        top = int(lab.max()) if lab.size else 0
        if int(self.next_id) <= top or int(self.next_id) < 1:
            raise ValueError(
                f"next_id must be >= 1 and > labels.max() = {top}, got {int(self.next_id)}"
            )
        object.__setattr__(self, "next_id", int(self.next_id))


def track_rooms(
    labels: NDArray[Any],
    previous: RoomTrack | None = None,
    *,
    min_overlap: float = 0.3,
    offset: tuple[int, int] = (0, 0),
) -> RoomTrack:
    """Give the rooms of a new segmentation the IDs of the rooms they continue.

    Each new segment is matched to at most one room of ``previous`` and vice versa:
    candidate pairs overlap in at least ``min_overlap`` of the smaller of the two areas,
    and are taken greedily by decreasing overlap [cells] (ties: lower old ID, then lower
    new label). A matched segment keeps the old ID; every other segment gets a fresh ID
    ``previous.next_id, previous.next_id + 1, ...`` in the order of its label. IDs that
    find no segment (a room merged into another) are retired, never reused.

    Parameters
    ----------
    labels : (H, W) ndarray of int
        New segmentation, 0 = no room (for example from :func:`segment_rooms`).
    previous : RoomTrack, optional
        The previous result; ``None`` starts a track (IDs ``1..n`` by label order).
    min_overlap : float
        In (0, 1]: the least shared fraction of the smaller of the two rooms for a match.
    offset : (int, int)
        ``(drow, dcol)`` [cells]: cell ``(r, c)`` of the previous grid is cell
        ``(r + drow, c + dcol)`` of the new one, for grids that grew at the low side. The
        shapes may differ; only the overlapping window is compared.

    Returns
    -------
    RoomTrack
        The new labels mapped to stable IDs, and the next free ID.

    Raises
    ------
    TypeError, ValueError
        On bad labels (non-integer, negative, not 2-D), ``min_overlap`` outside (0, 1],
        or a malformed ``offset``.

    Notes
    -----
    METHOD.md Sec. 4: room IDs must stay stable as the map grows, or the per-room evidence
    of the semantic prior is lost.

    Examples
    --------
    >>> import numpy as np
    >>> first = track_rooms(np.array([[1, 1, 0, 2, 2]]))
    >>> first.labels.tolist(), first.next_id
    ([[1, 1, 0, 2, 2]], 3)
    >>> second = track_rooms(np.array([[2, 2, 0, 1, 1, 3]]), first)
    >>> second.labels.tolist(), second.next_id
    ([[1, 1, 0, 2, 2, 3]], 4)
    """
    new = _check_labels("labels", labels)
    frac = check_finite_scalar("min_overlap", min_overlap)
    if not 0.0 < frac <= 1.0:
        raise ValueError(f"min_overlap must lie in (0, 1], got {frac!r}")
    if (
        not isinstance(offset, (tuple, list))
        or len(offset) != 2
        or any(isinstance(v, bool) or not isinstance(v, (int, np.integer)) for v in offset)
    ):
        raise ValueError(f"offset must be a pair of ints (drow, dcol) [cells], got {_short(offset)}")
    if previous is not None and not isinstance(previous, RoomTrack):
        raise TypeError(f"previous must be a RoomTrack or None, got {type(previous).__name__}")

    new_ids, new_inv = np.unique(new, return_inverse=True)
    new_inv = new_inv.reshape(new.shape)
    new_segments = new_ids[new_ids > 0]
    mapping = np.zeros(len(new_ids), dtype=np.int64)
    next_id = 1 if previous is None else previous.next_id
    if previous is not None and new_segments.size:
        old = previous.labels
        dr, dc = int(offset[0]), int(offset[1])
        # Window of new cells that have an old counterpart.
        nr0, nr1 = max(dr, 0), min(new.shape[0], old.shape[0] + dr)
        nc0, nc1 = max(dc, 0), min(new.shape[1], old.shape[1] + dc)
        if nr0 < nr1 and nc0 < nc1:
            a = new[nr0:nr1, nc0:nc1].ravel().astype(np.int64)
            b = old[nr0 - dr : nr1 - dr, nc0 - dc : nc1 - dc].ravel().astype(np.int64)
            both = (a > 0) & (b > 0)
            a, b = a[both], b[both]
            if a.size:
                old_area = np.bincount(old.ravel())
                new_area = np.bincount(new.ravel())
                key = a * (int(old.max()) + 1) + b
                pair, overlap = np.unique(key, return_counts=True)
                pa, pb = np.divmod(pair, int(old.max()) + 1)
                smaller = np.minimum(new_area[pa], old_area[pb])
                cand = overlap >= frac * smaller
                pa, pb, overlap = pa[cand], pb[cand], overlap[cand]
                order = np.lexsort((pa, pb, -overlap))
                used_new: set[int] = set()
                used_old: set[int] = set()
                pos = np.asarray(np.searchsorted(new_ids, pa), dtype=np.intp)
                for k in order:
                    ia, ib = int(pa[k]), int(pb[k])
                    if ia in used_new or ib in used_old:
                        continue
                    used_new.add(ia)
                    used_old.add(ib)
                    mapping[pos[k]] = ib
    fresh = np.flatnonzero((new_ids > 0) & (mapping == 0))
    mapping[fresh] = next_id + np.arange(fresh.size)
    next_id += int(fresh.size)
    out = mapping[new_inv].astype(np.int32)
    return RoomTrack(labels=out, next_id=max(next_id, 1))


# -- room of a cell -------------------------------------------------------------------------


def room_at(labels: NDArray[Any], rc: ArrayLike) -> NDArray[np.int32]:
    """The room of each cell; the nearest room cell's room when the cell has none.

    Parameters
    ----------
    labels : (H, W) ndarray of int
        Room labels, 0 = no room (from :func:`segment_rooms` or :attr:`RoomTrack.labels`).
    rc : (N, 2) array_like of int
        Cells ``(row, col)``, inside the grid.

    Returns
    -------
    rooms : (N,) ndarray of int32
        The label of each cell, or of the nearest labelled cell (Euclidean distance in
        cells; ties broken by scipy's distance transform) when its own is 0; all 0 when
        ``labels`` has no room at all.

    Raises
    ------
    TypeError, ValueError
        On bad labels, ``rc`` not of shape (N, 2) integers, or a cell outside the grid.

    Notes
    -----
    METHOD.md Sec. 4: objects and frontier edges get the room of their cell, the nearest
    room cell's if theirs has none. One :func:`scipy.ndimage.distance_transform_edt` with
    ``return_indices=True`` over the grid serves every query.

    Examples
    --------
    >>> import numpy as np
    >>> labels = np.array([[1, 1, 0, 0, 2]], np.int32)
    >>> room_at(labels, [[0, 0], [0, 2], [0, 3], [0, 4]]).tolist()
    [1, 1, 2, 2]
    """
    lab = _check_labels("labels", labels)
    cells = _check_cells("rc", rc, lab.shape)
    out = np.zeros(cells.shape[0], dtype=np.int32)
    if cells.shape[0] == 0 or not lab.any():
        return out
    rr, cc = cells[:, 0], cells[:, 1]
    own = lab[rr, cc]
    out[:] = own
    if np.all(own > 0):
        return out
    miss = own == 0
    out[miss] = _nearest_labels(lab)[rr[miss], cc[miss]]
    return out


# One entry: the agent asks about the same labels on every frame until it re-segments.
_NEAREST_CACHE: list[tuple[NDArray[np.int32], NDArray[np.int32]]] = []


def _nearest_labels(lab: NDArray[np.int32]) -> NDArray[np.int32]:
    """Every cell's label, or its nearest labelled cell's (one distance transform)."""
    for key, value in _NEAREST_CACHE:
        if key.shape == lab.shape and np.array_equal(key, lab):
            return value
    _, (ir, ic) = ndi.distance_transform_edt(lab == 0, return_indices=True)
    filled = readonly(lab[ir, ic].astype(np.int32))
    _NEAREST_CACHE[:] = [(readonly(lab.copy()), filled)]
    return filled


def _check_cells(name: str, rc: ArrayLike, shape: tuple[int, ...]) -> NDArray[np.intp]:
    arr = np.asarray(rc)
    if arr.size == 0 and arr.ndim <= 2:
        return np.zeros((0, 2), dtype=np.intp)
    if arr.dtype == np.bool_ or not np.issubdtype(arr.dtype, np.integer):
        raise TypeError(f"{name} must hold integer cell indices, got dtype {arr.dtype}")
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2) (row, col), got shape {arr.shape}")
    inside = (arr[:, 0] >= 0) & (arr[:, 0] < shape[0]) & (arr[:, 1] >= 0) & (arr[:, 1] < shape[1])
    if not np.all(inside):
        bad = arr[~inside][:5].tolist()
        raise ValueError(f"{name} must lie inside the grid of shape {shape}, got cells {bad}")
    return arr.astype(np.intp)
