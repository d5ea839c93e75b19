"""The simulator loop: a Gymnasium-style environment that plays the real world for an agent.

``Simulator(world, start_pose, rng, target=...)`` owns the truth: the robot's true pose
(:mod:`semsearch.sim.robot`), the sensors (:mod:`semsearch.sim.sensors`) and the SLAM
stand-in (:mod:`semsearch.sim.slam`). An agent sees only
:class:`~semsearch.types.Observation` s and answers with
:class:`~semsearch.types.Command` s, exactly as on a real robot.

Success (METHOD.md section 8; Qian, Fu, Xiao, Section "Experiments"): the episode ends
within the time budget (default 1000 s) by a command that declares an object
(``Command.declared``) whose class name is the target, whose declared mean lies within
``success_radius`` (default 1 m) of the centre of a true instance of the target class,
while the robot's true position lies in that instance's visibility region. The
visibility region of an object is the set of free cells of the true map whose centre is
within [d_min, d_max] (default [0.1, 5] m, the detector's range) of the object's centre,
with line of sight to it by the detector's rule (:mod:`semsearch.sim.sensors`: the
segment crosses no occupied or unknown cell before the footprint of the object or of its
parent). For the robot the same test is applied to its exact position. Field of view and
heading do not matter: the robot could turn to see the object.

SPL term: S l / max(p, l), with p the path driven and l (l_i) the geodesic shortest path
from the start cell to the nearest cell of the visibility region of any target instance,
on the 8-connected grid of cells whose centre is farther than the robot radius from
every non-free cell centre (the true map inflated by the robot radius), steps of 1 and
sqrt(2) cells, no diagonal step past a blocked orthogonal neighbour (the planner's rule,
METHOD.md section 7). l is inf when no such cell is reachable (the SPL term is then 0);
when both l and p are 0 the term is S.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage as ndi
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from semsearch._validation import _short, as_float_array, check_positive, check_rng
from semsearch.mapping.detector import DirichletDetectorModel
from semsearch.mapping.grid import FREE, OccupancyGrid
from semsearch.mapping.raycast import lines_of_sight
from semsearch.sim.robot import Robot, RobotConfig
from semsearch.sim.sensors import DetectorConfig, ObjectDetector, RangeSensorConfig, object_see_through, scan
from semsearch.sim.slam import SlamConfig, SlamStandIn
from semsearch.types import Command, Declaration, Observation

__all__ = [
    "TERMINAL_STATUSES",
    "EpisodeOutcome",
    "Simulator",
    "geodesic_distance",
    "in_visibility_region",
    "traversable_mask",
    "visibility_region",
]

TERMINAL_STATUSES = frozenset({"DONE", "FAILED"})
"""Command statuses that end an episode (as does any command with ``declared`` set)."""


# ----------------------------------------------------------------------------- ground truth


def traversable_mask(occupancy: OccupancyGrid, robot_radius: float) -> NDArray[np.bool_]:
    """(H, W) bool: free cells whose centre is farther than ``robot_radius`` [m] from every
    non-free cell centre (the true map inflated by the robot).

    Examples
    --------
    >>> g = OccupancyGrid(data=np.array([[0, 0, 0, 0, 1]], np.int8), resolution=0.1)
    >>> traversable_mask(g, 0.15).tolist()
    [[True, True, True, False, False]]
    """
    r = check_positive("robot_radius", robot_radius, "m")
    free = occupancy.data == FREE
    if free.all():
        return free.copy()
    dist = ndi.distance_transform_edt(free) * occupancy.resolution
    return np.asarray(free & (dist > r))


def _parent_of(world: Any, obj: Any) -> Any | None:
    if getattr(obj, "parent", 0):
        for o in world.objects:
            if o.id == obj.parent:
                return o
    return None


def in_visibility_region(
    world: Any, obj: Any, xy: ArrayLike, d_min: float = 0.1, d_max: float = 5.0
) -> NDArray[np.bool_]:
    """(N,) bool: which world points ``xy`` (N, 2) [m] see ``obj`` (module docstring).

    A point qualifies when its cell is free, its distance to the object's centre lies in
    [d_min, d_max] and it has line of sight to the centre by the detector's rule.
    """
    pts = as_float_array("xy", xy)
    pts = pts.reshape(-1, 2)
    occ = world.occupancy
    d = np.hypot(pts[:, 0] - obj.xy[0], pts[:, 1] - obj.xy[1])
    rc = occ.world_to_cell(pts)
    inside = occ.cell_inside(rc)
    ok = inside & (d >= d_min) & (d <= d_max)
    ok[inside] &= occ.data[rc[inside, 0], rc[inside, 1]] == FREE
    idx = np.flatnonzero(ok)
    if idx.size:
        rects = object_see_through(obj, _parent_of(world, obj), occ.resolution)
        ok[idx] = lines_of_sight(occ, pts[idx], obj.xy, block_unknown=True, see_through=rects)
    return ok


def visibility_region(world: Any, obj: Any, d_min: float = 0.1, d_max: float = 5.0) -> NDArray[np.bool_]:
    """(H, W) bool: the true visibility region of ``obj`` (cells judged at their centres)."""
    occ = world.occupancy
    h, w = occ.shape
    out = np.zeros((h, w), dtype=bool)
    rc = np.argwhere(occ.data == FREE)
    if rc.size == 0:
        return out
    centres = occ.cell_to_world(rc)
    near = np.hypot(centres[:, 0] - obj.xy[0], centres[:, 1] - obj.xy[1]) <= d_max + occ.resolution
    rc, centres = rc[near], centres[near]
    if rc.size:
        ok = in_visibility_region(world, obj, centres, d_min, d_max)
        out[rc[ok, 0], rc[ok, 1]] = True
    return out


def grid_graph(
    traversable: NDArray[np.bool_], start_rc: Sequence[int], cost: NDArray[np.float64] | None = None
) -> csr_matrix:
    """The 8-connected graph over the cells of ``traversable`` (flat index ``r * W + c``).

    Steps of 1 and sqrt(2) cells between traversable cells, a diagonal step only when
    both orthogonal neighbours are traversable; the start cell may leave even if it is not
    traversable. With ``cost`` (H, W), a step's length is multiplied by the mean cost of
    its two cells. The rule of :func:`geodesic_distance`, shared with the oracle.
    """
    trav = np.asarray(traversable, dtype=bool)
    h, w = trav.shape
    src_ok = trav.copy()
    src_ok[int(start_rc[0]), int(start_rc[1])] = True
    pad = np.zeros((h + 2, w + 2), dtype=bool)
    pad[1:-1, 1:-1] = trav
    flat = np.arange(h * w).reshape(h, w)
    rows: list[NDArray[np.intp]] = []
    cols: list[NDArray[np.intp]] = []
    wts: list[NDArray[np.float64]] = []
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == 0 and dc == 0:
                continue
            ok = src_ok & pad[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w]
            if dr != 0 and dc != 0:
                ok &= pad[1 + dr : 1 + dr + h, 1 : 1 + w] & pad[1 : 1 + h, 1 + dc : 1 + dc + w]
            rr, cc = np.nonzero(ok)
            rows.append(flat[rr, cc])
            cols.append(flat[rr + dr, cc + dc])
            step = np.full(rr.size, math.sqrt(2.0) if dr and dc else 1.0)
            if cost is not None:
                step *= 0.5 * (cost[rr, cc] + cost[rr + dr, cc + dc])
            wts.append(step)
    return csr_matrix(
        (np.concatenate(wts), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w, h * w)
    )


def geodesic_distance(
    traversable: NDArray[np.bool_], start_rc: Sequence[int], targets: NDArray[np.bool_], resolution: float
) -> float:
    """Shortest 8-connected path length [m] from ``start_rc`` to the nearest target cell.

    Steps of ``resolution`` and ``sqrt(2) resolution`` between traversable cells, a
    diagonal step only when both orthogonal neighbours are traversable; the start cell
    may itself be non-traversable (it only leaves). Targets count only where traversable
    (or at the start). Returns inf when none is reachable.

    Examples
    --------
    >>> t = np.ones((3, 3), bool); goal = np.zeros((3, 3), bool); goal[2, 2] = True
    >>> round(geodesic_distance(t, (0, 0), goal, 1.0), 4)
    2.8284
    >>> t[1, 1] = False
    >>> geodesic_distance(t, (0, 0), goal, 1.0)
    4.0
    """
    trav = np.asarray(traversable, dtype=bool)
    h, w = trav.shape
    r0, c0 = int(start_rc[0]), int(start_rc[1])
    if not (0 <= r0 < h and 0 <= c0 < w):
        raise ValueError(f"start_rc must lie on the ({h}, {w}) grid, got {(r0, c0)}")
    if targets[r0, c0]:
        return 0.0
    goal = np.asarray(targets, dtype=bool) & trav
    if not goal.any():
        return math.inf
    graph = grid_graph(trav, (r0, c0))
    dist = dijkstra(graph, directed=True, indices=r0 * w + c0)
    best = float(np.min(dist[goal.ravel()]))
    return best * float(resolution) if math.isfinite(best) else math.inf


# ----------------------------------------------------------------------------- outcome


@dataclass(frozen=True, slots=True, kw_only=True)
class EpisodeOutcome:
    """The result of one episode, judged on the truth.

    Parameters
    ----------
    success : bool
        The success rule of the module docstring.
    target : str
        The target class.
    path_length : float
        Path driven by the true robot, p [m].
    shortest_path_length : float
        l_i [m]: geodesic from the start to the nearest target visibility region (inf
        if unreachable or no target exists).
    spl : float
        The episode's SPL term S l / max(p, l).
    collisions : int
        Steps in which the robot hit an obstacle.
    sim_time : float
        Simulated time [s].
    steps : int
        Number of :meth:`Simulator.step` calls.
    terminated, truncated : bool
        Ended by the agent / by the time budget.
    declared : Declaration or None
        What the agent declared, if anything.
    matched_object_id : int
        Id of the true target instance the declaration was judged against (0 if none).
    reason : str
        Why the episode failed ("" on success).
    """

    success: bool
    target: str
    path_length: float
    shortest_path_length: float
    spl: float
    collisions: int
    sim_time: float
    steps: int
    terminated: bool
    truncated: bool
    declared: Declaration | None
    matched_object_id: int
    reason: str

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python fields (JSON-serialisable; inf stays a float)."""
        return {
            "success": self.success,
            "target": self.target,
            "path_length": self.path_length,
            "shortest_path_length": self.shortest_path_length,
            "spl": self.spl,
            "collisions": self.collisions,
            "sim_time": self.sim_time,
            "steps": self.steps,
            "terminated": self.terminated,
            "truncated": self.truncated,
            "declared": None if self.declared is None else self.declared.to_dict(),
            "matched_object_id": self.matched_object_id,
            "reason": self.reason,
        }


# ----------------------------------------------------------------------------- simulator


class Simulator:
    """A search episode in a true world, driven by any agent through a Gymnasium-style API.

    Parameters
    ----------
    world : World
        The true world (:class:`semsearch.sim.World`).
    start_pose : (3,) array_like, optional
        True start pose (x [m], y [m], yaw [rad]); default: drawn at every reset with
        ``world.sample_start``.
    rng : numpy.random.Generator or int or None
        Root of all randomness; :meth:`reset` spawns one child per component (start,
        robot, range sensor, detector, SLAM).
    target : str
        The target class (keyword).
    classes : sequence of str, optional
        Classes the detector recognises, in the order of the confidence vectors. Default:
        the sorted classes present in the world. An agent with a knowledge base should
        pass its vocabulary (the simulator cannot import :mod:`semsearch.prior`).
    dt : float
        Time step [s] (default 0.1: 10 Hz sensing and control).
    time_budget : float
        Episode length after which ``truncated`` is set [s] (default 1000).
    robot, range_sensor, detector, slam : configs, optional
        :class:`RobotConfig`, :class:`RangeSensorConfig`, :class:`DetectorConfig`,
        :class:`SlamConfig` (``SlamConfig(perfect=True)`` for a perfect SLAM).
    detector_model : DirichletDetectorModel, optional
        Confidence model of the detector (default: symmetric with
        ``detector.true_class_alpha``).
    success_radius : float
        Largest distance [m] of the declared mean from the true instance (default 1).
    visibility_range : (float, float)
        ``(d_min, d_max)`` [m] of the visibility region (default (0.1, 5.0)).
    known_map : OccupancyGrid or None
        Localization in a known map: the SLAM stand-in starts every episode from this
        saved grid (same world frame, any geometry) and keeps updating it with scans, as
        a robot that relocalizes in its saved map would (:mod:`semsearch.sim.slam`).
        None (default): the map starts unknown.

    Attributes
    ----------
    robot : Robot
        The true robot (pose, ``path_length``, ``collisions``); for evaluation only.
    slam : SlamStandIn
        The SLAM stand-in of the episode.
    last_detected_ids : list of int
        True object ids of the last observation's detections (-1: false positive), as
        ``info["detected_ids"]`` but also after :meth:`reset`; for evaluation only.

    Examples
    --------
    >>> from semsearch.sim import World, WorldObject
    >>> data = np.ones((60, 60), np.int8); data[1:-1, 1:-1] = 0
    >>> world = World(occupancy=OccupancyGrid(data=data, resolution=0.05),
    ...               rooms=np.zeros((60, 60), np.int32), room_types={},
    ...               objects=(WorldObject(id=1, cls="Television", xy=(2.2, 1.5)),),
    ...               doors=np.zeros((0, 2, 2)), name="box")
    >>> sim = Simulator(world, [0.8, 1.5, 0.0], 0, target="Television")
    >>> obs = sim.reset()
    >>> len(obs.detections), obs.grid.shape
    (1, (60, 60))
    >>> obs, info = sim.step(Command(v=0.2, omega=0.0))
    >>> info["terminated"], info["truncated"], round(obs.time, 3)
    (False, False, 0.1)
    >>> from semsearch.types import Declaration
    >>> done = Declaration(object_id=0, class_name="Television", class_probability=0.99,
    ...                    mean=(2.2, 1.5), cov=np.eye(2) * 0.01)
    >>> obs, info = sim.step(Command(v=0.0, omega=0.0, status="DONE", declared=done))
    >>> out = sim.result()
    >>> out.success, out.collisions, out.shortest_path_length  # it started in view
    (True, 0, 0.0)
    """

    def __init__(
        self,
        world: Any,
        start_pose: ArrayLike | None = None,
        rng: np.random.Generator | int | None = None,
        *,
        target: str,
        classes: Sequence[str] | None = None,
        dt: float = 0.1,
        time_budget: float = 1000.0,
        robot: RobotConfig | None = None,
        range_sensor: RangeSensorConfig | None = None,
        detector: DetectorConfig | None = None,
        slam: SlamConfig | None = None,
        detector_model: DirichletDetectorModel | None = None,
        success_radius: float = 1.0,
        visibility_range: tuple[float, float] = (0.1, 5.0),
        known_map: OccupancyGrid | None = None,
    ):
        occ = getattr(world, "occupancy", None)
        if not isinstance(occ, OccupancyGrid) or not hasattr(world, "objects"):
            raise TypeError(f"world must be a World (occupancy, objects, ...), got {_short(world)}")
        self.world = world
        if not isinstance(target, str) or not target:
            raise TypeError(f"target must be a non-empty class name, got {_short(target)}")
        self.target = target
        if classes is None:
            classes = sorted({o.cls for o in world.objects} | {target})
        self.classes = tuple(classes)
        if target not in self.classes:
            raise ValueError(
                f"target must be one of the detector's classes, got {target!r} not in "
                f"{_short(self.classes)}"
            )
        self.dt = check_positive("dt", dt, "s")
        self.time_budget = check_positive("time_budget", time_budget, "s")
        self.robot_config = RobotConfig() if robot is None else robot
        self.range_config = RangeSensorConfig() if range_sensor is None else range_sensor
        self.slam_config = SlamConfig() if slam is None else slam
        self.detector = ObjectDetector(world, self.classes, detector, detector_model)
        self.success_radius = check_positive("success_radius", success_radius, "m")
        d_min, d_max = (float(v) for v in visibility_range)
        if not 0.0 <= d_min < d_max:
            raise ValueError(
                "visibility_range must be (d_min, d_max) with 0 <= d_min < d_max [m], got "
                f"{visibility_range!r}"
            )
        self.visibility_range = (d_min, d_max)
        if known_map is not None and not isinstance(known_map, OccupancyGrid):
            raise TypeError(f"known_map must be an OccupancyGrid or None, got {_short(known_map)}")
        self.known_map = known_map
        self._fixed_start = (
            None if start_pose is None else as_float_array("start_pose", start_pose, (3,)).copy()
        )
        self._root = check_rng(rng)
        self._targets = world.objects_of_class(target) if hasattr(world, "objects_of_class") else tuple(
            o for o in world.objects if o.cls == target
        )
        self._regions: dict[int, NDArray[np.bool_]] | None = None
        self._l_cache: dict[tuple[int, int], float] = {}
        self.last_detected_ids: list[int] = []
        self._started = False

    # -- Gymnasium-style API --------------------------------------------------------------
    def reset(self, seed: int | None = None) -> Observation:
        """Start an episode; ``seed`` re-seeds the root generator (same seed, same episode)."""
        if seed is not None:
            self._root = np.random.default_rng(seed)
        g_start, g_robot, g_range, g_det, g_slam = self._root.spawn(5)
        self._rng_robot, self._rng_range, self._rng_det = g_robot, g_range, g_det
        if self._fixed_start is None:
            start = np.asarray(self.world.sample_start(g_start, self.robot_config.radius), dtype=np.float64)
        else:
            start = self._fixed_start.copy()
        self.robot = Robot(self.world.occupancy, start, self.robot_config)
        self.start_pose = self.robot.pose.copy()
        self.slam = SlamStandIn(
            self.world.occupancy, self.start_pose, self.slam_config, rng=g_slam, known_map=self.known_map
        )
        self.time = 0.0
        self.steps = 0
        self.terminated = False
        self.truncated = False
        self.declared: Declaration | None = None
        self.last_status = ""
        self._started = True
        obs, _ = self._observe(None)
        return obs

    def step(self, command: Command) -> tuple[Observation, dict[str, Any]]:
        """Apply one command for ``dt`` and observe.

        A command with ``declared`` set or with status "DONE" / "FAILED" ends the episode
        (``terminated``): the robot does not move and the declaration is judged. Reaching
        the time budget sets ``truncated``. Stepping an ended episode raises.

        Returns
        -------
        observation : Observation
        info : dict
            ``terminated``, ``truncated`` (bools), ``time`` [s], ``collided`` (this
            step), ``collisions`` (so far), ``true_pose`` (3,) and ``detected_ids`` (true
            object ids of this frame's detections, -1 for false positives): the last two
            for evaluation and display, never for the agent.
        """
        if not self._started:
            raise RuntimeError("call reset() before step()")
        if self.terminated or self.truncated:
            raise RuntimeError(
                f"the episode has ended (terminated={self.terminated}, truncated={self.truncated}); "
                "call reset()"
            )
        if not isinstance(command, Command):
            raise TypeError(f"command must be a semsearch.types.Command, got {_short(command)}")
        self.steps += 1
        self.last_status = command.status
        collided = False
        if command.declared is not None or command.status in TERMINAL_STATUSES:
            self.terminated = True
            self.declared = command.declared
            dt = None
        else:
            collided = self.robot.step(command.v, command.omega, self.dt, rng=self._rng_robot)
            self.time = round(self.time + self.dt, 9)
            dt = self.dt
            if self.time >= self.time_budget - 1e-9:
                self.truncated = True
        obs, ids = self._observe(dt)
        info = {
            "terminated": self.terminated,
            "truncated": self.truncated,
            "time": self.time,
            "collided": collided,
            "collisions": self.robot.collisions,
            "true_pose": self.robot.pose.copy(),
            "detected_ids": ids,
        }
        return obs, info

    def _observe(self, dt: float | None) -> tuple[Observation, list[int]]:
        pose = self.robot.pose
        angles, ranges = scan(self.world.occupancy, pose, self.range_config, rng=self._rng_range)
        self.slam.update(pose, dt, angles, ranges, self.range_config.max_range)
        dets, ids = self.detector.detect(pose, rng=self._rng_det)
        self.last_detected_ids = ids
        obs = Observation(
            time=self.time,
            grid=self.slam.grid(),
            pose_mean=self.slam.pose_mean,
            pose_cov=self.slam.pose_cov,
            detections=dets,
            scan_ranges=ranges,
            scan_angles=angles,
        )
        return obs, ids

    # -- ground truth ---------------------------------------------------------------------
    def visibility_regions(self) -> dict[int, NDArray[np.bool_]]:
        """Object id -> (H, W) bool true visibility region, for every target instance."""
        if self._regions is None:
            d_min, d_max = self.visibility_range
            self._regions = {o.id: visibility_region(self.world, o, d_min, d_max) for o in self._targets}
        return self._regions

    def shortest_path_length(self, start_pose: ArrayLike | None = None) -> float:
        """l_i [m] from ``start_pose`` (default: this episode's start); see the module docstring."""
        pose = self.start_pose if start_pose is None else as_float_array("start_pose", start_pose, (3,))
        occ = self.world.occupancy
        rc = occ.world_to_cell(pose[:2])[0]
        key = (int(rc[0]), int(rc[1]))
        if key not in self._l_cache:
            regions = self.visibility_regions()
            if not regions or not occ.cell_inside(rc[None])[0]:
                self._l_cache[key] = math.inf
            else:
                union = np.logical_or.reduce(list(regions.values()))
                trav = traversable_mask(occ, self.robot_config.radius)
                self._l_cache[key] = geodesic_distance(trav, key, union, occ.resolution)
        return self._l_cache[key]

    def _judge(self) -> tuple[bool, int, str]:
        if not self.terminated:
            return False, 0, "time budget exhausted" if self.truncated else "episode not ended"
        dec = self.declared
        if dec is None:
            return False, 0, f"ended with status {self.last_status!r} without a declaration"
        if dec.class_name != self.target:
            return False, 0, f"declared class {dec.class_name!r} is not the target {self.target!r}"
        near = [o for o in self._targets if math.hypot(*(dec.mean - o.xy)) <= self.success_radius]
        if not near:
            return False, 0, f"no true {self.target} within {self.success_radius} m of the declared mean"
        d_min, d_max = self.visibility_range
        near.sort(key=lambda o: math.hypot(*(dec.mean - o.xy)))
        for o in near:
            if in_visibility_region(self.world, o, self.robot.pose[:2], d_min, d_max)[0]:
                return True, int(o.id), ""
        return False, int(near[0].id), "the robot is not in the declared object's visibility region"

    def result(self) -> EpisodeOutcome:
        """The episode's outcome so far (final once ``terminated`` or ``truncated``)."""
        if not self._started:
            raise RuntimeError("call reset() before result()")
        success, matched, reason = self._judge()
        p = self.robot.path_length
        l_i = self.shortest_path_length()
        if not success or not math.isfinite(l_i):
            spl = 0.0
        elif max(p, l_i) == 0.0:
            spl = 1.0
        else:
            spl = l_i / max(p, l_i)
        return EpisodeOutcome(
            success=success,
            target=self.target,
            path_length=p,
            shortest_path_length=l_i,
            spl=spl,
            collisions=self.robot.collisions,
            sim_time=self.time,
            steps=self.steps,
            terminated=self.terminated,
            truncated=self.truncated,
            declared=self.declared,
            matched_object_id=matched,
            reason=reason,
        )
