"""Maps that outlive missions: what this mission has seen, and where a remembered object is seen from.

A robot that relocalizes in a saved map knows the whole house from the first frame, so
its grid has no frontiers (no free cell borders unknown space), yet it has not *looked*
anywhere yet: a remembered object may have moved, and an object the earlier mission never
saw may stand in any room. :class:`MissionCoverage` keeps the cells the range scans of
this mission have swept (each beam up to its return, or up to ``reach`` when it returns
nothing nearer), and :meth:`MissionCoverage.view` gives the map with every other cell
unknown. Frontier detection on that view finds the edges of what this mission has seen,
as it would on a map built from scratch, while planning keeps the whole known map to
drive through.

A remembered object often sits amid cells no mission has seen: the inside of the
furniture it stands on, which range scans only ever see the surface of. The conservative
visibility region (unknown cells block sight) is then empty, and the robot could not plan
a look at it. :func:`remembered_visibility_region` lets the unknown cells near the object
(within ``radius``) be seen through, and no others: walls and furniture still hide it,
and unknown space farther away (an unmapped wall) still blocks.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from semsearch._validation import _short, as_float_array, check_positive
from semsearch.mapping.grid import FREE, UNKNOWN, OccupancyGrid, merge_grids
from semsearch.mapping.raycast import integrate_scan
from semsearch.mapping.visibility import visibility_region

__all__ = ["DEFAULT_REMEMBERED_RADIUS", "MissionCoverage", "remembered_visibility_region"]

#: Unknown cells this close to a remembered object do not hide it [m]: the half-depth of
#: the furniture it stands on (a TV stand, a counter) plus a cell or two.
DEFAULT_REMEMBERED_RADIUS = 0.75


def remembered_visibility_region(
    grid: OccupancyGrid, point_xy: ArrayLike, d_min: float, d_max: float,
    *, radius: float = DEFAULT_REMEMBERED_RADIUS,
) -> NDArray[np.bool_]:
    """The free cells of ``grid`` that see ``point_xy`` when the unknown cells within
    ``radius`` [m] of it are transparent (module docstring).

    It is :func:`~semsearch.mapping.visibility.visibility_region` (same ``d_min``,
    ``d_max`` [m]) on a copy of ``grid`` whose unknown cells with centres within
    ``radius`` of the point are made free, restricted to the cells free in ``grid``.

    Examples
    --------
    >>> data = np.zeros((5, 12), np.int8); data[:, 3:7] = -1   # an unmapped cabinet
    >>> g = OccupancyGrid(data=data, resolution=0.25)
    >>> p = [1.0, 0.6]                                           # a cup on it
    >>> bool(visibility_region(g, p, 0.1, 2.0)[2, 9])
    False
    >>> bool(remembered_visibility_region(g, p, 0.1, 2.0)[2, 9])
    True
    """
    if not isinstance(grid, OccupancyGrid):
        raise TypeError(f"grid must be an OccupancyGrid, got {_short(grid)}")
    p = as_float_array("point_xy", point_xy, (2,))
    r = check_positive("radius", radius, "m")
    rc = grid.world_to_cell(p[None, :])[0]
    k = int(np.ceil(r / grid.resolution)) + 1
    h, w = grid.shape
    r0, r1 = max(0, int(rc[0]) - k), min(h, int(rc[0]) + k + 1)
    c0, c1 = max(0, int(rc[1]) - k), min(w, int(rc[1]) + k + 1)
    data = grid.data
    if r0 < r1 and c0 < c1:
        rr, cc = np.mgrid[r0:r1, c0:c1]
        ctr = grid.cell_to_world(np.column_stack((rr.ravel(), cc.ravel()))).reshape(r1 - r0, c1 - c0, 2)
        near = np.hypot(ctr[..., 0] - p[0], ctr[..., 1] - p[1]) <= r
        win = data[r0:r1, c0:c1]
        if np.any(near & (win == UNKNOWN)):
            data = data.copy()
            data[r0:r1, c0:c1][near & (win == UNKNOWN)] = FREE
    region = visibility_region(grid.with_data(data), p, d_min, d_max)
    return np.asarray(region & (grid.data == FREE))


class MissionCoverage:
    """The cells the range scans of one mission have swept.

    Parameters
    ----------
    reach : float
        How far a beam counts as having looked [m], > 0: a beam sweeps the cells up to its
        return or up to ``reach``, whichever is nearer (use the detector's range: farther
        cells were mapped but not searched).
    fov : float
        Only beams within ``fov / 2`` of the heading count [rad], in (0, 2 pi] (use the
        detector's field of view: a 360 degree scan maps what the camera never faced).

    Examples
    --------
    >>> g = OccupancyGrid(data=np.zeros((1, 10), np.int8), resolution=0.1)
    >>> cov = MissionCoverage(reach=0.42)
    >>> cov.update(g, [0.05, 0.05, 0.0], [0.0], [np.nan])
    >>> cov.view(g).data.tolist()
    [[0, 0, 0, 0, 0, -1, -1, -1, -1, -1]]
    """

    def __init__(self, reach: float, fov: float = 2.0 * math.pi) -> None:
        self.reach = check_positive("reach", reach, "m")
        self.fov = check_positive("fov", fov, "rad")
        if self.fov > 2.0 * math.pi + 1e-12:
            raise ValueError(f"fov must be <= 2 pi [rad], got {fov!r}")
        self._swept: NDArray[np.float32] | None = None
        self._geometry: OccupancyGrid | None = None
        self._mark: NDArray[np.int8] | None = None
        # view()'s last result, for the grid it was made from and the swept array's version
        # then (one more per scan or re-fit; a replan asks for the same view per goal).
        self._version = 0
        self._view: tuple[OccupancyGrid, int, OccupancyGrid] | None = None

    def _fit(self, grid: OccupancyGrid) -> NDArray[np.float32]:
        """The swept array on ``grid``'s geometry (carried over when the geometry changed)."""
        g = self._geometry
        if (
            self._swept is not None
            and g is not None
            and g.shape == grid.shape
            and g.origin == grid.origin
            and g.resolution == grid.resolution
        ):
            return self._swept
        swept = np.zeros(grid.shape, np.float32)
        if self._swept is not None and g is not None:
            old = g.with_data(np.where(self._swept > 0.0, FREE, UNKNOWN).astype(np.int8))
            empty = grid.with_data(np.full(grid.shape, UNKNOWN, np.int8))
            swept[merge_grids(old, empty, extent="live").data == FREE] = 1.0
        self._swept, self._geometry = swept, grid
        self._mark = np.zeros(grid.shape, np.int8)
        self._version += 1
        return swept

    def update(self, grid: OccupancyGrid, pose: ArrayLike, angles: Any, ranges: Any) -> None:
        """Add one scan taken at ``pose`` (x [m], y [m], yaw [rad]): beam ``angles`` in the
        robot frame [rad], ``ranges`` [m] (NaN: no return)."""
        if not isinstance(grid, OccupancyGrid):
            raise TypeError(f"grid must be an OccupancyGrid, got {_short(grid)}")
        p = as_float_array("pose", pose, (3,))
        ang = as_float_array("angles", angles, (None,))
        r = np.asarray(ranges, dtype=np.float64)
        if r.shape != ang.shape:
            raise ValueError(f"ranges must have the shape of angles {ang.shape}, got {r.shape}")
        swept = self._fit(grid)
        self._version += 1
        keep = np.abs(np.angle(np.exp(1j * ang))) <= 0.5 * self.fov + 1e-12
        r = np.where(np.isnan(r) | (r > self.reach), self.reach, r)[keep]
        integrate_scan(swept, grid, p[:2], ang[keep] + p[2], r, self.reach,
                       l_free=1.0, l_occ=1.0, l_min=0.0, l_max=1.0, mark=self._mark)

    def snapshot(self) -> MissionCoverage:
        """An independent copy (the agent's planning thread reads one while scans go on)."""
        out = MissionCoverage(self.reach, self.fov)
        out._geometry = self._geometry
        out._swept = None if self._swept is None else self._swept.copy()
        out._mark = None if self._mark is None else self._mark.copy()
        out._version = self._version
        return out

    def mask(self, grid: OccupancyGrid) -> NDArray[np.bool_]:
        """(H, W) bool on ``grid``'s geometry: the cells swept so far."""
        return np.asarray(self._fit(grid) > 0.0)

    def swept(self, grid: OccupancyGrid, cells: Any) -> NDArray[np.bool_]:
        """(N,) bool: which of the ``(N, 2)`` (row, col) ``cells`` of ``grid`` were swept so far
        (cells off the grid: False). Costs N, not the grid's size (unless its geometry changed)."""
        rc = np.asarray(cells, dtype=np.intp).reshape(-1, 2)
        arr = self._fit(grid)
        h, w = arr.shape
        inside = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
        out = np.zeros(len(rc), dtype=bool)
        out[inside] = arr[rc[inside, 0], rc[inside, 1]] > 0.0
        return out

    def swept_window(self, grid: OccupancyGrid, rows: slice, cols: slice) -> NDArray[np.bool_]:
        """:meth:`mask` inside one window ``grid.data[rows, cols]`` (costs the window's size,
        unless the geometry changed)."""
        return np.asarray(self._fit(grid)[rows, cols] > 0.0)

    def view(self, grid: OccupancyGrid) -> OccupancyGrid:
        """``grid`` with every cell this mission has not swept set unknown."""
        last = self._view
        if last is not None and last[0] is grid and last[1] == self._version:
            return last[2]
        out = grid.with_data(np.where(self.mask(grid), grid.data, np.int8(UNKNOWN)))
        self._view = (grid, self._version, out)
        return out
