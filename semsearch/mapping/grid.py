"""Occupancy grids and the world <-> cell transforms (the only place they are written).

Conventions (METHOD.md section 1, STYLE.md section 3):

- ``data`` is ``(H, W)`` int8 with the paper's values: -1 unknown, 0 free, 1 occupied.
- Row ``r`` grows with the grid's +y axis, column ``c`` with its +x axis; cell ``(0, 0)``
  has its lower-left corner at ``origin``. This is the memory order of
  ``nav_msgs/OccupancyGrid.data`` reshaped to ``(height, width)``; map_server *images*
  store the top row first (:mod:`semsearch.mapping.io` flips them).
- ``origin = (x, y, yaw)`` [m, m, rad] is the pose of the grid's lower-left corner in the
  world frame; a non-zero yaw rotates the whole grid counter-clockwise about it.
- ``col = floor(u / res)``, ``row = floor(v / res)`` where ``(u, v)`` is the point in the
  grid frame; :meth:`OccupancyGrid.cell_to_world` returns cell centres.
"""

from __future__ import annotations

import array
import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from semsearch._validation import as_float_array, check_positive, readonly

__all__ = [
    "FREE",
    "OCCUPIED",
    "UNKNOWN",
    "OccupancyGrid",
    "merge_grids",
    "quaternion_to_yaw",
    "ros_values_to_trinary",
    "yaw_to_quaternion",
]

UNKNOWN = -1
FREE = 0
OCCUPIED = 1


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw [rad] of a quaternion (rotation about +z), in (-pi, pi]."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """The quaternion ``(x, y, z, w)`` of a rotation by ``yaw`` [rad] about +z."""
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


def _check_thresholds(free_thresh: float, occupied_thresh: float) -> tuple[float, float]:
    free_t = float(free_thresh)
    occ_t = float(occupied_thresh)
    if not (math.isfinite(free_t) and 0.0 <= free_t <= 1.0):
        raise ValueError(f"free_thresh must lie in [0, 1], got {free_thresh!r}")
    if not (math.isfinite(occ_t) and 0.0 <= occ_t <= 1.0):
        raise ValueError(f"occupied_thresh must lie in [0, 1], got {occupied_thresh!r}")
    if free_t > occ_t:
        raise ValueError(
            f"free_thresh must be <= occupied_thresh, got free_thresh={free_t!r}, "
            f"occupied_thresh={occ_t!r}"
        )
    return free_t, occ_t


def _as_trinary(name: str, value: Any) -> NDArray[np.int8]:
    """``value`` as an (H, W) int8 array with values in {-1, 0, 1}; a view when possible."""
    if not isinstance(value, np.ndarray):
        raise TypeError(f"{name} must be a numpy array, got {type(value).__name__}")
    if value.ndim != 2:
        raise ValueError(f"{name} must be 2-D (H, W), got shape {value.shape}")
    if value.shape[0] < 1 or value.shape[1] < 1:
        raise ValueError(f"{name} must have at least one cell, got shape {value.shape}")
    if not np.issubdtype(value.dtype, np.integer):
        raise TypeError(
            f"{name} must have an integer dtype with values in {{-1, 0, 1}}, got dtype {value.dtype}"
        )
    bad = (value < -1) | (value > 1)
    if np.any(bad):
        found = np.unique(value[bad])[:8].tolist()
        raise ValueError(
            f"{name} values must be -1 (unknown), 0 (free) or 1 (occupied), got {found}"
        )
    return value if value.dtype == np.int8 else value.astype(np.int8)


@dataclass(frozen=True, slots=True, kw_only=True)
class OccupancyGrid:
    """A tri-state occupancy grid with its pose in the world.

    Parameters
    ----------
    data : (H, W) ndarray of int
        -1 unknown, 0 free, 1 occupied. Stored as a read-only int8 view (copied only
        when the dtype differs); the caller's array is left writable.
    resolution : float
        Cell side [m/cell], finite and > 0.
    origin : (3,) array_like
        ``(x, y, yaw)`` of cell (0, 0)'s lower-left corner [m, m, rad].

    Examples
    --------
    >>> import numpy as np
    >>> g = OccupancyGrid(data=np.zeros((4, 6), np.int8), resolution=0.5, origin=(1.0, 2.0, 0.0))
    >>> g.world_to_cell([[1.1, 2.1], [3.9, 3.9]]).tolist()
    [[0, 0], [3, 5]]
    >>> g.cell_to_world([[0, 0]]).tolist()
    [[1.25, 2.25]]
    >>> g.shape, g.free_mask().sum()
    ((4, 6), np.int64(24))
    """

    data: NDArray[np.int8]
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "data", readonly(_as_trinary("data", self.data)))
        object.__setattr__(self, "resolution", check_positive("resolution", self.resolution, "m"))
        o = as_float_array("origin", self.origin, (3,))
        object.__setattr__(self, "origin", (float(o[0]), float(o[1]), float(o[2])))

    # -- shape -----------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)`` [cells]."""
        h, w = self.data.shape
        return (int(h), int(w))

    @property
    def height(self) -> int:
        """Number of rows H [cells]."""
        return int(self.data.shape[0])

    @property
    def width(self) -> int:
        """Number of columns W [cells]."""
        return int(self.data.shape[1])

    # -- masks -----------------------------------------------------------------------------
    def free_mask(self) -> NDArray[np.bool_]:
        """(H, W) bool, True where the cell is free."""
        return self.data == FREE

    def occupied_mask(self) -> NDArray[np.bool_]:
        """(H, W) bool, True where the cell is occupied."""
        return self.data == OCCUPIED

    def unknown_mask(self) -> NDArray[np.bool_]:
        """(H, W) bool, True where the cell is unknown."""
        return self.data == UNKNOWN

    def with_data(self, data: NDArray[Any]) -> OccupancyGrid:
        """A grid with the same geometry and new cell values."""
        return OccupancyGrid(data=data, resolution=self.resolution, origin=self.origin)

    # -- transforms ------------------------------------------------------------------------
    def _to_grid_frame(self, xy: ArrayLike) -> NDArray[np.float64]:
        pts = as_float_array("xy", xy)
        if pts.ndim == 1 and pts.shape == (2,):
            pts = pts[None, :]
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"xy must have shape (N, 2) [m], got shape {pts.shape}")
        ox, oy, yaw = self.origin
        d = pts - np.array([ox, oy])
        if yaw == 0.0:
            return d
        c, s = math.cos(yaw), math.sin(yaw)
        # Rotate by -yaw: world offsets into the grid's axes.
        return np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))

    def world_to_cell(self, xy: ArrayLike) -> NDArray[np.intp]:
        """Cells ``(N, 2)`` (row, col) that contain the world points ``xy`` (N, 2) [m].

        Points off the grid get indices outside ``[0, H) x [0, W)``; use :meth:`contains`
        to mask them. A single point of shape (2,) is treated as (1, 2).
        """
        uv = self._to_grid_frame(xy)
        col = np.floor(uv[:, 0] / self.resolution)
        row = np.floor(uv[:, 1] / self.resolution)
        return np.column_stack((row, col)).astype(np.intp)

    def cell_to_world(self, rc: ArrayLike) -> NDArray[np.float64]:
        """World coordinates ``(N, 2)`` [m] of the centres of cells ``rc`` (N, 2) (row, col)."""
        cells = np.asarray(rc)
        if cells.ndim == 1 and cells.shape == (2,):
            cells = cells[None, :]
        if cells.ndim != 2 or cells.shape[1] != 2:
            raise ValueError(f"rc must have shape (N, 2) (row, col), got shape {cells.shape}")
        if not np.issubdtype(cells.dtype, np.integer):
            raise TypeError(f"rc must hold integer cell indices, got dtype {cells.dtype}")
        u = (cells[:, 1].astype(np.float64) + 0.5) * self.resolution
        v = (cells[:, 0].astype(np.float64) + 0.5) * self.resolution
        ox, oy, yaw = self.origin
        if yaw == 0.0:
            return np.column_stack((ox + u, oy + v))
        c, s = math.cos(yaw), math.sin(yaw)
        return np.column_stack((ox + c * u - s * v, oy + s * u + c * v))

    def cell_inside(self, rc: ArrayLike) -> NDArray[np.bool_]:
        """(N,) bool: which cells ``rc`` (N, 2) lie on the grid."""
        cells = np.asarray(rc).reshape(-1, 2)
        h, w = self.shape
        return (cells[:, 0] >= 0) & (cells[:, 0] < h) & (cells[:, 1] >= 0) & (cells[:, 1] < w)

    def contains(self, xy: ArrayLike) -> NDArray[np.bool_]:
        """(N,) bool: which world points ``xy`` (N, 2) [m] fall on the grid."""
        return self.cell_inside(self.world_to_cell(xy))

    # -- ROS -------------------------------------------------------------------------------
    @classmethod
    def from_ros(
        cls, msg: Any, *, occupied_thresh: float = 0.65, free_thresh: float = 0.25
    ) -> OccupancyGrid:
        """Build a grid from anything shaped like ``nav_msgs/msg/OccupancyGrid``.

        Duck typed: ``msg.info.resolution``, ``msg.info.width``, ``msg.info.height``,
        ``msg.info.origin.position.{x, y}``, ``msg.info.origin.orientation.{x, y, z, w}``
        and ``msg.data`` (row-major, -1 unknown, 0..100 occupancy percent). No ROS
        installation is needed.

        A cell with value ``v`` is occupied when ``v / 100 > occupied_thresh``, free when
        ``v / 100 < free_thresh`` and unknown otherwise (and when ``v == -1``), the rule
        map_server applies to image pixels. The defaults are those of nav2's map files.

        Raises
        ------
        ValueError
            If a field is missing, or the sizes or values are inconsistent.
        """
        free_t, occ_t = _check_thresholds(free_thresh, occupied_thresh)
        try:
            info = msg.info
            resolution = info.resolution
            width = int(info.width)
            height = int(info.height)
            pos = info.origin.position
            ori = info.origin.orientation
            ox, oy = float(pos.x), float(pos.y)
            qx, qy, qz, qw = float(ori.x), float(ori.y), float(ori.z), float(ori.w)
            raw = msg.data
        except AttributeError as exc:
            raise ValueError(
                f"msg must look like nav_msgs/OccupancyGrid (info.resolution, info.width, "
                f"info.height, info.origin.position, info.origin.orientation, data): {exc}"
            ) from exc
        if width < 1 or height < 1:
            raise ValueError(f"msg.info.width and height must be >= 1, got {width}x{height}")
        norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
        if not math.isfinite(norm) or norm < 1e-9:
            raise ValueError(f"msg.info.origin.orientation must be a unit quaternion, got {(qx, qy, qz, qw)}")
        if abs(qx) > 1e-6 * norm or abs(qy) > 1e-6 * norm:
            raise ValueError(
                "msg.info.origin.orientation must be a rotation about +z only (a 2-D map), "
                f"got quaternion {(qx, qy, qz, qw)}"
            )
        values = np.asarray(raw)
        if values.dtype.kind not in "iu":
            # ROS 2 python messages hand out array.array('b') or lists; both convert to int.
            values = np.asarray(raw, dtype=np.int64)
        values = values.astype(np.int16).reshape(-1)
        if values.size != width * height:
            raise ValueError(
                f"msg.data must have width*height = {width * height} entries, got {values.size}"
            )
        bad = (values < -1) | (values > 100)
        if np.any(bad):
            raise ValueError(
                f"msg.data values must be -1 or 0..100, got {np.unique(values[bad])[:8].tolist()}"
            )
        data = ros_values_to_trinary(values.reshape(height, width), free_t, occ_t)
        yaw = quaternion_to_yaw(qx / norm, qy / norm, qz / norm, qw / norm)
        return cls(data=data, resolution=resolution, origin=(ox, oy, yaw))

    def to_ros(self, msg: Any = None) -> Any:
        """The fields of a ``nav_msgs/msg/OccupancyGrid`` as plain Python/numpy values.

        Returns a nested :class:`types.SimpleNamespace` with ``info.resolution``,
        ``info.width``, ``info.height``, ``info.origin.position.{x, y, z}``,
        ``info.origin.orientation.{x, y, z, w}`` and ``data`` ((H*W,) int8: -1, 0, 100).
        When ``msg`` is given (for example an rclpy ``OccupancyGrid()``), its fields are
        filled in place instead and ``msg`` is returned; ``data`` keeps the array type the
        message holds (``array.array`` for rclpy, a numpy array for rosbags, else a list);
        ``header`` and ``info.map_load_time`` are left to the caller.
        """
        values = np.where(self.data == OCCUPIED, 100, self.data).astype(np.int8).reshape(-1)
        qx, qy, qz, qw = yaw_to_quaternion(self.origin[2])
        if msg is None:
            position = SimpleNamespace(x=self.origin[0], y=self.origin[1], z=0.0)
            orientation = SimpleNamespace(x=qx, y=qy, z=qz, w=qw)
            info = SimpleNamespace(
                resolution=self.resolution,
                width=self.width,
                height=self.height,
                origin=SimpleNamespace(position=position, orientation=orientation),
            )
            return SimpleNamespace(info=info, data=values)
        msg.info.resolution = float(self.resolution)
        msg.info.width = self.width
        msg.info.height = self.height
        msg.info.origin.position.x = self.origin[0]
        msg.info.origin.position.y = self.origin[1]
        msg.info.origin.position.z = 0.0
        msg.info.origin.orientation.x = qx
        msg.info.origin.orientation.y = qy
        msg.info.origin.orientation.z = qz
        msg.info.origin.orientation.w = qw
        msg.data = _sequence_like(getattr(msg, "data", None), values)
        return msg


def _sequence_like(proto: Any, values: NDArray[Any]) -> Any:
    """``values`` in the array type of ``proto``: numpy array, ``array.array`` or list."""
    if isinstance(proto, np.ndarray):
        return np.ascontiguousarray(values, dtype=proto.dtype)
    if isinstance(proto, array.array):
        out = array.array(proto.typecode)
        out.frombytes(np.ascontiguousarray(values, dtype=np.dtype(proto.typecode)).tobytes())
        return out
    return values.tolist()


def ros_values_to_trinary(
    values: NDArray[Any], free_thresh: float, occupied_thresh: float
) -> NDArray[np.int8]:
    """Occupancy percent (-1 unknown, 0..100) to the paper's {-1, 0, 1}.

    Occupied where ``v / 100 > occupied_thresh``, free where ``v / 100 < free_thresh``
    (and ``v >= 0``), unknown elsewhere.
    """
    v = np.asarray(values, dtype=np.float64)
    out = np.full(v.shape, UNKNOWN, dtype=np.int8)
    known = v >= 0
    p = v / 100.0
    out[known & (p > occupied_thresh)] = OCCUPIED
    out[known & (p < free_thresh)] = FREE
    return out


#: Largest misalignment of two grids' cell lattices [cells] that :func:`merge_grids` treats
#: as aligned (copying cells; otherwise it samples the saved grid at the live cell centres).
_ALIGN_TOL = 1e-6


def merge_grids(saved: OccupancyGrid, live: OccupancyGrid, *, extent: str = "union") -> OccupancyGrid:
    """A saved map and a live SLAM map of the same world frame, merged: live cells win.

    Every cell the live grid knows (free or occupied) keeps its live value; a cell the
    live grid does not know (unknown, or outside the live grid) takes the saved grid's
    value there. This is how a robot that relocalizes in a saved map plans through space
    it mapped on an earlier mission but has not seen again on this one, while what its
    sensors see now (a door closed since, a chair moved) overrides the memory.

    Parameters
    ----------
    saved : OccupancyGrid
        The map of an earlier mission, in the same world frame as ``live`` (any origin,
        extent, resolution and yaw).
    live : OccupancyGrid
        This mission's SLAM map.
    extent : {"union", "live"}
        ``"union"`` (default): the result covers both grids, on the live grid's cell
        lattice (its resolution and yaw, its origin moved by whole cells); ``"live"``: the
        result has exactly the live grid's geometry (saved cells outside it are dropped).

    Returns
    -------
    OccupancyGrid
        The merged map on the live grid's lattice. When both grids share the resolution
        and yaw and their origins differ by whole cells (a saved map reloaded by the same
        SLAM), cells are copied; otherwise each result cell takes the saved value at its
        centre (nearest-cell resampling; separable, by rows and columns, when the yaws are
        equal).

    Raises
    ------
    TypeError
        If ``saved`` or ``live`` is not an OccupancyGrid.
    ValueError
        If ``extent`` is not ``"union"`` or ``"live"``, or the union would exceed 4e8 cells.

    Notes
    -----
    Cost: one pass over the result's cells (about 2 ms for 1000 x 1000 aligned cells,
    ``benchmarks/bench_lifelong.py``). The result is a new grid; neither input changes.

    Examples
    --------
    >>> import numpy as np
    >>> saved = OccupancyGrid(data=np.array([[0, 1, 0]], np.int8), resolution=1.0)
    >>> live = OccupancyGrid(data=np.array([[-1, 0]], np.int8), resolution=1.0, origin=(1.0, 0.0, 0.0))
    >>> m = merge_grids(saved, live)
    >>> m.data.tolist(), m.origin
    ([[0, 1, 0]], (0.0, 0.0, 0.0))
    >>> merge_grids(saved, live, extent="live").data.tolist()
    [[1, 0]]
    """
    if not isinstance(saved, OccupancyGrid):
        raise TypeError(f"saved must be an OccupancyGrid, got {type(saved).__name__}")
    if not isinstance(live, OccupancyGrid):
        raise TypeError(f"live must be an OccupancyGrid, got {type(live).__name__}")
    if extent not in ("union", "live"):
        raise ValueError(f"extent must be 'union' or 'live', got {extent!r}")
    res = live.resolution
    hl, wl = live.shape
    hs, ws = saved.shape
    # The saved grid's corners in the live grid frame [cells].
    su, sv = saved.resolution * ws, saved.resolution * hs
    corners = np.array([[0.0, 0.0], [su, 0.0], [su, sv], [0.0, sv]])
    sy = saved.origin[2]
    c, s = math.cos(sy), math.sin(sy)
    world = np.column_stack((saved.origin[0] + c * corners[:, 0] - s * corners[:, 1],
                             saved.origin[1] + s * corners[:, 0] + c * corners[:, 1]))
    uv = live._to_grid_frame(world) / res
    aligned = (
        math.isclose(saved.resolution, res, rel_tol=1e-9)
        and saved.origin[2] == live.origin[2]
        and bool(np.all(np.abs(uv[0] - np.round(uv[0])) <= _ALIGN_TOL))
    )
    if extent == "live":
        r0, c0, r1, c1 = 0, 0, hl, wl
    else:
        lo = np.floor(uv.min(axis=0) + _ALIGN_TOL)
        hi = np.ceil(uv.max(axis=0) - _ALIGN_TOL)
        c0, r0 = min(0, int(lo[0])), min(0, int(lo[1]))
        c1, r1 = max(wl, int(hi[0])), max(hl, int(hi[1]))
        if (r1 - r0) * (c1 - c0) > 400_000_000:
            raise ValueError(
                f"the union of saved {saved.shape} and live {live.shape} grids would have "
                f"{r1 - r0}x{c1 - c0} cells; expected at most 4e8 (are they in the same frame?)"
            )
    out = np.full((r1 - r0, c1 - c0), UNKNOWN, dtype=np.int8)
    out[-r0 : -r0 + hl, -c0 : -c0 + wl] = live.data
    if aligned:
        dc, dr = int(np.rint(uv[0, 0])), int(np.rint(uv[0, 1]))  # saved cell (0, 0) in live cells
        a, b = max(dr, r0), min(dr + hs, r1)
        e, f = max(dc, c0), min(dc + ws, c1)
        if a < b and e < f:
            win = out[a - r0 : b - r0, e - c0 : f - c0]
            np.copyto(win, saved.data[a - dr : b - dr, e - dc : f - dc], where=win == UNKNOWN)
    elif saved.origin[2] == live.origin[2]:
        # Parallel axes: the nearest saved row and column of each result row and column.
        d = saved._to_grid_frame(np.array([live.origin[:2]]))[0]  # live origin, saved frame [m]
        cs = np.floor((d[0] + (np.arange(c0, c1) + 0.5) * res) / saved.resolution).astype(np.intp)
        rs = np.floor((d[1] + (np.arange(r0, r1) + 0.5) * res) / saved.resolution).astype(np.intp)
        okc = (cs >= 0) & (cs < ws)
        okr = (rs >= 0) & (rs < hs)
        if okc.any() and okr.any():
            sub = out[np.ix_(okr, okc)]
            np.copyto(sub, saved.data[np.ix_(rs[okr], cs[okc])], where=sub == UNKNOWN)
            out[np.ix_(okr, okc)] = sub
    else:
        rr, cc = np.nonzero(out == UNKNOWN)
        if rr.size:
            u = (cc + c0 + 0.5) * res
            v = (rr + r0 + 0.5) * res
            ox, oy, ly = live.origin
            cl, sl = math.cos(ly), math.sin(ly)
            xy = np.column_stack((ox + cl * u - sl * v, oy + sl * u + cl * v))
            src = saved.world_to_cell(xy)
            ok = saved.cell_inside(src)
            out[rr[ok], cc[ok]] = saved.data[src[ok, 0], src[ok, 1]]
    ox, oy, ly = live.origin
    du, dv = c0 * res, r0 * res
    cl, sl = math.cos(ly), math.sin(ly)
    origin = (ox + cl * du - sl * dv, oy + sl * du + cl * dv, ly) if (r0 or c0) else live.origin
    return OccupancyGrid(data=out, resolution=res, origin=origin)
