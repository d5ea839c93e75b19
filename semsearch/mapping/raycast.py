"""Ray casting and line of sight on occupancy grids (exact grid traversal).

Every ray or segment visits exactly the cells it passes through, in order (Amanatides
and Woo's DDA, in :mod:`semsearch.mapping._kernels`), so thin walls are never skipped
and no step size has to be tuned. The kernels work in the grid frame; these wrappers
take world coordinates and angles and handle the grid's origin and yaw
(:class:`~semsearch.mapping.grid.OccupancyGrid`).

Cell values: -1 unknown, 0 free, 1 occupied; off the grid counts as unknown.

The same kernel serves the simulator's range sensor, its object detector's line of
sight, the SLAM stand-in's log-odds mapping and the visibility region of goal forming
(Qian, Fu, Xiao, Section "Goal Forming and Reward Design": uniform rays from the object).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from semsearch._lazy import lazy_module
from semsearch._validation import _short, as_float_array, check_finite_scalar, check_positive
from semsearch.mapping.grid import OccupancyGrid

if TYPE_CHECKING:
    from semsearch.mapping import _kernels
else:  # numba is imported, and the kernels decorated, at the first call
    _kernels = lazy_module("semsearch.mapping._kernels")

__all__ = ["cast_rays", "integrate_scan", "line_of_sight", "lines_of_sight"]


def _check_grid(grid: Any) -> OccupancyGrid:
    if not isinstance(grid, OccupancyGrid):
        raise TypeError(f"grid must be an OccupancyGrid, got {_short(grid)} ({type(grid).__name__})")
    return grid


def _point_uv(grid: OccupancyGrid, name: str, xy: ArrayLike) -> tuple[float, float]:
    p = as_float_array(name, xy, (2,))
    uv = grid._to_grid_frame(p)
    return float(uv[0, 0]), float(uv[0, 1])


def _points_uv(grid: OccupancyGrid, name: str, xy: ArrayLike) -> NDArray[np.float64]:
    p = as_float_array(name, xy)
    if p.ndim == 1 and p.shape == (2,):
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2) or (2,) [m], got shape {p.shape}")
    return np.ascontiguousarray(grid._to_grid_frame(p))


def _rects_uv(grid: OccupancyGrid, rects: ArrayLike) -> NDArray[np.float64]:
    r = as_float_array("see_through", rects)
    if r.size == 0:
        return np.zeros((0, 6))
    if r.ndim == 1 and r.shape == (5,):
        r = r[None, :]
    if r.ndim != 2 or r.shape[1] != 5:
        raise ValueError(
            f"see_through rectangles must have shape (M, 5) (x, y, half_x, half_y, yaw), "
            f"got shape {r.shape}"
        )
    if np.any(r[:, 2:4] < 0.0):
        raise ValueError(f"see_through half sizes must be >= 0 [m], got {_short(r[:, 2:4].tolist())}")
    out = np.empty((r.shape[0], 6))
    out[:, :2] = grid._to_grid_frame(r[:, :2])
    out[:, 2:4] = r[:, 2:4]
    out[:, 4] = np.cos(r[:, 4] - grid.origin[2])
    out[:, 5] = np.sin(r[:, 4] - grid.origin[2])
    return out


def cast_rays(
    grid: OccupancyGrid,
    origin_xy: ArrayLike,
    angles: ArrayLike,
    max_range: float,
    *,
    stop_at_unknown: bool = False,
) -> NDArray[np.float64]:
    """Ranges of rays cast from one point until the first occupied cell.

    Parameters
    ----------
    grid : OccupancyGrid
        The map; its origin and yaw place it in the world.
    origin_xy : (2,) array_like
        Start of every ray, world frame [m]. It may lie off the grid.
    angles : (N,) array_like
        Ray directions in the world frame, counter-clockwise from +x [rad].
    max_range : float
        Longest range returned [m], > 0.
    stop_at_unknown : bool
        If True, unknown cells and the grid's edge stop a ray too (a ray starting off
        the grid then has range 0).

    Returns
    -------
    (N,) ndarray of float64
        Distance [m] from ``origin_xy`` to the boundary of the first blocking cell the
        ray enters (0 if it starts in one), or ``max_range`` when none lies within it.

    Notes
    -----
    Exact traversal (Amanatides-Woo DDA): every cell the ray crosses is tested, so the
    result is exact up to floating point, at any resolution.

    Examples
    --------
    >>> import numpy as np
    >>> from semsearch.mapping import OccupancyGrid
    >>> data = np.zeros((5, 10), np.int8); data[:, 7] = 1          # a wall at x in [0.7, 0.8)
    >>> g = OccupancyGrid(data=data, resolution=0.1)
    >>> cast_rays(g, [0.25, 0.25], [0.0, np.pi, np.pi / 2], 2.0).round(6).tolist()
    [0.45, 2.0, 2.0]
    >>> cast_rays(g, [0.25, 0.25], [np.pi / 2], 2.0, stop_at_unknown=True).round(6).tolist()
    [0.25]
    """
    g = _check_grid(grid)
    u0, v0 = _point_uv(g, "origin_xy", origin_xy)
    ang = as_float_array("angles", angles)
    if ang.ndim == 0:
        ang = ang[None]
    if ang.ndim != 1:
        raise ValueError(f"angles must have shape (N,) [rad], got shape {ang.shape}")
    rmax = check_positive("max_range", max_range, "m")
    grid_angles = np.ascontiguousarray(ang - g.origin[2])
    out = np.empty(grid_angles.shape[0], dtype=np.float64)
    _kernels.cast_rays(
        np.ascontiguousarray(g.data), u0, v0, grid_angles, g.resolution, rmax,
        bool(stop_at_unknown), out,
    )
    return out


def lines_of_sight(
    grid: OccupancyGrid,
    a_xy: ArrayLike,
    b_xy: ArrayLike,
    *,
    block_unknown: bool = False,
    see_through: ArrayLike | Sequence[ArrayLike] | None = None,
) -> NDArray[np.bool_]:
    """Which segments a_i-b_i cross no blocking cell.

    Parameters
    ----------
    grid : OccupancyGrid
        The map.
    a_xy, b_xy : (N, 2) or (2,) array_like
        Segment ends, world frame [m]; a (2,) end is shared by all segments.
    block_unknown : bool
        If True, unknown cells and leaving the grid block the segment too.
    see_through : (M, 5) array_like or sequence of N of them, optional
        Target rectangles ``(x, y, half_x, half_y, yaw)`` [m, m, m, m, rad], world
        frame: walking from ``a``, the segment is clear once it reaches a cell whose
        *centre* lies in one of them. One array applies to every segment; a sequence
        gives segment i its own. The simulator passes the footprints of an object and of
        the furniture it stands on, so that the object's own (occupied) footprint does
        not hide its centre.

    Returns
    -------
    (N,) ndarray of bool
        True when every cell the closed segment touches, from ``a``'s cell up to
        ``b``'s cell or the first see-through cell, is free (or unknown, unless
        ``block_unknown``). Off the grid counts as unknown.

    Examples
    --------
    >>> import numpy as np
    >>> from semsearch.mapping import OccupancyGrid
    >>> data = np.zeros((5, 10), np.int8); data[:, 5] = 1
    >>> g = OccupancyGrid(data=data, resolution=0.1)
    >>> lines_of_sight(g, [0.05, 0.25], [[0.45, 0.25], [0.95, 0.25]]).tolist()
    [True, False]
    >>> lines_of_sight(g, [0.05, 0.25], [0.95, 0.25], see_through=[0.55, 0.25, 0.1, 0.3, 0.0]).tolist()
    [True]
    """
    g = _check_grid(grid)
    a = _points_uv(g, "a_xy", a_xy)
    b = _points_uv(g, "b_xy", b_xy)
    n = max(a.shape[0], b.shape[0])
    if a.shape[0] not in (1, n) or b.shape[0] not in (1, n):
        raise ValueError(
            f"a_xy and b_xy must have the same number of points (or one of them 1), got "
            f"{a.shape[0]} and {b.shape[0]}"
        )
    a = np.ascontiguousarray(np.broadcast_to(a, (n, 2)))
    b = np.ascontiguousarray(np.broadcast_to(b, (n, 2)))
    if see_through is None:
        rects = np.zeros((0, 6))
        lo = np.zeros(n, dtype=np.intp)
        hi = lo
    elif isinstance(see_through, (list, tuple)) and len(see_through) > 0 and np.ndim(see_through[0]) == 2:
        if len(see_through) != n:
            raise ValueError(
                f"see_through must hold one (M_i, 5) array per segment ({n}), got {len(see_through)}"
            )
        parts = [_rects_uv(g, r) for r in see_through]
        rects = np.concatenate(parts)
        hi = np.cumsum([p.shape[0] for p in parts]).astype(np.intp)
        lo = np.concatenate(([0], hi[:-1])).astype(np.intp)
    else:
        rects = _rects_uv(g, see_through)  # type: ignore[arg-type]
        lo = np.zeros(n, dtype=np.intp)
        hi = np.full(n, rects.shape[0], dtype=np.intp)
    return _segments_clear(g, a, b, bool(block_unknown), rects, lo, hi)


def _segments_clear(
    g: OccupancyGrid, a: NDArray[np.float64], b: NDArray[np.float64], block_unknown: bool,
    rects: NDArray[np.float64], lo: NDArray[np.intp], hi: NDArray[np.intp],
) -> NDArray[np.bool_]:
    """:func:`lines_of_sight` of checked grid-frame ends ``a``, ``b`` (N, 2) and see-through
    rectangles already in the grid frame (:func:`_rects_uv`; segment i's are rows lo[i]:hi[i])."""
    out = np.empty(a.shape[0], dtype=np.bool_)
    _kernels.segments_clear(
        np.ascontiguousarray(g.data), a, b, g.resolution, block_unknown,
        np.ascontiguousarray(rects), lo, hi, out,
    )
    return out


def lines_of_sight_from(
    grid: OccupancyGrid, a_xy: ArrayLike, b_xy: ArrayLike, rects_uv: Sequence[NDArray[np.float64]],
    *, block_unknown: bool = False,
) -> NDArray[np.bool_]:
    """:func:`lines_of_sight` from one point ``a_xy`` with segment i's see-through rectangles
    given as :func:`_rects_uv` of ``grid`` made them (a caller with a fixed map, such as the
    simulator, converts its objects' footprints once)."""
    g = _check_grid(grid)
    b = _points_uv(g, "b_xy", b_xy)
    n = b.shape[0]
    if len(rects_uv) != n:
        raise ValueError(f"rects_uv must hold one array per segment ({n}), got {len(rects_uv)}")
    a1 = _points_uv(g, "a_xy", a_xy)
    if a1.shape[0] != 1:
        raise ValueError(f"a_xy must be one point (2,) [m], got {a1.shape[0]} points")
    a = np.ascontiguousarray(np.broadcast_to(a1, (n, 2)))
    counts = [r.shape[0] for r in rects_uv]
    hi = np.cumsum(counts).astype(np.intp)
    lo = (hi - np.asarray(counts, dtype=np.intp)).astype(np.intp)
    rects = np.concatenate(rects_uv) if n else np.zeros((0, 6))
    return _segments_clear(g, a, b, block_unknown, rects, lo, hi)


def line_of_sight(
    grid: OccupancyGrid,
    a_xy: ArrayLike,
    b_xy: ArrayLike,
    *,
    block_unknown: bool = False,
    see_through: ArrayLike | None = None,
) -> bool:
    """True when the segment a-b crosses no blocking cell (:func:`lines_of_sight` for one).

    Examples
    --------
    >>> import numpy as np
    >>> from semsearch.mapping import OccupancyGrid
    >>> g = OccupancyGrid(data=np.array([[0, 1, 0]], np.int8), resolution=1.0)
    >>> line_of_sight(g, [0.5, 0.5], [2.5, 0.5]), line_of_sight(g, [0.5, 0.5], [0.9, 0.5])
    (False, True)
    """
    a = as_float_array("a_xy", a_xy, (2,))
    b = as_float_array("b_xy", b_xy, (2,))
    return bool(lines_of_sight(grid, a, b, block_unknown=block_unknown, see_through=see_through)[0])


def integrate_scan(
    logodds: NDArray[np.float32],
    grid: OccupancyGrid,
    origin_xy: ArrayLike,
    angles: ArrayLike,
    ranges: ArrayLike,
    max_range: float,
    *,
    l_free: float = -0.4,
    l_occ: float = 0.85,
    l_min: float = -2.0,
    l_max: float = 3.5,
    mark: NDArray[np.int8] | None = None,
) -> int:
    """Add one range scan to a log-odds occupancy map, **in place**.

    Parameters
    ----------
    logodds : (H, W) ndarray of float32
        The map's log-odds, C-contiguous and writable, geometry of ``grid``; updated in
        place (the caller owns it).
    grid : OccupancyGrid
        Gives the geometry (shape, resolution, origin); its cell values are not used.
    origin_xy : (2,) array_like
        Sensor position, world frame [m].
    angles : (N,) array_like
        Beam directions, world frame [rad].
    ranges : (N,) array_like
        Measured ranges [m]; ``>= max_range`` means no return (free up to max_range),
        NaN or negative beams are skipped.
    max_range : float
        The sensor's maximum range [m].
    l_free, l_occ : float
        Log-odds added to crossed cells and to the end cell of a return.
    l_min, l_max : float
        Clamp of the log-odds (keeps the map able to change its mind).
    mark : (H, W) ndarray of int8, optional
        All-zero scratch (left all zero); pass one to avoid an allocation per scan.

    Returns
    -------
    int
        Number of cells updated (each at most once per scan; occupied wins).

    Examples
    --------
    >>> import numpy as np
    >>> from semsearch.mapping import OccupancyGrid
    >>> g = OccupancyGrid(data=np.zeros((1, 10), np.int8), resolution=0.1)
    >>> lo = np.zeros((1, 10), np.float32)
    >>> integrate_scan(lo, g, [0.05, 0.05], [0.0], [0.52], 2.0)
    6
    >>> lo.round(2).tolist()
    [[-0.4, -0.4, -0.4, -0.4, -0.4, 0.85, 0.0, 0.0, 0.0, 0.0]]
    """
    g = _check_grid(grid)
    if not isinstance(logodds, np.ndarray) or logodds.dtype != np.float32:
        raise TypeError(f"logodds must be a float32 ndarray, got {_short(logodds)}")
    if logodds.shape != g.shape or not logodds.flags.c_contiguous or not logodds.flags.writeable:
        raise ValueError(
            f"logodds must be a writable C-contiguous array of shape {g.shape}, got shape "
            f"{logodds.shape}"
        )
    u0, v0 = _point_uv(g, "origin_xy", origin_xy)
    ang = as_float_array("angles", angles, (None,))
    rng_arr = np.asarray(ranges, dtype=np.float64)
    if rng_arr.shape != ang.shape:
        raise ValueError(f"ranges must have shape {ang.shape} like angles, got shape {rng_arr.shape}")
    rmax = check_positive("max_range", max_range, "m")
    vals = [check_finite_scalar(n, v) for n, v in
            (("l_free", l_free), ("l_occ", l_occ), ("l_min", l_min), ("l_max", l_max))]
    if not vals[2] <= vals[3]:
        raise ValueError(f"l_min must be <= l_max, got l_min={vals[2]!r}, l_max={vals[3]!r}")
    if mark is None:
        mark = np.zeros(g.shape, dtype=np.int8)
    elif mark.shape != g.shape or mark.dtype != np.int8:
        raise ValueError(f"mark must be an int8 array of shape {g.shape}, got {mark.dtype} {mark.shape}")
    return int(
        _kernels.integrate_scan(
            logodds, mark, u0, v0, np.ascontiguousarray(ang - g.origin[2]),
            np.ascontiguousarray(rng_arr), g.resolution, rmax,
            vals[0], vals[1], vals[2], vals[3],
        )
    )
