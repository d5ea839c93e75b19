"""The closed loop: observations in, commands out.

:class:`SearchAgent` is the composition root of semsearch: it wires object-level semantic
SLAM (:mod:`semsearch.mapping`), the semantic prior (:mod:`semsearch.prior`) and
probabilistic planning (:mod:`semsearch.planning`) into the search of Qian, Fu, Xiao. It
never reads ground truth: everything it knows comes from :class:`~semsearch.types.Observation`
(the SLAM map, the pose belief and the detections of a frame), so the same code runs on the
simulator and on a real robot (``docs/ros2.md``).

One call of :meth:`SearchAgent.step`:

1. fuse the frame's detections into the object map (:class:`~semsearch.mapping.ObjectMap`);
2. re-segment the rooms when the grid has changed enough, keeping room IDs stable
   (:func:`~semsearch.mapping.segment_rooms`, :func:`~semsearch.mapping.track_rooms`);
3. check the mission status from the objects' class beliefs (cheap, every frame);
4. replan when needed (no plan, the goal regime changed, the path is used up, the map
   changed, or ``replan_period`` passed): :func:`~semsearch.planning.select_goal` gives
   the status, the target states F and the reward image; both are projected onto the
   coarse planning grid of the obstacle-inflated map, a :class:`~semsearch.planning.GridMDP`
   is built and solved from the robot's cell by LRTDP, warm-started from the last cycle;
5. follow the policy's most likely path with a pure-pursuit controller within the speed
   limits (or, in the visibility region of the object of interest, turn to face it).

Decided here where the paper is silent:

- **Reaching F.** Frontier cells lie next to unknown space and visibility-region cells can
  hug walls, so many of them are not states of the inflated planning grid. The target
  states are the planning states within ``goal_reach`` of a cell of F (the reward image is
  spread the same way by a maximum filter), which is where a robot of that radius stops.
- **Unreachable goals.** A plan whose start value is 0 reaches no reward. For REDUCE
  UNCERTAINTY the object is set aside (``unreachable_objects``, for ``unreachable_retry``
  seconds: the map grows, and a region that lay in unknown space may open) and the goal is formed
  again without it; for EXPLORE the frontier cells of the goal are set aside as well, and
  tried again after ``unreachable_retry`` if the map has grown meanwhile (exhausted for
  good otherwise), once: out of reach at their retry too, they are exhausted (a SLAM map
  grows by a few cells of noise every frame, so growth alone would bring them back every
  ``unreachable_retry``). While only such frontiers are left the robot looks around; it
  does not give up (a robot that starts in a pocket sees the way out only after turning).
- **Exhausted frontiers.** A frontier the robot stands at that does not go away when seen
  from there (an opening the sensor cannot see through) is marked exhausted and dropped,
  the cells of it in the sensor's line of sight; those behind the wall the robot stands at
  are set aside as hidden, looked at from where they are seen once no other frontier is
  left, and exhausted when no cell the robot reaches sees them (or ``unreachable_retry``
  of plans toward such a cell have not got it there);
  so is one that the range scans swept from within ``exhausted_radius`` and that is still
  there at the next replan (the robot drove past it and could not resolve it). Frontier
  cells that touch unknown space only through unknown cells against an obstacle (the
  unseen inside of a wall, a gap in its line of hits) are no way anywhere and are dropped
  too, and so are those around an unknown pocket smaller than the robot's footprint
  enclosed by mapped cells (:func:`~semsearch.mapping.frontiers.unknown_pockets`: holes
  the range sensor left in mapped space lead nowhere). With every frontier exhausted and
  no candidate left, the mission ends FAILED.
- **FAILED means nothing the robot fits through is left.** The paper explores frontier
  edges of at least delta cells; when none is left, edges as short as the robot's
  diameter plus clearance are explored before the mission may end FAILED (a doorway seen
  edge-on leaves a short frontier). A goal that the coarse planning grid cannot reach is
  planned again on a grid of half the cell size before it is set aside (a doorway off the
  cells' alignment), and a likely target set aside as out of reach keeps the mission
  going until its retry finds the map unchanged.
- **Camera coverage before FAILED.** The range scan maps what the camera has not looked
  at. When no frontier of the map is left, the frontiers of the faced space (the cells the
  scan's beams within ``coverage_fov`` of the heading swept) are explored, turning the
  detector to what it has not faced where the robot stands at one; FAILED comes when none
  of those is left either (``camera_coverage``).
- **Steering.** Pure pursuit steers to the farthest path point within ``lookahead`` that
  the robot's disk reaches in a straight line on the map, so it does not cut the path's
  corners into a door frame. Off the planning states (too near an obstacle) it first
  drives to the state the plan starts from; inside that state's cell it is on the plan.
- **Existence before declaring.** Each object carries a probability that it exists,
  updated every frame by a Bernoulli existence filter
  (:class:`~semsearch.mapping.existence.ExistenceFilter`) from whether the detector reported
  it and how likely it would have if it existed (field of view, range, line of sight,
  ``detection_probability``), against how likely a false or confused detection lands on it
  (``false_positive_rate``, the detector model's confusions with co-located objects). The
  probability that object i is a target is P(exists) x p_i(c_T); an object is declared
  when that exceeds 1 - epsilon in a frame that detects it from within
  ``visibility_range``. A duplicate born of a neighbour's confused detections is fed at the
  confusion rate, not at the recall, and its existence falls; a remembered object that is
  not seen where it was loses it the same way (``docs/method.md``, "Object existence").
- **Determinism.** The solver's budget per cycle is a number of LRTDP trials
  (``max_trials``), not wall time, so in lock-step mode (``AgentConfig.synchronous``) the
  same observations give the same commands. ``plan_time_budget`` adds a wall-clock cap for
  real robots (at the price of determinism).
- **A bounded step.** By default a replan runs in a background thread on a copy of the
  agent's state, and :meth:`SearchAgent.step` waits for it at most
  ``AgentConfig.step_budget``; the robot follows its previous plan until the new one is
  adopted (``docs/method.md`` section 7 says how the two threads' changes are merged).
- **Faults.** An observation older than the last is refused; FAILED is said only while the
  pose lies in the map's known free space; a robot whose position belief is wider than
  ``lost_sigma`` declares nothing.
"""

from __future__ import annotations

import copy
import math
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from semsearch._arrays import support_box
from semsearch._geometry import wrap_angles
from semsearch._lazy import lazy_module
from semsearch._validation import _short, check_nonnegative, check_positive, check_range, check_rng
from semsearch.mapping import (
    DirichletDetectorModel,
    FusedMap,
    ObjectMap,
    OccupancyGrid,
    RoomTrack,
    segment_rooms,
    track_rooms,
)
from semsearch.mapping.existence import ExistenceFilter, ExistenceModel
from semsearch.mapping.frontiers import (
    FrontierEdge,
    detect_frontiers,
    frontier_cells_at,
    unknown_pockets,
    wall_leak_cells,
)
from semsearch.mapping.grid import OCCUPIED, merge_grids
from semsearch.mapping.lifelong import MissionCoverage, remembered_visibility_region
from semsearch.mapping.mobility import MobilityModel
from semsearch.mapping.objects import _init as _init_object_position
from semsearch.mapping.raycast import lines_of_sight
from semsearch.mapping.visibility import visibility_region
from semsearch.params import SearchParams
from semsearch.planning.goals import (
    Goal,
    MissionStatus,
    _grid_cov,
    _target_columns,
    object_target_probabilities,
    select_goal,
)
from semsearch.planning.mdp import GridMDP, coarsen_mask, coarsen_values, planning_grid
from semsearch.planning.rewards import gaussian_reward
from semsearch.planning.solvers import Solution, solve
from semsearch.planning.warmup import start_warm_up
from semsearch.types import Command, Declaration, Observation

if TYPE_CHECKING:
    from scipy import ndimage
else:  # imported at the first plan (import semsearch.agent stays light)
    ndimage = lazy_module("scipy.ndimage")

# The kernels of the first plan compile (or load from numba's cache) in a background thread
# while the program loads its map and waits for frames (SEMSEARCH_WARMUP=0 turns it off).
start_warm_up()

__all__ = ["AgentConfig", "FrontierBaseline", "PlanningCycle", "SearchAgent"]

#: Detector concentration on the true class of the agent's default detector model: the
#: simulator's default (``semsearch.sim.DEFAULT_TRUE_CLASS_ALPHA``, whose docstring says
#: what detector it describes). The authors' 1.1 is so flat that no object is ever
#: confirmed within a mission; calibrate yours with :meth:`DirichletDetectorModel.fit`.
DEFAULT_TRUE_CLASS_ALPHA = 5.0

#: [m] The controller stops this near the point it drives to.
_STOP_TOLERANCE = 0.05

#: Goal-forming attempts per planning cycle (each one sets an unreachable goal aside).
_MAX_GOAL_ATTEMPTS = 25
_VIEW_REASON = "every frontier left is unreachable for now; to where one is seen from"


@dataclass(frozen=True, slots=True, kw_only=True)
class AgentConfig:
    """Robot and loop settings of a :class:`SearchAgent` (the paper's are in SearchParams).

    Parameters
    ----------
    robot_radius : float
        [m]; obstacles are inflated by it plus ``clearance``. Default 0.18 (the simulator's
        robot).
    clearance : float
        Safety margin added to the robot radius when inflating obstacles [m], >= 0: the
        pose belief is never exact.
    max_v, max_omega : float
        Speed limits [m/s], [rad/s]; defaults 0.2 and 0.4, the authors' robot.
    planning_factor : int or None
        Mapping cells per planning cell along each axis; None: about the robot radius.
    lookahead : float
        Pure-pursuit look-ahead distance [m].
    goal_reach : float
        A planning state is a target state when it lies within this distance of a cell of
        F [m]; default ``robot_radius + 0.15``.
    replan_period : float
        Replan at least this often [s of observation time].
    min_replan_interval : float
        Map changes and a used-up path trigger a replan at most this often [s]; a change
        of goal regime (EXPLORE / REDUCE_UNCERTAINTY) replans at once.
    map_change_fraction : float
        Replan (and re-segment rooms) when this fraction of the grid's cells changed
        value since the last time, in (0, 1].
    max_trials : int
        LRTDP trials per planning cycle (deterministic budget).
    plan_time_budget : float or None
        Optional wall-clock cap per planning cycle [s].
    path_max_len : int
        Longest path handed to the controller [planning cells].
    visibility_range : (float, float)
        ``(d_min, d_max)`` of the visibility region [m]. Keep it inside your detector's
        range (default 0.1-4.5 m for a 0.1-5 m detector): the agent declares an object only
        from within it, and a margin keeps pose error from putting the robot outside the
        true region.
    exhausted_radius : float
        Frontier cells within this distance of the robot are marked exhausted when the
        robot stands at a frontier that persists [m].
    stuck_time : float
        Driving this long without moving 2 cm triggers a back-off [s].
    detector_fov : float
        The detector's horizontal field of view [rad] (default pi/2, the simulator's):
        with ``visibility_range`` it says when an object should be detected now.
    detector_range : (float, float)
        ``(d_min, d_max)`` [m] within which the detector reports objects (default 0.1-5 m,
        the simulator's): the existence filter expects detections there.
    camera_coverage : bool
        Before ending FAILED, explore the frontiers of the space the detector has faced
        (default True): the cells the range scan's beams within ``coverage_fov`` of the
        heading swept up to ``visibility_range``'s far end. A 360 degree scan maps rooms the
        camera never looked into, so "no frontier of the map is left" does not mean that the
        target is nowhere the robot can reach: it means that the camera has to look at what
        the scan alone has seen. Until the map's frontiers run out the search is the paper's;
        then frontiers of the faced space are explored (turning the detector to what it has
        not faced where the robot stands at one), and FAILED comes when none of those is
        left either. False ends FAILED when the map's frontiers run out. Needs the
        observations' scans.
    coverage_fov : float or None
        The field of view [rad] that counts as faced (default None: half of
        ``detector_fov``). The detector reports an object when its centre is in view, and
        the scan sweeps the object's near face, which lies up to half the object's width
        off that centre: counting the central half of the view leaves a margin of
        r tan(detector_fov / 4) (0.4 m at 1 m for a 90 degree camera) each side.
    detection_probability : float
        The detector's recall as the agent sees it: P(an object is reported | it is in the
        field of view and range, in line of sight on the map from the pose belief), in
        (0, 1] (default 0.9). Below a camera's own recall, since the map's line of sight and
        the pose belief are not the camera's. :func:`semsearch.eval.run_episode` multiplies
        it by ``1 - miss_probability`` of a simulated detector that misses.
    false_positive_rate : float
        Expected false detections per frame over the field of view, >= 0 (default 0.1): with
        the association gate's area, the probability that a false detection lands on a
        given object.
    commitment : float
        Exploring, the reward within ``commitment_radius`` of where the last plan was
        heading is multiplied by this factor (>= 1; 1 = none), so a new plan switches to
        another frontier only when that one is clearly better (hysteresis: without it the
        robot shuttles between frontiers whose rewards change as the map grows).
    commitment_radius : float
        [m].
    unreachable_retry : float
        An object or frontier set aside as unreachable is tried again after this long [s]
        (a frontier once, if the map has grown meanwhile).
    candidate_boost, candidate_radius : float
        Exploring while a likely target (p > tau) is known but out of reach, frontier
        reward at distance d [m] from it is multiplied by
        ``1 + candidate_boost * p * exp(-d / candidate_radius)`` (>= 0; 0 = off).
    lost_sigma : float
        The robot counts as lost while the standard deviation of its position belief
        (the square root of the largest eigenvalue of the pose covariance's x-y block)
        exceeds this [m], > 0: a lost robot keeps exploring but declares nothing, since it
        cannot tell where what it sees stands, nor whether it stands in a visibility region.
    synchronous : bool
        False (the default, for robots): a replan runs in a background thread and
        :meth:`SearchAgent.step` waits for it at most what is left of ``step_budget``; until
        it is done the robot follows its previous plan, and a plan that arrives later is
        adopted at the next step. True: every replan finishes inside the step that asked
        for it (lock-step, deterministic: the same observations give the same commands;
        :func:`semsearch.eval.run_episode` and the benchmark sweeps run so).
    step_budget : float
        [s] of wall time a step may spend waiting for a background replan, > 0 (default
        0.05). The step's own work (the object map, rooms, the completion check) comes on
        top; it does not grow with the map's size.
    """

    robot_radius: float = 0.18
    clearance: float = 0.05
    max_v: float = 0.2
    max_omega: float = 0.4
    planning_factor: int | None = None
    lookahead: float = 0.45
    goal_reach: float | None = None
    replan_period: float = 5.0
    min_replan_interval: float = 1.0
    map_change_fraction: float = 0.01
    max_trials: int = 3000
    plan_time_budget: float | None = None
    path_max_len: int = 600
    visibility_range: tuple[float, float] = (0.1, 4.5)
    exhausted_radius: float = 1.0
    stuck_time: float = 3.0
    detector_fov: float = 0.5 * math.pi
    detector_range: tuple[float, float] = (0.1, 5.0)
    camera_coverage: bool = True
    coverage_fov: float | None = None
    detection_probability: float = 0.9
    false_positive_rate: float = 0.1
    commitment: float = 2.0
    commitment_radius: float = 1.0
    unreachable_retry: float = 30.0
    candidate_boost: float = 10.0
    candidate_radius: float = 3.0
    lost_sigma: float = 2.0
    synchronous: bool = False
    step_budget: float = 0.05

    def __post_init__(self) -> None:
        for name, unit in (
            ("robot_radius", "m"),
            ("max_v", "m/s"),
            ("max_omega", "rad/s"),
            ("lookahead", "m"),
            ("replan_period", "s"),
            ("exhausted_radius", "m"),
            ("stuck_time", "s"),
            ("detector_fov", "rad"),
            ("commitment_radius", "m"),
            ("unreachable_retry", "s"),
            ("candidate_radius", "m"),
            ("lost_sigma", "m"),
            ("step_budget", "s"),
        ):
            check_positive(name, getattr(self, name), unit)
        check_nonnegative("clearance", self.clearance, "m")
        for name in ("synchronous", "camera_coverage"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise TypeError(f"{name} must be a bool, got {_short(getattr(self, name))}")
        if self.coverage_fov is not None:
            c = check_positive("coverage_fov", self.coverage_fov, "rad")
            if c > 2.0 * math.pi + 1e-12:
                raise ValueError(f"coverage_fov must be <= 2 pi [rad], got {c!r}")
        q = self.detection_probability
        if isinstance(q, bool) or not (isinstance(q, (int, float)) and 0.0 < q <= 1.0):
            raise ValueError(f"detection_probability must lie in (0, 1], got {q!r}")
        fpr = self.false_positive_rate
        if isinstance(fpr, bool) or not (isinstance(fpr, (int, float)) and 0.0 <= fpr < math.inf):
            raise ValueError(f"false_positive_rate must be a finite number >= 0 [1/frame], got {fpr!r}")
        check_nonnegative("candidate_boost", self.candidate_boost)
        if not (isinstance(self.commitment, (int, float)) and math.isfinite(self.commitment)
                and self.commitment >= 1.0):
            raise ValueError(f"commitment must be a finite number >= 1, got {self.commitment!r}")
        check_nonnegative("min_replan_interval", self.min_replan_interval, "s")
        for name, unit in (("goal_reach", "m"), ("plan_time_budget", "s")):
            if getattr(self, name) is not None:
                check_positive(name, getattr(self, name), unit)
        if not (0.0 < float(self.map_change_fraction) <= 1.0):
            raise ValueError(f"map_change_fraction must lie in (0, 1], got {self.map_change_fraction!r}")
        for name in ("max_trials", "path_max_len"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be an int >= 1, got {v!r}")
        if self.planning_factor is not None and (
            isinstance(self.planning_factor, bool)
            or not isinstance(self.planning_factor, int)
            or self.planning_factor < 1
        ):
            raise ValueError(f"planning_factor must be None or an int >= 1, got {self.planning_factor!r}")
        check_range("detector_range", self.detector_range)
        check_range("visibility_range", self.visibility_range)

    @property
    def reach(self) -> float:
        """The effective goal reach [m]."""
        return self.robot_radius + 0.15 if self.goal_reach is None else float(self.goal_reach)

    def coverage_field_of_view(self) -> float:
        """The field of view [rad] whose swept cells count as faced (``coverage_fov``, by
        default half of ``detector_fov``)."""
        if self.coverage_fov is not None:
            return float(self.coverage_fov)
        return 0.5 * min(float(self.detector_fov), 2.0 * math.pi)

    def factor_for(self, resolution: float) -> int:
        """Mapping cells per planning cell on a grid of ``resolution`` [m]: ``planning_factor``,
        or about the robot radius."""
        return self.planning_factor or max(1, round(self.robot_radius / resolution))


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanningCycle:
    """What one planning cycle did (for logs, benchmarks and the paper's planning time)."""

    time: float  #: observation time [s]
    status: str  #: MissionStatus name
    wall_time: float  #: goal forming + model building + solving [s]
    solve_time: float  #: the solver alone [s]
    n_states: int
    n_backups: int
    converged: bool
    start_value: float
    reason: str


def _wrap(a: float) -> float:
    """``a`` wrapped into (-pi, pi]: unchanged when inside, else :func:`wrap_angles` (not
    the exact :func:`wrap_angle`, whose last bits differ: the benchmark tables were run so)."""
    if -math.pi < a <= math.pi:
        return a
    return float(wrap_angles(a))


def _first_loop_cut(cells: NDArray[np.intp]) -> NDArray[np.intp]:
    """The path up to (excluding) its first revisited cell: an unconverged greedy policy
    can cycle, and the controller should not be sent round the loop."""
    seen: set[tuple[int, int]] = set()
    for k, (r, c) in enumerate(cells.tolist()):
        if (r, c) in seen:
            return cells[:k]
        seen.add((r, c))
    return cells


def _near(
    grid: OccupancyGrid, mask: NDArray[np.bool_], pose: NDArray[np.float64], radius: float
) -> NDArray[np.bool_]:
    """The cells of ``mask`` within ``radius`` [m] of the robot's position."""
    rc = np.argwhere(mask)
    keep = np.hypot(*(grid.cell_to_world(rc) - pose[:2]).T) <= radius
    out = np.zeros(mask.shape, bool)
    out[rc[keep, 0], rc[keep, 1]] = True
    return out


def _position_sigma(pose_cov: NDArray[np.float64]) -> float:
    """The largest standard deviation of the position belief [m] (x-y block of the pose
    covariance; its largest eigenvalue, in closed form for a symmetric 2 x 2)."""
    a, b, d = float(pose_cov[0, 0]), float(pose_cov[0, 1]), float(pose_cov[1, 1])
    half = 0.5 * (a + d)
    return math.sqrt(max(half + math.hypot(0.5 * (a - d), b), 0.0))


def _disk(radius_cells: float) -> NDArray[np.bool_]:
    r = max(0, math.floor(radius_cells))
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    return np.asarray(xx * xx + yy * yy <= radius_cells * radius_cells + 1e-9)


def _seeing_states(
    term_c: NDArray[np.bool_], reward_c: NDArray[np.float64], sees: NDArray[np.bool_], factor: int
) -> None:
    """Keep as target states of a look goal only the planning cells whose block of fine
    cells holds one in ``sees``, the cells the object is seen from; the others lose their
    reward too. In place.

    The target states are the look region grown by the goal reach and coarsened with
    ``rule="any"``: along the region's range limit that is the slack the approach range
    leaves, but across its sides, which are lines of sight past a wall corner, it reaches
    cells the object is hidden from.
    """
    R, C = np.nonzero(term_c)
    if R.size == 0:
        return
    r0, c0 = int(R.min()), int(C.min())
    window = sees[r0 * factor : (int(R.max()) + 1) * factor, c0 * factor : (int(C.max()) + 1) * factor]
    blocks = coarsen_mask(window, factor, rule="any")
    ok = np.zeros(R.size, dtype=bool)
    inside = (R - r0 < blocks.shape[0]) & (C - c0 < blocks.shape[1])
    ok[inside] = blocks[R[inside] - r0, C[inside] - c0]
    term_c[R[~ok], C[~ok]] = False
    reward_c[R[~ok], C[~ok]] = 0.0


def _seen_cells(
    grid: OccupancyGrid, cells: NDArray[np.intp], pose: NDArray[np.float64], d_max: float
) -> NDArray[np.bool_]:
    """Which of ``cells`` (K, 2) lie within ``d_max`` [m] of the robot with a line of sight
    to it on the map (unknown cells block)."""
    xy = grid.cell_to_world(cells)
    out = np.hypot(*(xy - pose[:2]).T) <= d_max
    if out.any():
        out[out] = lines_of_sight(grid, xy[out], pose[:2], block_unknown=True)
    return out


def _sees_from(grid: OccupancyGrid, sees: NDArray[np.bool_], pose: NDArray[np.float64]) -> bool:
    """The robot's cell of ``grid``, or one of its eight neighbours, lies in ``sees``: the
    robot stands where it sees the object, to the controller's stopping tolerance (it stops
    within a cell of the point it drives to)."""
    rc = grid.world_to_cell(np.asarray(pose[:2], dtype=np.float64)[None])[0]
    win = sees[max(0, rc[0] - 1) : max(0, rc[0] + 2), max(0, rc[1] - 1) : max(0, rc[1] + 2)]
    return bool(win.any())


def _seeing_cell(
    sees: NDArray[np.bool_],
    block: tuple[int, int],
    factor: int,
    cell: NDArray[np.int64],
    data: NDArray[np.int8] | None = None,
    radius: float = 0.0,
) -> tuple[int, int]:
    """The fine cell of planning cell ``block`` that lies in ``sees`` nearest to ``cell``
    (the block holds one: :func:`_seeing_states`), among those farther than ``radius``
    [cells] from every occupied cell of ``data`` (the map's cells, of the same shape; the
    robot fits there) when there are any: a planning cell's centre is clear of obstacles, its corners
    need not be."""
    r0, c0 = block[0] * factor, block[1] * factor
    rr, cc = np.nonzero(sees[r0 : r0 + factor, c0 : c0 + factor])
    rr, cc = rr + r0, cc + c0
    if data is not None and radius > 0.0:
        pad = math.ceil(radius)
        wr0, wc0 = max(0, r0 - pad), max(0, c0 - pad)
        orr, occ = np.nonzero(data[wr0 : r0 + factor + pad, wc0 : c0 + factor + pad] == OCCUPIED)
        if orr.size:
            d2 = (rr[:, None] - orr[None, :] - wr0) ** 2 + (cc[:, None] - occ[None, :] - wc0) ** 2
            fits = d2.min(axis=1) > radius * radius
            if fits.any():
                rr, cc = rr[fits], cc[fits]
    k = int(np.argmin((rr - cell[0]) ** 2 + (cc - cell[1]) ** 2))
    return int(rr[k]), int(cc[k])


#: What a background replan decides, taken whole by :meth:`SearchAgent._adopt`.
_PLAN_FIELDS = (
    "_goal", "_solution", "_mdp", "_coarse", "_path_xy", "_approach", "_plan_time", "_plan_grid",
    "_plan_regime", "_planned", "_heading_to", "_face", "_facing", "_grown_look", "_hidden",
    "_viewing_since",
)


@dataclass(slots=True)
class _MissionEvidence:
    """This mission's class evidence of an object from a saved map
    (:meth:`SearchAgent._mission_confirms`)."""

    loglik: NDArray[np.float64]  #: sum of log p(L | c) of its detections in this mission
    target_votes: int = 0  #: how many of them have a target class as their most likely one
    n: int = 0  #: how many there were
    last_is_target: bool = False  #: the latest one has (this frame's, when it was detected)

    def add(self, loglik: NDArray[np.float64], is_target: bool) -> None:
        self.loglik = self.loglik + loglik
        self.target_votes += int(is_target)
        self.n += 1
        self.last_is_target = is_target

    def absorb(self, other: _MissionEvidence) -> None:
        """Take the evidence of an object merged into this one."""
        self.loglik = self.loglik + other.loglik
        self.target_votes += other.target_votes
        self.n += other.n


@dataclass(frozen=True, slots=True)
class _PlanState:
    """What a replan may add to, as it was when the replan started."""

    unreachable: frozenset[int]
    blocked: Any
    invalidations: int
    seg_grid: Any

    @classmethod
    def of(cls, agent: SearchAgent) -> _PlanState:
        return cls(frozenset(agent.unreachable_objects), agent._blocked,
                   agent._invalidations, agent._seg_grid)


class SearchAgent:
    """Search for an object of class ``target`` in an unknown building.

    Parameters
    ----------
    target : str
        The class to find, a name of ``classes`` (or an alias the prior resolves).
    classes : sequence of str
        The detector's class vocabulary: ``Detection.confidences`` are over these.
    prior : SemanticPrior or None
        The semantic prior; default ``SemanticPrior.default()`` (loaded on construction).
    params : SearchParams
        The paper's thresholds and the ablation switches.
    detector_model : DirichletDetectorModel or None
        Default ``DirichletDetectorModel.symmetric(len(classes), 2.0)``
        (:data:`DEFAULT_TRUE_CLASS_ALPHA`).
    config : AgentConfig
        Robot and loop settings.
    fused_map : FusedMap or None
        A map from an earlier mission in the same building and world frame: its objects
        seed the object map, and its grid is merged into every frame's SLAM grid (live
        cells win, :func:`~semsearch.mapping.merge_grids`), so the robot plans through
        known space toward remembered objects from the first frame; exploration frontiers
        are those of what this mission's scans have swept
        (:class:`~semsearch.mapping.lifelong.MissionCoverage`). A remembered object
        is declared only after this mission detects it again; its existence starts at its
        saved existence times the probability that it has not moved since it was last seen
        (``mobility``), and falls as the robot looks at its place without detecting it.
    mobility : MobilityModel or None
        Per-class mobility rates of remembered objects; default
        :meth:`MobilityModel.default() <semsearch.mapping.mobility.MobilityModel.default>`.
    rng : int, Generator or None
        Seeds the solver's trial sampling.

    Examples
    --------
    >>> from semsearch.prior import SemanticPrior
    >>> agent = SearchAgent("Television", ["Television", "Sofa"], prior=SemanticPrior.uniform())
    >>> agent.status
    'EXPLORE'
    """

    def __init__(
        self,
        target: str,
        classes: Sequence[str],
        *,
        prior: Any = None,
        params: SearchParams | None = None,
        detector_model: DirichletDetectorModel | None = None,
        config: AgentConfig | None = None,
        fused_map: FusedMap | None = None,
        rng: Any = None,
        mobility: MobilityModel | None = None,
    ) -> None:
        if not isinstance(target, str) or not target:
            raise TypeError(f"target must be a non-empty str, got {_short(target)}")
        if prior is None:
            from semsearch.prior import SemanticPrior

            prior = SemanticPrior.default()
        if not callable(getattr(prior, "target_probability", None)):
            raise TypeError(f"prior must have target_probability(target, evidence), got {_short(prior)}")
        self.params = SearchParams() if params is None else params
        if not isinstance(self.params, SearchParams):
            raise TypeError(f"params must be a SearchParams, got {_short(params)}")
        self.config = AgentConfig() if config is None else config
        if not isinstance(self.config, AgentConfig):
            raise TypeError(f"config must be an AgentConfig, got {_short(config)}")
        names = tuple(classes) if not isinstance(classes, str) else None
        if not names:
            raise ValueError(f"classes must be a non-empty sequence of str, got {_short(classes)}")
        if detector_model is None:
            detector_model = DirichletDetectorModel.symmetric(len(names), DEFAULT_TRUE_CLASS_ALPHA)
        if fused_map is not None:
            if not isinstance(fused_map, FusedMap):
                raise TypeError(f"fused_map must be a FusedMap, got {_short(fused_map)}")
            if fused_map.classes != names:
                raise ValueError(
                    f"fused_map.classes must equal classes, got {list(fused_map.classes)} and {list(names)}"
                )
            self._objects = ObjectMap.from_objects(names, fused_map.objects, detector_model=detector_model)
        else:
            self._objects = ObjectMap(names, detector_model=detector_model)
        self.target = target
        self.prior = prior
        self._rng = check_rng(rng)
        # Fails now, not mid-mission, when the target is no class of the map.
        probe = FusedMap(grid=OccupancyGrid(data=np.zeros((1, 1), np.int8), resolution=1.0), classes=names)
        object_target_probabilities(probe, target, prior)
        self._target_cols = _target_columns(probe, target, prior)
        self._target_mask = np.zeros(len(names), dtype=bool)  # the target's classes, as a mask
        self._target_mask[list(self._target_cols)] = True

        self._track: RoomTrack | None = None
        self._seg_grid: OccupancyGrid | None = None
        self._fused: FusedMap | None = fused_map
        # Lifelong: the saved grid merged into each frame's, the swept cells of this mission,
        # and the existence prior of each remembered object (set at the first frame).
        self._saved_grid = None if fused_map is None else fused_map.grid
        self._coverage = None if fused_map is None else MissionCoverage(self.config.visibility_range[1])
        # Camera coverage (AgentConfig.camera_coverage): the cells the detector has faced, and
        # those it faced from within exhausted_radius; _facing once the map's frontiers ran
        # out and the faced space's are explored.
        cfg = self.config
        self._view_fov = cfg.coverage_field_of_view()
        self._faced_cov: MissionCoverage | None = None
        self._near_faced: MissionCoverage | None = None
        if cfg.camera_coverage:
            self._faced_cov = MissionCoverage(cfg.visibility_range[1], self._view_fov)
            self._near_faced = MissionCoverage(cfg.exhausted_radius, self._view_fov)
        self._facing = False
        #: Whether any frame has brought a scan: the faced space is only known from scans,
        #: so without one the mission ends by the paper's rule.
        self._scanned = False
        #: A look goal whose target states were grown by the goal reach (no cell the map
        #: sees its object from was reachable): (object id, planning grid, target states).
        #: Standing in them the robot looks, so the existence filter counts its misses.
        self._grown_look: tuple[int, OccupancyGrid, NDArray[np.bool_]] | None = None
        self._sight_memo: tuple[OccupancyGrid, tuple[int, float, float], NDArray[np.bool_]] | None = None
        self._mobility = MobilityModel.default() if mobility is None else mobility
        #: Prior existence probability of each object of the saved map at the first frame
        #: (its saved existence times the mobility model's probability that it stayed).
        self.remembered_existence: dict[int, float] = {}
        # This mission's class evidence of each object that holds a saved map's belief
        # (merges carry it on to the object kept), by id (_check_done).
        self._mission_evidence: dict[int, _MissionEvidence] = {}
        #: Per object: how many of its detections each class explains best (_count_votes).
        self._votes: dict[int, NDArray[np.int64]] = {}
        self._goal: Goal | None = None
        self._planned = False
        self._solution: Solution | None = None
        self._mdp: GridMDP | None = None
        self._coarse: OccupancyGrid | None = None
        self._path_xy = np.zeros((0, 2))
        self._plan_time = -math.inf
        self._plan_grid: OccupancyGrid | None = None
        self._plan_regime = ""
        self._status = MissionStatus.EXPLORE
        self._declared: Declaration | None = None
        self._exhausted: NDArray[np.bool_] | None = None
        # Frontier cells no plan reached, set aside until unreachable_retry has passed:
        # (mask, since [s], known cells of the map then).
        self._blocked: tuple[NDArray[np.bool_], float, int] | None = None
        # Frontier cells that came back from a retry: set aside again, they are exhausted.
        self._retried: NDArray[np.bool_] | None = None
        # Frontier cells the robot stood at without a line of sight to them (behind the wall
        # it stood at): looked at from where they are seen once no other frontier is left
        # (_view_blocked), exhausted when no reachable cell sees them. Only replans change
        # it, and always by assigning a new array (_adopt takes it whole).
        self._hidden: NDArray[np.bool_] | None = None
        # When the view plans toward hidden cells started without a view since (None: no
        # such plan): after unreachable_retry of them, the hidden cells are exhausted.
        self._viewing_since: float | None = None
        # The last _frontier_view: (the explored view it was made from, the result). A
        # replan asks for it per goal attempt; grids are immutable, so identity is enough.
        self._pocketless: tuple[OccupancyGrid, OccupancyGrid] | None = None
        #: Objects whose goal had no reachable reward, tried again after ``unreachable_retry``.
        self.unreachable_objects: set[int] = set()
        self._unreachable_at: dict[int, float] = {}
        # Cells swept by the range scans from within exhausted_radius, and the last goal's
        # frontier cells among them at the last replan (grid shape, (N, 2) cells).
        self._near = MissionCoverage(self.config.exhausted_radius)
        self._seen_close: tuple[tuple[int, int], NDArray[np.intp]] | None = None
        self._unreachable_known: dict[int, int] = {}  # known cells at an object's last retry
        self._stale_out_of_reach: set[int] = set()
        self._heading_to: NDArray[np.float64] | None = None  # end of the last EXPLORE path
        # A point the robot is turning the detector to (camera coverage), and the pose
        # (x, y, yaw) at which it last finished such a turn.
        self._face: NDArray[np.float64] | None = None
        self._faced: NDArray[np.float64] | None = None
        self._seen_now: set[int] = set()
        cfg = self.config
        self._existence = ExistenceFilter(
            ExistenceModel(recall=cfg.detection_probability, false_positive_rate=cfg.false_positive_rate,
                           fov=min(cfg.detector_fov, 2.0 * math.pi), detection_range=cfg.detector_range),
            detector_model,
        )
        self._now = 0.0
        self._last_time: float | None = None
        self._lost = False
        self._probs = np.zeros(0)
        self._pose = np.zeros(3)
        self._history: list[tuple[float, NDArray[np.float64], float]] = []
        self._recovery_until = -math.inf
        self._approach = False
        # The background replan under way (asynchronous mode): (future, worker, before).
        self._job: tuple[Any, SearchAgent, _PlanState] | None = None
        self._executor: Any = None
        self._invalidations = 0
        self._rooms_stale = False
        #: How often the robot backed off after driving without moving.
        self.n_recoveries = 0
        self.cycles: list[PlanningCycle] = []

    # -- public state ------------------------------------------------------------------------
    @property
    def status(self) -> str:
        """The mission status of the last step: a :class:`MissionStatus` name ("EXPLORE", ...)."""
        return self._status.name

    @property
    def fused_map(self) -> FusedMap | None:
        """The fused map E_t of the last step (save it for the next mission)."""
        return self._fused

    @property
    def goal(self) -> Goal | None:
        """The goal of the last planning cycle."""
        return self._goal

    @property
    def path(self) -> NDArray[np.float64]:
        """The planned path (N, 2) [m] of the last planning cycle."""
        return self._path_xy

    @property
    def planning_grid(self) -> OccupancyGrid | None:
        """The coarse planning grid of the last cycle (its transforms are the planner's)."""
        return self._coarse

    @property
    def planning_time(self) -> float:
        """Wall time spent planning so far [s]."""
        return float(sum(c.wall_time for c in self.cycles))

    # -- the loop ------------------------------------------------------------------------------
    def step(self, observation: Observation) -> Command:
        """Take one frame; return the command for the robot.

        With ``AgentConfig.synchronous`` False (the default) a replan runs in a background
        thread and this call waits for it at most ``AgentConfig.step_budget``
        (:class:`AgentConfig`); call :meth:`close` when done with the agent to end the thread.
        """
        t_step = _time.perf_counter()
        if not isinstance(observation, Observation):
            raise TypeError(f"observation must be an Observation, got {_short(observation)}")
        if self._status in (MissionStatus.DONE, MissionStatus.FAILED):
            return self._stop_command()
        obs = observation
        if self._last_time is not None and obs.time < self._last_time:
            raise ValueError(
                f"observation.time must not go backwards, got {obs.time!r} after {self._last_time!r} "
                "(a restarted clock needs a new SearchAgent; pass fused_map=agent.fused_map to keep the map)"
            )
        self._last_time = float(obs.time)
        grid: OccupancyGrid = obs.grid
        if self._saved_grid is not None:
            grid = self._lifelong_grid(obs)
        pose = np.asarray(obs.pose_mean, dtype=np.float64)
        pose_cov = np.asarray(obs.pose_cov, dtype=np.float64)
        self._pose = pose
        self._lost = _position_sigma(pose_cov) > self.config.lost_sigma
        self._retry_unreachable(obs.time, grid)
        self._retry_blocked(obs.time, grid)
        detections = list(obs.detections)
        change = self._objects.update(detections, pose, pose_cov, obs.time)
        # log p(L | c) of every detection associated with an object, once per frame: the
        # votes of all objects and the mission evidence of remembered ones read it.
        model = self._objects.detector_model
        loglik = [None if oid < 0 else np.asarray(model.log_likelihood(det.confidences), dtype=np.float64)
                  for det, oid in zip(detections, change.assignment)]
        self._count_votes(change, loglik)
        if self._mission_evidence:
            self._gather_mission_evidence(change, loglik)
        self._seen_now = {i for i in change.assignment if i >= 0}
        self._now = float(obs.time)
        self._update_existence(change, detections, pose, pose_cov, grid)
        rooms = self._update_rooms(grid)
        # Checked at the boundary (the Observation, the ObjectMap, track_rooms): no whole-map
        # validation passes per frame.
        self._fused = FusedMap._fuse_trusted(
            grid, tuple(self._objects.objects), rooms, self._objects.classes, obs.time
        )
        # p_i(c_T) of this frame's objects, in fused-map order: read by the completion check
        # and the regime test, computed once per frame.
        self._probs = object_target_probabilities(self._fused, self.target, self.prior)

        done = self._check_done(self._fused)
        if done is not None:
            self._declare(done)
            return self._stop_command()
        if self._job is not None:
            self._collect_plan(0.0)
            if self._status in (MissionStatus.DONE, MissionStatus.FAILED):
                return self._stop_command()
        if obs.scan_ranges is not None and obs.scan_angles is not None:
            # A frame without a scan (a dropped message) adds nothing to what was faced.
            self._scanned = True
            self._near.update(grid, pose, obs.scan_angles, obs.scan_ranges)
            if self._faced_cov is not None and self._near_faced is not None:
                self._faced_cov.update(grid, pose, obs.scan_angles, obs.scan_ranges)
                self._near_faced.update(grid, pose, obs.scan_angles, obs.scan_ranges)
        if self._job is None and self._should_replan(obs, grid, pose):
            self._exhaust_seen_frontiers(grid)
            if self.config.synchronous:
                self._replan(obs, grid, pose, pose_cov)
            else:
                self._start_replan(obs, grid, pose, pose_cov)
                self._collect_plan(self.config.step_budget - (_time.perf_counter() - t_step))
            if self._status in (MissionStatus.DONE, MissionStatus.FAILED):
                return self._stop_command()
        v, w = self._recover(obs.time, pose)
        if v is None:
            v, w = self._control(pose)
        self._history.append((float(obs.time), pose.copy(), v))
        return Command(v=v, omega=w, path=self._path_xy, status=self._status.name)

    def _lifelong_grid(self, obs: Observation) -> OccupancyGrid:
        """The saved map merged into this frame's SLAM grid; records the swept cells and, at
        the first frame, the remembered objects' existence priors (class docstring)."""
        grid = merge_grids(self._saved_grid, obs.grid)  # type: ignore[arg-type]
        if not self.remembered_existence and self._fused is not None:
            for o in self._fused.objects:
                cls = self._objects.classes[o.most_likely_class]
                r = o.existence * self._mobility.existence(cls, float(obs.time) - o.last_seen)
                self.remembered_existence[o.id] = r
                self._mission_evidence[o.id] = _MissionEvidence(np.zeros(len(self._objects.classes)))
                self._existence.birth(o.id, r)
            self._objects.set_existence(self.remembered_existence)
        if self._coverage is not None and obs.scan_ranges is not None and obs.scan_angles is not None:
            self._coverage.update(grid, obs.pose_mean, obs.scan_angles, obs.scan_ranges)
        else:
            self._coverage = None  # no scans: explore the merged grid's own frontiers
        return grid

    # -- background planning (AgentConfig.synchronous = False) -----------------------------
    def close(self) -> None:
        """Wait for a background replan under way and end the planning thread."""
        if self._job is not None:
            self._collect_plan(None)
        if self._executor is not None:
            self._executor.shutdown(wait=True)
            self._executor = None

    def __enter__(self) -> SearchAgent:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _start_replan(
        self, obs: Observation, grid: OccupancyGrid, pose: NDArray[np.float64], pose_cov: NDArray[np.float64]
    ) -> None:
        """Start :meth:`_replan` in the planning thread, on a copy of the agent whose
        mutable state is its own (:meth:`_adopt` merges it back)."""
        if self._executor is None:
            from concurrent.futures import ThreadPoolExecutor

            self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="semsearch-planner")
        before = _PlanState.of(self)
        worker = copy.copy(self)
        worker._job = None
        worker._executor = None
        worker.unreachable_objects = set(self.unreachable_objects)
        worker._unreachable_at = dict(self._unreachable_at)
        worker._exhausted = None if self._exhausted is None else self._exhausted.copy()
        if self._coverage is not None:  # updated in place by this thread's scans
            worker._coverage = self._coverage.snapshot()
        if self._faced_cov is not None:
            worker._faced_cov = self._faced_cov.snapshot()
        worker.cycles = []
        resegment, self._rooms_stale = self._rooms_stale, False
        future = self._executor.submit(worker._background_replan, obs, grid, pose.copy(), pose_cov.copy(),
                                       resegment)
        self._job = (future, worker, before)

    def _background_replan(
        self, obs: Observation, grid: OccupancyGrid, pose: NDArray[np.float64], pose_cov: NDArray[np.float64],
        resegment: bool,
    ) -> None:
        """The planning thread's job: the rooms first when they are due, then the replan."""
        if resegment:
            fused = self._fused
            assert fused is not None
            labels = self._segment_rooms(grid)
            self._fused = FusedMap._fuse_trusted(grid, fused.objects, labels, fused.classes, fused.stamp)
        self._replan(obs, grid, pose, pose_cov)

    def _collect_plan(self, wait: float | None) -> None:
        """Adopt the background replan if it is done, waiting at most ``wait`` [s]
        (None: until it is)."""
        assert self._job is not None
        future, worker, before = self._job
        if wait is not None and not future.done():
            from concurrent.futures import TimeoutError as _Timeout

            try:
                future.result(timeout=max(0.0, wait))
            except _Timeout:
                return
            except BaseException:
                pass  # raised again below, from the main thread
        self._job = None
        future.result()  # a replan's exception is the step's
        self._adopt(worker, before)

    def _adopt(self, worker: SearchAgent, before: _PlanState) -> None:
        """Take the plan of a finished background replan, and merge what it set aside
        with what this thread changed meanwhile (both only add, except the retries)."""
        for name in _PLAN_FIELDS:
            setattr(self, name, getattr(worker, name))
        if self._status not in (MissionStatus.DONE, MissionStatus.FAILED):
            self._status = worker._status
        added = worker.unreachable_objects - before.unreachable
        self.unreachable_objects |= added
        for oid in added:
            self._unreachable_at[oid] = worker._unreachable_at[oid]
        ex, mine = worker._exhausted, self._exhausted
        if ex is not None and mine is not None and mine.shape == ex.shape:
            ex = ex | mine
        self._exhausted = ex
        if worker._blocked is not before.blocked:  # the replan set frontier cells aside
            self._blocked = worker._blocked
        self.cycles.extend(worker.cycles)
        if worker._seg_grid is not before.seg_grid and self._seg_grid is before.seg_grid:
            # The planning thread re-segmented, and this thread did not meanwhile.
            self._track, self._seg_grid = worker._track, worker._seg_grid
        if self._invalidations != before.invalidations:
            self._planned = False  # this thread asked for a new plan while that one was made

    #: How reward images are built from weight images (the baseline overrides it).
    _reward_builder = staticmethod(gaussian_reward)

    # -- rooms ---------------------------------------------------------------------------------
    def _changed_fraction(self, old: OccupancyGrid | None, new: OccupancyGrid) -> float:
        if old is new:  # a SLAM that publishes its map less often than the pose
            return 0.0
        if (
            old is None
            or old.shape != new.shape
            or old.origin != new.origin
            or old.resolution != new.resolution
        ):
            return 1.0
        return float(np.count_nonzero(old.data != new.data)) / new.data.size

    def _update_rooms(self, grid: OccupancyGrid) -> NDArray[np.int32]:
        old = self._seg_grid
        if self._track is not None and self._changed_fraction(old, grid) < self.config.map_change_fraction:
            return self._track.labels
        if (
            not self.config.synchronous
            and self._track is not None
            and old is not None
            and old.shape == grid.shape
            and old.origin == grid.origin
            and old.resolution == grid.resolution
        ):
            # Asynchronous: the planning thread re-segments with its next replan (a
            # building's segmentation takes longer than a step may); the labels of the
            # last segmentation serve meanwhile (same grid geometry, so they still fit).
            self._rooms_stale = True
            return self._track.labels
        return self._segment_rooms(grid)

    def _segment_rooms(self, grid: OccupancyGrid) -> NDArray[np.int32]:
        """Segment ``grid`` into rooms, keeping the IDs of the last segmentation."""
        old = self._seg_grid
        labels = segment_rooms(grid)
        previous = self._track
        offset = (0, 0)
        if previous is not None and old is not None:
            if old.resolution != grid.resolution or old.origin[2] != grid.origin[2]:
                previous = None
            else:
                offset = (
                    round((old.origin[1] - grid.origin[1]) / grid.resolution),
                    round((old.origin[0] - grid.origin[0]) / grid.resolution),
                )
        self._track = track_rooms(labels, previous, offset=offset)
        self._seg_grid = grid
        return self._track.labels

    # -- goal regime and completion --------------------------------------------------------------
    def _update_existence(
        self, change: Any, detections: list[Any], pose: NDArray[np.float64], pose_cov: NDArray[np.float64],
        grid: OccupancyGrid,
    ) -> None:
        """One frame of the existence filter (class docstring); writes the beliefs into the
        object map. A lost robot cannot tell what it should see: no update then."""
        filt = self._existence
        for kept, removed in change.merged:
            filt.merge(kept, removed)
        detected: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        for det, oid in zip(detections, change.assignment):
            if oid >= 0:
                # init_object_position without its checks: the pose and the detections were
                # checked by the Observation and the object map (ranges >= MIN_RANGE).
                z = np.array([det.range, det.bearing])
                detected[oid] = _init_object_position(pose, pose_cov, z, np.asarray(det.meas_cov))
        objects = self._objects.objects
        beliefs: dict[int, float] = {}
        if not self._lost:
            beliefs = filt.update(objects, detected, pose, pose_cov, grid, in_view=self._in_region)
        for oid in change.created:
            if oid in self._objects:
                filt.birth(oid)
                beliefs[oid] = filt.probability(oid)
        if beliefs:
            self._objects.set_existence(beliefs)

    @property
    def existence(self) -> dict[int, float]:
        """P(exists) of every object of the map (the existence filter's belief)."""
        return {o.id: o.existence for o in self._objects.objects}

    def _check_done(self, fused: FusedMap) -> Any:
        """The object to declare: P(exists) x p_i(c_T) > 1 - epsilon, detected in this frame
        from within ``visibility_range`` (the robot stands in its visibility region), the
        pose belief not lost. An object known only from an earlier mission's map must be
        looked at again first, and is declared only by a detection the detector model
        explains best as the target, once this mission's detections of it alone make it
        the target (:meth:`_mission_confirms`).

        Its class belief comes from the earlier mission's many detections, so one detection
        of a small object at its place (a remote control on the stand the television stood
        on before it was moved, a watch next to a television hidden from here) does not move
        it below 1 - epsilon; associated with it, that detection declared the television."""
        probs = self._probs
        if probs.size == 0 or self._lost:
            return None
        for i in np.argsort(-probs, kind="stable"):
            if probs[i] <= 1.0 - self.params.epsilon:
                break
            obj = fused.objects[int(i)]
            if obj.id in self._seen_now and self._in_range(obj):
                evidence = self._mission_evidence.get(obj.id)
                if evidence is not None and not (
                    evidence.last_is_target and self._mission_confirms(evidence, obj.existence)
                ):
                    continue
                if evidence is None and not self._plurality(obj.id):
                    continue
                return (obj, float(probs[i]))
        return None

    def _count_votes(self, change: Any, loglik: list[NDArray[np.float64] | None]) -> None:
        """Per object, how many of its detections the detector model explains best by each
        class, argmax_c log p(L | c) (``loglik``, per detection, None for one associated
        with no object; :meth:`_plurality`); an object merged into another hands its
        counts on."""
        votes = self._votes
        for kept, removed in change.merged:
            gone = votes.pop(removed, None)
            if gone is not None:
                votes[kept] = gone if kept not in votes else votes[kept] + gone
        for ll, oid in zip(loglik, change.assignment):
            if ll is not None:
                v = votes.get(int(oid))
                if v is None:
                    v = votes[int(oid)] = np.zeros(ll.size, dtype=np.int64)
                v[int(np.argmax(ll))] += 1

    def _plurality(self, object_id: int) -> bool:
        """The target is the class that explains more of the object's detections best than
        any other class does (:meth:`_check_done`).

        The class posterior of one object multiplies the likelihoods of all the detections
        associated with it; when they come from several objects (a side table, a pen and a
        credit card seen after a pose jump, or two false detections at one place) it can
        settle on a class that none of them ranks first: a toilet with p > 0.99 in a house
        that has none (soak run, session 14). The votes of a real target's detections go to
        its class more often than to any other one for any detector better than chance
        (with 40 classes and the weakest detector the benchmarks use, 11 % of them against
        2 % for each other class), so it is declared a few detections later at most; a
        majority (more than half) would block a weak detector's targets for good."""
        v = self._votes.get(int(object_id))
        if v is None:
            return True  # never detected (known from elsewhere): other rules decide
        is_target = self._target_mask
        others = v[~is_target]
        return int(v[is_target].sum()) > (int(others.max()) if others.size else 0)

    def _gather_mission_evidence(self, change: Any, loglik: list[NDArray[np.float64] | None]) -> None:
        """Add this frame's detections of the objects from the saved map (``loglik``, as
        :meth:`_count_votes` takes it) to their mission evidence (an object merged into
        another hands its evidence on)."""
        ev = self._mission_evidence
        for kept, removed in change.merged:
            gone = ev.pop(removed, None)
            if gone is not None:
                if kept in ev:
                    ev[kept].absorb(gone)
                else:
                    ev[kept] = gone
        for ll, oid in zip(loglik, change.assignment):
            if ll is not None and oid in ev:
                ev[oid].add(ll, int(np.argmax(ll)) in self._target_cols)

    def _mission_confirms(self, evidence: _MissionEvidence, existence: float) -> bool:
        """This mission's detections alone make an object the target: P(exists) times the
        class posterior of its mission evidence under a uniform prior (the belief a fresh
        object would hold from them) passes 1 - epsilon, and most of them, one by one, are
        explained best as the target.

        The earlier mission's class belief says where to look, not what stands there now.
        Where a moved television stood, the detections of the objects left on its stand (a
        key chain, a pencil, a desk lamp, the dresser) were associated with the remembered
        television, and one in about 150 ranks the target first: one such detection
        declared the television there. The posterior of their summed likelihoods assumes
        they come from one object and, of ten detections of four classes, chose the
        television, which explains none of them best but none of them badly; that one in
        eleven looked like a television says they do not come from one object (lifelong
        bench, session 12)."""
        if 2 * evidence.target_votes <= evidence.n:
            return False
        post = np.exp(evidence.loglik - evidence.loglik.max())
        post /= post.sum()
        return existence * float(np.sum(post[self._target_cols])) > 1.0 - self.params.epsilon

    def _in_region(self, obj: Any) -> bool:
        """The robot's cell (or a neighbour, :func:`_sees_from`) lies in the visibility
        region of ``obj`` on the map, for the object of the look goal under way and the
        candidates the planner may send the robot to look at (p > tau), or, for the object
        of a look goal whose target states were grown by the goal reach, its planning cell
        is one of them: where it stands looking, the existence filter must count what it
        does not see (so a look ends, by a detection or by the belief falling, wherever the
        planner put the robot)."""
        fused = self._fused
        if fused is None:
            return False
        goal = self._goal
        looking = goal is not None and goal.status is not MissionStatus.EXPLORE and goal.object_id == obj.id
        p_target = obj.existence * float(np.sum(obj.class_probs[self._target_cols]))
        if not looking and p_target <= self.params.tau:
            return False
        grid = fused.grid
        rc = grid.world_to_cell(self._pose[:2])[0]
        if not grid.cell_inside(rc[None])[0]:
            return False
        grown = self._grown_look
        if grown is not None and grown[0] == obj.id:
            cc = grown[1].world_to_cell(self._pose[None, :2])[0]
            if grown[1].cell_inside(cc[None])[0] and grown[2][cc[0], cc[1]]:
                return True
        return _sees_from(grid, self._sight_region(obj, grid), self._pose)

    def _sight_region(self, obj: Any, grid: OccupancyGrid) -> NDArray[np.bool_]:
        """The cells of ``grid`` from which the robot sees ``obj`` on the map: its visibility
        region over ``visibility_range`` (for an object of an earlier mission's map, the
        region in which unknown cells near it do not hide it, as :meth:`_look_again` plans
        with). The existence filter counts a miss where the robot stands in it, and a look
        goal's target states stand in it. Remembered for the last grid and object."""
        key = (int(obj.id), float(obj.mean[0]), float(obj.mean[1]))
        memo = self._sight_memo
        if memo is not None and memo[0] is grid and memo[1] == key:
            return memo[2]
        d_min, d_max = self.config.visibility_range
        if obj.id in self.remembered_existence:  # lifelong: as _look_again placed the robot
            region = remembered_visibility_region(grid, obj.mean, d_min, d_max)
        else:
            region = visibility_region(grid, obj.mean, d_min, d_max)
        self._sight_memo = (grid, key, region)
        return region

    def _look_region(self, goal: Goal, grid: OccupancyGrid) -> NDArray[np.bool_] | None:
        """For a goal that sends the robot to look at an object (not EXPLORE), the cells it
        sees the object from (:meth:`_sight_region`); None for exploration."""
        if goal.status is MissionStatus.EXPLORE or goal.object_id is None:
            return None
        obj = self._find_object(goal.object_id)
        return None if obj is None else self._sight_region(obj, grid)

    def _invalidate_plan(self) -> None:
        """Replan at the next step (also after a background replan that started before)."""
        self._planned = False
        self._invalidations += 1

    def _exhaust_seen_frontiers(self, grid: OccupancyGrid) -> None:
        """Frontier cells of the last goal that the range scans swept from within
        ``exhausted_radius`` by the previous replan, and that are frontier cells still: the
        sensor does not resolve the unknown space beyond them from where the robot went, so
        they are marked exhausted (the rule for a frontier the robot stands at, extended to
        those it drives past; without it the robot re-drives a corridor along a wall whose
        far side it cannot see, back and forth)."""
        goal, before = self._goal, self._seen_close
        self._seen_close = None
        if goal is None or goal.status is not MissionStatus.EXPLORE or not goal.edges:
            return
        cells = np.concatenate([e.cells for e in goal.edges])
        if before is not None and before[0] == grid.shape and before[1].size:
            old = before[1]
            still = frontier_cells_at(self._explored(grid).data, old)
            if still.any():
                mask = np.zeros(grid.shape, dtype=bool)
                mask[old[still, 0], old[still, 1]] = True
                self._mark_exhausted(grid, mask)
        near = self._near_faced if self._facing and self._near_faced is not None else self._near
        self._seen_close = (grid.shape, cells[near.swept(grid, cells)])

    def _passable_frontiers(
        self, grid: OccupancyGrid, rooms: NDArray[np.integer] | None = None, min_size: int = 15
    ) -> Sequence[FrontierEdge]:
        """:meth:`_frontier_detector` with edges as short as an opening the robot fits
        through leaves (``min_size`` is not used)."""
        return self._frontier_detector(grid, rooms, self._passable_cells(grid))

    def _passable_cells(self, grid: OccupancyGrid) -> int:
        """Cells of the smallest frontier edge an opening the robot fits through leaves: its
        diameter plus clearance, at least 2."""
        cfg = self.config
        return max(2, math.ceil(2.0 * (cfg.robot_radius + cfg.clearance) / grid.resolution))

    def _candidate_out_of_reach(self, now: float) -> bool:
        """An object set aside as unreachable less than ``unreachable_retry`` ago whose
        probability of being a target exceeds epsilon (once retried and set aside again,
        it counts again only if the map is not the same: see :meth:`_retry_unreachable`)."""
        fused = self._fused
        if fused is None or not self.unreachable_objects or self._probs.size != len(fused.objects):
            return False
        retry = self.config.unreachable_retry
        for o, p in zip(fused.objects, self._probs):
            if o.id not in self.unreachable_objects or p <= self.params.epsilon:
                continue
            recent = now - self._unreachable_at.get(o.id, -math.inf) < retry
            if recent and o.id not in self._stale_out_of_reach:
                return True
        return False

    def _set_unreachable(self, object_id: int, now: float) -> None:
        self.unreachable_objects.add(object_id)
        self._unreachable_at[object_id] = float(now)

    def _retry_blocked(self, now: float, grid: OccupancyGrid) -> None:
        """Frontier cells set aside as unreachable come back after ``unreachable_retry``
        if the map has grown since (a passage may have opened); otherwise they are
        exhausted for good. They come back once: a retry that finds them out of reach
        again exhausts them (:meth:`_block`), for a SLAM map grows by a few cells of noise
        every frame whether or not a passage opened."""
        if self._blocked is None or now - self._blocked[1] < self.config.unreachable_retry:
            return
        mask, _, known = self._blocked
        self._blocked = None
        if mask.shape == grid.shape and int(np.count_nonzero(grid.data != -1)) <= known:
            self._mark_exhausted(grid, mask)
        elif mask.shape == grid.shape:
            old = self._retried
            self._retried = mask if old is None or old.shape != mask.shape else old | mask
        self._invalidate_plan()

    def _block(self, grid: OccupancyGrid, cells: NDArray[np.bool_], now: float) -> None:
        again = self._retried
        if again is not None and again.shape == grid.shape:
            twice = cells & again
            if twice.any():
                self._mark_exhausted(grid, twice)  # out of reach at their retry too
                cells = cells & ~again
                if not cells.any():
                    return
        if self._blocked is not None and self._blocked[0].shape == grid.shape:
            mask, since, known = self._blocked
            self._blocked = (mask | cells, since, known)
        else:
            self._blocked = (cells.copy(), float(now), int(np.count_nonzero(grid.data != -1)))

    def _retry_unreachable(self, now: float, grid: OccupancyGrid | None = None) -> None:
        """Objects set aside as unreachable are tried again after ``unreachable_retry``. One
        whose retry finds the map as it was (no more known cells) no longer keeps the
        mission from ending FAILED (:meth:`_candidate_out_of_reach`)."""
        retry = self.config.unreachable_retry
        known = -1 if grid is None else int(np.count_nonzero(grid.data != -1))
        for oid, t in list(self._unreachable_at.items()):
            if now - t >= retry:
                del self._unreachable_at[oid]
                self.unreachable_objects.discard(oid)
                before = self._unreachable_known.get(oid)
                if before is not None and 0 <= known <= before:
                    self._stale_out_of_reach.add(oid)
                self._unreachable_known[oid] = known

    def _in_range(self, obj: Any) -> bool:
        d_min, d_max = self.config.visibility_range
        dist = float(np.hypot(*(np.asarray(obj.mean) - self._pose[:2])))
        return d_min <= dist <= d_max

    def _regime(self, fused: FusedMap) -> str:
        """EXPLORE or REDUCE_UNCERTAINTY by the thresholds alone (no frontier work)."""
        probs = self._probs
        aside = self.unreachable_objects
        keep = [k for k, o in enumerate(fused.objects) if o.id not in aside]
        best = float(probs[keep].max()) if keep else 0.0
        if best <= self.params.tau or not self.params.use_uncertainty_reduction:
            return MissionStatus.EXPLORE.name
        return MissionStatus.REDUCE_UNCERTAINTY.name

    def _declare(self, found: tuple[Any, float]) -> None:
        obj, p = found
        self._status = MissionStatus.DONE
        self._declared = Declaration(
            object_id=obj.id, class_name=self.target, class_probability=p, mean=obj.mean, cov=obj.cov
        )

    def _stop_command(self) -> Command:
        return Command(
            v=0.0, omega=0.0, path=np.zeros((0, 2)), status=self._status.name, declared=self._declared
        )

    # -- planning ---------------------------------------------------------------------------------
    def _should_replan(self, obs: Observation, grid: OccupancyGrid, pose: NDArray[np.float64]) -> bool:
        if not self._planned or self._rooms_stale:
            return True
        since = obs.time - self._plan_time
        if since >= self.config.replan_period:
            return True
        if self._regime(self._fused) != self._plan_regime:  # type: ignore[arg-type]
            return True
        if since < self.config.min_replan_interval:
            return False
        if self._changed_fraction(self._plan_grid, grid) >= self.config.map_change_fraction:
            # Exploring, keep going while the path is still good: replanning on every map
            # change makes the robot turn toward each new best frontier in turn.
            if not (self._goal is not None and self._goal.status is MissionStatus.EXPLORE) or not (
                self._explore_path_valid(grid)
            ):
                return True
            self._plan_grid = grid
        if self._goal is not None and self._goal.status is MissionStatus.EXPLORE and len(self._path_xy):
            if float(np.hypot(*(self._path_xy[-1] - pose[:2]))) < 0.5 * self.config.lookahead:
                return True
        elif self._goal is not None and len(self._path_xy):
            # A look goal's path ends where the controller stops (_STOP_TOLERANCE): there
            # the robot turns to the object, which the next plan says.
            if float(np.hypot(*(self._path_xy[-1] - pose[:2]))) < _STOP_TOLERANCE:
                return True
        return False

    def _toward_candidates(self, goal: Goal, grid: OccupancyGrid) -> Goal:
        """Exploring while a likely target (p > tau) is known but cannot be reached or seen
        yet (set aside, or its visibility region lies in unknown space, as for an object
        from an earlier mission's map): frontier reward at distance d from it is
        multiplied by ``1 + candidate_boost * p * exp(-d / candidate_radius)``, so the
        robot explores toward it from anywhere in the map."""
        cfg = self.config
        fused = self._fused
        if fused is None or cfg.candidate_boost == 0.0 or self._probs.size == 0:
            return goal
        reward: NDArray[np.float64] | None = None
        for obj, p in zip(fused.objects, self._probs):
            if p <= self.params.tau:
                continue
            if reward is None:
                reward = np.array(goal.reward, dtype=np.float64, copy=True)
                rows, cols = np.nonzero(reward > 0.0)
                xy = grid.cell_to_world(np.column_stack((rows, cols)))
            d = np.hypot(xy[:, 0] - float(obj.mean[0]), xy[:, 1] - float(obj.mean[1]))
            reward[rows, cols] *= 1.0 + cfg.candidate_boost * float(p) * np.exp(-d / cfg.candidate_radius)
        return goal if reward is None else replace(goal, reward=reward)

    def _committed(self, goal: Goal, grid: OccupancyGrid) -> Goal:
        """``goal`` with its reward boosted near where the last plan was heading (hysteresis,
        ``AgentConfig.commitment``)."""
        cfg = self.config
        if self._heading_to is None or cfg.commitment == 1.0:
            return goal
        rc = grid.world_to_cell(self._heading_to[None])[0]
        r = max(1, round(cfg.commitment_radius / grid.resolution))
        h, w = grid.shape
        r0, r1 = max(0, rc[0] - r), min(h, rc[0] + r + 1)
        c0, c1 = max(0, rc[1] - r), min(w, rc[1] + r + 1)
        if r0 >= r1 or c0 >= c1 or not goal.target_mask[r0:r1, c0:c1].any():
            return goal  # that frontier is gone
        yy, xx = np.mgrid[r0:r1, c0:c1]
        near = (yy - rc[0]) ** 2 + (xx - rc[1]) ** 2 <= r * r
        reward = np.array(goal.reward, dtype=np.float64, copy=True)
        reward[r0:r1, c0:c1][near] *= cfg.commitment
        return replace(goal, reward=reward)

    def _explore_path_valid(self, grid: OccupancyGrid) -> bool:
        """The exploration path still leads through free space to a frontier: no cell
        within the robot radius of it is occupied now, and unknown space still borders the
        free space around its end."""
        path = self._path_xy
        if len(path) == 0:
            return False
        res = grid.resolution
        rc = grid.world_to_cell(path)
        inside = grid.cell_inside(rc)
        if not inside.all():
            return False
        rad = self.config.robot_radius
        disk = np.argwhere(_disk(rad / res)) - math.floor(rad / res)
        cells = (rc[:, None, :] + disk[None, :, :]).reshape(-1, 2)
        h, w = grid.shape
        ok = (cells[:, 0] >= 0) & (cells[:, 0] < h) & (cells[:, 1] >= 0) & (cells[:, 1] < w)
        if np.any(grid.data[cells[ok, 0], cells[ok, 1]] == 1):
            return False
        r = max(2, math.ceil(self.config.reach / res) + 1)
        r0, c0 = int(rc[-1, 0]), int(rc[-1, 1])
        rows, cols = slice(max(0, r0 - r), r0 + r + 1), slice(max(0, c0 - r), c0 + r + 1)
        win = grid.data[rows, cols]
        cov = self._explored_coverage()
        if cov is not None:  # the frontiers explored are those of the swept or faced space
            win = np.where(cov.swept_window(grid, rows, cols), win, np.int8(-1))
        unknown = win == -1
        near_unknown = ndimage.binary_dilation(unknown, structure=np.ones((3, 3), bool))
        return bool(np.any(near_unknown & (win == 0)))

    def _frontier_detector(
        self, grid: OccupancyGrid, rooms: NDArray[np.integer] | None = None, min_size: int = 15
    ) -> Sequence[FrontierEdge]:
        view = self._frontier_view(grid)
        edges = detect_frontiers(view, rooms, min_size)
        ex = None  # the cells exhausted, set aside as out of reach, or hidden
        for aside in (self._exhausted, None if self._blocked is None else self._blocked[0], self._hidden):
            if aside is not None and aside.shape == grid.shape:
                ex = aside if ex is None else ex | aside
        if not edges:
            return []
        # Drop the cells set aside and those that lead nowhere (inside a wall), per edge.
        leaky = wall_leak_cells(view.data, np.concatenate([e.cells for e in edges]))
        out = []
        for e, leak in zip(edges, np.split(leaky, np.cumsum([len(e.cells) for e in edges])[:-1])):
            live = ~leak
            if ex is not None:
                live &= ~ex[e.cells[:, 0], e.cells[:, 1]]
            if live.all():
                out.append(e)
            elif live.sum() >= min_size:
                cells = e.cells[live]
                out.append(
                    FrontierEdge(
                        cells=cells,
                        centroid=cells.mean(axis=0),
                        centroid_xy=grid.cell_to_world(cells).mean(axis=0),
                        room_id=e.room_id,
                    )
                )
        return out

    def _frontier_view(self, grid: OccupancyGrid) -> OccupancyGrid:
        """The map whose frontier cells are explored, and on which a hidden cell is still
        one (:meth:`_live_hidden`): :meth:`_explored` with its unknown pockets smaller than
        the robot's footprint (pi robot_radius^2) set free, for the free cells around such a
        hole are no frontier (:func:`~semsearch.mapping.frontiers.unknown_pockets`). One
        labelling pass per view, however many goals a replan tries."""
        view = self._explored(grid)
        last = self._pocketless
        if last is not None and last[0] is view:
            return last[1]
        r = self.config.robot_radius / view.resolution
        pockets = unknown_pockets(view.data, int(math.pi * r * r))
        out = view.with_data(np.where(pockets, np.int8(0), view.data)) if pockets.any() else view
        self._pocketless = (view, out)
        return out

    def _explored_coverage(self) -> MissionCoverage | None:
        """The cells outside of which the map counts as unexplored: those the detector faced
        once the map's frontiers ran out (``AgentConfig.camera_coverage``), else, on a saved
        map, those this mission's scans swept; None: the whole map."""
        if self._facing and self._faced_cov is not None:
            return self._faced_cov
        return self._coverage

    def _explored(self, grid: OccupancyGrid) -> OccupancyGrid:
        """The map whose frontiers are explored: ``grid`` with the cells outside
        :meth:`_explored_coverage` set unknown, or ``grid`` itself."""
        cov = self._explored_coverage()
        return grid if cov is None else cov.view(grid)

    def _goal_map(self) -> FusedMap:
        fused = self._fused
        assert fused is not None
        aside = self.unreachable_objects
        if not aside:
            return fused
        objs = tuple(o for o in fused.objects if o.id not in aside)
        return FusedMap._fuse_trusted(fused.grid, objs, fused.rooms, fused.classes, fused.stamp)

    def _mark_exhausted(self, grid: OccupancyGrid, cells: NDArray[np.bool_]) -> None:
        if self._exhausted is None or self._exhausted.shape != grid.shape:
            self._exhausted = np.zeros(grid.shape, bool)
        self._exhausted |= cells

    def _project(self, goal: Goal, factor: int, free: NDArray[np.bool_], res: float) -> tuple[Any, Any]:
        """Target states and reward of the coarse planning grid (module docstring).

        The dilation and the maximum filter reach ``half`` cells, so they run inside the
        bounding box of the targets and the nonzero reward grown by that much, aligned to
        the planning blocks; outside it both are zero. The result equals the whole-grid
        computation, at a cost that follows the explored part of the map.
        """
        fp = _disk(self.config.reach / res)
        half = fp.shape[0] // 2
        mask = goal.target_mask
        values = np.asarray(goal.reward)
        hc, wc = free.shape
        term_c = np.zeros((hc, wc), bool)
        reward_c = np.zeros((hc, wc), np.float64)
        boxes = [b for b in (support_box(mask, half), support_box(values != 0.0, half)) if b[0].stop > 0]
        if not boxes:
            return reward_c, term_c
        h, w = mask.shape
        r0 = min(b[0].start for b in boxes) // factor * factor
        c0 = min(b[1].start for b in boxes) // factor * factor
        r1 = min(-(-max(b[0].stop for b in boxes) // factor) * factor, h)
        c1 = min(-(-max(b[1].stop for b in boxes) // factor) * factor, w)
        term = ndimage.binary_dilation(mask[r0:r1, c0:c1], structure=fp)
        reward = ndimage.maximum_filter(values[r0:r1, c0:c1], footprint=fp, mode="constant", cval=0.0)
        tc = coarsen_mask(term, factor, rule="any")
        rc = coarsen_values(reward, factor, how="max")
        R0, C0 = r0 // factor, c0 // factor
        R1, C1 = min(R0 + tc.shape[0], hc), min(C0 + tc.shape[1], wc)
        term_c[R0:R1, C0:C1] = tc[: R1 - R0, : C1 - C0]
        reward_c[R0:R1, C0:C1] = rc[: R1 - R0, : C1 - C0]
        term_c &= free
        return reward_c, term_c

    def _replan(
        self, obs: Observation, grid: OccupancyGrid, pose: NDArray[np.float64], pose_cov: NDArray[np.float64]
    ) -> None:
        t0 = _time.perf_counter()
        cfg = self.config
        factor = cfg.factor_for(grid.resolution)
        coarse, free = planning_grid(grid, cfg.robot_radius + cfg.clearance, factor, rule="center")
        if not free.any():
            # Nowhere to go yet (the map is too small): turn in place to see more.
            self._set_plan(None, None, coarse, np.zeros((0, 2)), obs, grid, t0, 0.0, "no free planning cell")
            return
        refined = False
        grown = False  # a look goal's target states grown by the goal reach (no seeing one reachable)
        for _attempt in range(_MAX_GOAL_ATTEMPTS):
            self._grown_look = None
            goal = select_goal(
                self._goal_map(),
                self.target,
                self.prior,
                self.params,
                pose_cov,
                visibility_range=self._approach_range(grid),
                frontier_detector=self._frontier_detector,
                reward_builder=self._reward_builder,
            )
            if goal.status is MissionStatus.FAILED:
                # No frontier edge of delta cells is left; an opening the robot fits through
                # may still be (a doorway seen edge-on leaves a short frontier). FAILED only
                # when none of those is left either.
                narrow = select_goal(
                    self._goal_map(), self.target, self.prior, self.params, pose_cov,
                    visibility_range=self._approach_range(grid),
                    frontier_detector=self._passable_frontiers,
                    reward_builder=self._reward_builder,
                )
                if narrow.status is MissionStatus.EXPLORE:
                    goal = replace(narrow, reason=narrow.reason + " (frontiers the robot fits through)")
            self._goal = goal
            remembered = goal.object_id in self.remembered_existence
            reducing = goal.status is MissionStatus.REDUCE_UNCERTAINTY
            if goal.status is MissionStatus.DONE or (reducing and remembered):
                obj = next(o for o in self._fused.objects if o.id == goal.object_id)  # type: ignore[union-attr]
                # Confident but not confirmed in view (a map from an earlier mission, or
                # too few detections yet): go and look (the check above declares it).
                goal = self._look_again(goal, obj, grid, pose_cov)
                self._goal = goal
            hidden = self._live_hidden(grid) if goal.status is MissionStatus.FAILED else None
            if goal.status is MissionStatus.FAILED and (self._blocked is not None or hidden is not None):
                # Frontiers are left that no plan reaches now, or that the robot stood at
                # without seeing them. What lies beyond them may still be seen from a cell
                # the robot reaches (an alcove behind fixtures, a gap narrower than the
                # robot, a room's door): go there first. Otherwise look around until the
                # set-aside ones are tried again (_retry_blocked), rather than give up; the
                # hidden ones no reachable cell sees are exhausted.
                if self._view_blocked(obs, grid, pose, pose_cov, coarse, free, factor, t0, hidden):
                    return
                if hidden is not None:
                    self._mark_exhausted(grid, hidden)
                    self._hidden = None
                    if self._blocked is None:
                        continue
                self._set_plan(
                    None, None, coarse, np.zeros((0, 2)), obs, grid, t0, 0.0,
                    "every frontier left is unreachable for now; looking around",
                )
                return
            if goal.status is MissionStatus.FAILED and self._candidate_out_of_reach(obs.time):
                # A likely target was set aside as out of reach a moment ago: the map may
                # open a way to it (the first frames, a door); look around meanwhile.
                self._set_plan(
                    None, None, coarse, np.zeros((0, 2)), obs, grid, t0, 0.0,
                    "a candidate is out of reach for now; looking around",
                )
                return
            if goal.status is MissionStatus.FAILED and not self._in_known_space(grid, pose):
                # The pose belief puts the robot off its map (or where the map knows no free
                # space near it): "nothing left to explore" would be a statement about a map
                # it does not stand in. Look around until the map and the pose agree.
                self._set_plan(
                    None, None, coarse, np.zeros((0, 2)), obs, grid, t0, 0.0,
                    "the pose lies outside the known free space of the map; looking around",
                )
                return
            if (goal.status is MissionStatus.FAILED and self._faced_cov is not None and self._scanned
                    and not self._facing):
                # No frontier of the map is left, but the scan maps more than the camera
                # sees: search the space the detector has not faced before giving up.
                self._facing = True
                self._record(obs, t0, 0.0, None,
                             goal.reason + "; exploring the space the detector has not faced")
                continue
            if goal.status is MissionStatus.FAILED:
                self._status = MissionStatus.FAILED
                self._record(obs, t0, 0.0, None, goal.reason)
                return
            if goal.status is MissionStatus.EXPLORE:
                goal = self._toward_candidates(self._committed(goal, grid), grid)
            reward_c, term_c = self._project(goal, factor, free, grid.resolution)
            sees = None if grown else self._look_region(goal, grid)
            if sees is not None:
                _seeing_states(term_c, reward_c, sees, factor)
            mdp = GridMDP.from_grid(free, reward_c, term_c, self.params.slip, grid=coarse)
            s0 = mdp.state_of(coarse.world_to_cell(pose[:2])[0], snap=True)
            at_goal = bool(mdp.terminal[s0])
            if grown and goal.object_id is not None:
                self._grown_look = (int(goal.object_id), coarse, term_c)
            if at_goal and sees is not None and not _sees_from(grid, sees, pose):
                # The robot's planning cell holds cells that see the object, the robot's own
                # does not (a wall corner cuts the view): step to the nearest that does.
                block = (int(mdp.cells[s0][0]), int(mdp.cells[s0][1]))
                cell = _seeing_cell(sees, block, factor, grid.world_to_cell(pose[None, :2])[0],
                                    grid.data, cfg.robot_radius / grid.resolution)
                self._status = goal.status
                self._mdp = mdp
                self._set_plan(goal, None, coarse, grid.cell_to_world(np.array([cell])), obs, grid, t0, 0.0,
                               "in a planning cell that sees the object; stepping to where it does")
                return
            if at_goal and goal.status is MissionStatus.EXPLORE:
                if self._stand_at_frontier(goal, coarse, obs, grid, pose, t0):
                    return
                continue
            if at_goal:  # in the visibility region: look at the object
                self._status = goal.status
                self._set_plan(
                    goal, None, coarse, np.zeros((0, 2)), obs, grid, t0, 0.0, "in the visibility region"
                )
                return
            prev = (
                self._solution
                if (self._solution is not None and self._mdp is not None and self._mdp.shape == mdp.shape)
                else None
            )
            sol, solve_time = self._solve(mdp, s0, prev)
            # A look goal is reachable when one of its target states is: a positive value
            # alone may be reward paid on arrival in cells next to an object the robot can
            # never see (a closet's wall), which the robot would circle for the mission.
            dead = sol.values[s0] <= 0.0 or (
                goal.status is not MissionStatus.EXPLORE and not mdp.reaches_terminal(s0))
            if dead and factor > 1 and not refined:
                # No reward reachable on this planning grid: a passage the robot fits
                # through may be lost to its coarse cells (a doorway off their alignment).
                # Ask again on a grid of half the cell size before setting the goal aside.
                refined = True
                factor = max(1, factor // 2)
                coarse, free = planning_grid(grid, cfg.robot_radius + cfg.clearance, factor, rule="center")
                self._record(obs, t0, solve_time, sol, "no reachable reward on this planning grid; refining")
                continue
            if dead and sees is not None:
                # No planning cell the map sees the object from is reachable: the target
                # states grown by the goal reach, as the detector may see more than the
                # map's conservative lines of sight; standing in them the robot looks, and
                # the existence filter counts what it does not see (_in_region).
                grown = True
                self._record(obs, t0, solve_time, sol,
                             "no reachable cell the object is seen from; growing the region")
                continue
            if dead:
                # No reward reachable from here.
                if goal.status is MissionStatus.REDUCE_UNCERTAINTY and goal.object_id is not None:
                    self._set_unreachable(goal.object_id, obs.time)
                else:
                    self._block(grid, goal.target_mask, obs.time)
                self._record(obs, t0, solve_time, sol, "no reachable reward: " + goal.status.value)
                continue
            path = self._path_of(sol, mdp, s0, coarse)
            if goal.status is MissionStatus.EXPLORE and len(path) <= 2 and not mdp.terminal[
                mdp.state_of(coarse.world_to_cell(path[-1:])[0], snap=True)
            ]:
                # The greedy policy goes back and forth where the robot stands, between
                # states the reward's Gaussian pays on arrival, instead of leading to a
                # frontier: nothing better is reachable than what the robot reaches here,
                # so this is a frontier the robot stands at (traced: in a room with no
                # target the robot shuttled between two cells at its frontier until the
                # time ran out).
                if self._stand_at_frontier(goal, coarse, obs, grid, pose, t0):
                    return
                continue
            self._heading_to = path[-1].copy() if goal.status is MissionStatus.EXPLORE and len(path) else None
            self._status = goal.status
            self._mdp = mdp
            self._set_plan(goal, sol, coarse, path, obs, grid, t0, solve_time, goal.reason)
            return
        # Every goal tried this cycle was set aside; turn in place and try again next cycle.
        self._grown_look = None
        self._set_plan(
            None,
            None,
            coarse,
            np.zeros((0, 2)),
            obs,
            grid,
            t0,
            0.0,
            f"no reachable goal in {_MAX_GOAL_ATTEMPTS} attempts; looking around",
        )

    def _stand_at_frontier(
        self, goal: Goal, coarse: OccupancyGrid, obs: Observation, grid: OccupancyGrid,
        pose: NDArray[np.float64], t0: float,
    ) -> bool:
        """Standing at a frontier that is still there, it cannot be explored from here: turn
        the detector to what it has not faced (True: that plan is set), or mark the goal's
        frontier cells within ``exhausted_radius`` exhausted (False: plan again)."""
        near = _near(grid, goal.target_mask, pose, self.config.exhausted_radius)
        if not near.any() and goal.edges:
            # None within reach of the scan: the frontier edge nearest the robot.
            xy = [grid.cell_to_world(e.cells) for e in goal.edges]
            k = int(np.argmin([np.min(np.hypot(*(c - pose[:2]).T)) for c in xy]))
            near = np.zeros(grid.shape, dtype=bool)
            near[goal.edges[k].cells[:, 0], goal.edges[k].cells[:, 1]] = True
        elif not near.any():
            near = goal.target_mask
        face = self._unfaced(obs, grid, pose)
        if face is not None:
            self._set_plan(goal, None, coarse, np.zeros((0, 2)), obs, grid, t0, 0.0,
                           "at a frontier the detector has not faced; turning to it", face=face)
            return True
        # Exhausted are the cells the sensor could resolve from here and did not: those in
        # its line of sight. The others (behind the wall the robot stands at, which the
        # reward's Gaussian reaches through) are set aside as hidden, to be looked at from
        # where they are seen (traced: a toilet room's frontier, exhausted from the far
        # side of its wall, ended an R2V search FAILED with the toilet 2 m of driving away).
        rc = np.argwhere(near)
        seen = _seen_cells(grid, rc, pose, self.config.visibility_range[1])
        hidden = np.zeros(grid.shape, dtype=bool)
        hidden[rc[~seen, 0], rc[~seen, 1]] = True
        if seen.any():
            self._mark_exhausted(grid, near & ~hidden)
        if hidden.any():
            old = self._hidden
            self._hidden = hidden if old is None or old.shape != grid.shape else old | hidden
        return False

    def _live_hidden(self, grid: OccupancyGrid) -> NDArray[np.bool_] | None:
        """The hidden frontier cells (see ``_hidden``) that are frontier cells of the explored
        map still and not exhausted, or None when there are none."""
        hid = self._hidden
        if hid is None or hid.shape != grid.shape:
            return None
        rc = np.argwhere(hid & ~self._exhausted_mask(grid))
        if rc.size == 0:
            return None
        rc = rc[frontier_cells_at(self._frontier_view(grid).data, rc)]
        if rc.size == 0:
            return None
        out = np.zeros(grid.shape, dtype=bool)
        out[rc[:, 0], rc[:, 1]] = True
        return out

    def _unfaced(
        self, obs: Observation, grid: OccupancyGrid, pose: NDArray[np.float64]
    ) -> NDArray[np.float64] | None:
        """Where to turn the detector at a frontier of the faced space
        (``AgentConfig.camera_coverage``): a point [m] in the heading whose field of view
        holds the most cells this frame's scan beams cross (up to their return and
        ``visibility_range``'s far end) that the detector has not faced, a turn's
        information gain. None, so that the frontier is exhausted, when that gain is below a
        frontier edge's size (``SearchParams.delta`` cells), before the map's frontiers ran
        out, without camera coverage or scans, or when the robot turned to about the same
        heading here already."""
        cov = self._faced_cov
        if not self._facing or cov is None or obs.scan_ranges is None or obs.scan_angles is None:
            return None
        cfg = self.config
        reach = cfg.visibility_range[1]
        res = grid.resolution
        ang = np.asarray(obs.scan_angles, dtype=np.float64) + float(pose[2])
        rng = np.asarray(obs.scan_ranges, dtype=np.float64)
        rng = np.where(np.isnan(rng) | (rng > reach), reach, rng)
        steps = np.arange(0.5 * res, reach, res)
        d = steps[None, :]
        inside = d <= rng[:, None]  # (beams, steps)
        xy = np.stack((pose[0] + d * np.cos(ang)[:, None], pose[1] + d * np.sin(ang)[:, None]), axis=-1)
        rc = grid.world_to_cell(xy.reshape(-1, 2))
        unseen = ~cov.swept(grid, rc) & grid.cell_inside(rc)
        gain = np.sum(unseen.reshape(inside.shape) & inside, axis=1).astype(np.float64)  # per beam
        # Sum over the beams within the field of view of each candidate heading (the beams').
        half = 0.5 * self._view_fov
        rel = np.abs(wrap_angles(ang[None, :] - ang[:, None]))
        total = (rel <= half) @ gain
        k = int(np.argmax(total))
        if total[k] < self.params.delta:
            return None
        heading = float(ang[k])
        last = self._faced
        if last is not None and math.dist(last[:2], pose[:2]) <= cfg.exhausted_radius and abs(
            _wrap(heading - float(last[2]))
        ) <= half:
            return None  # turned this way here already: what is left the scan does not reach
        return np.array([pose[0] + math.cos(heading), pose[1] + math.sin(heading)])

    def _in_known_space(self, grid: OccupancyGrid, pose: NDArray[np.float64]) -> bool:
        """The robot's position lies on the grid with a free cell of the map within the
        robot's radius: the map knows where the robot stands, so a map with no frontier
        left means there is nothing left to explore from here."""
        rc = grid.world_to_cell(pose[None, :2])[0]
        h, w = grid.shape
        if not (0 <= rc[0] < h and 0 <= rc[1] < w):
            return False
        r = max(1, math.ceil(self.config.robot_radius / grid.resolution))
        win = grid.data[max(0, rc[0] - r) : rc[0] + r + 1, max(0, rc[1] - r) : rc[1] + r + 1]
        return bool(np.any(win == 0))

    def _approach_range(self, grid: OccupancyGrid) -> tuple[float, float]:
        """The visibility region the planner sends the robot to: ``visibility_range`` with
        its far end short by ``reach`` plus a planning cell's diagonal (the robot stops in a
        planning cell within ``reach`` of a region cell, and must then stand in declaring
        range)."""
        cfg = self.config
        d_min, d_max = cfg.visibility_range
        factor = cfg.factor_for(grid.resolution)
        slack = cfg.reach + math.sqrt(2.0) * factor * grid.resolution
        return d_min, max(0.5 * (d_min + d_max), d_max - slack)

    def _view_blocked(
        self, obs: Observation, grid: OccupancyGrid, pose: NDArray[np.float64], pose_cov: NDArray[np.float64],
        coarse: OccupancyGrid, free: NDArray[np.bool_], factor: int, t0: float,
        hidden: NDArray[np.bool_] | None = None,
    ) -> bool:
        """Plan to where the frontier cells set aside as unreachable (and the ``hidden`` ones,
        :meth:`_live_hidden`) are seen from, or, standing there, exhaust those seen and turn
        to them; False when no such cell is reachable.

        Each connected piece of the set-aside cells is looked at from its visibility region
        (:func:`visibility_region` of its cell nearest its mean, over ``visibility_range``).
        Standing in one, the set-aside cells in range and in line of sight, and that piece's
        middle cell, are exhausted: every view exhausts cells, so the views end and FAILED
        may come, once nothing the robot reaches sees a frontier. A view the robot does not
        get to within ``unreachable_retry`` of plans toward it (the planning grid reaches a
        cell the robot's disk does not) ends the hidden cells' views: they are exhausted.
        The set-aside ones have their own retry (:meth:`_retry_blocked`)."""
        since = self._viewing_since
        if hidden is not None and since is not None and obs.time - since >= self.config.unreachable_retry:
            self._mark_exhausted(grid, hidden)
            self._hidden = None
            self._viewing_since = since = hidden = None
        blocked = self._blocked
        if blocked is not None and blocked[0].shape != grid.shape:
            blocked = None
        mask = np.zeros(grid.shape, dtype=bool)
        if blocked is not None:
            mask |= blocked[0] & ~self._exhausted_mask(grid)
        if hidden is not None:
            mask |= hidden
        if not mask.any():
            return False
        labels, n = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
        d_min, d_max = self.config.visibility_range
        pieces: list[tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.bool_]]] = []
        region = np.zeros(grid.shape, dtype=bool)
        for k in range(1, n + 1):
            cells = np.argwhere(labels == k)
            mid = cells[int(np.argmin(np.hypot(*(cells - cells.mean(axis=0)).T)))]
            reg = visibility_region(grid, grid.cell_to_world(mid[None])[0], d_min, d_max)
            if reg.any():
                pieces.append((cells, mid, reg))
                region |= reg
        if not pieces:
            return False
        cov_xy = _grid_cov(pose_cov, grid.origin[2])
        goal = Goal(status=MissionStatus.EXPLORE, object_id=None, object_probability=0.0, target_mask=region,
                    reward=self._reward_builder(region.astype(np.float64), cov_xy, grid.resolution),
                    reason=_VIEW_REASON)
        reward_c, term_c = self._project(goal, factor, free, grid.resolution)
        _seeing_states(term_c, reward_c, region, factor)
        mdp = GridMDP.from_grid(free, reward_c, term_c, self.params.slip, grid=coarse)
        s0 = mdp.state_of(coarse.world_to_cell(pose[:2])[0], snap=True)
        here = [p for p in pieces if _sees_from(grid, p[2], pose)]
        if here or mdp.terminal[s0]:
            # Standing where a piece is seen from (or in its planning cell: the nearest).
            if not here:
                mids = grid.cell_to_world(np.array([p[1] for p in pieces]))
                here = [pieces[int(np.argmin(np.hypot(*(mids - pose[:2]).T)))]]
            seen = np.zeros(grid.shape, dtype=bool)
            for cells, mid, _reg in here:
                hit = cells[_seen_cells(grid, cells, pose, d_max)]
                seen[hit[:, 0], hit[:, 1]] = True
                seen[mid[0], mid[1]] = True
            self._mark_exhausted(grid, seen)
            if blocked is not None:
                self._blocked = (blocked[0] & ~seen, blocked[1], blocked[2])
            if self._hidden is not None and self._hidden.shape == grid.shape:
                self._hidden = self._hidden & ~seen
            self._set_plan(None, None, coarse, np.zeros((0, 2)), obs, grid, t0, 0.0,
                           "where a frontier no plan reaches is seen from; turning to it",
                           face=grid.cell_to_world(here[0][1][None])[0])
            return True
        if not mdp.reaches_terminal(s0):
            return False
        sol, solve_time = self._solve(mdp, s0, None)
        if sol.values[s0] <= 0.0:
            return False
        path = self._path_of(sol, mdp, s0, coarse)
        self._heading_to = None
        self._status = MissionStatus.EXPLORE
        self._mdp = mdp
        self._set_plan(goal, sol, coarse, path, obs, grid, t0, solve_time, goal.reason)
        if hidden is not None:  # only views of hidden cells are timed, while they last
            self._viewing_since = float(obs.time) if since is None else since
        return True

    def _solve(self, mdp: GridMDP, s0: int, prev: Solution | None) -> tuple[Solution, float]:
        """LRTDP from ``s0`` with the agent's budget (warm-started from ``prev``), and the
        wall time it took [s]."""
        ts = _time.perf_counter()
        sol = solve(mdp, s0, gamma=self.params.gamma, method="lrtdp", max_trials=self.config.max_trials,
                    time_budget=self.config.plan_time_budget, value_init=prev, rng=self._rng)
        return sol, _time.perf_counter() - ts

    def _path_of(self, sol: Solution, mdp: GridMDP, s0: int, coarse: OccupancyGrid) -> NDArray[np.float64]:
        """The greedy path of ``sol`` from ``s0`` [m], up to its first loop."""
        states = sol.path(mdp.cells[s0], self.config.path_max_len)
        return np.asarray(coarse.cell_to_world(_first_loop_cut(np.asarray(states))), dtype=np.float64)

    def _exhausted_mask(self, grid: OccupancyGrid) -> NDArray[np.bool_]:
        ex = self._exhausted
        return ex if ex is not None and ex.shape == grid.shape else np.zeros(grid.shape, dtype=bool)

    def _look_again(self, goal: Goal, obj: Any, grid: OccupancyGrid, pose_cov: NDArray[np.float64]) -> Goal:
        """REDUCE_UNCERTAINTY of a confident object that is not in view.

        The region reaches ``reach`` short of ``visibility_range``'s far end: the robot
        stops within ``reach`` of a region cell, and must then stand in declaring range.
        """
        d_min, d_max = self._approach_range(grid)
        region = visibility_region(grid, obj.mean, d_min, d_max)
        if self._saved_grid is not None and not region.any():
            # A remembered object amid cells no mission has seen (the inside of the furniture
            # it stands on): unknown cells near it do not hide it, walls and furniture do.
            region = remembered_visibility_region(grid, obj.mean, d_min, d_max)
        cov_xy = _grid_cov(pose_cov, grid.origin[2])
        reward = self._reward_builder(region.astype(np.float64), cov_xy, grid.resolution)
        return Goal(
            status=MissionStatus.REDUCE_UNCERTAINTY,
            object_id=obj.id,
            object_probability=goal.object_probability,
            target_mask=region,
            reward=reward,
            reason=f"object {obj.id} is the target with p = {goal.object_probability:.4g} but not in view",
        )

    def _set_plan(
        self,
        goal: Goal | None,
        sol: Solution | None,
        coarse: OccupancyGrid,
        path: NDArray[np.float64],
        obs: Observation,
        grid: OccupancyGrid,
        t0: float,
        solve_time: float,
        reason: str,
        face: NDArray[np.float64] | None = None,
    ) -> None:
        self._planned = True
        self._face = face
        self._viewing_since = None  # a view plan of hidden cells sets it again (_view_blocked)
        if sol is not None:
            self._solution = sol
        if goal is not None:
            self._goal = goal
        self._coarse = coarse
        self._path_xy = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        self._approach = True
        self._plan_time = obs.time
        self._plan_grid = grid
        self._plan_regime = self._regime(self._fused)  # type: ignore[arg-type]
        self._record(obs, t0, solve_time, sol, reason)

    def _record(
        self, obs: Observation, t0: float, solve_time: float, sol: Solution | None, reason: str
    ) -> None:
        self.cycles.append(
            PlanningCycle(
                time=float(obs.time),
                status=self._status.name,
                wall_time=_time.perf_counter() - t0,
                solve_time=solve_time,
                n_states=0 if sol is None else int(sol.values.shape[0]),
                n_backups=0 if sol is None else int(sol.n_backups),
                converged=bool(sol is not None and sol.converged),
                start_value=0.0 if sol is None else float(sol.values[sol.start]),
                reason=reason,
            )
        )

    # -- control ----------------------------------------------------------------------------------
    def _turn_rate(self, err: float) -> float:
        """The turn rate [rad/s] in place toward a heading ``err`` [rad] away: proportional,
        within ``max_omega``."""
        return float(np.clip(2.0 * err, -self.config.max_omega, self.config.max_omega))

    def _control(self, pose: NDArray[np.float64]) -> tuple[float, float]:
        cfg = self.config
        x, y, yaw = float(pose[0]), float(pose[1]), float(pose[2])
        goal = self._goal
        if self._status is MissionStatus.REDUCE_UNCERTAINTY and len(self._path_xy) == 0 and goal is not None:
            obj = self._find_object(goal.object_id)
            if obj is None:
                return 0.0, 0.0
            return 0.0, self._turn_rate(_wrap(math.atan2(obj.mean[1] - y, obj.mean[0] - x) - yaw))
        path = self._path_xy
        if len(path) == 0 and self._face is not None:
            # At a frontier of the faced space: turn the detector to it, then replan.
            err = _wrap(math.atan2(self._face[1] - y, self._face[0] - x) - yaw)
            if abs(err) < 0.1:
                self._faced = np.array([x, y, yaw])
                self._face = None
                self._invalidate_plan()
                return 0.0, 0.0
            return 0.0, self._turn_rate(err)
        if len(path) == 0:
            return 0.0, cfg.max_omega  # nothing to follow: turn in place and look around
        d = np.hypot(path[:, 0] - x, path[:, 1] - y)
        cell = self._coarse.resolution if self._coarse is not None else cfg.lookahead
        if self._approach and max(abs(path[0, 0] - x), abs(path[0, 1] - y)) > 0.5 * cell:
            # Off the planning states (too near an obstacle): first go to the state the plan
            # starts from, which is the nearest safe one, turning before driving. Inside the
            # start state's own cell the robot is on the plan already: turning to the cell's
            # centre, a few centimetres away in any direction, took longer than a replan
            # period, and each replan's centre lay in another direction (traced on the ipa
            # lab_intel: 35 s of turning in place).
            tx, ty = path[0]
        else:
            self._approach = False
            k = int(np.argmin(d))
            ahead = np.flatnonzero(d[k:] >= cfg.lookahead)
            j = k + int(ahead[0]) if ahead.size else len(path) - 1
            # Pure pursuit cuts the path's corners by up to the lookahead: at a door frame
            # that drives the robot into the frame. Steer to the farthest point within the
            # lookahead that the robot's disk reaches in a straight line on the map.
            while j > k + 1 and not self._disk_clear(x, y, float(path[j][0]), float(path[j][1])):
                j -= 1
            tx, ty = path[j]
        dist = math.hypot(tx - x, ty - y)
        if dist < _STOP_TOLERANCE:
            return 0.0, 0.0
        alpha = _wrap(math.atan2(ty - y, tx - x) - yaw)
        if abs(alpha) > (math.pi / 8 if self._approach else math.pi / 3):
            return 0.0, math.copysign(min(cfg.max_omega, 2.0 * abs(alpha)), alpha)
        v = min(cfg.max_v, dist) * max(math.cos(alpha), 0.0)
        omega = 2.0 * cfg.max_v * math.sin(alpha) / max(dist, 1e-6)
        omega = float(np.clip(omega, -cfg.max_omega, cfg.max_omega))
        # Keep the turning radius the controller asked for when omega saturates.
        if abs(omega) >= cfg.max_omega and abs(math.sin(alpha)) > 1e-9:
            v = min(v, cfg.max_omega * dist / (2.0 * abs(math.sin(alpha))))
        return float(v), omega

    def _disk_clear(self, x0: float, y0: float, x1: float, y1: float) -> bool:
        """No occupied cell of the last frame's map lies within ``robot_radius`` of the
        segment (x0, y0)-(x1, y1) [m]: the robot's disk sweeps it freely. Looks at the
        segment's window of the map only."""
        fused = self._fused
        if fused is None:
            return True
        grid = fused.grid
        r = self.config.robot_radius
        res = grid.resolution
        ends = grid.world_to_cell(np.array([[x0, y0], [x1, y1]]))
        pad = math.ceil(r / res) + 1
        h, w = grid.shape
        r0, r1 = max(0, int(ends[:, 0].min()) - pad), min(h, int(ends[:, 0].max()) + pad + 1)
        c0, c1 = max(0, int(ends[:, 1].min()) - pad), min(w, int(ends[:, 1].max()) + pad + 1)
        if r0 >= r1 or c0 >= c1:
            return True
        occ = np.argwhere(grid.data[r0:r1, c0:c1] == 1)
        if occ.size == 0:
            return True
        pts = grid.cell_to_world(occ + np.array([r0, c0]))
        a = np.array([x0, y0])
        ab = np.array([x1 - x0, y1 - y0])
        t = np.clip(((pts - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
        gap = np.hypot(*(pts - (a + t[:, None] * ab)).T) - 0.5 * res  # to the cell's near side
        return bool(np.all(gap > r))

    def _recover(self, now: float, pose: NDArray[np.float64]) -> tuple[Any, float]:
        """Back off when driving has not moved the robot (it is pressed against something).

        The agent sees no collision signal, only its pose belief: when over the last
        ``stuck_time`` it commanded forward motion most of the time and moved less than
        2 cm, it reverses for ``stuck_time / 2`` and then replans.
        """
        cfg = self.config
        if now < self._recovery_until:
            return -0.5 * cfg.max_v, 0.0
        if self._recovery_until > -math.inf:
            self._recovery_until = -math.inf
            self._invalidate_plan()  # replan from where the back-off left us
            self._history.clear()
        hist = [h for h in self._history if now - h[0] <= cfg.stuck_time]
        self._history = hist
        if len(hist) >= 10 and now - hist[0][0] >= 0.9 * cfg.stuck_time:
            driving = sum(1 for h in hist if h[2] > 0.02) >= 0.8 * len(hist)
            moved = max(float(np.hypot(*(h[1][:2] - pose[:2]))) for h in hist)
            if driving and moved < 0.02:
                self._recovery_until = now + 0.5 * cfg.stuck_time
                self.n_recoveries += 1
                return -0.5 * cfg.max_v, 0.0
        return None, 0.0

    def _find_object(self, object_id: int | None) -> Any:
        if object_id is None or self._fused is None:
            return None
        return next((o for o in self._fused.objects if o.id == object_id), None)


class FrontierBaseline(SearchAgent):
    """Nearest-frontier exploration with the same interface: the comparison baseline.

    Every frontier cell pays reward 1 (no semantic prior, no edge sizes, no position
    Gaussian), so the discounted planner heads for the nearest frontier; no uncertainty
    reduction. It stops (DONE) when some object's target probability passes
    ``1 - epsilon``, as the full method does.
    """

    def __init__(self, target: str, classes: Sequence[str], **kwargs: Any) -> None:
        params = kwargs.pop("params", None) or SearchParams()
        params = replace(params, use_semantic_prior=False, use_uncertainty_reduction=False)
        if kwargs.get("prior") is None:
            from semsearch.prior import SemanticPrior

            kwargs["prior"] = SemanticPrior.uniform()
        super().__init__(target, classes, params=params, **kwargs)

    @staticmethod
    def _reward_builder(
        weights: NDArray[np.float64], cov_xy: NDArray[np.float64], resolution: float
    ) -> NDArray[np.float64]:
        return (np.asarray(weights) > 0).astype(np.float64)
