"""Triage of benchmark episodes: clean starts, reachability, stuck robots, re-driven paths and
failure classes (issue 14).

Functions over arrays and plain rows, no state:

- :func:`distance_to_region`: the geodesic distance [m] of every cell to the true visibility
  region of a target class, on the simulator's graph (``geodesic_distance``'s rule: the true
  map inflated by the robot radius, 8-connected, no corner cutting). One multi-source
  Dijkstra gives what ``Simulator.shortest_path_length`` (l_i) gives from each start.
- :func:`stuck_intervals`: the stretches of an episode in which the robot moved less than
  ``min_motion`` (0.2 m) within ``window`` (30 s) while it had a plan.
- :func:`path_overlap`: the fraction of the driven path that re-drives ground driven before.
- :func:`classify_episode`: one class per episode (:data:`EPISODE_CLASSES`).

Definitions (decided here where the issue is silent):

- **Category.** ``"reachable"`` when l_i is finite (a robot of the simulator's radius can drive
  from the start into the visibility region of a target instance), else ``"absent"`` (no
  instance, or none reachable from the start); the right outcome of an absent search is to
  end FAILED without a declaration.
- **Stuck.** Time t starts a stuck window when the agent had a plan (a non-empty planned
  path in its command) at every step of [t, t + window] and the true position never left
  the disc of radius ``min_motion`` around its position at t. Overlapping windows are
  merged into intervals ``[t0, t1]`` [s]. Turning in place counts as stuck; waiting
  without a plan does not.
- **Path overlap.** The path is resampled every ``step`` (0.1 m) of arc length; a sample at
  arc length s is *re-driven* when an earlier sample at arc length s' < s - 2 ``radius``
  lies within ``radius`` (0.5 m) of it (the robot comes back to where it was, not merely
  continues). Overlap = re-driven length / path length, in [0, 1]; 0 for a path shorter
  than a step. Driving L metres out and back along the same line: a return sample at arc
  length s (position 2 L - s) has its earliest neighbour at arc length 2 L - s - r, which
  is earlier than s - 2 r once s > L + r / 2, so the overlap is (L - r / 2) / (2 L):
  0.4875 for L = 5 m, r = 0.5 m. A straight or gently curved path has overlap 0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from semsearch._validation import _short, check_positive

__all__ = [
    "EPISODE_CLASSES",
    "FAILURE_CLASSES",
    "STUCK_MIN_MOTION",
    "STUCK_WINDOW",
    "category_of",
    "classify_episode",
    "distance_to_region",
    "path_overlap",
    "stuck_intervals",
]

#: [s] of the stuck rule's window (issue 14).
STUCK_WINDOW = 30.0
#: [m] the robot must move within a window not to be stuck (issue 14).
STUCK_MIN_MOTION = 0.2
#: [m] radius of the path-overlap test.
OVERLAP_RADIUS = 0.5

#: Classes of an episode that is not what it should be, in the order of the tables.
FAILURE_CLASSES = (
    "stuck", "timeout_exploring", "false_failed", "wrong_declaration", "absent_not_failed", "other",
)
#: Every class :func:`classify_episode` returns.
EPISODE_CLASSES = ("success", "correct_failed", *FAILURE_CLASSES)


def distance_to_region(
    world: Any,
    target: str,
    robot_radius: float = 0.18,
    visibility_range: tuple[float, float] = (0.1, 5.0),
) -> NDArray[np.float64]:
    """(H, W) float64: geodesic distance [m] of each cell to the nearest cell of the true
    visibility region of any instance of ``target`` (inf where none is reachable or the
    world has no instance).

    Uses the simulator's own pieces (``traversable_mask``, ``visibility_region``,
    ``grid_graph``), so the value at a traversable start cell equals
    ``Simulator.shortest_path_length`` from there (the graph between traversable cells is
    symmetric). Non-traversable cells are inf.
    """
    from scipy.sparse.csgraph import dijkstra

    from semsearch.sim.simulator import grid_graph, traversable_mask, visibility_region

    r = check_positive("robot_radius", robot_radius, "m")
    if not isinstance(target, str) or not target:
        raise TypeError(f"target must be a non-empty class name, got {_short(target)}")
    d_min, d_max = (float(v) for v in visibility_range)
    occ = world.occupancy
    h, w = occ.shape
    out = np.full((h, w), math.inf)
    instances = world.objects_of_class(target)
    if not instances:
        return out
    region = np.logical_or.reduce([visibility_region(world, o, d_min, d_max) for o in instances])
    trav = traversable_mask(occ, r)
    goal = np.flatnonzero((region & trav).ravel())
    if goal.size == 0:
        return out
    g0 = np.unravel_index(int(goal[0]), (h, w))
    graph = grid_graph(trav, (int(g0[0]), int(g0[1])))
    dist = dijkstra(graph, directed=True, indices=goal, min_only=True)
    out = dist.reshape(h, w) * float(occ.resolution)
    out[~trav] = math.inf
    return out


def category_of(shortest_path_length: float | None) -> str:
    """``"reachable"`` for a finite l_i [m], ``"absent"`` for inf or None (JSON's inf)."""
    if shortest_path_length is None:
        return "absent"
    return "reachable" if math.isfinite(float(shortest_path_length)) else "absent"


def stuck_intervals(
    times: ArrayLike,
    xy: ArrayLike,
    has_plan: ArrayLike,
    *,
    window: float = STUCK_WINDOW,
    min_motion: float = STUCK_MIN_MOTION,
) -> list[tuple[float, float]]:
    """Merged intervals ``[(t0, t1), ...]`` [s] in which the robot was stuck (module docstring).

    Parameters
    ----------
    times : (N,) array_like
        [s], non-decreasing.
    xy : (N, 2) array_like
        True positions [m] at those times.
    has_plan : (N,) array_like of bool
        Whether the agent had a plan at each time.
    window : float
        [s], > 0.
    min_motion : float
        [m], > 0.
    """
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    p = np.asarray(xy, dtype=np.float64)
    plan = np.asarray(has_plan, dtype=bool).reshape(-1)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] != t.size or plan.size != t.size:
        raise ValueError(
            "times (N,), xy (N, 2) and has_plan (N,) must agree, got shapes "
            f"{t.shape}, {p.shape}, {plan.shape}"
        )
    win = check_positive("window", window, "s")
    dmax = check_positive("min_motion", min_motion, "m")
    if t.size and (not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0)):
        raise ValueError("times must be finite and non-decreasing [s]")
    n = t.size
    out: list[tuple[float, float]] = []
    if n == 0 or t[-1] - t[0] < win:
        return out
    # end[i]: first index with t >= t[i] + window (exclusive search bound + 1).
    end = np.searchsorted(t, t + win - 1e-9, side="left")
    # Planless steps: a window [i, end[i]] is valid only if it holds none.
    bad = np.concatenate([[0], np.cumsum(~plan)])
    cur: list[float] | None = None
    for i in range(n):
        j = int(end[i])
        if j >= n:
            break
        if bad[j + 1] - bad[i] > 0:
            continue
        seg = p[i : j + 1]
        if float(np.max(np.hypot(seg[:, 0] - p[i, 0], seg[:, 1] - p[i, 1]))) >= dmax:
            continue
        t0, t1 = float(t[i]), float(t[j])
        if cur is not None and t0 <= cur[1]:
            cur[1] = max(cur[1], t1)
        else:
            if cur is not None:
                out.append((cur[0], cur[1]))
            cur = [t0, t1]
    if cur is not None:
        out.append((cur[0], cur[1]))
    return out


def path_overlap(xy: ArrayLike, *, radius: float = OVERLAP_RADIUS, step: float = 0.1) -> float:
    """Fraction in [0, 1] of the path ``xy`` (N, 2) [m] that re-drives earlier ground
    (module docstring: resampled every ``step`` [m], re-driven within ``radius`` [m] of a
    sample more than ``2 radius`` of arc length earlier)."""
    from scipy.spatial import cKDTree

    p = np.asarray(xy, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"xy must have shape (N, 2) [m], got {p.shape}")
    r = check_positive("radius", radius, "m")
    ds = check_positive("step", step, "m")
    if p.shape[0] < 2:
        return 0.0
    seg = np.hypot(*np.diff(p, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(s[-1])
    if total < ds:
        return 0.0
    n = math.floor(total / ds)
    # Sample midpoints of the arc-length bins: sample k stands for [k ds, (k + 1) ds].
    sq = (np.arange(n) + 0.5) * ds
    pts = np.column_stack([np.interp(sq, s, p[:, 0]), np.interp(sq, s, p[:, 1])])
    tree = cKDTree(pts)
    hits = tree.query_ball_point(pts, r)
    redriven = 0
    for k, nb in enumerate(hits):
        if nb and min(nb) * ds < k * ds - 2.0 * r - 1e-9:
            redriven += 1
    return float(min(1.0, redriven * ds / total))


def classify_episode(row: Mapping[str, Any]) -> str:
    """The class of one episode row (keys of a benchmark row; older rows work too).

    In order: ``success``; a declaration that was not a success -> ``wrong_declaration``;
    an absent search (l_i inf) ended FAILED without a declaration -> ``correct_failed``;
    a stuck interval in the episode -> ``stuck`` (whatever ended it, but a success or a
    wrong declaration); a reachable search ended FAILED -> ``false_failed``; the time
    budget ran out -> ``timeout_exploring`` (reachable) or ``absent_not_failed`` (absent);
    anything else (e.g. DONE without a declaration) -> ``other``.
    """
    if row.get("success"):
        return "success"
    if row.get("declared") is not None:
        return "wrong_declaration"
    absent = category_of(row.get("shortest_path_length")) == "absent"
    status = row.get("status", "")
    timed_out = str(row.get("reason", "")).startswith("time budget")
    if absent and status == "FAILED" and not timed_out:
        return "correct_failed"
    if row.get("stuck_intervals"):
        return "stuck"
    if absent:
        return "absent_not_failed"
    if status == "FAILED" and not timed_out:
        return "false_failed"
    if timed_out:
        return "timeout_exploring"
    return "other"

