"""Conformance checkers for user plug-ins (STYLE.md section 1, point 5).

Each ``check_*`` runs a plug-in on small built-in maps and raises ``TypeError`` (wrong
types) or ``ValueError`` (wrong shapes or values) naming what failed; it returns None when
the plug-in conforms. Like Gymnasium's ``gymnasium/utils/env_checker.py``: run it once in
your own test suite.

- :func:`check_frontier_detector` for :class:`semsearch.protocols.FrontierDetector`;
- :func:`check_visibility_model` for :class:`semsearch.protocols.VisibilityModel`;
- :func:`check_reward_builder` for :class:`semsearch.protocols.RewardBuilder`.

Examples
--------
>>> from semsearch.mapping.frontiers import detect_frontiers
>>> from semsearch.mapping.visibility import visibility_region
>>> from semsearch.planning.rewards import gaussian_reward
>>> check_frontier_detector(detect_frontiers)
>>> check_visibility_model(visibility_region)
>>> check_reward_builder(gaussian_reward)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from semsearch._validation import _short, check_rng
from semsearch.mapping.frontiers import FrontierEdge
from semsearch.mapping.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from semsearch.protocols import FrontierDetector, RewardBuilder, VisibilityModel

__all__ = ["check_frontier_detector", "check_reward_builder", "check_visibility_model"]


# --------------------------------------------------------------------------- test maps


def _frontier_maps() -> list[tuple[OccupancyGrid, NDArray[np.int32] | None]]:
    """Small maps with frontiers of known extent, with and without rooms."""
    out: list[tuple[OccupancyGrid, NDArray[np.int32] | None]] = []
    # Two rooms split by a wall with a door; unknown space east and in a pocket.
    d = np.zeros((30, 40), np.int8)
    d[:, 30:] = UNKNOWN
    d[14, :30] = OCCUPIED
    d[14, 10:13] = FREE
    d[3:7, 3:7] = UNKNOWN
    d[0, :] = OCCUPIED
    rooms = np.zeros((30, 40), np.int32)
    rooms[:14, :30] = 1
    rooms[15:, :30] = 2
    out.append((OccupancyGrid(data=d, resolution=0.05, origin=(1.0, -2.0, 0.0)), rooms))
    out.append((OccupancyGrid(data=d, resolution=0.1, origin=(0.0, 0.0, 0.7)), None))
    # Nothing unknown: no frontier.
    out.append((OccupancyGrid(data=np.zeros((12, 9), np.int8), resolution=0.1), None))
    # Speckle: random cells, all frontier pieces small or large.
    rng = np.random.default_rng(12345)
    d3 = rng.choice(np.array([UNKNOWN, FREE, FREE, FREE, OCCUPIED], np.int8), size=(25, 35))
    out.append((OccupancyGrid(data=d3, resolution=0.2), np.ones((25, 35), np.int32) * 3))
    return out


def _visibility_maps() -> list[tuple[OccupancyGrid, NDArray[np.float64], float, float]]:
    """(grid, point_xy, d_min, d_max) cases; walls at known places."""
    out = []
    d = np.zeros((41, 41), np.int8)
    d[:, 25:27] = OCCUPIED  # a thick wall east of the point
    d[:5, :] = UNKNOWN
    g = OccupancyGrid(data=d, resolution=0.1, origin=(-2.0, -2.0, 0.0))
    out.append((g, np.array([0.05, 0.05]), 0.0, 1.5))
    out.append((g, np.array([0.05, 0.05]), 0.3, 2.5))
    open_space = OccupancyGrid(data=np.zeros((30, 30), np.int8), resolution=0.05)
    out.append((open_space, np.array([0.77, 0.71]), 0.1, 0.6))
    return out


# --------------------------------------------------------------------------- frontier detectors


def _check_edges(name: str, edges: Any, grid: OccupancyGrid, rooms: Any, min_size: int) -> list[FrontierEdge]:
    if isinstance(edges, (str, bytes)) or not isinstance(edges, Sequence):
        raise TypeError(f"{name} must return a sequence of FrontierEdge, got {_short(edges)}")
    h, w = grid.shape
    seen = np.zeros((h, w), dtype=bool)
    labels = {0} if rooms is None else {0, *np.unique(rooms).tolist()}
    for j, e in enumerate(edges):
        if not isinstance(e, FrontierEdge):
            raise TypeError(f"{name} returned {type(e).__name__} at index {j}, expected FrontierEdge")
        cells = e.cells
        if cells.dtype != np.intp or cells.ndim != 2 or cells.shape[1] != 2:
            raise ValueError(f"{name}: edge {j} cells must be (N, 2) intp, got {cells.dtype} {cells.shape}")
        if e.size != cells.shape[0] or e.size < min_size:
            raise ValueError(
                f"{name}: edge {j} has size {e.size} ({cells.shape[0]} cells); edges must have "
                f">= min_size = {min_size} cells"
            )
        inside = (cells[:, 0] >= 0) & (cells[:, 0] < h) & (cells[:, 1] >= 0) & (cells[:, 1] < w)
        if not inside.all():
            bad = cells[~inside][:3].tolist()
            raise ValueError(f"{name}: edge {j} has cells off the grid of shape {(h, w)}: {bad}")
        vals = np.asarray(grid.data)[cells[:, 0], cells[:, 1]]
        if np.any(vals != FREE):
            bad = cells[vals != FREE][:3].tolist()
            raise ValueError(f"{name}: edge {j} has cells that are not free, e.g. {bad}")
        if np.any(seen[cells[:, 0], cells[:, 1]]) or len({(int(r), int(c)) for r, c in cells}) != e.size:
            raise ValueError(f"{name}: edge {j} repeats a cell or shares cells with an earlier edge")
        seen[cells[:, 0], cells[:, 1]] = True
        if not np.all(np.isfinite(e.centroid)) or not np.all(np.isfinite(e.centroid_xy)):
            raise ValueError(f"{name}: edge {j} centroid must be finite, got {e.centroid.tolist()}")
        lo, hi = cells.min(axis=0) - 0.5, cells.max(axis=0) + 0.5
        if np.any(e.centroid < lo) or np.any(e.centroid > hi):
            raise ValueError(
                f"{name}: edge {j} centroid {e.centroid.tolist()} (row, col) lies outside its cells' "
                f"bounding box {lo.tolist()}..{hi.tolist()}"
            )
        if e.room_id not in labels:
            raise ValueError(f"{name}: edge {j} room_id {e.room_id} is not a label of rooms {sorted(labels)}")
    return list(edges)


def check_frontier_detector(detector: FrontierDetector) -> None:
    """Check that ``detector`` conforms to :class:`~semsearch.protocols.FrontierDetector`.

    Checks, on small built-in maps with and without rooms and at two ``min_size``
    values: a sequence of :class:`~semsearch.mapping.frontiers.FrontierEdge` comes back;
    cells are (N, 2) intp, on the grid, free, not repeated or shared between edges; sizes
    match and are at least ``min_size``; centroids are finite and inside their edge's
    bounding box; room ids are labels of ``rooms`` (0 without rooms); a map without
    unknown cells and a ``min_size`` larger than the grid give no edge; a map with
    unknown space gives at least one edge; the call is deterministic and leaves
    ``rooms`` unchanged.

    Raises
    ------
    TypeError, ValueError
        Naming the first failed check.

    Examples
    --------
    >>> from semsearch.mapping.frontiers import detect_frontiers, detect_frontiers_canny
    >>> check_frontier_detector(detect_frontiers_canny)
    >>> check_frontier_detector(lambda grid, rooms=None, min_size=15: [])
    Traceback (most recent call last):
    ...
    ValueError: detector found no frontier edge on a map with frontiers (min_size=1)
    """
    if not callable(detector):
        raise TypeError(f"detector must be callable, got {_short(detector)}")
    for k, (grid, rooms) in enumerate(_frontier_maps()):
        for min_size in (1, 15):
            arg = None if rooms is None else rooms.copy()
            first = _check_edges("detector", detector(grid, arg, min_size), grid, rooms, min_size)
            if rooms is not None and arg is not None and not np.array_equal(arg, rooms):
                raise ValueError("detector must not modify rooms")
            again = list(detector(grid, None if rooms is None else rooms.copy(), min_size))
            if len(again) != len(first) or any(a != b for a, b in zip(first, again)):
                raise ValueError(f"detector must be deterministic: map {k} gave different edges twice")
            has_unknown = bool(np.any(np.asarray(grid.data) == UNKNOWN))
            if not has_unknown and first:
                raise ValueError(f"detector found {len(first)} edges on map {k}, which has no unknown cell")
            if k == 0 and min_size == 1 and not first:
                raise ValueError(
                    "detector found no frontier edge on a map with frontiers (min_size=1)"
                )
        huge = grid.height * grid.width + 1
        if list(detector(grid, None, huge)):
            raise ValueError(f"detector returned edges with min_size={huge} > the number of cells")


# --------------------------------------------------------------------------- visibility models


def check_visibility_model(model: VisibilityModel) -> None:
    """Check that ``model`` conforms to :class:`~semsearch.protocols.VisibilityModel`.

    Checks, on small built-in maps: an (H, W) bool ndarray comes back; only free cells
    are visible; every visible cell's centre is within ``[d_min, d_max]`` of the point
    (half a cell diagonal of slack); nothing behind a two-cell-thick wall is visible;
    in open space most of the annulus (>= 90 % of its free cells) is visible; the call is
    deterministic.

    Raises
    ------
    TypeError, ValueError
        Naming the first failed check.

    Examples
    --------
    >>> import numpy as np
    >>> check_visibility_model(lambda grid, p, d_min, d_max: np.zeros(grid.shape, bool))
    Traceback (most recent call last):
    ...
    ValueError: model sees only 0.0 % of the free cells of the annulus in open space (expected >= 90 %)
    """
    if not callable(model):
        raise TypeError(f"model must be callable, got {_short(model)}")
    for k, (grid, p, d_min, d_max) in enumerate(_visibility_maps()):
        out = model(grid, p.copy(), d_min, d_max)
        if not isinstance(out, np.ndarray) or out.dtype != np.bool_:
            raise TypeError(f"model must return a bool ndarray, got {_short(out)}")
        if out.shape != grid.shape:
            raise ValueError(f"model must return the grid's shape {grid.shape}, got {out.shape}")
        data = np.asarray(grid.data)
        if np.any(out & (data != FREE)):
            bad = np.argwhere(out & (data != FREE))[:3].tolist()
            raise ValueError(f"model marks non-free cells visible on map {k}, e.g. {bad}")
        rc = np.argwhere(np.ones(grid.shape, bool))
        dist = np.hypot(*(grid.cell_to_world(rc) - p).T).reshape(grid.shape)
        slack = grid.resolution * np.sqrt(0.5)
        outside = out & ((dist < d_min - slack) | (dist > d_max + slack))
        if np.any(outside):
            bad = np.argwhere(outside)[:3].tolist()
            raise ValueError(
                f"model marks cells outside the range [{d_min}, {d_max}] m visible on map {k}, e.g. {bad}"
            )
        if k < 2:
            cols = np.arange(grid.width)
            behind = np.zeros(grid.shape, bool)
            behind[:, cols >= 27] = True
            if np.any(out & behind):
                raise ValueError(f"model sees through a wall on map {k}: {int((out & behind).sum())} cells")
        if k == 2:
            ring = (dist >= d_min + slack) & (dist <= d_max - slack) & (data == FREE)
            frac = float(out[ring].mean()) if ring.any() else 1.0
            if frac < 0.9:
                raise ValueError(
                    f"model sees only {100 * frac:.1f} % of the free cells of the annulus in open space "
                    "(expected >= 90 %)"
                )
        again = model(grid, p.copy(), d_min, d_max)
        if not np.array_equal(np.asarray(again), out):
            raise ValueError(f"model must be deterministic: map {k} gave two different regions")


# --------------------------------------------------------------------------- reward builders


def check_reward_builder(builder: RewardBuilder, *, rng: np.random.Generator | int | None = 0) -> None:
    """Check that ``builder`` conforms to :class:`~semsearch.protocols.RewardBuilder`.

    Checks, with random weight images drawn from ``rng``: an (H, W) float64 finite image
    >= 0 comes back; zero weights give zero reward; the reward is linear in the weights
    (``R(a w1 + b w2) = a R(w1) + b R(w2)``, relative 1e-6); no reward exceeds the largest
    weight and the total does not exceed the total weight (it is an expectation under a
    probability distribution); away from the grid's edge the total weight is kept (1 %);
    with zero covariance the reward of a single weighted cell is largest at that cell;
    the inputs are left unchanged.

    Parameters
    ----------
    builder : RewardBuilder
        The plug-in.
    rng : numpy.random.Generator, int or None
        Source of the random weights (default seed 0).

    Raises
    ------
    TypeError, ValueError
        Naming the first failed check.

    Examples
    --------
    >>> check_reward_builder(lambda w, cov, res: w * 2.0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: builder reward 1.9... exceeds the largest weight 0.9... (it must be an expectation)
    """
    if not callable(builder):
        raise TypeError(f"builder must be callable, got {_short(builder)}")
    gen = check_rng(rng)
    res = 0.05
    shape = (40, 50)
    covs = [np.zeros((2, 2)), np.diag([0.03**2, 0.06**2]), np.array([[0.01, 0.006], [0.006, 0.008]])]

    def call(w: NDArray[np.float64], cov: NDArray[np.float64]) -> NDArray[np.float64]:
        w_in, cov_in = w.copy(), cov.copy()
        out = builder(w_in, cov_in, res)
        if not np.array_equal(w_in, w) or not np.array_equal(cov_in, cov):
            raise ValueError("builder must not modify its inputs")
        if not isinstance(out, np.ndarray) or out.dtype != np.float64:
            raise TypeError(f"builder must return a float64 ndarray, got {_short(out)}")
        if out.shape != w.shape:
            raise ValueError(f"builder must return the weights' shape {w.shape}, got {out.shape}")
        if not np.all(np.isfinite(out)) or np.any(out < 0.0):
            low = float(np.nanmin(out))
            raise ValueError(f"builder must return finite rewards >= 0, got minimum {low!r}")
        return out

    for cov in covs:
        if np.any(call(np.zeros(shape), cov) != 0.0):
            raise ValueError("builder must give zero reward for zero weights")
        w1 = np.zeros(shape)
        w2 = np.zeros(shape)
        w1[10:30, 10:40] = gen.random((20, 30)) * (gen.random((20, 30)) < 0.3)
        w2[12:28, 15:35] = gen.random((16, 20))
        r1, r2 = call(w1, cov), call(w2, cov)
        a, b = 0.7, 2.5
        r12 = call(a * w1 + b * w2, cov)
        scale = max(float(np.abs(r12).max()), 1e-300)
        if not np.allclose(r12, a * r1 + b * r2, rtol=1e-6, atol=1e-9 * scale):
            raise ValueError("builder must be linear in the weights: R(a w1 + b w2) != a R(w1) + b R(w2)")
        for w, r in ((w1, r1), (w2, r2)):
            if r.max() > w.max() * (1 + 1e-9) + 1e-12:
                raise ValueError(
                    f"builder reward {float(r.max())!r} exceeds the largest weight {float(w.max())!r} "
                    "(it must be an expectation)"
                )
            if r.sum() > w.sum() * (1 + 1e-9) + 1e-12 or r.sum() < 0.99 * w.sum():
                raise ValueError(
                    f"builder must keep the total weight away from the grid's edge: sum(R) = "
                    f"{float(r.sum())!r}, sum(weights) = {float(w.sum())!r}"
                )
    point = np.zeros(shape)
    point[20, 25] = 1.0
    r = call(point, covs[0])
    if tuple(np.unravel_index(int(np.argmax(r)), shape)) != (20, 25):
        raise ValueError("builder with zero covariance must reward a single weighted cell most at that cell")
