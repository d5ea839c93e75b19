"""An oracle searcher that reads the ground truth: an upper bound for benchmarks.

:class:`OracleAgent` knows where every target instance is. On its first step it computes,
on the **true** occupancy grid inflated by the robot radius, the 8-connected geodesic
shortest path from the robot's cell to the nearest cell of a target instance's true
visibility region, and follows it with a pure-pursuit controller within the speed limits
(the same law as :class:`~semsearch.agent.SearchAgent`), steering on the observation's
pose belief. It declares the instance (class probability 1, the true position) once the
pose belief stands ``margin`` metres deep inside that region, so that pose error does not
put the true pose outside it. It is FAILED at once when no instance is reachable.

It lives in :mod:`semsearch.eval`, not in :mod:`semsearch.agent`, because it reads the
truth: it is a sanity bound (success rate 1, SPL near 1), never a method.

Examples
--------
>>> import numpy as np
>>> from semsearch.mapping import OccupancyGrid
>>> from semsearch.sim import Simulator, World, WorldObject
>>> data = np.ones((60, 240), np.int8); data[1:-1, 1:-1] = 0
>>> world = World(occupancy=OccupancyGrid(data=data, resolution=0.05),
...               rooms=np.zeros((60, 240), np.int32), room_types={},
...               objects=(WorldObject(id=1, cls="Television", xy=(11.5, 1.5)),),
...               doors=np.zeros((0, 2, 2)), name="box")
>>> sim = Simulator(world, [0.5, 1.5, 0.0], 0, target="Television")
>>> agent = OracleAgent(world, "Television")
>>> obs = sim.reset()
>>> while True:
...     obs, info = sim.step(agent.step(obs))
...     if info["terminated"] or info["truncated"]:
...         break
>>> out = sim.result()
>>> out.success, agent.status, out.spl > 0.8
(True, 'DONE', True)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage as ndi
from scipy.sparse.csgraph import dijkstra

from semsearch._geometry import wrap_angle
from semsearch._validation import _short, check_nonnegative, check_positive
from semsearch.mapping.grid import FREE
from semsearch.sim import traversable_mask, visibility_region
from semsearch.sim.robot import disc_collides
from semsearch.sim.simulator import grid_graph
from semsearch.types import Command, Declaration, Observation

__all__ = ["OracleAgent", "make_oracle"]

#: [s] of driving checked against the true map before a command is sent.
_HORIZON = 0.5
#: [m] added to the robot radius in that check (pose belief error).
_POSE_SLACK = 0.03


class OracleAgent:
    """Drive the geodesic shortest path to the nearest true target visibility region.

    Same interface as :class:`~semsearch.agent.SearchAgent` as far as
    :func:`~semsearch.eval.run_episode` uses it: :meth:`step`, ``status``, ``fused_map``
    (None), ``planning_time``, ``cycles`` (empty) and ``path``.

    Parameters
    ----------
    world : World
        The true world (read: occupancy and objects).
    target : str
        The target class.
    robot_radius : float
        [m]; the true map is inflated by it (the simulator's robot: 0.18).
    max_v, max_omega : float
        Speed limits [m/s], [rad/s].
    visibility_range : (float, float)
        ``(d_min, d_max)`` [m] of the regions it drives to; keep it inside the
        simulator's (default (0.1, 4.5) inside the simulator's (0.1, 5.0)).
    margin : float
        Largest depth inside the region the pose belief must reach before declaring [m]
        (depth: the distance to the nearest free cell outside the region; default 0.3).
        The path leads that deep; the oracle declares as soon as the depth exceeds
        ``0.1 + 3 sigma`` (sigma: the largest position standard deviation of the pose
        belief) when that is less, so a well-localised robot does not drive further
        than needed.
    lookahead : float
        Pure-pursuit look-ahead distance [m].
    """

    def __init__(
        self,
        world: Any,
        target: str,
        *,
        robot_radius: float = 0.18,
        max_v: float = 0.2,
        max_omega: float = 0.4,
        visibility_range: tuple[float, float] = (0.1, 4.5),
        margin: float = 0.3,
        lookahead: float = 0.45,
    ) -> None:
        if not hasattr(world, "occupancy") or not hasattr(world, "objects"):
            raise TypeError(f"world must be a World (occupancy, objects, ...), got {_short(world)}")
        if not isinstance(target, str) or not target:
            raise TypeError(f"target must be a non-empty str, got {_short(target)}")
        self.world = world
        self.target = target
        self.robot_radius = check_positive("robot_radius", robot_radius, "m")
        self.max_v = check_positive("max_v", max_v, "m/s")
        self.max_omega = check_positive("max_omega", max_omega, "rad/s")
        self.lookahead = check_positive("lookahead", lookahead, "m")
        self.margin = check_nonnegative("margin", margin, "m")
        lo, hi = (float(v) for v in visibility_range)
        if not (0.0 <= lo < hi and math.isfinite(hi)):
            raise ValueError(
                f"visibility_range must be (d_min, d_max) with 0 <= d_min < d_max, got {visibility_range!r}"
            )
        self.visibility_range = (lo, hi)
        self._status = "EXPLORE"
        self._path_xy = np.zeros((0, 2))
        self._cores: dict[int, NDArray[np.bool_]] = {}
        self._depth: dict[int, NDArray[np.float64]] = {}
        self._goal_id = 0
        self._declared: Declaration | None = None
        self._planning_time = 0.0
        #: Extra clearance the path keeps from obstacles where it can [m], and the relative
        #: price of a step closer than that.
        self.clearance = 0.1
        self.clearance_cost = 2.0
        self.cycles: list[Any] = []

    # -- public state ------------------------------------------------------------------------
    @property
    def status(self) -> str:
        """ "EXPLORE" while driving, "DONE" once declared, "FAILED" if no instance is reachable."""
        return self._status

    @property
    def fused_map(self) -> None:
        """None: the oracle builds no map."""
        return None

    @property
    def goal(self) -> None:
        """None: the oracle forms no goal."""
        return None

    @property
    def path(self) -> NDArray[np.float64]:
        """The planned path (N, 2) [m], start to goal."""
        return self._path_xy

    @property
    def planning_time(self) -> float:
        """Wall time of the one plan [s]."""
        return self._planning_time

    @property
    def goal_object_id(self) -> int:
        """World id of the instance it drives to (0 before planning or when FAILED)."""
        return self._goal_id

    # -- the loop ------------------------------------------------------------------------------
    def step(self, observation: Observation) -> Command:
        """Take one frame; return the command for the robot."""
        if not isinstance(observation, Observation):
            raise TypeError(f"observation must be an Observation, got {_short(observation)}")
        if self._status in ("DONE", "FAILED"):
            return self._stop()
        pose = np.asarray(observation.pose_mean, dtype=np.float64)
        if not self._cores and self._goal_id == 0:
            import time

            t0 = time.perf_counter()
            self._plan(pose)
            self._planning_time += time.perf_counter() - t0
            if self._status == "FAILED":
                return self._stop()
        sigma = math.sqrt(max(float(np.linalg.eigvalsh(np.asarray(observation.pose_cov)[:2, :2])[-1]), 0.0))
        hit = self._inside(pose, min(self.margin, 0.1 + 3.0 * sigma))
        if hit:
            obj = next(o for o in self.world.objects if o.id == hit)
            self._declared = Declaration(
                object_id=int(obj.id),
                class_name=self.target,
                class_probability=1.0,
                mean=np.asarray(obj.xy, dtype=np.float64),
                cov=np.eye(2) * 1e-4,
            )
            self._status = "DONE"
            return self._stop()
        v, omega = self._control(pose)
        return Command(v=v, omega=omega, path=self._path_xy, status=self._status)

    def _stop(self) -> Command:
        return Command(v=0.0, omega=0.0, status=self._status, declared=self._declared)

    def _inside(self, pose: NDArray[np.float64], margin: float) -> int:
        """Id of an instance whose region holds the pose belief at least ``margin`` [m] deep
        (the goal first), or 0."""
        occ = self.world.occupancy
        rc = occ.world_to_cell(pose[:2])
        if not occ.cell_inside(rc)[0]:
            return 0
        r, c = int(rc[0, 0]), int(rc[0, 1])
        ids = sorted(self._cores, key=lambda i: i != self._goal_id)
        for i in ids:
            if self._cores[i][r, c] or self._depth[i][r, c] >= margin:
                return i
        return 0

    # -- planning ------------------------------------------------------------------------------
    def _plan(self, pose: NDArray[np.float64]) -> None:
        occ = self.world.occupancy
        d_min, d_max = self.visibility_range
        targets = [o for o in self.world.objects if o.cls == self.target]
        free = occ.data == FREE
        res = float(occ.resolution)
        for o in targets:
            region = visibility_region(self.world, o, d_min, d_max)
            if not region.any():
                continue
            # Depth of a region cell: distance to the nearest free cell outside the region
            # (walls and furniture do not count: the robot cannot stand there anyway).
            outside = free & ~region
            if outside.any():
                depth = np.where(region, ndi.distance_transform_edt(~outside) * res, 0.0)
            else:
                depth = np.where(region, np.inf, 0.0)
            self._depth[o.id] = depth
            core = depth >= self.margin
            self._cores[o.id] = core if core.any() else region
        rc = occ.world_to_cell(pose[:2])
        if not self._cores or not occ.cell_inside(rc)[0]:
            self._status = "FAILED"
            return
        start = (int(rc[0, 0]), int(rc[0, 1]))
        trav = traversable_mask(occ, self.robot_radius)
        goal = np.logical_or.reduce(list(self._cores.values()))
        if goal[start]:
            self._goal_id = next(i for i, m in self._cores.items() if m[start])
            return
        goal &= trav
        w = trav.shape[1]
        flat = start[0] * w + start[1]
        # Prefer cells with ``clearance`` to spare beyond the robot radius (pure pursuit cuts
        # corners), at a price that keeps the path near the geodesic.
        clear = ndi.distance_transform_edt(free) * res
        cost = 1.0 + self.clearance_cost * (clear < self.robot_radius + self.clearance)
        graph = grid_graph(trav, start, cost)
        dist, pred = dijkstra(graph, directed=True, indices=flat, return_predecessors=True)
        cand = np.flatnonzero(goal.ravel())
        if cand.size == 0 or not np.isfinite(dist[cand]).any():
            self._status = "FAILED"
            self._cores = {}
            return
        end = int(cand[np.argmin(dist[cand])])
        er, ec = divmod(end, w)
        self._goal_id = next(i for i, m in self._cores.items() if m[er, ec])
        cells = [end]
        while cells[-1] != flat:
            cells.append(int(pred[cells[-1]]))
        cells.reverse()
        rr, cc = np.divmod(np.asarray(cells, dtype=np.intp), w)
        self._path_xy = occ.cell_to_world(np.stack([rr, cc], axis=1))

    # -- control -------------------------------------------------------------------------------
    def _control(self, pose: NDArray[np.float64]) -> tuple[float, float]:
        """Pure pursuit on the path; a shorter look-ahead when the arc of the longer one
        would hit the true map within ``_HORIZON`` seconds."""
        # The pose belief is a few centimetres off: check a slightly larger disc, unless the
        # robot already stands that close to something.
        radius = self.robot_radius + _POSE_SLACK
        if disc_collides(self.world.occupancy, pose[:2], radius):
            radius = self.robot_radius
        cmd = (0.0, 0.0)
        for la in (self.lookahead, 0.6 * self.lookahead, 0.3 * self.lookahead, 0.1):
            cmd = self._pursue(pose, la)
            if not self._hits(pose, *cmd, radius):
                return cmd
        return 0.0, cmd[1]

    def _hits(self, pose: NDArray[np.float64], v: float, omega: float, radius: float) -> bool:
        if v == 0.0:
            return False
        x, y, yaw = float(pose[0]), float(pose[1]), float(pose[2])
        n = 5
        dt = _HORIZON / n
        for _ in range(n):
            yaw += omega * dt
            x += v * math.cos(yaw) * dt
            y += v * math.sin(yaw) * dt
            if disc_collides(self.world.occupancy, (x, y), radius):
                return True
        return False

    def _pursue(self, pose: NDArray[np.float64], lookahead: float) -> tuple[float, float]:
        """Pure pursuit on the path, as :meth:`SearchAgent._control`."""
        x, y, yaw = float(pose[0]), float(pose[1]), float(pose[2])
        path = self._path_xy
        if len(path) == 0:
            return 0.0, 0.0
        d = np.hypot(path[:, 0] - x, path[:, 1] - y)
        k = int(np.argmin(d))
        ahead = np.flatnonzero(d[k:] >= lookahead)
        tx, ty = path[k + ahead[0]] if ahead.size else path[-1]
        dist = math.hypot(tx - x, ty - y)
        if dist < 0.02:
            return 0.0, 0.0
        alpha = wrap_angle(math.atan2(ty - y, tx - x) - yaw)
        if abs(alpha) > math.pi / 3:
            return 0.0, math.copysign(min(self.max_omega, 2.0 * abs(alpha)), alpha)
        v = min(self.max_v, dist) * max(math.cos(alpha), 0.0)
        omega = float(
            np.clip(2.0 * self.max_v * math.sin(alpha) / max(dist, 1e-6), -self.max_omega, self.max_omega)
        )
        if abs(omega) >= self.max_omega and abs(math.sin(alpha)) > 1e-9:
            v = min(v, self.max_omega * dist / (2.0 * abs(math.sin(alpha))))
        return float(v), omega


def make_oracle(world: Any, target: str, **kw: Any) -> OracleAgent:
    """An :class:`OracleAgent` for ``world`` and ``target`` (``kw``: its keyword options)."""
    return OracleAgent(world, target, **kw)
