"""The grid MDP of the robot (METHOD.md section 7; the paper's "Robot Modeling").

States are the free cells of a planning grid, indexed row-major (``s`` grows with
``row * W + col``). Actions are the 8 moves of :data:`ACTIONS`. Each action has 3
outcomes: the intended move with ``1 - slip`` and the moves 45 degrees to its left and
right with ``slip / 2`` each. A move that leaves the grid, ends on a non-free cell, or is
diagonal while one of its two orthogonal neighbours is not free (no corner cutting)
leaves the robot where it is. Rewards are paid on *arrival* in a state (a move that
leaves the robot where it is arrives nowhere and pays nothing); terminal (target) states
are absorbing and worth 0 after arrival.

Memory
------
The model costs, per state: ``next_state`` 96 B (int32), ``prob`` 192 B (float64), the
successor table of the slip fast path 32 B, reward/terminal/cell 25 B, that is about
350 B, plus 4 B per grid cell for the cell -> state index. (The issue's "about 100 B per
state" is the int32 index tensor alone.) Solving adds up to about 300 B per state at its
peak, while the heuristic is built: the reverse graph (about 45 B, 96 B transiently), the
Dijkstra heap (up to 160 B), values, heuristic and labels (about 20 B); measured peaks
are about 300 B per state (``benchmarks/bench_planning.py``). :data:`BYTES_PER_STATE`
(700 B) is the total; :meth:`GridMDP.from_grid` refuses a grid that would need more than
half of the available memory with a ``MemoryError`` rather than letting the machine swap.

Planning resolution
-------------------
A 0.05 m mapping grid is too fine to plan on: a 10 m path is 200 steps and
``0.9 ** 200`` is about 7e-10, so every value is tiny and flat. :func:`planning_grid`
derives a coarser grid from the mapping grid, by default with cells of the robot's
radius (``factor = round(robot_radius / resolution)``, e.g. 0.2 m cells for a 0.2 m
robot on a 0.05 m map): a 10 m path is then 50 steps and ``0.9 ** 50`` is 5e-3. The
coarse grid is an :class:`~semsearch.mapping.OccupancyGrid` with the same origin, so its
``world_to_cell`` / ``cell_to_world`` are the world <-> planning-cell transforms.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from semsearch._arrays import support_box
from semsearch._lazy import lazy_module
from semsearch._validation import check_probability, readonly

if TYPE_CHECKING:
    from scipy import ndimage, sparse
    from scipy.sparse import csgraph

    from semsearch.planning import _kernels
else:
    ndimage = lazy_module("scipy.ndimage")
    sparse = lazy_module("scipy.sparse")
    csgraph = lazy_module("scipy.sparse.csgraph")
    _kernels = lazy_module("semsearch.planning._kernels")

__all__ = [
    "ACTIONS",
    "ACTION_NAMES",
    "BYTES_PER_STATE",
    "GridMDP",
    "coarsen_mask",
    "coarsen_values",
    "inflate",
    "planning_grid",
    "support_box",
]

#: The 8 moves as ``(d_row, d_col)``, row growing with +y, clockwise from north:
#: N, NE, E, SE, S, SW, W, NW. Action ``a``'s slips are ``(a - 1) % 8`` (45 degrees
#: to the left) and ``(a + 1) % 8`` (to the right).
ACTIONS: NDArray[np.int64] = readonly(
    np.array([(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)], np.int64)
)
ACTION_NAMES: tuple[str, ...] = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")

#: Model plus peak solver working memory per state [bytes] (module docstring).
BYTES_PER_STATE = 700


def _available_memory() -> int | None:
    """Available physical memory [bytes], or None when it cannot be read."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def _check_memory(n_states: int, n_cells: int, max_bytes: int | None) -> None:
    need = n_states * BYTES_PER_STATE + 4 * n_cells
    limit = max_bytes
    if limit is None:
        avail = _available_memory()
        limit = None if avail is None else avail // 2
    if limit is not None and need > limit:
        raise MemoryError(
            f"free has {n_states} states, which need about {need / 2**20:.0f} MiB "
            f"({BYTES_PER_STATE} B per state), more than the limit of {limit / 2**20:.0f} MiB; "
            "plan on a coarser grid (planning_grid) or raise max_bytes"
        )


def _bool_grid(name: str, value: Any, shape: tuple[int, int] | None = None) -> NDArray[np.bool_]:
    arr = np.asarray(value)
    if arr.dtype != np.bool_:
        raise TypeError(f"{name} must be a bool array, got dtype {arr.dtype}")
    if arr.ndim != 2 or (shape is not None and arr.shape != shape):
        want = "(H, W)" if shape is None else str(shape)
        raise ValueError(f"{name} must have shape {want}, got shape {arr.shape}")
    return np.ascontiguousarray(arr)


@dataclass(frozen=True, slots=True, kw_only=True)
class GridMDP:
    """A grid MDP in fixed fan-out form (STYLE.md section 4).

    Parameters
    ----------
    next_state : (S, 8, 3) array_like of int
        Successor of each (state, action, outcome), in ``[0, S)``.
    prob : (S, 8, 3) array_like of float
        Outcome probabilities, >= 0, summing to 1 over the last axis.
    reward : (S,) array_like of float
        Reward paid on arrival in each state.
    terminal : (S,) array_like of bool
        Absorbing target states (value 0 after arrival).
    cells : (S, 2) array_like of int
        The (row, col) cell of each state, distinct, inside ``shape``.
    shape : (int, int)
        ``(H, W)`` of the planning grid [cells].
    grid : OccupancyGrid or None
        The planning grid's geometry, for world <-> cell transforms (optional).

    Attributes
    ----------
    index : (H, W) ndarray of int32
        State of each cell, -1 where there is none.
    structured : bool
        Whether the dynamics have the slip structure (outcomes 1 and 2 of action ``a`` are
        the intended moves of ``a - 1`` and ``a + 1``, with the same probabilities
        ``p0, p1, p1`` everywhere): the solvers then use the 8-successor fast path.
    symmetric : bool
        Structured, and every move can be undone by the opposite move: the heuristic then
        uses the successor table as the reverse graph instead of building one.

    Examples
    --------
    >>> import numpy as np
    >>> free = np.ones((1, 2), bool)
    >>> mdp = GridMDP.from_grid(free, np.array([[0.0, 1.0]]), np.array([[False, True]]))
    >>> mdp.n_states, mdp.next_state.shape, mdp.structured
    (2, (2, 8, 3), True)
    >>> mdp.prob[0, 2].tolist()   # action E: intended, slips to NE and SE
    [0.8, 0.1, 0.1]
    >>> mdp.next_state[0, 2].tolist()   # E arrives, NE and SE leave the grid: stay
    [1, 0, 0]
    """

    next_state: NDArray[np.int32]
    prob: NDArray[np.float64] = field(repr=False)
    reward: NDArray[np.float64] = field(repr=False)
    terminal: NDArray[np.bool_] = field(repr=False)
    cells: NDArray[np.intp] = field(repr=False)
    shape: tuple[int, int]
    grid: Any = field(default=None, repr=False)
    index: NDArray[np.int32] = field(init=False, repr=False)
    structured: bool = field(init=False)
    p0: float = field(init=False, repr=False)
    p1: float = field(init=False, repr=False)
    nbr: NDArray[np.int32] = field(init=False, repr=False)
    symmetric: bool = field(init=False, repr=False)

    def __post_init__(self) -> None:
        ns = np.asarray(self.next_state)
        if ns.ndim != 3 or ns.shape[1:] != (8, 3):
            raise ValueError(f"next_state must have shape (S, 8, 3), got shape {ns.shape}")
        if not np.issubdtype(ns.dtype, np.integer):
            raise TypeError(f"next_state must hold integers, got dtype {ns.dtype}")
        n = ns.shape[0]
        if n == 0:
            raise ValueError("next_state must have at least one state, got shape (0, 8, 3)")
        if ns.min() < 0 or ns.max() >= n:
            raise ValueError(
                f"next_state must lie in [0, {n}), got range [{ns.min()}, {ns.max()}]"
            )
        ns = np.ascontiguousarray(ns, dtype=np.int32)
        pr = np.ascontiguousarray(self.prob, dtype=np.float64)
        if pr.shape != ns.shape:
            raise ValueError(f"prob must have shape {ns.shape}, got shape {pr.shape}")
        if not np.all(np.isfinite(pr)) or pr.min() < 0.0:
            raise ValueError(f"prob must be finite and >= 0, got minimum {np.nanmin(pr)!r}")
        sums = pr.sum(axis=2)
        bad = np.abs(sums - 1.0) > 1e-9
        if bad.any():
            s, a = np.argwhere(bad)[0]
            raise ValueError(
                f"prob must sum to 1 over outcomes, got {sums[s, a]!r} at state {s}, action {a}"
            )
        rw = np.ascontiguousarray(self.reward, dtype=np.float64)
        if rw.shape != (n,) or not np.all(np.isfinite(rw)):
            raise ValueError(f"reward must be a finite ({n},) array, got shape {rw.shape}")
        tm = np.ascontiguousarray(self.terminal)
        if tm.dtype != np.bool_ or tm.shape != (n,):
            raise ValueError(
                f"terminal must be a ({n},) bool array, got shape {tm.shape}, dtype {tm.dtype}"
            )
        h, w = (int(self.shape[0]), int(self.shape[1]))
        if h < 1 or w < 1:
            raise ValueError(f"shape must be (H, W) with H, W >= 1, got {self.shape!r}")
        ce = np.ascontiguousarray(self.cells, dtype=np.intp)
        if ce.shape != (n, 2):
            raise ValueError(f"cells must have shape ({n}, 2), got shape {ce.shape}")
        if ce.min() < 0 or np.any(ce[:, 0] >= h) or np.any(ce[:, 1] >= w):
            raise ValueError(f"cells must lie inside shape {(h, w)}, got range {ce.min(0)}..{ce.max(0)}")
        index = np.full((h, w), -1, np.int32)
        index[ce[:, 0], ce[:, 1]] = np.arange(n, dtype=np.int32)
        if np.count_nonzero(index >= 0) != n:
            raise ValueError("cells must be distinct, got repeated (row, col) cells")
        # Slip structure (the fast path): same probabilities everywhere and the slips are
        # the neighbouring actions' intended moves.
        p0 = float(pr[0, 0, 0])
        p1 = float(pr[0, 0, 1])
        structured = bool(
            np.all(pr[:, :, 0] == p0) and np.all(pr[:, :, 1] == p1) and np.all(pr[:, :, 2] == p1)
        )
        nbr = np.ascontiguousarray(ns[:, :, 0])
        if structured and p1 > 0.0:
            structured = bool(
                np.array_equal(ns[:, :, 1], np.roll(nbr, 1, axis=1))
                and np.array_equal(ns[:, :, 2], np.roll(nbr, -1, axis=1))
            )
        # Symmetric moves (p -> u by a move iff u -> p by the opposite move), as on any
        # grid from from_grid: the predecessors of u are then its 8 successors.
        symmetric = False
        if structured:
            back = nbr[nbr, (np.arange(8) + 4) % 8]
            me = np.broadcast_to(np.arange(n, dtype=np.int32)[:, None], nbr.shape)
            moved = nbr != me
            symmetric = bool(np.array_equal(back[moved], me[moved]))
        object.__setattr__(self, "symmetric", symmetric)
        for name, val in (("next_state", ns), ("prob", pr), ("reward", rw), ("terminal", tm),
                          ("cells", ce), ("index", index), ("nbr", nbr)):
            object.__setattr__(self, name, readonly(val))
        object.__setattr__(self, "shape", (h, w))
        object.__setattr__(self, "structured", structured)
        object.__setattr__(self, "p0", p0)
        object.__setattr__(self, "p1", p1)

    @property
    def n_states(self) -> int:
        """Number of states S."""
        return int(self.next_state.shape[0])

    @classmethod
    def from_grid(cls, free: ArrayLike, reward: ArrayLike, terminal: ArrayLike, slip: float = 0.2,
                  *, grid: Any = None, max_bytes: int | None = None) -> GridMDP:
        """Build the MDP of a planning grid (numba kernel, no Python loop over cells).

        Parameters
        ----------
        free : (H, W) ndarray of bool
            The states: free cells of the configuration space (see :func:`inflate`).
        reward : (H, W) array_like of float
            Reward paid on arrival in each cell (read on free cells only).
        terminal : (H, W) ndarray of bool
            Absorbing target cells (read on free cells only).
        slip : float
            Probability in [0, 1] that a move slips 45 degrees, split evenly to both sides.
        grid : OccupancyGrid, optional
            Geometry of the planning grid, kept for world <-> cell transforms.
        max_bytes : int, optional
            Memory limit [bytes]; default half of the available memory.

        Raises
        ------
        MemoryError
            When the grid needs more memory than ``max_bytes``.
        ValueError
            When no cell is free, or on bad shapes.
        """
        fr = _bool_grid("free", free)
        tm = _bool_grid("terminal", terminal, fr.shape)
        rw = np.asarray(reward, dtype=np.float64)
        if rw.shape != fr.shape:
            raise ValueError(f"reward must have shape {fr.shape}, got shape {rw.shape}")
        if not np.all(np.isfinite(rw[fr])):
            raise ValueError("reward must be finite on free cells, got NaN or infinity")
        slip_f = check_probability("slip", slip)
        rr, cc = np.nonzero(fr)
        n = rr.shape[0]
        if n == 0:
            raise ValueError(f"free must contain at least one free cell, got none in shape {fr.shape}")
        _check_memory(n, fr.size, max_bytes)
        index = np.full(fr.shape, -1, np.int32)
        index[rr, cc] = np.arange(n, dtype=np.int32)
        next_state = np.empty((n, 8, 3), np.int32)
        prob = np.empty((n, 8, 3), np.float64)
        _kernels.build_transitions(fr, index, rr.astype(np.intp), cc.astype(np.intp),
                                   np.ascontiguousarray(ACTIONS[:, 0]),
                                   np.ascontiguousarray(ACTIONS[:, 1]), slip_f, next_state, prob)
        return cls(next_state=next_state, prob=prob, reward=rw[rr, cc], terminal=tm[rr, cc],
                   cells=np.column_stack((rr, cc)), shape=(int(fr.shape[0]), int(fr.shape[1])),
                   grid=grid)

    def state_of(self, cell: ArrayLike, *, snap: bool = False) -> int:
        """State index of ``cell`` (row, col).

        With ``snap=True`` a cell that is not a state is replaced by the nearest state
        cell (Euclidean, ties by scipy's distance transform), as the paper clips the
        robot's mean position to the nearest cell.

        Raises
        ------
        ValueError
            When ``cell`` is not a state (and ``snap`` is False), or is off the grid.
        """
        rc = np.asarray(cell)
        if rc.shape != (2,) or not np.issubdtype(rc.dtype, np.integer):
            raise ValueError(f"cell must be an integer (row, col), got {cell!r}")
        r, c = int(rc[0]), int(rc[1])
        h, w = self.shape
        if not (0 <= r < h and 0 <= c < w):
            if not snap:
                raise ValueError(f"cell must lie inside the grid of shape {(h, w)}, got {(r, c)}")
            r, c = min(max(r, 0), h - 1), min(max(c, 0), w - 1)
        s = int(self.index[r, c])
        if s >= 0:
            return s
        if not snap:
            raise ValueError(
                f"cell must be a free cell (a state) of the planning grid, got {(r, c)}; "
                "pass snap=True to use the nearest state"
            )
        _, idx = ndimage.distance_transform_edt(self.index < 0, return_indices=True)
        return int(self.index[idx[0][r, c], idx[1][r, c]])

    def state_of_world(self, xy: ArrayLike, *, snap: bool = True) -> int:
        """State of the world point ``xy`` (2,) [m] via :attr:`grid` (nearest state if snap)."""
        if self.grid is None:
            raise ValueError("grid must be set to map world points to states, got None")
        cell = self.grid.world_to_cell(np.asarray(xy, dtype=np.float64).reshape(1, 2))[0]
        return self.state_of(cell, snap=snap)

    def reaches_terminal(self, start: int) -> bool:
        """Whether a terminal state can be reached from state ``start`` (breadth-first over
        the intended moves; slips only add moves between neighbours). A positive value of
        ``start`` does not tell: reward paid on arrival in non-terminal states is collected
        without ever reaching a terminal one."""
        if self.terminal[start]:
            return True
        n = self.n_states
        moves = self.next_state.shape[1]
        succ = np.asarray(self.next_state)[:, :, 0].reshape(-1)
        graph = sparse.csr_matrix((np.ones(succ.size, dtype=np.int8), (np.repeat(np.arange(n), moves), succ)),
                                  shape=(n, n))
        order = csgraph.breadth_first_order(graph, int(start), directed=True, return_predecessors=False)
        return bool(np.asarray(self.terminal)[order].any())


def inflate(grid_free: Any, radius_cells: float, *, unknown_is_free: bool = False) -> NDArray[np.bool_]:
    """The configuration space: free cells farther than ``radius_cells`` from any obstacle.

    Parameters
    ----------
    grid_free : (H, W) ndarray of bool, (H, W) ndarray of int8, or OccupancyGrid
        A free mask, or a tri-state grid (-1 unknown, 0 free, 1 occupied).
    radius_cells : float
        Robot radius [cells], >= 0. A cell stays free when the Euclidean distance between
        its centre and every non-free cell's centre exceeds it.
    unknown_is_free : bool
        For tri-state input: count unknown cells as free (they are never free by default).

    Returns
    -------
    (H, W) ndarray of bool

    Examples
    --------
    >>> import numpy as np
    >>> g = np.zeros((1, 5), np.int8); g[0, 0] = 1; g[0, 4] = -1
    >>> inflate(g, 1.0).astype(int).tolist()
    [[0, 0, 1, 0, 0]]
    """
    data = getattr(grid_free, "data", grid_free)
    arr = np.asarray(data)
    if arr.ndim != 2:
        raise ValueError(f"grid_free must be a 2-D grid, got shape {arr.shape}")
    if arr.dtype == np.bool_:
        free = arr
    elif np.issubdtype(arr.dtype, np.integer):
        free = (arr == 0) | ((arr == -1) if unknown_is_free else False)
    else:
        raise TypeError(f"grid_free must be bool or int8 tri-state, got dtype {arr.dtype}")
    r = float(radius_cells)
    if not math.isfinite(r) or r < 0.0:
        raise ValueError(f"radius_cells must be finite and >= 0 [cells], got {radius_cells!r}")
    if not free.any():
        return np.zeros(free.shape, bool)
    if free.all():
        return np.ones(free.shape, bool)
    # Only the free cells' bounding box, grown by one (non-free) cell, can be free in the
    # configuration space, and every free cell's nearest non-free cell lies in that box:
    # the same distances as over the whole grid, at a cost that grows with the known map.
    out = np.zeros(free.shape, bool)
    box = support_box(free, 1)
    out[box] = ndimage.distance_transform_edt(free[box]) > r
    return out


def _pad_blocks(arr: NDArray[Any], factor: int, fill: Any) -> NDArray[Any]:
    h, w = arr.shape
    hp, wp = -(-h // factor) * factor, -(-w // factor) * factor
    out = np.full((hp, wp), fill, dtype=arr.dtype)
    out[:h, :w] = arr
    return out.reshape(hp // factor, factor, wp // factor, factor)


def _check_factor(factor: Any) -> int:
    if isinstance(factor, bool) or not isinstance(factor, (int, np.integer)) or factor < 1:
        raise ValueError(f"factor must be an int >= 1 [fine cells per coarse cell], got {factor!r}")
    return int(factor)


def coarsen_mask(mask: ArrayLike, factor: int, *, rule: str = "all") -> NDArray[np.bool_]:
    """Coarsen a bool mask by ``factor`` x ``factor`` blocks (edges padded with False).

    ``rule="all"``: a coarse cell is True when all its fine cells are (conservative, for
    free space); ``"any"``: when any is (for targets or frontiers); ``"center"``: when its
    centre fine cell (index ``factor // 2`` along each axis) is. ``"center"`` keeps every
    passage of at least ``factor`` fine cells connected (``factor`` consecutive cells hold
    each index modulo ``factor`` once), which ``"all"`` loses whenever the passage is not
    aligned with the blocks; its planning cells stand at points of the free space.

    Examples
    --------
    >>> import numpy as np
    >>> m = np.ones((4, 4), bool); m[0, 0] = False
    >>> coarsen_mask(m, 2).astype(int).tolist()
    [[0, 1], [1, 1]]
    >>> band = np.zeros((8, 8), bool); band[:, 1:5] = True  # 4 cells wide, not aligned
    >>> coarsen_mask(band, 4).astype(int).tolist(), coarsen_mask(band, 4, rule="center").astype(int).tolist()
    ([[0, 0], [0, 0]], [[1, 0], [1, 0]])
    """
    arr = np.asarray(mask)
    if arr.dtype != np.bool_ or arr.ndim != 2:
        raise ValueError(f"mask must be a 2-D bool array, got shape {arr.shape}, dtype {arr.dtype}")
    f = _check_factor(factor)
    blocks = _pad_blocks(arr, f, False)
    if rule == "all":
        return np.asarray(blocks.all(axis=(1, 3)))
    if rule == "any":
        return np.asarray(blocks.any(axis=(1, 3)))
    if rule == "center":
        return np.asarray(blocks[:, f // 2, :, f // 2])
    raise ValueError(f"rule must be 'all', 'any' or 'center', got {rule!r}")


def coarsen_values(values: ArrayLike, factor: int, *, how: str = "max") -> NDArray[np.float64]:
    """Coarsen a float image by blocks: ``how`` is "max", "mean" or "sum" (pads with 0)."""
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim != 2:
        raise ValueError(f"values must be 2-D, got shape {arr.shape}")
    f = _check_factor(factor)
    blocks = _pad_blocks(arr, f, 0.0)
    if how == "max":
        return np.asarray(blocks.max(axis=(1, 3)))
    if how == "sum":
        return np.asarray(blocks.sum(axis=(1, 3)))
    if how == "mean":
        return np.asarray(blocks.mean(axis=(1, 3)))
    raise ValueError(f"how must be 'max', 'mean' or 'sum', got {how!r}")


def planning_grid(occ: Any, robot_radius: float, factor: int | None = None, *,
                  unknown_is_free: bool = False, rule: str = "all") -> tuple[Any, NDArray[np.bool_]]:
    """The planning grid of a mapping grid: inflate at full resolution, then coarsen.

    Parameters
    ----------
    occ : OccupancyGrid
        The mapping grid.
    robot_radius : float
        [m], >= 0.
    factor : int, optional
        Fine cells per planning cell along each axis; default
        ``max(1, round(robot_radius / occ.resolution))`` (cells of about the robot radius).
    unknown_is_free : bool
        Passed to :func:`inflate`.
    rule : {'all', 'center'}
        How a planning cell is free (:func:`coarsen_mask`): every fine cell in it free in
        the configuration space (``"all"``), or its centre fine cell (``"center"``, which
        keeps narrow passages; the agent's choice).

    Returns
    -------
    coarse : OccupancyGrid
        Resolution ``factor * occ.resolution``, same origin: its ``world_to_cell`` and
        ``cell_to_world`` are the planning transforms. Data 0 where a planning cell is
        free (by ``rule``), 1 elsewhere.
    free : (Hc, Wc) ndarray of bool
        The planning states, for :meth:`GridMDP.from_grid`.
    """
    from semsearch.mapping import OccupancyGrid

    radius = float(robot_radius)
    if not math.isfinite(radius) or radius < 0.0:
        raise ValueError(f"robot_radius must be finite and >= 0 [m], got {robot_radius!r}")
    res = float(occ.resolution)
    f = max(1, round(radius / res)) if factor is None else _check_factor(factor)
    cspace = inflate(occ, radius / res, unknown_is_free=unknown_is_free)
    if rule not in ("all", "center"):
        raise ValueError(f"rule must be 'all' or 'center', got {rule!r}")
    free = coarsen_mask(cspace, f, rule=rule)
    coarse = OccupancyGrid(data=np.where(free, 0, 1).astype(np.int8), resolution=res * f,
                           origin=occ.origin)
    return coarse, free
