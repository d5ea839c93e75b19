"""Visibility regions: the free cells from which a point (an object) can be seen.

Qian, Fu, Xiao, Section "Object Uncertainty Reduction" and METHOD.md section 6: the
visibility region V of a point p is the set of free cells q with
``d_min <= |q - p| <= d_max`` (distances between cell centres and p [m]) whose segment to p
crosses no occupied cell and, by default (conservatively), no unknown cell. The paper
computes it by casting uniform rays from p; so does :func:`visibility_region`, on the
exact-traversal kernel of :func:`semsearch.mapping.raycast.cast_rays` (the one the
simulator's range sensor uses).

How rays become cells
---------------------
``n`` rays leave p at the world angles ``(k + 1/2) 2 pi / n``, k = 0..n-1; each ray k
has a range r_k, the distance to the first blocking cell it enters. A candidate cell q
(free, centre in the annulus) at distance d and bearing theta is visible iff
``d <= r_k`` for the ray k nearest to theta (for a cell exactly half-way between two
rays: both rays). Ray k passes within ``d pi / n`` of q's centre, so with
``n >= 2 pi d_max / res`` it crosses every cell out to ``d_max`` ("enough rays that every
cell at d_max is reached"); the default uses ``oversample = 4`` times that (and a
multiple of 8, so that the ray fan maps onto itself under rotations by 90 degrees and
mirror images), so ray k misses the exact segment p-q by at most res/8 at d_max. The
region then differs from the exact per-cell line-of-sight test only on cells whose
segment grazes the corner of a blocking cell (``tests/mapping/test_visibility.py``
measures the agreement on the ipa maps).

The object's own support does not hide it. An object's mean often lies in a blocking
cell: it stands on a table, a shelf or a counter, which the map shows occupied. So the
cell containing p never blocks, nor does any cell of the same obstacle whose centre lies
within ``see_through_radius`` (default 0.25 m) of p (the blocking cells of that disc
8-connected to p's cell): rays leave the table the object stands on, and are stopped by
everything else, including a chair beside the table. The price: for an object inside a
wall thinner than the radius, the wall is see-through near it; pass
``see_through_radius=0`` to make only p's own cell transparent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from semsearch._lazy import lazy_module
from semsearch._validation import as_float_array, check_finite_scalar, check_positive
from semsearch.mapping.grid import FREE, OCCUPIED, OccupancyGrid
from semsearch.mapping.raycast import _check_grid, cast_rays

if TYPE_CHECKING:
    from scipy import ndimage as ndi
else:
    ndi = lazy_module("scipy.ndimage")

__all__ = [
    "DEFAULT_OVERSAMPLE",
    "DEFAULT_SEE_THROUGH_RADIUS",
    "MAX_DEFAULT_RAYS",
    "default_n_rays",
    "visibility_region",
]

#: Rays per cell of arc at d_max: ray spacing at d_max is res / DEFAULT_OVERSAMPLE.
DEFAULT_OVERSAMPLE = 4.0

#: The obstacle an object sits in is see-through within this distance of it [m].
DEFAULT_SEE_THROUGH_RADIUS = 0.25

_TIE = 1e-9  # fraction of a ray step within which a cell counts as half-way between two rays

#: Most rays :func:`visibility_region` casts by default (about 64 MB of angles and ranges):
#: a ``d_max`` that would need more, even after clamping it to the grid's extent, is refused.
MAX_DEFAULT_RAYS = 2**22


def default_n_rays(d_max: float, resolution: float, oversample: float = DEFAULT_OVERSAMPLE) -> int:
    """Number of uniform rays that reach every cell out to ``d_max``.

    ``ceil(oversample * 2 pi d_max / resolution)`` rounded up to a multiple of 8, at
    least 8.

    Examples
    --------
    >>> default_n_rays(5.0, 0.05)
    2520
    >>> default_n_rays(0.01, 0.05)
    8
    """
    d = check_positive("d_max", d_max, "m")
    res = check_positive("resolution", resolution, "m")
    f = check_positive("oversample", oversample)
    n = math.ceil(f * 2.0 * math.pi * d / res)
    return max(8, 8 * math.ceil(n / 8))


@dataclass(frozen=True, slots=True)
class _Support:
    """The obstacle an object's point p sits in, in a window of the grid at (r0, c0):
    ``clear``, its blocking cells within the see-through radius 8-connected to p's cell
    (they do not hide the object), and ``exposed``, the free cells the object is exposed
    to: the 4-connected free component, within the window, of the free cell nearest p.
    The window reaches two cells beyond the see-through radius, where rays leave
    ``clear``, and no farther: an obstacle against a wall is one blob with the wall, and
    the free space behind the wall joins the room's round the wall's end or through a
    door a metre away, so a wider window would let rays that cross the wall count as
    seeing the object (a television on a stand, seen from behind the wall it stands
    against). An object at the middle of a table that fits in the window is exposed all
    round (the free ring round the table is one component of the window); on a larger
    table, to the side nearest it."""

    r0: int
    c0: int
    clear: NDArray[np.bool_]
    free: NDArray[np.bool_]
    exposed: NDArray[np.bool_]
    radius: float

    def exit_ranges(
        self, grid: OccupancyGrid, p: NDArray[np.float64], angles: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Per ray from p: the distance [m] at which it leaves ``clear`` into a free cell
        that is not ``exposed`` (where it stops), else infinity."""
        res = grid.resolution
        s = np.arange(1, math.ceil(4.0 * (self.radius + 2.0 * res) / res) + 1) * (0.25 * res)
        ca, sa = np.cos(angles), np.sin(angles)
        pts = np.stack((p[0] + ca[:, None] * s[None, :], p[1] + sa[:, None] * s[None, :]), axis=-1)
        rc = grid.world_to_cell(pts.reshape(-1, 2))
        r, c = rc[:, 0] - self.r0, rc[:, 1] - self.c0
        h, w = self.clear.shape
        inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        rr, cc = np.where(inside, r, 0), np.where(inside, c, 0)
        shape = (len(angles), s.size)
        in_clear = (inside & self.clear[rr, cc]).reshape(shape)
        # Free cells of the window the object is not exposed to (the window's free cells
        # are its grid's: the window is the grid's data at (r0, c0)).
        hidden = (inside & self.free[rr, cc] & ~self.exposed[rr, cc]).reshape(shape)
        first = np.argmax(~in_clear, axis=1)  # the first sample out of the obstacle
        k = np.arange(len(angles))
        out = np.full(len(angles), np.inf)
        stop = ~in_clear[k, first] & hidden[k, first]
        out[stop] = s[first[stop]]
        return out

    def exit_point(
        self, grid: OccupancyGrid, p: NDArray[np.float64], toward: NDArray[np.float64]
    ) -> NDArray[np.float64] | None:
        """Where the segment from p toward ``toward`` leaves ``clear`` into free space the
        object is exposed to: that point [m]; None if it leaves into a blocking cell, into
        free space that is not exposed, or not within the window."""
        d = np.asarray(toward, dtype=np.float64) - p
        dist = float(np.hypot(d[0], d[1]))
        if dist == 0.0:
            return p.copy()
        res = grid.resolution
        s = np.arange(1, math.ceil(4.0 * (self.radius + 2.0 * res) / res) + 1) * (0.25 * res)
        s = s[s < dist]
        pts = p[None, :] + (s / dist)[:, None] * d[None, :]
        rc = grid.world_to_cell(pts)
        r, c = rc[:, 0] - self.r0, rc[:, 1] - self.c0
        h, w = self.clear.shape
        for j in range(len(s)):
            if not (0 <= r[j] < h and 0 <= c[j] < w):
                return None
            if self.clear[r[j], c[j]]:
                continue
            return pts[j] if self.free[r[j], c[j]] and self.exposed[r[j], c[j]] else None
        return np.asarray(toward, dtype=np.float64)  # the segment ends inside the obstacle


#: Cells of the window, beyond the see-through radius, in which an object's exposed free
#: space is found (:class:`_Support`): the cells a ray can leave the obstacle into.
_EXPOSED_MARGIN_CELLS = 2


def _object_support(
    grid: OccupancyGrid, p: NDArray[np.float64], radius: float, block_unknown: bool
) -> _Support | None:
    """The obstacle p sits in (:class:`_Support`), or None when p's cell does not block
    (or lies off the grid): then nothing near p is see-through."""
    prc = grid.world_to_cell(p)[0]
    if not grid.cell_inside(prc[None, :])[0]:
        return None
    data = np.asarray(grid.data)
    if not ((data[prc[0], prc[1]] != FREE) if block_unknown else (data[prc[0], prc[1]] == OCCUPIED)):
        return None
    res = grid.resolution
    half = math.ceil(radius / res) + _EXPOSED_MARGIN_CELLS
    h, w = grid.shape
    r0, r1 = max(int(prc[0]) - half, 0), min(int(prc[0]) + half + 1, h)
    c0, c1 = max(int(prc[1]) - half, 0), min(int(prc[1]) + half + 1, w)
    win = data[r0:r1, c0:c1]
    blocking = (win != FREE) if block_unknown else (win == OCCUPIED)
    rr, cc = np.mgrid[r0:r1, c0:c1]
    xy = grid.cell_to_world(np.column_stack((rr.ravel(), cc.ravel())))
    dist = np.hypot(xy[:, 0] - p[0], xy[:, 1] - p[1]).reshape(win.shape)
    pr, pc = int(prc[0]) - r0, int(prc[1]) - c0
    clear = np.zeros(win.shape, dtype=bool)
    clear[pr, pc] = True
    if radius > 0.0:
        near = blocking & (dist <= radius)
        near[pr, pc] = True
        labels, _ = ndi.label(near, structure=np.ones((3, 3), dtype=bool))
        clear |= labels == labels[pr, pc]
    free = win == FREE
    exposed = np.zeros(win.shape, dtype=bool)
    if free.any():
        comp, _ = ndi.label(free)
        nearest = np.unravel_index(int(np.argmin(np.where(free, dist, np.inf))), win.shape)
        exposed = comp == comp[nearest]
    return _Support(r0=r0, c0=c0, clear=clear, free=free, exposed=exposed, radius=float(radius))


def visibility_region(
    grid: OccupancyGrid,
    point_xy: ArrayLike,
    d_min: float,
    d_max: float,
    *,
    block_unknown: bool = True,
    see_through_radius: float = DEFAULT_SEE_THROUGH_RADIUS,
    n_rays: int | None = None,
) -> NDArray[np.bool_]:
    """The cells from which ``point_xy`` is visible within the sensing range.

    Parameters
    ----------
    grid : OccupancyGrid
        The map G_t (-1 unknown, 0 free, 1 occupied).
    point_xy : (2,) array_like
        The point p (the object's mean), world frame [m]; it may lie off the grid.
    d_min, d_max : float
        Sensing range [m], ``0 <= d_min <= d_max``, ``d_max > 0``; compared with the
        distance from p to each cell's centre. A ``d_max`` beyond the farthest cell centre
        of the grid is clamped to that distance (no cell lies farther, so the region is the
        same; the default ray count, and the memory, stay bounded by the grid).
    block_unknown : bool
        If True (default), unknown cells and the grid's edge block the line of sight
        too, as METHOD.md asks ("conservatively"); if False only occupied cells do.
    see_through_radius : float
        Cells of the obstacle that p lies in (blocking cells 8-connected to p's cell)
        whose centre is within this distance of p do not block [m], >= 0; the cell
        containing p never blocks (module docstring).
    n_rays : int, optional
        Number of rays, >= 8; default :func:`default_n_rays` ``(d_max, resolution)``.

    Returns
    -------
    (H, W) ndarray of bool
        True on the visible free cells in the annulus.

    Raises
    ------
    TypeError, ValueError
        On a non-grid, a bad point, range or ray count, or a ``d_max`` that needs more than
        :data:`MAX_DEFAULT_RAYS` rays (a point far off the grid).

    Notes
    -----
    Qian, Fu, Xiao, Section "Object Uncertainty Reduction" (uniform ray casting); the
    module docstring says how rays are turned into cells. Cost: ``n_rays`` exact grid
    walks of at most ``d_max / res`` cells each, plus O((d_max / res)^2) for the
    candidate cells, independent of the grid's size (besides one copy of the grid when
    p lies in an obstacle).

    Examples
    --------
    >>> import numpy as np
    >>> from semsearch.mapping import OccupancyGrid
    >>> data = np.zeros((5, 9), np.int8); data[:, 6] = 1        # a wall at column 6
    >>> g = OccupancyGrid(data=data, resolution=1.0)
    >>> visibility_region(g, [3.5, 2.5], 1.0, 3.0).astype(int)
    array([[0, 1, 1, 1, 1, 1, 0, 0, 0],
           [0, 1, 1, 1, 1, 1, 0, 0, 0],
           [1, 1, 1, 0, 1, 1, 0, 0, 0],
           [0, 1, 1, 1, 1, 1, 0, 0, 0],
           [0, 1, 1, 1, 1, 1, 0, 0, 0]])
    """
    grid = _check_grid(grid)
    p = as_float_array("point_xy", point_xy, (2,))
    lo = check_finite_scalar("d_min", d_min)
    hi = check_positive("d_max", d_max, "m")
    if lo < 0.0 or lo > hi:
        raise ValueError(f"d_min must lie in [0, d_max = {hi!r}] [m], got {d_min!r}")
    clear_r = check_finite_scalar("see_through_radius", see_through_radius)
    if clear_r < 0.0:
        raise ValueError(f"see_through_radius must be >= 0 [m], got {see_through_radius!r}")
    res = grid.resolution
    h, w = grid.shape
    corners = grid.cell_to_world(np.array([[0, 0], [0, w - 1], [h - 1, 0], [h - 1, w - 1]], dtype=np.intp))
    # Every cell centre lies in the corners' hull; the margin absorbs rounding.
    far = float(np.max(np.hypot(corners[:, 0] - p[0], corners[:, 1] - p[1]))) * (1.0 + 1e-9) + 1e-9 * res
    if hi > far:  # no cell centre lies farther: the same region, a bounded ray count
        hi = far
    if n_rays is None:
        n = default_n_rays(hi, res)
        if n > MAX_DEFAULT_RAYS:
            raise ValueError(
                f"d_max={d_max!r} m (clamped to {hi:.6g} m, the farthest cell of the grid from "
                f"point_xy) needs {n} rays, more than MAX_DEFAULT_RAYS={MAX_DEFAULT_RAYS}; "
                "pass n_rays= or a smaller d_max"
            )
    else:
        if isinstance(n_rays, bool) or not isinstance(n_rays, (int, np.integer)) or n_rays < 8:
            raise ValueError(f"n_rays must be an int >= 8, got {n_rays!r}")
        n = int(n_rays)

    out = np.zeros((h, w), dtype=bool)
    # Candidate window: every cell whose centre can lie within d_max of p.
    prc = grid.world_to_cell(p)[0]
    reach = math.ceil(max(hi, clear_r) / res) + 1
    r0, r1 = max(int(prc[0]) - reach, 0), min(int(prc[0]) + reach + 1, h)
    c0, c1 = max(int(prc[1]) - reach, 0), min(int(prc[1]) + reach + 1, w)
    if r0 >= r1 or c0 >= c1:
        return out
    rr, cc = np.mgrid[r0:r1, c0:c1]
    rc = np.column_stack((rr.ravel(), cc.ravel()))
    offset = grid.cell_to_world(rc) - p
    dist = np.hypot(offset[:, 0], offset[:, 1])

    data = np.asarray(grid.data)
    # Cells that must not block: p's own cell and, within see_through_radius of p, the
    # rest of the obstacle p sits in (blocking cells of that disc 8-connected to p's cell).
    support = _object_support(grid, p, clear_r, block_unknown)
    if support is not None:
        cleared = data.copy()
        sr, sc = np.nonzero(support.clear)
        cleared[sr + support.r0, sc + support.c0] = FREE
        cast_grid = grid.with_data(cleared)
    else:
        cast_grid = grid

    cand = (dist >= lo) & (dist <= hi) & (data[rc[:, 0], rc[:, 1]] == FREE)
    if not np.any(cand):
        return out
    step = 2.0 * math.pi / n
    angles = (np.arange(n) + 0.5) * step
    ranges = cast_rays(cast_grid, p, angles, hi + res, stop_at_unknown=bool(block_unknown))
    if support is not None:
        # A ray leaves the obstacle p sits in into free space the object is exposed to,
        # or stops where it leaves it (the far side of a wall the obstacle stands against).
        ranges = np.minimum(ranges, support.exit_ranges(grid, p, angles))

    d = dist[cand]
    theta = np.arctan2(offset[cand, 1], offset[cand, 0])
    f = np.mod(theta / step - 0.5, n)  # fractional ray index in [0, n)
    k0 = np.floor(f).astype(np.intp)
    frac = f - k0
    k0 %= n
    k1 = (k0 + 1) % n
    nearest = np.where(frac < 0.5, k0, k1)
    reach_k = ranges[nearest]
    tie = np.abs(frac - 0.5) <= _TIE
    if np.any(tie):  # half-way between two rays: both must reach the cell
        reach_k[tie] = np.minimum(ranges[k0[tie]], ranges[k1[tie]])
    vis = d <= reach_k
    sel = rc[cand][vis]
    out[sel[:, 0], sel[:, 1]] = True
    return out
