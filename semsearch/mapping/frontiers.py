"""Frontier detection: the cells between free and unknown space, grouped into edges.

Qian, Fu, Xiao, Section "Frontier Detection and Exploration" and METHOD.md section 6:
a cell ``(i, j)`` is a frontier cell iff ``G[i, j] = 0`` (free) and some 8-neighbour
``G[i + k, j + l]``, ``k, l in {-1, 0, 1}``, is ``-1`` (unknown); neighbours off the grid do
not count. Frontier cells are grouped into edges by 8-connectivity
(:func:`skimage.measure.label`, ``connectivity=2``); edges of fewer than ``min_size``
cells (the paper's delta, 15) are noise and dropped; each edge gets the room of its
centroid's cell, or of the nearest room cell when that cell has none
(:func:`semsearch.mapping.rooms.room_at`).

Two detectors conform to :class:`semsearch.protocols.FrontierDetector`:

- :func:`detect_frontiers`, exactly the definition above (the default);
- :func:`detect_frontiers_canny`, the paper's implementation: the Canny edge detector on
  the unknown-space indicator image, snapped onto free cells.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from semsearch._arrays import support_box
from semsearch._lazy import lazy_module
from semsearch._validation import _short, as_float_array, check_finite_scalar, readonly
from semsearch.mapping.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from semsearch.mapping.rooms import room_at

if TYPE_CHECKING:
    from scipy import ndimage as ndi
    from skimage import feature, measure
else:
    ndi = lazy_module("scipy.ndimage")
    feature = lazy_module("skimage.feature")
    measure = lazy_module("skimage.measure")

__all__ = [
    "FrontierEdge",
    "detect_frontiers",
    "detect_frontiers_canny",
    "frontier_cells_at",
    "frontier_mask",
    "unknown_pockets",
    "wall_leak_cells",
]

_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class FrontierEdge:
    """One frontier edge e_j with its room r_j.

    Parameters
    ----------
    cells : (N, 2) array_like of int
        The edge's cells (row, col), N >= 1; stored as a read-only intp copy.
    centroid : (2,) array_like
        Mean (row, col) of the cells [cells]; fractional.
    centroid_xy : (2,) array_like
        The centroid in the world frame [m] (mean of the cell centres).
    room_id : int
        Room of the edge (0 = no room).

    Attributes
    ----------
    size : int
        ``|e_j|``, the number of cells.

    Examples
    --------
    >>> e = FrontierEdge(cells=[[0, 0], [0, 1]], centroid=[0.0, 0.5], centroid_xy=[0.1, 0.05])
    >>> e.size, e.room_id, e.cells.dtype == np.intp
    (2, 0, True)
    """

    cells: NDArray[np.intp]
    centroid: NDArray[np.float64]
    centroid_xy: NDArray[np.float64]
    room_id: int = 0

    def __post_init__(self) -> None:
        cells = np.asarray(self.cells)
        if cells.dtype == np.bool_ or not np.issubdtype(cells.dtype, np.integer):
            raise TypeError(f"cells must hold integer cell indices, got dtype {cells.dtype}")
        if cells.ndim != 2 or cells.shape[1] != 2 or cells.shape[0] < 1:
            raise ValueError(f"cells must have shape (N, 2) with N >= 1 (row, col), got shape {cells.shape}")
        object.__setattr__(self, "cells", readonly(cells.astype(np.intp, copy=True)))
        object.__setattr__(self, "centroid", readonly(as_float_array("centroid", self.centroid, (2,)).copy()))
        object.__setattr__(
            self, "centroid_xy", readonly(as_float_array("centroid_xy", self.centroid_xy, (2,)).copy())
        )
        rid = self.room_id
        if isinstance(rid, bool) or not isinstance(rid, (int, np.integer)) or rid < 0:
            raise ValueError(f"room_id must be an int >= 0 (0 = no room), got {rid!r}")
        object.__setattr__(self, "room_id", int(rid))

    @property
    def size(self) -> int:
        """``|e_j|`` [cells]."""
        return int(self.cells.shape[0])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, FrontierEdge):
            return NotImplemented
        return (
            self.room_id == other.room_id
            and np.array_equal(self.cells, other.cells)
            and np.array_equal(self.centroid, other.centroid)
            and np.array_equal(self.centroid_xy, other.centroid_xy)
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        r, c = self.centroid
        return f"FrontierEdge(size={self.size}, centroid=({r:.1f}, {c:.1f}), room_id={self.room_id})"


# --------------------------------------------------------------------------- checks


def _check_grid(grid: Any) -> OccupancyGrid:
    if not isinstance(grid, OccupancyGrid):
        raise TypeError(f"grid must be an OccupancyGrid, got {_short(grid)} ({type(grid).__name__})")
    return grid


def _check_rooms(rooms: Any, shape: tuple[int, int]) -> NDArray[np.int32] | None:
    if rooms is None:
        return None
    if not isinstance(rooms, np.ndarray):
        raise TypeError(
            f"rooms must be an (H, W) numpy array of room labels or None, got {type(rooms).__name__}"
        )
    if rooms.shape != shape:
        raise ValueError(f"rooms must have the grid's shape {shape}, got shape {rooms.shape}")
    if rooms.dtype == np.bool_ or not np.issubdtype(rooms.dtype, np.integer):
        raise TypeError(f"rooms must have an integer dtype (0 = no room), got dtype {rooms.dtype}")
    return rooms.astype(np.int32, copy=False)


def _check_min_size(min_size: Any) -> int:
    if isinstance(min_size, bool) or not isinstance(min_size, (int, np.integer)) or min_size < 1:
        raise ValueError(f"min_size must be an int >= 1 [cells], got {min_size!r}")
    return int(min_size)


# --------------------------------------------------------------------------- detectors


def frontier_mask(grid: OccupancyGrid) -> NDArray[np.bool_]:
    """(H, W) bool: the frontier region, free cells with at least one unknown 8-neighbour.

    Cells off the grid do not count as unknown.

    Examples
    --------
    >>> import numpy as np
    >>> from semsearch.mapping import OccupancyGrid
    >>> data = np.array([[0, 0, 0, -1], [0, 0, 1, -1], [0, 0, 0, 0]], np.int8)
    >>> frontier_mask(OccupancyGrid(data=data, resolution=0.1)).astype(int)
    array([[0, 0, 1, 0],
           [0, 0, 0, 0],
           [0, 0, 1, 1]])
    """
    g = _check_grid(grid)
    return _frontier_mask(np.asarray(g.data))


def _frontier_mask(data: NDArray[np.int8]) -> NDArray[np.bool_]:
    # Frontier cells are free cells, and their 8-neighbours lie in the free cells' bounding
    # box grown by one: the same mask as over the whole grid, at the cost of the known part.
    free = data == FREE
    out = np.zeros(data.shape, bool)
    box = support_box(free, 1)
    near_unknown = ndi.binary_dilation(data[box] == UNKNOWN, structure=_EIGHT, border_value=0)
    out[box] = near_unknown & free[box]
    return out


def _edges_from_mask(
    grid: OccupancyGrid, mask: NDArray[np.bool_], rooms: NDArray[np.int32] | None, min_size: int
) -> list[FrontierEdge]:
    """8-connected components of ``mask`` with at least ``min_size`` cells, as edges.

    Labelled inside the mask's bounding box: the same components, numbered in the same
    (raster) order as over the whole grid."""
    box = support_box(mask, 0)
    r0, c0 = box[0].start, box[1].start
    labels = measure.label(mask[box], connectivity=2, background=0)
    n = int(labels.max()) if labels.size else 0
    if n == 0:
        return []
    flat = labels.ravel()
    counts = np.bincount(flat, minlength=n + 1)
    keep = np.flatnonzero(counts >= min_size)
    keep = keep[keep > 0]
    if keep.size == 0:
        return []
    idx = np.flatnonzero(np.isin(flat, keep))
    lab = flat[idx]
    order = np.argsort(lab, kind="stable")  # raster order inside each edge
    idx = idx[order]
    bounds = np.cumsum(counts[keep])
    w = grid.width
    wb = labels.shape[1]
    parts = np.split(idx, bounds[:-1])
    cells_list = [np.column_stack((p // wb + r0, p % wb + c0)).astype(np.intp) for p in parts]
    centroids = np.array([c.mean(axis=0) for c in cells_list])
    if rooms is not None and rooms.any():
        h = grid.height
        crc = np.floor(centroids + 0.5).astype(np.intp)  # the cell containing the centroid
        crc[:, 0] = np.clip(crc[:, 0], 0, h - 1)
        crc[:, 1] = np.clip(crc[:, 1], 0, w - 1)
        room_ids = room_at(rooms, crc)
    else:
        room_ids = np.zeros(len(cells_list), dtype=np.int32)
    return [
        FrontierEdge(
            cells=cells,
            centroid=centroid,
            centroid_xy=grid.cell_to_world(cells).mean(axis=0),
            room_id=int(rid),
        )
        for cells, centroid, rid in zip(cells_list, centroids, room_ids)
    ]


def detect_frontiers(
    grid: OccupancyGrid, rooms: NDArray[np.integer] | None = None, min_size: int = 15
) -> list[FrontierEdge]:
    """Frontier edges of an occupancy grid, exactly by the paper's definition.

    Parameters
    ----------
    grid : OccupancyGrid
        The map G_t (-1 unknown, 0 free, 1 occupied).
    rooms : (H, W) ndarray of int, optional
        Room labels (0 = no room); edges get room 0 when omitted or all zero.
    min_size : int
        Edges with fewer cells are dropped [cells], >= 1 (the paper's delta,
        ``SearchParams().delta`` = 15).

    Returns
    -------
    list of FrontierEdge
        In the raster order of each edge's first cell (``skimage.measure.label``'s
        order); cells of an edge in raster order.

    Raises
    ------
    TypeError, ValueError
        On a non-grid, rooms of another shape or dtype, or ``min_size < 1``.

    Notes
    -----
    Qian, Fu, Xiao, Section "Frontier Detection and Exploration" (module docstring).
    Cost: one 3x3 binary dilation and one labelling pass inside the free cells' bounding
    box: the known part of the map, not the whole grid.

    Examples
    --------
    >>> import numpy as np
    >>> from semsearch.mapping import OccupancyGrid
    >>> data = np.zeros((6, 8), np.int8); data[:, 5:] = -1; data[3, :5] = 1
    >>> rooms = np.zeros((6, 8), np.int32); rooms[:3, :5] = 1; rooms[4:, :5] = 2
    >>> edges = detect_frontiers(OccupancyGrid(data=data, resolution=0.1), rooms, min_size=2)
    >>> [(e.size, e.room_id) for e in edges]
    [(3, 1), (2, 2)]
    >>> edges[0].cells.tolist()
    [[0, 4], [1, 4], [2, 4]]
    """
    g = _check_grid(grid)
    labels = _check_rooms(rooms, g.shape)
    m = _check_min_size(min_size)
    return _edges_from_mask(g, _frontier_mask(np.asarray(g.data)), labels, m)


def frontier_cells_at(data: NDArray[np.int8], cells: NDArray[np.intp]) -> NDArray[np.bool_]:
    """(N,) bool: which of the (row, col) ``cells`` of ``data`` are frontier cells (free with
    an unknown 8-neighbour; the rule of :func:`frontier_mask`), at a cost of N cells.

    Examples
    --------
    >>> data = np.array([[0, 0, -1]], np.int8)
    >>> frontier_cells_at(data, np.array([[0, 0], [0, 1]])).tolist()
    [False, True]
    """
    h, w = data.shape
    r, c = cells[:, 0], cells[:, 1]
    out = data[r, c] == FREE
    near = np.zeros(len(cells), dtype=bool)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr or dc:
                rr, cc = np.clip(r + dr, 0, h - 1), np.clip(c + dc, 0, w - 1)
                near |= data[rr, cc] == UNKNOWN
    return np.asarray(out & near)


def unknown_pockets(data: NDArray[np.int8], max_cells: int) -> NDArray[np.bool_]:
    """(H, W) bool: the unknown cells of ``data`` that form pockets of at most ``max_cells``
    cells enclosed by known cells, next to free space.

    A pocket is an 8-connected component of unknown cells with at most ``max_cells``
    cells, some cell 8-adjacent to a free cell, and no cell on an edge of the grid (the
    space off the grid is unexplored, not known); its 8-neighbours are then all known. It
    is no way into unexplored space: the cells around it are mapped, so exploring its
    border can at most map the pocket itself. The range sensor leaves pockets where no
    beam happened to end or pass (the holes of a room seen through a doorway, salt noise
    on a blurred map); a frontier detector that takes the free cells around them for a
    frontier sends the robot to look into holes it cannot resolve from where it may stand
    (traced on an R2V apartment: 230 s of driving back and forth toward a room behind a
    wall). Larger components are kept, however enclosed: an unseen room behind a closed
    door is one.

    Computed inside the free cells' bounding box grown by ``max_cells + 1``: a component
    next to a free cell that reaches that box's edge has more than ``max_cells`` cells, so
    the result is the whole grid's.

    Parameters
    ----------
    data : (H, W) ndarray of int8
        An occupancy grid's cells (-1 unknown, 0 free, 1 occupied).
    max_cells : int
        The largest pocket [cells], >= 0 (0: no pockets).

    Examples
    --------
    >>> data = np.zeros((5, 7), np.int8); data[2, 2] = -1; data[:, 5:] = -1
    >>> unknown_pockets(data, 4).astype(int)[2].tolist()  # (2, 2) is a pocket; the band is not
    [0, 0, 1, 0, 0, 0, 0]
    """
    if not isinstance(data, np.ndarray) or data.ndim != 2:
        raise TypeError(f"data must be a 2-D ndarray of occupancy cells, got {_short(data)}")
    if isinstance(max_cells, bool) or not isinstance(max_cells, (int, np.integer)) or max_cells < 0:
        raise ValueError(f"max_cells must be an int >= 0 [cells], got {max_cells!r}")
    out = np.zeros(data.shape, dtype=bool)
    if max_cells == 0:
        return out
    free = data == FREE
    box = support_box(free, int(max_cells) + 1)
    unknown = data[box] == UNKNOWN
    if not unknown.any():
        return out
    labels, n = ndi.label(unknown, structure=_EIGHT)
    area = np.bincount(labels.ravel(), minlength=n + 1)
    ok = np.zeros(n + 1, dtype=bool)
    near_free = ndi.binary_dilation(free[box], structure=_EIGHT) & unknown
    ok[labels[near_free]] = True
    ok &= area <= int(max_cells)
    ok[0] = False
    h, w = data.shape
    rim = []  # the grid's own edges that lie in the box
    if box[0].start == 0:
        rim.append(labels[0, :])
    if box[0].stop == h:
        rim.append(labels[-1, :])
    if box[1].start == 0:
        rim.append(labels[:, 0])
    if box[1].stop == w:
        rim.append(labels[:, -1])
    if rim:
        ok[np.concatenate(rim)] = False
    if ok.any():
        out[box] = ok[labels]
    return out

def wall_leak_cells(data: NDArray[np.int8], cells: NDArray[np.intp]) -> NDArray[np.bool_]:
    """(N,) bool: which of the frontier ``cells`` (row, col) touch unknown space only through
    unknown cells lying against an obstacle (8-neighbours of an occupied cell): the unseen
    thickness of a wall, or a ray-casting gap in its line of hits, not a way into unexplored
    space. Computed inside the cells' bounding box grown by two.

    Examples
    --------
    >>> data = np.array([[0, -1, 1], [0, -1, -1], [0, -1, -1]], np.int8)  # a wall cell at (0, 2)
    >>> wall_leak_cells(data, np.array([[0, 0], [2, 0]])).tolist()  # (2, 1) lies clear of it
    [True, False]
    """
    rc = np.asarray(cells, dtype=np.intp).reshape(-1, 2)
    if rc.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    h, w = data.shape
    r0, c0 = max(0, int(rc[:, 0].min()) - 2), max(0, int(rc[:, 1].min()) - 2)
    r1, c1 = min(h, int(rc[:, 0].max()) + 3), min(w, int(rc[:, 1].max()) + 3)
    sub = data[r0:r1, c0:c1]
    against = ndi.binary_dilation(sub == OCCUPIED, structure=_EIGHT)
    leads = ndi.binary_dilation((sub == UNKNOWN) & ~against, structure=_EIGHT)
    return np.asarray(~leads[rc[:, 0] - r0, rc[:, 1] - c0])


def detect_frontiers_canny(
    grid: OccupancyGrid,
    rooms: NDArray[np.integer] | None = None,
    min_size: int = 15,
    *,
    sigma: float = 1.0,
) -> list[FrontierEdge]:
    """Frontier edges found with the Canny edge detector, as in the paper's implementation.

    Parameters
    ----------
    grid, rooms, min_size
        As in :func:`detect_frontiers`.
    sigma : float
        Standard deviation of Canny's Gaussian smoothing [cells], >= 0.

    Returns
    -------
    list of FrontierEdge

    Notes
    -----
    :func:`skimage.feature.canny` runs on the indicator image of unknown space (1
    unknown, 0 free or occupied; thresholds 0.1 / 0.2 of the unit step). Canny puts a
    step edge on either side of the step; edge pixels on the unknown side are snapped
    onto their free 8-neighbours, edge pixels that are free are kept. Edges between
    occupied and unknown space therefore mostly vanish, but a free cell beside a wall
    pixel on such an edge can be picked up, and smoothing rounds off thin or short
    pieces of frontier. ``tests/mapping/test_frontiers.py`` compares the two detectors on
    the ipa maps. Qian, Fu, Xiao, Section "Frontier Detection and Exploration".

    Examples
    --------
    >>> import numpy as np
    >>> from semsearch.mapping import OccupancyGrid
    >>> data = np.zeros((20, 20), np.int8); data[:, 12:] = -1
    >>> edges = detect_frontiers_canny(OccupancyGrid(data=data, resolution=0.1))
    >>> [(e.size, sorted(set(e.cells[:, 1].tolist()))) for e in edges]
    [(20, [11])]
    """
    g = _check_grid(grid)
    labels = _check_rooms(rooms, g.shape)
    m = _check_min_size(min_size)
    s = check_finite_scalar("sigma", sigma)
    if s < 0.0:
        raise ValueError(f"sigma must be >= 0 [cells], got {sigma!r}")
    data = np.asarray(g.data)
    unknown = data == UNKNOWN
    free = data == FREE
    edges = feature.canny(
        unknown.astype(np.float64), sigma=s, low_threshold=0.1, high_threshold=0.2, mode="nearest"
    )
    snapped = ndi.binary_dilation(edges & unknown, structure=_EIGHT, border_value=0)
    return _edges_from_mask(g, free & (edges | snapped), labels, m)
